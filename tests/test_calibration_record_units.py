"""Calibration records that stay true (cdem/calibration_record.py): a calibrated case is checked against its
record before any engine starts; records carry what identifies their specimen. No engine."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

import cdem.calibration_record as cr
import cdem.record_studies as studies
from cdem.errors import CdemError
from cdem.generator.case_file import resolved_case_data
from cdem.virtual_tests import virtual_case_data

CASES = Path(__file__).resolve().parent.parent / "cases"


@pytest.fixture
def cases(tmp_path):
    """A copy of the cases folder (so that variants can sit beside the calibrated case)."""
    dst = tmp_path / "cases"
    shutil.copytree(CASES, dst)
    return dst


def _variant(cases: Path, text: str) -> Path:
    path = cases / "variant.toml"
    path.write_text('[meta]\nbase = "3pb_thesis_calibrated.toml"\nname = "variant"\n' + text)
    return path


@pytest.mark.parametrize(
    "name",
    [
        "ucs_thesis_calibrated",
        "3pb_thesis_calibrated",
        "4pb_rc_thesis_calibrated",
        "4pb_rc_thesis_brittle_calibrated",
        "4pb_rc_flexural_calibrated",
        "4pb_rc_flexural_brittle_calibrated",
        "3pb_thesis_brittle_calibrated",
        "3pb_small_brittle_calibrated",
        "3pb_small_calibrated",
        "ucs_small_calibrated",
        "calibration/ucs_thesis_rve",
        "ucs_thesis_brittle_calibrated",
        "ucs_small_brittle_calibrated",
    ],
)
def test_every_calibrated_case_is_the_concrete_of_its_record(name):
    path = CASES / f"{name}.toml"
    if not path.exists():
        pytest.skip(f"{name}.toml is not there")
    assert resolved_case_data(path)["meta"]["calibration"]
    assert cr.record_warnings(path) == []


def test_another_seed_is_the_same_concrete(cases):
    assert cr.record_warnings(_variant(cases, "seed = 4242\n")) == []


def test_another_packing_or_micro_parameter_is_not(cases):
    (w,) = cr.record_warnings(_variant(cases, "seed = 1\n[grading]\nporosity = 0.25\n"))
    assert "not the one calibrated" in w and "meta.calibration" in w
    (w,) = cr.record_warnings(_variant(cases, "seed = 1\n[bonds]\ncohesion = 2e7\n"))
    assert "bonds.cohesion = 20000000.0, the record calibrated 8744000.0" in w


def test_a_record_of_another_toolkit_version_asks_for_a_recheck(cases, monkeypatch):
    monkeypatch.setattr(cr, "__version__", "9.9.9")
    (w,) = cr.record_warnings(CASES / "3pb_thesis_calibrated.toml")
    assert "this is cdem 9.9.9" in w and "cdem calibrate --check" not in w and "recheck" in w


def test_a_missing_record_is_said(cases):
    (cases / "calibration" / "3pb_thesis.calibration.json").unlink()
    (w,) = cr.record_warnings(cases / "3pb_thesis_calibrated.toml")
    assert "no such calibration record" in w


def test_the_record_path_follows_the_file_that_names_it(cases):
    """3pb_small_calibrated names no record itself: its base does, relative to the base file."""
    sub = cases / "deeper"
    sub.mkdir()
    path = sub / "x.toml"
    path.write_text('[meta]\nbase = "../3pb_small_calibrated.toml"\nname = "x"\n')
    assert resolved_case_data(path)["meta"]["calibration"] == "../calibration/3pb_thesis.calibration.json"
    assert cr.record_warnings(path) == []


def test_virtual_tests_and_hashes_leave_the_record_out():
    data = resolved_case_data(CASES / "3pb_thesis_calibrated.toml")
    v = virtual_case_data(data, "compression", (0.089, 0.178), "v")
    assert "calibration" not in v["meta"]
    from cdem.generator.case import case_hash

    plain = dict(data, meta={k: val for k, val in data["meta"].items() if k != "calibration"})
    from cdem.labtests import parse_case

    assert case_hash(parse_case(data)) == case_hash(parse_case(plain))


@pytest.mark.parametrize(
    "name", ["ucs_thesis", "3pb_thesis", "4pb_rc_thesis", "3pb_thesis_brittle", "ucs_thesis_brittle"]
)
def test_records_carry_their_specimen_and_the_state_at_the_peak(name):
    path = CASES / "calibration" / f"{name}.calibration.json"
    if not path.exists():
        pytest.skip(f"{path.name} is not there")
    rec = json.loads(path.read_text())
    assert 8.0 <= rec["achieved"]["fc_over_ft"] <= 14.0
    for test in ("compression", "tension"):
        t = rec["virtual_tests"][test]
        assert len(t["specimen_hash"]) == 16 and len(t["specimen_fingerprint"]) == 16 and t["toolkit_version"]
        assert 0.0 < t["strain_at_peak"] < 0.01 and 0.0 < t["peak_to_initial_secant_ratio"] <= 1.2
        assert 0.0 <= t["broken_fraction_at_peak"] < 1.0
    text = path.with_suffix(".md").read_text()
    assert (
        "secant at peak / initial secant" in text
        and rec["virtual_tests"]["compression"]["specimen_fingerprint"] in text
    )


def test_specimen_fingerprint_sees_one_moved_sphere():
    from cdem.generator.micro import radius_classes
    from cdem.generator.specimen import Specimen

    rng = np.random.default_rng(1)
    x, r = rng.random((50, 3)) * 0.1, np.full(50, 0.004)
    cl = radius_classes(r, 1)
    bonds = np.array([[0, 1], [2, 3]])

    def spec(x):
        return Specimen(
            x=x, r=r, types=cl.classify(r), classes=cl, density=2500.0, bonds=bonds, bond_types=np.ones(2, dtype=int)
        )

    a, b = spec(x.copy()), spec(x.copy())
    assert a.fingerprint() == b.fingerprint()
    x2 = x.copy()
    x2[7, 0] += 1e-6
    assert spec(x2).fingerprint() != a.fingerprint()


def _seed_study(
    folder: Path, test: str, hashes: dict[int, str], peaks: dict[int, float], strength: str = "peak_stress_Pa"
) -> Path:
    """A seed study's sweep.json as `cdem sweep CASE --seeds N` writes it (its summaries cut to what counts)."""
    runs = [
        {
            "name": f"v{i}",
            "changes": {"meta.seed": seed},
            "status": "complete",
            "error": None,
            "summary": {
                "test": test,
                "specimen_hash": hashes[seed],
                strength: peaks[seed],
                "secant_modulus_Pa": 3e10 + 1e8 * i,
                "poisson_ratio": 0.2,
                "n_broken_end": 100 + i,
            },
        }
        for i, seed in enumerate(sorted(peaks))
    ]
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "sweep.json").write_text(json.dumps({"case": "cases/calibration/ut_thesis_rve.toml", "runs": runs}))
    return folder


