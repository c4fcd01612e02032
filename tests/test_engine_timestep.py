"""The time step rule against the empirical stability limit, on the tiny cylinder's packed specimen for
each bond model: free, undamped, unbreakable, from random velocities (cdem.running.stability). The step the
case uses and the guaranteed bound itself must not gain energy; a step four times the bound must,
so that the probe can tell the two apart."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

pytestmark = pytest.mark.engine

DATA = Path(__file__).parent / "data"
MODELS = {
    "bpm": "",
    "parallel_bond": '[bonds]\nmodel = "parallel_bond"\n',
    "hentz": '[bonds]\nmodel = "hentz"\nsoftening = 2.0\n',
}


@pytest.mark.parametrize("model", sorted(MODELS))
def test_chosen_step_and_bound_are_stable_four_times_the_bound_is_not(model, tiny_run, tmp_path):
    from cdem.cli_analysis import probe_timesteps
    from cdem.running.stability import GROWTH_LIMIT

    folder = tmp_path / model
    folder.mkdir()
    shutil.copytree(tiny_run.out / "specimen", folder / "specimen")
    (folder / "case.toml").write_text(
        f'[meta]\nbase = "{DATA / "ucs_tiny.toml"}"\nname = "ucs_tiny_{model}"\n\n{MODELS[model]}'
    )
    first = probe_timesteps(folder, [1.0, 4.0], steps=1500)
    chosen = probe_timesteps(folder, [first["case_factor"]], steps=1500)["probes"][0]
    by_factor = {p["factor"]: p for p in first["probes"]}
    assert chosen["stable"], (
        f"{model}: the case's step {chosen['timestep_s']:.3g} s gained energy x{chosen['growth']:.3g}"
    )
    assert chosen["growth"] <= GROWTH_LIMIT
    assert by_factor[1.0]["stable"], f"{model}: the guaranteed bound gained energy x{by_factor[1.0]['growth']:.3g}"
    assert not by_factor[4.0]["stable"]
    assert first["case_factor"] < 1.0  # the case's step lies below the undamped bound of the free specimen
