"""``cdem submit``: one big run as a Slurm batch job that checkpoints and resumes on requeue.

The script runs ``cdem run CASE --out RUN --resume`` under the wheel's ``mpiexec`` on every task of
the allocation (MPICH's launcher starts the ranks on every node through Slurm). ``--resume`` is
harmless on a fresh folder (the loading starts at step 0), so the first start and every restart run
the same line. ``MARGIN`` seconds before the time limit Slurm sends the batch shell ``USR1``
(``--signal=B:USR1@MARGIN``); the script then sends the run SIGTERM, the run finishes its chunk,
writes a checkpoint and stops, and the script requeues the job (``--requeue``), which resumes from
that checkpoint when it starts again. A run that ends by itself (complete, or an error) is not
requeued. The case's ``output.checkpoint_every`` sets how much a node failure can cost.

What is written: ``RUN/submit.json`` (the marker that makes RUN cdem's run folder before its first
run, so the job's own ``cdem run --resume`` accepts the folder with the script and Slurm's
``slurm-<job id>.out`` logs in it) and the script. Every value in the script is shell-quoted; a path
or name with a control character is refused, and so is a folder whose run is going on (its lock is
held, or its ``run.json`` says ``running``). The script's second line is ``MARKER``: an existing
``--script`` without it, and the case file, are never overwritten.

The script names the case file, the run folder, Python and ``mpiexec`` by their absolute paths at the
time it is written (Slurm runs a copy of the script from its own spool, so paths relative to the
script would not hold): after moving any of them, write it again with ``cdem submit``.
"""

from __future__ import annotations

import os
import re
import shlex
import shutil
import stat
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from cdem import __version__
from cdem import folder as run_folder
from cdem.bounded import read_json
from cdem.errors import CdemError
from cdem.io import write_json, write_text
from cdem.labtests import load_case

MARKER = "# cdem-submit-script: written by cdem submit, which overwrites only files that carry this line"
TIME_FORMS = (
    "MM, HH:MM (hours:minutes here), HH:MM:SS, D-HH, D-HH:MM or D-HH:MM:SS, with minutes and seconds "
    "00 to 59 and hours 00 to 23 after a day part"
)
SBATCH_TIMEOUT_S = 120  # how long `sbatch` may take to answer before the submission counts as failed
_NAME = re.compile(r"[A-Za-z0-9._-]{1,64}")
_TIME = re.compile(r"(?:([0-9]{1,3})-)?([0-9]{1,6})(?::([0-9]{1,2}))?(?::([0-9]{1,2}))?")
_CONTROL = re.compile(r"[\x00-\x1f\x7f-\x9f\u2028\u2029]")  # C0, DEL, C1 (CSI, NEL ...), line/paragraph separators
MIN_MINUTES = 5  # --time: the run is asked to stop margin_seconds() (at least 60 s) before the limit
_JOB_ID = re.compile(r"([0-9]+)(?:;[^\s;]+)?")  # sbatch --parsable: JOBID[;CLUSTER]
MAX_NODES, MAX_TASKS_PER_NODE = 4096, 1024  # --nodes, --tasks-per-node


def parse_time(text: str) -> int:
    """A wall-time limit in minutes from ``MM``, ``HH:MM`` (hours, minutes: not Slurm's MM:SS),
    ``HH:MM:SS``, ``D-HH``, ``D-HH:MM`` or ``D-HH:MM:SS``; seconds round up to a minute; MIN_MINUTES to
    365 days."""
    m = _TIME.fullmatch(text)
    if not m:
        raise CdemError(f"--time {text!r}: expected {TIME_FORMS}")
    days, a, b, c = (int(g) if g is not None else None for g in m.groups())
    if (days is not None and a > 23) or (b or 0) > 59 or (c or 0) > 59:
        raise CdemError(f"--time {text!r}: expected {TIME_FORMS}")
    if days is None and b is None:  # MM
        minutes = a
    else:  # [D-]HH[:MM[:SS]]
        minutes = (days or 0) * 1440 + a * 60 + (b or 0) + (1 if c else 0)
    if not MIN_MINUTES <= minutes <= 365 * 1440:
        raise CdemError(
            f"--time {text!r}: expected {MIN_MINUTES} minutes to 365 days (the run is asked to stop at a "
            "checkpoint at least 60 s before the limit, which a shorter job would not leave room for)"
        )
    return minutes


def slurm_time(minutes: int) -> str:
    """Slurm's D-HH:MM:SS of a limit in minutes."""
    d, rest = divmod(minutes, 1440)
    return f"{d}-{rest // 60:02d}:{rest % 60:02d}:00"


