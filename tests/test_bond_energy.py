"""Strain energy of a single bpm/rotational bond: hand-computed answers, and the rebuilt state checked
against the engine's own bond forces."""

from __future__ import annotations

import numpy as np
import pytest

from cdem.running.bond_energy import (
    BondStiffness,
    dashpot_power,
    elastic_state,
    qrot,
    quat_about,
)

R0 = 0.01  # m, centre distance at bonding
KR, KS, KT, KB = 2.0e5, 8.0e4, 3.0e-2, 4.0e-2  # N (normalised by R0: N/m = K / R0), N m/rad
FCR, FCS, TCT, TCB = 50.0, 200.0, 2e-4, 2e-4


def stiffness(n: int = 1) -> BondStiffness:
    one = np.ones(n)
    return BondStiffness(KR / R0 * one, KS / R0 * one, KT * one, KB * one, FCR * one, FCS * one, TCT * one, TCB * one)


IDENTITY = np.array([[1.0, 0.0, 0.0, 0.0]])
R0_VEC = np.array([[-R0, 0.0, 0.0]])  # particle 1 at the origin, particle 2 at +x: r = x1 - x2


def state(r, q1=IDENTITY, q2=IDENTITY):
    return elastic_state(np.atleast_2d(r), R0_VEC, np.atleast_2d(q1), np.atleast_2d(q2), stiffness())


def test_stretch_energy_is_half_k_delta_squared():
    delta = 2e-6
    s = state([-(R0 + delta), 0.0, 0.0])
    assert s.normal[0] == pytest.approx(KR / R0 * delta, rel=1e-9)
    assert s.linear_energy[0] == pytest.approx(0.5 * KR / R0 * delta**2, rel=1e-9)
    assert s.shear[0] == pytest.approx(0.0, abs=1e-12) and s.bending[0] == 0.0 and s.twisting[0] == 0.0
    # tension pulls particle 1 towards particle 2 (+x)
    assert s.force_on_1[0] == pytest.approx([KR / R0 * delta, 0.0, 0.0], rel=1e-9)
    b = KR / R0 * delta / FCR
    assert s.criterion[0] == pytest.approx(b, rel=1e-9)
    assert s.stored_energy(smooth=True)[0] == pytest.approx(0.5 * KR / R0 * delta**2 * (1 - b**4 / 3), rel=1e-9)
    # at the break (B = 1) a stretched bond holds (K/2) (F_cr/K)^2, two thirds of it with the smoothing
    assert s.energy_at_break(smooth=False)[0] == pytest.approx(0.5 * FCR**2 / (KR / R0), rel=1e-9)
    assert s.energy_at_break(smooth=True)[0] == pytest.approx(FCR**2 / (KR / R0) / 3.0, rel=1e-9)


def test_bending_energy_includes_the_shear_of_the_rotation():
    theta = 1e-3
    s = state([-R0, 0.0, 0.0], q2=quat_about([0, 0, 1], theta)[None, :])
    ks = KS / R0
    assert s.bending[0] == pytest.approx(KB * theta, rel=1e-6)
    assert s.shear[0] == pytest.approx(0.5 * ks * R0 * theta, rel=1e-6)
    assert s.linear_energy[0] == pytest.approx(0.5 * KB * theta**2 + 0.125 * ks * R0**2 * theta**2, rel=1e-6)


def test_twisting_energy():
    psi = 2e-3
    s = state([-R0, 0.0, 0.0], q1=quat_about([1, 0, 0], psi)[None, :])
    assert s.twisting[0] == pytest.approx(KT * psi, rel=1e-6)
    assert s.bending[0] == pytest.approx(0.0, abs=1e-12)
    assert s.linear_energy[0] == pytest.approx(0.5 * KT * psi**2, rel=1e-6)


def test_sliding_without_rotation_is_shear_only():
    d = 1e-6
    r = np.array([-R0, d, 0.0])
    s = state(r)
    rm = np.linalg.norm(r)
    gamma = np.arctan2(d, R0)
    # the engine takes gamma from an arccos (as here): about 1e-8 relative near zero
    assert s.shear[0] == pytest.approx(KS / R0 * rm * gamma, rel=1e-6)
    assert s.linear_energy[0] == pytest.approx(
        0.5 * KR / R0 * (rm - R0) ** 2 + 0.5 * KS / R0 * (rm * gamma) ** 2, rel=1e-6
    )


