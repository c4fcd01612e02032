"""The time step rule's frequency bound against the exact highest frequency of small bonded clusters:
the full 6N x 6N stiffness matrix is assembled here from each bond's deformation modes, independently
of the bound's block norms."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from cdem.generator.timestep import (
    CONTACT_POINT,
    MIDPOINT,
    BondStiffness,
    frequency_bound,
    legacy_timestep,
    levers,
    verlet_limit,
)


def _cluster(seed: int, n: int = 12):
    """Random spheres (radii 1-11 mm, the thesis' sieve range) on a chain with cross links."""
    rng = np.random.default_rng(seed)
    r = rng.uniform(0.001, 0.011, n)
    x = np.zeros((n, 3))
    pairs = []
    for i in range(1, n):
        j = int(rng.integers(0, i))
        d = rng.normal(size=3)
        x[i] = x[j] + (r[i] + r[j] + 1e-4) * d / np.linalg.norm(d)
        pairs.append((j, i))
    pairs = np.array(pairs)
    mass = 4.0 / 3.0 * np.pi * r**3 * 2500.0
    return r, x, pairs, mass


def _springs(r, x, pairs, kind):
    ra, rb = r[pairs[:, 0]], r[pairs[:, 1]]
    length = np.linalg.norm(x[pairs[:, 1]] - x[pairs[:, 0]], axis=1)
    rbond = np.minimum(ra, rb)
    kn = 30e9 * np.pi * rbond**2 / length
    ks = kn / 2.5
    kb = 30e9 * np.pi * rbond**4 / 4.0 / length
    kt = ks * rbond**2 / 2.0
    la, lb = levers(kind, ra, rb, length)
    return BondStiffness(pairs, kn, ks, kb, kt, la, lb)


def _exact_omega_max(r, x, mass, b: BondStiffness) -> float:
    """sqrt of the largest eigenvalue of M^-1/2 K M^-1/2, K = sum of k g g^T over each bond's modes
    (normal, two shears at the bond's point, two bendings, twist)."""
    n = len(r)
    K = np.zeros((6 * n, 6 * n))
    for (a, c), kn, ks, kb, kt, la, lb in zip(b.pairs, b.kn, b.ks, b.kb, b.kt, b.lever_a, b.lever_b):
        nrm = (x[c] - x[a]) / np.linalg.norm(x[c] - x[a])
        t1 = np.cross(nrm, [1.0, 0.0, 0.0] if abs(nrm[0]) < 0.9 else [0.0, 1.0, 0.0])
        t1 /= np.linalg.norm(t1)
        t2 = np.cross(nrm, t1)
        ua, ta, ub, tb = (
            slice(6 * a, 6 * a + 3),
            slice(6 * a + 3, 6 * a + 6),
            slice(6 * c, 6 * c + 3),
            slice(6 * c + 3, 6 * c + 6),
        )
        modes = []
        g = np.zeros(6 * n)
        g[ub], g[ua] = nrm, -nrm
        modes.append((kn, g))
        for t in (t1, t2):
            # shear at the bond point: t . (u_b - u_a - la theta_a x n - lb theta_b x n);
            # t . (theta x n) = theta . (n x t)
            g = np.zeros(6 * n)
            g[ub], g[ua] = t, -t
            g[ta], g[tb] = -la * np.cross(nrm, t), -lb * np.cross(nrm, t)
            modes.append((ks, g))
            g = np.zeros(6 * n)
            g[tb], g[ta] = t, -t
            modes.append((kb, g))
        g = np.zeros(6 * n)
        g[tb], g[ta] = nrm, -nrm
        modes.append((kt, g))
        for k, g in modes:
            K += k * np.outer(g, g)
    inertia = 0.4 * mass * r**2
    m = np.stack([mass, mass, mass, inertia, inertia, inertia], axis=1).ravel()  # per particle: u then theta
    s = 1.0 / np.sqrt(m)
    return float(np.sqrt(np.linalg.eigvalsh(s[:, None] * K * s[None, :]).max()))


@pytest.mark.parametrize("kind", [CONTACT_POINT, MIDPOINT])
@pytest.mark.parametrize("seed", [1, 2, 3])
def test_bound_holds_and_is_not_far_above_the_exact_frequency(kind, seed):
    r, x, pairs, mass = _cluster(seed)
    b = _springs(r, x, pairs, kind)
    exact = _exact_omega_max(r, x, mass, b)
    bound = frequency_bound(r, mass, b)
    assert bound >= exact * (1 - 1e-9)
    assert bound <= 1.5 * exact  # block Gershgorin on these clusters: 1.09 to 1.21 times the exact frequency


def test_lever_of_bond_style_cdem_is_the_radius_not_half_the_centre_distance():
    """A 1 mm sphere bonded to an 11 mm one: cdem's shear force acts 1 mm (plus half the gap) from the
    small centre, bpm/rotational's 6 mm; the exact frequency and the bound both follow the lever."""
    r = np.array([0.001, 0.011])
    x = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.012 + 1e-4]])
    mass = 4.0 / 3.0 * np.pi * r**3 * 2500.0
    pairs = np.array([[0, 1]])
    contact, midpoint = _springs(r, x, pairs, CONTACT_POINT), _springs(r, x, pairs, MIDPOINT)
    assert contact.lever_a[0] == pytest.approx(0.001 + 5e-5)
    assert midpoint.lever_a[0] == pytest.approx(0.006 + 5e-5)
    w_contact, w_mid = _exact_omega_max(r, x, mass, contact), _exact_omega_max(r, x, mass, midpoint)
    assert w_mid > 2.5 * w_contact
    assert frequency_bound(r, mass, midpoint) > 2.5 * frequency_bound(r, mass, contact)


