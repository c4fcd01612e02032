"""Argument types of the ``cdem`` command: each refuses a bad value with the flag's name and allowed range."""

from __future__ import annotations

import argparse
import math

from cdem.errors import CdemError


def count(text: str) -> int:
    """argparse type: a whole number from 1 to 1024 (ranks, jobs, iterations)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number from 1 to 1024, got {text!r}") from None
    if not 1 <= value <= 1024:
        raise argparse.ArgumentTypeError(f"expected a whole number from 1 to 1024, got {value}")
    return value


def fraction(text: str) -> float:
    """argparse type: a number in (0, 1)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number in (0, 1), got {text!r}") from None
    if not 0.0 < value < 1.0:
        raise argparse.ArgumentTypeError(f"expected a number in (0, 1), got {value}")
    return value


def floats(text: str, n: int, name: str) -> list[float]:
    try:
        vals = [float(v) for v in text.split(",")]
    except ValueError:
        vals = []
    if len(vals) != n or not all(math.isfinite(v) for v in vals):
        raise CdemError(f"--{name}: expected {n} comma-separated numbers, got {text!r}")
    return vals


def positive_list(text: str, name: str) -> list[float]:
    """Comma-separated finite numbers > 0 (at most 32 of them)."""
    try:
        vals = [float(v) for v in text.split(",")]
    except ValueError:
        raise CdemError(f"--{name}: expected comma-separated numbers > 0, got {text!r}") from None
    if not vals or len(vals) > 32 or not all(math.isfinite(v) and v > 0 for v in vals):
        raise CdemError(f"--{name}: expected 1 to 32 comma-separated finite numbers > 0, got {text!r}")
    return vals


# the flags several subcommands share, each meaning the same everywhere
CASE_HELP = "a case file (TOML; `cdem validate CASE` checks it and says what it will build)"


def add_out(p: argparse.ArgumentParser, what: str, default: str) -> None:
    p.add_argument("--out", help=f"{what} (default {default})")


def add_progress(p: argparse.ArgumentParser) -> None:
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def add_ranks(p: argparse.ArgumentParser, per: str = "per run") -> None:
    p.add_argument("--ranks", type=count, default=1, help=f"MPI ranks {per} (default 1)")


def add_jobs(p: argparse.ArgumentParser, default: str = "the machine's cores / ranks") -> None:
    p.add_argument("--jobs", type=count, help=f"runs at once (default {default})")


def scheduler(text: str) -> str:
    """argparse type: where runs go (cdem.executors)."""
    from cdem.executors import check_scheduler  # noqa: PLC0415  (keeps `cdem --help` light)

    try:
        return check_scheduler(text)
    except CdemError as exc:
        raise argparse.ArgumentTypeError(str(exc).split(": ", 1)[1]) from None


def add_scheduler(p: argparse.ArgumentParser) -> None:
    p.add_argument("--scheduler", type=scheduler, default="local",
                   help="where the runs go: local (this machine's processes, default), dask (a local Dask cluster "
                        "of --jobs workers), tcp://HOST:PORT (a running Dask scheduler; shared files), slurm or pbs "
                        "(dask-jobqueue, --jobs batch jobs of --ranks cores, configured in ~/.config/dask/jobqueue.yaml)")


def add_study_flags(p: argparse.ArgumentParser, jobs_default: str = "the machine's cores / ranks",
                    ranks_per: str = "per run") -> None:
    """The flags of every command that runs many cases: --jobs, --ranks, --scheduler, --no-progress."""
    add_jobs(p, jobs_default)
    add_ranks(p, ranks_per)
    add_scheduler(p)
    add_progress(p)
