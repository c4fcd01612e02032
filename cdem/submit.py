"""``cdem submit``: one big run as a Slurm batch job that checkpoints and resumes on requeue.

The script runs ``cdem run CASE --out RUN --resume`` under the wheel's ``mpiexec`` on every task of
the allocation (MPICH's launcher starts the ranks on every node through Slurm). ``--resume`` is
harmless on a fresh folder (the loading starts at step 0), so the first start and every restart run
the same line. ``MARGIN`` seconds before the time limit Slurm sends the batch shell ``USR1``
(``--signal=B:USR1@MARGIN``); the script then sends the run SIGTERM, the run finishes its chunk,
writes a checkpoint and stops, and the script requeues the job (``--requeue``), which resumes from
that checkpoint when it starts again. A run that ends by itself (complete, or an error) is not
requeued. The case's ``output.checkpoint_every`` sets how much a node failure can cost.
"""

from __future__ import annotations

import re
import shlex
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

from cdem.errors import CdemError
from cdem.io import write_text
from cdem.labtests import load_case

TIME_FORMS = "MM, HH:MM:SS, D-HH or D-HH:MM (Slurm's --time); HH:MM is hours and minutes here"
_NAME = re.compile(r"^[A-Za-z0-9._-]{1,64}$")


def parse_time(text: str) -> int:
    """A wall-time limit in minutes from ``HH:MM`` (hours, minutes), ``HH:MM:SS``, ``D-HH``, ``D-HH:MM``
    or ``MM``; 1 minute to 365 days."""
    m = re.fullmatch(r"(?:(\d+)-)?(\d+)(?::(\d+))?(?::(\d+))?", text.strip())
    if not m:
        raise CdemError(f"--time {text!r}: expected {TIME_FORMS}")
    days, a, b, c = (int(g) if g is not None else None for g in m.groups())
    if days is not None:  # D-HH[:MM]
        if c is not None:
            raise CdemError(f"--time {text!r}: expected {TIME_FORMS}")
        minutes = days * 1440 + a * 60 + (b or 0)
    elif b is None:  # MM
        minutes = a
    else:  # HH:MM or HH:MM:SS
        minutes = a * 60 + b + (1 if c else 0)
        if b > 59 or (c or 0) > 59:
            raise CdemError(f"--time {text!r}: minutes and seconds run from 00 to 59")
    if not 1 <= minutes <= 365 * 1440:
        raise CdemError(f"--time {text!r}: expected 1 minute to 365 days")
    return minutes


def slurm_time(minutes: int) -> str:
    """Slurm's D-HH:MM:SS of a limit in minutes."""
    d, rest = divmod(minutes, 1440)
    return f"{d}-{rest // 60:02d}:{rest % 60:02d}:00"


def margin_seconds(minutes: int) -> int:
    """How long before the limit the run is asked to checkpoint and stop: a tenth of the limit, 60 s
    to 10 min (a chunk and a checkpoint of a thesis-size run take well under a minute)."""
    return int(min(600, max(60, minutes * 6)))


