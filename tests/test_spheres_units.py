"""Measurement-sphere kinematics and graph analyses with known answers (no engine)."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from cdem.postproc.fragments import fragment_labels, fragment_stats, intact_bonds
from cdem.postproc.spheres import (
    Sphere,
    best_fit_strain,
    coordination,
    sphere_strain,
    sphere_stress,
)


def test_best_fit_strain_of_an_affine_field_is_exact():
    rng = np.random.default_rng(3)
    x0 = rng.uniform(-0.05, 0.05, (200, 3))
    grad = np.array([[1e-3, 2e-4, -1e-4], [4e-4, -5e-4, 3e-4], [0.0, 6e-4, 2e-3]])
    u = np.array([1e-3, -2e-3, 5e-4]) + x0 @ grad.T  # translation + gradient (incl. rotation part)
    eps = best_fit_strain(x0, u)
    assert eps == pytest.approx(0.5 * (grad + grad.T), abs=1e-15)
    # a rigid rotation has no strain (to first order the antisymmetric part only)
    w = np.array([[0.0, -1e-4, 0.0], [1e-4, 0.0, 0.0], [0.0, 0.0, 0.0]])
    assert best_fit_strain(x0, x0 @ w.T) == pytest.approx(np.zeros((3, 3)), abs=1e-18)
    # points in a plane cannot give a 3D gradient
    assert np.isnan(best_fit_strain(np.c_[x0[:, :2], np.zeros(200)], u)).all()


def test_sphere_strain_matches_particles_by_id():
    rng = np.random.default_rng(4)
    x0 = rng.uniform(-0.05, 0.05, (300, 3))
    ref = pd.DataFrame({"id": np.arange(1, 301), "x": x0[:, 0], "y": x0[:, 1], "z": x0[:, 2]})
    x1 = x0 * np.array([1.0, 1.0, 0.998])  # uniaxial shortening along z
    cur = pd.DataFrame({"id": np.arange(1, 301), "x": x1[:, 0], "y": x1[:, 1], "z": x1[:, 2]}).sample(
        frac=1, random_state=1
    )
    eps = sphere_strain(Sphere((0.0, 0.0, 0.0), 0.04), ref, cur)
    assert eps[2, 2] == pytest.approx(-0.002, rel=1e-9) and abs(eps[0, 0]) < 1e-12


def test_solid_volume_of_the_sphere_cuts_particles_exactly():
    from cdem.postproc.spheres import solid_volume_inside

    s = Sphere((0.0, 0.0, 0.0), 0.05)
    v = lambda r: 4.0 / 3.0 * np.pi * r**3  # noqa: E731
    # whole particle inside, outside, engulfing the sphere, and a half-cut particle of the same radius as a
    # large sphere (the lens of two unit spheres a distance d apart: pi (4 + d) (2 - d)^2 / 12)
    assert solid_volume_inside(s, np.array([[0.01, 0, 0]]), np.array([0.01])) == pytest.approx(v(0.01))
    assert solid_volume_inside(s, np.array([[0.2, 0, 0]]), np.array([0.01])) == 0.0
    assert solid_volume_inside(s, np.array([[0.01, 0, 0]]), np.array([0.1])) == pytest.approx(v(0.05))
    d = 0.05
    lens = np.pi * (4 * 0.05 + d) * (2 * 0.05 - d) ** 2 / 12.0
    assert solid_volume_inside(s, np.array([[d, 0, 0]]), np.array([0.05])) == pytest.approx(lens)
    # a particle cut by the boundary: Monte Carlo check of the lens formula
    rng = np.random.default_rng(5)
    p = rng.uniform(-1, 1, (400_000, 3)) * 0.012 + np.array([0.045, 0, 0])
    inside = (np.linalg.norm(p - [0.045, 0, 0], axis=1) <= 0.012) & (np.linalg.norm(p, axis=1) <= 0.05)
    mc = inside.mean() * 0.024**3
    assert solid_volume_inside(s, np.array([[0.045, 0, 0]]), np.array([0.012])) == pytest.approx(mc, rel=0.01)


def test_stress_of_a_regular_lattice_does_not_depend_on_the_sphere():
    """Simple cubic lattice of spheres (cell 2r), every particle carrying the virial of a uniform stress
    sigma: with the exact porosity correction the sphere returns sigma for any centre and radius."""
    r = 0.004
    g = np.arange(-10, 11) * 2 * r
    x = np.array(np.meshgrid(g, g, g, indexing="ij")).reshape(3, -1).T
    cell = (2 * r) ** 3
    sigma = np.array([-2e6, -1e6, -5e6, 3e5, 0.0, 1e5])
    atoms = pd.DataFrame({"x": x[:, 0], "y": x[:, 1], "z": x[:, 2], "radius": np.full(len(x), r)})
    for k in range(6):
        atoms[f"c_stress[{k + 1}]"] = sigma[k] * cell
    for centre, radius in (((0.0, 0.0, 0.0), 0.02), ((0.003, -0.002, 0.001), 0.017), ((0.01, 0.0, 0.0), 0.031)):
        sig = sphere_stress(Sphere(centre, radius), atoms)
        assert sig[2, 2] == pytest.approx(-5e6, rel=0.03) and sig[0, 1] == pytest.approx(3e5, rel=0.03)


def test_coordination_numbers():
    atoms = pd.DataFrame({"c_bonds_per_atom": [2, 2, 1, 1, 0], "c_contacts": [0, 1, 1, 0, 0]})
    z = coordination(atoms)
    assert z["Z_bonds"] == pytest.approx(2 * 3 / 5)
    # all interactions per particle: 2 3 2 1 0 -> Nc = 4, Np1 = 1, Np0 = 1: Z_m = (2 x 4 - 1) / (5 - 1 - 1)
    assert z["Z_all"] == pytest.approx(8 / 5) and z["Zm_all"] == pytest.approx(7 / 3)
    # mostly single contacts (1 1 1 1 2: Nc = 3, Np1 = 4): Z_m = (6 - 4) / 1 = 2, the one particle held twice;
    # subtracting 2 Np1 from 2 Nc (as before) gave -2
    star = coordination(pd.DataFrame({"c_bonds_per_atom": [0] * 5, "c_contacts": [1, 1, 1, 1, 2]}))
    assert star["Zm_contacts"] == pytest.approx(2.0)
    assert all(v >= 0 for v in star.values() if np.isfinite(v))  # Z_m of no bonds at all is undefined (nan)


def test_fragments_of_a_hand_built_bond_graph():
    # chain 1-2-3, pair 4-5, single 6; then bond 2-3 breaks
    bonds = np.array([[1, 2], [2, 3], [4, 5]])
    labels = fragment_labels(6, bonds - 1)
    assert len(set(labels)) == 3 and labels[0] == labels[2] and labels[3] == labels[4] != labels[5]
    broken = pd.DataFrame({"id1": [3], "id2": [2], "step": [100]})
    assert len(intact_bonds(bonds, broken, 50)) == 3
    left = intact_bonds(bonds, broken, 100)
    assert left.tolist() == [[1, 2], [4, 5]]
    st = fragment_stats(np.arange(1, 7), np.array([1.0, 1.0, 1.0, 3.0, 3.0, 1.0]), left)
    assert st["n_fragments"] == 4 and st["largest_fragment_volume_fraction"] == pytest.approx(0.6)
    assert st["n_fragments_multi_particle"] == 2


def test_aperture_of_a_pair_moved_apart_by_a_known_distance():
    from cdem.postproc.apertures import ApertureTracker

    initial = pd.DataFrame(
        {"id": [1, 2, 3, 4], "x": [0.0, 0.01, 0.0, 0.0], "y": [0.0] * 4, "z": [0.0, 0.0, 0.05, 0.06]}
    )
    # bond 1-2 (along x) opens by 30 um; bond 3-4 (along z) breaks at step 200 and then slides 50 um along x
    mid = initial.copy()
    mid.loc[mid.id == 2, "x"] += 1e-5
    now = initial.copy()
    now.loc[now.id == 2, "x"] += 3e-5
    now.loc[now.id == 4, "x"] += 5e-5
    cracks = pd.DataFrame({"id1": [1, 3], "id2": [2, 4], "step": [150, 200]})
    tracker = ApertureTracker(cracks, initial)
    for step, frame in ((100, initial), (180, mid)):  # the frames before, in step order
        tracker.measure(frame, step)
    ap = tracker.measure(now, 200, update=False)
    assert ap["normal_opening_m"].iloc[0] == pytest.approx(3e-5, rel=1e-9)
    assert ap["tangential_slip_m"].iloc[0] == pytest.approx(0.0, abs=1e-12)
    assert ap["tangential_slip_m"].iloc[1] == pytest.approx(5e-5, rel=1e-9)
    assert ap["normal_opening_m"].iloc[1] == pytest.approx(np.hypot(0.01, 5e-5) - 0.01, rel=1e-6)


def test_bond_break_steps_give_the_intact_bonds_at_any_step():
    from cdem.postproc.fragments import bond_break_steps

    bonds = np.array([[1, 2], [2, 3], [4, 5], [5, 6]])
    broken = pd.DataFrame({"id1": [3, 6], "id2": [2, 5], "step": [100, 300]})
    b, at = bond_break_steps(bonds, broken)
    for step in (0, 100, 200, 300):
        assert b[at > step].tolist() == intact_bonds(bonds, broken, step).tolist()
