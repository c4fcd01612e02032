"""LIGGGHTS stage planning without the engine: templates follow the sieve curve, seeds, deck text."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from cdem.generator.grading import (
    grading_error,
    particle_counts,
    passing_fractions,
    size_bins,
)
from cdem.generator.liggghts_packing import (
    _is_prime,
    grading_templates,
    plan_liggghts_packing,
    primes,
    template_radii,
)
from cdem.labtests import load_case
from cdem.running.liggghts_worker import deck_commands

DATA = Path(__file__).parent / "data"
ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def small():
    return load_case(ROOT / "cases" / "ucs_small_liggghts.toml")


def test_templates_keep_the_count_and_the_sieve_curve(small):
    g = small.grading
    volume = np.pi * (small.specimen.diameter / 2) ** 2 * small.specimen.height * (1 - g.porosity)
    templates = grading_templates(small, volume)
    radii = template_radii(templates)
    bins = size_bins(g.sieve_sizes, g.passing, g.d_min)
    assert len(radii) == sum(particle_counts(bins, volume))  # the count of eq. 3.1, as the LAMMPS packing
    assert grading_error(radii, g.sieve_sizes, g.passing) < 0.01  # discrete radii, exact shares per bin
    assert np.sum(4 / 3 * np.pi * radii**3) == pytest.approx(volume, rel=0.01)
    assert [t.radius for t in templates] == sorted((t.radius for t in templates), reverse=True)
    for t in templates:  # every template lies inside the sieve bin it stands for
        b = bins[t.bin_index]
        assert b.d_lo / 2 - 1e-15 <= t.radius <= b.d_hi / 2 + 1e-15


def test_more_templates_per_bin_follow_the_curve_more_closely(small):
    g = small.grading
    volume = 1e-3
    errs = []
    for per_bin in (1, 4):
        case = small.with_changes({"packing.liggghts.templates_per_bin": per_bin})
        radii = template_radii(grading_templates(case, volume))
        fine = np.linspace(g.d_min, g.sieve_sizes[-1], 40)  # between the sieves too
        target = np.interp(fine, [g.d_min, *g.sieve_sizes], [0.0, *g.passing])
        errs.append(np.max(np.abs(passing_fractions(radii, list(fine)) - target)))
    assert errs[1] < errs[0]


def test_seeds_are_distinct_primes_above_ten_thousand_and_repeat_with_the_seed():
    a, b = primes(10001, 30), primes(10001, 30)
    assert a == b and len(set(a)) == 30
    assert all(q > 10_000 and _is_prime(q) for q in a)
    assert primes(10002, 5) != a[:5]
    assert [q for q in range(2, 40) if _is_prime(q)] == [2, 3, 5, 7, 11, 13, 17, 19, 23, 29, 31, 37]


def test_deck_is_deterministic_and_complete(small):
    d1 = plan_liggghts_packing(small, "c.toml", "h").deck
    d2 = plan_liggghts_packing(small, "c.toml", "h").deck
    assert d1 == d2 and "{{" not in d1 and "{%" not in d1
    plan = plan_liggghts_packing(small, "c.toml", "h")
    commands = [c for _, c in deck_commands(plan.deck)]
    assert sum(c.startswith("fix ins") for c in commands) == len(plan.templates)
    assert any(
        c.startswith("fix top all mesh/surface/stress/servo") and f"target_val -{plan.target_force:.10g}" in c
        for c in commands
    )
    assert plan.target_force == pytest.approx(0.5 * 0.01 * 30e6 * np.pi * 0.0375**2)
    # the last insertion counts every particle
    assert f"particles_in_region {plan.n_particles}" in [c for c in commands if c.startswith("fix ins")][-1]


def test_servo_stress_from_the_case(small):
    plan = plan_liggghts_packing(small.with_changes({"packing.liggghts.servo_stress": 2e5}), "c.toml", "h")
    assert plan.servo_stress == 2e5 and plan.target_force == pytest.approx(2e5 * plan.area)


def test_deck_commands_skip_comments_and_join_continuations():
    text = "# header\nunits si\n\nfix a all &\n   gravity 9.81 vector 0 0 -1  # down\nrun 10\n"
    assert deck_commands(text) == [(2, "units si"), (4, "fix a all gravity 9.81 vector 0 0 -1"), (6, "run 10")]


def test_grow_deck_inserts_small_and_grows_to_the_template_radii(small):
    """compaction = "grow": the templates go in at scale x their radii into the closed mould, and the
    growth runs multiply every diameter back to full size (to round-off) before the servo starts."""
    lg = small.packing.liggghts
    assert lg.compaction == "grow"
    plan = plan_liggghts_packing(small, "c.toml", "h")
    commands = [c for _, c in deck_commands(plan.deck)]
    scale = (lg.insertion_fraction / lg.growth_fraction) ** (1 / 3)
    inserted = [float(c.split("radius constant ")[1]) for c in commands if c.startswith("fix pts")]
    assert inserted == pytest.approx([scale * t.radius for t in plan.templates], rel=1e-15)
    factor = float(next(c for c in commands if c.startswith("variable grown atom")).split("*")[-1])
    growth = sum(c == "set group all diameter v_grown" for c in commands)
    assert growth == small.packing.growth_increments
    assert scale * factor**growth == pytest.approx(1.0, rel=1e-12)
    assert not any("gravity" in c for c in commands)
    # the mould closes at the height where the full-size particles fill growth_fraction of it
    solid = np.sum(4 / 3 * np.pi * template_radii(plan.templates) ** 3)
    top = next(c for c in commands if c.startswith("fix top all mesh/surface/stress/servo"))
    z_centre = float(top.split(" com ")[1].split()[2])
    assert z_centre - plan.plate_thickness / 2 - plan.z_bottom == pytest.approx(
        solid / (lg.growth_fraction * plan.area)
    )
    # the chunks of the hold end on multiples of check_every: insertion, growth and relaxation steps add up
    steps = [int(c.split()[1]) for c in commands if c.startswith("run ")]
    assert sum(steps) % lg.check_every == 0
    # the growth runs use the step of the reduced radii, the rest the full-size step
    timesteps = [float(c.split()[1]) for c in commands if c.startswith("timestep")]
    assert timesteps[-1] == pytest.approx(plan.timestep) and min(timesteps) == pytest.approx(scale * plan.timestep)


def test_pour_deck_settles_under_gravity(small):
    plan = plan_liggghts_packing(small.with_changes({"packing.liggghts.compaction": "pour"}), "c.toml", "h")
    commands = [c for _, c in deck_commands(plan.deck)]
    assert any(c.startswith("fix settle all gravity 9.81") for c in commands)
    assert not any(c.startswith("set group all diameter") for c in commands)
    inserted = [float(c.split("radius constant ")[1]) for c in commands if c.startswith("fix pts")]
    assert inserted == pytest.approx([t.radius for t in plan.templates], rel=1e-9)
    steps = [int(c.split()[1]) for c in commands if c.startswith("run ")]
    assert sum(steps) % small.packing.liggghts.check_every == 0