def test_state_does_not_change_under_a_rigid_rotation():
    rng = np.random.default_rng(1)
    r = np.array([[-(R0 + 1e-6), 2e-7, -1e-7]])
    q1 = quat_about([0.3, 0.2, 1.0], 1e-3)[None, :]
    q2 = quat_about([1.0, -0.5, 0.1], -2e-3)[None, :]
    s = state(r, q1, q2)
    axis = rng.normal(size=3)
    g = quat_about(axis, 0.7)[None, :]
    from cdem.running.bond_energy import qmul

    s_rot = state(qrot(g, r), qmul(g, q1), qmul(g, q2))
    assert s_rot.linear_energy[0] == pytest.approx(s.linear_energy[0], rel=1e-6)
    assert s_rot.force_on_1[0] == pytest.approx(qrot(g, s.force_on_1)[0], rel=1e-6)


def test_dashpot_power_of_relative_motion():
    r = np.array([[-R0, 0.0, 0.0]])
    zero = np.zeros((1, 3))
    gn, gs = np.array([3.0]), np.array([2.0])
    # particles moving apart along the bond at 0.1 m/s: gn v^2
    assert dashpot_power(r, np.array([[-0.05, 0, 0]]), np.array([[0.05, 0, 0]]), zero, zero, gn, gs)[
        0
    ] == pytest.approx(3.0 * 0.01)
    # a rigid rotation of the pair (v = w x x about the midpoint) dissipates nothing
    w = np.array([[0.0, 0.0, 5.0]])
    v1 = np.cross(w, np.array([[-R0 / 2, 0, 0]]))
    v2 = np.cross(w, np.array([[R0 / 2, 0, 0]]))
    assert dashpot_power(r, v1, v2, w, w, gn, gs)[0] == pytest.approx(0.0, abs=1e-15)


@pytest.mark.engine
def test_rebuilt_bond_force_matches_the_engine():
    """Two bonded particles stretched, slid, bent and twisted: the engine's force on particle 1
    (compute bond/local b5-b7, smoothed) equals the rebuilt elastic force x (1 - B^4)."""
    from cdem.running.engine import Lammps

    deck = f"""
units si
atom_style bpm/sphere
atom_modify map array
boundary m m m
newton on off
special_bonds lj 0 1 1 coul 1 1 1
comm_modify vel yes
region box block -0.05 0.05 -0.05 0.05 -0.05 0.05
create_box 1 box bond/types 1 extra/bond/per/atom 2 extra/special/per/atom 2
create_atoms 1 single 0.0 0.0 0.0
create_atoms 1 single {R0} 0.0 0.0
set type 1 diameter {R0}
set type 1 density 2500
pair_style zero {2 * R0}
pair_coeff * *
bond_style bpm/rotational normalize yes
bond_coeff 1 {KR} {KS} {KT} {KB} {FCR} {FCS} {TCT} {TCB} 0 0 0 0
create_bonds single/bond 1 1 2
compute bl all bond/local dx dy dz b1 b2 b3 b4 b5 b6 b7
compute ba all property/local batom1 batom2
run 0
set atom 2 x {R0 + 5e-7} y 4e-7 z -2e-7
set atom 1 quat 0.2 1.0 -0.4 0.05
set atom 2 quat 1.0 0.3 0.2 -0.03
run 0
"""
    from lammps import LMP_STYLE_LOCAL, LMP_TYPE_ARRAY

    with Lammps() as lmp:
        lmp.run_deck(deck, "two-particle bond")
        row = (
            np.asarray(lmp._lmp.numpy.extract_compute("bl", LMP_STYLE_LOCAL, LMP_TYPE_ARRAY), dtype=float)
            .reshape(-1, 10)[0]
            .copy()
        )
        ids = np.asarray(lmp._lmp.numpy.extract_compute("ba", LMP_STYLE_LOCAL, LMP_TYPE_ARRAY)).reshape(-1, 2)[0].copy()
        quat = np.asarray(lmp._lmp.numpy.extract_atom("quat"), dtype=float)[:2].copy()
        tags = np.asarray(lmp._lmp.numpy.extract_atom("id"))[:2].copy()
    assert list(ids) == [1, 2]
    q = quat[np.argsort(tags)]
    s = elastic_state(row[None, 0:3], row[None, 4:7], q[0:1], q[1:2], stiffness())
    assert row[3] == pytest.approx(R0, rel=1e-12)
    assert 0.1 < s.criterion[0] < 0.99  # every term loaded, bond intact
    assert s.bending[0] > 0 and s.twisting[0] > 0 and s.shear[0] > 0
    engine_force = row[7:10]
    assert engine_force == pytest.approx(s.force_on_1[0] * (1.0 - s.criterion[0] ** 4), rel=1e-6)


