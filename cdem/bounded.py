"""Bounded reads: every file cdem reads from a run folder comes through here.

A file is read only when it is a regular file (no device, pipe, socket or folder, so that ``/dev/zero``
or a FIFO can neither fill the memory nor hang a command), no larger than the limit of its kind
(``LIMITS``), and, when it is a link, only when the link ends inside the run folder (``root``). Text
is read line by line with ``LINE_LIMIT`` bytes at most a line, so a file without line breaks is refused
after a few kB. A file that grows past its limit while it is read is refused too. Every refusal is a
``RunFolderError`` of one line naming the file.

Streaming readers (dump frames, LAMMPS data files, the history) open the file with ``open_text`` and
read it with ``Lines``; whole-file readers take ``read_json``, ``read_csv``, ``read_parquet`` and
``load_npz``.
"""

from __future__ import annotations

import io
import json
import math
import os
import stat
import zipfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np

from cdem.errors import RunFolderError

KiB, MiB, GiB = 2**10, 2**20, 2**30

# bytes a file of each kind may hold; what reading one at its limit costs in memory is in the comment
LIMITS = {
    "case": 1_000_000,  # case.toml (the case loader's own limit, cdem.generator.case_file.CASE_FILE_LIMIT)
    "json": 8 * MiB,  # run.json, summary.json, specimen/specimen.json, calibration.json: about 10 x in objects
    "history": 256 * MiB,  # history.csv (one row per chunk): about its size again as a table
    "dump": 16 * GiB,  # a frame file or broken_bonds.dump, streamed one frame at a time (FRAME_VALUES_LIMIT)
    "data": 4 * GiB,  # specimen/specimen.data (LAMMPS data file), streamed line by line into arrays
    "npz": 1 * GiB,  # bond_states/rank<r>.npz, compressed; unpacked at most NPZ_UNPACKED_LIMIT
    "parquet": 2 * GiB,  # cracks.parquet; at most TABLE_VALUES_LIMIT values
    "text": 64 * MiB,  # report.md read back for report.html
    "vtk": 4 * GiB,  # a .vtp of the VTK series, read back by VTK for the picture (as large as one frame's data)
    "log": 1024 * GiB,  # an engine's screen output: only its last TAIL_BYTES are read
}
TAIL_BYTES = 1 * MiB  # what read_tail reads of a log
LINE_LIMIT = 64 * KiB  # bytes of one line of a text file read line by line
FRAME_VALUES_LIMIT = 50_000_000  # numbers in one dump frame (400 MB as float64; 70,000 particles are 1.5 M)
TABLE_VALUES_LIMIT = 200_000_000  # numbers of a whole table read at once (broken bonds, a Parquet file)
NPZ_UNPACKED_LIMIT = 2 * GiB  # bytes the arrays of one .npz may unpack to
ATOM_ID_LIMIT = 50_000_000  # the largest atom id (tables indexed by id take 8 bytes per id)


def _real_inside(real: str, root: str) -> bool:
    return real == root or real.startswith(root.rstrip(os.sep) + os.sep)


def check_file(path: str | os.PathLike, kind: str, root: str | os.PathLike | None = None) -> int:
    """The size of ``path`` in bytes once it passes the checks (regular file, within its kind's limit,
    a link only to a place inside ``root``); a ``RunFolderError`` naming it otherwise."""
    p = Path(path)
    if root is not None:
        real, top = os.path.realpath(p), os.path.realpath(root)
        if not _real_inside(real, top):
            raise RunFolderError(
                f"{p}: links to {real}, outside the run folder {root}; cdem reads only the folder's own files"
            )
    try:
        info = os.stat(p)
    except OSError as exc:
        raise RunFolderError(f"{p}: cannot be read ({exc.strerror})") from None
    if not stat.S_ISREG(info.st_mode):
        what = "a folder" if stat.S_ISDIR(info.st_mode) else "not a regular file (a device, pipe or socket)"
        raise RunFolderError(f"{p}: is {what}; cdem reads only regular files")
    limit = LIMITS[kind]
    if info.st_size > limit:
        raise RunFolderError(f"{p}: is {info.st_size:,} bytes, more than the {limit:,} a {kind} file may hold")
    return info.st_size


