"""The specimen: particles (centres, radii, radius classes) and bonds, written as a LAMMPS data file.

``initial_assembly`` samples the sieve curve and places the particles at a reduced size without
overlap; ``cdem.generator.packing`` then densifies it in the engine. Lengths in m, density kg/m^3.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from cdem.errors import RunFolderError, SpecimenError
from cdem.generator.case import Case
from cdem.generator.case_geometry import specimen_volume
from cdem.io import write_text
from cdem.lammps_data import read_data

from .grading import sample_radii, size_bins
from .micro import RadiusClasses, TypeMap, radius_classes
from .placement import box_sampler, cylinder_sampler, place_spheres
from .reinforcement import SteelLayout, steel_layout, steel_pairs


@dataclass
class Specimen:
    """Concrete particles first, steel spheres (if any) last."""

    x: np.ndarray  # (n, 3) m
    r: np.ndarray  # (n,) m
    types: np.ndarray  # (n,) 1-based: radius class, or steel type (see TypeMap)
    classes: RadiusClasses | None  # concrete radius classes (None: no concrete)
    density: float  # kg/m^3 of the concrete
    bonds: np.ndarray = field(default_factory=lambda: np.empty((0, 2), dtype=int))  # 0-based pairs
    bond_types: np.ndarray = field(default_factory=lambda: np.empty(0, dtype=int))
    n_bond_types: int = 1
    type_map: TypeMap | None = None  # None: concrete classes only
    steel_density: np.ndarray = field(default_factory=lambda: np.empty(0))  # kg/m^3 of each steel sphere

    def __post_init__(self) -> None:
        if self.type_map is None:
            self.type_map = TypeMap(self.classes.n if self.classes is not None else 0)

    @property
    def n(self) -> int:
        return len(self.r)

    @property
    def n_steel(self) -> int:
        return len(self.steel_density)

    @property
    def is_steel(self) -> np.ndarray:
        return self.types > self.type_map.n_concrete

    def densities(self) -> np.ndarray:
        """kg/m^3 of every atom (concrete, then steel)."""
        return np.concatenate([np.full(self.n - self.n_steel, self.density), self.steel_density])

    def fingerprint(self) -> str:
        """Hash of what was built: centres (to 1 nm), radii, types and bonds. Two runs that pack the same
        specimen give the same fingerprint; a change of the generator that moves one sphere changes it."""
        h = hashlib.sha256()
        for part in (
            np.round(self.x * 1e9).astype(np.int64),
            np.round(self.r * 1e9).astype(np.int64),
            self.types.astype(np.int64),
            np.sort(np.sort(self.bonds, axis=1), axis=0).astype(np.int64)
            if len(self.bonds)
            else np.empty(0, dtype=np.int64),
        ):
            h.update(np.ascontiguousarray(part).tobytes())
        return h.hexdigest()[:16]

    def masses(self) -> np.ndarray:
        """kg"""
        return 4.0 / 3.0 * np.pi * self.r**3 * self.densities()

    def bounds(self, margin: float) -> tuple[np.ndarray, np.ndarray]:
        lo = (self.x - self.r[:, None]).min(axis=0) - margin
        hi = (self.x + self.r[:, None]).max(axis=0) + margin
        return lo, hi

    def data_text(self, title: str, margin: float, exact: bool = False) -> str:
        """LAMMPS data file (atom_style bpm/sphere: id mol type diameter density x y z). ``exact``: 17
        significant digits, so the file holds exactly the doubles (the LIGGGHTS hand-over); else 12."""
        lo, hi = self.bounds(margin)
        out = [f"{title}", "", f"{self.n} atoms", f"{self.type_map.n_types} atom types"]
        if len(self.bonds):
            out += [f"{len(self.bonds)} bonds", f"{self.n_bond_types} bond types"]
        out += [
            "",
            f"{lo[0]:.10g} {hi[0]:.10g} xlo xhi",
            f"{lo[1]:.10g} {hi[1]:.10g} ylo yhi",
            f"{lo[2]:.10g} {hi[2]:.10g} zlo zhi",
            "",
            "Atoms # bpm/sphere",
            "",
        ]
        d = 2.0 * self.r
        rho = self.densities()
        p, q = (17, 17) if exact else (12, 10)
        out += [
            f"{i + 1} 0 {self.types[i]} {d[i]:.{p}g} {rho[i]:.{q}g} {self.x[i, 0]:.{p}g} {self.x[i, 1]:.{p}g} "
            f"{self.x[i, 2]:.{p}g}"
            for i in range(self.n)
        ]
        if len(self.bonds):
            out += ["", "Bonds", ""]
            out += [f"{k + 1} {self.bond_types[k]} {a + 1} {b + 1}" for k, (a, b) in enumerate(self.bonds)]
        return "\n".join(out) + "\n"

    def write_data(self, path: str | Path, title: str, margin: float, exact: bool = False) -> None:
        write_text(path, self.data_text(title, margin, exact))


def steel_volume(layout: SteelLayout, density: float) -> float:
    """m^3 of steel (the members' true volume: sphere densities keep the mass per length)."""
    if layout.n == 0:
        return 0.0
    return float(np.sum(4.0 / 3.0 * np.pi * layout.r**3 * layout.density) / density)


def type_map_for(case: Case, classes: RadiusClasses | None, layout: SteelLayout) -> TypeMap:
    return TypeMap(classes.n if classes is not None else 0, tuple(sorted(set(layout.r.round(12).tolist()))))


def initial_assembly(case: Case) -> tuple[Specimen, np.ndarray, float]:
    """Sampled full-size radii and a non-overlapping placement at reduced size, around the steel.

    The steel (if any) sits at its place and full size from the start, as a cage that the concrete is
    cast around; concrete spheres are never placed overlapping it. Returns (specimen at reduced size,
    full-size concrete radii, size scale of the placement).
    """
    rng = np.random.default_rng(case.meta.seed)
    g = case.grading
    layout = steel_layout(case) if case.has_steel else None
    v_steel = steel_volume(layout, case.steel.density) if layout is not None else 0.0
    volume = specimen_volume(case) - v_steel
    bins = size_bins(g.sieve_sizes, g.passing, g.d_min)
    radii = sample_radii(bins, volume * (1.0 - g.porosity), rng)
    if len(radii) > g.max_particles:
        raise SpecimenError(
            f"the case needs {len(radii)} particles, more than grading.max_particles = {g.max_particles}"
        )
    scale = (case.packing.initial_fraction / (1.0 - g.porosity)) ** (1.0 / 3.0)
    s = case.specimen
    half = s.half_extents()
    sampler = cylinder_sampler(s.diameter / 2.0, s.height) if s.shape == "cylinder" else box_sampler(half)
    fx = layout.x if layout is not None else None
    fr = layout.r if layout is not None else None
    x = place_spheres(radii * scale, half, sampler, rng, fixed_x=fx, fixed_r=fr)
    classes = radius_classes(radii, case.packing.n_types)
    types = classes.classify(radii)
    if layout is None:
        spec = Specimen(x=x, r=radii * scale, types=types, classes=classes, density=case.material.density)
        return spec, radii, scale
    tmap = type_map_for(case, classes, layout)
    spec = Specimen(
        x=np.vstack([x, layout.x]),
        r=np.concatenate([radii * scale, layout.r]),
        types=np.concatenate([types, tmap.steel_types(layout.r)]),
        classes=classes,
        density=case.material.density,
        type_map=tmap,
        steel_density=layout.density,
    )
    return spec, radii, scale


def bar_specimen(case: Case) -> Specimen:
    """A steel-only specimen (bar tension): the bar's spheres and their steel bonds."""
    layout = steel_layout(case)
    tmap = type_map_for(case, None, layout)
    types = tmap.steel_types(layout.r)
    pairs = steel_pairs(layout)
    return Specimen(
        x=layout.x,
        r=layout.r,
        types=types,
        classes=None,
        density=case.steel.density,
        bonds=pairs,
        bond_types=tmap.bond_type_of(types[pairs[:, 0]], types[pairs[:, 1]]),
        n_bond_types=len(tmap.bond_kinds()),
        type_map=tmap,
        steel_density=layout.density,
    )


def read_specimen(
    path: str | Path,
    classes: RadiusClasses | None,
    density: float,
    n_bond_types: int,
    type_map: TypeMap | None = None,
    root: str | Path | None = None,
) -> Specimen:
    """Read back a specimen data file written by ``Specimen.write_data`` (checked whole by
    ``cdem.lammps_data.read_data``: a cut or corrupt file is a ``RunFolderError`` naming it)."""
    data = read_data(path, root)
    a = data.atoms
    if a.shape[1] < 8:
        raise RunFolderError(f"{path}: the Atoms rows hold {a.shape[1]} values, not the 8 of bpm/sphere")
    a = a[np.argsort(a[:, 0], kind="stable")]
    types = a[:, 2].astype(int)
    tmap = type_map or TypeMap(classes.n if classes is not None else 0)
    steel = types > tmap.n_concrete
    spec = Specimen(
        x=a[:, 5:8].copy(),
        r=a[:, 3] / 2.0,
        types=types,
        classes=classes,
        density=density,
        n_bond_types=n_bond_types,
        type_map=tmap,
        steel_density=a[steel, 4].copy(),
    )
    b = data.bonds
    if len(b):
        row = np.searchsorted(a[:, 0], b[:, 2:4])  # 0-based rows of the bonds' atoms (ids sorted above)
        spec.bonds = row
        spec.bond_types = b[:, 1]
    return spec


def read_folder_specimen(specimen_dir: str | Path, case: Case, report: dict) -> Specimen:
    """The packed specimen of a run folder's ``specimen/``: its data file, with the radius classes and
    type map that ``report`` (its specimen.json) records, at the case's density."""
    rc = report.get("radius_classes")
    classes = RadiusClasses(np.array(rc["edges"]), np.array(rc["representative"])) if rc else None
    tm = report.get("type_map")
    tmap = TypeMap(tm["n_concrete"], tuple(tm["steel_radii"])) if tm else None
    density = case.material.density if case.has_concrete else case.steel.density
    folder = Path(specimen_dir).parent
    return read_specimen(
        Path(specimen_dir) / "specimen.data", classes, density, report["n_bond_types"], tmap, root=folder
    )
