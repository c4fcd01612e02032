"""A full disk: one line naming the file, the old file kept, run.json marked failed, `--resume` offered.

The writer's own handling is tested by making the write itself fail with ENOSPC; the run on the real
engine goes into a small tmpfs (root only: mounting one needs it), which is then grown for the resume.
"""

from __future__ import annotations

import errno
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from cdem.errors import DiskFull, EngineError, is_disk_full
from cdem.io import overwrite_in_place, write_json, write_text

DATA = Path(__file__).parent / "data"


def _full(*args, **kwargs):
    raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))


def test_a_write_on_a_full_disk_names_the_file_and_keeps_the_old_one(tmp_path, monkeypatch):
    target = tmp_path / "run" / "summary.json"
    write_json(target, {"peak_stress_Pa": 1.0})
    monkeypatch.setattr(Path, "write_bytes", _full)
    with pytest.raises(DiskFull) as info:
        write_text(target, "new text")
    assert str(info.value).startswith(f"{target}: no space left on the device")
    assert json.loads(target.read_text()) == {"peak_stress_Pa": 1.0}
    assert sorted(p.name for p in target.parent.iterdir()) == ["summary.json"]  # no temporary file left


def test_results_are_readable_by_the_group_as_the_umask_allows(tmp_path):
    old = os.umask(0o022)
    try:
        write_text(tmp_path / "a.txt", "x")
    finally:
        os.umask(old)
    from cdem import io

    assert (tmp_path / "a.txt").stat().st_mode & 0o777 == 0o666 & ~io._UMASK


def test_in_place_rewrite_for_a_disk_too_full_for_a_temporary_file(tmp_path):
    run_json = tmp_path / "run.json"
    run_json.write_text('{"status": "running", "padding": "' + "x" * 100 + '"}\n')
    assert overwrite_in_place(run_json, b'{"status": "failed"}\n')
    assert json.loads(run_json.read_text()) == {"status": "failed"}
    (tmp_path / "elsewhere.json").write_text("{}")
    (tmp_path / "link.json").symlink_to(tmp_path / "elsewhere.json")
    assert not overwrite_in_place(tmp_path / "link.json", b"{}")  # a link is never followed
    assert not overwrite_in_place(tmp_path / "missing.json", b"{}")


def test_what_counts_as_a_full_disk():
    assert is_disk_full(OSError(errno.ENOSPC, "No space left on device"))
    assert is_disk_full(OSError(errno.EDQUOT, "Disk quota exceeded"))
    assert is_disk_full(
        EngineError("LAMMPS", "ERROR on proc 0: Error writing dump WRITE_DUMP: No space left on device")
    )
    assert not is_disk_full(OSError(errno.EACCES, "Permission denied"))
    assert not is_disk_full(EngineError("LAMMPS", "Lost atoms"))


@pytest.fixture
def small_disk(tmp_path):
    """A 1.34 MB tmpfs (root and mount needed; the run folder's copy of the plugin takes 0.13 MB of it), unmounted
    after the test."""
    if os.geteuid() != 0 or shutil.which("mount") is None:
        pytest.skip("mounting a small tmpfs needs root")
    mnt = tmp_path / "small"
    mnt.mkdir()
    res = subprocess.run(
        ["mount", "-t", "tmpfs", "-o", "size=1340k", "tmpfs", str(mnt)], capture_output=True, text=True
    )
    if res.returncode != 0:
        if os.environ.get("CI"):
            pytest.fail(f"root could not mount a tmpfs: {res.stderr}")
        pytest.skip(f"no tmpfs here: {res.stderr.strip()}")
    try:
        yield mnt
    finally:
        subprocess.run(["umount", "-l", str(mnt)])


@pytest.mark.engine
def test_a_run_on_a_full_disk_says_so_in_one_line_and_resumes_once_there_is_room(small_disk, tmp_path, tiny_run):
    case = tmp_path / "ucs_tiny.toml"
    shutil.copy(DATA / "ucs_tiny.toml", case)
    out = small_disk / "run"
    # the session's tiny specimen (the same case), so that only the loading runs: its frames fill the disk
    shutil.copytree(tiny_run.out / "specimen", out / "specimen")
    cmd = [sys.executable, "-m", "cdem.cli", "run", str(case), "--out", str(out), "--no-progress"]
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert res.returncode == 1, res.stdout + res.stderr
    assert "Traceback" not in res.stderr
    error = [line for line in res.stderr.splitlines() if line.startswith("error:")]
    assert len(error) == 1 and f"{out}: the disk is full" in error[0] and "dumps/atoms." in error[0], res.stderr
    assert "run.json marked failed" in error[0] and f"--out {out} --resume" in error[0]
    assert json.loads((out / "run.json").read_text())["status"] == "failed"
    # more room: the run offered goes on to the end, on the specimen it had packed
    subprocess.run(["mount", "-o", "remount,size=16m", str(small_disk)], check=True)
    res = subprocess.run(cmd + ["--resume"], capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stdout + res.stderr
    assert "specimen: reusing specimen/specimen.data" in res.stdout
    assert json.loads((out / "run.json").read_text())["status"] == "complete"
    assert json.loads((out / "summary.json").read_text())["peak_stress_Pa"] > 0


def test_outputs_follow_the_users_umask(tmp_path):
    """Files cdem writes (atomic writes of text, JSON and figures) get 0666 less the umask, not mkstemp's 0600,
    so that a group can read results where the umask lets it (0027 here: rw-r-----)."""
    import subprocess
    import sys

    code = (
        "import os, sys\n"
        "from cdem.io import write_json, write_text\n"
        "out = sys.argv[1]\n"
        "write_text(os.path.join(out, 'a.md'), 'x')\n"
        "write_json(os.path.join(out, 'b.json'), {'a': 1})\n"
    )
    res = subprocess.run(
        [sys.executable, "-c", code, str(tmp_path)],
        capture_output=True,
        text=True,
        preexec_fn=lambda: __import__("os").umask(0o027),
        timeout=120,
    )
    assert res.returncode == 0, res.stderr
    assert {p.name: p.stat().st_mode & 0o777 for p in tmp_path.iterdir()} == {"a.md": 0o640, "b.json": 0o640}
