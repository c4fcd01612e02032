"""Hand-over of a LIGGGHTS-packed assembly to the LAMMPS bonded stage.

The worker writes the assembly as the engine holds it (``assembly.npz``: id, x, radius, density, all
doubles). ``packed_specimen`` turns it into an unbonded ``Specimen`` with the same count, radii and
positions, ordered by LIGGGHTS atom id; ``write_data`` keeps every double exactly (17 digits), so
LAMMPS reads the very assembly LIGGGHTS packed. Bonding (``cdem.generator.packing.bond_packed``) follows.
Lengths in m, density kg/m^3.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cdem.bounded import load_npz
from cdem.errors import RunFolderError
from cdem.generator.case import Case

from .micro import radius_classes
from .specimen import Specimen


@dataclass
class Assembly:
    ids: np.ndarray  # LIGGGHTS atom ids, ascending
    x: np.ndarray  # (n, 3) m
    r: np.ndarray  # (n,) m
    density: np.ndarray  # (n,) kg/m^3 as packed (scaled)

    @property
    def n(self) -> int:
        return len(self.r)

    def height(self) -> float:
        """m, from the lowest particle bottom to the highest particle top."""
        return float((self.x[:, 2] + self.r).max() - (self.x[:, 2] - self.r).min())


def read_assembly(path: str | Path) -> Assembly:
    """The worker's assembly.npz, read through ``cdem.bounded.load_npz`` (a regular file within its limit)."""
    data = load_npz(path)
    missing = [k for k in ("id", "x", "radius", "density") if k not in data]
    if missing:
        raise RunFolderError(f"{path}: no '{missing[0]}' array (not the LIGGGHTS worker's assembly)")
    ids = np.asarray(data["id"], dtype=np.int64)
    order = np.argsort(ids, kind="stable")
    return Assembly(
        ids[order], np.asarray(data["x"])[order], np.asarray(data["radius"])[order], np.asarray(data["density"])[order]
    )


def packed_specimen(case: Case, assembly: Assembly) -> Specimen:
    """The packed assembly as an unbonded specimen at the concrete's true density."""
    classes = radius_classes(assembly.r, case.packing.n_types)
    return Specimen(
        x=assembly.x.copy(),
        r=assembly.r.copy(),
        types=classes.classify(assembly.r),
        classes=classes,
        density=case.material.density,
    )


def concrete_volume(case: Case, assembly: Assembly) -> float:
    """m^3 the packed concrete fills: the mould's cross-section times the packed height."""
    s = case.specimen
    area = np.pi * (s.diameter / 2.0) ** 2 if s.shape == "cylinder" else s.length * s.width
    return float(area * assembly.height())
