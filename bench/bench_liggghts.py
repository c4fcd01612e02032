"""Throughput of the LIGGGHTS packing stage: the case's insertion, growth (or settling) and servo hold on 1 and 2 ranks.

    .venv/bin/python bench/bench_liggghts.py [CASE] [--ranks 1,2]

Prints, per rank count, the particles, the steps of the servo hold, its wall time and atom-steps/s
(hold phase only: insertion and growth or settling are reported as the deck's wall time).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from cdem.generator.case import case_hash  # noqa: E402
from cdem.generator.liggghts_packing import plan_liggghts_packing  # noqa: E402
from cdem.io import write_text  # noqa: E402
from cdem.labtests import load_case  # noqa: E402
from cdem.running.liggghts import run_stage  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("case", nargs="?", default=str(ROOT / "cases" / "ucs_small_liggghts.toml"))
    ap.add_argument("--ranks", default="1,2")
    args = ap.parse_args()
    case = load_case(args.case)
    plan = plan_liggghts_packing(case, args.case, case_hash(case))
    print(
        f"{Path(args.case).name}: {plan.n_particles} particles, {len(plan.templates)} templates, dt "
        f"{plan.timestep:.3g} s"
    )
    print("ranks | hold steps | deck s | hold s | atom-steps/s (hold) | converged | final force ratio")
    for ranks in (int(r) for r in args.ranks.split(",")):
        with tempfile.TemporaryDirectory(prefix="cdem-bench-liggghts-") as tmp:
            for name, text in plan.meshes.items():
                write_text(Path(tmp) / "meshes" / name, text)
            write_text(Path(tmp) / "pack.lig", plan.deck)
            t0 = time.time()
            r = run_stage(plan.worker_plan("pack.lig", "assembly.npz"), tmp, ranks=ranks)
            print(
                f"{ranks} | {r['hold_steps']} | {r['deck_wall_time_s']:.1f} | {r['hold_wall_time_s']:.1f} | "
                f"{r['atom_steps_per_s']:.3g} | {r['converged']} | {r['final_ratio']:.4f}  ({time.time() - t0:.0f} "
                "s in all)",
                flush=True,
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
