"""Calibration records read through a bounded read and validated as a pydantic model
(cdem/generator/record_model.py): a case that names a bad record gets a warning from `cdem validate` and
one clear line from `cdem run` and `cdem recheck`, before any engine starts; only a file that validated
as a record is copied into a run folder. No engine."""

from __future__ import annotations

import json
import os
import resource
import subprocess
import sys
from pathlib import Path

import pytest

import cdem.calibration_record as cr
import cdem.record_studies as studies
from cdem.calibrate import VIRTUAL_TESTS
from cdem.calibration_files import calibration_report
from cdem.cli import main
from cdem.errors import CdemError
from cdem.postproc.summary import folder_record
from cdem.runner import Runner, write_case_copy

ROOT = Path(__file__).resolve().parent.parent
CASES = ROOT / "cases"
# the record model's names are imported where a test uses them, so that every test here runs (and fails)
# on a toolkit without the model too
RecordError = CdemError  # cdem.errors.RecordError, a CdemError
read_record = cr.read_record
RECORDS = sorted((CASES / "calibration").glob("*.calibration.json"))
GOOD = CASES / "calibration" / "3pb_thesis.calibration.json"
CALIBRATED = CASES / "3pb_thesis_calibrated.toml"


def _case(folder: Path, record: str | Path) -> Path:
    """A case on the calibrated beam that names ``record`` as its calibration record."""
    path = folder / "named.toml"
    path.write_text(f'[meta]\nbase = "{CALIBRATED}"\nname = "named"\ncalibration = "{record}"\n')
    return path


def _record(folder: Path, change) -> Path:
    """The good record with ``change`` (a function of the parsed record) applied, written as JSON."""
    rec = json.loads(GOOD.read_text())
    rec = change(rec) or rec
    path = folder / "bad.calibration.json"
    path.write_text(rec if isinstance(rec, str) else json.dumps(rec))
    return path


@pytest.fixture
def no_engine(monkeypatch):
    """Fail a test that would start an engine (a run, or a recheck's virtual test)."""

    def refuse(*args, **kwargs):
        raise AssertionError("an engine was about to start")

    monkeypatch.setattr(Runner, "run", refuse)
    monkeypatch.setattr(studies, "run_variants", refuse)


# ---- every real record is one ----------------------------------------------------------------
def test_there_are_records():
    assert len(RECORDS) >= 5


@pytest.mark.parametrize("path", RECORDS, ids=[p.name.split(".")[0] for p in RECORDS])
def test_every_committed_record_validates(path):
    from cdem.generator.record_model import CalibrationRecord

    rec = read_record(path)
    assert rec == json.loads(path.read_text())  # as parsed: nothing dropped or changed
    model = CalibrationRecord.model_validate(rec)
    assert model.virtual_tests["compression"].specimen_hash == rec["virtual_tests"]["compression"]["specimen_hash"]


@pytest.mark.parametrize("path", RECORDS, ids=[p.name.split(".")[0] for p in RECORDS])
def test_every_committed_record_plans_its_recheck(path, monkeypatch):
    monkeypatch.chdir(ROOT)  # records name their case from the project root
    rec, test, virtual = studies.recheck_plan(path)
    assert test["specimen_hash"] == rec["virtual_tests"]["compression"]["specimen_hash"] and virtual["loading"]


def test_the_records_virtual_test_names_are_the_calibrations():
    from cdem.generator.record_model import VirtualTestName

    assert set(VirtualTestName.__args__) == set(VIRTUAL_TESTS)


# ---- 1. a bounded read -------------------------------------------------------------------------
def _validate_in_child(case: Path) -> subprocess.CompletedProcess:
    """`cdem validate CASE` in a child limited to 3 GB of address space and 60 s (a read of /dev/zero
    or of a FIFO would otherwise take the machine's memory or hang the test)."""

    def limit():
        resource.setrlimit(resource.RLIMIT_AS, (3 << 30, 3 << 30))

    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}
    return subprocess.run(
        [sys.executable, "-m", "cdem.cli", "validate", str(case)],
        capture_output=True,
        text=True,
        timeout=60,
        preexec_fn=limit,
        env=env,
        cwd=ROOT,
    )


@pytest.mark.parametrize("kind", ["/dev/zero", "fifo"])
def test_a_device_or_a_fifo_is_refused_before_it_is_read(tmp_path, kind):
    target = "/dev/zero"
    if kind == "fifo":
        target = tmp_path / "record.fifo"
        os.mkfifo(target)
    try:
        r = _validate_in_child(_case(tmp_path, target))
    except subprocess.TimeoutExpired:
        pytest.fail(f"cdem validate of a case naming {kind} hung")
    assert r.returncode == 0 and "Traceback" not in r.stderr, r.stderr[-2000:]
    (warning,) = [line for line in r.stdout.splitlines() if "meta.calibration" in line]
    assert f"{target}: not a calibration record (it is not a regular file)" in warning


