"""Crack apertures (docs/method/cracks.md): for each bond broken by a frame, its normal opening (centre distance now
minus at bonding) and its tangential slip since it broke (relative displacement of the two centres
from the last frame before the break to now, less its part along the bond), in m.
The aperture is their sum.

``ApertureTracker`` streams the frames in step order and keeps, per crack, only the relative position
of its two particles in the latest frame before its break, so the frames never sit in memory together.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from .fragments import id_lookup, pair_rows


def _relative(frame: pd.DataFrame, id1: np.ndarray, id2: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """x(id1) - x(id2) in the frame, and a mask of the pairs whose two atoms are in it."""
    rows, ok = pair_rows(id_lookup(frame["id"].to_numpy()), np.c_[id1, id2])
    x = frame[["x", "y", "z"]].to_numpy()
    rel = np.zeros((len(id1), 3))
    rel[ok] = x[rows[ok, 0]] - x[rows[ok, 1]]
    return rel, ok


class ApertureTracker:
    def __init__(self, cracks: pd.DataFrame, initial: pd.DataFrame):
        self.id1 = cracks["id1"].to_numpy(dtype=np.int64)
        self.id2 = cracks["id2"].to_numpy(dtype=np.int64)
        self.step = cracks["step"].to_numpy(dtype=np.int64)
        self.d0, _ = _relative(initial, self.id1, self.id2)
        self.len0 = np.linalg.norm(self.d0, axis=1)
        self.n = self.d0 / np.where(self.len0 == 0.0, 1.0, self.len0)[:, None]
        self.ref = self.d0.copy()

    def measure(self, frame: pd.DataFrame, frame_step: int, update: bool = True) -> pd.DataFrame:
        """Apertures of the cracks broken by ``frame_step`` whose particles are in the frame; with
        ``update`` the frame becomes the slip reference of the cracks that break at or after it."""
        rel, ok = _relative(frame, self.id1, self.id2)
        sel = ok & (self.step <= frame_step)
        du = rel[sel] - self.ref[sel]
        n = self.n[sel]
        slip = np.linalg.norm(du - np.sum(du * n, axis=1)[:, None] * n, axis=1)
        opening = np.linalg.norm(rel[sel], axis=1) - self.len0[sel]
        if update:
            later = ok & (self.step >= frame_step)
            self.ref[later] = rel[later]
        return pd.DataFrame(
            {
                "id1": self.id1[sel],
                "id2": self.id2[sel],
                "step": self.step[sel],
                "normal_opening_m": opening,
                "tangential_slip_m": slip,
                "aperture_m": opening + slip,
            }
        )
