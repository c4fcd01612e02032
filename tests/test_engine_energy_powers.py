"""The energy budget's wall, damping and gravity powers: the plugin's compute cdem/power against the same
sums written as per-atom variable formulas in the deck (``output.energy_powers = "formulas"``), on one
specimen and one rank, so both runs follow the same trajectory. Real engine, no mock."""

from __future__ import annotations

import shutil

import numpy as np
import pandas as pd
import pytest
from conftest import DATA

POWERS = ["power_in_W", "power_local_damping_W", "power_gravity_W", "power_boundary_W"]


def _run(case_text: str, folder, specimen_from):
    from cdem.runner import Runner

    folder.mkdir(parents=True)
    case = folder.parent / f"{folder.name}.toml"
    case.write_text(case_text)
    out = folder / "run"
    out.mkdir()
    shutil.copytree(specimen_from / "specimen", out / "specimen")
    Runner(case, out, progress=False, echo=None).run()
    return out


@pytest.fixture(scope="module")
def rc_specimen(tmp_path_factory):
    """The tiny reinforced beam's specimen, packed once for this module (a folder holding specimen/)."""
    from cdem.runner import Runner

    out = tmp_path_factory.mktemp("rc") / "pack"
    Runner(DATA / "beam_tiny_rc_cdem.toml", out, progress=False, echo=None).run(specimen_only=True)
    return out


def _both(tmp_path, base: str, loading: str, specimen_from) -> tuple[pd.DataFrame, pd.DataFrame]:
    """The case ``base`` with these [loading] lines, run with each way of summing the powers on one specimen."""
    text = {
        v: f'[meta]\nbase = "{DATA / base}"\n\n[loading]\n{loading}\n\n[output]\nenergy_powers = "{v}"\n'
        for v in ("plugin", "formulas")
    }
    plugin = _run(text["plugin"], tmp_path / "plugin", specimen_from)
    formulas = _run(text["formulas"], tmp_path / "formulas", specimen_from)
    return pd.read_csv(plugin / "history.csv"), pd.read_csv(formulas / "history.csv")


def _assert_same_powers(a: pd.DataFrame, b: pd.DataFrame, gravity: bool):
    assert len(a) == len(b) > 10
    # the trajectory is the same: every measured column agrees to the bit
    same = [c for c in a.columns if c not in POWERS and c != "wall_time_s"]
    for c in same:
        assert np.array_equal(a[c].to_numpy(), b[c].to_numpy(), equal_nan=True), c
    for c in POWERS:
        x, y = a[c].to_numpy(), b[c].to_numpy()
        scale = np.maximum(np.abs(y), 1e-300)
        assert np.all(np.abs(x - y) <= 1e-9 * scale), (
            f"{c}: worst relative difference {np.max(np.abs(x - y) / scale):.3g}"
        )
    # the comparison has something to compare: walls deliver work, the damping dissipates it
    assert (a["power_in_W"] > 0).sum() > len(a) // 2
    assert (a["power_local_damping_W"] > 0).sum() > len(a) // 2
    assert ((a["power_gravity_W"] != 0).sum() > len(a) // 2) == gravity


def test_plugin_powers_equal_the_deck_formulas_on_the_tiny_cylinder(tmp_path, tiny_run):
    a, b = _both(tmp_path, "ucs_tiny.toml", "max_strain = 0.0003", tiny_run.out)
    _assert_same_powers(a, b, gravity=False)


@pytest.mark.parametrize("hold", [0, 300])
def test_plugin_powers_equal_the_deck_formulas_on_the_tiny_reinforced_beam(tmp_path, hold, rc_specimen):
    # gravity on; without a hold the local damping damps the force without gravity (the damped force is
    # f - m g), after a hold on the supports it damps gravity too
    a, b = _both(
        tmp_path,
        "beam_tiny_rc_cdem.toml",
        f"max_displacement = 0.00001\ngravity = true\nhold_steps = {hold}",
        rc_specimen,
    )
    _assert_same_powers(a, b, gravity=True)


@pytest.mark.parametrize("powers", ["plugin", "formulas"])
def test_energy_powers_render_one_way_or_the_other(powers):
    from cdem.labtests import load_case
    from generator.render import render

    case = load_case(DATA / "ucs_tiny.toml")
    ctx = {
        "energy": {
            "every": 10,
            "samples": 20,
            "powers": powers,
            "walls": ["top", "bottom"],
            "gamma": "0.7",
            "gravity": None,
            "gravity_after_damping": None,
            "boundary": "0",
        },
        "thermo_every": 200,
    }
    text = render("lammps", "_energy.lmp.j2", ctx)
    assert case.output.energy_powers == "plugin"
    assert ("cdem/power 0.7 0 0 top bottom" in text) == (powers == "plugin")
    assert ("variable        cdem_p_damp atom" in text) == (powers == "formulas")
