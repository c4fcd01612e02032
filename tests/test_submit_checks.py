"""`cdem submit`'s refusals: the folder it writes is cdem's, nothing from the command line becomes a line of
the batch script, no file that cdem did not write is overwritten, and sbatch's answer is checked."""

from __future__ import annotations

import json
import os
import shlex
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import DATA

from cdem import folder, submit
from cdem.cli import main
from cdem.errors import CdemError
from cdem.submit import BatchJob, parse_time, sbatch, write_script

CASE = DATA / "ucs_tiny.toml"
ARGS = ["--nodes", "1", "--tasks-per-node", "2", "--time", "10"]


def _submit(capsys, *extra: str, case: Path | str = CASE) -> tuple[int, str]:
    """`cdem submit` in this process: its exit code and its one error line (stderr)."""
    rc = main(["submit", str(case), *ARGS, *extra])
    err = capsys.readouterr().err
    assert "Traceback" not in err and len(err.strip().splitlines()) <= 1, err
    return rc, err.strip()


# ---- 1. the folder is cdem's: the job's own `cdem run --resume` accepts it ----------------------------


def test_a_submitted_folder_is_cdems_with_its_script_and_slurm_logs(tmp_path):
    out = tmp_path / "run"
    write_script(BatchJob(CASE, out, 1, 2, 10))
    (out / "slurm-4711.out").write_text("cdem submit: start\n")  # what Slurm writes before `cdem run` starts
    assert folder.is_cdem_folder(out) and folder.foreign_entries(out) == []
    folder.check_writable(out, CASE)  # what `cdem run --out RUN --resume` checks first
    folder.check_removable(out, CASE)  # and `--force`, which leaves the job's script, record and log
    folder.clear(out)
    assert sorted(p.name for p in out.iterdir()) == ["slurm-4711.out", "submit.json", "submit.slurm"]
    assert json.loads((out / "submit.json").read_text())["toolkit"] == folder.TOOLKIT


def test_a_folder_of_other_files_is_still_refused(tmp_path, capsys):
    out = tmp_path / "mine"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    (out / "slurm-1.out").write_text("not cdem's: no marker here")
    rc, err = _submit(capsys, "--out", str(out))
    assert rc == 1 and "holds files cdem did not write" in err
    assert sorted(p.name for p in out.iterdir()) == ["notes.txt", "slurm-1.out"]


def test_a_folder_whose_run_is_going_on_is_refused(tmp_path, capsys):
    out = tmp_path / "run"
    lock = folder.FolderLock(out)
    assert lock.acquire()
    try:  # another process holds the lock: a run is going on here
        res = subprocess.run(
            [sys.executable, "-m", "cdem.cli", "submit", str(CASE), *ARGS, "--out", str(out)],
            capture_output=True,
            text=True,
        )
    finally:
        lock.release()
    assert res.returncode == 1 and "a cdem run is going on in this folder" in res.stderr, res.stderr
    assert not (out / "submit.slurm").exists() and not (out / "submit.json").exists()
    # run.json says 'running' (the run may be on another node, where this machine cannot see its lock)
    (out / "run.json").write_text(json.dumps({"toolkit": folder.TOOLKIT, "status": "running", "started": "x"}))
    rc, err = _submit(capsys, "--out", str(out))
    assert rc == 1 and "run.json says a run is going on" in err and not (out / "submit.slurm").exists()


# ---- 2. nothing from the command line becomes a line of the script ----------------------------------


@pytest.mark.parametrize("option", ["--out", "case"])
@pytest.mark.parametrize("char", ["\n", "\r", "\x1b", "\x7f", "\t"])
def test_a_control_character_in_a_path_is_refused(tmp_path, capsys, option, char):
    out = tmp_path / f"x{char}touch {tmp_path}/PWNED{char}#SBATCH --uid=0"
    case = CASE
    if option == "case":
        case = tmp_path / f"a{char}touch PWNED{char}.toml"
        case.write_text(CASE.read_text())
        out = tmp_path / "run"
    rc, err = _submit(capsys, "--out", str(out), "--script", str(tmp_path / "job.slurm"), case=case)
    assert rc == 1 and f"U+{ord(char):04X}" in err and ("case file" if option == "case" else "--out") in err
    assert not (tmp_path / "job.slurm").exists() and not out.exists()


