"""Records, between history chunks, the last state of every concrete bond each rank owns (the file
format and its readers are ``cdem.bond_states``)."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from cdem.bond_states import FIELDS, latest_per_key, merge_states, pair_keys
from cdem.running.energy_states import BondTable, bond_sample


class BondStateRecorder:
    """Per-rank table of the latest step, criterion ratios and work done of every concrete bond seen."""

    def __init__(self, bond_table: list[dict], reference, rank: int, folder: Path):
        """``reference``: ``cdem.running.energy_states.BondReference`` of the specimen the loading started from."""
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
        return [
            "compute         cdem_bond_force all bond/local dx dy dz",
            "compute         cdem_bond_atoms all property/local batom1 batom2 btype",
        ]

    def record(self, lmp, step: int, arrays) -> dict | None:
        """Rebuild the local bonds' states (``arrays``: ``cdem.running.energy_states.AtomArrays``), keep them, and
        return the per-bond sample (``cdem.running.energy_states.bond_sample``) with the work done on each bond
        (``work``, J), None where the rank has none."""
        rows = lmp.local_array("cdem_bond_force")
        atoms = lmp.local_array("cdem_bond_atoms")
        if rows is None or atoms is None or len(rows) == 0:
            return None
        rows = np.asarray(rows, dtype=float).reshape(-1, 3)
        atoms = np.asarray(atoms, dtype=float).reshape(-1, 3)
        if len(rows) != len(atoms):
            raise RuntimeError(
                f"bond/local ({len(rows)}) and property/local ({len(atoms)}) disagree on rank {self.rank}"
            )
        b = bond_sample(rows, atoms, arrays, self.table, self.reference)
        keys = pair_keys(b["id1"], b["id2"])
        b["work"] = self._work_done(keys, b["state"])
        self._merge(
            keys,
            np.full(len(keys), step, dtype=np.int64),
            {
                "tension": b["tension_ratio"],
                "shear": b["shear_ratio"],
                "bending": b["bending_ratio"],
                "twisting": b["twisting_ratio"],
                "energy": b["work"],
                "linear_energy": b["state"].linear_energy,
                "criterion": b["state"].criterion,
                "break_energy": b["at_break"],
            },
        )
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
