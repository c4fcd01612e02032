"""Shared fixtures. Engine tests run the real LAMMPS engine (never mocked)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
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


def run_on_two_ranks(case: Path, out: Path, timeout: int) -> dict:
    """`cdem run --ranks 2` (the CI machine has 2 cores): the specimen packed on the case's packing.ranks,
    the loading under the wheel's mpiexec on 2 ranks; returns the summary."""
    res = subprocess.run([sys.executable, "-m", "cdem.cli", "run", str(case), "--out", str(out), "--no-progress",
                          "--ranks", "2"], capture_output=True, text=True, timeout=timeout)
    assert res.returncode == 0, res.stdout + res.stderr
    listing = sorted(p.name for p in out.iterdir()) if out.exists() else "no folder"
    assert (out / "summary.json").exists(), f"rc 0 but no summary.json in {out} ({listing}):\n{res.stdout}\n{res.stderr}"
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
