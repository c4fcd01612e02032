"""The weaker interfacial transition zone (bonds.itz_diameter, bonds.itz_strength_factor) without an engine: the
concrete bond types that touch the coarse radius classes carry the reduced strengths, the others the case's."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from cdem.generator.case import case_hash
from cdem.generator.specimen import initial_assembly
from cdem.labtests import load_case, plan_loading

DATA = Path(__file__).parent / "data"


def _table(changes: dict):
    case = load_case(DATA / "ucs_tiny.toml").with_changes({"bonds.model": "parallel_bond", **changes})
    spec, _, _ = initial_assembly(case)
    spec.bonds = np.array([[0, 1]])
    spec.bond_types = np.array([1])
    plan = plan_loading(case, spec, "ucs_tiny.toml", case_hash(case), "specimen.data", 100)
    return case, plan.bond_table


def test_bonds_touching_the_coarse_classes_are_weaker_by_the_itz_factor():
    case, plain = _table({})
    _, itz = _table({"bonds.itz_diameter": 0.0065, "bonds.itz_strength_factor": 0.6})
    coarse = 0
    for a, b in zip(plain, itz):
        assert a["bond_type"] == b["bond_type"] and a["kind"] == "concrete"
        touches = 2.0 * max(a["radius_a_m"], a["radius_b_m"]) >= 0.0065
        factor = 0.6 if touches else 1.0
        coarse += touches
        assert b["tensile"] == pytest.approx(factor * case.bonds.tensile_strength)
        assert b["cohesion"] == pytest.approx(factor * case.bonds.cohesion)
        assert b["modulus"] == a["modulus"]  # the stiffness is the case's: only the strengths change
    assert 0 < coarse < len(itz)


def test_itz_keys_come_together_and_only_with_the_toolkit_bonds():
    from cdem.errors import CaseError

    with pytest.raises(CaseError, match="itz_strength_factor"):
        _table({"bonds.itz_diameter": 0.0065})
    with pytest.raises(CaseError, match="itz_diameter"):
        load_case(DATA / "ucs_tiny.toml").with_changes({"bonds.itz_diameter": 0.0065, "bonds.itz_strength_factor": 0.5})
