"""Strong scaling of the loading stage: one packed specimen loaded to its stop criterion on 1, 2, ... ranks.

    .venv/bin/python bench/bench_scaling.py [CASE] [--ranks 1,2] [--out bench/results/scaling.md]

Packs the case once (``cdem.run(..., specimen_only=True)``), then runs its loading from that specimen on
each rank count (``cdem.run(..., ranks=N)``: the wheel's mpiexec) and prints per rank count the loading
wall time, steps, atom-steps/s, the speed-up over the first rank count and the parallel efficiency, with
the peak (several ranks sum forces in another order, so the curves differ slightly). Writes the table
as markdown. Run it on an otherwise idle machine.
"""

from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from bench_speed import machine  # noqa: E402

import cdem  # noqa: E402
from cdem.io import write_text  # noqa: E402


def shown(path: str) -> str:
    """The case as a command line in the repository would name it."""
    p = Path(path).resolve()
    return str(p.relative_to(ROOT)) if ROOT in p.parents else path


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("case", nargs="?", default=str(ROOT / "cases" / "ucs_small_calibrated.toml"))
    ap.add_argument("--ranks", default="1,2", help="rank counts, comma-separated (default 1,2)")
    ap.add_argument("--out", default=str(ROOT / "bench" / "results" / "scaling.md"))
    args = ap.parse_args()
    counts = [int(r) for r in args.ranks.split(",")]
    case = cdem.load_case(args.case).with_changes({"output.dump_every": 0})  # the loading only, no frames
    rows = []
    with tempfile.TemporaryDirectory(prefix="cdem-bench-scaling-") as tmp:
        t0 = time.time()
        packed = cdem.run(case, out=Path(tmp) / "packing", ranks=max(counts), specimen_only=True)
        print(f"{Path(args.case).name}: packed in {time.time() - t0:.0f} s on {max(counts)} rank(s)")
        print("ranks | loading s | steps | atom-steps/s | speed-up | efficiency | peak")
        for n in counts:
            out = Path(tmp) / f"ranks{n}"
            out.mkdir()
            shutil.copytree(packed.path / "specimen", out / "specimen")
            s = cdem.run(case, out=out, ranks=n).summary
            rate = s["n_particles"] * s["steps"] / s["loading_wall_time_s"]
            rows.append((n, s["loading_wall_time_s"], s["steps"], rate, s["n_particles"], s["peak_stress_Pa"]))
            base = rows[0]
            speedup = base[1] / s["loading_wall_time_s"] * (s["steps"] / base[2])  # per step
            print(
                f"{n} | {s['loading_wall_time_s']:.1f} | {s['steps']} | {rate:.3g} | {speedup:.2f} | "
                f"{speedup / (n / base[0]):.0%} | {s['peak_stress_Pa'] / 1e6:.3f} MPa"
            )
    lines = [
        "# Strong scaling of the loading stage",
        "",
        f"Command: `.venv/bin/python bench/bench_scaling.py {shown(args.case)} --ranks {args.ranks}`; "
        f"{machine()}, {time.strftime('%Y-%m-%d')}. One specimen ({rows[0][4]:,} particles), loaded to its stop "
        "criterion on each rank count; speed-up per step over the first row.",
        "",
        "| ranks | loading wall time (s) | steps | atom-steps/s | speed-up | efficiency | peak (MPa) |",
        "|---|---|---|---|---|---|---|",
    ]
    for n, wall, steps, rate, _, peak in rows:
        speedup = rows[0][1] / wall * (steps / rows[0][2])
        lines.append(
            f"| {n} | {wall:.1f} | {steps:,} | {rate:.3g} | {speedup:.2f} | {speedup / (n / rows[0][0]):.0%} | "
            f"{peak / 1e6:.3f} |"
        )
    write_text(Path(args.out), "\n".join(lines) + "\n")
    print(f"written: {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
