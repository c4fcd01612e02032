"""Every exception the toolkit raises; only the CLI turns them into exit codes."""

from __future__ import annotations


class CdemError(Exception):
    """Base class: always carries a message meant for the user."""


class CaseError(CdemError):
    """A case file is invalid. ``problems`` holds (dotted_key, message) pairs."""

    def __init__(self, path: str, problems: list[tuple[str, str]]):
        self.path = str(path)
        self.problems = problems
        lines = [f"{self.path}: {key}: {msg}" if key else f"{self.path}: {msg}" for key, msg in problems]
        super().__init__("\n".join(lines))


class RecordError(CdemError):
    """A calibration record (``meta.calibration``, ``cdem recheck RECORD``) is missing, unreadable or malformed;
    the one-line message names the file and the key."""


class EngineError(CdemError):
    """The engine rejected a command. ``deck_line`` is the command as sent, with its file and line."""

    def __init__(self, engine: str, message: str, deck_line: str = "", where: str = ""):
        self.engine = engine
        self.deck_line = deck_line
        self.where = where
        text = f"{engine} error: {message.strip()}"
        if deck_line:
            text += f"\n  at {where or 'command'}: {deck_line}"
        super().__init__(text)


class EngineMissing(CdemError):
    """An engine is not installed; the message says how to install it."""


class SpecimenError(CdemError):
    """The specimen could not be generated to the case's rules."""


class RunFolderError(CdemError):
    """A run folder is missing files or belongs to another case."""


class DiskFull(CdemError):
    """No space (or no quota) left where a file was being written; the message names the file."""


def is_disk_full(exc: BaseException) -> bool:
    """True for a full disk or quota, raised by the toolkit's writer, by Python or by an engine."""
    import errno  # noqa: PLC0415

    if isinstance(exc, DiskFull):
        return True
    if isinstance(exc, OSError):
        return exc.errno in (errno.ENOSPC, errno.EDQUOT)
    return isinstance(exc, EngineError) and ("No space left on device" in str(exc) or "Disk quota exceeded" in str(exc))


class DeckRefused(EngineError):
    """A deck line the toolkit could not have written: refused before the engine sees it."""

    def __init__(self, engine: str, message: str, deck_line: str = "", where: str = ""):
        super().__init__(engine, f"deck line refused before it reached the engine: {message}", deck_line, where)


class RunInterrupted(CdemError):
    """A run stopped on a signal (SIGINT, SIGTERM, SIGHUP); the message says what was kept and how to go on.
    ``step`` is the step of the checkpoint it wrote, None where it wrote none."""

    def __init__(self, message: str, step: int | None = None):
        super().__init__(message)
        self.step = step


def address_space_note() -> str:
    """ "; this session may map at most N GiB ..." where an address-space limit (``ulimit -v``) is set, else ""."""
    import resource  # noqa: PLC0415

    soft, _ = resource.getrlimit(resource.RLIMIT_AS)
    if soft == resource.RLIM_INFINITY:
        return ""
    return f"; this session may map at most {soft / 2**30:.1f} GiB of address space (ulimit -v)"


def is_out_of_memory(exc: BaseException) -> bool:
    """True for Python's or a C++ library's out-of-memory, and for a shared library that could not be mapped:
    the loader says "failed to map segment", or (VTK's module loader) "No module named X" for an X that is
    installed, under an address-space limit."""
    if isinstance(exc, MemoryError):
        return True
    if not isinstance(exc, ImportError):
        return False
    text = str(exc)
    if "failed to map segment" in text:
        return True
    import importlib.util  # noqa: PLC0415
    import re  # noqa: PLC0415

    missing = re.search(r"No module named '?([\w.]+)", text)
    if missing is None or not address_space_note():
        return False
    try:
        return importlib.util.find_spec(missing.group(1)) is not None
    except (ImportError, ValueError):
        return False
