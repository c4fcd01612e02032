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

from cdem.bounded import TABLE_VALUES_LIMIT
from cdem.errors import RunFolderError

from .dumps import iter_frames

COLUMNS = [
    "id1",
    "id2",
    "step",
    "x",
    "y",
    "z",
    "xref",
    "yref",
    "zref",
    "mode_code",
    "normal_force_N",
    "shear_force_N",
    "bending_moment_Nm",
    "twisting_moment_Nm",
    "energy_J",
]
MODE_NAMES = ("tension", "shear", "bending", "twisting")  # mode_code 1-4


def read_broken_bonds(path: str | Path, root: str | Path | None = None) -> pd.DataFrame:
    """All broken bonds in a dump local file, sorted by the step of breakage (stable). The file is read
    through ``iter_frames`` (bounded and checked, a link only inside ``root``); the table may hold at most
    ``TABLE_VALUES_LIMIT`` values, its columns are the ones the engine writes (``COLUMNS``, in order)."""
    path = Path(path)
    parts, values = [], 0
    for f in iter_frames(path, root=root) if path.exists() or path.is_symlink() else []:
        if not len(f.data):
            continue
        if list(f.data.columns[:6]) != COLUMNS[:6] or f.data.shape[1] > len(COLUMNS):
            raise RunFolderError(
                f"{path}: the frame at step {f.step} has the columns {' '.join(f.data.columns)}"[:300]
                + f"; a broken-bond record has {' '.join(COLUMNS[:6])} first"
            )
        values += f.data.size
        if values > TABLE_VALUES_LIMIT:
            raise RunFolderError(f"{path}: more than the {TABLE_VALUES_LIMIT:,} values a table may hold")
        parts.append(f.data)
    if not parts:
        df = pd.DataFrame({c: pd.Series(dtype=np.int64 if c in ("id1", "id2", "step") else float) for c in COLUMNS[:6]})
        return df
    if len({p.shape[1] for p in parts}) > 1:
        raise RunFolderError(f"{path}: the frames change their columns")
    df = pd.concat(parts, ignore_index=True)
    df.columns = COLUMNS[: df.shape[1]]  # the bond style names its own columns (mode, normal_force, ...)
    for c in ("id1", "id2", "step"):
        df[c] = df[c].astype(np.int64)
    return df.sort_values("step", kind="stable").reset_index(drop=True)


def engine_modes(broken: pd.DataFrame) -> dict[str, np.ndarray]:
    """Failure mode names and the energy at breakage (J) recorded by the bond style, row by row."""
    code = broken["mode_code"].to_numpy().astype(int)
    names = np.array(["unknown", *MODE_NAMES], dtype=object)
    return {
        "mode": names[np.clip(code, 0, len(MODE_NAMES))],
        "energy_before_J": broken["energy_J"].to_numpy(dtype=float),
        **{c: broken[c].to_numpy(dtype=float) for c in COLUMNS[10:14]},
    }
