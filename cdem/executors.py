"""Where the runs of a sweep, rate study or calibration go: this machine's processes or a Dask cluster.

Every run is one ``cdem run`` process (``--ranks RANKS`` when a run has several ranks); the
executor decides only where that process starts. The choices (``--scheduler``):

- ``local`` (default): a pool of ``jobs`` threads on this machine, each waiting on its own process.
- ``dask``: a ``dask.distributed.LocalCluster`` of ``jobs`` single-threaded worker processes here.
- ``SCHEME://HOST:PORT`` (a Dask address; ``ADDRESS_FORM``): a running Dask scheduler; its workers must
  see the same files (a shared file system) and the same installation of the toolkit.
- ``slurm`` or ``pbs``: a ``dask-jobqueue`` cluster of ``jobs`` batch jobs, each one worker with
  ``ranks`` cores. Queue, memory, walltime and account come from dask-jobqueue's own configuration
  (``~/.config/dask/jobqueue.yaml``, section ``jobqueue.slurm`` or ``jobqueue.pbs``). When no batch job
  could be submitted (no ``sbatch``/``qsub``, or it refused every job) the study stops at once; when
  no worker has joined ``WORKER_WAIT_S`` seconds after the submission it stops too (and its batch jobs
  are cancelled): a queue that slow is better used by ``cdem submit`` or a later try.
"""

from __future__ import annotations

import asyncio
import contextlib
import ipaddress
import re
import shlex
import shutil
import threading
import time
from collections.abc import Iterator
from concurrent.futures import Executor, ThreadPoolExecutor

from cdem.bounded import first_line
from cdem.errors import CdemError

LOCAL = "local"
NAMED = (LOCAL, "dask", "slurm", "pbs")  # besides these, any Dask address
SCHEDULERS = (*NAMED, "tcp://HOST:PORT")
ADDRESS_FORM = (
    "SCHEME://HOST:PORT (SCHEME tcp, tls, ws, wss or ucx; HOST a name, an IPv4 or an [IPv6] address; PORT 1 to 65535)"
)
WORKER_WAIT_S = 600  # --scheduler slurm/pbs: how long to wait for the first worker before giving up
SUBMIT_TIMEOUT_S = 120  # --scheduler slurm/pbs: how long one batch submission (sbatch, qsub) may take
CONNECT_TIMEOUT_S = 30  # --scheduler ADDRESS: how long connecting to a Dask scheduler may take (+15 s)
_ADDRESS = re.compile(
    r"(?:tcp|tls|ws|wss|ucx)://"  # SCHEME://, then HOST: [IPv6] or a name / IPv4
    r"(\[[0-9A-Fa-f:.]{2,45}\]|[A-Za-z0-9](?:[A-Za-z0-9.-]{0,252}[A-Za-z0-9])?):([0-9]{1,5})"
)


def _is_address(text: str) -> bool:
    m = _ADDRESS.fullmatch(text)
    if not m or not 1 <= int(m.group(2)) <= 65535:
        return False
    host = m.group(1)
    if host.startswith("["):
        try:
            ipaddress.IPv6Address(host[1:-1])
        except ValueError:
            return False
    return ".." not in host


def check_scheduler(scheduler: str) -> str:
    """``scheduler`` if it is one the toolkit knows (else CdemError listing the allowed ones)."""
    if scheduler in NAMED or _is_address(scheduler):
        return scheduler
    raise CdemError(f"--scheduler: {scheduler!r} is none of {', '.join(NAMED)} nor a Dask address {ADDRESS_FORM}")


@contextlib.contextmanager
def executor(scheduler: str, jobs: int, ranks: int = 1) -> Iterator[Executor]:
    """A ``concurrent.futures.Executor`` running ``jobs`` runs at once on ``scheduler``; closed (and
    its cluster shut down) on leaving the block. ``slurm``/``pbs``: CdemError when no batch job could be
    submitted, or when no worker has joined within ``WORKER_WAIT_S`` seconds."""
    check_scheduler(scheduler)
    if scheduler == LOCAL:
        with ThreadPoolExecutor(max_workers=jobs) as pool:
            yield pool
        return
    try:
        from distributed import Client, LocalCluster  # noqa: PLC0415  (only the Dask schedulers need it)
    except ImportError as exc:  # pragma: no cover - a declared dependency
        raise CdemError(f"--scheduler {scheduler}: dask.distributed is not installed ({exc})") from None
    with contextlib.ExitStack() as stack:
        if scheduler == "dask":
            # processes, not threads: each worker is its own interpreter, as on a cluster
            cluster = stack.enter_context(
                LocalCluster(n_workers=jobs, threads_per_worker=1, processes=True, dashboard_address=None)
            )
            client = stack.enter_context(Client(cluster))
        elif scheduler in ("slurm", "pbs"):
            failures: list[str] = []
            cluster = stack.enter_context(_jobqueue_cluster(scheduler, ranks, failures))
            cluster.scale(jobs=jobs)
            client = stack.enter_context(Client(cluster))
            _wait_for_a_worker(scheduler, client, jobs, failures)
        else:
            client = stack.enter_context(_connect(Client, scheduler))
        yield client.get_executor(pure=False)


