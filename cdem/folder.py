"""Run folders: what cdem may write into, what ``--force`` may delete, and one lock per folder.

A run folder is cdem's when it carries a marker cdem wrote: ``run.json`` naming the toolkit, a
shared packing's ``specimen/specimen.json`` (sweeps copy one into each variant's folder), or the
``submit.json`` that ``cdem submit`` writes before the folder's first run (its ``submit.slurm`` and
Slurm's ``slurm-<job id>.out`` logs are cdem's entries too, so the job's own ``cdem run --resume``
accepts the folder). cdem

* writes only into a new or empty folder or its own run folder, never into a folder of a user's files;
* with ``--force`` deletes only the entries it writes (``owns``), only in its own run folder, and
  never the current folder, one of its parents, the home folder or a folder holding the case file;
  the batch job's script, its record and Slurm's logs stay (``KEPT``): the job may still be running;
* holds an exclusive lock (``.lock``, ``fcntl.flock``) on the folder while it runs: a second run into
  a folder in use stops with an error, and a folder whose ``run.json`` says ``running`` while nobody
  holds its lock belongs to a run whose process is gone (``interrupted``).
"""

from __future__ import annotations

import fcntl
import fnmatch
import os
import shutil
import stat
from pathlib import Path

from cdem.bounded import read_json
from cdem.errors import RunFolderError
from cdem.paths import RunPaths

TOOLKIT = "concrete-dem"
LOCK_NAME = ".lock"
SUBMIT_SCRIPT = "submit.slurm"  # cdem submit's batch script (its default place)
SUBMIT_RECORD = "submit.json"  # cdem submit's marker: the folder is cdem's before its first run
SLURM_LOGS = "slurm-*.out"  # what the batch script's ``#SBATCH --output`` names

# top-level entries of a run folder that cdem writes (files and folders), exact names and patterns
OWN_NAMES = frozenset(
    {
        "case.toml",
        "calibration.json",
        "run.json",
        LOCK_NAME,
        "run.out",
        "history.csv",
        "summary.json",
        "report.md",
        "report.html",
        "stress_strain.png",
        "force_displacement.png",
        "broken_bonds.dump",
        "broken_steel_bonds.dump",
        "cracks.csv",
        "cracks.parquet",
        "apertures.csv",
        "apertures.png",
        "crack_density.npz",
        "crack_density.png",
        "cracks_vs_load.png",
        "energy.csv",
        "energy_budget.png",
        "stereonet.png",
        "structure.csv",
        "structure.png",
        "particles_end.png",
        "decks",
        "specimen",
        "dumps",
        "checkpoint",
        "bond_states",
        "vtk",
        "liggghts",
        "plugin",
        SUBMIT_SCRIPT,
        SUBMIT_RECORD,
    }
)
OWN_PATTERNS = (
    "log.*.lammps",
    "rosette_*.png",
    "sphere_*.csv",
    "sphere_*.png",
    "compare_*.png",
    "compare_*.json",
    ".*.tmp",
    "*.tmp",
    SLURM_LOGS,
)
# cdem's entries that ``--force`` leaves: the lock, and the batch job's script, record and logs
KEPT = (LOCK_NAME, SUBMIT_SCRIPT, SUBMIT_RECORD, SLURM_LOGS)


def owns(name: str) -> bool:
    """True for a top-level entry name that cdem writes into a run folder."""
    return name in OWN_NAMES or any(fnmatch.fnmatchcase(name, p) for p in OWN_PATTERNS)


def read_marker(folder: Path) -> dict | None:
    """``run.json`` of a cdem run folder (None when absent); a foreign or corrupt one is an error."""
    meta = RunPaths(folder).run
    if not meta.exists() and not meta.is_symlink():
        return None
    try:
        info = read_json(meta, folder)  # a regular file of the folder's own, of a few kB
    except RunFolderError as exc:
        raise RunFolderError(f"{meta}: not a run record of cdem ({str(exc).removeprefix(f'{meta}: ')})") from None
    if not isinstance(info, dict) or info.get("toolkit") != TOOLKIT:
        raise RunFolderError(f"{meta}: not written by cdem")
    return info


def _specimen_marker(folder: Path) -> bool:
    try:
        return "specimen_hash" in read_json(RunPaths(folder).specimen_report, folder)
    except RunFolderError:
        return False


def _submit_marker(folder: Path) -> bool:
    try:
        return read_json(folder / SUBMIT_RECORD, folder).get("toolkit") == TOOLKIT
    except RunFolderError:
        return False


def _shown(name: str) -> str:
    """A file name for a one-line message (escaped when it holds a line break or another control character)."""
    return name if name.isprintable() else repr(name)


def foreign_entries(folder: Path) -> list[str]:
    """Top-level entries of ``folder`` that cdem does not write."""
    return sorted(p.name for p in folder.iterdir() if not owns(p.name))


def is_cdem_folder(folder: Path) -> bool:
    return folder.is_dir() and (RunPaths(folder).run.exists() or _specimen_marker(folder) or _submit_marker(folder))


