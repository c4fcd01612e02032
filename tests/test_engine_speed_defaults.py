"""The tiny cylinder with the first time step rule (`loading.timestep_rule = "legacy"`) on the same
specimen as the session's default run: the secant modulus within 2 %, the peak within 5 %, both runs
quasi-static, the energy budget closing within 5 % in both. The peak of this 650-particle cylinder
hangs on a handful of bonds: a 0.02 % perturbation at a restart moved it by 3 %, another domain
decomposition by 5.5 % (tests/test_engine_ucs.py), so 2 % on its peak is below what it can resolve;
the 2 % comparison of peaks is made on the 3,929-particle calibration cylinder by
bench/bench_speed.py."""

from __future__ import annotations

import shutil
from pathlib import Path

import pandas as pd
import pytest

pytestmark = pytest.mark.engine

DATA = Path(__file__).parent / "data"


# long: the legacy rule's run holds 54,400 steps (51 s of the suite on one core); it guards a rule the
# calibrations no longer use, as its beam counterpart in tests/test_engine_flexural.py; `make test-long`
@pytest.mark.long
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
    assert new["peak_stress_Pa"] == pytest.approx(old["peak_stress_Pa"], rel=0.05)
    assert new["secant_modulus_Pa"] == pytest.approx(old["secant_modulus_Pa"], rel=0.02)
    from cdem.postproc.energy import energy_budget
    from cdem.postproc.run_folder import RunFolder

    for folder, s in ((out, old), (tiny_run.out, new)):
        assert s["quasi_static_ok"]
        run = RunFolder(folder)
        budget = energy_budget(pd.read_csv(folder / "history.csv"), run.cracks, s["timestep_s"])
        assert budget["closure_error"].iloc[-1] < 0.05
