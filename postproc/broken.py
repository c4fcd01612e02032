"""Broken bonds as LAMMPS writes them (``dump local`` of bpm/rotational's store/local fix or of the
toolkit's fix cdem/bond/breaks), read frame by frame (``cdem.postproc.dumps``) into one table: id1, id2,
step, x, y, z (m, the bond's centre at breakage) and, where stored, xref, yref, zref (at bonding).
The toolkit's bond style adds the failure mode (code 1-4: tension, shear, bending, twisting), the
normal force (N, tension positive), the shear force, bending and twisting moments (N, N m) and the
elastic energy the bond held (J) at breakage. Empty chunks (header only) are skipped."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from .dumps import iter_frames

COLUMNS = ["id1", "id2", "step", "x", "y", "z", "xref", "yref", "zref", "mode_code", "normal_force_N", "shear_force_N",
           "bending_moment_Nm", "twisting_moment_Nm", "energy_J"]
MODE_NAMES = ("tension", "shear", "bending", "twisting")  # mode_code 1-4


def read_broken_bonds(path: str | Path) -> pd.DataFrame:
    """All broken bonds in a dump local file, sorted by the step of breakage (stable)."""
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


def engine_modes(broken: pd.DataFrame) -> dict[str, np.ndarray]:
    """Failure mode names and the energy at breakage (J) recorded by the bond style, row by row."""
    code = broken["mode_code"].to_numpy().astype(int)
    names = np.array(["unknown", *MODE_NAMES], dtype=object)
    return {"mode": names[np.clip(code, 0, len(MODE_NAMES))], "energy_before_J": broken["energy_J"].to_numpy(dtype=float),
            **{c: broken[c].to_numpy(dtype=float) for c in COLUMNS[10:14]}}