def test_a_seed_study_of_the_records_test_writes_its_scatter_into_the_record(tmp_path):
    record = tmp_path / "ucs_thesis.calibration.json"
    shutil.copy(CASES / "calibration" / "ucs_thesis.calibration.json", record)
    rec = json.loads(record.read_text())
    tension = rec["virtual_tests"]["tension"]
    seeds = [tension["seed"] + i for i in range(3)]
    peaks = dict(zip(seeds, [3.0e6, 2.7e6, 3.3e6]))
    hashes = {s: (tension["specimen_hash"] if s == tension["seed"] else f"other{s}") for s in seeds}
    entry = studies.record_scatter(record, _seed_study(tmp_path / "seeds", "uniaxial_tension", hashes, peaks))
    ft = entry["figures"]["peak_stress_Pa"]
    assert entry["seeds"] == seeds and ft["n"] == 3 and ft["mean"] == pytest.approx(3.0e6)
    assert ft["std"] == pytest.approx(3e5) and ft["cv"] == pytest.approx(0.1)  # sample std of 2.7, 3.0, 3.3
    assert json.loads(record.read_text())["scatter"]["tension"] == json.loads(json.dumps(entry))
    md = record.with_suffix(".md").read_text()
    assert "| tension | 3 (10001-10003) | ft | 3 MPa | 0.3 MPa | 10.0% | 2.7 | 3.3 |" in md


def test_a_seed_study_of_another_specimen_or_test_is_refused(tmp_path):
    record = tmp_path / "ucs_thesis.calibration.json"
    shutil.copy(CASES / "calibration" / "ucs_thesis.calibration.json", record)
    before = record.read_bytes()
    seed = json.loads(before)["virtual_tests"]["compression"]["seed"]
    other = _seed_study(tmp_path / "a", "uniaxial_compression", {seed: "0123456789abcdef"}, {seed: 3e7})
    with pytest.raises(CdemError, match="not the calibrated concrete on the calibration cylinder"):
        studies.record_scatter(record, other)
    bending = _seed_study(tmp_path / "b", "three_point_bending", {seed: "x"}, {seed: 3e7})
    with pytest.raises(CdemError, match="holds no such virtual test"):
        studies.record_scatter(record, bending)
    assert record.read_bytes() == before  # nothing written


def test_a_brazilian_study_goes_under_the_records_brazilian_test(tmp_path):
    """The record names virtual tests by the lab test's calibration name ("brazilian" for brazilian_splitting)."""
    record = tmp_path / "ucs_thesis.calibration.json"
    rec = json.loads((CASES / "calibration" / "ucs_thesis.calibration.json").read_text())
    rec["virtual_tests"]["brazilian"] = dict(rec["virtual_tests"]["tension"])
    record.write_text(json.dumps(rec))
    seed, spec = rec["virtual_tests"]["brazilian"]["seed"], rec["virtual_tests"]["brazilian"]["specimen_hash"]
    entry = studies.record_scatter(
        record,
        _seed_study(
            tmp_path / "s",
            "brazilian_splitting",
            {seed: spec, seed + 1: "x"},
            {seed: 2.8e6, seed + 1: 3.0e6},
            "splitting_strength_Pa",
        ),
    )
    scatter = json.loads(record.read_text())["scatter"]
    assert set(scatter) == {"brazilian", *rec.get("scatter", {})}  # added beside the record's other studies
    assert all(scatter[k] == v for k, v in rec.get("scatter", {}).items())
    assert entry["figures"]["splitting_strength_Pa"]["mean"] == pytest.approx(2.9e6)
    assert "| brazilian | 2 (10001-10002) | splitting ft | 2.9 MPa |" in record.with_suffix(".md").read_text()
