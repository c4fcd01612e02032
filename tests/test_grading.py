"""Sieve curve sampling, eq. 3.1 counts and non-overlapping placement (no engine)."""

from __future__ import annotations

import numpy as np
import pytest

from cdem.generator.assembly import coordination, k_core, neighbour_pairs
from cdem.generator.grading import (
    grading_error,
    particle_counts,
    passing_fractions,
    sample_radii,
    size_bins,
)
from cdem.generator.placement import place_in_cylinder

THESIS_SIEVE = [0.00236, 0.005, 0.010, 0.014, 0.020, 0.028]
THESIS_PASSING = [0.01, 0.152, 0.902, 0.989, 0.991, 1.0]


def test_bins_follow_passing_differences():
    bins = size_bins(THESIS_SIEVE, THESIS_PASSING, 0.00236)
    assert [round(b.fraction, 6) for b in bins] == [0.01, 0.142, 0.75, 0.087, 0.002, 0.009]
    assert bins[0].d_lo == bins[0].d_hi == 0.00236  # the thesis' first bin has a single size
    assert sum(b.fraction for b in bins) == pytest.approx(1.0)


def test_counts_reproduce_solid_volume():
    bins = size_bins(THESIS_SIEVE, THESIS_PASSING, 0.00236)
    vs = np.pi * 0.075**2 * 0.3 * 0.7
    counts = particle_counts(bins, vs)
    volume = sum(n * 4.0 / 3.0 * np.pi * b.mean_cubed_radius for n, b in zip(counts, bins))
    assert volume == pytest.approx(vs, rel=0.01)
    assert 30_000 < sum(counts) < 40_000  # the thesis' cylinder; it reports 44,339


def test_sampled_psd_matches_sieve_curve():
    """Full-size thesis cylinder: every passing fraction within 0.01 of the sieve curve."""
    bins = size_bins(THESIS_SIEVE, THESIS_PASSING, 0.00236)
    r = sample_radii(bins, np.pi * 0.075**2 * 0.3 * 0.7, np.random.default_rng(3))
    assert grading_error(r, THESIS_SIEVE, THESIS_PASSING) < 0.01
    p = passing_fractions(r, THESIS_SIEVE)
    assert np.all(np.diff(p) >= 0) and p[-1] == pytest.approx(1.0)
    assert r.min() >= 0.00236 / 2 - 1e-12 and r.max() <= 0.028 / 2 + 1e-12


def test_sampling_is_deterministic():
    bins = size_bins(THESIS_SIEVE, THESIS_PASSING, 0.00236)
    a = sample_radii(bins, 1e-4, np.random.default_rng(7))
    b = sample_radii(bins, 1e-4, np.random.default_rng(7))
    assert np.array_equal(a, b)


def test_placement_has_no_overlap_and_stays_inside():
    bins = size_bins([0.005, 0.008], [0.3, 1.0], 0.004)
    R, H = 0.03, 0.06
    r = sample_radii(bins, np.pi * R**2 * H * 0.3, np.random.default_rng(1))
    x = place_in_cylinder(r, R, H, np.random.default_rng(2))
    pairs, gaps = neighbour_pairs(x, r, 0.0)
    assert len(pairs) == 0 or gaps.min() >= 0.0
    assert np.all(np.hypot(x[:, 0], x[:, 1]) + r <= R + 1e-12)
    assert np.all(np.abs(x[:, 2]) + r <= H / 2 + 1e-12)


def test_k_core_prunes_iteratively():
    # a 5-clique (every node has 4 partners) with a tail 4-5-6
    clique = [(i, j) for i in range(5) for j in range(i + 1, 5)]
    pairs = np.array(clique + [(4, 5), (5, 6)])
    keep = k_core(pairs, 7, 4)
    assert keep.tolist() == [True] * 5 + [False, False]
    assert coordination(pairs, 7).tolist() == [4, 4, 4, 4, 5, 2, 1]
