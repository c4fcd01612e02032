"""Copy the results of thesis-size runs into validation/ and tabulate them against the dissertation.

usage: .venv/bin/python validation/collect.py [NAME=]RUN_FOLDER ...   (NAME: the case file's stem; default the run's case name)

For each run folder (after `cdem report`): ``<case>.summary.json``, ``<case>.report.md`` (its figure links
renamed) and its figures as ``<case>.<figure>.png``. Then validation/README.md is written anew from every
``*.summary.json`` here (the run's figures beside the dissertation's and the hand calculation's), followed
by every ``<case>.notes.md`` (how a run was made, what it was compared with).
Run folders do not outlive a session; these files do.
"""

from __future__ import annotations

import json
import re
import shutil
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

from cdem.io import write_text  # noqa: E402
from cdem.paths import RunPaths

FIGURES = ("stress_strain.png", "force_displacement.png", "energy_budget.png", "cracks_vs_load.png", "rosettes.png",
           "particles_end.png")


def collect(folder: Path, case: str | None = None) -> str:
    """Copy one run folder's results in as ``case`` (default the run's case name)."""
    summary = json.loads(RunPaths(folder).summary.read_text())
    case = case or summary["case"]
    shutil.copyfile(RunPaths(folder).summary, HERE / f"{case}.summary.json")
    report = RunPaths(folder).report.read_text()
    for fig in FIGURES:
        if (folder / fig).exists():
            shutil.copyfile(folder / fig, HERE / f"{case}.{fig}")
            report = report.replace(f"]({fig})", f"]({case}.{fig})")
    report = re.sub(r"\]\((?!" + re.escape(case) + r"\.)([\w.-]+\.png)\)", r"](missing: \1)", report)
    write_text(HERE / f"{case}.report.md", report)
    return case


def _f(v, scale=1.0, digits=4, unit=""):
    return "" if v is None else f"{v / scale:.{digits}g}{unit}"


def readme() -> str:
    rows_u, rows_b = [], []
    for path in sorted(p for p in HERE.glob("*.summary.json") if p.name.count(".") == 2):
        s = json.loads(path.read_text())
        case, ref = path.name.removesuffix(".summary.json"), s.get("reference") or {}
        wall = s.get("wall_time_s")
        run = f"{_f(wall / 60, 1, 3) if wall is not None else 'n/a'} min on {s['ranks']} rank(s)"
        if s.get("run_status", "complete") != "complete":
            run += f", {s['run_status']} at step {s['steps']}"
        if s["test"] == "uniaxial_compression":
            cal = s.get("calibration_check", {}).get("relative_error", {})
            rows_u.append(f"| [{case}]({case}.report.md) | {s['n_particles']} | {_f(s['peak_stress_Pa'], 1e6, 4, ' MPa')} "
                          f"({_f(ref.get('peak_stress_Pa'), 1e6, 3, ' MPa')}) | {_f(s['secant_modulus_Pa'], 1e9, 4, ' GPa')} | "
                          f"{_f(s['poisson_ratio'], 1, 3)} | {_f(s['strain_at_peak'], 1e-3, 3)} ({_f(ref.get('strain_at_peak'), 1e-3, 3)}) | "
                          f"{', '.join(f'{k} {v:+.1%}' for k, v in cal.items())} | {run} |")
        elif s["test"] in ("three_point_bending", "four_point_bending"):
            h = s.get("hand_calculation", {})
            r = h.get("dem_over_hand", {})
            yield_text = (f"{_f(s.get('steel_yield_force_N'), 1e3, 4, ' kN')} (hand {_f(h.get('yield_force_N'), 1e3, 3, ' kN')})"
                          if "steel_yielded" in s else "")
            if "steel_yielded" in s and not s["steel_yielded"]:
                yield_text = f"not reached (hand {_f(h.get('yield_force_N'), 1e3, 3, ' kN')})"
            rows_b.append(f"| [{case}]({case}.report.md) | {s['n_particles']} + {s.get('n_steel', 0)} steel | "
                          f"{_f(s['peak_force_N'], 1e3, 4, ' kN')}"
                          f"{' (' + _f(ref['peak_force_N'], 1e3, 3, ' kN') + ')' if ref.get('peak_force_N') else ''} | "
                          f"{_f(s['initial_stiffness_N_per_m'], 1e6, 4, ' kN/mm')} (x{_f(r.get('stiffness'), 1, 3)} hand) | "
                          f"{_f(s.get('cracking_force_N'), 1e3, 4, ' kN')} (x{_f(r.get('cracking_force'), 1, 3)} hand at ft, "
                          f"x{_f(r.get('cracking_force_size_effect'), 1, 3)} with the size effect) | {yield_text} | "
                          f"{_f(s['modulus_of_rupture_Pa'], 1e6, 4, ' MPa')} | {run} |")
    lines = ["# Validation: thesis-size runs", "",
             "Results of full-size runs of the dissertation's tests on the calibrated concretes, kept here because run",
             "folders do not outlive a session. Each `<case>.report.md` is the run's own report (`cdem report`); this",
             "table is written by `validation/collect.py` from the `<case>.summary.json` files. In brackets: the",
             "dissertation's figure where it gives one, and the ratio DEM / hand calculation (Timoshenko stiffness,",
             "cracking load at ft and with the EN 1992-1-1 flexural size effect, cracked-section first yield) from the",
             "same concrete's measured E, nu, fc and ft.", ""]
    if rows_u:
        lines += ["## Uniaxial compression", "",
                  "| case | particles | fc (dissertation) | E | nu | platen strain at peak, 1e-3 (dissertation) | vs the calibration targets | run |",
                  "|---|---|---|---|---|---|---|---|", *rows_u, ""]
    if rows_b:
        lines += ["## Bending", "",
                  "| case | particles | peak force (dissertation) | mid-span stiffness | cracking load | first yield of the bars | modulus of rupture | run |",
                  "|---|---|---|---|---|---|---|---|", *rows_b, ""]
    for notes in sorted(HERE.glob("*.notes.md")):
        lines += [notes.read_text().rstrip(), ""]
    return "\n".join(lines) + "\n"


def main(argv: list[str]) -> int:
    for arg in argv:
        name, sep, folder = arg.rpartition("=")
        print(f"{folder}: collected as {collect(Path(folder), name if sep else None)}")
    write_text(HERE / "README.md", readme())
    print(f"{HERE / 'README.md'} written")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
