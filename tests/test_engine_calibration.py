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


GRID = ["bonds.tensile_strength=3e6,6e6", "bonds.cohesion=8e6,16e6"]


def _sweep_of_four(tiny_run, out, scheduler):
    from cdem.sweep import sweep

    first = out / "ucs_tiny_000"
    first.mkdir(parents=True)
    shutil.copytree(tiny_run.out / "specimen", first / "specimen")  # the session's packing, as a rerun would find it
    rows = sweep(str(DATA / "ucs_tiny.toml"), GRID, str(out), jobs=2, progress=False, scheduler=scheduler)
    assert len(rows) == 4 and all(r["status"] == "complete" for r in rows), rows
    return pd.read_csv(out / "sweep.csv")


@pytest.fixture(scope="module")
def local_sweep(tiny_run, tmp_path_factory):
    out = tmp_path_factory.mktemp("sweep_local")
    return out, _sweep_of_four(tiny_run, out, "local")


def test_sweep_of_four_tiny_runs_runs_in_parallel_and_tabulates(local_sweep):
    out, table = local_sweep
    assert len(table) == 4 and set(table["bonds.tensile_strength"]) == {3e6, 6e6}
    # physics: the strongest bonds carry the highest peak, the weakest the lowest
    by = table.set_index(["bonds.tensile_strength", "bonds.cohesion"])["peak_stress_Pa"]
    assert by[(6e6, 16e6)] > by[(3e6, 8e6)]
    assert by[(6e6, 16e6)] == by.max() and by[(3e6, 8e6)] == by.min()
    # one specimen for all four
    ref = (out / "ucs_tiny_000" / "specimen" / "specimen.data").read_text()
    for name in table["name"]:
        assert (out / name / "specimen" / "specimen.data").read_text() == ref
    # two at a time: some runs overlap in time
    spans = sorted(_interval(out / name) for name in table["name"])
    assert any(b[0] < a[1] for a, b in zip(spans, spans[1:])), spans


def test_a_local_dask_cluster_of_two_workers_gives_the_local_results(local_sweep, tiny_run, tmp_path):
    """Each run is one process on one rank wherever it starts: the same curve to the last digit."""
    out = tmp_path / "sweep_dask"
    table = _sweep_of_four(tiny_run, out, "dask")
    _, local = local_sweep
    quantities = ["peak_stress_Pa", "secant_modulus_Pa", "poisson_ratio", "strain_at_peak", "broken_fraction_at_peak"]
    pd.testing.assert_frame_equal(
        table[["name", *GRID_KEYS, *quantities]], local[["name", *GRID_KEYS, *quantities]], check_exact=True
    )
    assert json.loads((out / "sweep.json").read_text())["scheduler"] == "dask"
    for name in table["name"]:  # the whole history, not just the headline figures
        assert (out / name / "history.csv").read_text() == (local_sweep[0] / name / "history.csv").read_text()
    # two workers: some runs overlap in time
    spans = sorted(_interval(out / name) for name in table["name"])
    assert any(b[0] < a[1] for a, b in zip(spans, spans[1:])), spans


GRID_KEYS = [g.split("=")[0] for g in GRID]


def test_a_seed_study_tabulates_and_plots_the_scatter_between_specimens(tiny_run, tmp_path):
    from cdem.sweep import sweep

    out = tmp_path / "seeds"
    (out / "ucs_tiny_000").mkdir(parents=True)
    shutil.copytree(tiny_run.out / "specimen", out / "ucs_tiny_000" / "specimen")  # seed 4242: the session's packing
    from distributed import LocalCluster

    # the runs go to a running Dask scheduler, given by its address (--scheduler tcp://HOST:PORT)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        rows = sweep(
            str(DATA / "ucs_tiny.toml"),
            [],
            str(out),
            jobs=2,
            progress=False,
            seeds=2,
            scheduler=cluster.scheduler_address,
        )
    assert json.loads((out / "sweep.json").read_text())["scheduler"].startswith("tcp://")
    assert [r["meta.seed"] for r in rows] == [4242, 4243] and all(r["status"] == "complete" for r in rows)
    summaries = [json.loads((out / r["name"] / "summary.json").read_text()) for r in rows]
    assert summaries[0]["specimen_fingerprint"] != summaries[1]["specimen_fingerprint"]  # two specimens
    assert summaries[0]["peak_stress_Pa"] == tiny_run.summary["peak_stress_Pa"]  # seed 0 is the case itself
    scatter = pd.read_csv(out / "scatter.csv").set_index("quantity")
    assert {"peak_stress_Pa", "secant_modulus_Pa", "poisson_ratio", "strain_at_peak", "n_broken_end"} <= set(
        scatter.index
    )
    peaks = [s["peak_stress_Pa"] for s in summaries]
    row = scatter.loc["peak_stress_Pa"]
    assert row["n"] == 2 and row["mean"] == pytest.approx(sum(peaks) / 2)
    assert row["std"] == pytest.approx(abs(peaks[0] - peaks[1]) / 2**0.5)  # sample std of two values
    assert row["cv"] == pytest.approx(row["std"] / row["mean"]) and row["cv"] > 0
    assert (out / "scatter.png").stat().st_size > 10_000
    assert "## Scatter over 2 seeds (4242, 4243)" in (out / "sweep.md").read_text()


def test_virtual_tests_return_their_quantities_with_sign_and_units(tiny_run, tmp_path):
    """One calibration iteration on the tiny cylinder through the CLI: compression gives E, nu, fc, tension
    ft; calibration.json has the documented keys; the cylinder is the case's own (--rve case)."""
    out = tmp_path / "cal"
    packed = out / "iter00" / "compression"
    packed.mkdir(parents=True)
    shutil.copytree(tiny_run.out / "specimen", packed / "specimen")
    res = subprocess.run(
        [
            sys.executable,
            "-m",
            "cdem.cli",
            "calibrate",
            str(DATA / "ucs_tiny.toml"),
            "--targets",
            "E=25e9,nu=0.2,fc=5e6,ft=1e6",
            "--rve",
            "case",
            "--max-iterations",
            "1",
            "--out",
            str(out),
            "--no-progress",
        ],
        capture_output=True,
        text=True,
        timeout=600,
    )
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
