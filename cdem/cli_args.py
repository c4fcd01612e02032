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


# a sweep's runs at most unless --max-runs says more: a larger grid is refused before it is built (1024: as
# many as --seeds N alone may ask for)
MAX_RUNS = 1024


def whole_number(text: str) -> int:
    """argparse type: a whole number >= 1 (a limit such as --max-runs)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number >= 1, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a whole number >= 1, got {value}")
    return value


_QUOTES = ('"""', "'''", '"', "'")  # TOML's strings: multi-line first


def _string_end(text: str, i: int, quote: str) -> int:
    """The index after the TOML string that opens at ``i`` with ``quote`` (the text's end when it is not closed)."""
    j = i + len(quote)
    while j < len(text):
        if quote[0] == '"' and text[j] == "\\":  # an escape in a basic string
            j += 2
        elif text.startswith(quote, j):
            return j + len(quote)
        else:
            j += 1
    return len(text)


def outside_strings(text: str):
    """(index, character, bracket depth) of every character of ``text`` outside its TOML strings; the depth
    counts the brackets and braces open after the character."""
    i, depth = 0, 0
    while i < len(text):
        quote = next((q for q in _QUOTES if text.startswith(q, i)), None)
        if quote:
            i = _string_end(text, i, quote)
            continue
        depth += (text[i] in "[{") - (text[i] in "]}")
        yield i, text[i], depth
        i += 1


def split_list(text: str) -> list[str]:
    """``text`` split at its top-level commas only: not inside brackets, braces or quotes
    (``1,[2,3],"a,b"`` -> ``["1", "[2,3]", '"a,b"']``)."""
    cuts = [i for i, ch, depth in outside_strings(text) if ch == "," and depth == 0]
    return [text[a + 1 : b] for a, b in zip([-1, *cuts], [*cuts, len(text)])]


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
    p.add_argument(
        "--scheduler",
        type=scheduler,
        default="local",
        help="where the runs go: local (this machine's processes, default), dask (a local Dask cluster "
        "of --jobs workers), tcp://HOST:PORT (a running Dask scheduler; shared files), slurm or pbs "
        "(dask-jobqueue, --jobs batch jobs of --ranks cores, configured in ~/.config/dask/jobqueue.yaml)",
    )


def add_study_flags(
    p: argparse.ArgumentParser, jobs_default: str = "the machine's cores / ranks", ranks_per: str = "per run"
) -> None:
    """The flags of every command that runs many cases: --jobs, --ranks, --scheduler, --no-progress."""
    add_jobs(p, jobs_default)
    add_ranks(p, ranks_per)
    add_scheduler(p)
    add_progress(p)
