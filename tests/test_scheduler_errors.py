"""`--scheduler`: a malformed address is a one-line error, and `slurm` gives up (with an error) when no batch
job can be submitted or no worker comes, instead of waiting forever. dask-jobqueue runs a real Dask
scheduler here; `sbatch` and `scancel` are stand-ins on the PATH."""

from __future__ import annotations

import gc
import logging
import os
import time

import pytest

from cdem import executors
from cdem.cli import main
from cdem.errors import CdemError

BAD = [
    "tcp://",
    "tcp://host",
    "tcp://host:abc",
    "tcp://host:0",
    "tcp://host:65536",
    "foo://host:1",
    "://host:1",
    "tcp://[::1:8786",
    "tcp://[zz::1]:8786",
    "tcp://a..b:1",
    "tcp://host:1\n",
    "tcp://ho st:1",
    "tcp://host:1/x",
]


@pytest.mark.parametrize("address", BAD)
def test_a_malformed_address_is_refused_in_one_line(address):
    with pytest.raises(CdemError, match="SCHEME://HOST:PORT") as err:
        executors.check_scheduler(address)
    assert "\n" not in str(err.value)


@pytest.mark.parametrize(
    "address", ["tcp://127.0.0.1:8786", "tcp://node-1.cluster:8786", "tls://sched:1", "tcp://[::1]:8786", "ws://h:80"]
)
def test_dask_addresses_pass(address):
    assert executors.check_scheduler(address) == address


@pytest.mark.parametrize("address", ["tcp://host:abc", "foo://host:1", "tcp://"])
def test_the_cli_refuses_a_malformed_address_before_anything_runs(tmp_path, capsys, address):
    with pytest.raises(SystemExit) as code:
        main(
            [
                "sweep",
                "tests/data/ucs_tiny.toml",
                "--set",
                "bonds.cohesion=1e6",
                "--scheduler",
                address,
                "--out",
                str(tmp_path / "study"),
            ]
        )
    err = capsys.readouterr().err
    assert code.value.code == 2 and "argument --scheduler" in err and "Traceback" not in err
    assert not (tmp_path / "study").exists()


def test_the_executor_refuses_a_malformed_address(tmp_path):
    with pytest.raises(CdemError, match="--scheduler"), executors.executor("tcp://host:abc", 1):
        pass


@pytest.fixture
def jobqueue_config():
    import dask
    import dask_jobqueue  # noqa: F401  (its defaults join dask's configuration before the block, and stay after it)

    with dask.config.set({"jobqueue.slurm.memory": "1GB", "jobqueue.slurm.walltime": "00:10:00"}):
        yield


def _stand_ins(tmp_path, monkeypatch, sbatch: str | None) -> None:
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    for name, body in (("sbatch", sbatch), ("scancel", "exit 0")):
        if body is not None:
            (bin_dir / name).write_text(f"#!/bin/sh\n{body}\n")
            (bin_dir / name).chmod(0o755)
    path = str(bin_dir) if sbatch is None else f"{bin_dir}{os.pathsep}{os.environ['PATH']}"
    monkeypatch.setenv("PATH", path)


def _slurm_error(jobs: int = 2) -> tuple[str, float]:
    t0 = time.monotonic()
    with pytest.raises(CdemError) as err, executors.executor("slurm", jobs):
        pass
    return str(err.value), time.monotonic() - t0


def test_slurm_stops_when_sbatch_refuses_the_jobs(tmp_path, monkeypatch, capfd, caplog, jobqueue_config):
    _stand_ins(tmp_path, monkeypatch, "echo 'sbatch: error: Batch job submission failed: Invalid account' >&2\nexit 1")
    message, took = _slurm_error()
    assert "--scheduler slurm" in message and "Invalid account" in message and "\n" not in message
    assert took < 60  # not WORKER_WAIT_S: a refused submission is known at once
    gc.collect()  # a task whose exception nobody retrieved is logged when it is collected
    assert "Traceback" not in capfd.readouterr().err
    assert [r.getMessage() for r in caplog.records if r.levelno >= logging.ERROR] == []


def test_slurm_stops_when_there_is_no_sbatch(tmp_path, monkeypatch, jobqueue_config):
    _stand_ins(tmp_path, monkeypatch, None)
    message, _ = _slurm_error()
    assert "sbatch not found" in message


def test_slurm_gives_up_when_no_worker_comes(tmp_path, monkeypatch, capfd, jobqueue_config):
    _stand_ins(tmp_path, monkeypatch, "echo 'Submitted batch job 42'")  # queued, but never runs
    monkeypatch.setattr(executors, "WORKER_WAIT_S", 2)
    message, took = _slurm_error()
    assert "no worker joined within WORKER_WAIT_S = 2 s" in message and 2 <= took < 60
    assert "Traceback" not in capfd.readouterr().err


def test_the_wait_is_stated_where_it_is_defined():
    assert executors.WORKER_WAIT_S > 0 and "WORKER_WAIT_S" in executors.__doc__
    assert "WORKER_WAIT_S" in executors.executor.__doc__


def test_slurm_stops_when_sbatch_never_answers(tmp_path, monkeypatch, capfd, jobqueue_config):
    _stand_ins(tmp_path, monkeypatch, "sleep 30")
    monkeypatch.setattr(executors, "SUBMIT_TIMEOUT_S", 2)
    message, took = _slurm_error()
    assert "sbatch gave no answer within SUBMIT_TIMEOUT_S = 2 s" in message and took < 60 and "\n" not in message


@pytest.mark.parametrize("reply", [b"", b"HTTP/1.0 200 OK\r\nContent-Length: 99999999999\r\n\r\n" + b"x" * 64])
def test_a_listener_that_is_no_dask_scheduler_is_an_error_in_bounded_time(monkeypatch, reply):
    """A port that accepts and then says nothing, or answers as a web server: one line, within the bound
    (not a hang, and not the out-of-memory of decoding a web page as Dask's frames)."""
    import socket
    import threading

    server = socket.socket()
    server.bind(("127.0.0.1", 0))
    server.listen(4)
    port = server.getsockname()[1]
    held = []

    def serve():
        while True:
            try:
                conn, _ = server.accept()
            except OSError:
                return
            held.append(conn)
            if reply:
                conn.sendall(reply)

    threading.Thread(target=serve, daemon=True).start()
    monkeypatch.setattr(executors, "CONNECT_TIMEOUT_S", 1)
    t0 = time.monotonic()
    try:
        with pytest.raises(CdemError) as err, executors.executor(f"tcp://127.0.0.1:{port}", 1):
            pass
    finally:
        server.close()
        for conn in held:
            conn.close()
    assert f"--scheduler tcp://127.0.0.1:{port}: no Dask scheduler answers there" in str(err.value)
    assert "\n" not in str(err.value) and time.monotonic() - t0 < 30
