"""Broken bonds as LAMMPS writes them (``dump local`` of the bond style's store/local fix), read frame by
frame (``postproc.dumps``) into one table: id1, id2, step, x, y, z (m, the bond's centre at breakage)
and, where stored, xref, yref, zref (at bonding). Empty chunks (header only) are skipped."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

COLUMNS = ["id1", "id2", "step", "x", "y", "z", "xref", "yref", "zref"]


def read_broken_bonds(path: str | Path) -> pd.DataFrame:
    """All broken bonds in a dump local file, sorted by the step of breakage (stable)."""
    from .dumps import iter_frames  # noqa: PLC0415

    path = Path(path)
    parts = [f.data for f in iter_frames(path) if len(f.data)] if path.exists() else []
    if not parts:
        df = pd.DataFrame({c: pd.Series(dtype=np.int64 if c in ("id1", "id2", "step") else float) for c in COLUMNS[:6]})
        return df
    df = pd.concat(parts, ignore_index=True)
    df.columns = COLUMNS[: df.shape[1]]
    for c in ("id1", "id2", "step"):
        df[c] = df[c].astype(np.int64)
    return df.sort_values("step", kind="stable").reset_index(drop=True)
