"""Benchmark (not a test): atom-steps/s of `cdem run`'s chunked loading against the bare `lmp` binary
running the identical rendered deck, on 1 and 2 ranks. Prints the figures and the overhead ratio.

    .venv/bin/python bench/bench_overhead.py [CASE] [--steps N]

The case's specimen is packed once (in bench/runs/); both timings cover only the loading stage.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))


def run_cdem(case: Path, folder: Path, ranks: int) -> float:
    """Wall time of the loading stage as the runner reports it (s)."""
    cmd = [
        sys.executable,
        "-m",
        "cdem.cli",
        "run",
        str(case),
        "--out",
        str(folder),
        "--no-progress",
        "--ranks",
        str(ranks),
    ]
    subprocess.run(cmd, check=True, capture_output=True, text=True)
    return json.loads((folder / "summary.json").read_text())["loading_wall_time_s"], json.loads(
        (folder / "summary.json").read_text()
    )["steps"]


def run_bare(folder: Path, ranks: int, steps: int) -> float:
    """Loop time (s) of ``steps`` steps of the run's standalone loading deck under the bare lmp binary."""
    from cdem.running.engine import lmp_binary

    deck_path = next((folder / "decks").glob("*_standalone.lmp"))
    deck = re.sub(r"variable        nsteps index \d+", f"variable        nsteps index {steps}", deck_path.read_text())
    bare = folder / "bare"
    bare.mkdir(exist_ok=True)
    (bare / "dumps").mkdir(exist_ok=True)
    shutil.copytree(folder / "specimen", bare / "specimen", dirs_exist_ok=True)
    if (folder / "plugin").exists():  # the toolkit's bond style, loaded by a relative path
        shutil.copytree(folder / "plugin", bare / "plugin", dirs_exist_ok=True)
    (bare / "in.lmp").write_text(deck)
    env = dict(os.environ, LD_LIBRARY_PATH=str(Path(sys.prefix) / "lib"))
    mpiexec = Path(sys.executable).parent / "mpiexec"
    t0 = time.time()
    subprocess.run(
        [str(mpiexec), "-n", str(ranks), str(lmp_binary()), "-in", "in.lmp", "-log", "log.lammps", "-screen", "none"],
        cwd=bare,
        env=env,
        check=True,
    )
    wall = time.time() - t0
    loop = re.search(r"Loop time of ([0-9.eE+-]+)", (bare / "log.lammps").read_text())
    return float(loop.group(1)) if loop else wall


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("case", nargs="?", default=str(ROOT / "tests" / "data" / "ucs_tiny.toml"))
    ap.add_argument("--steps", type=int, default=0, help="bare run length (default: the steps cdem ran)")
    args = ap.parse_args()
    base = ROOT / "bench" / "runs"
    results = []
    for ranks in (1, 2):
        folder = base / f"{Path(args.case).stem}_np{ranks}"
        if folder.exists():
            shutil.rmtree(folder)
        t_cdem, steps = run_cdem(Path(args.case), folder, ranks)
        natoms = json.loads((folder / "summary.json").read_text())["n_particles"]
        n = args.steps or steps
        t_bare = run_bare(folder, ranks, n)
        a = natoms * steps / t_cdem
        b = natoms * n / t_bare
        results.append((ranks, natoms, steps, a, b))
        print(
            f"ranks {ranks}: {natoms} atoms; cdem {steps} steps {t_cdem:.2f} s -> {a:.3e} atom-steps/s; "
            f"bare lmp {n} steps {t_bare:.2f} s -> {b:.3e} atom-steps/s; overhead {b / a - 1:+.1%}"
        )
    if len(results) == 2:
        print(
            f"speed-up on 2 ranks: cdem x{results[1][3] / results[0][3]:.2f}, bare x{results[1][4] / results[0][4]:.2f}"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