class _Capped(io.RawIOBase):
    """A file descriptor read to at most ``limit`` bytes (a file that grows while it is read is refused)."""

    def __init__(self, fd: int, limit: int, path: Path):
        super().__init__()
        self._fd, self._left, self._limit, self._path = fd, limit, limit, path

    def readable(self) -> bool:
        return True

    def seekable(self) -> bool:  # Parquet reads its footer first; the cap counts every byte read all the same
        return True

    def seek(self, offset: int, whence: int = os.SEEK_SET) -> int:
        return os.lseek(self._fd, offset, whence)

    def tell(self) -> int:
        return os.lseek(self._fd, 0, os.SEEK_CUR)

    def readinto(self, buffer) -> int:
        data = os.read(self._fd, min(len(buffer), self._left + 1))
        if len(data) > self._left:
            raise RunFolderError(f"{self._path}: grew past the {self._limit:,} bytes allowed while it was read")
        self._left -= len(data)
        buffer[: len(data)] = data
        return len(data)

    def close(self) -> None:
        if not self.closed:
            os.close(self._fd)
        super().close()


@contextmanager
def open_binary(
    path: str | os.PathLike, kind: str, root: str | os.PathLike | None = None
) -> Iterator[io.BufferedReader]:
    """The checked file opened for reading (buffered, capped at its kind's limit)."""
    p = Path(path)
    check_file(p, kind, root)
    try:  # O_NONBLOCK: a pipe swapped in after the check does not block the open
        fd = os.open(p, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    except OSError as exc:
        raise RunFolderError(f"{p}: cannot be read ({exc.strerror})") from None
    if not stat.S_ISREG(os.fstat(fd).st_mode):
        os.close(fd)
        raise RunFolderError(f"{p}: is not a regular file; cdem reads only regular files")
    fh = io.BufferedReader(_Capped(fd, LIMITS[kind], p), buffer_size=1 * MiB)
    try:
        yield fh
    finally:
        fh.close()


@contextmanager
def open_text(path: str | os.PathLike, kind: str, root: str | os.PathLike | None = None) -> Iterator[io.TextIOWrapper]:
    """The checked file as UTF-8 text (decoding errors surface as ``UnicodeDecodeError`` while reading:
    ``Lines`` turns them into one-line errors)."""
    with open_binary(path, kind, root) as raw:
        text = io.TextIOWrapper(raw, encoding="utf-8", newline=None)
        try:
            yield text
        finally:
            text.detach()


class Lines:
    """The lines of an open text file, each at most ``LINE_LIMIT`` bytes, counted (``number``: the last
    line's, 1-based); ``error`` builds the one-line error of a line."""

    def __init__(self, fh, path: str | os.PathLike):
        self.fh, self.path, self.number = fh, Path(path), 0
        self._pending: str | None = None

    def error(self, message: str, number: int | None = None) -> RunFolderError:
        return RunFolderError(f"{self.path}: line {self.number if number is None else number}: {message}")

    def next(self) -> str | None:
        """The next line (with its line break), or None at the end of the file."""
        if self._pending is not None:
            line, self._pending = self._pending, None
            self.number += 1
            return line
        try:
            line = self.fh.readline(LINE_LIMIT + 1)
        except UnicodeDecodeError as exc:
            raise self.error(f"not UTF-8 text ({exc.reason})", self.number + 1) from None
        if not line:
            return None
        self.number += 1
        if len(line) > LINE_LIMIT:
            raise self.error(f"longer than the {LINE_LIMIT:,} characters a line may hold (is this a text file?)")
        return line

    def push_back(self, line: str) -> None:
        """Give back the line just read (the next ``next`` returns it again)."""
        self._pending = line
        self.number -= 1

    def next_content(self) -> str | None:
        """The next line that is not blank, or None at the end."""
        while (line := self.next()) is not None:
            if line.strip():
                return line
        return None

    def block(self, n: int) -> list[str]:
        """The next ``n`` lines (fewer at the end of the file)."""
        out = []
        for _ in range(n):
            line = self.next()
            if line is None:
                break
            out.append(line)
        return out


def read_bytes(path: str | os.PathLike, kind: str, root: str | os.PathLike | None = None) -> bytes:
    with open_binary(path, kind, root) as fh:
        return fh.read()


def read_text(path: str | os.PathLike, kind: str, root: str | os.PathLike | None = None) -> str:
    data = read_bytes(path, kind, root)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise RunFolderError(f"{path}: is not UTF-8 text (byte {exc.start} is 0x{data[exc.start]:02x})") from None


def read_tail(path: str | os.PathLike, root: str | os.PathLike | None = None, nbytes: int = TAIL_BYTES) -> str:
    """The last ``nbytes`` of a checked log (an engine's screen output), as text (bad bytes replaced)."""
    with open_binary(path, "log", root) as fh:
        size = fh.seek(0, os.SEEK_END)
        fh.seek(max(0, size - nbytes))
        return fh.read(nbytes).decode("utf-8", errors="replace")


def _finite_float(token: str) -> float:
    value = float(token)
    if not math.isfinite(value):
        raise ValueError(f"{token[:40]} overflows a float")
    return value


def _no_constant(token: str) -> float:
    raise ValueError(f"{token} is not a JSON number (cdem writes a non-finite value as null)")


def read_json(
    path: str | os.PathLike, root: str | os.PathLike | None = None, kind: str = "json", obj: bool = True
) -> Any:
    """A JSON file (an object when ``obj``); NaN and Infinity, which standard JSON lacks, are refused."""
    text = read_text(path, kind, root)
    try:
        data = json.loads(text, parse_constant=_no_constant, parse_float=_finite_float)
    except json.JSONDecodeError as exc:
        raise RunFolderError(f"{path}: corrupt JSON ({exc.msg}; line {exc.lineno}, column {exc.colno})") from None
    except ValueError as exc:
        raise RunFolderError(f"{path}: corrupt JSON ({exc})") from None
    except RecursionError:
        raise RunFolderError(f"{path}: corrupt JSON (nested too deeply)") from None
    if obj and not isinstance(data, dict):
        raise RunFolderError(f"{path}: corrupt JSON (an object was expected, found {type(data).__name__})")
    return data


def first_line(exc: BaseException) -> str:
    """An exception's message cut to its first line (for one-line errors)."""
    lines = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {lines[0] if lines else ''}"


def read_csv(path: str | os.PathLike, kind: str = "history", root: str | os.PathLike | None = None, **kwargs):
    """A CSV file as a pandas table (``kwargs`` go to ``pandas.read_csv``); a malformed one is refused."""
    import pandas as pd  # noqa: PLC0415  (pandas only where a table is read)

    with open_text(path, kind, root) as fh:
        try:
            return pd.read_csv(fh, **kwargs)
        except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError, ValueError, OverflowError) as exc:
            raise RunFolderError(f"{path}: corrupt CSV ({first_line(exc)})") from None


