"""LIGGGHTS through its shared library: a small ctypes binding, and the parent side that runs it in a child.

Debian's ``libliggghts.so.3`` (3.8.0) has only the old C interface and no error interface: a bad
command ends the whole process. So LIGGGHTS never runs in the toolkit's own process. ``run_stage``
starts ``python -m cdem.running.liggghts_worker PLAN`` (under the system ``mpirun`` for several ranks; the
library links the system OpenMPI, never the wheel's MPICH), and when the child dies it reads the
child's screen output for LIGGGHTS' ``ERROR`` line and the worker's progress file for the deck line
being executed, and raises ``EngineError`` with both.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from cdem.bounded import read_json, read_tail
from cdem.errors import CdemError, EngineError, EngineMissing
from cdem.io import write_json, write_text

LIBRARY = "libliggghts.so.3"
INSTALL_HINT = (
    "LIGGGHTS is not installed: run `make install` (it runs `apt-get install -y --no-install-recommends "
    "liggghts` as root), or install the Debian package liggghts yourself"
)
PROGRESS_FILE = "liggghts.progress.json"
SCREEN_FILE = "log.liggghts.screen"


def library_path() -> str | None:
    """Where the LIGGGHTS shared library is, or None."""
    for folder in ("/usr/lib/x86_64-linux-gnu", "/usr/lib/aarch64-linux-gnu", "/usr/lib", "/usr/local/lib"):
        candidate = Path(folder) / LIBRARY
        if candidate.exists():
            return str(candidate)
    return ctypes.util.find_library("liggghts")


def available() -> bool:
    return library_path() is not None


def require() -> str:
    path = library_path()
    if path is None:
        raise EngineMissing(INSTALL_HINT)
    return path


class Liggghts:
    """One LIGGGHTS instance in this process (the worker's side). Every C function gets argtypes and
    restype: without them ctypes passes 32-bit ints and pointers are cut."""

    def __init__(self, args: list[str]):
        self.lib = ctypes.CDLL(require(), mode=ctypes.RTLD_GLOBAL)
        L, vp, cp = self.lib, ctypes.c_void_p, ctypes.c_char_p
        L.lammps_open_no_mpi.argtypes = [ctypes.c_int, ctypes.POINTER(cp), ctypes.POINTER(vp)]
        L.lammps_open_no_mpi.restype = None
        L.lammps_close.argtypes = [vp]
        L.lammps_close.restype = None
        L.lammps_command.argtypes = [vp, cp]
        L.lammps_command.restype = cp
        L.lammps_extract_fix.argtypes = [vp, cp, ctypes.c_int, ctypes.c_int, ctypes.c_int, ctypes.c_int]
        L.lammps_extract_fix.restype = vp
        L.lammps_free.argtypes = [vp]
        L.lammps_free.restype = None
        L.lammps_get_natoms.argtypes = [vp]
        L.lammps_get_natoms.restype = ctypes.c_int
        L.lammps_gather_atoms.argtypes = [vp, cp, ctypes.c_int, ctypes.c_int, vp]
        L.lammps_gather_atoms.restype = None
        argv = [b"liggghts"] + [a.encode() for a in args]
        arr = (cp * len(argv))(*argv)
        self.handle = vp()
        L.lammps_open_no_mpi(len(argv), arr, ctypes.byref(self.handle))

    def command(self, line: str) -> None:
        self.lib.lammps_command(self.handle, line.encode())

    def _fix_double(self, fix_id: str, style: int, kind: int, index: int, what: str) -> float:
        """One double of a fix through lammps_extract_fix (the library allocates it; we free it)."""
        ptr = self.lib.lammps_extract_fix(self.handle, fix_id.encode(), style, kind, index, 0)
        if not ptr:
            raise KeyError(f"fix {fix_id} has no {what}")
        value = ctypes.cast(ptr, ctypes.POINTER(ctypes.c_double))[0]
        self.lib.lammps_free(ptr)
        return float(value)

    def fix_vector(self, fix_id: str, index: int) -> float:
        """Global vector element ``index`` (0-based) of a fix."""
        return self._fix_double(fix_id, 0, 1, index, f"global vector element {index}")

    def fix_scalar(self, fix_id: str) -> float:
        """Global scalar of a fix (e.g. fix ave/time of one value)."""
        return self._fix_double(fix_id, 0, 0, 0, "global scalar")

    def natoms(self) -> int:
        return int(self.lib.lammps_get_natoms(self.handle))

    def gather(self, name: str, count: int, integer: bool = False) -> np.ndarray:
        """Per-atom property of every atom, ordered by atom id (ids must be 1..N)."""
        n = self.natoms()
        out = np.zeros(n * count, dtype=np.int32 if integer else np.float64)
        self.lib.lammps_gather_atoms(self.handle, name.encode(), 0 if integer else 1, count, out.ctypes.data)
        return out.reshape(n, count) if count > 1 else out

    def close(self) -> None:
        if self.handle:
            self.lib.lammps_close(self.handle)
            self.handle = ctypes.c_void_p()


def unbuffered_stdout() -> None:
    """Make C stdout unbuffered, so LIGGGHTS' ERROR line reaches the screen file before the abort."""
    libc = ctypes.CDLL(None)
    libc.setvbuf.argtypes = [ctypes.c_void_p, ctypes.c_char_p, ctypes.c_int, ctypes.c_size_t]
    libc.setvbuf(ctypes.c_void_p.in_dll(libc, "stdout"), None, 2, 0)  # 2 = _IONBF


def mpi_finalize() -> None:
    """Finalize the system OpenMPI that LIGGGHTS initialised (without it mpirun reports rc 1)."""
    lib = ctypes.CDLL("libmpi.so.40", mode=ctypes.RTLD_GLOBAL)
    flag = ctypes.c_int(0)
    lib.MPI_Finalized(ctypes.byref(flag))
    if not flag.value:
        lib.MPI_Finalize()


def worker_rank() -> int:
    return int(os.environ.get("OMPI_COMM_WORLD_RANK", "0"))


def _clean_env() -> dict[str, str]:
    """The environment for the child: nothing of the wheel's MPICH (a parent under mpiexec carries
    PMI and Hydra variables that OpenMPI must not see) and no preload of its libmpi."""
    env = {
        k: v
        for k, v in os.environ.items()
        if not k.startswith(("PMI_", "PMIX_", "HYDRA_", "MPIR_", "MPICH_", "I_MPI_", "OMPI_", "MPI_LOCAL"))
    }
    env.pop("LD_PRELOAD", None)
    env["PYTHONUNBUFFERED"] = "1"
    return env


def _launcher(ranks: int) -> list[str]:
    if ranks <= 1:
        return []
    mpirun = shutil.which("mpirun", path="/usr/bin") or shutil.which("mpirun")
    if mpirun is None:
        raise EngineMissing("LIGGGHTS on several ranks needs the system OpenMPI's mpirun (Debian package openmpi-bin)")
    extra = ["--allow-run-as-root"] if os.geteuid() == 0 else []
    return [mpirun, "-n", str(ranks), *extra, "--oversubscribe"]


def run_stage(plan: dict, folder: str | Path, ranks: int = 1, on_status=None, poll_s: float = 1.0) -> dict:
    """Run the worker on ``plan`` (a dict written to ``folder/liggghts.plan.json``) in a child process.

    Returns the worker's result (``liggghts.json``). Raises ``EngineError`` naming the deck line when
    LIGGGHTS stops, ``EngineMissing`` when it is not installed. ``on_status(dict)`` sees the worker's
    status file about every ``poll_s`` seconds.
    """
    require()
    folder = Path(folder)
    write_json(folder / "liggghts.plan.json", plan)
    for stale in (PROGRESS_FILE, "liggghts.status.json", "liggghts.json"):
        (folder / stale).unlink(missing_ok=True)
    cmd = [*_launcher(ranks), sys.executable, "-m", "cdem.running.liggghts_worker", "liggghts.plan.json"]
    with open(folder / SCREEN_FILE, "wb") as screen:
        child = subprocess.Popen(
            cmd, cwd=folder, stdout=screen, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, env=_clean_env()
        )
        try:
            while child.poll() is None:
                time.sleep(poll_s)
                if on_status is not None:
                    status = _read_json(folder / "liggghts.status.json")
                    if status:
                        on_status(status)
        except BaseException:  # a stop signal (or an error of ours): the child does not outlive the run
            _stop_child(child)
            raise
    result = _read_json(folder / "liggghts.json")
    if child.returncode != 0 or result is None:
        raise _stage_error(folder, plan.get("deck", "deck"), child.returncode)
    return result


def _stop_child(child: subprocess.Popen, grace_s: float = 10.0) -> None:
    """SIGTERM to the LIGGGHTS child (its mpirun passes it on to the ranks), SIGKILL after ``grace_s`` s."""
    if child.poll() is not None:
        return
    child.terminate()
    try:
        child.wait(timeout=grace_s)
    except subprocess.TimeoutExpired:
        child.kill()
        child.wait()


SMOKE_DECK = """# smallest LIGGGHTS deck: the library loads and takes commands
atom_style granular
units si
region box block 0 1 0 1 0 1 units box
create_box 1 box
"""


def smoke_test() -> str:
    """Run the smallest deck through the worker; return LIGGGHTS' version line (for ``cdem doctor``)."""
    with tempfile.TemporaryDirectory(prefix="cdem-liggghts-") as tmp:
        write_text(Path(tmp) / "smoke.lig", SMOKE_DECK)
        run_stage({"deck": "smoke.lig", "out": "smoke.npz"}, tmp, poll_s=0.1)
        screen = read_tail(Path(tmp) / SCREEN_FILE, tmp)
    return next(
        (line.strip() for line in screen.splitlines() if line.startswith("LIGGGHTS")), "LIGGGHTS (version unknown)"
    )


def _read_json(path: Path) -> dict | None:
    try:
        return read_json(path, path.parent)  # bounded: the stage folder's own file
    except CdemError:
        return None


def _stage_error(folder: Path, deck: str, rc: int) -> EngineError:
    """The LIGGGHTS (or worker) message and the deck line it stopped at."""
    screen = read_tail(folder / SCREEN_FILE, folder) if (folder / SCREEN_FILE).exists() else ""
    errors = [
        line.strip().removeprefix("CDEM-ERROR: ").removeprefix("ERROR: ")
        for line in screen.splitlines()
        if line.strip().startswith(("ERROR", "CDEM-ERROR"))
    ]
    message = (
        " / ".join(errors)
        if errors
        else (f"the LIGGGHTS child process ended with exit code {rc} and no error message; see {folder / SCREEN_FILE}")
    )
    progress = _read_json(folder / PROGRESS_FILE) or {}
    line = progress.get("command", "")
    where = f"{deck} line {progress['line']}" if "line" in progress else deck
    return EngineError("LIGGGHTS", message, line, where)
