"""Property-based mutation of the shipped cases: every mutant validates or raises CaseError, never
another exception; a mutant that validates renders a packing deck the deck guard accepts, so no
value of a case file can become an engine command."""

from __future__ import annotations

import copy
import math
import sys
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from cdem.errors import CaseError
from cdem.generator.case import Case
from cdem.generator.case_checks import estimated_particles
from cdem.generator.case_file import resolved_case_data
from cdem.generator.deck_guard import deck_commands
from cdem.labtests import parse_case

ROOT = Path(__file__).resolve().parent.parent
CASE_FILES = sorted((ROOT / "cases").rglob("*.toml")) + sorted((ROOT / "tests" / "data").glob("*.toml"))
BASES = [resolved_case_data(p) for p in CASE_FILES]

# the separators and control characters that would break a line in Python or in an engine
SEPARATORS = ["\n", "\r", "\v", "\f", "\x1c", "\x1d", "\x1e", "\x85", "\u2028", "\u2029", "\x00", "\t"]
EVIL_STRINGS = [f"ucs{sep}shell touch PWNED" for sep in SEPARATORS] + [
    "",
    "a" * 5000,
    "../../etc/passwd",
    "/abs/path",
    "x; shell rm -rf /",
    "${nsteps}",
    "$(1+1)",
    "ucs_tiny\n",
    "\u00e9t\u00e9",
    "NaN",
    "inf",
]
WEIRD_NUMBERS = [
    math.nan,
    math.inf,
    -math.inf,
    1e300,
    -1e300,
    1e-300,
    -1e-300,
    0.0,
    -0.0,
    -1.0,
    1e19,
    2**63,
    -(2**63),
    10**30,
    0,
    -1,
    1,
]
VALUES = st.one_of(
    st.sampled_from(WEIRD_NUMBERS),
    st.sampled_from(EVIL_STRINGS),
    st.booleans(),
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(min_value=-(2**70), max_value=2**70),
    st.lists(st.sampled_from(WEIRD_NUMBERS), max_size=5),
    st.just({}),
    st.just({"extra": 1}),
    st.just([[[[1.0]]]]),
)


def _paths(node, prefix=()):
    """Every (path, value) inside a parsed case: table keys and list indices."""
    yield prefix
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _paths(v, prefix + (k,))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from _paths(v, prefix + (i,))


ALL_PATHS = [(i, p) for i, base in enumerate(BASES) for p in _paths(base) if p]


@st.composite
def mutants(draw):
    """A shipped case with one to three mutations: a value replaced, a key removed or an extra key added."""
    i = draw(st.integers(0, len(BASES) - 1))
    data = copy.deepcopy(BASES[i])
    for _ in range(draw(st.integers(1, 3))):
        paths = [p for p in _paths(data) if p]
        path = draw(st.sampled_from(paths))
        parent = data
        for key in path[:-1]:
            parent = parent[key]
        kind = draw(st.sampled_from(["replace", "replace", "replace", "delete", "extra"]))
        if kind == "delete":
            del parent[path[-1]]
        elif kind == "extra" and isinstance(parent, dict):
            parent[draw(st.sampled_from(["colour", "shell", "x\ny", "__class__"]))] = copy.deepcopy(draw(VALUES))
        else:
            parent[path[-1]] = copy.deepcopy(draw(VALUES))
    return data


def _deck_of(case: Case) -> str:
    """The packing deck of a valid mutant ('' for bars and for specimens too large to place quickly)."""
    if not case.has_concrete or estimated_particles(case) > 8000:
        return ""
    if case.packing.engine == "liggghts":
        from cdem.generator.liggghts_packing import plan_liggghts_packing

        return plan_liggghts_packing(case, "fuzz.toml", "0" * 16).deck
    from cdem.generator.packing import plan_packing

    return plan_packing(case, "fuzz.toml", "0" * 16, "specimen/initial.data").deck


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(mutants())
def test_every_mutant_validates_or_raises_the_case_error(data):
    try:
        case = parse_case(data, "mutant.toml")
    except CaseError as exc:
        assert str(exc).startswith("mutant.toml: ")  # names the file, then the key
        return
    deck = _deck_of(case)
    if deck:
        deck_commands(deck, "LIGGGHTS" if case.packing.engine == "liggghts" else "LAMMPS", "fuzz")


@pytest.mark.parametrize("sep", SEPARATORS)
def test_separators_in_every_string_field_are_refused(sep):
    """Each separator placed in each string field of the tiny cylinder (the name, free text, a measurement
    sphere's name) is refused by validation, naming the key."""
    base = resolved_case_data(ROOT / "tests" / "data" / "ucs_tiny.toml")
    fields = [("meta", "name"), ("meta", "description"), ("reference", "source")]
    for section, key in fields:
        data = copy.deepcopy(base)
        data.setdefault(section, {})[key] = f"ucs{sep}shell touch PWNED"
        with pytest.raises(CaseError) as info:
            parse_case(data, "sep.toml")
        assert f"{section}.{key}" in str(info.value)
    data = copy.deepcopy(base)
    data["spheres"] = [{"name": f"c{sep}shell touch PWNED", "centre": [0.0, 0.0, 0.0], "radius": 0.01}]
    with pytest.raises(CaseError) as info:
        parse_case(data, "sep.toml")
    assert "spheres[0].name" in str(info.value)


def test_fuzz_never_imports_an_engine():
    """Validation of the mutants above needs no engine: the case model never imports lammps."""
    import subprocess

    code = "import sys; from cdem.labtests import load_case; load_case(sys.argv[1]); print('lammps' in sys.modules)"
    res = subprocess.run(
        [sys.executable, "-c", code, str(ROOT / "tests" / "data" / "ucs_tiny.toml")],
        capture_output=True,
        text=True,
        timeout=60,
        cwd=ROOT,
    )
    assert res.returncode == 0, res.stderr
    assert res.stdout.strip() == "False"