def read_parquet(path: str | os.PathLike, root: str | os.PathLike | None = None):
    """A Parquet file as a pandas table, refused when its metadata promises more than TABLE_VALUES_LIMIT values."""
    import pyarrow as pa  # noqa: PLC0415
    import pyarrow.parquet as pq  # noqa: PLC0415

    with open_binary(path, "parquet", root) as fh:
        try:
            pf = pq.ParquetFile(fh)
            meta = pf.metadata
            if meta.num_rows * max(meta.num_columns, 1) > TABLE_VALUES_LIMIT:
                raise RunFolderError(
                    f"{path}: holds {meta.num_rows:,} rows of {meta.num_columns} columns, more than "
                    f"the {TABLE_VALUES_LIMIT:,} values a table may hold"
                )
            return pf.read().to_pandas()
        except (pa.ArrowException, OSError, ValueError) as exc:
            raise RunFolderError(f"{path}: corrupt Parquet file ({first_line(exc)})") from None


def load_npz(path: str | os.PathLike, root: str | os.PathLike | None = None) -> dict[str, np.ndarray]:
    """Every array of a .npz file (no pickled objects); refused when its members would unpack to more than
    NPZ_UNPACKED_LIMIT bytes."""
    data = read_bytes(path, "npz", root)
    try:
        with zipfile.ZipFile(io.BytesIO(data)) as z:
            unpacked = sum(i.file_size for i in z.infolist())
            if unpacked > NPZ_UNPACKED_LIMIT:
                raise RunFolderError(
                    f"{path}: would unpack to {unpacked:,} bytes, more than the {NPZ_UNPACKED_LIMIT:,} allowed"
                )
            bad = [i.filename for i in z.infolist() if not i.filename.endswith(".npy")]
            if bad:
                raise RunFolderError(f"{path}: holds {bad[0]!r}, not an array (.npy)")
        with np.load(io.BytesIO(data), allow_pickle=False) as npz:
            return {k: npz[k] for k in npz.files}
    except RunFolderError:
        raise
    except (zipfile.BadZipFile, ValueError, OSError, EOFError, KeyError, RuntimeError, NotImplementedError) as exc:
        raise RunFolderError(f"{path}: corrupt .npz file ({first_line(exc)})") from None


def finite_number(value: Any) -> bool:
    """A JSON value that is a finite number (not a bool)."""
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
