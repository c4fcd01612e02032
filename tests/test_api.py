"""The Python API: README's example, run on the tiny cylinder (its specimen reused, only the loading runs)."""

from __future__ import annotations

import contextlib
import io
import re
import shutil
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
    out.mkdir(parents=True)
    shutil.copytree(tiny_run.out / "specimen", out / "specimen")  # same specimen hash: only the loading runs
    monkeypatch.chdir(tmp_path)
    code = readme_example().replace("cases/ucs_small_calibrated.toml", str(DATA / "ucs_tiny.toml"))
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed):
        exec(compile(code, "README.md", "exec"), {})
    text = printed.getvalue()
    assert text.startswith("Run('runs/ucs_weaker': uniaxial_compression, complete; peak ")
    run = cdem.open_run(out)
    base = tiny_run.summary
    s = run.summary
    assert f"fc {s['peak_stress_Pa'] / 1e6:.2f} MPa" in text
    # weaker bonds (0.8 x sigma_t), the same specimen: a lower peak
    assert run.case.bonds.tensile_strength == pytest.approx(0.8 * tiny_run_case_strength())
    assert s["peak_stress_Pa"] < base["peak_stress_Pa"]
    assert len(run.history) > 10 and len(run.cracks) == s["n_broken_end"]
    assert f"{len(run.cracks)} cracks; {len(run.folder.frames)} frames" in text


def tiny_run_case_strength() -> float:
    return cdem.load_case(DATA / "ucs_tiny.toml").bonds.tensile_strength
