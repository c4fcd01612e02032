"""The broken run files of tests/data/bad_runs (tests/scripts/make_bad_runs.py), each laid over a copy of
the small run: `cdem report` refuses every one in one line that names the file. A file that the report's
first part reads (history, summary, specimen) is refused before anything is written; a frame or break
file, read by the analyses after the report's first part, leaves that part's summary.json as it was
computed (the same figures) and no report.html."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from cdem.cli import main

DATA = Path(__file__).parent / "data"
CASES = json.loads((DATA / "bad_runs" / "cases.json").read_text())


@pytest.mark.parametrize("name", sorted(CASES))
def test_a_broken_run_file_is_refused_in_one_line(name, tmp_path, capsys):
    folder = tmp_path / "run"
    shutil.copytree(DATA / "small_run", folder)
    rel = CASES[name]["file"]
    shutil.copy(DATA / "bad_runs" / name / rel, folder / rel)
    before = json.loads((DATA / "small_run" / "summary.json").read_text())
    assert main(["report", str(folder)]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: "), err
    assert Path(rel).name in err[0] and CASES[name]["error_holds"] in err[0], err[0]
    after = json.loads((folder / "summary.json").read_text())
    for k in ("peak_stress_Pa", "secant_modulus_Pa", "n_broken_end", "steps"):  # the small run's summary was
        assert after[k] == pytest.approx(before[k], rel=1e-8), k  # written from the rows in memory, before rounding
    assert not (folder / "report.html").exists()


def test_every_case_of_the_script_is_built():
    """The fixtures are the script's own: every case it defines has its file (rebuild with the script)."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("make_bad_runs", DATA.parent / "scripts" / "make_bad_runs.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    assert sorted(module.CASES) == sorted(CASES)
    assert all((DATA / "bad_runs" / n / c["file"]).is_file() for n, c in CASES.items())
