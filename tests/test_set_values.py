"""`--set` and `--start` values (cdem sweep, cdem calibrate) and the sweep's size limit, with no engine: each
value is one TOML value, lists split at top-level commas only, each key once, one value where one is meant,
and a grid counted (never built) before it is refused above --max-runs. Nothing starts on a refused input."""

from __future__ import annotations

import pytest
from conftest import DATA

import cdem.calibrate
import cdem.sweep
from cdem.cli import main
from cdem.cli_args import MAX_RUNS, split_list
from cdem.errors import CdemError
from cdem.sweep import (
    check_grid_size,
    grid_size,
    grid_variants,
    parse_fixed,
    parse_sets,
    parse_value,
    sweep,
)

CASE = DATA / "ucs_tiny.toml"


@pytest.fixture
def nothing_runs(monkeypatch):
    """Any run or fit that starts fails the test: refusals come before anything starts."""

    def started(*args, **kwargs):
        raise AssertionError("a run started on an input that should have been refused")

    monkeypatch.setattr(cdem.sweep, "run_variants", started)
    monkeypatch.setattr(cdem.calibrate, "run_variants", started)
    monkeypatch.setattr(cdem.calibrate, "fit", started)


def _one_line_error(capsys, argv: list[str]) -> str:
    assert main(argv) == 1
    err = capsys.readouterr().err
    assert err.startswith("error: ") and err.count("\n") == 1 and "Traceback" not in err, err
    return err


# ---- 1: one TOML value per item ------------------------------------------------------------------
@pytest.mark.parametrize(
    "text", ["1 2", '"x" junk', "1 # 2", "1\nw = 2", '"x"\nbonds.cohesion = 1', "[1]\nw = 2", '"x"y', "[1, 2", ""]
)
def test_a_value_is_exactly_one_toml_value(text):
    with pytest.raises(CdemError, match="not one TOML value|empty"):
        parse_value(text)


def test_one_value_is_read_as_toml_or_a_bare_word():
    assert parse_value(" 2e6 ") == 2e6 and parse_value("true") is True and parse_value("hentz") == "hentz"
    assert (
        parse_value('"a # b"') == "a # b" and parse_value("[1,\n 2]") == [1, 2] and parse_value("{a = 1}") == {"a": 1}
    )
    assert parse_value("data/grading.csv") == "data/grading.csv"


@pytest.mark.parametrize(
    "item",
    [
        "contacts.friction=0.3 0.5",
        'meta.name="x" junk',
        "contacts.friction=0.3,0.4 0.5",
        "contacts.friction=0.3\nbonds.cohesion = 2",
        "contacts.friction=0.3,,0.5",
    ],
)
def test_an_item_with_more_than_one_value_per_slot_is_refused_naming_it(item):
    with pytest.raises(CdemError, match=r"^--set '.*': .*expected KEY=V1,V2") as exc:
        parse_sets([item])
    assert "\n" not in str(exc.value)


def test_the_cli_refuses_a_value_with_junk_before_anything_runs(capsys, nothing_runs, tmp_path):
    err = _one_line_error(capsys, ["sweep", str(CASE), "--set", 'meta.name="x" junk', "--out", str(tmp_path)])
    assert "--set 'meta.name=\"x\" junk'" in err and "one TOML value" in err


# ---- 2: each key once ----------------------------------------------------------------------------
def test_a_repeated_key_is_refused_naming_it(capsys, nothing_runs, tmp_path):
    with pytest.raises(CdemError, match=r"^--set contacts\.friction: the key is given twice"):
        parse_sets(["contacts.friction=0.3", " contacts.friction =0.5"])
    err = _one_line_error(
        capsys,
        [
            "sweep",
            str(CASE),
            "--set",
            "contacts.friction=0.3",
            "--set",
            "contacts.friction=0.5",
            "--out",
            str(tmp_path),
        ],
    )
    assert "contacts.friction" in err and "twice" in err


