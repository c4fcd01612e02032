"""Run one case at several platen velocities and report the sensitivity of the peak."""

from __future__ import annotations

from pathlib import Path

from cdem.io import write_json
from generator.case import load_case, with_changes


def rate_study(case_file: str, out: str, factors: list[float]) -> dict:
    import tomllib  # noqa: PLC0415

    from cdem.runner import Runner  # noqa: PLC0415

    base = load_case(case_file)
    v0 = base.loading.platen_velocity
    rows = []
    out_dir = Path(out)
    for f in factors:
        case = with_changes(base, {"loading.platen_velocity": v0 * f}, case_file)
        sub = out_dir / f"v{v0 * f:.4g}"
        sub.mkdir(parents=True, exist_ok=True)
        # the varied case is written next to its run so that the run folder is self-describing
        data = tomllib.loads(Path(case_file).read_text())
        data["loading"]["platen_velocity"] = v0 * f
        import tomli_w  # noqa: PLC0415

        case_path = sub / "case_input.toml"
        case_path.write_text(tomli_w.dumps(data))
        result = Runner(case_path, sub / "run").run()
        s = result.summary
        rows.append({"velocity_m_per_s": case.loading.platen_velocity, "peak_stress_Pa": s["peak_stress_Pa"],
                     "strain_at_peak": s["strain_at_peak"], "quasi_static_ok": s["quasi_static_ok"],
                     "kinetic_to_work_max_prepeak": s["kinetic_to_work_max_prepeak"], "wall_time_s": s["wall_time_s"]})
    ref = next((r for r in rows if abs(r["velocity_m_per_s"] - v0) < 1e-12), rows[0])
    for r in rows:
        r["peak_relative_to_base"] = r["peak_stress_Pa"] / ref["peak_stress_Pa"]
    peaks = [r["peak_stress_Pa"] for r in rows]
    table = {"case": base.meta.name, "base_velocity_m_per_s": v0, "runs": rows,
             "peak_spread_relative": (max(peaks) - min(peaks)) / ref["peak_stress_Pa"]}
    write_json(out_dir / "rate_study.json", table)
    return table
