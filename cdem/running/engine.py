"""Thin adapter around the LAMMPS library interface.

The PyPI ``lammps`` wheel links ``libmpi.so.12`` from the ``mpich`` wheel, which sits in the
virtual environment's ``lib/``; it is preloaded here so that no user ever sets a library path.
The engine is imported only when a run starts, so everything else works without it.
"""

from __future__ import annotations

import ctypes
import os
import sys
from collections.abc import Iterable
from pathlib import Path

import numpy as np

from cdem.errors import EngineError, EngineMissing
from cdem.generator.deck_guard import check_command, deck_commands
from cdem.running.plugin_build import plugin_path

_MPI_PRELOADED = False


def preload_mpi() -> None:
    """Load the mpich wheel's ``libmpi.so.12`` with RTLD_GLOBAL (idempotent)."""
    global _MPI_PRELOADED
    if _MPI_PRELOADED:
        return
    candidates = [Path(sys.prefix) / "lib" / "libmpi.so.12", Path(sys.base_prefix) / "lib" / "libmpi.so.12"]
    for lib in candidates:
        if lib.exists():
            ctypes.CDLL(str(lib), mode=ctypes.RTLD_GLOBAL)
            _MPI_PRELOADED = True
            return
    # fall back to the dynamic loader's search path (a system MPI, a user's module system)
    try:
        ctypes.CDLL("libmpi.so.12", mode=ctypes.RTLD_GLOBAL)
        _MPI_PRELOADED = True
    except OSError as exc:
        raise EngineMissing(
            "libmpi.so.12 not found in the environment's lib/ folder; install the engine with "
            "`pip install 'lammps[mpi]'` (the mpich wheel provides it) or run `make install`"
        ) from exc


MPICH_COMM_WORLD = 0x44000000  # MPI_COMM_WORLD's handle in the MPICH ABI (libmpi.so.12)


def mpi_barrier() -> None:
    """Wait until every rank gets here (MPI_Barrier on the world communicator); nothing without MPI.

    The runner calls it once rank 0 has written a run's results: a rank that finishes early and leaves
    the process must not let the launcher end the job while rank 0 is still writing."""
    preload_mpi()
    mpi = ctypes.CDLL("libmpi.so.12")
    flag = ctypes.c_int(0)
    mpi.MPI_Initialized(ctypes.byref(flag))
    if flag.value:
        mpi.MPI_Barrier(ctypes.c_int(MPICH_COMM_WORLD))


def mpi_finalize() -> None:
    """MPI_Finalize once the process is done with the engine, where the engine's MPI was loaded and initialised.

    The MPI standard asks every process to call it before it exits, and nothing else does: the wheel's
    ``lammps`` module initialises MPI itself and leaves it open. Only for a process's last act (``cdem`` on
    the command line): no engine can start after it."""
    if not _MPI_PRELOADED:
        return
    mpi = ctypes.CDLL("libmpi.so.12")
    initialised, finalised = ctypes.c_int(0), ctypes.c_int(0)
    mpi.MPI_Initialized(ctypes.byref(initialised))
    mpi.MPI_Finalized(ctypes.byref(finalised))
    if initialised.value and not finalised.value:
        mpi.MPI_Finalize()


MPICH_INT = 0x4C000405  # MPI_INT in the MPICH ABI
MPICH_MAX = 0x58000001  # MPI_MAX


def mpi_any(flag: bool) -> bool:
    """True on every rank when ``flag`` is true on any rank (MPI_Allreduce with MPI_MAX); ``flag`` without MPI.

    The runner agrees through it on what one rank saw (a signal, a folder lock that failed), so that
    every rank takes the same branch of a collective engine command."""
    preload_mpi()
    mpi = ctypes.CDLL("libmpi.so.12")
    initialised = ctypes.c_int(0)
    mpi.MPI_Initialized(ctypes.byref(initialised))
    if not initialised.value:
        return bool(flag)
    send, recv = ctypes.c_int(int(bool(flag))), ctypes.c_int(0)
    mpi.MPI_Allreduce(
        ctypes.byref(send),
        ctypes.byref(recv),
        ctypes.c_int(1),
        ctypes.c_int(MPICH_INT),
        ctypes.c_int(MPICH_MAX),
        ctypes.c_int(MPICH_COMM_WORLD),
    )
    return bool(recv.value)


def lmp_binary() -> Path:
    """Path of the wheel's bare ``lmp`` executable."""
    preload_mpi()
    import lammps  # noqa: PLC0415  (the engine wheel, loaded only to run)

    return Path(lammps.__file__).parent / "lmp"


