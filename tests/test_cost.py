"""The cost before a run (cdem.labtests.cost): what `cdem validate` and `cdem run` print before an engine
starts, and that its figures follow from the case (steps = travel / (velocity x time step), the hold)."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from cdem.cli import main
from cdem.labtests import lab_test, load_case
from cdem.labtests.cost import LOADING_RATE, run_cost, span, steps_text

CASES = Path(__file__).resolve().parent.parent / "cases"


def test_validate_prints_the_time_step_the_steps_and_a_wall_time_range(capsys):
    assert main(["validate", str(CASES / "4pb_rc_thesis_calibrated.toml"), "--ranks", "2"]) == 0
    out = capsys.readouterr().out
    cost = out[out.index("  cost       :") :]
    assert "time step" in cost and "particles (expected)" in cost and "2 ranks" in cost
    for what in ("packing", "settling hold", "expected stop", "travel limit", "in all about"):
        assert what in cost, what
    assert cost.rstrip().splitlines()[-1].strip().startswith("in all about")
    assert " h " in cost.splitlines()[-1]  # the thesis beam takes hours, and says so


def test_the_steps_follow_from_the_travel_the_velocity_and_the_time_step():
    """With the specimen's step and count known (as `cdem run` has them before loading): the steps to the
    travel limit are travel / (v dt), the wall time is particles x steps / (rate x ranks)."""
    case = load_case(CASES / "ucs_small_calibrated.toml")
    dt = 6.7e-8
    cost = run_cost(case, lab_test(case), 2, particles=3500, timestep=dt, packed=True)
    limit = case.loading.max_strain * case.specimen.height / 2.0 / (case.loading.velocity * dt)
    assert cost.limit_steps == (math.ceil(limit), math.ceil(limit))
    assert cost.timestep_s == (dt, dt) and cost.packing_s is None
    # the expected stop lies before the limit: about 1.5 x the elastic strain at fc, per platen
    stop = cost.stop_steps[0]
    assert 0.3 * limit < stop < limit
    low, high = cost.wall_s()
    assert low == pytest.approx(stop * 3500 / (LOADING_RATE[1] * 2))
    assert high == pytest.approx(stop * 3500 / (LOADING_RATE[0] * 2))


def test_a_beam_with_a_settling_hold_counts_it_and_a_reinforced_beam_runs_to_its_ductility_stop():
    rc = load_case(CASES / "4pb_rc_thesis_calibrated.toml")
    cost = run_cost(rc, lab_test(rc), 2, particles=25_692, timestep=2.04e-7, packed=True)
    hold = math.ceil(rc.loading.hold_time / 2.04e-7 - 1e-9)
    assert cost.hold_steps == (hold, hold)
    assert cost.stop_steps[0] > hold and cost.stop_steps[0] <= cost.limit_steps[0]
    plain = load_case(CASES / "3pb_small_calibrated.toml")
    pc = run_cost(plain, lab_test(plain), 1)
    assert pc.stop_steps[1] < 0.1 * pc.limit_steps[1]  # a plain beam stops long before its travel limit
    assert pc.timestep_s[0] < pc.timestep_s[1]  # before packing the step is a range


def test_spans_and_step_counts_read_as_a_person_writes_them():
    assert span((30.0, 95.0)) == "30-95 s"
    assert span((90.0, 400.0)) == "1.5-6.7 min"
    assert span((4 * 3600.0, 9 * 3600.0)) == "4-9 h"
    assert span((3.0, 12.0)) == "3-12 s"
    assert steps_text((31_234, 31_234)) == "31,000"
    assert steps_text((26_400, 39_200)) == "26,000-39,000"
