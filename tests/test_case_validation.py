"""Bad case files give one clear error naming file and dotted key, before any engine starts."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from cdem.errors import CaseError
from cdem.generator.case import stiffness_ratio_from_poisson
from cdem.labtests import load_case, parse_case

BAD = Path(__file__).parent / "data" / "bad"
DATA = Path(__file__).parent / "data"
ROOT = Path(__file__).resolve().parent.parent


def _expected():
    rows = []
    for line in (BAD / "EXPECTED.txt").read_text().splitlines():
        if line.startswith("#") or not line.strip():
            continue
        name, key, msg = (part.strip() for part in line.split("|"))
        rows.append((name, key, msg))
    return rows


EXPECTED = _expected()


def test_catalogue_is_large_enough():
    assert len(EXPECTED) >= 15
    assert {p.name for p in BAD.glob("*.toml")} == {name for name, _, _ in EXPECTED}


@pytest.mark.parametrize("name,key,msg", EXPECTED, ids=[e[0] for e in EXPECTED])
def test_bad_case_names_file_key_and_problem(name, key, msg):
    path = BAD / name
    with pytest.raises(CaseError) as info:
        load_case(path)
    text = str(info.value)
    assert str(path) in text
    if key:
        assert any(k == key for k, _ in info.value.problems), info.value.problems
        assert f"{path}: {key}: " in text
    assert msg in text


def test_cli_rejects_bad_cases_without_loading_the_engine(tmp_path):
    """`cdem run` on each bad file exits 2, creates no run folder and never imports lammps."""
    script = (
        "import sys\n"
        "from cdem.cli import main\n"
        "codes = [main(['run', p, '--out', sys.argv[1] + '/' + str(i)]) for i, p in enumerate(sys.argv[2:])]\n"
        "print('codes', codes)\n"
        "print('lammps loaded', 'lammps' in sys.modules)\n"
    )
    files = [str(BAD / name) for name, _, _ in EXPECTED]
    res = subprocess.run(
        [sys.executable, "-c", script, str(tmp_path), *files], capture_output=True, text=True, timeout=120
    )
    assert res.returncode == 0, res.stderr
    assert f"codes {[2] * len(files)}" in res.stdout
    assert "lammps loaded False" in res.stdout
    assert list(tmp_path.iterdir()) == []
    assert res.stderr.count("error: invalid case file") == len(files)


def test_good_case_files_validate():
    root = Path(__file__).resolve().parent.parent
    for path in sorted((root / "cases").glob("*.toml")) + [Path(__file__).parent / "data" / "ucs_tiny.toml"]:
        case = load_case(path)
        assert case.meta.seed > 0


def test_integers_accepted_for_floats_but_not_strings(tiny_case):
    case = load_case(tiny_case)
    assert isinstance(case.material.density, float)  # written as 2500 in the file
    with pytest.raises(CaseError):
        case.with_changes({"specimen.height": "0.08"})


def test_several_problems_are_all_reported(tiny_case):
    import tomllib

    data = tomllib.loads(tiny_case.read_text())
    data["loading"]["platen_velocity"] = -1.0
    data["contacts"]["friction"] = -1.0
    with pytest.raises(CaseError) as info:
        parse_case(data, "x.toml")
    keys = {k for k, _ in info.value.problems}
    assert {"loading.platen_velocity", "contacts.friction"} <= keys


def test_poisson_relation_inverts():
    from cdem.generator.case import ALPHA

    for nu in (0.1, 0.15, 0.2, 0.25):
        ratio = stiffness_ratio_from_poisson(nu)
        r = 1.0 / ratio
        assert (1.0 - r) / (ALPHA + r) == pytest.approx(nu, rel=1e-9)


def test_base_case_keys_are_overridden_table_by_table(tmp_path):
    """A case naming a base takes every key of the base and overrides only what it sets."""
    base = load_case(DATA / "ucs_tiny.toml")
    child = tmp_path / "child.toml"
    child.write_text(
        f'[meta]\nbase = "{DATA / "ucs_tiny.toml"}"\nname = "child"\n\n[bonds]\nmodel = "hentz"\nsoftening = 3.0\n'
    )
    case = load_case(child)
    assert case.meta.name == "child" and case.meta.seed == base.meta.seed
    assert case.bonds.model == "hentz" and case.bonds.softening_factor == 3.0
    assert case.bonds.tensile_strength == base.bonds.tensile_strength  # kept from the base's [bonds]
    assert case.grading == base.grading


def test_base_case_with_another_test_replaces_loading_and_drops_the_reference(tmp_path):
    child = tmp_path / "tension.toml"
    child.write_text(
        f'[meta]\nbase = "{ROOT / "cases" / "ucs_small.toml"}"\nname = "t"\n\n'
        '[loading]\ntest = "uniaxial_tension"\ngrip_velocity = 0.01\n'
    )
    case = load_case(child)
    assert case.loading.test == "uniaxial_tension" and case.loading.platen_velocity is None
    assert case.reference.peak_stress is None


def test_base_chain_that_loops_is_refused(tmp_path):
    a, b = tmp_path / "a.toml", tmp_path / "b.toml"
    a.write_text('[meta]\nbase = "b.toml"\n')
    b.write_text('[meta]\nbase = "a.toml"\n')
    with pytest.raises(CaseError, match="comes back"):
        load_case(a)