def test_a_file_over_the_limit_is_refused_unread(tmp_path):
    from cdem.generator.record_model import RECORD_FILE_LIMIT

    big = tmp_path / "big.calibration.json"
    with open(big, "wb") as fh:
        fh.truncate(RECORD_FILE_LIMIT + 1)  # sparse: no disk used
    with pytest.raises(RecordError, match=f"{big}: not a calibration record .it is {RECORD_FILE_LIMIT + 1:,} bytes"):
        read_record(big)
    (w,) = cr.record_warnings(_case(tmp_path, big))
    assert "meta.calibration" in w and f"more than the {RECORD_FILE_LIMIT:,} allowed" in w and "\n" not in w


def test_a_folder_is_not_a_record(tmp_path):
    with pytest.raises(RecordError, match="it is a folder"):
        read_record(tmp_path)


# ---- 3. malformed records: one line naming the file and the key ----------------------------------
def _drop(keys):
    def change(rec):
        node = rec
        for k in keys[:-1]:
            node = node[k]
        del node[keys[-1]]

    return change


def _set(keys, value):
    def change(rec):
        node = rec
        for k in keys[:-1]:
            node = node[k]
        node[keys[-1]] = value

    return change


MALFORMED = {
    "not JSON": (lambda rec: "{not json", "not JSON"),
    "a JSON array": (lambda rec: [rec], "a JSON list, not an object"),
    "a missing key": (_drop(["parameters"]), "parameters: required key is missing"),
    "an unknown key": (_set(["parameters", "nodot"], 1.0), "parameters.nodot: unknown key"),
    "a string for a table": (_set(["rve"], "big"), "rve: must be a JSON object, got 'big'"),
    "a string for a number": (_set(["rve", "diameter_m"], "x"), "rve.diameter_m: Input should be a valid number"),
    "a non-finite number": (_set(["targets", "E"], float("nan")), "targets.E: Input should be a finite number"),
    "an infinite measurement": (
        _set(["virtual_tests", "tension", "ft"], float("inf")),
        "virtual_tests.tension.ft: Input should be a finite number",
    ),
    "a target out of range": (_set(["targets", "nu"], 7.0), "targets.nu: must lie in (0, 0.5), got 7"),
    "an unknown target": (_set(["targets", "fy"], 5e8), "targets.fy: not a calibration target"),
    "iterations not a list": (_set(["iterations"], 5), "iterations: must be a JSON array, got 5"),
    "a virtual test without its hash": (
        _drop(["virtual_tests", "compression", "specimen_hash"]),
        "virtual_tests.compression.specimen_hash: required key is missing",
    ),
    "a compression test without fc": (
        _drop(["virtual_tests", "compression", "fc"]),
        "virtual_tests.compression.fc: required",
    ),
    "virtual tests not a table": (_set(["virtual_tests"], [1]), "virtual_tests: must be a JSON object"),
    "an unknown virtual test": (_set(["virtual_tests", "shear"], {}), "virtual_tests.shear: not an allowed name"),
    "a bool for a seed": (
        _set(["virtual_tests", "compression", "seed"], True),
        "virtual_tests.compression.seed: Input should be a valid integer",
    ),
    "a best iteration that is none": (
        _set(["best_iteration"], 99),
        "best_iteration: 99 is none of the record's iterations",
    ),
    "a target not achieved": (_drop(["achieved", "fc"]), "achieved.fc: required for the target fc"),
    "a control character": (_set(["case"], "cases/a\u2028b.toml"), "case: control or line-separator character U+2028"),
}


@pytest.mark.parametrize("kind", list(MALFORMED))
def test_a_malformed_record_is_one_line_naming_the_file_and_the_key(tmp_path, kind):
    change, expected = MALFORMED[kind]
    path = _record(tmp_path, change)
    with pytest.raises(RecordError) as info:
        read_record(path)
    text = str(info.value)
    assert type(info.value).__name__ == "RecordError"
    assert text.startswith(f"{path}: ") and expected in text and "\n" not in text


