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
        rows.append(
            {
                "step": 100 * k,
                "stress_Pa": s,
                "platen_strain": e,
                "gauge_strain": gauge_ratio * e,
                "lateral_strain": nu * gauge_ratio * e,
                "broken_bonds": int(1000 * max(e - 0.002, 0)),
                "kinetic_J": ke,
                "boundary_work_J": work,
                "top_force_N": s,
                "bottom_force_N": s,
                "love_stress_Pa": s,
            }
        )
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


# a small cylinder's precursor (measured: the tiny cylinder at 0.8 x its bond strength): a local peak of
# 0.86 MPa at a platen strain of 1.84e-4, two rows below 70 % of it, then the climb to the real peak of
# 2.32 MPa at 5.9e-4 and the failure (MPa, per 500 steps of 2.04e-5 strain)
PRECURSOR = [
    0.0,
    0.046,
    0.118,
    0.217,
    0.325,
    0.449,
    0.593,
    0.746,
    0.864,
    0.865,
    0.737,
    0.705,
    0.600,
    0.598,
    0.767,
    0.850,
    0.971,
    0.909,
    0.963,
    0.950,
    1.014,
    1.189,
    1.398,
    1.622,
    1.823,
    2.065,
    2.151,
    2.014,
    2.167,
    2.316,
    1.388,
    0.002,
    0.001,
]


def _stops_at(stress_mpa, confirm):
    """The row at which the stop criterion (70 %) first holds, or None."""
    rows = _rows(np.array(stress_mpa) * 1e6, 2.04e-5 * np.arange(len(stress_mpa)))
    for n in range(2, len(rows) + 1):
        part = rows[:n]
        peak_idx = int(np.argmax([r["stress_Pa"] for r in part]))
        if past_stop_fraction(part, peak_idx, 0.7, 1e4, "stress_Pa", "platen_strain", confirm):
            return n - 1
    return None


def test_a_local_drop_that_recovers_does_not_end_the_run():
    """Two rows below 70 % of a precursor peak stopped the old rule at 0.86 MPa; confirmed over a quarter of
    the travel to the peak, the run goes on to the real peak and stops at the failure after it."""
    assert _stops_at(PRECURSOR, confirm=0.0) == 13  # the old rule: fc 0.865 MPa
    stop = _stops_at(PRECURSOR, confirm=0.25)
    assert stop == 32  # the deep fall after the real peak: two rows below half the fraction stop at once


def test_a_shallow_fall_stops_once_it_has_stayed_below_the_fraction():
    """Softening that lingers just below the fraction: the stop waits for the confirmation travel only."""
    curve = [0.2 * k for k in range(11)] + [1.6, 1.5, 1.45, 1.4, 1.38, 1.36, 1.35, 1.34, 1.33, 1.32]
    # the peak 2.0 MPa at row 10 (travel 10 rows): 70 % is 1.4, first below at row 15 (1.38)
    assert _stops_at(curve, confirm=0.0) == 16  # the second row below
    assert _stops_at(curve, confirm=0.25) == 15 + 3  # 2.5 rows of travel past the first row below, rounded up
    assert _stops_at(curve, confirm=1.0) is None  # ten rows below would be needed; only six follow


def test_a_load_that_rises_again_without_new_breaks_is_reported():
    """A beam's load falls to 20 % of its peak and climbs back to 60 % with no new broken bond (as the small
    calibrated beam did, whose 5 % stop could then never end it): the summary and the report say so."""
    from cdem.postproc.stop_checks import stop_checks, warnings_banner

    force = [0, 1e3, 2e3, 3e3, 1.5e3, 600, 900, 1.2e3, 1.5e3, 1.8e3, 1.8e3]
    broken = [0, 0, 5, 20, 80, 95, 95, 95, 95, 95, 95]
    rows = [{"step": 100 * k, "load_force_N": f, "broken_bonds": b} for k, (f, b) in enumerate(zip(force, broken))]
    checks = stop_checks(rows, "load_force_N", 3.2e3, "kN", 1e3)
    rose = checks["rose_again"]
    assert rose["from_fraction_of_peak"] == pytest.approx(0.2) and rose["to_fraction_of_peak"] == pytest.approx(0.6)
    assert rose["new_broken_bonds"] == 0 and (rose["from_step"], rose["to_step"]) == (500, 900)
    assert checks["peak_fraction_of_expected"] == pytest.approx(3 / 3.2)
    assert len(checks["warnings"]) == 1 and "no new broken bond" in checks["warnings"][0]
    assert warnings_banner({"stop_checks": checks}).startswith("> **Check this run:** after the peak")
    # a curve that softens to the end without climbing back: nothing to say
    calm = stop_checks(rows[:6], "load_force_N", 3.2e3, "kN", 1e3)
    assert calm["rose_again"] is None and calm["warnings"] == []


def test_a_residual_load_above_the_stop_fraction_is_reported():
    """A plain beam fails (100 % to 17 %) and then carries 8 % on contacts to the end of its travel: its 5 %
    stop never came; the summary says so and what to do (measured on the small calibrated beam)."""
    from cdem.postproc.stop_checks import stop_checks

    force = [
        0,
        3e3,
        6e3,
        9e3,
        10.2e3,
        1.7e3,
        1.27e3,
        1.1e3,
        0.99e3,
        0.92e3,
        0.87e3,
        0.82e3,
        0.8e3,
        0.78e3,
        0.78e3,
        0.78e3,
        0.79e3,
    ]
    rows = [{"step": 7080 * k, "load_force_N": f, "broken_bonds": 0} for k, f in enumerate(force)]
    checks = stop_checks(rows, "load_force_N", None, "kN", 1e3, 0.05, "max_displacement")
    assert checks["residual_fraction_of_peak"] == pytest.approx(0.78 / 10.2, rel=0.02)
    assert any("settled at 8% of its peak, above the stop fraction 5%" in w for w in checks["warnings"])
    assert stop_checks(rows, "load_force_N", None, "kN", 1e3, 0.05, "stop_fraction")["warnings"] == []


def test_a_peak_far_below_the_expected_one_and_a_negative_poisson_ratio_are_warned_about():
    from cdem.postproc.stop_checks import curve_warnings, stop_checks

    rows = _rows(1e6 * np.array([0, 0.3, 0.6, 0.86, 0.5, 0.2]), np.linspace(0, 5e-4, 6))
    checks = stop_checks(rows, "stress_Pa", 30e6, "MPa", 1e6)
    assert checks["peak_fraction_of_expected"] == pytest.approx(0.86 / 30)
    assert "0.86 MPa, is 3% of the 30 MPa" in checks["warnings"][0]
    assert stop_checks(rows, "stress_Pa", None)["warnings"] == []  # a folder that does not record it: no claim
    assert "outside 0-0.5" in curve_warnings({"poisson_ratio": -0.058})[0]
    assert curve_warnings({"poisson_ratio": 0.19}) == [] and curve_warnings({}) == []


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

    from cdem.postproc.run_folder import history_timestep

    steps = np.array([0, 70, 140, 140, 210, 280])
    df = pd.DataFrame({"step": steps, "time_s": steps * 2.5e-7})
    assert history_timestep(df) == pytest.approx(2.5e-7)
    assert history_timestep(df.iloc[:1]) is None
