"""The packing's relaxation rules: the opt-in converged rules (a relaxation ends on the locked-in stress's
plateau, the shrink aims below the limit) against the default ones, with which the calibrations were made
(each relaxation to the force ratio or its step limit, the stress halved towards its limit)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from cdem.calibration_record import record_warnings
from cdem.generator.case import _hashed_dump, case_hash, specimen_hash
from cdem.labtests import load_case

ROOT = Path(__file__).resolve().parents[1]
DATA = Path(__file__).parent / "data"
OLD_RULES = 'relax_until = "force_ratio"\nshrink_rule = "halving"\n'
NEW_RULES = 'relax_until = "stress_plateau"\nshrink_rule = "secant"\n'
CALIBRATED = sorted(p for p in (ROOT / "cases").glob("*_calibrated.toml") if "calibration = " in p.read_text())


def _with_packing(tmp_path: Path, name: str, lines: str) -> Path:
    text = (DATA / "ucs_tiny.toml").read_text().replace("[packing]\n", "[packing]\n" + lines, 1)
    path = tmp_path / f"{name}.toml"
    path.write_text(text)
    return path


def test_the_default_rules_leave_the_hash_and_the_converged_rules_change_it(tmp_path):
    """Specimens, run folders and calibration records made before the rules existed stay valid, whether a
    case names the default rules or not; a case on the converged rules hashes apart, as its specimen is another."""
    plain = load_case(DATA / "ucs_tiny.toml")
    old = load_case(_with_packing(tmp_path, "old", OLD_RULES))
    new = load_case(_with_packing(tmp_path, "new", NEW_RULES))
    assert (plain.packing.relax_until, plain.packing.shrink_rule) == ("force_ratio", "halving")
    hashed = _hashed_dump(old)["packing"]
    assert not {"relax_until", "shrink_rule", "plateau_tolerance", "plateau_check_every", "stress_target"} & set(hashed)
    assert specimen_hash(old) == specimen_hash(plain) and case_hash(old) == case_hash(plain)
    assert specimen_hash(new) != specimen_hash(plain)


@pytest.mark.parametrize("case_file", CALIBRATED, ids=lambda p: p.stem)
def test_calibrated_cases_pack_by_the_rules_they_were_calibrated_with(case_file):
    """The calibrated cases are on the default rules, and their records' specimen hashes still hold."""
    case = load_case(case_file)
    assert (case.packing.relax_until, case.packing.shrink_rule) == ("force_ratio", "halving")
    assert not [w for w in record_warnings(case_file) if "not the one calibrated" in w]


def _pack(case: Path, out: Path) -> dict:
    res = subprocess.run(
        [sys.executable, "-m", "cdem.cli", "run", str(case), "--out", str(out), "--specimen-only", "--no-progress"],
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert res.returncode == 0, res.stdout + res.stderr
    return json.loads((out / "specimen" / "specimen.json").read_text())


@pytest.mark.engine
def test_converged_rules_pack_in_fewer_steps_to_the_same_assembly(tmp_path):
    """The tiny cylinder packed by both rules from the same placement: the converged rules take under half
    the steps; both end below the locked-in stress limit, and porosity, bonds per particle and the share
    of under-coordinated particles agree within what the seeds scatter on the calibration cylinder
    (porosity 0.005 absolute, bonds per particle 5 %, under-coordinated share 0.03 absolute). The contact
    coordination after the force-free shrink is no criterion: it counts the few overlaps left, 1.7 or 4.5
    per particle here."""
    case = load_case(DATA / "ucs_tiny.toml")
    limit = case.packing.locked_in_stress_fraction * case.material.compressive_strength
    new = _pack(_with_packing(tmp_path, "new", NEW_RULES), tmp_path / "new")
    old = _pack(DATA / "ucs_tiny.toml", tmp_path / "old")
    assert (new["relax_until"], old["relax_until"]) == ("stress_plateau", "force_ratio")
    assert new["packing_steps"] < 0.5 * old["packing_steps"], (new["packing_steps"], old["packing_steps"])
    for rep in (new, old):
        assert 0.0 < rep["locked_in_stress_Pa"] <= limit
    assert new["porosity"] == pytest.approx(old["porosity"], abs=0.005)
    assert new["bonds_per_particle"] == pytest.approx(old["bonds_per_particle"], rel=0.05)
    assert new["fraction_under_coordinated"] == pytest.approx(old["fraction_under_coordinated"], abs=0.03)