def test_verlet_limit_of_one_oscillator_and_its_damping():
    assert verlet_limit(1000.0) == pytest.approx(2e-3)
    assert verlet_limit(1000.0, 0.5) == pytest.approx(2e-3 * (np.sqrt(1.25) - 0.5))
    assert verlet_limit(0.0) == np.inf


def test_legacy_rule_is_the_first_rule():
    """0.2 x min(sqrt(m / sum(kn + ks)), sqrt(I / sum(kb + ks (L/2)^2))) on two spheres."""
    r = np.array([0.002, 0.004])
    x = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.006]])
    mass = 4.0 / 3.0 * np.pi * r**3 * 2500.0
    b = _springs(r, x, np.array([[0, 1]]), MIDPOINT)
    expected = min(
        np.sqrt(mass[0] / (b.kn[0] + b.ks[0])), np.sqrt(0.4 * mass[0] * r[0] ** 2 / (b.kb[0] + b.ks[0] * 0.003**2))
    )
    assert legacy_timestep(r, mass, b) == pytest.approx(expected)


@pytest.mark.parametrize("name", ["beam_tiny_rc_cdem.toml", "beam_tiny_rc.toml", "beam_tiny.toml"])
def test_unbreakable_variant_of_every_bond_kind_is_a_valid_case(name):
    """`cdem timestep` probes an unbreakable copy of the case (cdem.running.stability.unbreakable): it must pass the
    case checks, the interface no stronger than its bar included, with every strength raised and, undamped,
    every dashpot removed."""
    from cdem.labtests import load_case
    from cdem.running.stability import unbreakable

    case = load_case(Path(__file__).parent / "data" / name)
    for damped in (False, True):
        probe = unbreakable(case, damped=damped)
        if probe.steel is not None:
            assert probe.steel.yield_strength >= probe.interface.cohesion >= 1e10
            assert probe.steel.damping_ratio == (case.steel.damping_ratio if damped else 0.0)
        assert probe.bonds.tensile_strength == 1e10


@pytest.mark.parametrize("kind", [CONTACT_POINT, MIDPOINT])
@pytest.mark.parametrize("seed", [1, 2, 3])
def test_eigen_rule_finds_the_exact_highest_frequency(kind, seed):
    """highest_frequency (sparse Lanczos on C^T C) equals the dense eigenvalue solution of the same
    clusters, assembled independently above, to 1e-6; with a wall contact on every particle it lies
    between the bond-only value and the block Gershgorin bound (Weyl's inequality)."""
    from cdem.generator.timestep import eigen_timestep, highest_frequency

    r, x, pairs, mass = _cluster(seed, n=40)
    b = _springs(r, x, pairs, kind)
    exact = _exact_omega_max(r, x, mass, b)
    assert highest_frequency(x, r, mass, b) == pytest.approx(exact, rel=1e-6)
    walled = highest_frequency(x, r, mass, b, wall_kn=1e8, wall_kt=4e7)
    assert exact < walled <= frequency_bound(r, mass, b, 1e8, 4e7) * (1 + 1e-12)
    assert eigen_timestep(x, r, mass, b, 0.1) == pytest.approx(verlet_limit(exact, 0.1), rel=1e-6)
