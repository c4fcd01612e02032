"""Measurement spheres (docs/method/cracks.md): stress, strain, porosity and coordination inside a sphere.

Stress is the Love-Weber average over the particles whose centre lies inside the sphere:
sigma_ij = -(1 - n) / sum(V_p) * sum_p sum_c (x_c - x_p)_i F_c,j, compressive negative. The engine
tallies each particle's share of that double sum over its contacts and intact bonds as its per-atom
virial (``compute stress/atom NULL virial``: pair and bond terms, no kinetic part, stress x volume
with compression negative), so the sphere's stress is (1 - n) / sum(V_p) times the sum of those.
Strain is the symmetric part of the displacement gradient that best fits (least squares) the
displacements of the particles inside, between a reference frame and the current one.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

STRESS_COLUMNS = ["c_stress[1]", "c_stress[2]", "c_stress[3]", "c_stress[4]", "c_stress[5]", "c_stress[6]"]
# LAMMPS' per-atom stress order: xx, yy, zz, xy, xz, yz
_VOIGT = [(0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2)]


@dataclass(frozen=True)
class Sphere:
    """A measurement sphere: centre (m, 3) and radius (m)."""

    centre: tuple[float, float, float]
    radius: float
    name: str = ""

    def inside(self, x: np.ndarray) -> np.ndarray:
        return np.linalg.norm(np.asarray(x) - np.asarray(self.centre), axis=1) <= self.radius


def tensor_from_voigt(v: np.ndarray) -> np.ndarray:
    """3 x 3 symmetric tensor from (xx, yy, zz, xy, xz, yz)."""
    t = np.zeros((3, 3))
    for k, (i, j) in enumerate(_VOIGT):
        t[i, j] = t[j, i] = v[k]
    return t


def solid_volume_inside(sphere: Sphere, x: np.ndarray, r: np.ndarray) -> float:
    """m^3 of particle material inside the sphere: the exact sphere-sphere intersection of every particle."""
    big = float(sphere.radius)
    d = np.linalg.norm(np.asarray(x) - np.asarray(sphere.centre), axis=1)
    r = np.asarray(r, dtype=float)
    vol = np.zeros(len(r))
    whole = d <= big - r
    vol[whole] = 4.0 / 3.0 * np.pi * r[whole] ** 3
    engulf = d <= r - big
    vol[engulf] = 4.0 / 3.0 * np.pi * big**3
    lens = ~whole & ~engulf & (d < big + r)
    dl, rl = d[lens], r[lens]
    vol[lens] = (
        np.pi
        * (big + rl - dl) ** 2
        * (dl**2 + 2 * dl * rl - 3 * rl**2 + 2 * dl * big + 6 * rl * big - 3 * big**2)
        / (12.0 * dl)
    )
    return float(vol.sum())


def porosity_inside(sphere: Sphere, x: np.ndarray, r: np.ndarray) -> float:
    """Porosity of the sphere's volume: 1 - (particle material inside it, cut exactly) / (sphere volume).

    With this porosity the Love-Weber estimate does not depend on how many particle centres happen
    to fall inside: (1 - n) / sum(V_p) rescales the sum over those particles to the sphere's volume."""
    v_sphere = 4.0 / 3.0 * np.pi * sphere.radius**3
    return 1.0 - solid_volume_inside(sphere, x, r) / v_sphere


def sphere_stress(sphere: Sphere, atoms: pd.DataFrame) -> np.ndarray:
    """Love-Weber stress (Pa, 3 x 3, compressive negative) from a frame with per-atom virial stress."""
    x = atoms[["x", "y", "z"]].to_numpy()
    sel = sphere.inside(x)
    if not sel.any():
        return np.full((3, 3), np.nan)
    r = atoms["radius"].to_numpy()[sel]
    v_p = np.sum(4.0 / 3.0 * np.pi * r**3)
    n = porosity_inside(sphere, x, atoms["radius"].to_numpy())
    total = atoms.loc[sel, STRESS_COLUMNS].to_numpy().sum(axis=0)
    return tensor_from_voigt((1.0 - n) / v_p * total)


def best_fit_strain(x0: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Symmetric part of the displacement gradient G (u = a + G x0) fitted by least squares (3D).

    x0 (n, 3) reference positions (m), u (n, 3) displacements (m); needs at least 4 points not in a plane."""
    x0 = np.asarray(x0, dtype=float)
    u = np.asarray(u, dtype=float)
    if len(x0) < 4:
        return np.full((3, 3), np.nan)
    xc = x0 - x0.mean(axis=0)
    uc = u - u.mean(axis=0)
    a = xc.T @ xc
    if np.linalg.matrix_rank(a) < 3:
        return np.full((3, 3), np.nan)
    g = np.linalg.solve(a, xc.T @ uc).T  # g[i, j] = du_i / dx_j
    return 0.5 * (g + g.T)


def sphere_strain(sphere: Sphere, reference: pd.DataFrame, current: pd.DataFrame) -> np.ndarray:
    """Best-fit strain of the particles inside the sphere in the reference frame, matched by id."""
    ref = reference.set_index("id")
    cur = current.set_index("id")
    x0 = ref[["x", "y", "z"]].to_numpy()
    ids = ref.index[sphere.inside(x0)]
    ids = ids[ids.isin(cur.index)]
    p0 = ref.loc[ids, ["x", "y", "z"]].to_numpy()
    p1 = cur.loc[ids, ["x", "y", "z"]].to_numpy()
    return best_fit_strain(p0, p1 - p0)


def coordination(atoms: pd.DataFrame, sel: np.ndarray | None = None) -> dict[str, float]:
    """Coordination numbers of the selected particles (all by default): contacts and bonds counted per
    particle by the engine. Z = 2 Nc / Np with Nc = half the sum of per-particle counts; the mechanical
    coordination number (Thornton 2000) Z_m = (2 Nc - Np1) / (Np - Np1 - Np0), Np1 and Np0 the particles with
    one and with no interaction: rattlers, which carry no load, are taken out with their contacts."""
    if sel is None:
        sel = np.ones(len(atoms), dtype=bool)
    bonds = atoms["c_bonds_per_atom"].to_numpy()[sel] if "c_bonds_per_atom" in atoms else np.zeros(int(sel.sum()))
    contacts = atoms["c_contacts"].to_numpy()[sel] if "c_contacts" in atoms else np.zeros(int(sel.sum()))
    out = {}
    for name, per in (("bonds", bonds), ("contacts", contacts), ("all", bonds + contacts)):
        n_p = len(per)
        if n_p == 0:
            out[f"Z_{name}"] = out[f"Zm_{name}"] = float("nan")
            continue
        n_c = 0.5 * float(per.sum())
        n1 = int(np.sum(per == 1))
        n0 = int(np.sum(per == 0))
        out[f"Z_{name}"] = 2.0 * n_c / n_p
        denom = n_p - n1 - n0
        out[f"Zm_{name}"] = (2.0 * n_c - n1) / denom if denom > 0 else float("nan")
    return out
