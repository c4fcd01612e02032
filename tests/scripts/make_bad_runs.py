"""Build tests/data/bad_runs/: broken copies of files of the small run (tests/data/small_run), one folder
per defect, holding only the file it breaks, and bad_runs/cases.json: for each, the file and the words
the one-line error of `cdem report` must hold. tests/test_bad_runs.py lays each over a copy of the small
run and runs the report.

usage: .venv/bin/python tests/scripts/make_bad_runs.py
"""

from __future__ import annotations

import json
import shutil
from collections.abc import Callable
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
SMALL = ROOT / "tests" / "data" / "small_run"
DEST = ROOT / "tests" / "data" / "bad_runs"


def _lines(text: str) -> list[str]:
    return text.split("\n")


def swap_history_header(text: str) -> str:
    head, rest = text.split("\n", 1)
    cols = head.split(",")
    i, j = cols.index("stress_Pa"), cols.index("platen_strain")
    cols[i], cols[j] = cols[j], cols[i]
    return ",".join(cols) + "\n" + rest


def reverse_history(text: str) -> str:
    head, *rows = [line for line in text.split("\n") if line]
    return "\n".join([head, *reversed(rows)]) + "\n"


def inf_stress(text: str) -> str:
    lines = _lines(text)
    cols = lines[0].split(",")
    row = lines[5].split(",")
    row[cols.index("stress_Pa")] = "inf"
    lines[5] = ",".join(row)
    return "\n".join(lines)


def frame_count_off(text: str) -> str:
    lines = _lines(text)
    at = lines.index("ITEM: NUMBER OF ATOMS") + 1
    lines[at] = str(int(lines[at]) + 5)
    return "\n".join(lines)


def duplicate_id(text: str) -> str:
    lines = _lines(text)
    first = lines.index(next(line for line in lines if line.startswith("ITEM: ATOMS"))) + 1
    a, b = lines[first].split(), lines[first + 1].split()
    b[0] = a[0]
    lines[first + 1] = " ".join(b)
    return "\n".join(lines)


def far_particle(text: str) -> str:
    lines = _lines(text)
    first = lines.index(next(line for line in lines if line.startswith("ITEM: ATOMS"))) + 1
    cols = lines[first].split()
    cols[3] = "1e200"  # x
    lines[first] = " ".join(cols)
    return "\n".join(lines)


def frame_after_the_loading(text: str) -> str:
    lines = _lines(text)
    lines[lines.index("ITEM: TIMESTEP") + 1] = "999999"
    return "\n".join(lines)


def negative_break_step(text: str) -> str:
    lines = _lines(text)
    lines[lines.index("ITEM: TIMESTEP") + 1] = "-5"
    return "\n".join(lines)


def truncated_data(text: str) -> str:
    return text[: len(text) // 2]


def summary_text_peak(text: str) -> str:
    data = json.loads(text)
    data["timestep_s"] = "abc"
    return json.dumps(data, indent=2) + "\n"


# name: (file of the run, edit, words of the error)
CASES: dict[str, tuple[str, Callable[[str], str], str]] = {
    "history_header_swapped": ("history.csv", swap_history_header, "is no strain"),
    "history_reversed": ("history.csv", reverse_history, "must increase row by row"),
    "history_inf_stress": ("history.csv", inf_stress, "not a finite number"),
    "frame_count_off": ("dumps/atoms.peak.dump", frame_count_off, "atoms.peak.dump"),
    "frame_duplicate_id": ("dumps/atoms.final.dump", duplicate_id, "atoms.final.dump"),
    "frame_far_particle": ("dumps/atoms.final.dump", far_particle, "beyond 1000 m of the origin"),
    "frame_after_the_loading": ("dumps/atoms.peak.dump", frame_after_the_loading, "lies outside the loading"),
    "break_before_the_loading": ("broken_bonds.dump", negative_break_step, "step -5"),
    "specimen_data_truncated": ("specimen/specimen.data", truncated_data, "specimen.data"),
    "summary_wrong_type": ("summary.json", summary_text_peak, "timestep_s is 'abc'"),
}


def main() -> int:
    if DEST.exists():
        shutil.rmtree(DEST)
    table = {}
    for name, (rel, edit, words) in CASES.items():
        target = DEST / name / rel
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_text(edit((SMALL / rel).read_text()))
        table[name] = {"file": rel, "error_holds": words}
    (DEST / "cases.json").write_text(json.dumps(table, indent=2) + "\n")
    print(f"{DEST}: {len(table)} broken run files")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
