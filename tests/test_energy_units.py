"""Energy budget arithmetic on hand-made histories (no engine)."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from postproc.energy import budget_start, energy_budget, released_energy

DT = 1e-7


def history(n: int = 11, chunk: int = 100, power: float = 2.0) -> pd.DataFrame:
    """A specimen loaded at constant input power that stores 60 % in its bonds and dissipates 20 %
    in local damping and 10 % in contact dashpots."""
    step = np.arange(n) * chunk
    t = step * DT
    w = power * t
    return pd.DataFrame({
        "step": step, "time_s": t, "platen_strain": step * 1e-6, "kinetic_J": np.full(n, 1e-9),
        "power_in_W": np.r_[0.0, np.full(n - 1, power)], "power_gravity_W": 0.0,
        "power_boundary_W": np.r_[0.0, np.full(n - 1, 1.1 * power)],
        "power_local_damping_W": np.r_[0.0, np.full(n - 1, 0.2 * power)],
        "power_contact_dashpot_W": np.full(n, 0.1 * power), "power_friction_W": 0.0, "power_bond_dashpot_W": 0.0,
        "bond_energy_J": 0.6 * w + 0.001,
        "contact_energy_normal_J": 0.0, "contact_energy_tangential_J": 0.0,
    })


def test_budget_of_a_consistent_history_closes():
    h = history()
    # one bond breaks at step 500, holding 10 % of the work done up to then
    e_bond = 0.1 * 2.0 * 500 * DT
    cracks = pd.DataFrame({"step": [500], "energy_before_J": [e_bond]})
    b = energy_budget(h, cracks, DT)
    w = 2.0 * h["time_s"].to_numpy()
    assert b["work_in_J"].to_numpy() == pytest.approx(w, rel=1e-12)
    assert b["work_boundary_J"].to_numpy() == pytest.approx(1.1 * w, rel=1e-12)
    assert b["local_damping_J"].to_numpy() == pytest.approx(0.2 * w, rel=1e-12)
    assert b["contact_dashpot_J"].to_numpy() == pytest.approx(0.1 * w, rel=1e-12)
    assert b["bond_breakage_J"].to_numpy() == pytest.approx(np.where(h["step"] >= 500, e_bond, 0.0))
    # 60 % stored + 30 % dissipated + the bond's share: the rest of the last 10 % is the error
    err = b["closure_error"].to_numpy()
    assert np.isnan(err[0])
    assert err[-1] == pytest.approx(abs(0.1 * w[-1] - e_bond) / w[-1])


def test_released_energy_counts_each_bond_from_its_break():
    steps = np.array([0, 100, 200, 300])
    e = released_energy(steps, np.array([150, 100, 300, 250]), np.array([1.0, 2.0, np.nan, 4.0]))
    assert e.tolist() == [0.0, 2.0, 3.0, 7.0]


def test_bending_budget_starts_when_the_hold_ends():
    h = pd.DataFrame({"jack_disp_m": [0.0, 0.0, 0.0, 1e-6, 2e-6]})
    assert budget_start(h) == 2
    assert budget_start(pd.DataFrame({"platen_strain": [0.0, 1e-5]})) == 0
