"""Progress of a long stage (packing, loading, a sweep): a bar that fits the terminal where the output is a
terminal, and plain lines every ``PLAIN_PERCENT`` % (or ``PLAIN_EVERY_S`` s) where it is not (a log file, a
batch job's output, a pipe), so that a log holds readable lines instead of one line of carriage returns.

The ranks of a job that cdem starts (``--ranks N``) write through mpiexec's pipes, never to a terminal:
the starting process puts its terminal's width in ``COLUMNS_ENV`` for them.
"""

from __future__ import annotations

import os
import shutil
import sys
import time

from tqdm import tqdm

PLAIN_PERCENT = 5  # a plain line each time the progress passes a multiple of this
PLAIN_EVERY_S = 600.0  # and at least this often (s) while a stage goes on
COLUMNS_ENV = "CDEM_TERMINAL_COLUMNS"  # set for the ranks of a job cdem started from a terminal
MAX_COLUMNS = 120  # a wider terminal gets a bar this wide, not a sprawling one


def terminal_columns(stream=None) -> int | None:
    """Width of the terminal ``stream`` (default stderr) writes to, or of the one the job's starter wrote
    to (``COLUMNS_ENV``); None where the output is not a terminal."""
    stream = stream or sys.stderr
    given = os.environ.get(COLUMNS_ENV)
    if given and given.isdigit():
        return min(int(given), MAX_COLUMNS)
    try:
        if stream.isatty():
            return min(shutil.get_terminal_size().columns, MAX_COLUMNS)
    except (AttributeError, ValueError):
        pass
    return None


def progress_bar(total: int, desc: str, unit: str = "step", initial: int = 0, leave: bool = True):
    """A tqdm bar on a terminal, else a ``PlainProgress``; both take ``update``, ``set_postfix_str``,
    ``write``, ``close`` and a settable ``total``."""
    width = terminal_columns()
    if width is None:
        return PlainProgress(total, desc, unit, initial)
    return tqdm(total=total, desc=desc, unit=unit, initial=initial, ncols=width, leave=leave, file=sys.stderr)


def _clock(seconds: float) -> str:
    seconds = int(seconds)
    h, rest = divmod(seconds, 3600)
    return f"{h}:{rest // 60:02d}:{rest % 60:02d}" if h else f"{rest // 60}:{rest % 60:02d}"


class PlainProgress:
    """Progress as whole lines: 'desc: 35 % (12,000 of about 34,000 steps), 2:10 elapsed, about 4:00 left; ...'."""

    def __init__(self, total: int, desc: str, unit: str = "step", initial: int = 0, stream=None):
        self.total, self.desc, self.unit = total, desc, unit
        self.n = self.start = initial
        self.postfix = ""
        self.stream = stream or sys.stderr
        self.t0 = self.last_said = time.time()
        self.last_mark = self._mark()

    def _mark(self) -> int:
        return int(100 * self.n / self.total) // PLAIN_PERCENT if self.total else 0

    def update(self, k: int = 1) -> None:
        self.n += k
        mark = self._mark()
        if mark > self.last_mark or time.time() - self.last_said >= PLAIN_EVERY_S:
            self.last_mark = mark
            self._say()

    def set_postfix_str(self, text: str) -> None:
        self.postfix = text

    def refresh(self) -> None:
        pass

    def write(self, line: str) -> None:
        print(line, file=self.stream, flush=True)

    def close(self) -> None:
        if self.n > self.start and self.last_said < time.time() - 1.0:
            self._say()

    def line(self) -> str:
        """The line this progress would print now."""
        elapsed = time.time() - self.t0
        share = min(self.n / self.total, 1.0) if self.total else 0.0
        done = self.n - self.start
        left = ""
        if done > 0 and self.total > self.n:
            left = f", about {_clock(elapsed * (self.total - self.n) / done)} left"
        tail = f"; {self.postfix}" if self.postfix else ""
        return (
            f"{self.desc}: {100 * share:.0f} % ({self.n:,} of about {self.total:,} {self.unit}s), "
            f"{_clock(elapsed)} elapsed{left}{tail}"
        )

    def _say(self) -> None:
        self.last_said = time.time()
        print(self.line(), file=self.stream, flush=True)