# ---- 3: one value where one is meant ------------------------------------------------------------
def test_calibrate_set_and_start_take_one_value_each():
    assert parse_fixed(["bonds.moment_factor=0", "meta.tags=[1, 2]", 'meta.name="a,b"'], "--set") == {
        "bonds.moment_factor": 0,
        "meta.tags": [1, 2],
        "meta.name": "a,b",
    }
    for option in ("--set", "--start"):
        with pytest.raises(CdemError, match=rf"^{option} 'bonds.cohesion=20e6,30e6': 2 values where one is meant"):
            parse_fixed(["bonds.cohesion=20e6,30e6"], option)
        with pytest.raises(CdemError, match=rf"^{option} bonds.cohesion: the key is given twice"):
            parse_fixed(["bonds.cohesion=20e6", "bonds.cohesion=30e6"], option)


@pytest.mark.parametrize("option", ["--set", "--start"])
def test_the_cli_refuses_a_list_for_calibrate_before_anything_runs(capsys, nothing_runs, tmp_path, option):
    err = _one_line_error(
        capsys,
        [
            "calibrate",
            str(CASE),
            "--targets",
            "E=30e9",
            option,
            "bonds.cohesion=20e6,30e6",
            "--out",
            str(tmp_path / "cal"),
        ],
    )
    assert f"{option} 'bonds.cohesion=20e6,30e6'" in err and "KEY=VALUE" in err
    assert not (tmp_path / "cal").exists()


# ---- 4: split at top-level commas only ----------------------------------------------------------
def test_lists_split_at_top_level_commas_only():
    assert split_list("1,[2,3],\"a,b\",'c,d',{x = [1,2]}") == ["1", "[2,3]", '"a,b"', "'c,d'", "{x = [1,2]}"]
    assert split_list('"a\\",b",2') == ['"a\\",b"', "2"]  # an escaped quote does not close the string
    assert parse_sets(["meta.tags=[1,2],[3]", 'meta.name="a,b",c', "bonds.tensile_strength=2e6,4e6"]) == {
        "meta.tags": [[1, 2], [3]],
        "meta.name": ["a,b", "c"],
        "bonds.tensile_strength": [2e6, 4e6],
    }


# ---- 5: the grid is counted before it is built ---------------------------------------------------
def test_a_huge_grid_is_counted_and_refused_without_being_built(tmp_path):
    grid = {"contacts.friction": list(range(3000)), "bonds.cohesion": list(range(3000))}
    assert grid_size(grid) == 9_000_000 and grid_size(grid, one_at_a_time=True) == 6001
    msg = rf"9000000 runs, above the limit of {MAX_RUNS} runs \(--max-runs\).*--max-runs 9000000"
    with pytest.raises(CdemError, match=msg):
        check_grid_size(grid)
    with pytest.raises(CdemError, match=msg):
        grid_variants(CASE, grid, tmp_path)
    assert check_grid_size(grid, max_runs=9_000_000) == 9_000_000
    assert len(grid_variants(CASE, {"contacts.friction": [0.3, 0.4]}, tmp_path, max_runs=2)) == 2


def test_sweep_refuses_a_grid_above_the_limit_before_anything_runs(capsys, nothing_runs, monkeypatch, tmp_path):
    many = ",".join(str(0.1 + i * 1e-3) for i in range(40))
    sets = [f"contacts.friction={many}", "bonds.cohesion=" + ",".join(str(1e6 + i) for i in range(30))]
    with pytest.raises(CdemError, match=r"40 \(contacts.friction\) x 30 \(bonds.cohesion\) = 1200 runs"):
        sweep(str(CASE), sets, str(tmp_path))
    err = _one_line_error(
        capsys,
        [
            "sweep",
            str(CASE),
            *(f"--set={s}" for s in sets[:1]),
            "--set",
            "bonds.cohesion=1e6,2e6",
            "--max-runs",
            "79",
            "--out",
            str(tmp_path),
        ],
    )
    assert "= 80 runs, above the limit of 79 runs" in err and "--max-runs 80" in err
    built = []
    monkeypatch.setattr(cdem.sweep, "run_variants", lambda variants, *a, **k: built.append(len(variants)) or [])
    monkeypatch.setattr(cdem.sweep, "write_table", lambda *a, **k: None)
    monkeypatch.setattr(cdem.sweep, "write_json", lambda *a, **k: None)
    sweep(str(CASE), [sets[0], "bonds.cohesion=1e6,2e6"], str(tmp_path), max_runs=80)
    assert built == [80]
