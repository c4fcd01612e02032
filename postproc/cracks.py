"""The crack catalogue: one row per broken bond and, for softening (cohesive) bonds, one per bond that has
begun to soften without breaking, a micro-crack with its damage D in (0, 1) (the dissertation's
post-processing; Potyondy and Cundall 2004 for the crack as a broken bond).

A crack sits at the bond's centre when it broke (the engine's record), its unit normal is the branch
vector between the two centres at bonding (from the initial frame; the particles barely rotate before
a bond breaks), its size is the bond radius lambda x min(Ra, Rb) (PFC's crack diameter is twice that)
and it carries the load state of the run at the step it broke (interpolated in the history).
Orientation follows the dissertation's ``fracture.p3fis``: dip in [0, 90] deg from the horizontal,
dip direction in [0, 360) deg clockwise from +y towards +x.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from cdem.io import atomic_path

from .fragments import id_lookup, pair_rows

# history columns that describe the load state, per test (all that exist are interpolated)
LOAD_STATE_COLUMNS = [
    "time_s",
    "platen_strain",
    "gauge_strain",
    "stress_Pa",
    "jack_disp_m",
    "deflection_m",
    "load_force_N",
    "grip_disp_m",
    "strain",
    "stress_Pa",
]


def dip_and_direction(normals: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Dip and dip direction (deg) of planes with the given unit normals (n, 3), as ``fracture.p3fis``."""
    n = np.asarray(normals, dtype=float)
    horiz = np.hypot(n[:, 0], n[:, 1])
    h = np.where(horiz == 0.0, 1.0, horiz)
    direction = np.degrees(np.arctan2(n[:, 0] / h, n[:, 1] / h))
    length = np.sqrt(horiz**2 + n[:, 2] ** 2)
    length = np.where(length == 0.0, 1.0, length)
    dip = np.degrees(np.arctan2(horiz / length, n[:, 2] / length))
    flip = dip > 90.0  # arctan2 of a non-negative first argument lies in [0, 180]
    dip = np.where(flip, 180.0 - dip, dip)
    direction = np.where(flip, direction + 180.0, direction)
    direction = np.mod(direction, 360.0)
    return dip, direction


def trace_angle(normals: np.ndarray, plane: str = "xz") -> np.ndarray:
    """Angle (deg, [0, 180)) of the line where each crack plane cuts the chosen coordinate plane,
    measured from the plane's first axis towards its second (x-z: from +x towards +z)."""
    axes = {"xz": (0, 2, 1), "xy": (0, 1, 2), "yz": (1, 2, 0)}
    if plane not in axes:
        raise ValueError(f"plane must be one of {sorted(axes)}, got {plane!r}")
    a, b, c = axes[plane]
    n = np.asarray(normals, dtype=float)
    # the trace is perpendicular to the normal's projection onto the plane: (-n_b, n_a)
    ang = np.degrees(np.arctan2(n[:, a], -n[:, b]))
    return np.mod(ang, 180.0)


def _pair_geometry(pairs: np.ndarray, initial: pd.DataFrame, radius_multiplier: float, what: str):
    """For bonds given by atom ids (n, 2): the rows of both atoms in the initial frame, the upward unit
    normal (the branch vector), dip and dip direction (deg), the bond radius (m) and the bond's point at
    bonding (m: between the two surfaces, as the bond style places it)."""
    rows, known = pair_rows(id_lookup(initial["id"].to_numpy()), pairs)
    if not known.all():
        missing = pairs[~known][0]
        raise KeyError(f"{what} {tuple(int(v) for v in missing)}: atom not in the initial frame")
    xyz = initial[["x", "y", "z"]].to_numpy()
    rad = initial["radius"].to_numpy()
    ia, ib = rows[:, 0], rows[:, 1]
    branch = xyz[ia] - xyz[ib]
    length = np.linalg.norm(branch, axis=1)
    unit = branch / np.where(length == 0.0, 1.0, length)[:, None]
    point = xyz[ib] + (rad[ib] + 0.5 * (length - rad[ia] - rad[ib]))[:, None] * unit
    normal = unit.copy()
    normal[normal[:, 2] < 0.0] *= -1.0  # one representative per plane: upward normal
    dip, direction = dip_and_direction(normal)
    radius = radius_multiplier * np.minimum(rad[ia], rad[ib])
    return rows, normal, dip, direction, radius, point


def microcrack_catalogue(
    damage: pd.DataFrame, initial: pd.DataFrame, step: int, radius_multiplier: float = 1.0
) -> pd.DataFrame:
    """The softening bonds of one damage frame (id1, id2, damage) as micro-cracks: the bonds with 0 < D < 1,
    at their point at bonding, with the frame's ``step``, state 'damaged' and their damage."""
    d = damage[(damage["damage"] > 0.0) & (damage["damage"] < 1.0)]
    pairs = d[["id1", "id2"]].to_numpy(dtype=np.int64)
    _, normal, dip, direction, radius, point = _pair_geometry(pairs, initial, radius_multiplier, "damaged bond")
    return pd.DataFrame(
        {
            "id1": pairs[:, 0],
            "id2": pairs[:, 1],
            "step": np.full(len(d), int(step)),
            "x": point[:, 0],
            "y": point[:, 1],
            "z": point[:, 2],
            "nx": normal[:, 0],
            "ny": normal[:, 1],
            "nz": normal[:, 2],
            "dip_deg": dip,
            "dip_direction_deg": direction,
            "radius_m": radius,
            "diameter_m": 2.0 * radius,
            "state": pd.Categorical(["damaged"] * len(d), categories=["broken", "damaged"]),
            "damage": d["damage"].to_numpy(dtype=float),
        }
    )