@pytest.mark.parametrize("flag", ["--partition", "--account"])
@pytest.mark.parametrize("value", ["compute\n", "a\nb", "a b", "a;b", ""])
def test_partition_and_account_are_names_and_nothing_else(tmp_path, capsys, flag, value):
    rc, err = _submit(capsys, flag, value, "--out", str(tmp_path / "run"))
    assert rc == 1 and flag in err and not (tmp_path / "run").exists()


def test_the_script_is_built_from_quoted_values(tmp_path):
    """A folder and a case file with spaces, quotes, '$', '#' and '%': bash and Slurm read the same paths."""
    odd = tmp_path / "a b'c\"d $HOME #e %j"
    odd.mkdir()
    case = odd / "my case's.toml"
    case.write_text(CASE.read_text())
    out = odd / "run 1"
    text = write_script(BatchJob(case, out, 1, 2, 10)).read_text()
    assert subprocess.run(["bash", "-n", str(out / "submit.slurm")]).returncode == 0
    run_line = next(line for line in text.splitlines() if "cdem.cli run" in line)
    argv = shlex.split(run_line.rstrip(" &"))
    assert argv[argv.index("run") + 1] == str(case) and argv[argv.index("--out") + 1] == str(out)
    directives = [shlex.split(line)[1] for line in text.splitlines() if line.startswith("#SBATCH ")]
    # '%' is Slurm's replacement symbol: the folder's own '%' is written '%%'
    assert f"--output={str(out).replace('%', '%%')}/slurm-%j.out" in directives
    comments = [line for line in text.splitlines() if line.startswith("#")]
    assert all(
        not line.startswith("#SBATCH") or line == f"#SBATCH {shlex.quote(shlex.split(line)[1])}" for line in comments
    )


def test_a_backslash_in_the_run_folder_is_refused(tmp_path, capsys):
    rc, err = _submit(capsys, "--out", str(tmp_path / "a\\b"))
    assert rc == 1 and "--out" in err and "backslash" in err


@pytest.mark.parametrize(
    "text, minutes",
    [
        ("1-2:3:4", 1564),
        ("1-23:59:59", 2880),
        ("0-00:04:30", 5),
        ("90", 90),
        ("00:59:59", 60),
        ("3-00", 4320),
        ("5", 5),
    ],
)
def test_every_slurm_form_with_a_day_part_reads(text, minutes):
    assert parse_time(text) == minutes


@pytest.mark.parametrize(
    "text",
    [
        "1-99",
        "1-24",
        "1-24:00",
        "1-2:60",
        "1-2:3:60",
        "1:2:3:4",
        "1-2:3:4:5",
        "10\n",
        " 10",
        "10 ",
        "\uff11\uff10",
        "-5",
        "1-",
        ":30",
        "5:",
        "1:075",
        "1",
        "4",
        "00:00:30",
        "0-00:00:59",
    ],
)  # too short for the stop before the limit
def test_times_slurm_would_misread_are_refused(text):
    with pytest.raises(CdemError, match="--time") as err:
        parse_time(text)
    assert "\n" not in str(err.value)


