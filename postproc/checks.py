"""Consistency checks of a run folder's contents, beyond what each file's reader checks on its own
(``cdem.bounded``, ``cdem.lammps_data``, ``cdem.postproc.dumps``): a history whose steps and times increase
row by row with a finite number in every cell, atom frames with the columns the analyses read and positive
radii, broken bonds between atoms of the initial frame, and summary.json values of the right types. Every
analysis reads the folder through ``RunFolder``, which runs these, so each refuses the same contents with
the same one-line ``RunFolderError`` naming the file and the row.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from cdem.bounded import finite_number
from cdem.errors import RunFolderError

ATOM_COLUMNS = ("id", "type", "radius", "x", "y", "z")  # what every analysis of a frame reads
STRESS_COLUMNS = tuple(f"c_stress[{k}]" for k in range(1, 7))  # the measurement spheres' too
MIN_HISTORY_ROWS = 2
MAX_STRAIN = 1.0  # |strain| of a history column: a concrete test ends three orders of magnitude below it
MAX_COORDINATE_M = 1000.0  # |x|, |y|, |z| of a particle: a specimen is at most a few metres


def check_history(raw: pd.DataFrame, path: Path) -> pd.DataFrame:
    """The history as numbers, once every cell is a finite number and the steps (and times) increase; the
    line numbers in the errors are the file's (the header is line 1)."""
    if raw.empty or "step" not in raw:
        raise RunFolderError(f"{path}: corrupt history (no rows or no step column)")
    numeric = raw.apply(pd.to_numeric, errors="coerce")
    values = numeric.to_numpy(dtype=float)
    bad = ~np.isfinite(values)
    if bad.any():
        i, j = np.argwhere(bad)[0]
        cell = raw.iat[int(i), int(j)]
        raise RunFolderError(
            f"{path}: line {int(i) + 2}, column {raw.columns[j]}: empty or not a finite number ({str(cell)[:40]!r})"
        )
    if len(numeric) < MIN_HISTORY_ROWS:
        raise RunFolderError(
            f"{path}: holds {len(numeric)} row; an analysis needs {MIN_HISTORY_ROWS} at least (has the loading begun?)"
        )
    for col in ("step", "time_s"):
        if col not in numeric:
            continue
        v = numeric[col].to_numpy(dtype=float)
        back = np.flatnonzero(np.diff(v) <= 0)
        if len(back):
            i = int(back[0]) + 1
            raise RunFolderError(
                f"{path}: line {i + 2}: {col} {v[i]:g} after {v[i - 1]:g}; the history's {col} must "
                "increase row by row (a reversed, repeated or merged history?)"
            )
    step = numeric["step"].to_numpy(dtype=float)
    frac = np.flatnonzero((step != np.round(step)) | (step < 0))
    if len(frac):
        raise RunFolderError(f"{path}: line {int(frac[0]) + 2}: step {step[frac[0]]:g} is not a whole number >= 0")
    for col in [c for c in numeric.columns if c.endswith("strain")]:  # platen, gauge, lateral: dimensionless
        v = numeric[col].to_numpy(dtype=float)
        big = np.flatnonzero(np.abs(v) > MAX_STRAIN)
        if len(big):
            raise RunFolderError(
                f"{path}: line {int(big[0]) + 2}, column {col}: {v[big[0]]:g} is no strain (|strain| "
                f"<= {MAX_STRAIN:g}); are the columns swapped or the header another file's?"
            )
    return numeric


def require_columns(df: pd.DataFrame, cols, path: Path, what: str) -> None:
    """Refuse a table that lacks any of ``cols``, naming the first missing."""
    missing = [c for c in cols if c not in df]
    if missing:
        raise RunFolderError(
            f"{path}: {what} lacks the column {missing[0]!r} (has {', '.join(map(str, df.columns))})"[:400]
        )


def check_atom_frame(df: pd.DataFrame, path: Path) -> pd.DataFrame:
    """An atom frame of a run folder: the columns every analysis reads, radii positive."""
    require_columns(df, ATOM_COLUMNS, path, "the frame")
    xyz = df[["x", "y", "z"]].to_numpy(dtype=float)
    far = np.flatnonzero((np.abs(xyz) > MAX_COORDINATE_M).any(axis=1))
    if len(far):
        i = int(far[0])
        raise RunFolderError(
            f"{path}: atom {int(df['id'].iat[i])} lies at ({', '.join(f'{v:g}' for v in xyz[i])}) m, "
            f"beyond {MAX_COORDINATE_M:g} m of the origin: no specimen's particle"
        )
    bad = np.flatnonzero(df["radius"].to_numpy() <= 0)
    if len(bad):
        raise RunFolderError(
            f"{path}: atom {int(df['id'].iat[int(bad[0])])} has radius {df['radius'].iat[int(bad[0])]:g}; "
            "radii must be positive"
        )
    return df


def check_steps(steps: np.ndarray, last: int, path: Path, what: str) -> None:
    """Every step of ``steps`` lies within the loading, 0 to ``last`` (the history's last step and one
    chunk more: a run killed in a chunk has written its breaks and frames, not yet its row)."""
    steps = np.asarray(steps)
    bad = np.flatnonzero((steps < 0) | (steps > last))
    if len(bad):
        raise RunFolderError(
            f"{path}: the {what} at step {steps[bad[0]]:g} lies outside the loading (steps 0 to {last}, history.csv)"
        )


