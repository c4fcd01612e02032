"""`cdem submit`: the Slurm batch script, and a real run of it on a single-node Slurm, stopped at a
checkpoint by the time-limit signal, requeued and resumed to the end."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import time

import pytest
from conftest import DATA
from slurm_cluster import SlurmUnavailable, job_field, single_node_slurm

from cdem.cli import main
from cdem.errors import CdemError
from cdem.submit import BatchJob, margin_seconds, parse_time, slurm_time, write_script


@pytest.mark.parametrize(
    "text, minutes",
    [("00:05", 5), ("12:00", 720), ("1:30", 90), ("45", 45), ("02:00:30", 121), ("1-00", 1440), ("2-12:30", 3630)],
)
def test_time_limits_read_as_hours_and_minutes(text, minutes):
    assert parse_time(text) == minutes


@pytest.mark.parametrize("text", ["", "0", "1:60", "ab", "1-2:3:4:5", "400-00"])
def test_bad_time_limits_are_refused_with_the_forms_allowed(text):
    with pytest.raises(CdemError, match="--time"):
        parse_time(text)


def test_slurm_time_and_margin():
    assert slurm_time(90) == "0-01:30:00" and slurm_time(3630) == "2-12:30:00"
    assert margin_seconds(5) == 60 and margin_seconds(60) == 360 and margin_seconds(24 * 60) == 600


def test_the_script_asks_for_the_ranks_requeues_and_resumes(tmp_path):
    out = tmp_path / "run"
    job = BatchJob(
        DATA / "ucs_tiny.toml", out, nodes=4, tasks_per_node=64, minutes=12 * 60, partition="compute", account="proj-1"
    )
    path = write_script(job)
    text = path.read_text()
    assert path == out / "submit.slurm" and os.access(path, os.X_OK)
    for directive in (
        "--nodes=4",
        "--ntasks-per-node=64",
        "--cpus-per-task=1",
        "--time=0-12:00:00",
        "--partition=compute",
        "--account=proj-1",
        "--requeue",
        "--signal=B:USR1@600",
        f"--output={out}/slurm-%j.out",
        "--open-mode=append",
    ):
        assert f"#SBATCH {directive}\n" in text, directive
    run_line = next(line for line in text.splitlines() if "cdem.cli run" in line and "--resume" in line)
    assert '"$MPIEXEC" -n "$SLURM_NTASKS" "$PYTHON" -m cdem.cli run' in run_line
    assert run_line.rstrip().endswith("--resume --no-progress &") and f"--out {out}" in run_line
    assert f"PYTHON={sys.executable}" in text and "scontrol requeue" in text and "trap on_usr1 USR1" in text
    # the specimen is packed first on the case's packing.ranks (not on the job's 256), then loaded on all
    pack_line = next(line for line in text.splitlines() if "--specimen-only" in line)
    assert pack_line.startswith('"$PYTHON" -m cdem.cli run') and pack_line.endswith("--no-progress || exit $?")
    assert "--ranks" not in pack_line and text.index("--specimen-only") < text.index("--resume")
    assert subprocess.run(["bash", "-n", str(path)]).returncode == 0


@pytest.mark.parametrize("case", ["ucs_small_liggghts.toml", "ucs_small.toml"])
def test_the_packing_runs_first_whatever_the_engine(tmp_path, case):
    job = BatchJob(DATA.parent.parent / "cases" / case, tmp_path / "run", 2, 8, 60)
    text = job.script()
    assert "--specimen-only --no-progress || exit $?" in text
    assert text.index("--specimen-only") < text.index("--resume")


def test_bad_submit_arguments_are_refused_before_anything_is_written(tmp_path, capsys):
    out = tmp_path / "run"
    assert (
        main(
            [
                "submit",
                str(DATA / "ucs_tiny.toml"),
                "--nodes",
                "1",
                "--tasks-per-node",
                "2",
                "--time",
                "7:75",
                "--out",
                str(out),
            ]
        )
        == 1
    )
    assert "--time '7:75'" in capsys.readouterr().err and not out.exists()
    assert (
        main(
            [
                "submit",
                str(DATA / "ucs_tiny.toml"),
                "--nodes",
                "1",
                "--tasks-per-node",
                "2",
                "--time",
                "10",
                "--partition",
                "a;rm -rf",
                "--out",
                str(out),
            ]
        )
        == 1
    )
    assert "--partition" in capsys.readouterr().err and not out.exists()


def test_now_without_slurm_says_where_the_script_is(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("PATH", str(tmp_path))  # no sbatch on the PATH
    out = tmp_path / "run"
    assert (
        main(
            [
                "submit",
                str(DATA / "ucs_tiny.toml"),
                "--nodes",
                "1",
                "--tasks-per-node",
                "2",
                "--time",
                "10",
                "--out",
                str(out),
                "--now",
            ]
        )
        == 1
    )
    assert f"sbatch not found on this machine: submit {out}/submit.slurm" in capsys.readouterr().err
    assert (out / "submit.slurm").exists()


@pytest.fixture(scope="module")
def slurm(tmp_path_factory):
    try:
        with single_node_slurm(tmp_path_factory.mktemp("slurm")) as env:
            yield env
    except SlurmUnavailable as exc:
        if os.environ.get("CI") and os.geteuid() == 0 and shutil.which("apt-get"):
            pytest.fail(f"root with apt-get: the test's own Slurm should install and start here ({exc})")
        pytest.skip(str(exc))  # no root or no apt: Slurm cannot be set up by a test


def _wait(what, ready, timeout):
    t0 = time.time()
    while not ready():
        assert time.time() - t0 < timeout, f"timed out waiting for {what}"
        time.sleep(0.5)


def test_slurm_reads_the_quoted_directives_as_written(slurm, tmp_path):
    """A run folder with a space, quotes, '$' and '#': Slurm's own parser of the #SBATCH lines gets the path
    (the job is held, so nothing runs)."""
    out = tmp_path / "a b'c\"d $HOME #e" / "run"
    path = write_script(BatchJob(DATA / "ucs_tiny.toml", out, 1, 2, 90, partition="debug"))
    res = subprocess.run(["sbatch", "--parsable", "--hold", str(path)], env=slurm, capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    job = res.stdout.strip()
    try:
        show = subprocess.run(["scontrol", "show", "job", job], env=slurm, capture_output=True, text=True).stdout
    finally:
        subprocess.run(["scancel", job], env=slurm)
    assert f"StdOut={out}/slurm-{job}.out\n" in show, show
    assert job_field(slurm, job, "JobName") == "cdem-ucs_tiny" and job_field(slurm, job, "TimeLimit") == "01:30:00"


def test_a_folder_whose_job_is_still_queued_is_not_submitted_again(slurm, tmp_path, monkeypatch):
    """The job id `cdem submit --now` records is asked of Slurm before the folder is written again: a held
    (pending) job refuses a second submit; once cancelled, the folder takes a new script."""
    from cdem.submit import record_job

    for key, value in slurm.items():
        monkeypatch.setenv(key, value)
    out = tmp_path / "run"
    path = write_script(BatchJob(DATA / "ucs_tiny.toml", out, 1, 2, 10))
    res = subprocess.run(["sbatch", "--parsable", "--hold", str(path)], env=slurm, capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    job = res.stdout.strip()
    record_job(out, job)
    again = [
        "submit",
        str(DATA / "ucs_tiny.toml"),
        "--nodes",
        "1",
        "--tasks-per-node",
        "2",
        "--time",
        "10",
        "--out",
        str(out),
    ]
    try:
        with pytest.raises(CdemError, match=f"job {job}, which cdem submit sent for this folder, is PENDING"):
            write_script(BatchJob(DATA / "ucs_tiny.toml", out, 1, 2, 10))
        assert main(again) == 1
    finally:
        subprocess.run(["scancel", job], env=slurm)
    _wait(
        "the job to leave the queue",
        lambda: (
            subprocess.run(["squeue", "-h", "-j", job], env=slurm, capture_output=True, text=True).stdout.strip() == ""
        ),
        60,
    )
    assert main(again) == 0


@pytest.mark.engine
@pytest.mark.two_ranks
def test_a_submitted_run_is_stopped_at_a_checkpoint_requeued_and_resumed(
    slurm, tiny_run, copy_case, tmp_path, monkeypatch
):
    case = copy_case(
        DATA / "ucs_tiny.toml", tmp_path, {"dump_every = 4000": "dump_every = 4000\ncheckpoint_every = 2000"}
    )
    out = tmp_path / "run"
    out.mkdir()
    shutil.copytree(tiny_run.out / "specimen", out / "specimen")  # same specimen hash: only the loading runs
    for key, value in slurm.items():
        monkeypatch.setenv(key, value)
    res = subprocess.run(
        [
            sys.executable,
            "-m",
            "cdem.cli",
            "submit",
            str(case),
            "--nodes",
            "1",
            "--tasks-per-node",
            "2",
            "--time",
            "00:10",
            "--out",
            str(out),
            "--now",
        ],
        capture_output=True,
        text=True,
        env=slurm,
    )
    assert res.returncode == 0, res.stderr
    job = res.stdout.split("submitted: job ")[1].split()[0]
    _wait("the first checkpoint", lambda: any((out / "checkpoint").glob("step*/state.json")), 240)
    # what Slurm does MARGIN seconds before the time limit (--signal=B:USR1@MARGIN), now
    subprocess.run(["scancel", "--signal=USR1", "--batch", job], env=slurm, check=True)
    _wait("the requeue", lambda: job_field(slurm, job, "Restarts") == "1", 120)
    # the requeued job starts again once its old credential has expired (10 s here, see slurm_cluster)
    _wait("the end of the job", lambda: job_field(slurm, job, "JobState") in ("COMPLETED", "FAILED", "CANCELLED"), 300)
    log = (out / f"slurm-{job}.out").read_text()
    assert job_field(slurm, job, "JobState") == "COMPLETED", log
    assert "time limit near, stopping at a checkpoint" in log and "requeued at" in log and "restart 1" in log
    assert "resuming from the checkpoint at step" in log
    summary = json.loads((out / "summary.json").read_text())
    assert summary["ranks"] == 2 and summary["stop_reason"] == "stop_fraction" and summary["softened"]
    steps = [int(line.split(",")[0]) for line in (out / "history.csv").read_text().splitlines()[1:]]
    resumed_at = int(log.split("resuming from the checkpoint at step ")[1].split()[0])
    assert steps == sorted(set(steps)) and steps[0] < resumed_at < steps[-1]  # one history across the restart


@pytest.mark.engine
@pytest.mark.two_ranks
def test_a_study_runs_on_dask_jobqueue_workers_in_slurm_jobs(slurm, tiny_run, tmp_path, monkeypatch):
    """--scheduler slurm: dask-jobqueue submits the worker as a Slurm job; the run it gets is the case
    itself, so it must give the session's tiny run to the last digit."""
    import dask

    from cdem.sweep import sweep

    for key, value in slurm.items():
        monkeypatch.setenv(key, value)  # sbatch and scancel of dask-jobqueue find the test's Slurm
    out = tmp_path / "study"
    (out / "ucs_tiny_000").mkdir(parents=True)
    shutil.copytree(tiny_run.out / "specimen", out / "ucs_tiny_000" / "specimen")
    config = {
        "jobqueue.slurm.memory": "1GB",
        "jobqueue.slurm.walltime": "00:10:00",
        "jobqueue.slurm.log-directory": str(tmp_path / "worker-logs"),
    }
    with dask.config.set(config):
        rows = sweep(str(DATA / "ucs_tiny.toml"), [], str(out), jobs=1, progress=False, seeds=1, scheduler="slurm")
    assert rows[0]["status"] == "complete", rows
    summary = json.loads((out / "ucs_tiny_000" / "summary.json").read_text())
    assert summary["peak_stress_Pa"] == tiny_run.summary["peak_stress_Pa"]
    assert summary["steps"] == tiny_run.summary["steps"]
    jobs = subprocess.run(["scontrol", "show", "jobs"], env=slurm, capture_output=True, text=True).stdout
    assert "JobName=dask-worker" in jobs, jobs  # the worker ran as a Slurm job
