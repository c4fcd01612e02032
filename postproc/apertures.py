"""Crack apertures (SPEC.md): for each bond broken by a frame, its normal opening (centre distance now
minus at bonding) and its tangential slip since it broke (relative displacement of the two centres
from the last frame before the break to now, less its part along the bond), in m.
The aperture is their sum, as SPEC.md defines it.
"""

from __future__ import annotations

import numpy as np
import pandas as pd


def _positions(frame: pd.DataFrame, ids: np.ndarray) -> np.ndarray:
    f = frame.set_index("id")
    return f.loc[ids, ["x", "y", "z"]].to_numpy()


def apertures(cracks: pd.DataFrame, initial: pd.DataFrame, before: dict[int, pd.DataFrame],
              current: pd.DataFrame) -> pd.DataFrame:
    """Openings of the cracks (rows of the catalogue with id1, id2, step) present in ``current``.

    ``initial``: the frame at bonding; ``before``: frames by step, the reference for the slip of a
    crack is the latest of them at or before its break (the initial frame if none)."""
    present = set(current["id"].to_numpy().tolist())
    keep = cracks["id1"].isin(present) & cracks["id2"].isin(present)
    c = cracks[keep]
    id1, id2 = c["id1"].to_numpy(), c["id2"].to_numpy()
    x0a, x0b = _positions(initial, id1), _positions(initial, id2)
    d0 = x0a - x0b
    n = d0 / np.linalg.norm(d0, axis=1)[:, None]
    xa, xb = _positions(current, id1), _positions(current, id2)
    opening = np.linalg.norm(xa - xb, axis=1) - np.linalg.norm(d0, axis=1)
    steps = np.array(sorted(before))
    rel_ref = d0.copy()
    if len(steps):
        which = np.searchsorted(steps, c["step"].to_numpy(), side="right") - 1
        for k in np.unique(which[which >= 0]):
            sel = which == k
            frame = before[int(steps[k])]
            rel_ref[sel] = _positions(frame, id1[sel]) - _positions(frame, id2[sel])
    du = (xa - xb) - rel_ref
    slip = np.linalg.norm(du - np.sum(du * n, axis=1)[:, None] * n, axis=1)
    return pd.DataFrame({"id1": id1, "id2": id2, "step": c["step"].to_numpy(), "normal_opening_m": opening,
                         "tangential_slip_m": slip, "aperture_m": opening + slip})
