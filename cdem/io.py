"""Atomic file writes: nothing a user made is left half-written."""

from __future__ import annotations

import json
import math
import os
import stat
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np


def write_text(path: str | os.PathLike, text: str) -> None:
    write_bytes(path, text.encode("utf-8"))


@contextmanager
def atomic_path(path: str | os.PathLike) -> Iterator[Path]:
    """A temporary file beside ``path`` to write to; it replaces ``path`` when the block succeeds
    and is removed when it fails (for writers that stream to a file name)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.close(fd)
    try:
        yield Path(tmp)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def write_bytes(path: str | os.PathLike, data: bytes) -> None:
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)


def write_json(path: str | os.PathLike, data: Any) -> None:
    """Standard JSON (no NaN or Infinity tokens, which other readers refuse): a non-finite number is
    written as null."""
    write_text(path, json.dumps(finite(data), indent=2, sort_keys=False, default=_default, allow_nan=False) + "\n")


def finite(data: Any) -> Any:
    """``data`` with every non-finite float (NaN, +-inf, numpy's too) replaced by None."""
    if isinstance(data, dict):
        return {k: finite(v) for k, v in data.items()}
    if isinstance(data, (list, tuple)):
        return [finite(v) for v in data]
    if isinstance(data, np.ndarray):
        return finite(data.tolist())
    if isinstance(data, (float, np.floating)):
        return float(data) if math.isfinite(data) else None
    if isinstance(data, np.integer):
        return int(data)
    return data


def _default(obj: Any) -> Any:
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.floating):
        return float(obj)
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, Path):
        return str(obj)
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")


class UnreadableFile(Exception):
    """A user's file that the toolkit will not read (the message names it); callers turn it into their error."""


def read_user_text(path: str | os.PathLike, limit: int) -> str:
    """The UTF-8 text of a regular file of at most ``limit`` bytes (case files, bases, CSVs).

    Devices, pipes and folders are refused before anything is read, so that ``/dev/zero`` or a FIFO
    cannot hang a run; so are larger files and bytes that are not UTF-8."""
    p = Path(path)
    try:
        info = os.stat(p)
    except OSError as exc:
        raise UnreadableFile(f"cannot read {p}: {exc.strerror}") from None
    if not stat.S_ISREG(info.st_mode):
        kind = "a folder" if stat.S_ISDIR(info.st_mode) else "not a regular file"
        raise UnreadableFile(f"{p} is {kind}")
    if info.st_size > limit:
        raise UnreadableFile(f"{p} is {info.st_size:,} bytes, more than the {limit:,} allowed")
    try:
        with open(p, "rb") as fh:
            data = fh.read(limit + 1)
    except OSError as exc:
        raise UnreadableFile(f"cannot read {p}: {exc.strerror}") from None
    if len(data) > limit:
        raise UnreadableFile(f"{p} is more than the {limit:,} bytes allowed")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise UnreadableFile(f"{p} is not UTF-8 text (byte {exc.start} is 0x{data[exc.start]:02x})") from None


@contextmanager
def working_dir(path: str | os.PathLike) -> Iterator[None]:
    """Run the block in ``path`` (engines write their logs and dumps relative to it), then go back."""
    old = Path.cwd()
    os.chdir(path)
    try:
        yield
    finally:
        os.chdir(old)
