"""Warnings of a valid case that a concrete researcher would want before running it (never errors)."""

from __future__ import annotations

from pathlib import Path

import pytest

from cdem.generator.case_warnings import (
    INERTIAL_LIMIT,
    concrete_warnings,
    inertial_number,
)
from cdem.labtests import load_case
from cdem.runner import pre_run_warnings

DATA = Path(__file__).parent / "data"


@pytest.fixture(scope="module")
def tiny():
    return load_case(DATA / "ucs_tiny.toml")


def test_the_tiny_cylinder_has_no_concrete_warning(tiny):
    # 40 mm diameter is 5 x its 8 mm aggregate; 0.01 m/s over 80 mm is quasi-static; every bin has width
    assert concrete_warnings(tiny) == []
    assert inertial_number(tiny) < 0.1 * INERTIAL_LIMIT  # 1.4e-5


def test_a_30_mm_cylinder_of_28_mm_aggregate_at_5_m_per_s_warns_of_size_and_rate(tiny):
    case = tiny.with_changes(
        {
            "specimen.diameter": 0.03,
            "specimen.height": 0.06,
            "grading.sieve_sizes": [0.02, 0.025, 0.028],
            "grading.d_min": 0.018,
            "grading.max_particles": 10_000_000,
            "loading.platen_velocity": 5.0,
            "loading.max_strain": 0.5,
        },
    )
    warnings = concrete_warnings(case)
    assert any(
        w.startswith("specimen.diameter: 30 mm is 1.1 x the largest particle this specimen packs (28 mm")
        for w in warnings
    ), warnings
    assert any(w.startswith("loading.platen_velocity: 5 m/s gives an inertial number") for w in warnings), warnings
    # I = (5 m/s over half the 60 mm height) x d50 x sqrt(density / fc); d50 = 23.75 mm, halfway (by passing)
    # between 20 mm (20 %) and 25 mm (60 %)
    assert inertial_number(case) == pytest.approx(
        5.0 / 0.03 * 0.02375 * (tiny.material.density / 30e6) ** 0.5, rel=1e-6
    )


def test_zero_width_and_empty_bins_are_named_by_their_entry(tiny):
    flat = tiny.with_changes({"grading.d_min": 0.005})  # the first sieve's 20 % land on d_min
    assert [w.split(":")[0] for w in concrete_warnings(flat)] == ["grading.passing[0]"]
    assert "has no width" in concrete_warnings(flat)[0]
    empty = tiny.with_changes({"grading.passing": [0.2, 0.2, 1.0]})
    assert [w.split(":")[0] for w in concrete_warnings(empty)] == ["grading.passing[1]"]
    assert "holds nothing" in concrete_warnings(empty)[0]


def test_a_travel_shorter_than_the_peak_strain_warns(tiny):
    short = tiny.with_changes({"loading.max_strain": 0.001})  # fc / E = 1e-3: the peak lies near 2e-3
    assert any(
        w.startswith("loading.max_strain: 0.001 is less than twice")
        for w in pre_run_warnings(DATA / "ucs_tiny.toml", short)
    )
    assert not any(w.startswith("loading.max_strain") for w in pre_run_warnings(DATA / "ucs_tiny.toml", tiny))


def test_the_size_warning_counts_the_particles_a_specimen_packs_not_the_top_sieve():
    """The thesis grading puts 0.9 % of its volume in 20-28 mm: a 70 mm cylinder packs none of them (eq. 3.1
    rounds the bin to no particle), so its largest particle is under 20 mm and 70 mm is enough."""
    from cdem.generator.case_warnings import largest_packed_size

    small = load_case(DATA.parent.parent / "cases" / "ucs_small_calibrated.toml")
    assert largest_packed_size(small) <= 0.020
    assert not any(w.startswith("specimen.") for w in concrete_warnings(small))


def test_a_point_bin_marked_as_meant_is_not_warned_about(tiny):
    flat = tiny.with_changes({"grading.d_min": 0.005})
    assert concrete_warnings(flat.with_changes({"grading.point_bin": True})) == []
    from cdem.generator.case import case_hash

    assert case_hash(flat.with_changes({"grading.point_bin": True})) == case_hash(flat)  # a marker, no physics


def test_a_strength_in_mpa_written_as_pa_and_a_bond_far_from_its_target_are_warned_about(tiny):
    slip = tiny.with_changes({"bonds.tensile_strength": 5.4})
    found = concrete_warnings(slip)
    assert any(
        "bonds.tensile_strength = 5.4 Pa is below 1 kPa: if it was MPa given as Pa, write 5.4e+06" in w for w in found
    ), found
    assert any("x material.tensile_strength" in w and "case files are SI" in w for w in found), found
    never = tiny.with_changes({"bonds.cohesion": 1.5e12})
    assert any("no bond can fail in shear" in w for w in concrete_warnings(never))


def test_a_range_error_names_the_unit_and_the_likely_slip(tmp_path):
    from cdem.errors import CaseError

    case = tmp_path / "mm.toml"
    case.write_text(
        f'[meta]\nbase = "{DATA / "ucs_tiny.toml"}"\nname = "mm"\n[specimen]\ndiameter = 40\n'
        "[loading]\nplaten_velocity = 50\n"
    )
    with pytest.raises(CaseError) as err:
        load_case(case)
    text = str(err.value)
    assert "specimen.diameter: expected <= 5.0, got 40.0 (m; case files are SI" in text
    assert "if it was mm given as m, write 0.04" in text
    assert "loading.platen_velocity: expected <= 10.0, got 50.0 (m/s; case files are SI" in text
    assert "if it was mm/s given as m/s, write 0.05" in text


def test_a_packed_specimen_off_its_grading_porosity_or_coordination_is_warned_about():
    from cdem.generator.case_warnings import specimen_warnings

    good = {
        "grading_max_error": 0.0034,
        "porosity": 0.339,
        "porosity_target": 0.3,
        "fraction_under_coordinated": 0.03,
        "min_partners_rule": 4,
    }
    assert specimen_warnings(good) == []
    bad = {**good, "grading_max_error": 0.11, "porosity": 0.395, "fraction_under_coordinated": 0.30}
    found = specimen_warnings(bad)
    assert len(found) == 3
    assert (
        "11.0% of passing" in found[0]
        and "0.395 against the target 0.3" in found[1]
        and "30% of the particles" in found[2]
    )