class Lammps:
    """One LAMMPS instance: ``command`` raises ``EngineError`` naming the deck line; context manager."""

    name = "LAMMPS"

    def __init__(self, log_file: str | os.PathLike | None = None, screen: bool = False):
        preload_mpi()
        try:
            import lammps  # noqa: PLC0415  (the engine wheel, loaded only to run)
        except ImportError as exc:
            raise EngineMissing("the lammps Python module is missing: run `make install`") from exc
        args = ["-log", str(log_file) if log_file else "none"]
        if not screen:
            args += ["-screen", "none"]
        args += ["-nocite"]
        self._lmp = lammps.lammps(cmdargs=args)
        self.rank = int(self._lmp.extract_setting("world_rank"))
        self.nprocs = int(self._lmp.extract_setting("world_size"))
        self.executed: list[str] = []

    # -- lifecycle -------------------------------------------------------------------------
    def __enter__(self) -> Lammps:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        if self._lmp is not None:
            self._lmp.close()
            self._lmp = None

    # -- commands ---------------------------------------------------------------------------
    def command(self, line: str, where: str = "") -> None:
        """Send one command; a line the toolkit could not have written is refused before the engine
        sees it (``cdem.generator.deck_guard``), an engine error is re-raised with the offending line."""
        check_command(line, self.name, where, self._trusted_plugin())
        text = line.strip()
        if not text or text.startswith("#"):
            return
        self.executed.append(text)
        try:
            self._lmp.command(text)
        except Exception as exc:  # the wheel raises bare Exception
            raise EngineError(self.name, str(exc).splitlines()[0], deck_line=text, where=where) from None

    def run_deck(self, text: str, name: str) -> None:
        """Execute a rendered deck command by command: the whole deck is checked first (printable
        ASCII and newlines only, every command one the toolkit uses), then sent ('&' continues a line)."""
        for number, command in deck_commands(text, self.name, name, self._trusted_plugin()):
            self.command(command, where=f"{name}:{number}")

    @staticmethod
    def _trusted_plugin() -> str:
        """The toolkit's own plugin build, which ``plugin load`` may name by its absolute path."""
        return str(plugin_path(build=False))

    def commands(self, lines: Iterable[str], where: str = "") -> None:
        for line in lines:
            self.command(line, where)

    # -- data access -------------------------------------------------------------------------
    def scalar(self, variable: str) -> float:
        """Value of an equal-style variable."""
        return float(self._lmp.extract_variable(variable))

    def natoms(self) -> int:
        return int(self._lmp.get_natoms())

    def step(self) -> int:
        return int(self._lmp.get_thermo("step"))

    def step_time(self) -> float:
        """Simulated time (s) since the start of loading."""
        return float(self._lmp.get_thermo("time"))

    def setting(self, name: str) -> int:
        """An integer setting of this rank (``nlocal``, ``nghost``, ...)."""
        return int(self._lmp.extract_setting(name))

    def atom_array(self, name: str, n: int) -> np.ndarray:
        """A copy of this rank's per-atom array ``name`` over its first ``n`` atoms (owned, then ghost)."""
        return np.array(self._lmp.numpy.extract_atom(name, nelem=n), copy=True)

    def set_atom_vector(self, name: str, values: np.ndarray) -> None:
        """Write this rank's owned atoms' values of the per-atom vector ``name`` (a fix property/atom's d_...)."""
        self._lmp.numpy.extract_atom(name, nelem=len(values))[:] = values

    def local_array(self, compute: str):
        """This rank's rows of the local compute's array (a numpy view), None where it has none."""
        from lammps import LMP_STYLE_LOCAL, LMP_TYPE_ARRAY  # noqa: PLC0415  (the engine wheel, loaded only to run)

        return self._lmp.numpy.extract_compute(compute, LMP_STYLE_LOCAL, LMP_TYPE_ARRAY)

    def global_vector(self, compute: str) -> np.ndarray:
        """A copy of the global compute's vector."""
        from lammps import LMP_STYLE_GLOBAL, LMP_TYPE_VECTOR  # noqa: PLC0415

        return np.array(self._lmp.numpy.extract_compute(compute, LMP_STYLE_GLOBAL, LMP_TYPE_VECTOR), copy=True)

    def version(self) -> int:
        """The LAMMPS version as a date number (e.g. 20250722)."""
        return int(self._lmp.version())

    def available_styles(self, kind: str) -> list[str]:
        """The styles of ``kind`` (pair, bond, fix, ...) built into the library (cached by the wheel at its
        first call: a style a plugin adds later is found by ``has_style``)."""
        return list(self._lmp.available_styles(kind))

    def has_style(self, kind: str, name: str) -> bool:
        return bool(self._lmp.has_style(kind, name))

    def gather(self, name: str, count: int, integer: bool = False):
        """Per-atom property ordered by atom ID (collective over ranks), as a numpy array."""
        kind = 0 if integer else 1
        data = self._lmp.gather_atoms(name, kind, count)
        arr = np.ctypeslib.as_array(data).copy()
        return arr.reshape(-1, count) if count > 1 else arr

    def scatter(self, name: str, values, integer: bool = False) -> None:
        """Set a per-atom property for all atoms, ordered by atom ID (collective)."""
        arr = np.ascontiguousarray(values, dtype=np.int32 if integer else np.float64).ravel()
        count = 1 if np.ndim(values) == 1 else np.shape(values)[1]
        ctype = ctypes.c_int if integer else ctypes.c_double
        self._lmp.scatter_atoms(name, 0 if integer else 1, count, arr.ctypes.data_as(ctypes.POINTER(ctype)))
