"""Energy budget arithmetic on hand-made histories (no engine)."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from cdem.postproc.energy import budget_start, energy_budget, released_energy

DT = 1e-7


def history(n: int = 11, chunk: int = 100, power: float = 2.0) -> pd.DataFrame:
    """A specimen loaded at constant input power that stores 60 % in its bonds and dissipates 20 %
    in local damping and 10 % in contact dashpots."""
    step = np.arange(n) * chunk
    t = step * DT
    w = power * t
    return pd.DataFrame(
        {
            "step": step,
            "time_s": t,
            "platen_strain": step * 1e-6,
            "kinetic_J": np.full(n, 1e-9),
            "power_in_W": np.r_[0.0, np.full(n - 1, power)],
            "power_gravity_W": 0.0,
            "power_boundary_W": np.r_[0.0, np.full(n - 1, 1.1 * power)],
            "power_local_damping_W": np.r_[0.0, np.full(n - 1, 0.2 * power)],
            "power_contact_dashpot_W": np.full(n, 0.1 * power),
            "power_friction_W": 0.0,
            "power_bond_dashpot_W": 0.0,
            "bond_energy_J": 0.6 * w + 0.001,
            "contact_energy_normal_J": 0.0,
            "contact_energy_tangential_J": 0.0,
        }
    )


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


def test_steel_bond_energies_from_force_and_length():
    """A steel bond (bpm/spring/plastic, normalize yes) stretched to 3 x its yield strain after
    yielding, opening at 1 mm/s: elastic energy k r0 e_y^2 / 2, plastic work k e_y r0 x (2 e_y),
    dashpot power gamma v^2, recovered from the force the engine reports for it."""
    from types import SimpleNamespace

    from cdem.running.energy_states import (
        AtomIndex,
        BondReference,
        SteelTable,
        steel_sample,
    )

    k, eps_y, eps_c, gamma, r0 = 3.0e7, 2.5e-3, 0.1, 50.0, 0.004
    table = SteelTable(
        [{"bond_type": 1, "style": "bpm/spring/plastic", "k": k, "eps_p": eps_y, "eps_c": eps_c, "gamma": gamma}]
    )
    spec = SimpleNamespace(bonds=np.array([[0, 1]]), x=np.array([[0.0, 0.0, 0.0], [r0, 0.0, 0.0]]))  # at bonding
    e, v = 3.0 * eps_y, 1e-3
    r = r0 * (1.0 + e)
    x = np.array([[0.0, 0.0, 0.0], [r, 0.0, 0.0]])
    vel = np.array([[0.0, 0.0, 0.0], [v, 0.0, 0.0]])
    arrays = SimpleNamespace(x=x, v=vel, index=AtomIndex(np.array([1, 2])))
    smooth = 1.0 - (e / eps_c) ** 8
    force = -(k * eps_y + gamma * v) * smooth  # repulsive positive: the engine's bond/local force
    out = steel_sample(np.array([[r, force]]), np.array([[1.0, 2.0, 1.0]]), arrays, table, BondReference(spec))
    assert out["elastic"][0] == pytest.approx(0.5 * k * r0 * eps_y**2, rel=1e-9)
    assert out["plastic"][0] == pytest.approx(k * eps_y * r0 * 2.0 * eps_y, rel=1e-9)
    assert out["power"][0] == pytest.approx(smooth * gamma * v**2, rel=1e-9)
