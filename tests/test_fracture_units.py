"""Fracture quantities and the design-code references on synthetic curves, without an engine: the work of
fracture, the crack opening and softening curve of direct tension, EN 1992-1-1 and Model Code 2010 values
at C30 (fcm 30 MPa, Ecm 30 GPa), and the size effect law."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cdem.postproc.design_codes import (
    characteristic_length,
    ec2_curve,
    ec2_flexural_ratio,
    ec2_peak_strain,
    ec2_strain_at,
    mc2010_flexural_ratio,
    mc2010_fracture_energy,
    mc2010_softening,
    size_effect_fit,
)
from cdem.postproc.fracture import crack_opening, elastic_compliance, softening_curve, work_of_fracture


def test_ec2_curve_at_c30_has_its_peak_at_eps_c1_and_the_tabulated_strains():
    fcm, ecm = 30e6, 30e9
    eps_c1 = ec2_peak_strain(fcm)
    assert eps_c1 == pytest.approx(0.7 * 30**0.31 * 1e-3) and eps_c1 == pytest.approx(2.01e-3, abs=0.01e-3)
    eps = np.linspace(0.0, 3.4e-3, 3401)
    sigma = ec2_curve(eps, fcm, ecm)
    assert eps[np.argmax(sigma)] == pytest.approx(eps_c1, abs=2e-6) and sigma.max() == pytest.approx(fcm, rel=1e-6)
    # the initial slope is 1.05 Ecm (k = 1.05 Ecm eps_c1 / fcm), the secant at the peak fcm / eps_c1 = 0.49 Ecm
    assert sigma[1] / eps[1] == pytest.approx(1.05 * ecm, rel=2e-3)
    assert fcm / eps_c1 / ecm == pytest.approx(0.497, abs=0.005)
    for fraction, strain in ((0.4, 0.43e-3), (0.8, 1.08e-3), (0.9, 1.35e-3)):
        e = ec2_strain_at(fraction, fcm, ecm)
        assert e == pytest.approx(strain, abs=0.01e-3)
        assert ec2_curve(np.array([e]), fcm, ecm)[0] == pytest.approx(fraction * fcm, rel=1e-9)
    assert ec2_strain_at(1.0, fcm, ecm) == pytest.approx(eps_c1, rel=1e-6)
    assert ec2_curve(np.array([3.6e-3]), fcm, ecm)[0] == 0.0  # past eps_cu1


def test_flexural_ratios_fall_with_depth_as_the_codes_print_them():
    assert [round(ec2_flexural_ratio(h), 3) for h in (0.075, 0.1, 0.15)] == [1.525, 1.5, 1.45]
    assert [round(mc2010_flexural_ratio(h), 2) for h in (0.075, 0.1, 0.15)] == [1.81, 1.66, 1.5]
    assert ec2_flexural_ratio(0.8) == 1.0  # never below the axial strength


def test_mc2010_fracture_energy_and_bilinear_law_at_c30():
    gf = mc2010_fracture_energy(30e6)
    assert gf == pytest.approx(134.6, abs=0.1)
    ft = 3e6
    w1 = gf / ft
    w = np.linspace(0.0, 6 * w1, 60001)
    sigma = mc2010_softening(w, ft, gf)
    assert sigma[0] == ft and mc2010_softening(np.array([w1]), ft, gf)[0] == pytest.approx(0.2 * ft)
    assert mc2010_softening(np.array([5 * w1 * 1.0001]), ft, gf)[0] == 0.0
    assert np.trapezoid(sigma, w) == pytest.approx(gf, rel=1e-4)  # the law's area is G_F
    assert characteristic_length(30e9, gf, ft) == pytest.approx(0.449, abs=0.001)


def test_size_effect_fit_recovers_the_law_it_was_drawn_from():
    depths = np.array([0.075, 0.1, 0.15, 0.3])
    sigma = 0.377e6 / np.sqrt(1.0 + depths / 0.482)
    fit = size_effect_fit(depths, sigma)
    assert fit["B_ft_Pa"] == pytest.approx(0.377e6, rel=1e-9) and fit["D0_m"] == pytest.approx(0.482, rel=1e-9)
    assert fit["max_error"] < 1e-12
    flat = size_effect_fit(depths, np.full(4, 0.3e6))  # no size effect: D0 without bound
    assert math.isinf(flat["D0_m"]) and flat["B_ft_Pa"] == pytest.approx(0.3e6)
    with pytest.raises(ValueError, match="two sizes"):
        size_effect_fit(np.array([0.1, 0.1]), np.array([1e6, 1e6]))


def test_work_of_fracture_is_the_area_under_the_curve_with_the_self_weight_term():
    """A triangle up to 3 kN at 0.1 mm and down to zero at 0.5 mm: W0 = 0.75 J; with 100 N between the
    supports, m g delta0 = 0.05 J; ligament 0.1 x 0.1 m^2."""
    d = np.array([0.0, 0.1e-3, 0.5e-3]) + 2e-6  # the curve's own start is its zero
    p = np.array([0.0, 3e3, 0.0])
    gf = work_of_fracture(d, p, 0.01, weight_between_supports=100.0)
    assert gf["work_of_load_J"] == pytest.approx(0.75, rel=1e-9)
    assert gf["self_weight_work_J"] == pytest.approx(0.05, rel=1e-9)
    assert gf["fracture_energy_J_per_m2"] == pytest.approx(80.0, rel=1e-9)
    assert gf["end_load_fraction"] == pytest.approx(0.0, abs=1e-12)
    with pytest.raises(ValueError, match="ligament"):
        work_of_fracture(d, p, 0.0)


def test_crack_opening_and_softening_curve_of_a_bilinear_tension_test():
    """A free length of 50 mm of E 30 GPa and 1e-2 m^2: elastic to 3 MPa, then the Model Code 2010 law with
    G_F 135 N/m; the compliance read at 0.4 ft is the length's own, the crack opening is the elongation less
    its elastic part, and the area under the stress-opening curve is G_F."""
    e, length, ft, gf = 30e9, 0.05, 3e6, 135.0
    rising = np.linspace(0.0, ft, 50)
    w = np.linspace(0.0, 5 * gf / ft, 2000)
    falling = mc2010_softening(w, ft, gf)
    stress = np.concatenate([rising, falling[1:]])
    elongation = np.concatenate([rising * length / e, falling[1:] * length / e + w[1:]])
    compliance = elastic_compliance(elongation, stress)
    assert compliance == pytest.approx(length / e, rel=1e-9)
    assert crack_opening(elongation, stress, compliance)[:50] == pytest.approx(np.zeros(50), abs=1e-15)
    curve = softening_curve(elongation, stress, compliance)
    assert curve["opening_m"][-1] == pytest.approx(5 * gf / ft, rel=1e-9)
    assert curve["fracture_energy_J_per_m2"] == pytest.approx(gf, rel=1e-3)
    assert curve["end_stress_fraction"] == pytest.approx(0.0, abs=1e-9)


def test_a_compliance_needs_a_rising_branch_below_its_fraction():
    """A curve that starts above 0.4 of its peak has nothing to read the elastic part from: refused, not guessed."""
    with pytest.raises(ValueError, match="rising branch"):
        elastic_compliance(np.array([1e-6, 2e-6, 3e-6]), np.array([2e6, 3e6, 1e6]))
