"""Random sequential placement of spheres without overlap inside a cylinder (axis z) or a box, both
centred at the origin, optionally around fixed obstacles (the steel of a reinforced beam).

Largest first. Each placed sphere is registered in every grid cell its bounding box touches, so a
candidate only needs the cells of its own box: two overlapping spheres always share a cell. Lengths in m.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from cdem.errors import SpecimenError

Sampler = Callable[[float, np.random.Generator], np.ndarray]


def cylinder_sampler(radius: float, height: float) -> Sampler:
    """Uniform centres that keep a sphere of radius r inside the cylinder."""

    def sample(r: float, rng: np.random.Generator) -> np.ndarray:
        rho = (radius - r) * np.sqrt(rng.random())
        phi = 2.0 * np.pi * rng.random()
        return np.array([rho * np.cos(phi), rho * np.sin(phi), (rng.random() - 0.5) * (height - 2 * r)])

    return sample


def box_sampler(half: tuple[float, float, float]) -> Sampler:
    """Uniform centres that keep a sphere of radius r inside the box of half sizes ``half``."""
    h = np.asarray(half, dtype=float)

    def sample(r: float, rng: np.random.Generator) -> np.ndarray:
        return (rng.random(3) - 0.5) * 2.0 * (h - r)

    return sample


def place_spheres(
    radii: np.ndarray,
    half: tuple[float, float, float],
    sample: Sampler,
    rng: np.random.Generator,
    fixed_x: np.ndarray | None = None,
    fixed_r: np.ndarray | None = None,
    max_tries: int = 2000,
) -> np.ndarray:
    """Centres (n, 3) for spheres of the given radii inside the domain, overlapping neither each other
    nor the fixed spheres. ``half`` bounds the domain (half sizes along x, y, z)."""
    n = len(radii)
    nf = 0 if fixed_r is None else len(fixed_r)
    all_r = np.concatenate([radii, fixed_r]) if nf else radii
    pos = np.zeros((n + nf, 3))
    if nf:
        pos[n:] = fixed_x
    order = np.argsort(-radii, kind="stable")
    cell = 2.0 * float(np.median(radii))
    lo = -np.asarray(half, dtype=float) - cell
    dims = np.maximum(1, np.ceil((2.0 * np.asarray(half) + 2 * cell) / cell).astype(int))
    grid: dict[tuple[int, int, int], list[int]] = {}

    def cells(p: np.ndarray, r: float):
        c0 = np.clip(((p - r - lo) // cell).astype(int), 0, dims - 1)
        c1 = np.clip(((p + r - lo) // cell).astype(int), 0, dims - 1)
        return [
            (i, j, k) for i in range(c0[0], c1[0] + 1) for j in range(c0[1], c1[1] + 1) for k in range(c0[2], c1[2] + 1)
        ]

    for f in range(n, n + nf):
        for c in cells(pos[f], all_r[f]):
            grid.setdefault(c, []).append(f)
    placed = 0
    for idx in order:
        r = radii[idx]
        for _ in range(max_tries):
            p = sample(r, rng)
            near: list[int] = []
            for c in cells(p, r):
                near.extend(grid.get(c, ()))
            if near:
                idxs = np.fromiter(set(near), dtype=int)
                d2 = ((pos[idxs] - p) ** 2).sum(axis=1)
                if np.any(d2 < (all_r[idxs] + r) ** 2):
                    continue
            break
        else:
            raise SpecimenError(
                f"could not place particle {placed + 1} of {n} without overlap after {max_tries} tries; "
                "lower packing.initial_fraction"
            )
        pos[idx] = p
        placed += 1
        for c in cells(p, r):
            grid.setdefault(c, []).append(int(idx))
    return pos[:n]


def place_in_cylinder(
    radii: np.ndarray, radius: float, height: float, rng: np.random.Generator, max_tries: int = 2000
) -> np.ndarray:
    """Centres (n, 3) for spheres of the given radii, each fully inside the cylinder."""
    return place_spheres(
        radii, (radius, radius, height / 2.0), cylinder_sampler(radius, height), rng, max_tries=max_tries
    )
