"""Random sequential placement of spheres without overlap inside a cylinder (axis z, centred at 0).

Largest first. Each placed sphere is registered in every grid cell its bounding box touches, so a
candidate only needs the cells of its own box: two overlapping spheres always share a cell. Lengths in m.
"""

from __future__ import annotations

import numpy as np

from cdem.errors import SpecimenError


def place_in_cylinder(radii: np.ndarray, radius: float, height: float, rng: np.random.Generator,
                      max_tries: int = 2000) -> np.ndarray:
    """Centres (n, 3) for spheres of the given radii, each fully inside the cylinder."""
    n = len(radii)
    order = np.argsort(-radii, kind="stable")
    cell = 2.0 * float(np.median(radii))
    lo = np.array([-radius, -radius, -height / 2.0])
    dims = np.maximum(1, np.ceil(np.array([2 * radius, 2 * radius, height]) / cell).astype(int))
    grid: dict[tuple[int, int, int], list[int]] = {}
    pos = np.zeros((n, 3))
    placed = np.zeros(n, dtype=bool)
    for idx in order:
        r = radii[idx]
        ok = False
        for _ in range(max_tries):
            rho = (radius - r) * np.sqrt(rng.random())
            phi = 2.0 * np.pi * rng.random()
            p = np.array([rho * np.cos(phi), rho * np.sin(phi), (rng.random() - 0.5) * (height - 2 * r)])
            reach = r  # every sphere is registered in all cells its box touches
            c0 = np.clip(((p - reach - lo) // cell).astype(int), 0, dims - 1)
            c1 = np.clip(((p + reach - lo) // cell).astype(int), 0, dims - 1)
            near: list[int] = []
            for i in range(c0[0], c1[0] + 1):
                for j in range(c0[1], c1[1] + 1):
                    for k in range(c0[2], c1[2] + 1):
                        near.extend(grid.get((i, j, k), ()))
            if near:
                idxs = np.fromiter(set(near), dtype=int)
                d2 = ((pos[idxs] - p) ** 2).sum(axis=1)
                if np.any(d2 < (radii[idxs] + r) ** 2):
                    continue
            ok = True
            break
        if not ok:
            raise SpecimenError(
                f"could not place particle {int(placed.sum()) + 1} of {n} without overlap after {max_tries} tries; "
                "lower packing.initial_fraction"
            )
        pos[idx] = p
        placed[idx] = True
        c0 = np.clip(((p - r - lo) // cell).astype(int), 0, dims - 1)
        c1 = np.clip(((p + r - lo) // cell).astype(int), 0, dims - 1)
        for i in range(c0[0], c1[0] + 1):
            for j in range(c0[1], c1[1] + 1):
                for k in range(c0[2], c1[2] + 1):
                    grid.setdefault((i, j, k), []).append(int(idx))
    return pos
