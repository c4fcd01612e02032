"""The Python API: README's example, run on the tiny cylinder (its specimen reused, only the loading runs)."""

from __future__ import annotations

import contextlib
import io
import re
from pathlib import Path

import pytest

import cdem

ROOT = Path(__file__).resolve().parent.parent
DATA = Path(__file__).parent / "data"


def readme_example() -> str:
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    return re.search(r"<!-- api-example[^>]*-->\n```python\n(.*?)```", text, re.S).group(1)


def test_case_changes_are_validated_and_keep_the_rest():
    case = cdem.load_case(DATA / "ucs_tiny.toml")
    weaker = case.with_changes({"bonds.tensile_strength": 4e6})
    assert weaker.bonds.tensile_strength == 4e6 and weaker.bonds.cohesion == case.bonds.cohesion
    assert weaker.source == DATA / "ucs_tiny.toml"
    from cdem.errors import CaseError

    with pytest.raises(CaseError, match="bonds.tensile_strength"):
        case.with_changes({"bonds.tensile_strength": -1.0})


@pytest.mark.engine
def test_the_readme_example_runs_on_the_tiny_cylinder(tiny_run, tmp_path, monkeypatch):
    out = tmp_path / "runs" / "ucs_weaker"
    monkeypatch.chdir(tmp_path)
    # the tiny cylinder's case and its packed specimen (the same specimen hash: only the loading runs)
    code = (
        readme_example()
        .replace("cases/ucs_small_calibrated.toml", str(DATA / "ucs_tiny.toml"))
        .replace("runs/ucs_small_calibrated", str(tiny_run.out))
    )
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed):
        exec(compile(code, "README.md", "exec"), {})
    text = printed.getvalue()
    assert "Run('runs/ucs_weaker': uniaxial_compression, complete; peak " in text
    assert f"specimen: reusing {tiny_run.out / 'specimen'}" in text  # not packed again
    assert "  cost       : time step" in text  # the cost before the run, as `cdem run` prints it
    run = cdem.open_run(out)
    base = tiny_run.summary
    s = run.summary
    assert f"fc {s['peak_stress_Pa'] / 1e6:.2f} MPa" in text
    # weaker bonds (0.8 x their cohesion), the same specimen: a lower peak
    assert run.case.bonds.cohesion == pytest.approx(0.8 * tiny_run_case_cohesion())
    assert s["peak_stress_Pa"] < base["peak_stress_Pa"]
    assert len(run.history) > 10 and len(run.cracks) == s["n_broken_end"]
    assert f"{len(run.cracks)} cracks; {len(run.folder.frames)} frames" in text


def tiny_run_case_cohesion() -> float:
    return cdem.load_case(DATA / "ucs_tiny.toml").bonds.cohesion


def test_the_api_is_listed_and_a_foreign_specimen_is_refused(tmp_path):
    """dir(cdem) names the API; reuse_specimen refuses a folder without a specimen and another case's one,
    before any engine starts."""
    import json

    from cdem.errors import CdemError

    assert {"load_case", "run", "open_run", "Run"} <= set(dir(cdem))
    case = cdem.load_case(DATA / "ucs_tiny.toml")
    with pytest.raises(CdemError, match="no packed specimen there"):
        cdem.run(case, out=tmp_path / "a", reuse_specimen=tmp_path / "nothing", echo=None, progress=False)
    other = tmp_path / "other"
    (other / "specimen").mkdir(parents=True)
    (other / "specimen" / "specimen.json").write_text(json.dumps({"specimen_hash": "0123456789abcdef"}))
    with pytest.raises(CdemError, match="another case's"):
        cdem.run(case, out=tmp_path / "b", reuse_specimen=other, echo=None, progress=False)
    assert not (tmp_path / "b").exists()
