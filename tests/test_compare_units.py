"""`cdem compare` on a made-up run folder: the gap runs over the experiment's whole range."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from cdem.labtests import lab_test, load_case
from cdem.postproc.compare import compare_with_experiment

DATA = Path(__file__).parent / "data"


def folder_with_curve(tmp_path: Path, strain: np.ndarray, stress: np.ndarray) -> Path:
    run = tmp_path / "run"
    run.mkdir()
    shutil.copyfile(DATA / "ucs_tiny.toml", run / "case.toml")
    rows = "\n".join(f"{i * 100},{e:.10g},{s:.10g}" for i, (e, s) in enumerate(zip(strain, stress)))
    (run / "history.csv").write_text("step,platen_strain,stress_Pa\n" + rows + "\n")
    return run


def test_a_run_that_stopped_early_is_not_called_close(tmp_path):
    """The made-up case of a run peaking at 3.9 MPa at strain 3.2e-4 against a curve peaking at 30 MPa
    at 2e-3: on the common range alone the two curves look alike; over the whole range they do not."""
    e_run = np.linspace(0.0, 3.2e-4, 20)
    s_run = 3.9e6 * e_run / 3.2e-4
    run = folder_with_curve(tmp_path, e_run, s_run)
    lab = tmp_path / "lab.csv"
    e_lab = np.linspace(0.0, 3.5e-3, 36)
    x = e_lab / 2e-3
    s_lab = np.where(x <= 1, 30.0 * (2 * x - x * x), 30.0 * (1 - 0.4 * (x - 1)))
    lab.write_text("strain,stress_MPa\n" + "\n".join(f"{e:.6g},{s:.6g}" for e, s in zip(e_lab, s_lab)) + "\n")
    curve = lab_test(load_case(DATA / "ucs_tiny.toml")).curve
    res = compare_with_experiment(run, lab, curve, tmp_path / "out")
    assert res["peak_ratio"] == pytest.approx(0.13, abs=0.005)
    assert res["run_covers_fraction_of_range"] == pytest.approx(3.2e-4 / 3.5e-3, abs=0.01)
    # the experiment's rms over its range is about 0.7 of its peak; a run at ~zero over 91 % of it keeps that gap
    assert res["rms_gap_relative_to_experiment_peak"] > 0.6
    assert (tmp_path / "out" / "compare_lab.png").exists() and not (run / "compare_lab.png").exists()
