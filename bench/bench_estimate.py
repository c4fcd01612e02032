"""Benchmark (not a test): the cost before a run (``cdem.labtests.cost``) against what finished runs took.

    .venv/bin/python bench/bench_estimate.py RUN [RUN ...] [--validation] [--out bench/results/estimate.md]

For each run folder (summary.json, the specimen's report and the folder's case.toml) it sets side by side:

- before packing, as `cdem validate --ranks N` prints it: the particle count, the time step, the packing time,
  the loading steps to the expected stop and the whole wall time, each a range;
- before loading, as `cdem run` prints it with the packed specimen's count and the plan's time step: the steps
  and the loading time;
- what the run measured: particles, time step, packing time, steps and loading time.

A measured figure outside its range is marked. The throughput each run achieved (atom-steps/s per rank) is
printed too: that is what sets ``LOADING_RATE`` and ``PACKING_RATE``. With ``--validation`` the committed
``validation/*.summary.json`` runs are added: their loading time at their own steps against the range the
throughput gives (they ran on earlier code, their cases may have changed since).
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from cdem.io import write_text  # noqa: E402
from cdem.labtests import lab_test, load_case  # noqa: E402
from cdem.labtests.cost import LOADING_RATE, run_cost, span, steps_text  # noqa: E402


def _within(value: float, low: float, high: float) -> str:
    return "" if low <= value <= high else (" (below)" if value < low else " (above)")


def one(summary: dict, case_file: Path, label: str, packing_steps: int | None) -> dict:
    case = load_case(case_file)
    test = lab_test(case)
    ranks = int(summary["ranks"])
    n = int(summary["n_particles"]) + int(summary.get("n_steel") or 0)
    before = run_cost(case, test, ranks)
    loading = run_cost(case, test, ranks, particles=n, timestep=float(summary["timestep_s"]), packed=True)
    steps = int(summary["steps"])
    t_pack, t_load = summary.get("packing_wall_time_s"), summary.get("loading_wall_time_s")
    stop = loading.stop_steps or loading.limit_steps
    row = {
        "run": label,
        "ranks": ranks,
        "particles": n,
        "expected particles": f"{before.particles:,}",
        "time step": f"{summary['timestep_s']:.3g} s{_within(summary['timestep_s'], *before.timestep_s)}",
        "expected step": f"{before.timestep_s[0]:.2g}-{before.timestep_s[1]:.2g} s",
        "steps": f"{steps:,}{_within(steps, *stop)}",
        "expected steps": steps_text(stop),
    }
    if t_pack:
        p = before.packing_s
        row["packing"] = f"{t_pack / 60:.1f} min{_within(t_pack, *p) if p else ''}"
        row["expected packing"] = span(p) if p else "-"
        if packing_steps:
            row["packing atom-steps/s/rank"] = f"{n * packing_steps / t_pack / case.packing.ranks:.3g}"
    if t_load:
        low, high = loading.loading_s(stop)
        row["loading"] = f"{t_load / 60:.1f} min{_within(t_load, low, high)}"
        row["expected loading"] = span((low, high))
        row["loading atom-steps/s/rank"] = f"{n * steps / t_load / ranks:.3g}"
    if t_pack and t_load:
        w = before.wall_s()
        row["packing + loading"] = f"{(t_pack + t_load) / 60:.1f} min{_within(t_pack + t_load, *w)}"
        row["expected before packing"] = span(w)
    return row


def from_folder(folder: Path) -> dict:
    summary = json.loads((folder / "summary.json").read_text())
    spec = json.loads((folder / "specimen" / "specimen.json").read_text())
    return one(summary, folder / "case.toml", folder.name, spec.get("packing_steps"))


def from_validation() -> list[dict]:
    """The committed validation runs (earlier code, and cases that may have changed since, so that their
    steps say nothing of today's estimate): their loading time at their own steps and count, against the
    range the throughput gives."""
    rows = []
    for path in sorted((ROOT / "validation").glob("*.summary.json")):
        s = json.loads(path.read_text())
        t_load = s.get("loading_wall_time_s")
        if not (s.get("steps") and t_load and s.get("ranks")):
            continue
        n, steps, ranks = int(s["n_particles"]) + int(s.get("n_steel") or 0), int(s["steps"]), int(s["ranks"])
        low, high = n * steps / (LOADING_RATE[1] * ranks), n * steps / (LOADING_RATE[0] * ranks)
        rows.append(
            {
                "run": f"validation/{path.name.removesuffix('.summary.json')}",
                "ranks": ranks,
                "particles": n,
                "steps": f"{steps:,}",
                "loading": f"{t_load / 60:.1f} min{_within(t_load, low, high)}",
                "expected loading": span((low, high)),
                "loading atom-steps/s/rank": f"{n * steps / t_load / ranks:.3g}",
            }
        )
    return rows


COLUMNS = [
    "run",
    "ranks",
    "particles",
    "expected particles",
    "time step",
    "expected step",
    "packing",
    "expected packing",
    "steps",
    "expected steps",
    "loading",
    "expected loading",
    "packing + loading",
    "expected before packing",
    "packing atom-steps/s/rank",
    "loading atom-steps/s/rank",
]


def markdown(rows: list[dict]) -> str:
    head = [
        "# The cost before a run against the measured runs",
        "",
        f"Command: `.venv/bin/python bench/bench_estimate.py {' '.join(sys.argv[1:])}`. Machine: "
        f"{platform.processor() or platform.machine()}, {platform.system()}, {time.strftime('%Y-%m-%d')}. "
        "'expected' is the range `cdem validate` (before packing) or `cdem run` (before loading, with the "
        "specimen's count and step) prints; a measured figure outside it is marked (below) or (above).",
        "",
    ]
    table = ["| " + " | ".join(COLUMNS) + " |", "|" + "---|" * len(COLUMNS)]
    table += ["| " + " | ".join(str(r.get(c, "")) for c in COLUMNS) + " |" for r in rows]
    return "\n".join(head + table) + "\n"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", nargs="*", type=Path, help="finished run folders")
    ap.add_argument(
        "--validation",
        action="store_true",
        help="also every validation/*.summary.json: its loading time at its own steps against the throughput range",
    )
    ap.add_argument("--out", type=Path, default=ROOT / "bench" / "results" / "estimate.md")
    args = ap.parse_args()
    rows = [from_folder(f) for f in args.runs] + (from_validation() if args.validation else [])
    text = markdown(rows)
    write_text(args.out, text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
