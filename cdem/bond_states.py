"""The last recorded state of every concrete bond, kept so a crack's failure mode and the energy it
released can be told afterwards.

LAMMPS' bpm/rotational records a broken bond's ids, step and position, not which term of its
criterion broke it. Every history chunk, each rank rebuilds the elastic state of the bonds it owns
from positions and orientations (``cdem.run.bond_energy``: the engine's own force law, before its
smoothing) and keeps, per bond, the latest ratios of the criterion's four terms, F_n / F_cr (tension
positive), |F_s| / F_cs, |T_b| / T_cb and |T_t| / T_ct, with the step, the work done on the bond so
far (the energy it takes away when it breaks) and, as an upper estimate, the energy it would hold at
B = 1 in proportion to its state. A crack's mode is the largest term ('tension', 'shear',
'bending', 'twisting') in the last state recorded before it broke (at most one chunk earlier).

Each rank writes ``bond_states/rank<r>.npz``; ``merge_states`` joins them (latest step wins).
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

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


class BondStateRecorder:
    """Per-rank table of the latest step, criterion ratios and work done of every concrete bond seen."""

    def __init__(self, bond_table: list[dict], reference, rank: int, folder: Path):
        """``reference``: ``cdem.run.energy_states.BondReference`` of the specimen the loading started from."""
        from cdem.run.energy_states import BondTable  # noqa: PLC0415

        self.table = BondTable(bond_table)
        self.reference = reference
        self.rank = rank
        self.folder = Path(folder)
        self.keys = np.empty(0, dtype=np.int64)
        self.step = np.empty(0, dtype=np.int64)
        self.values = {f: np.empty(0) for f in FIELDS}

    @staticmethod
    def commands() -> list[str]:
        # every bond: the bpm/rotational ones (concrete and steel-concrete interface) are kept, the
        # steel's (bpm/spring/plastic) left to the energy sampler; the reference of each bond comes
        # from the specimen (``BondReference``), not from the engine's extras
        return ["compute         cdem_bond_force all bond/local dx dy dz",
                "compute         cdem_bond_atoms all property/local batom1 batom2 btype"]

    def record(self, lmp, step: int, arrays) -> dict | None:
        """Rebuild the local bonds' states (``arrays``: ``cdem.run.energy_states.AtomArrays``), keep them, and
        return the per-bond sample (``cdem.run.energy_states.bond_sample``) with the work done on each bond
        (``work``, J), None where the rank has none."""
        from lammps import LMP_STYLE_LOCAL, LMP_TYPE_ARRAY  # noqa: PLC0415

        from cdem.run.energy_states import bond_sample  # noqa: PLC0415

        rows = lmp._lmp.numpy.extract_compute("cdem_bond_force", LMP_STYLE_LOCAL, LMP_TYPE_ARRAY)
        atoms = lmp._lmp.numpy.extract_compute("cdem_bond_atoms", LMP_STYLE_LOCAL, LMP_TYPE_ARRAY)
        if rows is None or atoms is None or len(rows) == 0:
            return None
        rows = np.asarray(rows, dtype=float).reshape(-1, 3)
        atoms = np.asarray(atoms, dtype=float).reshape(-1, 3)
        if len(rows) != len(atoms):
            raise RuntimeError(f"bond/local ({len(rows)}) and property/local ({len(atoms)}) disagree on rank {self.rank}")
        b = bond_sample(rows, atoms, arrays, self.table, self.reference)
        keys = pair_keys(b["id1"], b["id2"])
        b["work"] = self._work_done(keys, b["state"])
        self._merge(keys, np.full(len(keys), step, dtype=np.int64),
                    {"tension": b["tension_ratio"], "shear": b["shear_ratio"], "bending": b["bending_ratio"],
                     "twisting": b["twisting_ratio"], "energy": b["work"], "linear_energy": b["state"].linear_energy,
                     "criterion": b["state"].criterion, "break_energy": b["at_break"]})
        return b

    def _work_done(self, keys: np.ndarray, state) -> np.ndarray:
        """J: the work the particles have done on each bond, the integral of (1 - B^4) dE_lin along its
        path (the engine scales every force of a bond by 1 - B^4), by the trapezoid rule between this
        sample and the bond's last one; a bond seen for the first time (the start, or one that came
        from another rank) starts from the proportional-path value E_lin (1 - B^4 / 3)."""
        e, b = state.linear_energy, state.criterion
        work = state.stored_energy(smooth=True)
        if len(self.keys):
            pos = np.clip(np.searchsorted(self.keys, keys), 0, len(self.keys) - 1)
            seen = self.keys[pos] == keys
            p = pos[seen]
            b0 = self.values["criterion"][p]
            known = np.isfinite(self.values["linear_energy"][p])
            step = 0.5 * ((1.0 - b0**4) + (1.0 - b[seen] ** 4)) * (e[seen] - self.values["linear_energy"][p])
            work[seen] = np.where(known, self.values["energy"][p] + step, work[seen])
        return work

    def _merge(self, keys, steps, values: dict) -> None:
        all_keys = np.concatenate([keys, self.keys])
        all_steps = np.concatenate([steps, self.step])
        pick = latest_per_key(all_keys, all_steps)
        self.keys = all_keys[pick]
        self.step = all_steps[pick]
        self.values = {f: np.concatenate([values[f], self.values[f]])[pick] for f in FIELDS}

    def save(self) -> None:
        self.folder.mkdir(parents=True, exist_ok=True)
        path = self.folder / f"rank{self.rank}.npz"
        tmp = self.folder / f".rank{self.rank}.tmp.npz"
        np.savez(tmp, keys=self.keys, step=self.step, **self.values)
        os.replace(tmp, path)

    def load_existing(self) -> None:
        """On resume: start from every rank's saved table (the rank count may have changed)."""
        merged = merge_states(self.folder)
        if merged is not None:
            self._merge(merged["keys"], merged["step"], merged)


def merge_states(folder: str | Path) -> dict[str, np.ndarray] | None:
    """All ranks' tables joined, the latest state of each bond kept; None when nothing was recorded.
    Fields a table lacks (older runs: tension and shear only) read as zero (bending, twisting) or NaN
    (energy at break)."""
    files = sorted(Path(folder).glob("rank*.npz"))
    if not files:
        return None
    parts = [dict(np.load(f)) for f in files]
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


def failure_modes(id1: np.ndarray, id2: np.ndarray, break_step: np.ndarray, states: dict | None) -> dict[str, np.ndarray]:
    """Mode (the largest criterion term: 'tension', 'shear', 'bending', 'twisting'; 'unknown' where no
    state before the break was recorded), the four ratios, the energy at break (J) and the step of the
    state used, for broken bonds given by atom ids and break step."""
    n = len(id1)
    mode = np.full(n, "unknown", dtype=object)
    ratios = {m: np.full(n, np.nan) for m in MODES}
    energy = np.full(n, np.nan)
    at = np.full(n, -1, dtype=np.int64)
    before = np.full(n, np.nan)
    out = {"mode": mode, **{f"{m}_ratio": ratios[m] for m in MODES}, "energy_before_J": before,
           "energy_at_break_upper_J": energy, "state_step": at}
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
