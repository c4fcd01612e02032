"""Deck rendering without an engine: golden decks, header, micro parameters, safe strings.

Regenerate the golden files after an intended change with ``CDEM_UPDATE_GOLDEN=1 pytest tests/test_render.py``.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import jinja2
import numpy as np
import pytest

from cdem.generator.case import case_hash
from cdem.generator.micro import bond_coeffs, bond_type_of, radius_classes, type_pairs
from cdem.generator.packing import plan_packing
from cdem.generator.render import environment, render
from cdem.generator.specimen import Specimen
from cdem.labtests import load_case, plan_loading

DATA = Path(__file__).parent / "data"
GOLDEN = DATA / "golden"


def _check_golden(name: str, text: str) -> None:
    path = GOLDEN / name
    if os.environ.get("CDEM_UPDATE_GOLDEN"):
        path.write_text(text)
    assert path.exists(), f"{path} missing: run with CDEM_UPDATE_GOLDEN=1 once"
    assert text == path.read_text(), f"{name} differs from its golden copy"


def _lattice_specimen(case) -> Specimen:
    """12 spheres on a bonded column: a fixed, hand-checkable specimen."""
    r = np.array([0.004, 0.003] * 6)
    z = np.cumsum(np.r_[0.0, (r[:-1] + r[1:])]) - 0.03
    x = np.c_[np.zeros(12), np.zeros(12), z]
    classes = radius_classes(r, 2)
    types = classes.classify(r)
    bonds = np.array([[i, i + 1] for i in range(11)])
    return Specimen(
        x=x,
        r=r,
        types=types,
        classes=classes,
        density=2500.0,
        bonds=bonds,
        bond_types=bond_type_of(types[bonds[:, 0]], types[bonds[:, 1]], 2),
        n_bond_types=3,
    )


def test_pack_deck_golden(tiny_case):
    case = load_case(tiny_case)
    plan = plan_packing(case, "ucs_tiny.toml", case_hash(case), "specimen/initial.data")
    _check_golden("pack_ucs_tiny.lmp", plan.deck)


def test_load_deck_golden(tiny_case):
    case = load_case(tiny_case)
    plan = plan_loading(case, _lattice_specimen(case), "ucs_tiny.toml", case_hash(case), "specimen/specimen.data", 100)
    _check_golden("load_lattice.lmp", plan.deck)


def test_rolling_resistance_renders_on_concrete_contacts_only(tiny_case):

    case = load_case(tiny_case).with_changes({"contacts.rolling_friction": 0.05})
    deck = plan_loading(
        case, _lattice_specimen(case), "ucs_tiny.toml", case_hash(case), "specimen/specimen.data", 100
    ).deck
    lines = [ln.split() for ln in deck.splitlines() if ln.startswith("pair_coeff")]
    assert lines
    for w in lines:
        kt = w[w.index("linear_history") + 1]
        k = w.index("rolling")
        # k_roll = the contact's tangential stiffness, no rolling dashpot, mu_r; twisting from the tangential model
        assert w[k : k + 7] == ["rolling", "sds", kt, "0.0", "0.05", "twisting", "marshall"], w
    plain = plan_loading(load_case(tiny_case), _lattice_specimen(case), "x", "h", "d.data", 100).deck
    assert "rolling" not in plain


def test_brazilian_deck_squeezes_across_x_and_divides_by_pi_l_d(tiny_case):
    case = load_case(DATA / "bz_tiny.toml")
    spec = _lattice_specimen(load_case(tiny_case))
    deck = plan_loading(case, spec, "bz_tiny.toml", case_hash(case), "specimen/specimen.data", 100).deck
    xr, xl = (spec.x[:, 0] + spec.r).max(), (spec.x[:, 0] - spec.r).min()
    right = next(ln for ln in deck.splitlines() if ln.startswith("region          right"))
    left = next(ln for ln in deck.splitlines() if ln.startswith("region          left"))
    assert float(right.split()[3]) == pytest.approx(xr, rel=1e-6) and right.split()[6:9] == ["-1.0", "0.0", "0.0"]
    assert float(left.split()[3]) == pytest.approx(xl, rel=1e-6) and left.split()[6:9] == ["1.0", "0.0", "0.0"]
    assert "variable        stress equal (v_right_force+v_left_force)/(PI*0.03*0.06)" in deck


def test_deck_header_names_case_units_and_hash(tiny_case):
    case = load_case(tiny_case)
    plan = plan_packing(case, str(tiny_case), case_hash(case), "initial.data")
    head = plan.deck.splitlines()[:8]
    text = "\n".join(head)
    assert "case file : ucs_tiny.toml" in text
    assert f"case hash : {case_hash(case)}" in text
    assert "seed : 4242" in text and "units" in text and "concrete-dem" in text


def test_restart_deck_reads_restart_instead_of_data(tiny_case):
    case = load_case(tiny_case)
    plan = plan_loading(
        case, _lattice_specimen(case), "x.toml", "h", "d.data", 100, restart_file="checkpoint/load.restart"
    )
    assert "read_restart    checkpoint/load.restart" in plan.deck
    assert "read_data" not in plan.deck and "append yes" in plan.deck


def test_missing_template_variable_is_an_error():
    with pytest.raises(jinja2.UndefinedError):
        render("lammps", "_header.lmp.j2", {"version": "x"})


def test_unknown_engine_lists_known_ones():
    with pytest.raises(KeyError, match="lammps"):
        environment("yade")


def test_bond_coefficients_map_parallel_bond_strengths():
    """Limits are the parallel-bond stresses times A, I/R, J/R (sigma = F/A + M R / I)."""
    ra, rb, lam = 0.003, 0.002, 0.8
    b = bond_coeffs(ra, rb, 30e9, 2.4, lam, 5.4e6, 10.5e6, 0.0, 2500.0)
    R = lam * min(ra, rb)
    A, I, J = math.pi * R**2, math.pi * R**4 / 4, math.pi * R**4 / 2
    assert b.radius == pytest.approx(R)
    assert b.fcr == pytest.approx(5.4e6 * A)
    assert b.fcs == pytest.approx(10.5e6 * A)
    assert b.tcb == pytest.approx(5.4e6 * I / R)  # bending moment that makes the fibre stress sigma_t
    assert b.tct == pytest.approx(10.5e6 * J / R)
    assert b.kr / (ra + rb) == pytest.approx(30e9 * A / (ra + rb))
    assert b.kb == pytest.approx(30e9 * I / (ra + rb))
    # the engine reads twist before bending (arguments 3/4 and 7/8)
    args = b.args()
    assert args[2] == b.kt and args[3] == b.kb and args[6] == b.tct and args[7] == b.tcb


def test_bond_types_cover_every_class_pair():
    n = 4
    pairs = type_pairs(n)
    ti = np.array([a for a, _ in pairs] + [b for _, b in pairs])
    tj = np.array([b for _, b in pairs] + [a for a, _ in pairs])
    bt = bond_type_of(ti, tj, n)
    assert sorted(set(bt.tolist())) == list(range(1, len(pairs) + 1))
    assert np.array_equal(bt[: len(pairs)], bt[len(pairs) :])


def test_data_file_round_trip(tiny_case, tmp_path):
    from cdem.generator.specimen import read_specimen

    case = load_case(tiny_case)
    s = _lattice_specimen(case)
    s.write_data(tmp_path / "s.data", "t", 0.01)
    back = read_specimen(tmp_path / "s.data", s.classes, 2500.0, 3)
    assert np.allclose(back.x, s.x) and np.allclose(back.r, s.r)
    assert np.array_equal(back.bonds, s.bonds) and np.array_equal(back.bond_types, s.bond_types)
