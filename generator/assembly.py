"""Geometry of a sphere assembly in a cylinder: neighbour pairs, coordination, 4-core pruning and the
locked-in isotropic stress (Love-Weber sum of normal contact forces). Lengths in m, forces in N."""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree


def neighbour_pairs(x: np.ndarray, r: np.ndarray, gap: float) -> tuple[np.ndarray, np.ndarray]:
    """Pairs (i < j) whose surface gap is <= ``gap`` (overlaps included) and their gaps (negative = overlap)."""
    tree = cKDTree(x)
    pairs = tree.query_pairs(2.0 * float(r.max()) + gap, output_type="ndarray")
    if len(pairs) == 0:
        return np.empty((0, 2), dtype=int), np.empty(0)
    d = np.linalg.norm(x[pairs[:, 0]] - x[pairs[:, 1]], axis=1)
    g = d - r[pairs[:, 0]] - r[pairs[:, 1]]
    keep = g <= gap
    return pairs[keep], g[keep]


def coordination(pairs: np.ndarray, n: int) -> np.ndarray:
    """Number of partners of each particle."""
    return np.bincount(pairs.ravel(), minlength=n) if len(pairs) else np.zeros(n, dtype=int)


def k_core(pairs: np.ndarray, n: int, k: int) -> np.ndarray:
    """Mask of particles in the k-core of the partner graph (iteratively drop those with < k partners)."""
    keep = np.ones(n, dtype=bool)
    if k <= 0:
        return keep
    while True:
        live = pairs[keep[pairs[:, 0]] & keep[pairs[:, 1]]]
        z = coordination(live, n)
        drop = keep & (z < k)
        if not drop.any():
            return keep
        keep &= ~drop


def cylinder_wall_overlaps(x: np.ndarray, r: np.ndarray, radius: float, zlo: float, zhi: float):
    """Overlaps (m) of each particle with the mould's side, bottom and top (0 where not touching)."""
    rho = np.hypot(x[:, 0], x[:, 1])
    side = np.clip(rho + r - radius, 0.0, None)
    bottom = np.clip(zlo - (x[:, 2] - r), 0.0, None)
    top = np.clip(x[:, 2] + r - zhi, 0.0, None)
    return side, bottom, top


def box_wall_overlaps(x: np.ndarray, r: np.ndarray, half: tuple[float, float, float]):
    """Overlaps (m) of each particle with the six faces of a box centred at the origin."""
    out = []
    for axis in range(3):
        out.append(np.clip(x[:, axis] + r - half[axis], 0.0, None))
        out.append(np.clip(-half[axis] - (x[:, axis] - r), 0.0, None))
    return tuple(out)


def mould_overlaps(x: np.ndarray, r: np.ndarray, shape: str, half: tuple[float, float, float]):
    """Overlaps with the mould of a cylinder (axis z, radius half[0]) or a box."""
    if shape == "cylinder":
        return cylinder_wall_overlaps(x, r, half[0], -half[2], half[2])
    return box_wall_overlaps(x, r, half)


def isotropic_stress(
    x: np.ndarray,
    r: np.ndarray,
    pairs: np.ndarray,
    gaps: np.ndarray,
    kn_pair: np.ndarray,
    wall_overlaps: tuple[np.ndarray, ...],
    kn_wall: float,
    volume: float,
) -> float:
    """Mean compressive stress p = sum_c |f_c| |l_c| / (3 V) over particle and wall contacts (Pa, > 0 compressive).

    Normal forces only (frictionless packing): f = kn * overlap; l is the centre-to-centre distance for
    particle pairs and the centre-to-contact distance for walls.
    """
    over = np.clip(-gaps, 0.0, None)
    d = r[pairs[:, 0]] + r[pairs[:, 1]] + gaps
    total = float(np.sum(kn_pair * over * d))
    for w in wall_overlaps:
        total += float(np.sum(kn_wall * w * (r - w)))
    return total / (3.0 * volume)


def solid_fraction(r: np.ndarray, volume: float) -> float:
    return float(np.sum(4.0 / 3.0 * np.pi * r**3) / volume)
