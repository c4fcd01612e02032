"""A run folder as an MDAnalysis ``Universe``: the particles as atoms, the bonds at the start of loading
as bonds, each distinct frame under ``dumps/`` as a trajectory frame.

Units (MDAnalysis does not convert them; its own defaults, Angstrom and ps, do not apply):

========================  =====================================================
positions, box, radii     mm (the engine's m x 1000)
time                      ms (step x the loading time step)
velocities                mm/ms, numerically the engine's m/s
forces                    N, as dumped
masses                    kg
========================  =====================================================

Millimetres keep a specimen's coordinates at tens to hundreds, which MDAnalysis' float32 arrays hold
to about 1e-5 mm and fixed-width writers such as PDB (three decimals) to 1 um.

The trajectory is read lazily, one dump file per frame (a run folder writes one file per frame), so only
the current frame is in memory. ``u.transfer_to_memory()`` loads every frame, but MDAnalysis' memory
reader then spaces the times evenly: the exact ones stay in ``RunFolderReader.times`` and ``.steps``.
"""

from __future__ import annotations

from pathlib import Path
from typing import ClassVar

import MDAnalysis as mda
import numpy as np
import pandas as pd
from MDAnalysis.coordinates.base import ReaderBase
from MDAnalysis.coordinates.timestep import Timestep
from MDAnalysis.lib.util import store_init_arguments

from cdem.bounded import Lines, open_text
from cdem.errors import RunFolderError
from cdem.lammps_data import read_data

from .checks import check_atom_frame
from .dumps import Frame, FrameRef
from .run_folder import RunFolder

MM_PER_M = 1e3
MS_PER_S = 1e3
_POS, _VEL, _FORCE = ["x", "y", "z"], ["vx", "vy", "vz"], ["fx", "fy", "fz"]


def distinct_frames(refs: list[FrameRef]) -> list[tuple[FrameRef, str]]:
    """The frames in step order, one per step, each with the labels of every file at that step
    (``'peak,final'`` when the run stopped at its peak). Files at one step hold the same state: the first
    of ``RunFolder.frames`` (initial, periodic, peak, final) is read."""
    out: list[tuple[FrameRef, list[str]]] = []
    for ref in sorted(refs, key=lambda r: r.step):  # stable: keeps RunFolder.frames' order at a step
        if out and out[-1][0].step == ref.step:
            if ref.label and ref.label not in out[-1][1]:
                out[-1][1].append(ref.label)
            continue
        out.append((ref, [ref.label] if ref.label else []))
    return [(ref, ",".join(labels)) for ref, labels in out]


def _header_n_atoms(path: Path, root: Path | None = None) -> int:
    """The ``ITEM: NUMBER OF ATOMS`` of a dump file's first frame, read from its header only (bounded)."""
    with open_text(path, "dump", root) as fh:
        src = Lines(fh, path)
        while (line := src.next()) is not None and not line.startswith("ITEM: ATOMS"):
            if line.startswith("ITEM: NUMBER OF"):
                try:
                    return int((src.next() or "").split()[0])
                except (ValueError, IndexError):
                    raise src.error("the number of atoms is not a whole number") from None
            if src.number > 20:
                break
    raise RunFolderError(f"{path}: no ITEM: NUMBER OF ATOMS in its header")


def _checked(ref: FrameRef) -> Frame:
    """A frame, read and checked as every frame of a run folder (``cdem.postproc.checks.check_atom_frame``)."""
    frame = ref.read()
    check_atom_frame(frame.data, ref.path)
    return frame


def _sorted_by_id(frame: Frame) -> pd.DataFrame:
    return frame.data.sort_values("id", kind="stable").reset_index(drop=True)


def _data_file(run: RunFolder) -> Path | None:
    """The data file the loading read (the same one ``RunFolder.bonds_at_start`` reads)."""
    for name in ("loading.data", "specimen.data"):
        p = run.path / "specimen" / name
        if p.exists():
            return p
    return None


