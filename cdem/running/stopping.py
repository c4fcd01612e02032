"""How cdem stops on a signal, and the MPI job it starts itself (``--ranks N``) with the signals passed on.

A Ctrl-C in a terminal, a ``timeout``, a batch system or a parent script sends SIGINT, SIGTERM or SIGHUP
to ``cdem``, to its process group, or to both. Left alone, a signal to ``cdem`` alone would leave the
ranks running orphaned, and a signal that ends ``cdem`` while it waits would kill ``mpiexec`` and the
ranks before they checkpoint. So ``mpiexec`` runs in a session of its own, out of the terminal's reach,
and ``cdem`` passes every such signal on to it as SIGUSR1, which MPICH's launcher forwards to every rank
unchanged: the first asks the ranks to finish their chunk, write the checkpoint and stop, the second to
stop at once, and a third kills the job. Should ``cdem`` die without a word (SIGKILL), the kernel sends
``mpiexec`` SIGUSR1 in its name (``PR_SET_PDEATHSIG``), so no rank outlives the command.
"""

from __future__ import annotations

import ctypes
import os
import signal
import subprocess
import threading

from cdem.running.bars import COLUMNS_ENV, terminal_columns

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)  # what a user or a batch system sends
RANK_STOP_SIGNAL = signal.SIGUSR1  # what MPICH's mpiexec forwards to every rank as it is
PR_SET_PDEATHSIG = 1  # linux/prctl.h
INTERRUPTED_EXIT = 130  # the exit code of a cdem command stopped by a signal (128 + SIGINT, as shells use)
JOB_ENV = "CDEM_JOB"  # set for the ranks of a job cdem started: the starting process reports the outcome


def _stop_with_parent() -> None:  # pragma: no cover  (runs in the child between fork and exec)
    """In the child: SIGUSR1 when the parent dies, so that the ranks stop at a checkpoint then too."""
    try:
        ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, int(RANK_STOP_SIGNAL), 0, 0, 0)
    except (OSError, AttributeError):
        pass  # not Linux: the job then outlives a parent killed with SIGKILL


class Job:
    """``mpiexec`` running ``cmd`` in its own session; ``signals`` counts what was passed on to it."""

    def __init__(self, cmd: list[str], stdout=None):
        env = {**os.environ, JOB_ENV: "1"}
        columns = terminal_columns()
        if columns is not None:  # the ranks write through mpiexec's pipes: tell them the terminal's width
            env[COLUMNS_ENV] = str(columns)
        self.proc = subprocess.Popen(cmd, stdout=stdout, env=env, start_new_session=True, preexec_fn=_stop_with_parent)
        self.signals = 0

    def pass_on(self, signum: int, frame=None) -> None:
        """A signal handler: the first two stop signals go to every rank (stop after the chunk, stop now),
        a third kills the job."""
        self.signals += 1
        if self.proc.poll() is not None:
            return
        if self.signals <= 2:
            self.proc.send_signal(RANK_STOP_SIGNAL)
        else:
            os.killpg(self.proc.pid, signal.SIGKILL)

    def wait(self) -> int:
        """The job's exit code, with the stop signals passed on while it runs (from the main thread only:
        elsewhere Python cannot take signals, and a signal ends the process as it would without cdem)."""
        if threading.current_thread() is not threading.main_thread():
            return self.proc.wait()
        old = {sig: signal.signal(sig, self.pass_on) for sig in STOP_SIGNALS}
        try:
            return self.proc.wait()
        finally:
            for sig, handler in old.items():
                signal.signal(sig, handler)
            if self.proc.poll() is None:  # an exception of our own while waiting: no job is left behind
                os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait()


def run_job(cmd: list[str], stdout=None) -> tuple[int, int]:
    """Run the MPI job ``cmd`` to its end; (exit code, stop signals that reached cdem meanwhile)."""
    job = Job(cmd, stdout)
    rc = job.wait()
    return rc, job.signals


def started_by_cdem() -> bool:
    """True in a rank of a job that cdem started: that process reports the outcome, not rank 0."""
    return os.environ.get(JOB_ENV) == "1"


def stop_signals_interrupt() -> None:
    """SIGTERM (and SIGHUP, and a rank's SIGUSR1) raise KeyboardInterrupt as SIGINT does, so that whatever
    cdem is doing stops the same clean way (run.json marked, no half-written file) whichever signal came.
    The loading installs its own handlers on top (stop after the chunk, with a checkpoint)."""
    if threading.current_thread() is not threading.main_thread():
        return

    def interrupt(signum, frame):
        raise KeyboardInterrupt

    for sig in (signal.SIGTERM, signal.SIGHUP, RANK_STOP_SIGNAL):
        if signal.getsignal(sig) in (signal.SIG_DFL, None):
            signal.signal(sig, interrupt)


class DeferredStop:
    """Around a short step that must not be cut in half (the summary and run.json of a finished run): a stop
    signal that arrives meanwhile is held, and ``held`` lists it afterwards for the caller to act on."""

    def __init__(self):
        self.held: list[int] = []
        self.old: dict = {}

    def __enter__(self) -> DeferredStop:
        if threading.current_thread() is threading.main_thread():
            self.old = {
                sig: signal.signal(sig, lambda signum, frame: self.held.append(signum))
                for sig in (*STOP_SIGNALS, RANK_STOP_SIGNAL)
            }
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        for sig, handler in self.old.items():
            signal.signal(sig, handler)