def check_known_atoms(
    pairs: np.ndarray, ids: np.ndarray, path: Path, what: str, steps: np.ndarray | None = None
) -> None:
    """Every atom of ``pairs`` (n, 2) is one of ``ids`` (the initial frame's) and no pair joins an atom to
    itself: else the first pair that fails (with its step, where ``steps`` gives them)."""
    pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
    if not len(pairs):
        return
    known = np.sort(np.asarray(ids, dtype=np.int64))
    if not len(known):
        raise RunFolderError(f"{path}: {what}s name atoms, and the initial frame holds none")
    pos = np.clip(np.searchsorted(known, pairs), 0, len(known) - 1)
    ok = (known[pos] == pairs).all(axis=1) & (pairs[:, 0] != pairs[:, 1])
    if not ok.all():
        i = int(np.argmin(ok))
        a, b = (int(v) for v in pairs[i])
        why = "joins an atom to itself" if a == b else "names an atom that the initial frame lacks"
        at = f" at step {int(steps[i])}" if steps is not None else ""
        raise RunFolderError(f"{path}: the {what} ({a}, {b}){at} {why}")


# summary.json keys that `cdem report` carries over, with what each must be (None is always allowed)
SUMMARY_TYPES = {
    "timestep_s": "positive",
    "wall_time_s": "nonnegative",
    "n_bearing_bonds": "count",
    "packing_wall_time_s": "nonnegative",
    "loading_wall_time_s": "nonnegative",
    "stop_reason": str,
    "specimen_hash": str,
    "specimen_fingerprint": str,
    "toolkit_version": str,
    "stress_rate_control": dict,
    "cmod_control": dict,
    # the headline figures the Python API hands out (``cdem.open_run(...).summary``)
    **dict.fromkeys(
        (
            "peak_stress_Pa",
            "strain_at_peak",
            "secant_modulus_Pa",
            "poisson_ratio",
            "peak_force_N",
            "displacement_at_peak_m",
        ),
        "finite",
    ),
    **dict.fromkeys(("n_particles", "n_bonds", "n_broken_at_peak", "n_broken_end", "steps", "ranks"), "count"),
}


def check_summary(data: dict, path: Path) -> dict:
    """summary.json (or run.json, specimen.json) values that a report carries over, of the types it needs."""
    for key, kind in SUMMARY_TYPES.items():
        v = data.get(key)
        if v is None:
            continue
        if isinstance(kind, type):
            ok = isinstance(v, kind)
        elif kind == "count":
            ok = isinstance(v, int) and not isinstance(v, bool) and v >= 0
        elif kind == "finite":
            ok = finite_number(v)
        else:
            ok = finite_number(v) and (v > 0 if kind == "positive" else v >= 0)
        if not ok:
            what = kind.__name__ if isinstance(kind, type) else f"a {kind} number" if kind != "count" else "a count"
            raise RunFolderError(f"{path}: {key} is {v!r}, not {what}"[:400])
    return data


# specimen/specimen.json: the numbers the reports read (counts are whole numbers >= 0), and its two tables
SPECIMEN_NUMBERS = (
    "porosity",
    "porosity_target",
    "grading_max_error",
    "locked_in_stress_Pa",
    "locked_in_stress_limit_Pa",
    "bonds_per_particle",
    "fraction_under_coordinated",
    "max_growth_applied",
    "contact_coordination_Z",
    "wall_time_s",
)
SPECIMEN_COUNTS = (
    "n_particles",
    "n_steel",
    "n_bonds",
    "n_removed_floaters",
    "n_under_coordinated",
    "min_partners",
    "min_partners_rule",
    "n_bond_types",
)


def check_specimen_report(data: dict, path: Path) -> dict:
    """specimen.json with numbers where the reports take numbers, and its type map and radius classes whole."""
    for key in SPECIMEN_NUMBERS + SPECIMEN_COUNTS:
        v = data.get(key)
        count = key in SPECIMEN_COUNTS
        if v is not None and not (finite_number(v) and (not count or (isinstance(v, int) and v >= 0))):
            raise RunFolderError(f"{path}: {key} is {v!r}, not {'a count' if count else 'a finite number'}"[:300])
    tm, rc = data.get("type_map"), data.get("radius_classes")
    if tm is not None and not (
        isinstance(tm, dict) and isinstance(tm.get("n_concrete"), int) and isinstance(tm.get("steel_radii", []), list)
    ):
        raise RunFolderError(f"{path}: type_map must hold n_concrete (a whole number) and steel_radii (a list)")
    if rc is not None and not (
        isinstance(rc, dict)
        and all(isinstance(rc.get(k), list) and all(map(finite_number, rc[k])) for k in ("edges", "representative"))
    ):
        raise RunFolderError(f"{path}: radius_classes must hold the lists edges and representative, of numbers")
    if not isinstance(data.get("n_bonds_by_kind", {}), dict):
        raise RunFolderError(f"{path}: n_bonds_by_kind must be an object")
    return data