def read_data_atoms(path: str | Path, root: str | Path | None = None) -> pd.DataFrame:
    """id, type, diameter (m) and density (kg/m^3) of the atoms of a LAMMPS data file written for
    atom_style bpm/sphere (``id mol type diameter density x y z``), read and checked by ``cdem.lammps_data``."""
    data = read_data(path, root)
    if data.atom_style not in ("", "bpm/sphere", "sphere/bpm"):
        raise RunFolderError(f"{path}: Atoms are {data.atom_style!r}, not bpm/sphere")
    a = data.atoms
    if a.shape[1] < 8:
        raise RunFolderError(f"{path}: an Atoms row has fewer than the 8 columns of bpm/sphere")
    return pd.DataFrame(
        {"id": a[:, 0].astype(np.int64), "type": a[:, 2].astype(np.int64), "diameter": a[:, 3], "density": a[:, 4]}
    )


class RunFolderReader(ReaderBase):
    """MDAnalysis trajectory of a run folder's frames (``filename``: the folder), one dump file per frame,
    read when the frame is visited. Atoms are in the order of their LAMMPS id. Each timestep carries
    ``ts.data['step']`` (engine step) and ``ts.data['label']`` ('initial', 'peak', 'final', joined by
    commas when several files share a step, or '' for a periodic frame). ``ts.time`` is step x
    ``timestep_ms`` (the loading stage's time step, ms), or the step itself where the folder records no
    time step (``timestep_ms`` None). Other units: see the module."""

    units: ClassVar[dict] = {"length": None, "time": None, "velocity": None, "force": None}

    @store_init_arguments
    def __init__(self, filename, convert_units: bool = False, **kwargs):
        super().__init__(filename, convert_units=convert_units, **kwargs)
        run = self.run = RunFolder(filename)
        frames = distinct_frames(run.frames)
        if not frames:
            raise RunFolderError(f"{run.path / 'dumps'}: no atoms.*.dump frames")
        self._refs = [r for r, _ in frames]
        self._labels = [label for _, label in frames]
        self.n_frames = len(self._refs)
        counts = [_header_n_atoms(r.path, run.path) for r in self._refs]
        for ref, n in zip(self._refs, counts):
            if n != counts[0]:
                raise RunFolderError(
                    f"{ref.path}: the frame at step {ref.step} holds {n} atoms, the first frame "
                    f"({self._refs[0].path.name}, step {self._refs[0].step}) {counts[0]}: atoms were lost or "
                    "added during the run, and a trajectory needs the same atoms in every frame"
                )
        first = _sorted_by_id(_checked(self._refs[0]))
        self._first: pd.DataFrame | None = first  # the topology's source; universe() lets it go
        self.ids = first["id"].to_numpy()
        self.n_atoms = len(self.ids)
        if kwargs.get("n_atoms") not in (None, self.n_atoms):
            raise ValueError(f"{filename}: {self.n_atoms} atoms, not {kwargs['n_atoms']}")
        if np.any(np.diff(self.ids) == 0):
            raise RunFolderError(f"{self._refs[0].path}: atom ids repeat")
        self._has_vel = all(c in first for c in _VEL)
        self._has_force = all(c in first for c in _FORCE)
        try:
            dt_ms = run.timestep * MS_PER_S
        except (RunFolderError, KeyError, IndexError, ZeroDivisionError, FileNotFoundError):
            dt_ms = None  # no summary.json nor history: time is the step number
        self.timestep_ms = dt_ms
        self.times = np.array([r.step * (dt_ms if dt_ms else 1.0) for r in self._refs])
        self.ts = Timestep(
            self.n_atoms, velocities=self._has_vel, forces=self._has_force, reader=self, **self._ts_kwargs
        )
        self._read_frame(0)

    @property
    def steps(self) -> np.ndarray:
        """Engine step of each frame."""
        return np.array([r.step for r in self._refs], dtype=np.int64)

    @property
    def labels(self) -> list[str]:
        """Label of each frame ('' for a periodic one)."""
        return list(self._labels)

    @property
    def frame_files(self) -> list[Path]:
        """Dump file of each frame."""
        return [r.path for r in self._refs]

    def _get_dt(self) -> float:
        """ms between the first two frames (the frames are not evenly spaced: ``ts.time`` is exact)."""
        return float(self.times[1] - self.times[0]) if self.n_frames > 1 else 0.0

    def _read_frame(self, i: int) -> Timestep:
        ref = self._refs[i]
        frame = _checked(ref)  # the ids against the first frame's: below
        df = _sorted_by_id(frame)
        ids = df["id"].to_numpy()
        if not np.array_equal(ids, self.ids):
            missing = np.setdiff1d(self.ids, ids)[:5].tolist()
            extra = np.setdiff1d(ids, self.ids)[:5].tolist()
            raise RunFolderError(
                f"{ref.path}: the frame at step {ref.step} holds other atoms than the first "
                f"frame (ids missing: {missing}, new: {extra})"
            )
        ts = self.ts
        ts.frame = i
        ts.positions = df[_POS].to_numpy() * MM_PER_M
        if self._has_vel:
            ts.velocities = df[_VEL].to_numpy()  # m/s = mm/ms
        if self._has_force:
            ts.forces = df[_FORCE].to_numpy()
        lengths = (frame.box[:, 1] - frame.box[:, 0]) * MM_PER_M
        ts.dimensions = np.concatenate([lengths, [90.0, 90.0, 90.0]])
        ts.time = float(self.times[i])
        ts.data["step"] = int(ref.step)
        ts.data["label"] = self._labels[i]
        return ts

    def _read_next_timestep(self, ts=None) -> Timestep:
        if self.ts.frame + 1 >= self.n_frames:
            raise OSError("trying to go over trajectory limit")
        return self._read_frame(self.ts.frame + 1)

    def _reopen(self) -> None:
        self.ts.frame = -1

    def close(self) -> None:
        pass


