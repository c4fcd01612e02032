"""The adaptive loading rate (loading.adaptive_rate): the controller's rule without an engine, and on the tiny
cylinder with the real engine: faster while no bond is damaged, the case's speed once bonds break, the platens'
travel continuous across the speed changes."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pandas as pd
import pytest
from conftest import DATA


def test_the_factor_grows_while_calm_and_falls_back_at_damage():
    from cdem.running.servo import AdaptiveRate

    a = AdaptiveRate(base=0.01, factor_max=4.0, ke_limit=0.01)
    speeds = [a.next_velocity(0.001 * k, 0.0, 0, 10_000, 0.0, 1.0, True, 0.001) for k in range(10)]
    assert speeds[0] == pytest.approx(0.0125) and max(speeds) == pytest.approx(0.04)  # x 1.25 per chunk, capped
    assert a.next_velocity(0.011, 0.0, 2, 10_000, 0.0, 1.0, True, 0.001) == pytest.approx(0.01)  # 2 > 1e-4 x 10,000
    assert a.next_velocity(0.012, 0.0, 3, 10_000, 0.0, 1.0, True, 0.001) == pytest.approx(0.01)  # one more: stays
    assert a.next_velocity(0.013, 0.0, 3, 10_000, 0.005, 1.0, True, 0.001) == pytest.approx(0.01)  # ke 0.5 % > 0.3 %
    # once damaged the factor stays 1; the kinetic energy counts only above the monitor floor; a beam holds, then ramps
    assert a.next_velocity(0.014, 0.0, 3, 10_000, 0.0, 1.0, True, 0.001) == pytest.approx(0.01)  # damaged: stays
    c = AdaptiveRate(base=0.01, factor_max=4.0, ke_limit=0.01)
    assert c.next_velocity(0.0, 0.0, 0, 10_000, 0.5, 1.0, False, 0.001) == pytest.approx(0.0125)
    b = AdaptiveRate(base=0.05, factor_max=4.0, ke_limit=0.01, hold_time=0.01, ramp_time=0.01)
    assert b.next_velocity(0.005, 0.0, 0, 100, 0.0, 0.0, False, 0.001) == 0.0
    assert b.next_velocity(0.0145, 0.0, 0, 100, 0.0, 0.0, False, 0.001) == pytest.approx(0.025)  # mid-ramp
    assert b.factor == 1.0
    assert AdaptiveRate.from_state(b.state()) == b


def test_adaptive_rate_is_refused_where_the_runner_cannot_set_the_speed(tmp_path):
    from cdem.labtests import load_case

    for base, extra, match in (
        ("bz_tiny.toml", "", "only uniaxial compression and three- and four-point bending"),
        ("ucs_tiny.toml", 'control = "stress_rate"\nstress_rate = 1e9\n', "only under displacement control"),
    ):
        f = tmp_path / f"x_{base}"
        f.write_text(f'[meta]\nbase = "{DATA / base}"\n\n[loading]\nadaptive_rate = 3\n{extra}')
        with pytest.raises(Exception, match=match):
            load_case(f)


def test_tiny_cylinder_runs_fast_until_bonds_break_then_at_its_speed(tiny_run, tmp_path):
    from cdem.runner import Runner

    case = tmp_path / "adaptive.toml"
    case.write_text(f'[meta]\nbase = "{DATA / "ucs_tiny.toml"}"\n\n[loading]\nadaptive_rate = 4\n')
    out = tmp_path / "run"
    out.mkdir()
    shutil.copytree(tiny_run.out / "specimen", out / "specimen")
    Runner(case, out, progress=False, echo=None).run()
    h = pd.read_csv(out / "history.csv")
    base = 0.01
    speed = h["platen_speed_m_s"].to_numpy()[1:]  # the speed of the chunk that ended at each row
    damaged = h["broken_bonds"].to_numpy()
    first = int(np.argmax(damaged > 0))
    assert speed[: first - 1].max() > 2.0 * base  # fast while elastic
    assert np.all(speed[first:] == pytest.approx(base))  # the case's speed once bonds break (none heal)
    # the travel is continuous: each row's displacement is the previous one plus its chunk's speed x time
    disp, t = h["platen_disp_m"].to_numpy(), h["time_s"].to_numpy()
    assert np.allclose(np.diff(disp), speed * np.diff(t), rtol=1e-6, atol=1e-15)  # the history keeps 10 digits
    summ = json.loads((out / "summary.json").read_text())
    assert summ["steps"] < tiny_run.summary["steps"]