def _placed_beam_deck(name: str, folder):
    """A placed (unpacked) test beam with every near pair bonded, written as the loading stage reads it."""
    from conftest import DATA
    from scipy.spatial import cKDTree

    from cdem.generator.case import case_hash
    from cdem.generator.specimen import initial_assembly
    from cdem.labtests import load_case, plan_loading

    case = load_case(DATA / f"{name}.toml")
    spec, _, _ = initial_assembly(case)
    spec.bonds = np.array(sorted(cKDTree(spec.x).query_pairs(1.6 * float(spec.r.max()))))
    tm = spec.type_map
    spec.bond_types = tm.bond_type_of(spec.types[spec.bonds[:, 0]], spec.types[spec.bonds[:, 1]])
    spec.n_bond_types = len(tm.bond_kinds())
    (folder / "specimen").mkdir(parents=True)
    spec.write_data(folder / "specimen" / "specimen.data", name, 0.02)
    return spec, plan_loading(case, spec, f"{name}.toml", case_hash(case), "specimen/specimen.data", 100)


@pytest.mark.engine
@pytest.mark.parametrize("name", ["beam_tiny", "beam_tiny_rc"])
def test_bond_reference_is_the_engines(name, tmp_path, monkeypatch):
    """The reference vectors the bond-state recorder takes from the specimen are bpm/rotational's own:
    equal to the engine's extras b1-b4 under one bond style (the plain beam), and to every bond's
    length at the first setup under bond_style hybrid (the reinforced beam, whose extras are not the
    bond's own), where the rebuilt bonds then hold no energy."""
    from lammps import LMP_STYLE_LOCAL, LMP_TYPE_ARRAY

    from cdem.bond_states import pair_keys
    from cdem.running.energy_states import (
        AtomArrays,
        BondReference,
        BondTable,
        bond_sample,
    )
    from cdem.running.engine import Lammps
    from cdem.running.plugin_build import copy_into

    spec, plan = _placed_beam_deck(name, tmp_path)
    copy_into(tmp_path)  # the deck loads the folder's copy of the plugin (load cell and energy powers)
    monkeypatch.chdir(tmp_path)
    with Lammps() as lmp:
        lmp.run_deck(plan.deck, "loading deck")
        lmp.command("compute bb all bond/local dx dy dz b1 b2 b3 b4")
        lmp.command("compute ba all property/local batom1 batom2 btype")
        lmp.command("run 0")
        rows = np.array(lmp._lmp.numpy.extract_compute("bb", LMP_STYLE_LOCAL, LMP_TYPE_ARRAY), copy=True).reshape(-1, 7)
        atoms = np.array(lmp._lmp.numpy.extract_compute("ba", LMP_STYLE_LOCAL, LMP_TYPE_ARRAY), copy=True).reshape(
            -1, 3
        )
        arrays = AtomArrays(lmp)
    table = BondTable(plan.bond_table)
    rotational = table.valid[atoms[:, 2].astype(int)]
    rows, atoms = rows[rotational], atoms[rotational]
    assert len(rows) > 100
    id1, id2 = atoms[:, 0].astype(np.int64), atoms[:, 1].astype(np.int64)
    ref = BondReference(spec)(pair_keys(id1, id2))
    assert np.allclose(np.linalg.norm(ref, axis=1), np.linalg.norm(rows[:, 0:3], axis=1), rtol=1e-9)
    if not plan.bond_table or all(t["style"] == "bpm/rotational" for t in plan.bond_table):
        sign = np.where(id1 > id2, -1.0, 1.0)[:, None]
        assert np.allclose(rows[:, 3], np.linalg.norm(ref, axis=1), rtol=1e-9)
        assert np.allclose(rows[:, 4:7] * sign, ref, rtol=1e-6, atol=1e-12)
    else:
        assert "bond_style      hybrid" in plan.deck
    sample = bond_sample(rows[:, 0:3], atoms, arrays, table, BondReference(spec))
    # round-off only (the arccos of the tilt near 1): the test beams' bonds hold millijoules at their peak
    assert float(np.sum(sample["state"].stored_energy(smooth=True))) < 1e-9