def crack_catalogue(
    broken: pd.DataFrame,
    initial: pd.DataFrame,
    history: pd.DataFrame,
    radius_multiplier: float = 1.0,
    n_concrete_types: int | None = None,
) -> pd.DataFrame:
    """Catalogue from the broken-bond table, the initial atom frame (id, type, radius, x, y, z) and the history.

    ``n_concrete_types``: atom types above it are steel (the crack is then a steel-concrete interface crack).
    """
    cols = [
        "id1",
        "id2",
        "step",
        "x",
        "y",
        "z",
        "nx",
        "ny",
        "nz",
        "dip_deg",
        "dip_direction_deg",
        "radius_m",
        "diameter_m",
        "kind",
    ]
    if broken is None or len(broken) == 0:
        return pd.DataFrame(columns=cols + [c for c in dict.fromkeys(LOAD_STATE_COLUMNS) if c in history])
    # rows of both atoms by id (array lookups: no copy of the frame per crack)
    rows, normal, dip, direction, radius, _ = _pair_geometry(
        broken[["id1", "id2"]].to_numpy(), initial, radius_multiplier, "broken bond"
    )
    typ = initial["type"].to_numpy()
    ia, ib = rows[:, 0], rows[:, 1]
    out = pd.DataFrame(
        {
            "id1": broken["id1"].to_numpy(),
            "id2": broken["id2"].to_numpy(),
            "step": broken["step"].to_numpy(),
            "x": broken["x"].to_numpy(),
            "y": broken["y"].to_numpy(),
            "z": broken["z"].to_numpy(),
            "nx": normal[:, 0],
            "ny": normal[:, 1],
            "nz": normal[:, 2],
            "dip_deg": dip,
            "dip_direction_deg": direction,
            "radius_m": radius,
            "diameter_m": 2.0 * radius,
        }
    )
    if n_concrete_types is not None:
        steel = (typ[ia] > n_concrete_types) | (typ[ib] > n_concrete_types)
        out["kind"] = pd.Categorical(np.where(steel, "interface", "concrete"), categories=["concrete", "interface"])
    else:
        out["kind"] = pd.Categorical(["concrete"] * len(out), categories=["concrete", "interface"])
    steps = history["step"].to_numpy(dtype=float)
    for c in dict.fromkeys(LOAD_STATE_COLUMNS):
        if c in history:
            out[c] = np.interp(out["step"].to_numpy(dtype=float), steps, history[c].to_numpy(dtype=float))
    return out


def write_table(table: pd.DataFrame, path: str | Path, fmt: str) -> Path:
    """A table as CSV or Parquet, streamed by pyarrow's writers to a temporary file that replaces
    ``path`` when complete (no copy of the whole file in memory; fast on a million rows)."""
    import pyarrow as pa
    import pyarrow.csv as pacsv
    import pyarrow.parquet as pq

    t = pa.Table.from_pandas(table, preserve_index=False)
    with atomic_path(path) as tmp:
        if fmt == "csv":
            pacsv.write_csv(t, str(tmp))
        else:
            pq.write_table(t, str(tmp))
    return Path(path)


def write_catalogue(table: pd.DataFrame, folder: str | Path) -> list[Path]:
    """cracks.csv and cracks.parquet in ``folder`` (both written atomically)."""
    folder = Path(folder)
    return [write_table(table, folder / "cracks.csv", "csv"), write_table(table, folder / "cracks.parquet", "parquet")]


MIN_BIN_DEG = 0.5  # the finest rosette bin (720 bins over 360 deg): finer bins hold single cracks, not a pattern


def rosette(
    angles_deg: np.ndarray, bin_deg: float = 10.0, weights: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Histogram of axial trace angles over [0, 360): every trace counts at theta and theta + 180.

    Bins are centred on multiples of ``bin_deg`` (0 deg: a horizontal trace in the x-z plane).
    Returns (bin centres in deg, counts or summed weights)."""
    if not MIN_BIN_DEG <= bin_deg <= 90.0 or abs(180.0 / bin_deg - round(180.0 / bin_deg)) > 1e-9:
        raise ValueError(f"bin_deg must divide 180 and lie in [{MIN_BIN_DEG:g}, 90], got {bin_deg}")
    edges = np.arange(0.0, 360.0 + bin_deg / 2, bin_deg)
    theta = np.mod(np.asarray(angles_deg, dtype=float), 180.0)
    both = np.concatenate([theta, theta + 180.0])
    shifted = np.mod(both + bin_deg / 2.0, 360.0)
    w = None if weights is None else np.concatenate([weights, weights])
    counts, _ = np.histogram(shifted, bins=edges, weights=w)
    return edges[:-1], counts


def rosette_peaks(centres: np.ndarray, counts: np.ndarray, n: int = 4) -> list[float]:
    """Bin centres (deg) of the ``n`` largest bins, largest first (ties: smaller angle first)."""
    order = np.lexsort((centres, -np.asarray(counts)))[:n]
    return [float(centres[i]) for i in order if counts[i] > 0]
