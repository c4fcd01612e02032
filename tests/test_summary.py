"""Curve analysis and stop logic on synthetic histories (no engine)."""

from __future__ import annotations

import numpy as np
import pytest

from cdem.postproc.summary import curve_metrics, quasi_static_checks
from cdem.runner import QuasiStaticMonitor
from cdem.running.loading_loop import past_stop_fraction


def _rows(stress, eps, nu=0.2, gauge_ratio=0.5, ke=1e-6):
    rows = []
    work = 0.0
    for k, (s, e) in enumerate(zip(stress, eps)):
        work += s * 1e-4
        rows.append({"step": 100 * k, "stress_Pa": s, "platen_strain": e, "gauge_strain": gauge_ratio * e,
                     "lateral_strain": nu * gauge_ratio * e, "broken_bonds": int(1000 * max(e - 0.002, 0)),
                     "kinetic_J": ke, "boundary_work_J": work, "top_force_N": s, "bottom_force_N": s,
                     "love_stress_Pa": s})
    return rows


def test_linear_then_softening_curve():
    eps = np.linspace(0.0, 0.004, 81)
    E = 20e9
    stress = np.where(eps <= 0.003, E * eps, E * 0.003 - 40e9 * (eps - 0.003))
    m = curve_metrics(_rows(stress, eps))
    assert m["peak_stress_Pa"] == pytest.approx(60e6)
    assert m["strain_at_peak"] == pytest.approx(0.003)
    assert m["secant_modulus_platen_Pa"] == pytest.approx(E, rel=1e-6)
    assert m["secant_modulus_Pa"] == pytest.approx(2 * E, rel=1e-6)  # gauge strain is half the platen strain
    assert m["poisson_ratio"] == pytest.approx(0.2, rel=1e-6)
    assert m["softened"]
    assert m["final_stress_fraction_of_peak"] == pytest.approx((60e6 - 40e9 * 0.001) / 60e6)


def test_stop_fraction_needs_two_rows_below_after_the_peak():
    rows = _rows([0, 1e6, 2e6, 3e6, 2.0e6], np.linspace(0, 1e-3, 5))
    assert not past_stop_fraction(rows, 3, 0.7, 1e5)  # one row below is not enough
    rows += _rows([1.9e6], [1.2e-3])
    assert past_stop_fraction(rows, 3, 0.7, 1e5)
    assert not past_stop_fraction(rows, 3, 0.7, 5e6)  # a peak below the noise floor is no peak


def test_quasi_static_monitor_warns_once_on_persistent_kinetic_energy():
    calm = _rows(np.linspace(0, 3e6, 40), np.linspace(0, 1e-3, 40), ke=1e-9)
    mon = QuasiStaticMonitor(0.01, 1e5)
    assert all(mon.check(calm[: k + 1], k) is None for k in range(40))
    loud = _rows(np.linspace(0, 3e6, 40), np.linspace(0, 1e-3, 40), ke=1e5)
    mon = QuasiStaticMonitor(0.01, 1e5)
    msgs = [mon.check(loud[: k + 1], k) for k in range(40)]
    assert sum(m is not None for m in msgs) == 1
    assert quasi_static_checks(calm, 0.01)["quasi_static_ok"]
    assert not quasi_static_checks(loud, 0.01)["quasi_static_ok"]


def test_an_interrupted_run_reports_its_time_step_from_the_history():
    """A run stopped before its summary (interrupted, failed) still gets the time step its rows were
    written at: the median of d(time) / d(step) over the history, rows that repeat a step skipped."""
    import pandas as pd

    from cdem.postproc.report_common import history_timestep

    steps = np.array([0, 70, 140, 140, 210, 280])
    df = pd.DataFrame({"step": steps, "time_s": steps * 2.5e-7})
    assert history_timestep(df) == pytest.approx(2.5e-7)
    assert history_timestep(df.iloc[:1]) is None