def _connect(client_cls, address: str):
    """A client of the Dask scheduler at ``address``, given up after CONNECT_TIMEOUT_S: the connection is
    made in a daemon thread, because a listener that is not Dask's may accept and then never answer."""
    result: dict = {}

    def connect() -> None:
        try:
            result["client"] = client_cls(address, timeout=f"{CONNECT_TIMEOUT_S}s")
        except BaseException as exc:  # noqa: BLE001  (any failure is the same answer: no Dask scheduler there)
            result["error"] = exc

    thread = threading.Thread(target=connect, daemon=True)
    thread.start()
    thread.join(CONNECT_TIMEOUT_S + 15)
    if "client" in result:
        return result["client"]
    why = first_line(result["error"]) if "error" in result else f"no answer within {CONNECT_TIMEOUT_S + 15} s"
    raise CdemError(f"--scheduler {address}: no Dask scheduler answers there ({why})")


def _wait_for_a_worker(kind: str, client, jobs: int, failures: list[str]) -> None:
    """Return once a worker has joined; CdemError when all ``jobs`` submissions failed, or after
    ``WORKER_WAIT_S`` seconds without a worker (the batch jobs are then cancelled as the cluster closes)."""
    t0 = time.monotonic()
    while not client.nthreads():
        if len(failures) >= jobs:
            raise CdemError(
                f"--scheduler {kind}: the batch job of no worker could be submitted "
                f"({failures[-1]}); check dask-jobqueue's jobqueue.{kind} settings"
            )
        if time.monotonic() - t0 > WORKER_WAIT_S:
            raise CdemError(
                f"--scheduler {kind}: no worker joined within WORKER_WAIT_S = {WORKER_WAIT_S} s of "
                f"submitting {jobs} batch job(s) (still queued, or they failed to start: see their logs); "
                "gave up and cancelled them"
            )
        time.sleep(0.5)


def _reason(exc: Exception) -> str:
    """One line of why a batch job's submission failed (dask-jobqueue raises the command's whole output)."""
    text = str(exc)
    if "stderr:" in text:
        text = text.split("stderr:", 1)[1]
    lines = [line.strip() for line in text.splitlines() if line.strip()]
    return "; ".join(lines)[:300] or type(exc).__name__


def _jobqueue_cluster(kind: str, ranks: int, failures: list[str]):
    """A dask-jobqueue cluster whose every job is one worker with ``ranks`` cores (one run at a time);
    why a job's submission failed lands in ``failures`` (one line each)."""
    try:
        import dask_jobqueue  # noqa: PLC0415  (only --scheduler slurm/pbs needs it)
        from distributed.core import Status  # noqa: PLC0415
    except ImportError as exc:  # pragma: no cover - a declared dependency
        raise CdemError(f"--scheduler {kind}: dask-jobqueue is not installed ({exc})") from None
    cls = {"slurm": dask_jobqueue.SLURMCluster, "pbs": dask_jobqueue.PBSCluster}[kind]
    command = shlex.split(cls.job_cls.submit_command or "")[:1]
    if command and shutil.which(command[0]) is None:
        raise CdemError(
            f"--scheduler {kind}: {command[0]} not found on this machine: run the study where {kind} "
            "jobs can be submitted"
        )

    class RecordedJob(cls.job_cls):
        def __await__(self):  # distributed's ProcessInterface.__await__, less the exception it would log
            async def submit():
                async with self.lock:
                    if self.status == Status.created:
                        try:  # the batch submission (sbatch / qsub), bounded
                            await asyncio.wait_for(self.start(), SUBMIT_TIMEOUT_S)
                        except TimeoutError:
                            failures.append(
                                f"{command[0] if command else 'the submission'} gave no answer within "
                                f"SUBMIT_TIMEOUT_S = {SUBMIT_TIMEOUT_S} s"
                            )
                            self.status = Status.failed
                        except Exception as exc:  # reported by the executor, which stops the study
                            failures.append(_reason(exc))
                            self.status = Status.failed  # what the cluster's close expects of it
                return self

            return submit().__await__()

    try:
        return cls(cores=ranks, processes=1, job_cls=RecordedJob)
    except ValueError as exc:  # e.g. no memory given in the configuration
        reason = " ".join(str(exc).split())
        raise CdemError(
            f"--scheduler {kind}: {reason} (set it in ~/.config/dask/jobqueue.yaml, section jobqueue.{kind})"
        ) from None


__all__ = ["executor", "check_scheduler", "SCHEDULERS", "LOCAL", "WORKER_WAIT_S", "ADDRESS_FORM"]
