"""The last recorded state of every concrete bond, kept so a crack's failure mode can be told afterwards.

LAMMPS' bpm/rotational records a broken bond's ids, step and position, not which term of its
criterion broke it. Every history chunk, each rank reads the normal and shear force of the bonds it
owns (``compute bond/local``: the force on particle I, split along the current branch vector) and
keeps, per bond, the latest tensile ratio F_n / F_cr (tension positive) and shear ratio |F_s| / F_cs
with the step. A crack's mode is the larger of the two in the last state recorded before it broke
(at most one chunk earlier). The bending and twisting terms of the criterion are not exposed by the
engine, so a bond broken mainly by a moment is classed by its force terms. The engine reports the
forces after its smoothing factor 1 - B^4 (B the breakage criterion), which shrinks both ratios of a
bond near breakage alike: their sizes understate its state, their ratio (the mode) does not change.

Each rank writes ``bond_states/rank<r>.npz``; ``merge_states`` joins them (latest step wins).
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

KEY_BASE = 1 << 31  # pair key: min(id) * KEY_BASE + max(id)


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


class BondStateRecorder:
    """Per-rank table of the latest (step, tensile ratio, shear ratio) of every concrete bond seen."""

    def __init__(self, bond_table: list[dict], n_concrete_types: int, rank: int, folder: Path):
        n = max((t["bond_type"] for t in bond_table), default=0) + 1
        self.fcr = np.zeros(n)
        self.fcs = np.zeros(n)
        for t in bond_table:
            if t.get("style") == "bpm/rotational":
                self.fcr[t["bond_type"]] = t["fcr"]
                self.fcs[t["bond_type"]] = t["fcs"]
        self.n_concrete_types = n_concrete_types
        self.rank = rank
        self.folder = Path(folder)
        self.keys = np.empty(0, dtype=np.int64)
        self.step = np.empty(0, dtype=np.int64)
        self.tension = np.empty(0)
        self.shear = np.empty(0)

    def commands(self) -> list[str]:
        # concrete atoms only: interface bonds (one steel atom) and steel bonds are left out; the
        # steel's bond style has other extra quantities
        return [f"group           cdem_bond_state type 1:{self.n_concrete_types}",
                "compute         cdem_bond_force cdem_bond_state bond/local dx dy dz b5 b6 b7",
                "compute         cdem_bond_atoms cdem_bond_state property/local batom1 batom2 btype"]

    def record(self, lmp, step: int) -> None:
        from lammps import LMP_STYLE_LOCAL, LMP_TYPE_ARRAY  # noqa: PLC0415

        force = lmp._lmp.numpy.extract_compute("cdem_bond_force", LMP_STYLE_LOCAL, LMP_TYPE_ARRAY)
        atoms = lmp._lmp.numpy.extract_compute("cdem_bond_atoms", LMP_STYLE_LOCAL, LMP_TYPE_ARRAY)
        if force is None or atoms is None or len(force) == 0:
            return
        force = np.asarray(force, dtype=float).reshape(-1, 6)
        atoms = np.asarray(atoms, dtype=float).reshape(-1, 3)
        if len(force) != len(atoms):
            raise RuntimeError(f"bond/local ({len(force)}) and property/local ({len(atoms)}) disagree on rank {self.rank}")
        btype = atoms[:, 2].astype(np.int64)
        ok = (btype > 0) & (btype < len(self.fcr))
        ok &= self.fcr[np.clip(btype, 0, len(self.fcr) - 1)] > 0
        d = force[ok, 0:3]
        f = force[ok, 3:6]  # force on particle I (batom1), d = x_I - x_J
        rhat = d / np.linalg.norm(d, axis=1)[:, None]
        fn = -np.sum(f * rhat, axis=1)  # > 0: the bond pulls I towards J (tension)
        fs = np.linalg.norm(f + fn[:, None] * rhat, axis=1)
        bt = btype[ok]
        keys = pair_keys(atoms[ok, 0], atoms[ok, 1])
        self._merge(keys, np.full(len(keys), step, dtype=np.int64), np.maximum(fn, 0.0) / self.fcr[bt],
                    fs / self.fcs[bt])

    def _merge(self, keys, steps, tension, shear) -> None:
        all_keys = np.concatenate([keys, self.keys])
        all_steps = np.concatenate([steps, self.step])
        pick = latest_per_key(all_keys, all_steps)
        self.keys = all_keys[pick]
        self.step = all_steps[pick]
        self.tension = np.concatenate([tension, self.tension])[pick]
        self.shear = np.concatenate([shear, self.shear])[pick]

    def save(self) -> None:
        self.folder.mkdir(parents=True, exist_ok=True)
        path = self.folder / f"rank{self.rank}.npz"
        tmp = self.folder / f".rank{self.rank}.tmp.npz"
        np.savez(tmp, keys=self.keys, step=self.step, tension=self.tension, shear=self.shear)
        os.replace(tmp, path)

    def load_existing(self) -> None:
        """On resume: start from every rank's saved table (the rank count may have changed)."""
        merged = merge_states(self.folder)
        if merged is not None:
            self._merge(merged["keys"], merged["step"], merged["tension"], merged["shear"])


def merge_states(folder: str | Path) -> dict[str, np.ndarray] | None:
    """All ranks' tables joined, the latest state of each bond kept; None when nothing was recorded."""
    files = sorted(Path(folder).glob("rank*.npz"))
    if not files:
        return None
    parts = [np.load(f) for f in files]
    keys = np.concatenate([p["keys"] for p in parts])
    step = np.concatenate([p["step"] for p in parts])
    pick = latest_per_key(keys, step)
    return {"keys": keys[pick], "step": step[pick],
            "tension": np.concatenate([p["tension"] for p in parts])[pick],
            "shear": np.concatenate([p["shear"] for p in parts])[pick]}


def failure_modes(id1: np.ndarray, id2: np.ndarray, break_step: np.ndarray, states: dict | None) -> dict[str, np.ndarray]:
    """Mode ('tension', 'shear', or 'unknown' where no state before the break was recorded), the two
    ratios and the step of the state used, for broken bonds given by atom ids and break step."""
    n = len(id1)
    mode = np.full(n, "unknown", dtype=object)
    tension = np.full(n, np.nan)
    shear = np.full(n, np.nan)
    at = np.full(n, -1, dtype=np.int64)
    if states is None or n == 0:
        return {"mode": mode, "tension_ratio": tension, "shear_ratio": shear, "state_step": at}
    keys = pair_keys(id1, id2)
    pos = np.searchsorted(states["keys"], keys)
    pos = np.clip(pos, 0, len(states["keys"]) - 1)
    found = (states["keys"][pos] == keys) & (states["step"][pos] <= np.asarray(break_step))
    p = pos[found]
    tension[found] = states["tension"][p]
    shear[found] = states["shear"][p]
    at[found] = states["step"][p]
    mode[found] = np.where(tension[found] >= shear[found], "tension", "shear")
    return {"mode": mode, "tension_ratio": tension, "shear_ratio": shear, "state_step": at}
