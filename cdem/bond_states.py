"""The file format of the last recorded state of every concrete bond (``bond_states/rank<N>.npz``,
written by ``cdem.running.bond_recorder``), kept so a crack's failure mode and the energy it
released can be told afterwards.

LAMMPS' bpm/rotational records a broken bond's ids, step and position, not which term of its
criterion broke it. Every history chunk, each rank rebuilds the elastic state of the bonds it owns
from positions and orientations (``cdem.running.bond_energy``: the engine's own force law, before its
smoothing) and keeps, per bond, the latest ratios of the criterion's four terms, F_n / F_cr (tension
positive), |F_s| / F_cs, |T_b| / T_cb and |T_t| / T_ct, with the step, the work done on the bond so
far (the energy it takes away when it breaks) and, as an upper estimate, the energy it would hold at
B = 1 in proportion to its state. A crack's mode is the largest term ('tension', 'shear',
'bending', 'twisting') in the last state recorded before it broke (at most one chunk earlier).

Each rank writes ``bond_states/rank<r>.npz``; ``merge_states`` joins them (latest step wins).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from cdem.bounded import load_npz
from cdem.errors import RunFolderError

KEY_BASE = 1 << 31  # pair key: min(id) * KEY_BASE + max(id)
MODES = ("tension", "shear", "bending", "twisting")
# per bond, besides keys and step: the four criterion ratios, the work done on the bond so far (J),
# its linear spring energy and criterion B at the last sample, the proportional estimate at B = 1 (J)
FIELDS = ("tension", "shear", "bending", "twisting", "energy", "linear_energy", "criterion", "break_energy")


def latest_per_key(keys: np.ndarray, steps: np.ndarray) -> np.ndarray:
    """Indices of the latest entry (highest step) of each key, in ascending key order."""
    order = np.lexsort((-steps, keys))
    first = np.ones(len(order), dtype=bool)
    first[1:] = keys[order][1:] != keys[order][:-1]
    return order[first]


def pair_keys(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    a = np.asarray(a, dtype=np.int64)
    b = np.asarray(b, dtype=np.int64)
    return np.minimum(a, b) * KEY_BASE + np.maximum(a, b)


def merge_states(folder: str | Path, root: str | Path | None = None) -> dict[str, np.ndarray] | None:
    """All ranks' tables joined, the latest state of each bond kept; None when nothing was recorded.
    Fields a table lacks (older runs: tension and shear only) read as zero (bending, twisting) or NaN
    (energy at break). Each file is read through ``cdem.bounded.load_npz`` (a link only inside ``root``)
    and checked: whole-number keys and steps, one value per bond in every field; with ``root`` (a run
    folder read for its analyses, which take the largest ratio as the failure mode) finite ratios too."""
    files = sorted(Path(folder).glob("rank*.npz"))
    if not files:
        return None
    parts = [check_states(load_npz(f, root), f, finite=root is not None) for f in files]
    for p in parts:
        for f in FIELDS:
            if f not in p:
                p[f] = np.full(len(p["keys"]), np.nan if f.endswith("energy") or f == "criterion" else 0.0)
    keys = np.concatenate([p["keys"] for p in parts])
    step = np.concatenate([p["step"] for p in parts])
    pick = latest_per_key(keys, step)
    out = {"keys": keys[pick], "step": step[pick]}
    out.update({f: np.concatenate([p[f] for p in parts])[pick] for f in FIELDS})
    return out


def check_states(p: dict[str, np.ndarray], path: Path, finite: bool = True) -> dict[str, np.ndarray]:
    """One rank's table as ``merge_states`` needs it, or a one-line ``RunFolderError`` naming the file."""
    for key in ("keys", "step"):
        if key not in p:
            raise RunFolderError(f"{path}: no '{key}' array (not a bond-state record of cdem)")
        if p[key].ndim != 1 or p[key].dtype.kind not in "iu":
            raise RunFolderError(
                f"{path}: '{key}' must be one whole number per bond, got {p[key].dtype} of shape {p[key].shape}"
            )
    n = len(p["keys"])
    for f in ("step", *FIELDS):
        if f in p and (p[f].shape != (n,) or p[f].dtype.kind not in "iuf"):
            raise RunFolderError(
                f"{path}: '{f}' must hold one number for each of the {n:,} bonds, got {p[f].dtype} "
                f"of shape {p[f].shape}"
            )
    for f in MODES if finite else ():
        if f in p and not np.isfinite(p[f]).all():
            i = int(np.argmin(np.isfinite(p[f])))
            raise RunFolderError(f"{path}: the {f} ratio of bond {i} is {p[f][i]} (the ratios must be finite)")
    return p


def failure_modes(
    id1: np.ndarray, id2: np.ndarray, break_step: np.ndarray, states: dict | None
) -> dict[str, np.ndarray]:
    """Mode (the largest criterion term: 'tension', 'shear', 'bending', 'twisting'; 'unknown' where no
    state before the break was recorded), the four ratios, the energy at break (J) and the step of the
    state used, for broken bonds given by atom ids and break step."""
    n = len(id1)
    mode = np.full(n, "unknown", dtype=object)
    ratios = {m: np.full(n, np.nan) for m in MODES}
    energy = np.full(n, np.nan)
    at = np.full(n, -1, dtype=np.int64)
    before = np.full(n, np.nan)
    out = {
        "mode": mode,
        **{f"{m}_ratio": ratios[m] for m in MODES},
        "energy_before_J": before,
        "energy_at_break_upper_J": energy,
        "state_step": at,
    }
    if states is None or n == 0:
        return out
    keys = pair_keys(id1, id2)
    pos = np.searchsorted(states["keys"], keys)
    pos = np.clip(pos, 0, len(states["keys"]) - 1)
    found = (states["keys"][pos] == keys) & (states["step"][pos] <= np.asarray(break_step))
    p = pos[found]
    for m in MODES:
        ratios[m][found] = states[m][p]
    energy[found] = states["break_energy"][p]
    before[found] = states["energy"][p]
    at[found] = states["step"][p]
    stack = np.stack([ratios[m][found] for m in MODES], axis=1)
    mode[found] = np.array(MODES, dtype=object)[np.argmax(stack, axis=1)] if len(stack) else []
    return out