@pytest.mark.parametrize(
    "kind",
    [
        "a JSON array",
        "a string for a table",
        "a non-finite number",
        "iterations not a list",
        "a virtual test without its hash",
        "an unknown key",
    ],
)
def test_a_case_naming_a_malformed_record_gets_a_warning_and_run_and_recheck_refuse_it(tmp_path, kind, no_engine):
    change, expected = MALFORMED[kind]
    path = _record(tmp_path, change)
    case = _case(tmp_path, path)
    (w,) = cr.record_warnings(case)
    assert w.startswith(f"{case}: meta.calibration = '{path}': {path}: ") and expected in w and "\n" not in w
    with pytest.raises(RecordError, match="meta.calibration") as info:
        Runner(case, tmp_path / "run", progress=False, echo=None)
    assert expected in str(info.value) and not (tmp_path / "run").exists()
    with pytest.raises(RecordError) as info:
        studies.recheck(path, tmp_path / "recheck", progress=False)
    assert expected in str(info.value) and not (tmp_path / "recheck").exists()


# ---- 4. the commands ---------------------------------------------------------------------------
def test_the_commands_on_a_bad_record(tmp_path, capsys, no_engine):
    path = _record(tmp_path, _set(["targets", "E"], float("nan")))
    case = _case(tmp_path, path)
    assert main(["validate", str(case)]) == 0
    out = capsys.readouterr().out
    assert f"warning: {case}: meta.calibration = '{path}': {path}: not a calibration record: targets.E" in out
    assert main(["run", str(case), "--out", str(tmp_path / "run"), "--no-progress"]) == 1
    err = capsys.readouterr().err
    assert err.startswith(f"error: {case}: meta.calibration = '{path}': {path}: not a calibration record: targets.E")
    assert len(err.splitlines()) == 1
    # every record is checked before the first is rerun
    assert main(["recheck", str(GOOD), str(path), "--out", str(tmp_path / "recheck"), "--no-progress"]) == 1
    assert capsys.readouterr().err.startswith(f"error: {path}: not a calibration record: targets.E")


def test_a_missing_record_is_refused_by_run(tmp_path, no_engine):
    case = _case(tmp_path, tmp_path / "nowhere.json")
    (w,) = cr.record_warnings(case)
    assert "no such calibration record" in w
    with pytest.raises(RecordError, match="meta.calibration = .*no such calibration record"):
        Runner(case, tmp_path / "run", progress=False, echo=None)


def test_a_sweep_of_a_case_naming_a_bad_record_is_refused_before_its_variants(tmp_path):
    from cdem.sweep import grid_variants

    case = _case(tmp_path, _record(tmp_path, _set(["iterations"], 5)))
    with pytest.raises(RecordError, match="meta.calibration .*iterations: must be a JSON array"):
        grid_variants(case, {"contacts.friction": [0.3, 0.4]}, tmp_path / "sweep")


# ---- 2. only a record is copied --------------------------------------------------------------------
def test_a_file_that_is_not_a_record_is_never_copied_into_the_run_folder(tmp_path):
    case = _case(tmp_path, ROOT / "pyproject.toml")
    out = tmp_path / "run"
    out.mkdir()
    with pytest.raises(RecordError, match="not a calibration record"):
        write_case_copy(case, out / "case.toml")
    assert not (out / "calibration.json").exists()


def test_a_record_is_copied_byte_for_byte(tmp_path):
    out = tmp_path / "run"
    out.mkdir()
    write_case_copy(_case(tmp_path, GOOD), out / "case.toml")
    assert (out / "calibration.json").read_bytes() == GOOD.read_bytes()
    assert 'calibration = "calibration.json"' in (out / "case.toml").read_text()
    assert folder_record(out) == json.loads(GOOD.read_text())


def test_a_run_folder_with_a_file_that_is_not_a_record_says_so(tmp_path):
    (tmp_path / "calibration.json").write_text("[build-system]\n")
    with pytest.raises(RecordError, match="calibration.json: not a calibration record .not JSON"):
        folder_record(tmp_path)
    assert folder_record(tmp_path / "none") is None


# ---- what a record may leave out or null -------------------------------------------------------------
def test_a_single_specimen_scatter_and_an_old_record_validate_and_report(tmp_path):
    rec = json.loads((CASES / "calibration" / "ucs_thesis_brittle.calibration.json").read_text())
    rec["scatter"]["tension"]["figures"]["peak_stress_Pa"].update(std=None, cv=None)  # a study of one seed
    rec["iterations"][0]["max_abs_error"] = None
    for key in ("weights", "fixed", "virtual_tests", "command", "cores", "toolkit_version"):
        rec.pop(key, None)  # records before these keys
    path = tmp_path / "old.calibration.json"
    path.write_text(json.dumps(rec))
    text = calibration_report(read_record(path))
    assert "| tension |" in text
    (w,) = cr.record_warnings(_case(tmp_path, path))
    assert "holds no specimen hash" in w
