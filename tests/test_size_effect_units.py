"""The cohesive hinge against the design code it stands beside, and the size effect analysis of notched beams on
synthetic summaries, without an engine."""

from __future__ import annotations

import json

import numpy as np
import pytest
from figure_checks import captured_figures, figure_problems

from cdem.errors import CdemError
from cdem.postproc.cohesive_hinge import flexural_ratio, three_point_peak_load
from cdem.postproc.design_codes import mc2010_flexural_ratio
from cdem.postproc.size_effect import read_member, size_effect, write_size_effect

E, FT, GF = 30e9, 3e6, 134.6  # C30: Ecm, fctm, fib Model Code 2010's G_F


def test_hinge_flexural_strength_follows_model_code_2010_and_falls_with_depth():
    """MC2010 eq. (5.1-8) was fitted to cohesive crack analyses: the hinge with the code's own G_F and law should
    land within 5 % of it over the code's beam depths."""
    ratios = [flexural_ratio(h, E, FT, GF) for h in (0.075, 0.1, 0.15, 0.3)]
    for h, r in zip((0.075, 0.1, 0.15, 0.3), ratios):
        assert r == pytest.approx(mc2010_flexural_ratio(h), rel=0.05), h
    assert all(a > b for a, b in zip(ratios, ratios[1:]))


def test_hinge_limits_brittle_and_elastic():
    """Without fracture energy the beam fails at its first crack (MOR = ft); a very ductile law carries more than
    1.5 ft (a rigid-plastic tension zone above an elastic compression zone reaches 3 ft)."""
    assert flexural_ratio(0.15, E, FT, 1e-3) == pytest.approx(1.0, abs=0.02)
    assert 1.5 < flexural_ratio(0.15, E, FT, 1e5) < 3.0


def test_hinge_notched_beam_is_weaker_than_the_unnotched_and_three_point_load_is_4m_over_s():
    full = three_point_peak_load(0.1, 0.1, 0.2667, 0.0, E, FT, GF)
    notched = three_point_peak_load(0.1, 0.1, 0.2667, 0.05, E, FT, GF)
    assert notched < 0.5 * full
    assert full == pytest.approx(flexural_ratio(0.1, E, FT, GF) * FT * 0.1 * 0.1**2 / 6 * 4 / 0.2667, rel=1e-9)
    with pytest.raises(ValueError, match="notch depth"):
        three_point_peak_load(0.1, 0.1, 0.2667, 0.1, E, FT, GF)


def _member(depth: float, sigma_n: float, notch_ratio: float = 0.5, name: str | None = None) -> dict:
    return {
        "case": name or f"n{depth * 1e3:.0f}",
        "test": "notched_three_point_bending",
        "depth_m": depth,
        "width_m": 0.05,
        "span_m": 8 / 3 * depth,
        "notch_depth_m": notch_ratio * depth,
        "peak_force_N": sigma_n * 0.05 * depth,
        "ligament_particles": 4.2 * depth / 0.075,
        "quasi_static_ok": True,
        "reference_concrete": {"E_Pa": E, "ft_Pa": FT, "fcm_Pa": 30e6},
    }


def _write(tmp_path, members) -> list:
    paths = []
    for m in members:
        p = tmp_path / f"{m['case']}.json"
        p.write_text(json.dumps(m))
        paths.append(p)
    return paths


def test_size_effect_recovers_the_law_and_sets_d0_beside_l_ch(tmp_path):
    depths = (0.075, 0.1, 0.15)
    members = [_member(d, 0.5e6 / np.sqrt(1 + d / 0.3)) for d in depths]
    with captured_figures() as seen:
        res = write_size_effect(_write(tmp_path, members), tmp_path / "out")
    assert res["fit"]["D0_m"] == pytest.approx(0.3, rel=1e-6) and res["fit"]["B_ft_Pa"] == pytest.approx(0.5e6)
    assert res["l_ch_m"] == pytest.approx(E * GF / FT**2, rel=1e-3)
    assert res["D0_over_l_ch"] == pytest.approx(0.3 / res["l_ch_m"], rel=1e-6)
    hinge = [m["hinge_nominal_strength_Pa"] for m in res["members"]]
    assert all(a > b for a, b in zip(hinge, hinge[1:]))  # the cohesive reference falls with size too
    md = (tmp_path / "out" / "size_effect.md").read_text()
    assert "| D0 (mm) | 300 |" in md and "1 : 2.0" in md
    assert json.loads((tmp_path / "out" / "size_effect.json").read_text())["fit"]["D0_m"] == pytest.approx(0.3)
    ((path, fig),) = seen
    assert path.name == "size_effect.png" and not figure_problems(path, fig, "Notched three-point beams")


def test_size_effect_refuses_dissimilar_or_too_few_members(tmp_path):
    def members(*summaries):
        return [read_member(p) for p in _write(tmp_path, summaries)]

    good = [_member(d, 0.4e6) for d in (0.075, 0.1)]
    with pytest.raises(CdemError, match="three sizes"):
        size_effect(members(*good))
    with pytest.raises(CdemError, match="a0 / D"):
        size_effect(members(*good, _member(0.15, 0.4e6, notch_ratio=0.3)))
    with pytest.raises(CdemError, match="share a depth"):
        size_effect(members(*good, _member(0.1, 0.4e6, name="again")))


def test_size_effect_names_the_file_it_refuses(tmp_path):
    plain = _member(0.1, 0.4e6)
    plain["test"] = "three_point_bending"
    (p,) = _write(tmp_path, [plain])
    with pytest.raises(CdemError, match=f"{p.name}.*notched three-point beams"):
        write_size_effect([p, p, p], tmp_path / "out")
    unfinished = _member(0.15, 0.4e6, name="unfinished")
    del unfinished["peak_force_N"]
    (q,) = _write(tmp_path, [unfinished])
    with pytest.raises(CdemError, match="lacks peak_force_N"):
        write_size_effect([q], tmp_path / "out")
