"""Build tests/data/small_run/: the files cdem reads of a finished tiny run (tests/data/ucs_tiny.toml), and
no more, for the tests that break a run folder on purpose (tests/test_run_folder_fuzz.py and
tests/test_run_folder_checks.py) without running an engine.

usage: .venv/bin/python tests/scripts/make_small_run.py [--from RUN_FOLDER]

Without --from it runs the tiny cylinder first (about a minute and a half). The periodic frames are left
out (the initial, peak and final frames stay), so are the logs, decks, checkpoints, the plugin and the
placement before densification; the folder is about 0.7 MB.
"""

from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
DEST = ROOT / "tests" / "data" / "small_run"
KEEP = (
    "case.toml",
    "run.json",
    "summary.json",
    "history.csv",
    "broken_bonds.dump",
    "specimen/specimen.json",
    "specimen/specimen.data",
    "dumps/atoms.initial.dump",
    "dumps/atoms.peak.dump",
    "dumps/atoms.final.dump",
)


def copy_run(src: Path, dest: Path = DEST) -> None:
    if dest.exists():
        shutil.rmtree(dest)
    for name in KEEP:
        (dest / name).parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(src / name, dest / name)
    for npz in sorted((src / "bond_states").glob("rank*.npz")):
        (dest / "bond_states").mkdir(exist_ok=True)
        shutil.copyfile(npz, dest / "bond_states" / npz.name)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--from", dest="src", help="a finished run folder of tests/data/ucs_tiny.toml")
    args = p.parse_args()
    if args.src:
        copy_run(Path(args.src))
    else:
        sys.path.insert(0, str(ROOT))
        from cdem.runner import Runner  # noqa: PLC0415

        with tempfile.TemporaryDirectory(prefix="cdem-small-run-") as tmp:
            out = Path(tmp) / "ucs_tiny"
            Runner(ROOT / "tests" / "data" / "ucs_tiny.toml", out, progress=False, echo=None).run()
            copy_run(out)
    print(f"{DEST}: {sum(f.stat().st_size for f in DEST.rglob('*') if f.is_file()):,} bytes")


if __name__ == "__main__":
    main()