def margin_seconds(minutes: int) -> int:
    """How long before the limit the run is asked to checkpoint and stop: a tenth of the limit, 60 s
    to 10 min (a chunk and a checkpoint of a thesis-size run take well under a minute)."""
    return int(min(600, max(60, minutes * 6)))


def check_printable(flag: str, text: str) -> str:
    """``text`` (a path or name that goes into the batch script) if it holds no control character and
    is valid UTF-8; else a CdemError naming ``flag``."""
    bad = _CONTROL.search(text)
    if bad:
        raise CdemError(
            f"{flag} {text!r}: holds the control character U+{ord(bad.group()):04X}; paths and names "
            "in the batch script may hold none (U+0000 to U+001F, U+007F to U+009F, U+2028, U+2029)"
        )
    try:
        text.encode("utf-8")
    except UnicodeEncodeError:
        raise CdemError(f"{flag} {text!r}: not valid UTF-8; the batch script is UTF-8") from None
    return text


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

    def __post_init__(self) -> None:  # the script names absolute paths (see the module's docstring)
        self.case_file = Path(os.path.abspath(self.case_file))
        self.out = Path(os.path.abspath(self.out))

    @property
    def ranks(self) -> int:
        return self.nodes * self.tasks_per_node

    def check(self) -> None:
        for flag, value in (("--partition", self.partition), ("--account", self.account)):
            if value is not None and not _NAME.fullmatch(value):
                raise CdemError(f"{flag} {value!r}: expected 1 to 64 letters, digits, '.', '_' or '-'")
        if not 1 <= self.nodes <= MAX_NODES or not 1 <= self.tasks_per_node <= MAX_TASKS_PER_NODE:
            raise CdemError(
                f"--nodes must lie in 1..{MAX_NODES} and --tasks-per-node in 1..{MAX_TASKS_PER_NODE}, got "
                f"{self.nodes} and {self.tasks_per_node}"
            )
        check_printable("case file", str(self.case_file))
        check_printable("--out", str(self.out))
        check_printable("the Python interpreter (sys.executable)", sys.executable)
        if "\\" in str(self.out):  # Slurm's --output reads a backslash as "no %j": the log would not be slurm-<id>.out
            raise CdemError(
                f"--out {str(self.out)!r}: holds a backslash, which Slurm's --output file pattern "
                "does not keep; choose a folder without one"
            )

    def script(self) -> str:
        """The batch script (bash): every path and name in it shell-quoted."""
        case = load_case(self.case_file)  # a bad case fails here, not in the queue
        q = shlex.quote
        out, case_file = str(self.out), str(self.case_file)
        margin = margin_seconds(self.minutes)
        directives = [
            f"--job-name=cdem-{case.meta.name}"[:75],
            f"--nodes={self.nodes}",
            f"--ntasks-per-node={self.tasks_per_node}",
            "--cpus-per-task=1",
            f"--time={slurm_time(self.minutes)}",
        ]
        directives += [f"--partition={self.partition}"] if self.partition else []
        directives += [f"--account={self.account}"] if self.account else []
        # '%' is Slurm's replacement symbol in --output: a folder's own '%' is written '%%'
        directives += [
            f"--output={out.replace('%', '%%')}/slurm-%j.out",
            "--open-mode=append",
            "--requeue",
            f"--signal=B:USR1@{margin}",
        ]
        run = (
            f'"$MPIEXEC" -n "$SLURM_NTASKS" "$PYTHON" -m cdem.cli run {q(case_file)} '
            f"--out {q(out)} --resume --no-progress"
        )
        lines = [
            "#!/bin/bash",
            MARKER,
            f"# cdem submit: {q(self.case_file.name)} on {self.nodes} node(s) x {self.tasks_per_node} task(s) "
            f"= {self.ranks} MPI ranks, {slurm_time(self.minutes)}",
            f"# run folder {q(out)}; checkpoints in its checkpoint/; {margin} s before the limit the run is "
            "stopped at a checkpoint and the job requeued, and the next start resumes from it",
            "# absolute paths: the case file, the run folder, Python and mpiexec are named as they were when "
            "cdem submit wrote this script;",
            "# after moving any of them, write it again with cdem submit (Slurm runs a copy of the script, so "
            "paths relative to it would not hold)",
            *[f"#SBATCH {q(d)}" for d in directives],
            "",
            "set -u",
            f"PYTHON={q(sys.executable)}",
            f"MPIEXEC={q(str(Path(sys.executable).parent / 'mpiexec'))}",
            "export OMP_NUM_THREADS=1",
            f"mkdir -p {q(out)}",
            'echo "cdem submit: start $(date -Is) on $SLURM_JOB_NODELIST, restart ${SLURM_RESTART_COUNT:-0}"',
        ]
        # the specimen is packed on the case's packing.ranks (one specimen per case and seed), once: a
        # requeued job finds it in the folder and goes on to the loading
        lines += [f'"$PYTHON" -m cdem.cli run {q(case_file)} --out {q(out)} --specimen-only --no-progress || exit $?']
        lines += [
            "",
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
            'exit "$rc"',
        ]
        return "\n".join(lines) + "\n"


