"""Builds and locates the bond-style plugin (``cdem/plugin/*.cpp``: bond style ``cdem`` and fix
``cdem/bond/breaks``) that LAMMPS loads with ``plugin load``.

The library is compiled with the mpich wheel's ``mpicxx`` against the headers the lammps wheel ships,
into ``build/plugin/cdem_bonds-<hash>.so`` under the project root; the hash covers the sources, the
flags and the LAMMPS version, so a changed source or engine gets a new build and an unchanged one
none. Concurrent builds (several MPI ranks) are serialised by a lock file; the library appears by
atomic rename.
"""

from __future__ import annotations

import fcntl
import filecmp
import hashlib
import importlib.util
import os
import shutil
import subprocess
import sys
from pathlib import Path

from cdem.errors import CdemError
from cdem.paths import PLUGIN_FILE

SOURCE_DIR = Path(__file__).resolve().parent.parent / "plugin"
BUILD_DIR = Path(__file__).resolve().parent.parent.parent / "build" / "plugin"
# warnings are errors: the plugin compiles clean on the wheel's headers (C++20 for std::numbers)
FLAGS = ["-O3", "-shared", "-fPIC", "-std=c++20", "-DLAMMPS_SMALLBIG", "-Wall", "-Wextra", "-Werror"]


class PluginBuildError(CdemError):
    """The plugin could not be compiled (the compiler's message is in the text)."""


def _lammps_dir() -> Path:
    spec = importlib.util.find_spec("lammps")
    if spec is None or spec.origin is None:
        raise PluginBuildError("the lammps package is not installed (pip install 'lammps[mpi]')")
    return Path(spec.origin).parent


def _sources() -> list[Path]:
    return sorted(SOURCE_DIR.glob("*.cpp")) + sorted(SOURCE_DIR.glob("*.h"))


def _digest(include: Path) -> str:
    h = hashlib.sha256()
    for p in _sources():
        h.update(p.name.encode())
        h.update(p.read_bytes())
    h.update(" ".join(FLAGS).encode())
    lammps_h = include / "lammps.h"
    h.update(lammps_h.read_bytes() if lammps_h.exists() else b"")
    version = include / "version.h"
    h.update(version.read_bytes() if version.exists() else b"")
    return h.hexdigest()[:12]


def plugin_path(build: bool = True) -> Path:
    """Path of the plugin library for the installed LAMMPS, compiled first if needed (``build``)."""
    include = _lammps_dir() / "include" / "lammps"
    lib = BUILD_DIR / f"cdem_bonds-{_digest(include)}.so"
    if lib.exists() or not build:
        return lib
    BUILD_DIR.mkdir(parents=True, exist_ok=True)
    with open(BUILD_DIR / ".lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if lib.exists():  # another rank built it while this one waited
            return lib
        compiler = Path(sys.executable).parent / "mpicxx"
        if not compiler.exists():
            raise PluginBuildError(
                f"{compiler}: missing (the mpich wheel's compiler wrapper; pip install 'lammps[mpi]')"
            )
        tmp = lib.with_suffix(f".{os.getpid()}.tmp")
        cmd = [
            str(compiler),
            *FLAGS,
            f"-I{include}",
            *[str(p) for p in _sources() if p.suffix == ".cpp"],
            "-o",
            str(tmp),
        ]
        res = subprocess.run(cmd, capture_output=True, text=True)
        if res.returncode != 0:
            tmp.unlink(missing_ok=True)
            raise PluginBuildError(f"compiling the bond plugin failed ({' '.join(cmd)}):\n{res.stderr.strip()[-4000:]}")
        os.replace(tmp, lib)
        for old in BUILD_DIR.glob("cdem_bonds-*.so"):
            if old != lib:
                old.unlink(missing_ok=True)
    return lib


def copy_into(folder: Path) -> Path:
    """Copy the plugin to ``folder/plugin/cdem_bonds.so`` (``cdem.paths.PLUGIN_FILE``; atomically, and only
    when the copy there is not this build) so that the run folder's decks load it by a relative path and run
    as they are under the bare ``lmp``."""
    lib = plugin_path()
    dst = Path(folder) / PLUGIN_FILE
    if not (dst.exists() and filecmp.cmp(lib, dst, shallow=False)):
        dst.parent.mkdir(parents=True, exist_ok=True)
        tmp = dst.with_suffix(f".{os.getpid()}.tmp")
        shutil.copyfile(lib, tmp)
        os.replace(tmp, dst)
    return dst
