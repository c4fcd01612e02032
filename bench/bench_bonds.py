"""Benchmark (not a test): atom-steps/s of the three bond models on the same specimen, 1 and 2 ranks.

    .venv/bin/python bench/bench_bonds.py [--steps N] [--cases A.toml B.toml ...]

Each case (default: cases/ucs_small.toml, ucs_small_parallel_bond.toml, ucs_small_hentz.toml, which
share one specimen) is prepared once by `cdem run` in bench/runs/ if its folder has no standalone
loading deck yet; the timing is the bare `lmp` binary running that deck for the first N steps of
loading (the elastic range: no bond breaks yet), from LAMMPS' own "Loop time" and its "Bond" share.
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
DEFAULT_CASES = ["ucs_small.toml", "ucs_small_parallel_bond.toml", "ucs_small_hentz.toml"]


def prepare(case: Path, folder: Path, specimen_from: Path | None) -> Path:
    """A run folder with the case's standalone loading deck: `cdem run` on 2 ranks of the case with
    a tiny maximum strain (packing, when no specimen is there to copy, and a few hundred steps)."""
    deck = folder / "decks" / "load_ucs_standalone.lmp"
    if deck.exists():
        return deck
    folder.mkdir(parents=True, exist_ok=True)
    if specimen_from is not None and not (folder / "specimen").exists():
        shutil.copytree(specimen_from, folder / "specimen")
    short = folder.parent / f"{folder.name}.toml"
    short.write_text(f'[meta]\nbase = "{case.resolve()}"\n\n[loading]\nmax_strain = 1e-5\n')
    subprocess.run(
        [sys.executable, "-m", "cdem.cli", "run", str(short), "--out", str(folder), "--no-progress", "--ranks", "2"],
        check=True,
        capture_output=True,
        text=True,
    )
    return deck


def time_bare(deck: Path, ranks: int, steps: int) -> tuple[float, float, int]:
    """Loop time (s), bond share of it and atom count of the deck's first ``steps`` steps under `lmp`."""
    from cdem.running.engine import lmp_binary

    folder = deck.parent.parent
    work = folder / f"bare_np{ranks}"
    shutil.rmtree(work, ignore_errors=True)
    (work / "dumps").mkdir(parents=True)
    shutil.copytree(folder / "specimen", work / "specimen")
    text = re.sub(r"variable        nsteps index \d+", f"variable        nsteps index {steps}", deck.read_text())
    (work / "in.lmp").write_text(text)
    env = dict(os.environ, LD_LIBRARY_PATH=str(Path(sys.prefix) / "lib"))
    mpiexec = Path(sys.executable).parent / "mpiexec"
    subprocess.run(
        [str(mpiexec), "-n", str(ranks), str(lmp_binary()), "-in", "in.lmp", "-log", "log.lammps", "-screen", "none"],
        cwd=work,
        env=env,
        check=True,
    )
    log = (work / "log.lammps").read_text()
    loop = re.findall(r"Loop time of ([0-9.eE+-]+) on \d+ procs for (\d+) steps with (\d+) atoms", log)[-1]
    bond = re.findall(r"^Bond\s*\|[^|]*\|[^|]*\|[^|]*\|[^|]*\|\s*([0-9.]+)", log, flags=re.M)
    return float(loop[0]), (float(bond[-1]) / 100.0 if bond else float("nan")), int(loop[2])


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=4000, help="steps timed from the start of loading (default 4000)")
    ap.add_argument("--cases", nargs="*", default=[str(ROOT / "cases" / c) for c in DEFAULT_CASES])
    args = ap.parse_args()
    base = ROOT / "bench" / "runs"
    first_specimen = None
    rows = []
    for case in map(Path, args.cases):
        folder = base / f"bonds_{case.stem}"
        deck = prepare(case, folder, first_specimen)
        first_specimen = first_specimen or folder / "specimen"
        model = re.search(r"^bond_style\s+(\S+)", deck.read_text(), flags=re.M).group(1)
        for ranks in (1, 2):
            loop, bond_share, natoms = time_bare(deck, ranks, args.steps)
            rate = natoms * args.steps / loop
            rows.append((case.stem, model, ranks, rate))
            print(
                f"{case.stem:28s} bond_style {model:15s} ranks {ranks}: {natoms} atoms x {args.steps} steps in "
                f"{loop:.2f} s -> {rate:.3e} atom-steps/s (bonds {bond_share:.0%} of the time)",
                flush=True,
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
