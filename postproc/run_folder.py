"""A finished run folder, read lazily: case, history, frames, broken bonds, the bond list at bonding.

Everything the analyses need comes from here, so each reads the folder the same way.
"""

from __future__ import annotations

import json
from functools import cached_property
from pathlib import Path

import numpy as np
import pandas as pd

from cdem.bond_states import MODES, failure_modes, merge_states, pair_keys
from cdem.errors import RunFolderError
from cdem.generator.case_file import load_case
from cdem.paths import RunPaths

from .broken import engine_modes, read_broken_bonds
from .cracks import crack_catalogue, microcrack_catalogue
from .dumps import Frame, FrameRef, frame_index, read_frame, select_frames
from .history import read_history


def read_data_bonds(path: str | Path) -> np.ndarray:
    """(m, 2) atom ids of the bonds in a LAMMPS data file (the bonds at the start of loading)."""
    text = Path(path).read_text()
    start = text.find("\nBonds")
    if start < 0:
        return np.empty((0, 2), dtype=np.int64)
    body = text[text.index("\n", start + 1):]
    nxt = [i for i in (body.find("\nAngles"), body.find("\nVelocities"), body.find("\nAtoms")) if i >= 0]
    body = body[: min(nxt)] if nxt else body
    values = np.fromstring(body, sep=" ", dtype=np.int64) if body.strip() else np.empty(0, dtype=np.int64)
    return values.reshape(-1, 4)[:, 2:4].copy()


class RunFolder:
    def __init__(self, folder: str | Path):
        self.path = Path(folder)
        if not RunPaths(self.path).case.exists():
            raise RunFolderError(f"{self.path}: not a run folder (no case.toml)")

    @cached_property
    def case(self):
        """The folder's copy of its case, read with the plain [loading] section (the lab test's own rules
        were applied when it ran)."""
        return load_case(RunPaths(self.path).case, sections=None)

    @cached_property
    def history(self) -> pd.DataFrame:
        return read_history(self.path)

    @cached_property
    def specimen_report(self) -> dict:
        p = RunPaths(self.path).specimen_report
        return json.loads(p.read_text()) if p.exists() else {}

    @cached_property
    def timestep(self) -> float:
        """s: the loading stage's time step (summary.json, else from the history's time and steps)."""
        p = RunPaths(self.path).summary
        if p.exists():
            dt = json.loads(p.read_text()).get("timestep_s")
            if dt:
                return float(dt)
        h = self.history
        return float((h["time_s"].iloc[-1] - h["time_s"].iloc[0]) / (h["step"].iloc[-1] - h["step"].iloc[0]))

    @cached_property
    def _run_info(self) -> dict:
        p = RunPaths(self.path).run
        return json.loads(p.read_text()) if p.exists() else {}

    @property
    def load_key(self) -> str:
        """History column of the load (stress or force), as run.json names it (the lab test's; folders
        written before run.json named it: stress if the history has it, else force)."""
        if self._run_info.get("load_key"):
            return self._run_info["load_key"]
        return "stress_Pa" if "stress_Pa" in self.history else "load_force_N"

    @property
    def travel_key(self) -> str:
        """History column of the strain or displacement the load goes with (run.json; older folders: the first
        of the platen strain, the jack displacement and the strain that the history has)."""
        if self._run_info.get("travel_key"):
            return self._run_info["travel_key"]
        for c in ("platen_strain", "jack_disp_m", "strain"):
            if c in self.history:
                return c
        return "step"

    @cached_property
    def frames(self) -> list[FrameRef]:
        return frame_index(self.path)

    def frame(self, state: str) -> Frame:
        return select_frames(self.frames, [state])[0].read()

    @cached_property
    def initial(self) -> pd.DataFrame:
        p = self.path / "dumps" / "atoms.initial.dump"
        if not p.exists():
            raise RunFolderError(f"{p}: missing (the frame at the start of loading)")
        return read_frame(p, "initial").data

    @cached_property
    def broken(self) -> pd.DataFrame:
        return read_broken_bonds(RunPaths(self.path).broken_bonds)

    @cached_property
    def bonds_at_start(self) -> np.ndarray:
        for name in ("loading.data", "specimen.data"):
            p = self.path / "specimen" / name
            if p.exists():
                return read_data_bonds(p)
        raise RunFolderError(f"{self.path / 'specimen'}: no specimen data file")

    @property
    def n_concrete_types(self) -> int | None:
        tm = self.specimen_report.get("type_map")
        return int(tm["n_concrete"]) if tm else None

    @cached_property
    def cracks(self) -> pd.DataFrame:
        lam = self.case.bonds.radius_multiplier if self.case.bonds is not None else 1.0
        cat = crack_catalogue(self.broken, self.initial, self.history, lam, self.n_concrete_types)
        if "mode_code" in self.broken:  # recorded by the bond style at breakage (same row order)
            modes = engine_modes(self.broken)
        else:  # bpm: from the bond states recorded before each break
            modes = failure_modes(cat["id1"].to_numpy(), cat["id2"].to_numpy(), cat["step"].to_numpy(),
                                  merge_states(self.path / "bond_states"))
        for k, v in modes.items():
            cat[k] = pd.Categorical(v, categories=[*MODES, "unknown"]) if k == "mode" else v
        return cat

    @cached_property
    def microcracks(self) -> pd.DataFrame:
        """Softening bonds not yet broken at the last frame (bonds.model = "cohesive": ``dumps/damage.*.dump``),
        one row each with its damage; empty for the other bond models or a run without frames."""
        lam = self.case.bonds.radius_multiplier if self.case.bonds is not None else 1.0
        dumps = self.path / "dumps"
        periodic = sorted(dumps.glob("damage.[0-9]*.dump"), key=lambda p: int(p.name.split(".")[1]))
        last_file = dumps / "damage.final.dump" if (dumps / "damage.final.dump").exists() else (periodic or [None])[-1]
        if last_file is None:
            return microcrack_catalogue(pd.DataFrame({"id1": [], "id2": [], "damage": []}), self.initial, 0, lam)
        last = read_frame(last_file)
        damage = last.data
        if len(self.broken):  # a frame between two breaks: what broke since is a crack, not a micro-crack
            gone = pair_keys(self.broken["id1"].to_numpy(), self.broken["id2"].to_numpy())
            damage = damage[~np.isin(pair_keys(damage["id1"].to_numpy(), damage["id2"].to_numpy()), gone)]
        return microcrack_catalogue(damage, self.initial, last.step, lam)

    @property
    def catalogue(self) -> pd.DataFrame:
        """The crack catalogue as written: the broken bonds (state 'broken', damage 1) and the micro-cracks."""
        broken = self.cracks.assign(state=pd.Categorical(["broken"] * len(self.cracks), categories=["broken", "damaged"]),
                                    damage=1.0)
        micro = self.microcracks
        return pd.concat([broken, micro], ignore_index=True) if len(micro) else broken

    def step_of(self, state: str) -> int:
        """Step of a named state: 'initial', 'peak', 'end'/'final', or a step number."""
        h = self.history
        if state == "initial":
            return int(h["step"].iloc[0])
        if state == "peak":
            return int(h["step"].iloc[int(np.argmax(h[self.load_key].to_numpy()))])
        if state in ("end", "final"):
            return int(h["step"].iloc[-1])
        if state.isdigit():
            return int(state)
        raise RunFolderError(f"unknown state {state!r} (use initial, peak, end or a step number)")
