"""The toolkit from Python: load a case, change it, run it, read a run folder.

    import cdem
    case = cdem.load_case("cases/ucs_small_calibrated.toml")
    weaker = case.with_changes({"bonds.tensile_strength": 4e6})
    run = cdem.run(weaker, out="runs/weaker", ranks=1)
    run.summary["peak_stress_Pa"], run.history.tail()

The command line is a thin layer over the same calls (``cdem run`` is ``Runner``, ``cdem report`` is
``Run.report``). Units are SI throughout.
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pandas as pd
import tomli_w

from cdem.generator.case import Case
from cdem.labtests import lab_test
from cdem.labtests import load_case as _load_case
from cdem.paths import RunPaths
from cdem.postproc.dumps import Frame
from cdem.postproc.run_folder import RunFolder
from cdem.report import make_report
from cdem.runner import Runner


def load_case(path: str | Path) -> Case:
    """The validated case of a case file (with its ``meta.base`` chain); ``CaseError`` names every bad key."""
    case = _load_case(path)
    case.set_source(Path(path))
    return case


def case_toml(case: Case) -> str:
    """The case as a self-contained TOML file: the keys it sets, its calibration record by absolute path."""
    data = case.model_dump(mode="json", exclude_unset=True, exclude_none=True)
    source = case.source
    calibration = data.get("meta", {}).get("calibration")
    if calibration and source is not None:
        data["meta"]["calibration"] = str((source.parent / calibration).resolve())
    return tomli_w.dumps(data)


class Run:
    """A run folder, read lazily: ``summary``, ``history``, ``cracks``, ``frames()``, ``report()``."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self.folder = RunFolder(self.path)  # refuses a folder without case.toml

    def __repr__(self) -> str:
        paths = RunPaths(self.path)
        if not paths.summary.exists():
            return f"Run({str(self.path)!r}: no summary yet)"
        s = self.summary
        return f"Run({str(self.path)!r}: {s['test']}, {s.get('run_status', 'complete')}; {lab_test(s['test']).headline(s)})"

    @property
    def case(self) -> Case:
        return self.folder.case

    @property
    def summary(self) -> dict[str, Any]:
        """summary.json (every number of the report)."""
        return json.loads(RunPaths(self.path).summary.read_text(encoding="utf-8"))

    @property
    def history(self) -> pd.DataFrame:
        """history.csv: one row per chunk (SI units)."""
        return self.folder.history

    @property
    def cracks(self) -> pd.DataFrame:
        """The crack catalogue: one row per broken bond (place, orientation, size, failure mode, step)."""
        return self.folder.cracks

    def frames(self) -> Iterator[Frame]:
        """The particle frames in step order, read one at a time (``frame.step``, ``frame.label``, ``frame.data``)."""
        for ref in self.folder.frames:
            yield ref.read()

    def report(self) -> dict[str, Any]:
        """Write the folder's report (figures, report.md, report.html); returns the summary."""
        return make_report(self.path)


def open_run(path: str | Path) -> Run:
    """The run folder at ``path``."""
    return Run(path)


def run(case: Case | str | Path, out: str | Path, ranks: int = 1, progress: bool = False, report: bool = False,
        resume: bool = False) -> Run:
    """Run a case (a ``Case`` or a case file) into the folder ``out``; on ``ranks`` MPI ranks through the
    wheel's mpiexec when more than one. Returns the run folder (``report=True`` also writes the report)."""
    with tempfile.TemporaryDirectory(prefix="cdem-case-") as tmp:
        if isinstance(case, Case):
            case_file = Path(tmp) / f"{case.meta.name}.toml"
            case_file.write_text(case_toml(case), encoding="utf-8")
        else:
            case_file = Path(case)
        if ranks > 1:
            cmd = [str(Path(sys.executable).parent / "mpiexec"), "-n", str(ranks), sys.executable, "-m", "cdem.cli", "run",
                   str(case_file), "--out", str(out), *(["--resume"] if resume else []),
                   *([] if progress else ["--no-progress"])]
            subprocess.run(cmd, check=True)
        else:
            Runner(case_file, out, progress=progress, echo=print if progress else None).run(resume=resume)
    result = Run(out)
    if report:
        result.report()
    return result
