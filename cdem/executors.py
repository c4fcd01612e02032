"""Where the runs of a sweep, rate study or calibration go: this machine's processes or a Dask cluster.

Every run is one ``cdem run`` process (under ``mpiexec -n RANKS`` when a run has several ranks); the
executor decides only where that process starts. The choices (``--scheduler``):

- ``local`` (default): a pool of ``jobs`` threads on this machine, each waiting on its own process.
- ``dask``: a ``dask.distributed.LocalCluster`` of ``jobs`` single-threaded worker processes here.
- ``tcp://HOST:PORT`` (any Dask address): a running Dask scheduler; its workers must see the same
  files (a shared file system) and the same installation of the toolkit.
- ``slurm`` or ``pbs``: a ``dask-jobqueue`` cluster of ``jobs`` batch jobs, each one worker with
  ``ranks`` cores. Queue, memory, walltime and account come from dask-jobqueue's own configuration
  (``~/.config/dask/jobqueue.yaml``, section ``jobqueue.slurm`` or ``jobqueue.pbs``).
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from concurrent.futures import Executor, ThreadPoolExecutor

from cdem.errors import CdemError

LOCAL = "local"
NAMED = (LOCAL, "dask", "slurm", "pbs")  # besides these, any Dask address
SCHEDULERS = (*NAMED, "tcp://HOST:PORT")


def check_scheduler(scheduler: str) -> str:
    """``scheduler`` if it is one the toolkit knows (else CdemError listing the allowed ones)."""
    if scheduler in NAMED or "://" in scheduler:
        return scheduler
    raise CdemError(f"--scheduler {scheduler!r}: expected one of {', '.join(SCHEDULERS)}")


@contextlib.contextmanager
def executor(scheduler: str, jobs: int, ranks: int = 1) -> Iterator[Executor]:
    """A ``concurrent.futures.Executor`` running ``jobs`` runs at once on ``scheduler``; closed (and
    its cluster shut down) on leaving the block."""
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
            cluster = stack.enter_context(LocalCluster(n_workers=jobs, threads_per_worker=1, processes=True,
                                                       dashboard_address=None))
            client = stack.enter_context(Client(cluster))
        elif scheduler in ("slurm", "pbs"):
            cluster = stack.enter_context(_jobqueue_cluster(scheduler, ranks))
            cluster.scale(jobs=jobs)
            client = stack.enter_context(Client(cluster))
        else:
            try:
                client = stack.enter_context(Client(scheduler, timeout="30s"))
            except OSError as exc:
                raise CdemError(f"--scheduler {scheduler}: no Dask scheduler answers there ({exc})") from None
        yield client.get_executor(pure=False)


def _jobqueue_cluster(kind: str, ranks: int):
    """A dask-jobqueue cluster whose every job is one worker with ``ranks`` cores (one run at a time)."""
    try:
        import dask_jobqueue  # noqa: PLC0415  (only --scheduler slurm/pbs needs it)
    except ImportError as exc:  # pragma: no cover - a declared dependency
        raise CdemError(f"--scheduler {kind}: dask-jobqueue is not installed ({exc})") from None
    cls = {"slurm": dask_jobqueue.SLURMCluster, "pbs": dask_jobqueue.PBSCluster}[kind]
    try:
        return cls(cores=ranks, processes=1)
    except ValueError as exc:  # e.g. no memory given in the configuration
        raise CdemError(f"--scheduler {kind}: {exc} (set it in ~/.config/dask/jobqueue.yaml, section "
                        f"jobqueue.{kind})") from None


__all__ = ["executor", "check_scheduler", "SCHEDULERS", "LOCAL"]
