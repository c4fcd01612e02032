"""Run one specimen at several platen velocities and report the sensitivity of the peak.

The first run packs the specimen; the others reuse it (same seed, grading and packing), so that the
rate is the only difference between the runs.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import tomli_w

from cdem.io import write_json, write_text
from cdem.errors import CdemError
from generator.case import load_case, resolved_case_data


def rate_study(case_file: str, out: str, factors: list[float], progress: bool = True) -> dict:
    from cdem.runner import Runner  # noqa: PLC0415

    base = load_case(case_file)  # validates before anything runs
    if base.loading.test != "uniaxial_compression":
        raise CdemError(f"{case_file}: rate-study runs uniaxial_compression cases; loading.test is {base.loading.test!r}")
    v0 = base.loading.platen_velocity
    data = resolved_case_data(case_file)
    out_dir = Path(out)
    rows = []
    first_specimen: Path | None = None
    for f in sorted(factors):
        v = v0 * f
        sub = out_dir / f"v{v:.4g}"
        data["loading"]["platen_velocity"] = v
        data["meta"]["name"] = f"{base.meta.name}_v{v:.4g}"
        case_path = out_dir / f"{base.meta.name}_v{v:.4g}.toml"
        write_text(case_path, tomli_w.dumps(data))
        if first_specimen is not None and not (sub / "specimen").exists():
            sub.mkdir(parents=True, exist_ok=True)
            shutil.copytree(first_specimen, sub / "specimen")
        result = Runner(case_path, sub, progress=progress).run()
        first_specimen = first_specimen or sub / "specimen"
        s = result.summary
        rows.append({"velocity_m_per_s": v, "factor": f, "peak_stress_Pa": s["peak_stress_Pa"],
                     "strain_at_peak": s["strain_at_peak"], "quasi_static_ok": s["quasi_static_ok"],
                     "kinetic_to_work_median_prepeak": s["kinetic_to_work_median_prepeak"],
                     "kinetic_to_work_max_prepeak": s["kinetic_to_work_max_prepeak"], "steps": s["steps"],
                     "wall_time_s": s["wall_time_s"], "folder": str(sub)})
    ref = min(rows, key=lambda r: abs(r["factor"] - 1.0))
    for r in rows:
        r["peak_relative_to_base"] = r["peak_stress_Pa"] / ref["peak_stress_Pa"]
    peaks = [r["peak_stress_Pa"] for r in rows]
    table = {"case": base.meta.name, "base_velocity_m_per_s": v0, "runs": rows,
             "peak_spread_relative": (max(peaks) - min(peaks)) / ref["peak_stress_Pa"]}
    write_json(out_dir / "rate_study.json", table)
    return table
