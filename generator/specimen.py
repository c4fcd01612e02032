"""The specimen: particles (centres, radii, radius classes) and bonds, written as a LAMMPS data file.

``initial_assembly`` samples the sieve curve and places the particles at a reduced size without
overlap; ``generator.packing`` then densifies it in the engine. Lengths in m, density kg/m^3.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from cdem.io import write_text

from .case import Case, specimen_volume
from .grading import sample_radii, size_bins
from .micro import RadiusClasses, radius_classes
from .placement import place_in_cylinder


@dataclass
class Specimen:
    x: np.ndarray  # (n, 3) m
    r: np.ndarray  # (n,) m
    types: np.ndarray  # (n,) 1-based radius class
    classes: RadiusClasses
    density: float  # kg/m^3
    bonds: np.ndarray = field(default_factory=lambda: np.empty((0, 2), dtype=int))  # 0-based pairs
    bond_types: np.ndarray = field(default_factory=lambda: np.empty(0, dtype=int))
    n_bond_types: int = 1

    @property
    def n(self) -> int:
        return len(self.r)

    def bounds(self, margin: float) -> tuple[np.ndarray, np.ndarray]:
        lo = (self.x - self.r[:, None]).min(axis=0) - margin
        hi = (self.x + self.r[:, None]).max(axis=0) + margin
        return lo, hi

    def data_text(self, title: str, margin: float) -> str:
        """LAMMPS data file (atom_style bpm/sphere: id mol type diameter density x y z)."""
        lo, hi = self.bounds(margin)
        out = [f"{title}", "", f"{self.n} atoms", f"{self.classes.n} atom types"]
        if len(self.bonds):
            out += [f"{len(self.bonds)} bonds", f"{self.n_bond_types} bond types"]
        out += ["", f"{lo[0]:.10g} {hi[0]:.10g} xlo xhi", f"{lo[1]:.10g} {hi[1]:.10g} ylo yhi",
                f"{lo[2]:.10g} {hi[2]:.10g} zlo zhi", "", "Atoms # bpm/sphere", ""]
        d = 2.0 * self.r
        out += [f"{i + 1} 0 {self.types[i]} {d[i]:.12g} {self.density:.10g} {self.x[i, 0]:.12g} {self.x[i, 1]:.12g} {self.x[i, 2]:.12g}"
                for i in range(self.n)]
        if len(self.bonds):
            out += ["", "Bonds", ""]
            out += [f"{k + 1} {self.bond_types[k]} {a + 1} {b + 1}" for k, (a, b) in enumerate(self.bonds)]
        return "\n".join(out) + "\n"

    def write_data(self, path: str | Path, title: str, margin: float) -> None:
        write_text(path, self.data_text(title, margin))


def initial_assembly(case: Case) -> tuple[Specimen, np.ndarray, float]:
    """Sampled full-size radii and a non-overlapping placement at reduced size.

    Returns (specimen at reduced size, full-size radii, size scale of the placement).
    """
    rng = np.random.default_rng(case.meta.seed)
    g = case.grading
    volume = specimen_volume(case)
    bins = size_bins(g.sieve_sizes, g.passing, g.d_min)
    radii = sample_radii(bins, volume * (1.0 - g.porosity), rng)
    if len(radii) > g.max_particles:
        from cdem.errors import SpecimenError  # noqa: PLC0415

        raise SpecimenError(f"the case needs {len(radii)} particles, more than grading.max_particles = {g.max_particles}")
    scale = (case.packing.initial_fraction / (1.0 - g.porosity)) ** (1.0 / 3.0)
    s = case.specimen
    x = place_in_cylinder(radii * scale, s.diameter / 2.0, s.height, rng)
    classes = radius_classes(radii, case.packing.n_types)
    spec = Specimen(x=x, r=radii * scale, types=classes.classify(radii), classes=classes, density=case.material.density)
    return spec, radii, scale



def read_specimen(path: str | Path, classes: RadiusClasses, density: float, n_bond_types: int) -> Specimen:
    """Read back a specimen data file written by ``Specimen.write_data``."""
    lines = Path(path).read_text().splitlines()
    atoms, bonds = [], []
    section = None
    for line in lines:
        s = line.strip()
        if not s:
            continue
        if s.startswith("Atoms"):
            section = "atoms"
            continue
        if s == "Bonds":
            section = "bonds"
            continue
        if section == "atoms":
            atoms.append(s.split())
        elif section == "bonds":
            bonds.append(s.split())
    a = np.array(atoms, dtype=float)
    order = np.argsort(a[:, 0])
    a = a[order]
    spec = Specimen(x=a[:, 5:8].copy(), r=a[:, 3] / 2.0, types=a[:, 2].astype(int), classes=classes, density=density,
                    n_bond_types=n_bond_types)
    if bonds:
        b = np.array(bonds, dtype=int)
        spec.bonds = b[:, 2:4] - 1
        spec.bond_types = b[:, 1]
    return spec