def _check_place(flag: str, path: Path, folder: bool) -> None:
    """A one-line error when ``path`` is a file where a folder is expected (or the other way round), or
    when one of its parents is a file."""
    if path.exists() or path.is_symlink():
        if folder and not path.is_dir():
            raise CdemError(f"{flag} {path}: exists and is not a folder; expected a new, empty or cdem's run folder")
        if not folder and path.is_dir():
            raise CdemError(f"{flag} {path}: is a folder; expected the path of the script file")
    for parent in path.parents:
        if parent.exists():
            if not parent.is_dir():
                raise CdemError(f"{flag} {path}: {parent} is a file, not a folder")
            return


def check_folder(out: Path, case_file: Path) -> None:
    """Refuse an ``--out`` that cdem may not write into (``cdem.folder.check_writable``) or whose run is
    going on: its lock is held, or its ``run.json`` says ``running`` (a run on another node may hold a
    lock this machine cannot see)."""
    _check_place("--out", out, folder=True)
    if not out.is_dir():
        return
    if run_folder.in_use(out):
        raise CdemError(
            f"--out {out}: a cdem run is going on in this folder (a process holds its "
            f"{run_folder.LOCK_NAME}); submit once it has ended, or choose another --out"
        )
    queued = queued_job(out)
    if queued is not None:
        job_id, state = queued
        raise CdemError(
            f"--out {out}: job {job_id}, which cdem submit sent for this folder, is {state} in Slurm's "
            f"queue; submit again once it has ended, or cancel it first (`scancel {job_id}`)"
        )
    info = run_folder.read_marker(out)
    if info and not isinstance(info.get("status"), str):
        raise CdemError(
            f"--out {out}: its run.json holds no status that cdem wrote ({info.get('status')!r}); choose another --out"
        )
    if info and info.get("status") == "running":
        raise CdemError(
            f"--out {out}: its run.json says a run is going on (status 'running' since "
            f"{info.get('started', '?')}, maybe on another node); submit once it has ended, or choose "
            "another --out"
        )
    run_folder.check_writable(out, case_file)


# the states of a job that is still queued, running or about to run again (squeue's %T)
ACTIVE_STATES = {
    "PENDING",
    "RUNNING",
    "CONFIGURING",
    "COMPLETING",
    "REQUEUED",
    "REQUEUE_HOLD",
    "REQUEUE_FED",
    "RESIZING",
    "SUSPENDED",
    "SIGNALING",
    "STAGE_OUT",
}
SQUEUE_TIMEOUT_S = 30


def queued_job(out: Path) -> tuple[str, str] | None:
    """(job id, state) of the job ``cdem submit --now`` last sent for ``out`` while Slurm still holds it
    (``squeue``); None when there is none, it has ended, or this machine has no ``squeue`` to ask."""
    record = out / run_folder.SUBMIT_RECORD
    exe = shutil.which("squeue")
    if exe is None or not record.is_file():
        return None
    try:
        job_id = read_json(record, out).get("job_id")
    except CdemError:
        return None
    if not isinstance(job_id, str) or not _JOB_ID.fullmatch(job_id):
        return None
    try:
        res = subprocess.run(
            [exe, "-h", "-j", job_id, "-o", "%T"], capture_output=True, text=True, timeout=SQUEUE_TIMEOUT_S
        )
    except subprocess.TimeoutExpired:
        raise CdemError(
            f"--out {out}: squeue gave no answer within {SQUEUE_TIMEOUT_S} s about job {job_id}, which "
            "cdem submit sent for this folder; check `squeue --me` before submitting again"
        ) from None
    state = res.stdout.strip().split()[0] if res.returncode == 0 and res.stdout.strip() else ""
    return (job_id, state) if state in ACTIVE_STATES else None


def record_job(out: Path, job_id: str) -> None:
    """Add the job id ``sbatch`` gave to ``RUN/submit.json`` (a later submit asks Slurm about it)."""
    record = out / run_folder.SUBMIT_RECORD
    write_json(record, read_json(record, out) | {"job_id": job_id, "submitted": time.strftime("%Y-%m-%dT%H:%M:%S")})


