"""The sweep driver and the calibration's virtual tests on the real engine (tiny cylinder, 1 rank per run)."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from datetime import datetime

import pandas as pd
import pytest
from conftest import DATA

pytestmark = pytest.mark.engine


def _interval(folder):
    meta = json.loads((folder / "run.json").read_text())
    return datetime.fromisoformat(meta["started"]), datetime.fromisoformat(meta["finished"])


def test_sweep_of_four_tiny_runs_runs_in_parallel_and_tabulates(tiny_run, tmp_path):
    from cdem.sweep import sweep

    out = tmp_path / "sweep"
    first = out / "ucs_tiny_000"
    first.mkdir(parents=True)
    shutil.copytree(tiny_run.out / "specimen", first / "specimen")  # the session's packing, as a rerun would find it
    rows = sweep(str(DATA / "ucs_tiny.toml"), ["bonds.tensile_strength=3e6,6e6", "bonds.cohesion=8e6,16e6"], str(out),
                 jobs=2, progress=False)
    assert len(rows) == 4 and all(r["status"] == "complete" for r in rows), rows
    table = pd.read_csv(out / "sweep.csv")
    assert len(table) == 4 and set(table["bonds.tensile_strength"]) == {3e6, 6e6}
    # physics: the strongest bonds carry the highest peak, the weakest the lowest
    by = table.set_index(["bonds.tensile_strength", "bonds.cohesion"])["peak_stress_Pa"]
    assert by[(6e6, 16e6)] > by[(3e6, 8e6)]
    assert by[(6e6, 16e6)] == by.max() and by[(3e6, 8e6)] == by.min()
    # one specimen for all four
    ref = (first / "specimen" / "specimen.data").read_text()
    for name in table["name"]:
        assert (out / name / "specimen" / "specimen.data").read_text() == ref
    # two at a time: some runs overlap in time
    spans = sorted(_interval(out / name) for name in table["name"])
    assert any(b[0] < a[1] for a, b in zip(spans, spans[1:])), spans


def test_virtual_tests_return_their_quantities_with_sign_and_units(tiny_run, tmp_path):
    """One calibration iteration on the tiny cylinder through the CLI: compression gives E, nu, fc, tension
    ft; calibration.json has the documented keys; the cylinder is the case's own (--rve case)."""
    out = tmp_path / "cal"
    packed = out / "iter00" / "compression"
    packed.mkdir(parents=True)
    shutil.copytree(tiny_run.out / "specimen", packed / "specimen")
    res = subprocess.run([sys.executable, "-m", "cdem.cli", "calibrate", str(DATA / "ucs_tiny.toml"), "--targets",
                          "E=25e9,nu=0.2,fc=5e6,ft=1e6", "--rve", "case", "--max-iterations", "1", "--out", str(out),
                          "--no-progress"], capture_output=True, text=True, timeout=600)
    assert res.returncode == 3, res.stdout + res.stderr  # one iteration does not meet a 5 % tolerance
    rec = json.loads((out / "calibration.json").read_text())
    for key in ("targets", "achieved", "relative_errors", "iterations", "wall_time_s"):
        assert key in rec
    m = rec["iterations"][0]["measured"]
    # compression: the same peak as the session's run of this case (same specimen, rate, parameters)
    assert m["fc"] == pytest.approx(tiny_run.summary["peak_stress_Pa"], rel=0.02)
    assert 1e5 < m["fc"] < 1e8 and 1e9 < m["E"] < 1e11  # Pa
    assert -0.5 < m["nu"] < 0.5
    # tension: positive strength in Pa; the elastic modulus in tension is the compression one (same bonds,
    # before any damage), within 15 %
    assert 1e4 < m["ft"] < 1e8
    assert m["E_tension"] == pytest.approx(m["E"], rel=0.15)
    assert 0.0 < m["nu_tension"] < 0.5
    assert rec["relative_errors"]["fc"] == pytest.approx(m["fc"] / 5e6 - 1.0)
    cal = out / "ucs_tiny_calibrated.toml"
    assert cal.exists() and "calibration" in (out / "calibration.md").read_text().lower()
    from cdem.labtests import load_case

    assert load_case(cal).meta.name == "ucs_tiny_calibrated"


def test_brazilian_splitting_peaks_softens_and_reports_2P_over_pi_l_D(tiny_run, tmp_path):
    """The splitting test on a disc of the tiny cylinder's concrete: a peak then softening, the strength
    2P/(pi l D) of the peak force, both platens carrying the load, and a splitting strength below the
    compressive strength of the same concrete."""
    import math

    from cdem.runner import Runner

    res = Runner(DATA / "bz_tiny.toml", tmp_path / "bz", progress=False, echo=None).run()
    s = res.summary
    assert s["test"] == "brazilian_splitting" and s["softened"] and s["stop_reason"] == "stop_fraction"
    assert s["splitting_strength_Pa"] == pytest.approx(2.0 * s["peak_force_N"] / (math.pi * 0.03 * 0.06), rel=1e-9)
    assert 1e4 < s["splitting_strength_Pa"] < tiny_run.summary["peak_stress_Pa"]
    assert s["platen_force_imbalance_median_prepeak"] < 0.1
    h = pd.read_csv(tmp_path / "bz" / "history.csv")
    assert (h["platen_strain"].diff().dropna() > 0).all()  # the platens close
    assert h["broken_bonds"].iloc[-1] > h["broken_bonds"].iloc[int(h["stress_Pa"].idxmax())] > 0  # cracking goes on
