"""Broken bonds as LAMMPS writes them (``dump local`` of the bond style's store/local fix), read line by
line into one table: id1, id2, step, x, y, z (m, the bond's centre at breakage) and, where stored,
xref, yref, zref (at bonding). Empty chunks (header only) are skipped."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

COLUMNS = ["id1", "id2", "step", "x", "y", "z", "xref", "yref", "zref"]


def read_broken_bonds(path: str | Path) -> pd.DataFrame:
    """All broken bonds in a dump local file, sorted by the step of breakage (stable)."""
    path = Path(path)
    rows: list[list[float]] = []
    if path.exists():
        with path.open() as fh:
            in_entries = False
            for line in fh:
                if line.startswith("ITEM:"):
                    in_entries = line.startswith("ITEM: ENTRIES")
                    continue
                if in_entries and line.strip():
                    rows.append([float(v) for v in line.split()])
    width = max((len(r) for r in rows), default=6)
    df = pd.DataFrame(rows, columns=COLUMNS[:width]) if rows else pd.DataFrame(columns=COLUMNS[:width])
    for c in ("id1", "id2", "step"):
        df[c] = df[c].astype(np.int64)
    return df.sort_values("step", kind="stable").reset_index(drop=True)
