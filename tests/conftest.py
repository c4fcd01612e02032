"""Shared fixtures. Engine tests run the real LAMMPS engine (never mocked)."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

DATA = Path(__file__).parent / "data"
ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="session")
def tiny_case() -> Path:
    return DATA / "ucs_tiny.toml"


@pytest.fixture(scope="session")
def tiny_run(tmp_path_factory, tiny_case):
    """The tiny cylinder run to its stop criterion once per session (about a minute)."""
    from cdem.runner import Runner

    out = tmp_path_factory.mktemp("runs") / "ucs_tiny"
    result = Runner(tiny_case, out, progress=False, echo=None).run()
    return result


@pytest.fixture(scope="session")
def liggghts_ready() -> None:
    """LIGGGHTS tests run the real engine: skipped where it is not installed, but never on CI
    (`make test` installs it there, so a missing LIGGGHTS is a failed install)."""
    from cdem.running import liggghts

    if not liggghts.available():
        if os.environ.get("CI"):
            pytest.fail("LIGGGHTS is not installed on CI: `make install` should have installed it")
        pytest.skip(liggghts.INSTALL_HINT)


def _copy_case(src: Path, dst_dir: Path, replace: dict[str, str] | None = None) -> Path:
    """Copy a case file into ``dst_dir`` with exact text replacements (each must occur)."""
    text = src.read_text()
    for old, new in (replace or {}).items():
        assert old in text, old
        text = text.replace(old, new)
    dst = dst_dir / src.name
    dst.write_text(text)
    return dst


@pytest.fixture(scope="session")
def copy_case():
    return _copy_case


def run_on_two_ranks(case: Path, out: Path, timeout: int, specimen: Path | None = None) -> dict:
    """`cdem run --ranks 2` (the CI machine has 2 cores): the specimen packed on the case's packing.ranks
    (or copied from the folder ``specimen``, packed for this case by `packed_specimens`), the loading under
    the wheel's mpiexec on 2 ranks; returns the summary."""
    if specimen is not None:
        out.mkdir(parents=True, exist_ok=True)
        shutil.copytree(specimen / "specimen", out / "specimen")
    res = subprocess.run(
        [sys.executable, "-m", "cdem.cli", "run", str(case), "--out", str(out), "--no-progress", "--ranks", "2"],
        capture_output=True,
        text=True,
        timeout=timeout,
    )
    assert res.returncode == 0, res.stdout + res.stderr
    listing = sorted(p.name for p in out.iterdir()) if out.exists() else "no folder"
    assert (out / "summary.json").exists(), (
        f"rc 0 but no summary.json in {out} ({listing}):\n{res.stdout}\n{res.stderr}"
    )
    summ = json.loads((out / "summary.json").read_text())
    assert summ["ranks"] == 2
    return summ


def kill_after_first_checkpoint(cmd: list[str], out: Path) -> int:
    """Start ``cmd`` (a `cdem run` into ``out``), kill it once it has written a checkpoint, and
    return the step of the last history row that checkpoint holds."""
    import signal
    import time

    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    t0 = time.time()

    def states() -> list[Path]:
        return sorted((out / "checkpoint").glob("step*/state.json"))

    while not states() and proc.poll() is None and time.time() - t0 < 300:
        time.sleep(0.2)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert states(), "no checkpoint was written"
    return json.loads(states()[-1].read_text())["history"][-1]["step"]


# The specimens of the two-rank beam tests, packed on one rank (their cases' packing.ranks) two at a time
# before the first of them loads: the two-rank pass runs one test at a time, and a packing on one rank
# would leave the second core idle. Each is the specimen the run would pack itself (the same case, seed
# and rank count; a run reuses a specimen of its specimen hash), so the tests are unchanged.
# (case file, the test file that loads it), the longest packing first (measured on one rank: 40, 24,
# 19 and 17 s)
PREPACKED = [
    ("beam_tiny.toml", "test_engine_flexural.py"),
    ("beam_tiny_rc_cdem.toml", "test_engine_flexural.py"),
    ("beam_tiny_notched_ci.toml", "test_engine_notched.py"),
    ("ucs_tiny_beam_material.toml", "test_engine_flexural.py"),
]


@pytest.fixture(scope="session")
def packed_specimens(request, tmp_path_factory) -> dict[str, Path]:
    """Case file name -> a folder holding its packed specimen/, for the cases of PREPACKED whose test
    file is collected; packed by `cdem run --specimen-only`, two processes at a time."""
    collected = {item.path.name for item in request.session.items}
    root = tmp_path_factory.mktemp("specimens")
    pending = [name for name, test_file in PREPACKED if test_file in collected]
    running: list[tuple[str, subprocess.Popen]] = []
    t0 = time.time()
    while pending or running:
        while pending and len(running) < 2:
            name = pending.pop(0)
            with open(root / f"{Path(name).stem}.log", "w") as log:
                cmd = [
                    sys.executable,
                    "-m",
                    "cdem.cli",
                    "run",
                    str(DATA / name),
                    "--out",
                    str(root / Path(name).stem),
                    "--specimen-only",
                    "--no-progress",
                ]
                running.append((name, subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT)))
        for name, proc in list(running):
            if proc.poll() is not None:
                running.remove((name, proc))
                log = (root / f"{Path(name).stem}.log").read_text()
                assert proc.returncode == 0, f"packing {name}: rc {proc.returncode}\n{log}"
        assert time.time() - t0 < 1200, "the beam specimens took over 20 min to pack"
        time.sleep(0.5)
    return {name: root / Path(name).stem for name, test_file in PREPACKED if test_file in collected}