def is_own_script(path: Path) -> bool:
    """True for a file that ``cdem submit`` wrote (``MARKER`` among its first lines)."""
    try:  # a regular file only: a pipe opened here would block
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | os.O_CLOEXEC)
    except OSError:
        return False
    try:
        if not stat.S_ISREG(os.fstat(fd).st_mode):
            return False
        head = os.read(fd, 4096).decode("utf-8", errors="replace")
    except OSError:
        return False
    finally:
        os.close(fd)
    return MARKER in head.splitlines()[:5]


def script_path(job: BatchJob, path: str | Path | None = None) -> Path:
    """Where the script goes (default ``RUN/submit.slurm``), refused when it is the case file, a file
    that cdem submit did not write, a folder, or another path inside the run folder (``cdem run``
    counts no other file there as its own)."""
    default = job.out / run_folder.SUBMIT_SCRIPT
    path = Path(os.path.abspath(path)) if path else default
    check_printable("--script", str(path))
    _check_place("--script", path, folder=False)
    real, out = path.resolve(), job.out.resolve()
    case = job.case_file
    if real == case.resolve() or (path.exists() and case.exists() and os.path.samefile(path, case)):
        raise CdemError(f"--script {path}: is the case file; choose another path for the script")
    if real == out or real in out.parents:
        raise CdemError(f"--script {path}: is the run folder or a folder above it; give the path of the script file")
    if real != default.resolve() and out in real.parents:
        raise CdemError(
            f"--script {path}: inside the run folder the script must be {default} (cdem run counts "
            "no other file there as its own); leave --script out or choose a path outside the folder"
        )
    if path.is_dir():
        raise CdemError(f"--script {path}: is a folder; give the path of the script file to write")
    if (path.exists() or path.is_symlink()) and not is_own_script(path):  # a dangling link is not cdem's either
        raise CdemError(
            f"--script {path}: exists and was not written by cdem submit (no {MARKER[:20]!r}... line); "
            "cdem overwrites only its own scripts: choose another --script or move the file"
        )
    return path


def write_script(job: BatchJob, path: str | Path | None = None) -> Path:
    """Write ``RUN/submit.json`` and the batch script (default ``RUN/submit.slurm``); returns the
    script's path. Everything is checked before anything is written."""
    job.check()
    text = job.script()
    check_folder(job.out, job.case_file)
    path = script_path(job, path)
    try:
        job.out.mkdir(parents=True, exist_ok=True)  # Slurm writes slurm-<id>.out there from the start
        write_json(
            job.out / run_folder.SUBMIT_RECORD,
            {
                "toolkit": run_folder.TOOLKIT,
                "written_by": "cdem submit",
                "version": __version__,
                "case": str(job.case_file),
                "script": str(path),
                "written": time.strftime("%Y-%m-%dT%H:%M:%S"),
            },
        )
        write_text(path, text)
        path.chmod(0o755)
    except OSError as exc:
        raise CdemError(f"--out {job.out} / --script {path}: cannot write ({exc.strerror or exc})") from None
    return path


def _one_line(text: str) -> str:
    return "; ".join(line.strip() for line in text.strip().splitlines() if line.strip())[:500]


def sbatch(path: Path) -> str:
    """Submit the script with ``sbatch``; returns the job id (CdemError when sbatch fails, takes over
    ``SBATCH_TIMEOUT_S`` seconds, or prints no job id)."""
    exe = shutil.which("sbatch")
    if exe is None:
        raise CdemError(f"sbatch not found on this machine: submit {path} with `sbatch {path}` where Slurm runs")
    try:
        res = subprocess.run([exe, "--parsable", str(path)], capture_output=True, text=True, timeout=SBATCH_TIMEOUT_S)
    except subprocess.TimeoutExpired:
        raise CdemError(
            f"sbatch {path}: no answer within {SBATCH_TIMEOUT_S} s; the job may or may not be queued: "
            "check `squeue --me` before submitting again"
        ) from None
    if res.returncode != 0:
        raise CdemError(f"sbatch {path} failed: {_one_line(res.stderr) or _one_line(res.stdout)}")
    m = _JOB_ID.fullmatch(res.stdout.strip())
    if not m:
        raise CdemError(
            f"sbatch {path}: exit code 0 but no job id in its output ({res.stdout.strip()[:200]!r}); "
            "the job may or may not be queued: check `squeue --me` before submitting again"
        )
    return m.group(1)


__all__ = [
    "BatchJob",
    "MARKER",
    "parse_time",
    "slurm_time",
    "margin_seconds",
    "check_printable",
    "check_folder",
    "script_path",
    "write_script",
    "is_own_script",
    "sbatch",
    "queued_job",
    "record_job",
]
