"""Stress-rate control of the tiny cylinder on the real LAMMPS: the stress rises at the set rate, and the
run goes on past the peak under displacement control."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

DATA = Path(__file__).parent / "data"


@pytest.mark.engine
def test_stress_rate_control_keeps_the_rate_then_softens(tmp_path, tiny_run):
    from cdem.runner import Runner

    case = tmp_path / "ucs_tiny_servo.toml"
    case.write_text(
        f'[meta]\nbase = "{(DATA / "ucs_tiny.toml").as_posix()}"\nname = "ucs_tiny_servo"\n\n'
        '[loading]\nplaten_velocity = 0.02\ncontrol = "stress_rate"\nstress_rate = 5e8\n'
    )
    out = tmp_path / "run"
    out.mkdir()
    shutil.copytree(tiny_run.out / "specimen", out / "specimen")  # same specimen hash: only the loading runs
    s = Runner(case, out, progress=False, echo=None).run().summary
    control = s["stress_rate_control"]
    assert control["achieved_Pa_s"] == pytest.approx(5e8, rel=0.05)  # fitted from 10 % to 90 % of the hand-over stress
    assert control["rows_fitted"] >= 20
    rows = (out / "history.csv").read_text().splitlines()
    head = rows[0].split(",")
    col = {k: head.index(k) for k in ("time_s", "stress_Pa", "platen_speed_m_s")}
    t, stress, speed = (np.array([float(r.split(",")[col[k]]) for r in rows[1:]]) for k in col)
    peak = int(np.argmax(stress))
    # the servo hands over where the stress stops rising at full speed: at the peak, or (as here, a burst
    # of breaks) at a local maximum close below it; never in the elastic range
    assert control["switched_at_stress_Pa"] >= 0.75 * stress[peak]
    assert control["switched_at_time_s"] >= 0.8 * t[peak]
    assert np.all(speed[t > control["switched_at_time_s"]] == pytest.approx(0.02))  # then constant speed
    assert np.all(speed <= 0.02 + 1e-12) and np.all(speed >= 0.0)
    assert stress[-1] < 0.8 * stress.max()  # and the softening branch is there
    assert json.loads((out / "run.json").read_text())["status"] == "complete"
