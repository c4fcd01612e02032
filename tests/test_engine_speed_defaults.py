"""The tiny cylinder with the first time step rule (`loading.timestep_rule = "legacy"`) on the same
specimen as the session's default run: the peak and the secant modulus within 2 %, both runs
quasi-static, the energy budget closing within 5 % in both."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

pytestmark = pytest.mark.engine

DATA = Path(__file__).parent / "data"


def test_cylinder_result_unchanged_by_the_time_step_rule(tiny_run, tmp_path):
    from cdem.runner import Runner

    out = tmp_path / "legacy"
    out.mkdir()
    shutil.copytree(tiny_run.out / "specimen", out / "specimen")
    case = tmp_path / "ucs_tiny_legacy.toml"
    case.write_text(f'[meta]\nbase = "{DATA / "ucs_tiny.toml"}"\n\n[loading]\ntimestep_rule = "legacy"\n')
    old = Runner(case, out, progress=False, echo=None).run().summary
    new = tiny_run.summary
    assert old["timestep_s"] < 0.5 * new["timestep_s"]
    assert new["steps"] < 0.5 * old["steps"]
    assert new["peak_stress_Pa"] == pytest.approx(old["peak_stress_Pa"], rel=0.02)
    assert new["secant_modulus_Pa"] == pytest.approx(old["secant_modulus_Pa"], rel=0.02)
    for s in (old, new):
        assert s["quasi_static_ok"]
        assert s["energy_closure_error"] < 0.05
