"""Energy budget of a run: where the work that enters the specimen goes (J, from history.csv).

Input (summed by the engine every ``output.energy_every`` steps and averaged per chunk): the work of
the walls on the particles, W_in = the power of the wall contact forces on the particles' motion
(force x velocity + torque x spin), plus gravity's work. The load cell's view, wall force x wall
velocity, is reported beside it; the two differ by what the wall contacts themselves store and
dissipate. Stored (sampled at the end of each chunk): the work done on the intact bonds, contact
springs (normal and tangential), the steel bonds' elastic energy, kinetic energy (translation +
rotation). Dissipated: local
(Cundall) damping (summed by the engine), contact dashpots, friction slip and bond dashpots
(instantaneous powers at the end of each chunk, trapezoid rule in time), and the work done on the
broken bonds up to their last recorded state (at most one chunk before the break), the steel's plastic
work and its dashpots. With the bond
models parallel_bond and hentz the bond style tallies its bonds itself, every step: elastic energy,
dashpot and softening dissipation, and the energy each bond held when it broke.

Everything is counted from the start of the budget: the first row (uniaxial), or the end of the
hold (bending: the rollers start moving). Closure error: |W_in - (stored change + dissipated)| / W_in.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd

from .figures import axis, finish, pyplot

STORED = ["bond_strain_J", "steel_elastic_J", "contact_normal_J", "contact_tangential_J", "kinetic_J"]
DISSIPATED = [
    "local_damping_J",
    "contact_dashpot_J",
    "friction_J",
    "bond_dashpot_J",
    "bond_softening_J",
    "bond_breakage_J",
    "steel_plastic_J",
    "steel_dashpot_J",
]
LABELS = {
    "bond_strain_J": "bond strain",
    "steel_elastic_J": "steel, elastic",
    "steel_plastic_J": "steel, plastic work",
    "steel_dashpot_J": "steel dashpots",
    "contact_normal_J": "contact springs, normal",
    "contact_tangential_J": "contact springs, tangential",
    "kinetic_J": "kinetic",
    "local_damping_J": "local damping",
    "contact_dashpot_J": "contact dashpots",
    "friction_J": "friction slip",
    "bond_dashpot_J": "bond dashpots",
    "bond_softening_J": "bond softening",
    "bond_breakage_J": "released by bond breakage",
}


def has_budget(history: pd.DataFrame) -> bool:
    return "power_in_W" in history and "bond_energy_J" in history


def budget_start(history: pd.DataFrame) -> int:
    """Row index where the budget starts: 0, or the last row of the hold for bending tests."""
    if "jack_disp_m" in history:
        held = np.flatnonzero(history["jack_disp_m"].to_numpy() <= 0.0)
        return int(held[-1]) if len(held) else 0
    return 0


def _chunk_sum(power: pd.Series, steps: pd.Series, dt: float) -> np.ndarray:
    """J: cumulative energy from chunk-averaged powers (each row: the mean over the steps since the last)."""
    return np.cumsum(power.to_numpy() * steps.diff().fillna(0.0).to_numpy() * dt)


def _trapezoid(power: pd.Series, time: pd.Series) -> np.ndarray:
    p = power.to_numpy()
    t = time.to_numpy()
    inc = np.zeros(len(p))
    inc[1:] = 0.5 * (p[1:] + p[:-1]) * np.diff(t)
    return np.cumsum(inc)


def released_energy(steps: np.ndarray, break_step: np.ndarray, energy: np.ndarray) -> np.ndarray:
    """J: energy held by the bonds broken up to each step (bonds without a recorded state count 0)."""
    e = np.nan_to_num(np.asarray(energy, dtype=float))
    order = np.argsort(break_step, kind="stable")
    cum = np.concatenate([[0.0], np.cumsum(e[order])])
    return cum[np.searchsorted(np.asarray(break_step)[order], steps, side="right")]


def energy_budget(history: pd.DataFrame, cracks: pd.DataFrame, timestep: float) -> pd.DataFrame:
    """One row per history row from the budget start: input, stored (change since the start) and
    dissipated energies (J), and the closure error."""
    h = history.iloc[budget_start(history) :].reset_index(drop=True)
    out = pd.DataFrame({"step": h["step"]})
    for c in ("platen_strain", "gauge_strain", "jack_disp_m", "deflection_m"):
        if c in h:
            out[c] = h[c]
    out["work_gravity_J"] = _chunk_sum(h["power_gravity_W"], h["step"], timestep)
    out["work_in_J"] = _chunk_sum(h["power_in_W"], h["step"], timestep) + out["work_gravity_J"]
    out["work_boundary_J"] = _chunk_sum(h["power_boundary_W"], h["step"], timestep)
    out["bond_strain_J"] = h["bond_energy_J"] - h["bond_energy_J"].iloc[0]
    out["contact_normal_J"] = h["contact_energy_normal_J"] - h["contact_energy_normal_J"].iloc[0]
    out["contact_tangential_J"] = h["contact_energy_tangential_J"] - h["contact_energy_tangential_J"].iloc[0]
    out["kinetic_J"] = h["kinetic_J"] - h["kinetic_J"].iloc[0]
    out["local_damping_J"] = _chunk_sum(h["power_local_damping_W"], h["step"], timestep)
    out["contact_dashpot_J"] = _trapezoid(h["power_contact_dashpot_W"], h["time_s"])
    out["friction_J"] = _trapezoid(h["power_friction_W"], h["time_s"])
    if "bond_released_total_J" in h:  # the bond style's own totals (bond models parallel_bond, hentz)
        for col, total in (
            ("bond_dashpot_J", "bond_dashpot_total_J"),
            ("bond_softening_J", "bond_softening_total_J"),
            ("bond_breakage_J", "bond_released_total_J"),
        ):
            out[col] = h[total] - h[total].iloc[0]
    else:  # bpm: rebuilt bond states
        out["bond_dashpot_J"] = _trapezoid(h["power_bond_dashpot_W"], h["time_s"])
        out["bond_softening_J"] = 0.0
        e = cracks["energy_before_J"].to_numpy() if "energy_before_J" in cracks else np.zeros(len(cracks))
        released = released_energy(h["step"].to_numpy(), cracks["step"].to_numpy(), e)
        out["bond_breakage_J"] = released - released[0]
    if "steel_elastic_J" in h:  # reinforced (bpm): the steel bonds' energies, sampled at the rows
        out["steel_elastic_J"] = h["steel_elastic_J"] - h["steel_elastic_J"].iloc[0]
        out["steel_plastic_J"] = h["steel_plastic_J"] - h["steel_plastic_J"].iloc[0]
        out["steel_dashpot_J"] = _trapezoid(h["power_steel_dashpot_W"], h["time_s"])
    else:  # bond style cdem: the steel's elastic energy is in the bonds' (bond_strain_J), its dashpot in theirs
        out["steel_elastic_J"] = out["steel_plastic_J"] = out["steel_dashpot_J"] = 0.0
        if "bond_plastic_total_J" in h:
            out["steel_plastic_J"] = h["bond_plastic_total_J"] - h["bond_plastic_total_J"].iloc[0]
    out["stored_J"] = out[STORED].sum(axis=1)
    out["dissipated_J"] = out[DISSIPATED].sum(axis=1)
    balance = out["work_in_J"] - out["stored_J"] - out["dissipated_J"]
    with np.errstate(divide="ignore", invalid="ignore"):
        out["closure_error"] = np.abs(balance) / out["work_in_J"].where(out["work_in_J"] > 0)
    return out


def budget_summary(budget: pd.DataFrame, peak_step: int) -> dict[str, Any]:
    """summary.json entries: closure error at the end and at the peak, and the partition at both (J)."""
    end = budget.iloc[-1]
    at_peak = budget.iloc[int(np.argmin(np.abs(budget["step"].to_numpy() - peak_step)))]
    part = {
        c: {"peak": float(at_peak[c]), "end": float(end[c])}
        for c in ["work_in_J", "work_boundary_J", *STORED, *DISSIPATED]
    }
    return {
        "energy_closure_error": float(end["closure_error"]),
        "energy_closure_error_at_peak": float(at_peak["closure_error"]),
        "energy_budget_J": part,
    }


# one tab20 colour per term, the same in every run (stored: blues, greens, purple; dissipated: the rest)
COLOUR_INDEX = {
    "bond_strain_J": 0,
    "steel_elastic_J": 1,
    "contact_normal_J": 4,
    "contact_tangential_J": 5,
    "kinetic_J": 8,
    "local_damping_J": 10,
    "contact_dashpot_J": 12,
    "friction_J": 14,
    "bond_dashpot_J": 16,
    "bond_softening_J": 17,
    "bond_breakage_J": 6,
    "steel_plastic_J": 2,
    "steel_dashpot_J": 3,
}


# x axis of the budget plot per travel column: label and the factor from the column's SI unit
def plot_budget(budget: pd.DataFrame, travel: str, path, run_name: str = "") -> None:
    """Stacked partition of the input work against strain or jack travel, input work on top."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7.5, 4.8))
    label, scale = axis(travel) if travel in budget else ("step", 1.0)
    x = budget[travel] * scale if travel in budget else budget["step"]
    cols = [c for c in (*STORED, *DISSIPATED) if budget[c].any()]  # terms a run does not have (all zero) left out
    ys = [np.maximum(budget[c].to_numpy(), 0.0) for c in cols]
    tab = plt.get_cmap("tab20").colors
    ax.stackplot(x, ys, labels=[LABELS[c] for c in cols], colors=[tab[COLOUR_INDEX[c]] for c in cols], alpha=0.9)
    ax.plot(x, budget["work_in_J"], color="k", lw=1.6, label="work of the walls on the particles (+ gravity)")
    ax.plot(x, budget["work_boundary_J"], color="k", lw=1.0, ls="--", label="wall force x wall travel")
    ax.set_xlabel(label)
    ax.set_ylabel("energy since the start of loading (J)")
    ax.legend(fontsize=7, loc="upper left")
    ax.set_title(f"{run_name}: energy budget (stored below, dissipated above)", fontsize=10)
    finish(plt, fig, path)