def test_the_header_states_that_the_paths_are_absolute(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    text = BatchJob(Path(os.path.relpath(CASE, tmp_path)), Path("run"), 1, 2, 10).script()
    header = [line for line in text.splitlines()[:8] if line.startswith("# ")]
    assert any("absolute paths" in line for line in header), header
    assert f"--out {tmp_path / 'run'} " in text and f" run {CASE} " in text  # relative paths are made absolute


# ---- 3. no file that cdem did not write is overwritten ----------------------------------------------


def test_the_case_file_is_never_the_script(tmp_path, capsys):
    case = tmp_path / "case.toml"
    case.write_text(CASE.read_text())
    os.link(case, tmp_path / "same.toml")
    for script in (case, tmp_path / "same.toml"):
        rc, err = _submit(capsys, "--out", str(tmp_path / "run"), "--script", str(script), case=case)
        assert rc == 1 and "--script" in err and "is the case file" in err
    assert case.read_text() == CASE.read_text() and not os.access(case, os.X_OK)


def test_only_cdems_own_script_is_overwritten(tmp_path, capsys):
    mine = tmp_path / "job.sh"
    mine.write_text("#!/bin/bash\necho my own job\n")
    rc, err = _submit(capsys, "--out", str(tmp_path / "run"), "--script", str(mine))
    assert rc == 1 and "not written by cdem submit" in err and mine.read_text() == "#!/bin/bash\necho my own job\n"
    ours = tmp_path / "ours.slurm"
    assert _submit(capsys, "--out", str(tmp_path / "run"), "--script", str(ours))[0] == 0
    assert ours.read_text().splitlines()[1] == submit.MARKER
    rc, _ = _submit(capsys, "--out", str(tmp_path / "run"), "--script", str(ours), "--time", "20")
    assert rc == 0 and "#SBATCH --time=0-00:20:00" in ours.read_text()


def test_files_and_folders_in_each_others_place_give_one_line(tmp_path, capsys):
    a_file = tmp_path / "notes.txt"
    a_file.write_text("mine")
    for extra, words in (
        (["--out", str(a_file)], "exists and is not a folder"),
        (["--out", str(a_file / "run")], "is a file, not a folder"),
        (["--out", str(tmp_path / "run"), "--script", str(tmp_path)], "is a folder"),
        (["--out", str(tmp_path / "run"), "--script", str(a_file / "x.slurm")], "is a file, not a folder"),
        (["--out", str(tmp_path / "run"), "--script", str(tmp_path / "run" / "job.sh")], "inside the run folder"),
    ):
        rc, err = _submit(capsys, *extra)
        assert rc == 1 and words in err, (extra, err)
    assert a_file.read_text() == "mine" and not (tmp_path / "run").exists()


# ---- 4. sbatch's answer ----------------------------------------------------------------------------


def _fake_sbatch(tmp_path: Path, monkeypatch, body: str) -> None:
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir(exist_ok=True)
    exe = bin_dir / "sbatch"
    exe.write_text(f"#!/bin/sh\n{body}\n")
    exe.chmod(0o755)
    monkeypatch.setenv("PATH", f"{bin_dir}{os.pathsep}{os.environ['PATH']}")


@pytest.mark.parametrize("body", ["exit 0", "echo", "echo 'Submitted batch job'", "echo abc"])
def test_no_job_id_from_sbatch_is_a_failure(tmp_path, monkeypatch, capsys, body):
    _fake_sbatch(tmp_path, monkeypatch, body)
    rc, err = _submit(capsys, "--out", str(tmp_path / "run"), "--now")
    assert rc == 1 and "no job id" in err and "squeue" in err
    assert "submitted: job" not in capsys.readouterr().out


def test_sbatch_job_id_and_its_refusal(tmp_path, monkeypatch, capsys):
    _fake_sbatch(tmp_path, monkeypatch, "echo '4711;cluster'")
    assert sbatch(tmp_path / "x.slurm") == "4711"
    _fake_sbatch(tmp_path, monkeypatch, "echo 'sbatch: error: invalid partition' >&2\necho 'second line' >&2\nexit 1")
    rc, err = _submit(capsys, "--out", str(tmp_path / "run"), "--now")
    assert rc == 1 and "sbatch: error: invalid partition; second line" in err


@pytest.mark.parametrize("char", ["\x9b", "\x85", "\u2028", "\x7f"])
def test_c1_controls_and_line_separators_are_refused_in_paths(tmp_path, capsys, char):
    """A terminal reads U+009B as CSI and U+0085 as a line break; Python's splitlines breaks at U+2028."""
    out = tmp_path / f"run{char}x"
    rc, err = _submit(capsys, "--out", str(out))
    assert rc == 1 and f"U+{ord(char):04X}" in err and not out.exists()
