"""Warnings of a valid case that a concrete researcher would want before running it (never errors)."""

from __future__ import annotations

from pathlib import Path

import pytest

from cdem.generator.case_file import with_changes
from cdem.generator.case_warnings import (
    INERTIAL_LIMIT,
    concrete_warnings,
    inertial_number,
)
from cdem.labtests import load_case
from cdem.runner import case_warnings

DATA = Path(__file__).parent / "data"


@pytest.fixture(scope="module")
def tiny():
    return load_case(DATA / "ucs_tiny.toml")


def test_the_tiny_cylinder_has_no_concrete_warning(tiny):
    # 40 mm diameter is 5 x its 8 mm aggregate; 0.01 m/s over 80 mm is quasi-static; every bin has width
    assert concrete_warnings(tiny) == []
    assert inertial_number(tiny) < 0.1 * INERTIAL_LIMIT  # 1.4e-5


def test_a_30_mm_cylinder_of_28_mm_aggregate_at_5_m_per_s_warns_of_size_and_rate(tiny):
    case = with_changes(tiny, {"specimen.diameter": 0.03, "specimen.height": 0.06, "grading.sieve_sizes": [0.02, 0.025, 0.028],
                               "grading.d_min": 0.018, "grading.max_particles": 10_000_000, "loading.platen_velocity": 5.0,
                               "loading.max_strain": 0.5})
    warnings = concrete_warnings(case)
    assert any(w.startswith("specimen.diameter: 30 mm is 1.1 x the largest aggregate") for w in warnings), warnings
    assert any(w.startswith("loading.platen_velocity: 5 m/s gives an inertial number") for w in warnings), warnings
    # I = (5 m/s over half the 60 mm height) x d50 x sqrt(density / fc); d50 = 23.75 mm, halfway (by passing)
    # between 20 mm (20 %) and 25 mm (60 %)
    assert inertial_number(case) == pytest.approx(5.0 / 0.03 * 0.02375 * (tiny.material.density / 30e6) ** 0.5, rel=1e-6)


def test_zero_width_and_empty_bins_are_named_by_their_entry(tiny):
    flat = with_changes(tiny, {"grading.d_min": 0.005})  # the first sieve's 20 % land on d_min
    assert [w.split(":")[0] for w in concrete_warnings(flat)] == ["grading.passing[0]"]
    assert "has no width" in concrete_warnings(flat)[0]
    empty = with_changes(tiny, {"grading.passing": [0.2, 0.2, 1.0]})
    assert [w.split(":")[0] for w in concrete_warnings(empty)] == ["grading.passing[1]"]
    assert "holds nothing" in concrete_warnings(empty)[0]


def test_a_travel_shorter_than_the_peak_strain_warns(tiny):
    short = with_changes(tiny, {"loading.max_strain": 0.001})  # fc / E = 1e-3: the peak lies near 2e-3
    assert any(w.startswith("loading.max_strain: 0.001 is less than twice") for w in case_warnings(DATA / "ucs_tiny.toml", short))
    assert not any(w.startswith("loading.max_strain") for w in case_warnings(DATA / "ucs_tiny.toml", tiny))