@dataclass
class BatchJob:
    """A Slurm job of one case: ``nodes`` x ``tasks_per_node`` MPI ranks for ``minutes``."""

    case_file: Path
    out: Path
    nodes: int
    tasks_per_node: int
    minutes: int
    partition: str | None = None
    account: str | None = None

    @property
    def ranks(self) -> int:
        return self.nodes * self.tasks_per_node

    def check(self) -> None:
        for flag, value in (("--partition", self.partition), ("--account", self.account)):
            if value is not None and not _NAME.match(value):
                raise CdemError(f"{flag} {value!r}: expected 1 to 64 letters, digits, '.', '_' or '-'")
        if not 1 <= self.nodes <= 4096 or not 1 <= self.tasks_per_node <= 1024:
            raise CdemError("--nodes must lie in 1..4096 and --tasks-per-node in 1..1024")

    def script(self) -> str:
        """The batch script (bash)."""
        case = load_case(self.case_file)  # a bad case fails here, not in the queue
        bin_dir = Path(sys.executable).parent
        name = f"cdem-{case.meta.name}"[:64]
        q = shlex.quote
        margin = margin_seconds(self.minutes)
        directives = [f"--job-name={name}", f"--nodes={self.nodes}", f"--ntasks-per-node={self.tasks_per_node}",
                      "--cpus-per-task=1", f"--time={slurm_time(self.minutes)}"]
        directives += [f"--partition={self.partition}"] if self.partition else []
        directives += [f"--account={self.account}"] if self.account else []
        directives += [f"--output={self.out}/slurm-%j.out", "--open-mode=append", "--requeue",
                       f"--signal=B:USR1@{margin}"]
        run = (f'"$MPIEXEC" -n "$SLURM_NTASKS" "$PYTHON" -m cdem.cli run {q(str(self.case_file))} '
               f'--out {q(str(self.out))} --resume --no-progress')
        lines = ["#!/bin/bash",
                 f"# cdem submit: {self.case_file.name} on {self.nodes} node(s) x {self.tasks_per_node} task(s) "
                 f"= {self.ranks} MPI ranks, {slurm_time(self.minutes)}",
                 f"# checkpoints in {self.out}/checkpoint/; {margin} s before the limit the run is stopped at a "
                 "checkpoint and the job requeued, and the next start resumes from it",
                 *[f"#SBATCH {d}" for d in directives],
                 "",
                 "set -u",
                 f"PYTHON={q(sys.executable)}",
                 f"MPIEXEC={q(str(bin_dir / 'mpiexec'))}",
                 "export OMP_NUM_THREADS=1",
                 f"mkdir -p {q(str(self.out))}",
                 'echo "cdem submit: start $(date -Is) on $SLURM_JOB_NODELIST, restart ${SLURM_RESTART_COUNT:-0}"']
        if case.packing.engine == "liggghts":  # LIGGGHTS packs on one node under the system MPI, once
            lines += [f'"$PYTHON" -m cdem.cli run {q(str(self.case_file))} --out {q(str(self.out))} --specimen-only '
                      f'--no-progress --ranks "$SLURM_NTASKS_PER_NODE" || exit $?']
        lines += ["",
                  "stop_requested=0",
                  "on_usr1() {  # the time limit is near: checkpoint, stop, requeue",
                  '  stop_requested=1; echo "cdem submit: time limit near, stopping at a checkpoint"',
                  '  kill -TERM "$run_pid" 2>/dev/null',
                  "}",
                  "trap on_usr1 USR1",
                  f"{run} &",
                  "run_pid=$!",
                  'while kill -0 "$run_pid" 2>/dev/null; do wait "$run_pid"; rc=$?; done',
                  'wait "$run_pid" 2>/dev/null; rc=${rc:-$?}',
                  'if [ "$stop_requested" = 1 ]; then',
                  '  echo "cdem submit: requeued at $(date -Is) (exit code $rc)"',
                  '  scontrol requeue "$SLURM_JOB_ID"',
                  "  exit 0",
                  "fi",
                  'echo "cdem submit: the run ended with exit code $rc at $(date -Is)"',
                  'exit "$rc"']
        return "\n".join(lines) + "\n"


def write_script(job: BatchJob, path: Path | None = None) -> Path:
    """Write the batch script (default ``RUN/submit.slurm``) and return its path."""
    job.check()
    job.out.mkdir(parents=True, exist_ok=True)  # Slurm writes slurm-<id>.out there from the start
    path = Path(path) if path else job.out / "submit.slurm"
    write_text(path, job.script())
    path.chmod(0o755)
    return path


def sbatch(path: Path) -> str:
    """Submit the script with ``sbatch``; returns the job id."""
    exe = shutil.which("sbatch")
    if exe is None:
        raise CdemError(f"sbatch not found on this machine: submit {path} with `sbatch {path}` where Slurm runs")
    res = subprocess.run([exe, "--parsable", str(path)], capture_output=True, text=True)
    if res.returncode != 0:
        raise CdemError(f"sbatch {path} failed: {res.stderr.strip() or res.stdout.strip()}")
    return res.stdout.strip().split(";")[0]


__all__ = ["BatchJob", "parse_time", "slurm_time", "margin_seconds", "write_script", "sbatch"]
