"""Atomic file writes: nothing a user made is left half-written, and nothing is written through a link.

Every file cdem writes goes through ``atomic_path`` (``write_text``, ``write_bytes``, ``write_json`` and the
figure, table and VTK writers): a temporary file beside the target, renamed over it when complete, so a
link at the target's name is replaced, never followed. Inside an output root (``root=`` or the block of
``output_root(folder)``, which the report and the analysis commands open on the run folder or their
``--out``) the target must lie under the root and no folder between the root and the target may be a link:
a link there would send the output out of the folder, and the write is refused (``RunFolderError``).
"""

from __future__ import annotations

import contextvars
import errno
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

from cdem.errors import DiskFull, RunFolderError

_ROOT: contextvars.ContextVar[Path | None] = contextvars.ContextVar("cdem_output_root", default=None)


@contextmanager
def output_root(root: str | os.PathLike) -> Iterator[Path]:
    """Within the block, every atomic write must land under ``root`` without passing a link."""
    token = _ROOT.set(Path(os.path.abspath(root)))
    try:
        yield Path(root)
    finally:
        _ROOT.reset(token)


def current_root() -> Path | None:
    """The root of the enclosing ``output_root`` block (None outside one)."""
    return _ROOT.get()


def root_for(folder: str | os.PathLike, out: str | os.PathLike | None) -> Path:
    """The output root of a command that reads ``folder`` and writes into ``out``: the folder when ``out``
    lies inside it (or is None), so that no link inside the folder can send the output elsewhere; else
    ``out`` itself (a folder the user named)."""
    if out is None:
        return Path(folder)
    top, target = Path(os.path.abspath(folder)), Path(os.path.normpath(os.path.abspath(out)))
    return Path(folder) if target == top or top in target.parents else Path(out)


def output_dir(folder: str | os.PathLike, root: str | os.PathLike | None = None) -> Path:
    """``folder``, made if need be, once checked against the output root (``root``, else the block's of
    ``output_root``): under it, and no link nor file on the way from it. Returns ``folder``."""
    folder = Path(folder)
    top = Path(os.path.abspath(root)) if root is not None else _ROOT.get()
    if top is None:
        folder.mkdir(parents=True, exist_ok=True)
        return folder
    target = Path(os.path.normpath(os.path.abspath(folder)))
    if target != top and top not in target.parents:
        raise RunFolderError(f"{folder}: outside the output folder {top}; cdem writes only inside it")
    at = top
    top.mkdir(parents=True, exist_ok=True)
    for part in target.relative_to(top).parts:
        at = at / part
        try:
            info = os.lstat(at)
        except FileNotFoundError:
            os.mkdir(at)
            continue
        if stat.S_ISLNK(info.st_mode):
            raise RunFolderError(
                f"{at}: is a link; cdem follows no link out of the folder it writes into (remove the link)"
            )
        if not stat.S_ISDIR(info.st_mode):
            raise RunFolderError(f"{at}: is not a folder; cdem writes its output below it")
    return folder


def write_text(path: str | os.PathLike, text: str, root: str | os.PathLike | None = None) -> None:
    write_bytes(path, text.encode("utf-8"), root)


@contextmanager
def atomic_path(path: str | os.PathLike, root: str | os.PathLike | None = None, suffix: str = ".tmp") -> Iterator[Path]:
    """A temporary file beside ``path`` to write to; it replaces ``path`` when the block succeeds
    and is removed when it fails (for writers that stream to a file name). Its folder is checked
    with ``output_dir``; a link at ``path`` is replaced, not followed; a folder there is refused."""
    path = Path(path)
    output_dir(path.parent, root)
    if path.is_dir() and not path.is_symlink():
        raise RunFolderError(f"{path}: is a folder; cdem writes a file of that name there")
    tmp = None
    try:
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=suffix)
        os.close(fd)
        os.chmod(tmp, 0o666 & ~_UMASK)  # mkstemp's 0600 would hide results from the user's group
        yield Path(tmp)
        os.replace(tmp, path)
    except BaseException as exc:
        if tmp is not None and os.path.exists(tmp):
            os.unlink(tmp)
        if isinstance(exc, OSError) and exc.errno in (errno.ENOSPC, errno.EDQUOT):
            raise DiskFull(
                f"{path}: no space left on the device while writing it ({os.strerror(exc.errno)}); "
                f"the file is as it was"
            ) from None
        raise


def _umask() -> int:
    """The process's file-creation mask (read once, at import, by setting it and setting it back)."""
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


_UMASK = _umask()


def overwrite_in_place(path: str | os.PathLike, data: bytes) -> bool:
    """Rewrite an existing regular file (never a link) in place, for when the disk is too full for the
    atomic writer's temporary file: a small file reuses its own blocks. True when it was written."""
    try:
        fd = os.open(path, os.O_WRONLY | os.O_NOFOLLOW)
    except OSError:
        return False
    try:
        if not stat.S_ISREG(os.fstat(fd).st_mode):
            return False
        os.write(fd, data)
        os.ftruncate(fd, len(data))
        return True
    except OSError:
        return False
    finally:
        os.close(fd)


def write_bytes(path: str | os.PathLike, data: bytes, root: str | os.PathLike | None = None) -> None:
    with atomic_path(path, root) as tmp:
        tmp.write_bytes(data)


def write_json(path: str | os.PathLike, data: Any, root: str | os.PathLike | None = None) -> None:
    """Standard JSON (no NaN or Infinity tokens, which other readers refuse): a non-finite number is
    written as null."""
    write_text(
        path, json.dumps(finite(data), indent=2, sort_keys=False, default=_default, allow_nan=False) + "\n", root
    )


def write_npz(path: str | os.PathLike, root: str | os.PathLike | None = None, **arrays: np.ndarray) -> None:
    """A compressed .npz of ``arrays``, written atomically (no link at ``path`` is followed)."""
    with atomic_path(path, root) as tmp, open(tmp, "wb") as fh:
        np.savez_compressed(fh, **arrays)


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