def universe(folder: str | Path) -> mda.Universe:
    """The run folder ``folder`` as an MDAnalysis Universe.

    Atoms, in the order of their LAMMPS id, carry ``ids``, ``types`` (the atom type, a string), ``names``
    ('C' concrete, 'S' steel, from the specimen report's type map; the type where the folder has none),
    ``radii`` (mm) and ``masses`` (kg, from the diameter and density of the data file the loading read);
    ``bonds`` are the bonds at the start of loading (``RunFolder.bonds_at_start``). The trajectory
    (:class:`RunFolderReader`) holds one frame per distinct step of ``dumps/``, in step order: the initial,
    periodic, peak and final dumps, a step's files read once. Box ``dimensions`` are the engine's box
    edges (mm, right angles); positions are not shifted to the box's origin. The engine's box is not
    periodic, while MDAnalysis treats a box as periodic: distances longer than a box edge less the
    specimen's extent would be taken across the box.

    Raises ``RunFolderError`` when a frame holds other atoms than the first (atoms lost or added during
    the run), naming the frame, and when a bond or atom of the data file does not match the frames.
    """
    reader = RunFolderReader(str(folder))
    run = reader.run
    first, reader._first = reader._first, None
    ids = reader.ids
    n = reader.n_atoms
    u = mda.Universe.empty(n, n_residues=1, atom_resindex=np.zeros(n, dtype=int), trajectory=False)
    types = first["type"].to_numpy()
    u.add_TopologyAttr("ids", ids)
    u.add_TopologyAttr("types", types.astype(str))
    n_concrete = run.n_concrete_types
    names = types.astype(str) if n_concrete is None else np.where(types > n_concrete, "S", "C")
    u.add_TopologyAttr("names", names)

    data_path = _data_file(run)
    atoms = None
    if data_path is not None:
        atoms = read_data_atoms(data_path, run.path).set_index("id")
        absent = np.setdiff1d(ids, atoms.index.to_numpy())
        if len(absent):
            raise RunFolderError(f"{data_path}: atoms {absent[:5].tolist()} of the frames are not in the file")
        atoms = atoms.loc[ids]
    if "radius" in first:
        radii_m = first["radius"].to_numpy()
    elif atoms is not None:
        radii_m = atoms["diameter"].to_numpy() / 2.0
    else:
        radii_m = None
    if radii_m is not None:
        u.add_TopologyAttr("radii", radii_m * MM_PER_M)
    if atoms is not None:
        r_data = atoms["diameter"].to_numpy() / 2.0
        u.add_TopologyAttr("masses", 4.0 / 3.0 * np.pi * r_data**3 * atoms["density"].to_numpy())

    bonds = run.bonds_at_start
    if len(bonds):
        idx = np.searchsorted(ids, bonds)
        idx = np.clip(idx, 0, n - 1)
        bad = ids[idx] != bonds
        if bad.any():
            raise RunFolderError(
                f"{run.path / 'specimen'}: the bonds name atoms {bonds[bad][:5].tolist()} that the frames do not hold"
            )
        u.add_TopologyAttr("bonds", [tuple(p) for p in idx.tolist()])
    u.trajectory = reader
    return u
