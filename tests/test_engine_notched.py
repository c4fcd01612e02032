"""The tiny notched beam on the real engine (2 ranks, gravity, softening bonds): the crack grows from the
notch's tip, the crack mouth opens steadily while the load falls after its peak, and the report gives the
work of fracture with its figure."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from conftest import run_on_two_ranks

pytestmark = [pytest.mark.engine, pytest.mark.two_ranks]
DATA = Path(__file__).parent / "data"


@pytest.fixture(scope="module")
def notched(tmp_path_factory, packed_specimens):
    """The tiny notched beam, cut to 21 mm wide (3.5 x its largest grain), under CMOD control to 40 % of its
    peak after the peak, reported: the CI length (beam_tiny_notched_ci.toml)."""
    from cdem.report import make_report

    out = tmp_path_factory.mktemp("notched") / "run"
    run_on_two_ranks(
        DATA / "beam_tiny_notched_ci.toml", out, timeout=1500, specimen=packed_specimens["beam_tiny_notched_ci.toml"]
    )
    return out, make_report(out)


def test_load_softens_while_the_crack_mouth_opens(notched):
    out, s = notched
    h = pd.read_csv(out / "history.csv")
    loading = h[h["jack_disp_m"] > 0]
    ip = int(loading["load_force_N"].to_numpy().argmax())
    load, cmod = loading["load_force_N"].to_numpy(), loading["cmod_m"].to_numpy()
    assert s["stop_reason"] in ("stop_fraction", "cmod_limit")
    assert 0 < ip < len(loading) - 5
    assert load[-1] < 0.6 * load[ip]  # it softened, not snapped: many rows past the peak
    assert np.sum(load[ip:] < 0.9 * load[ip]) > 10
    # the mouth opens through the softening branch, steadily (below) and by more than half its opening at the
    # peak while the load falls to 40 % (measured: 55.6 um at the peak, +36 um by 50 %)
    assert cmod[-1] - cmod[ip] > 0.5 * cmod[ip] > 0
    # steadily: over five rows the mouth never closes by more than 1 % of its opening at the peak (when the
    # crack runs ahead the servo stops the roller and the beam unloads a little: measured -0.12 um of 55.6 um)
    smooth = np.convolve(cmod[ip:], np.ones(5) / 5, mode="valid")
    assert np.all(np.diff(smooth) > -0.01 * cmod[ip])


def test_damage_starts_at_the_notch_tip(notched):
    """The softening bonds (micro-cracks and cracks) of the end lie mostly in the ligament above the notch,
    within a few particles of mid-span."""
    out, s = notched
    cat = pd.read_csv(out / "cracks.csv")
    assert s["n_microcracks"] > 0 and len(cat) == s["n_cracks"] + s["n_microcracks"]
    near = (np.abs(cat["x"]) < 0.012) & (cat["z"] > -0.0205)  # notch 2 mm wide, tip at z = 0 (20 mm above the bottom)
    assert near.mean() > 0.6


def test_work_of_fracture_and_its_report(notched):
    out, s = notched
    for key in ("fracture_energy_J_per_m2", "work_of_load_J", "nominal_strength_Pa", "cmod_at_peak_m"):
        assert np.isfinite(s[key]) and s[key] > 0, key
    assert s["ligament_m"] == pytest.approx(0.02) and s["notch_depth_m"] == pytest.approx(0.02)
    assert s["self_weight_work_J"] > 0 and s["weight_between_supports_N"] == pytest.approx(s["weight_N"] * 0.12 / 0.16)
    assert s["end_load_fraction"] < 0.5
    report = (out / "report.md").read_text()
    assert "## Fracture (RILEM TC 50-FMC)" in report and "G_F = (W0 + m g delta0) / A_lig" in report
    assert (out / "force_displacement.png").stat().st_size > 10_000
    assert json.loads((out / "summary.json").read_text())["test"] == "notched_three_point_bending"


def test_the_crack_mouth_opens_at_the_servos_rate_and_the_roller_slows_once_it_runs(notched):
    """CMOD control: from the end of the hold on, the opening follows its target line (rate within 10 %, never
    more than 15 um behind or ahead), and after the peak the roller moves slower than before it (the crack
    opens more per unit of jack travel once it runs)."""
    out, s = notched
    c = s["cmod_control"]
    assert c["target_m_s"] == pytest.approx(0.015)
    assert abs(c["achieved_relative_error"]) < 0.10 and c["max_lag_m"] < 15e-6
    assert c["speed_after_peak_m_s"] < 0.8 * c["speed_before_peak_m_s"]
    h = pd.read_csv(out / "history.csv")
    assert h["roller_speed_m_s"].max() <= 0.02 * (1 + 1e-12) and h["roller_speed_m_s"].min() >= 0.0
