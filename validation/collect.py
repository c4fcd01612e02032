"""Copy the results of thesis-size runs into validation/ and tabulate them against the dissertation.

usage: .venv/bin/python validation/collect.py [--into SUBFOLDER] [NAME=]RUN_FOLDER ...
       (NAME: the case file's stem; default the run's case name; SUBFOLDER: e.g. fracture, whose results
       the fracture bench reads and validation/README.md does not tabulate)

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
from cdem.labtests import LAB_TESTS  # noqa: E402
from cdem.labtests.base import Table, cell  # noqa: E402
from cdem.paths import RunPaths  # noqa: E402

FIGURES = (
    "stress_strain.png",
    "force_displacement.png",
    "energy_budget.png",
    "cracks_vs_load.png",
    "rosettes.png",
    "particles_end.png",
    "softening.png",
)


def collect(folder: Path, case: str | None = None, into: Path = HERE) -> str:
    """Copy one run folder's results into ``into`` as ``case`` (default the run's case name)."""
    summary = json.loads(RunPaths(folder).summary.read_text())
    case = case or summary["case"]
    into.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(RunPaths(folder).summary, into / f"{case}.summary.json")
    report = RunPaths(folder).report.read_text()
    for fig in FIGURES:
        if (folder / fig).exists():
            shutil.copyfile(folder / fig, into / f"{case}.{fig}")
            report = report.replace(f"]({fig})", f"]({case}.{fig})")
    report = re.sub(r"\]\((?!" + re.escape(case) + r"\.)([\w.-]+\.png)\)", r"](missing: \1)", report)
    write_text(into / f"{case}.report.md", report)
    return case


def _run_cell(s: dict) -> str:
    wall = s.get("wall_time_s")
    run = f"{cell(wall / 60, 1, 3) if wall is not None else 'n/a'} min on {s['ranks']} rank(s)"
    if s.get("run_status", "complete") != "complete":
        run += f", {s['run_status']} at step {s['steps']}"
    return run


def tables() -> list[str]:
    """One table per lab test's table title (``LabTest.table``) over every ``*.summary.json`` here."""
    rows: dict[str, tuple[Table, list[str]]] = {}
    for path in sorted(p for p in HERE.glob("*.summary.json") if p.name.count(".") == 2):
        s = json.loads(path.read_text())
        table = LAB_TESTS[s["test"]].table
        if table is None:
            continue
        case = path.name.removesuffix(".summary.json")
        cells = [f"[{case}]({case}.report.md)", *(f(s) for _, f in table.columns), _run_cell(s)]
        rows.setdefault(table.title, (table, []))[1].append("| " + " | ".join(cells) + " |")
    order = [lab.table.title for lab in LAB_TESTS.values() if lab.table is not None]  # the registry's order
    lines = []
    for title, (table, body) in sorted(rows.items(), key=lambda item: order.index(item[0])):
        headers = ["case", *(h for h, _ in table.columns), "run"]
        lines += [f"## {title}", "", "| " + " | ".join(headers) + " |", "|" + "---|" * len(headers), *body, ""]
    return lines


def readme() -> str:
    lines = [
        "# Validation: thesis-size runs",
        "",
        "Results of full-size runs of the dissertation's tests on the calibrated concretes, kept here because run",
        "folders do not outlive a session. Each `<case>.report.md` is the run's own report (`cdem report`); this",
        "table is written by `validation/collect.py` from the `<case>.summary.json` files. In brackets: the",
        "dissertation's figure where it gives one, and the ratio DEM / hand calculation (Timoshenko stiffness,",
        "cracking load at ft and with the EN 1992-1-1 flexural size effect, cracked-section first yield) from the",
        "same concrete's measured E, nu, fc and ft.",
        "",
    ]
    lines += tables()
    for notes in sorted(HERE.glob("*.notes.md")):
        lines += [notes.read_text().rstrip(), ""]
    return "\n".join(lines) + "\n"


def main(argv: list[str]) -> int:
    into = HERE
    if argv[:1] == ["--into"]:
        into, argv = HERE / argv[1], argv[2:]
    for arg in argv:
        name, sep, folder = arg.rpartition("=")
        print(f"{folder}: collected as {collect(Path(folder), name if sep else None, into)} in {into}")
    if into != HERE:
        return 0
    write_text(HERE / "README.md", readme())
    print(f"{HERE / 'README.md'} written")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