def check_writable(out: Path, case_file: Path) -> None:
    """Refuse an ``--out`` that is not new, empty or cdem's own run folder (before anything is written)."""
    if out.exists() and not out.is_dir():
        raise RunFolderError(f"--out {out}: exists and is not a folder")
    if not out.exists() or not any(out.iterdir()):
        return
    if is_cdem_folder(out):
        read_marker(out)  # a run.json of another tool is refused
        return
    some = ", ".join(_shown(name) for name in sorted(p.name for p in out.iterdir())[:5])
    raise RunFolderError(
        f"--out {out}: holds files cdem did not write ({some}); cdem writes only into a new or empty "
        "folder or its own run folder: choose another --out"
    )


def _is_within(path: Path, folder: Path) -> bool:
    return path == folder or folder in path.parents


def check_removable(out: Path, case_file: Path) -> None:
    """Refuse ``--force`` on anything but a cdem run folder holding only cdem's entries."""
    out = out.resolve()
    cwd = Path.cwd().resolve()
    home = Path.home().resolve()
    case_dir = case_file.resolve().parent
    if out == Path(out.anchor) or _is_within(cwd, out):
        raise RunFolderError(
            f"--force: {out} is the current folder or one of its parents; cdem deletes only run folders"
        )
    if _is_within(home, out):
        raise RunFolderError(f"--force: {out} is the home folder or one of its parents; cdem deletes only run folders")
    if _is_within(case_dir, out):
        raise RunFolderError(f"--force: {out} holds the case file {case_file}; cdem deletes only run folders")
    if not out.exists():
        return
    if not out.is_dir():
        raise RunFolderError(f"--force: {out} is not a folder")
    if not any(out.iterdir()):
        return
    if not is_cdem_folder(out):
        raise RunFolderError(f"--force: {out} is not a cdem run folder (no run.json of cdem); nothing deleted")
    read_marker(out)
    foreign = foreign_entries(out)
    if foreign:
        some = ", ".join(map(_shown, foreign[:5]))
        raise RunFolderError(
            f"--force: {out} holds files cdem did not write ({some}); nothing deleted: "
            "move them out or choose another --out"
        )


def clear(out: Path) -> None:
    """Delete cdem's entries of a run folder checked by ``check_removable`` (the ``KEPT`` ones stay)."""
    for entry in out.iterdir():
        if any(fnmatch.fnmatchcase(entry.name, p) for p in KEPT) or not owns(entry.name):
            continue
        if entry.is_dir() and not entry.is_symlink():
            shutil.rmtree(entry)
        else:
            entry.unlink()


class FolderLock:
    """Exclusive lock on a run folder for the life of a run (released by the kernel if the process dies)."""

    def __init__(self, folder: Path):
        self.folder = folder
        self._fh = None

    def acquire(self) -> bool:
        """Take the lock; False when another process holds it. A ``.lock`` that is a link, a folder, a pipe
        or another non-file is refused (``RunFolderError``): it is never opened, so never written through."""
        self.folder.mkdir(parents=True, exist_ok=True)
        fh = _open_lock(self.folder / LOCK_NAME)
        try:
            fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            fh.close()
            return False
        fh.seek(0)
        fh.truncate()
        fh.write(f"{os.getpid()}\n")
        fh.flush()
        self._fh = fh
        return True

    def release(self) -> None:
        if self._fh is not None:
            fcntl.flock(self._fh, fcntl.LOCK_UN)
            self._fh.close()
            self._fh = None


def _open_lock(path: Path):
    """The lock file opened for appending: created where missing, never followed through a link, refused
    unless it is a regular file."""
    try:
        fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_APPEND | os.O_NOFOLLOW | os.O_NONBLOCK | os.O_CLOEXEC, 0o644)
    except OSError as exc:
        what = "a link" if path.is_symlink() else "a folder" if path.is_dir() else exc.strerror
        raise RunFolderError(
            f"{path}: is {what}; cdem's lock must be a regular file of the run folder's own (remove it)"
        ) from None
    if not stat.S_ISREG(os.fstat(fd).st_mode):
        os.close(fd)
        raise RunFolderError(
            f"{path}: is not a regular file (a pipe or device); cdem's lock must be a regular "
            "file of the run folder's own (remove it)"
        )
    return os.fdopen(fd, "a+")


def in_use(folder: Path) -> bool:
    """True while a process holds the folder's lock (a run is going on in it)."""
    path = folder / LOCK_NAME
    if not path.exists() and not path.is_symlink():
        return False
    with _open_lock(path) as fh:
        try:
            fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            return True
        fcntl.flock(fh, fcntl.LOCK_UN)
    return False


def run_status(folder: Path) -> str:
    """Status of a run folder: ``complete``, ``specimen``, ``failed``, ``interrupted`` (also a ``running``
    record whose process is gone), ``running`` (its lock is held) or ``unknown`` (no run.json)."""
    info = read_marker(folder)
    if info is None:
        return "unknown"
    status = str(info.get("status", "unknown"))
    if status == "running" and not in_use(folder):
        return "interrupted"
    return status
