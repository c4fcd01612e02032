"""``cdem report``: summary.json, the lab test's figure and report.md (and report.html) of a run folder,
with the crack and structure analyses for a concrete specimen. The runner writes summary.json with the
same builder (``build_summary``), so the two agree key for key.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from cdem.folder import run_status
from cdem.generator.case import Case
from cdem.io import write_json, write_text
from cdem.labtests import lab_test, load_case
from cdem.paths import RunPaths
from cdem.postproc.analysis import analyse_run
from cdem.postproc.analysis_report import analysis_markdown
from cdem.postproc.broken import read_broken_bonds
from cdem.postproc.compare import compare_with_experiment
from cdem.postproc.history import read_history, read_json
from cdem.postproc.report_common import history_timestep, incomplete_banner, write_html
from cdem.postproc.vtk_export import render_picture
from cdem.records import LoadingHistory, Provenance, RunFacts


def build_summary(case: Case, run: RunFacts, provenance: Provenance) -> dict[str, Any]:
    """summary.json: the lab test's summary of the run, then the run's provenance (the keys it has)."""
    return {**lab_test(case).summarize(case, run), **provenance.as_dict()}


def folder_history(folder: Path, old: dict, status: str):
    """(history table, the loading history as the summary reads it) of a run folder, also of one that ended early."""
    df = read_history(folder)
    history = LoadingHistory(
        rows=df.to_dict("records"),
        stop_reason=(old.get("stop_reason") if old.get("stop_reason") not in (None, "unknown")
                     else status if status in ("interrupted", "failed", "running") else "unknown"),
        timestep_s=old.get("timestep_s") or history_timestep(df),
        steps=int(df["step"].iloc[-1] - df["step"].iloc[0]),
        broken=read_broken_bonds(RunPaths(folder).broken_bonds),
        n_bearing_bonds=old.get("n_bearing_bonds", 0),
    )
    return df, history


def make_report(folder: str | Path) -> dict:
    """Write the folder's summary.json, figure(s), report.md and report.html; returns the summary."""
    folder = Path(folder)
    status = run_status(folder)
    case = load_case(RunPaths(folder).case)
    lab = lab_test(case)
    specimen = read_json(folder, RunPaths.SPECIMEN_REPORT)
    old = read_json(folder, RunPaths.SUMMARY) if RunPaths(folder).summary.exists() else {}
    run = read_json(folder, RunPaths.RUN)
    df, history = folder_history(folder, old, status)
    provenance = Provenance.of_summary(old)
    provenance.packing_wall_time_s = provenance.packing_wall_time_s or specimen.get("wall_time_s")
    facts = RunFacts(history, specimen, n_bonds=specimen["n_bonds"], ranks=run.get("ranks", 1),
                     wall_time_s=old.get("wall_time_s") or run.get("wall_time_s"), folder=folder)
    summary = build_summary(case, facts, provenance)
    summary["run_status"] = status
    summary["complete"] = status == "complete"
    write_json(RunPaths(folder).summary, summary)
    text = incomplete_banner(status, int(df["step"].iloc[-1])) + lab.report(df, summary, specimen, folder)
    write_text(RunPaths(folder).report, text)
    if lab.concrete_analyses and (folder / "dumps" / "atoms.initial.dump").exists():
        summary.update(analyse_run(folder))  # writes the VTK series too
        render_picture(folder, None, folder / "particles_end.png")
        write_json(RunPaths(folder).summary, summary)
        compares = sorted(p.relative_to(folder).as_posix() for p in folder.glob(f"{RunPaths.ANALYSIS}/compare_*/compare_*.png"))
        write_text(RunPaths(folder).report, text + analysis_markdown(summary, compares, lab.findings))
    write_html(RunPaths(folder).report, RunPaths(folder).report_html)
    return summary


def compare_run(folder: str | Path, csv_path: str | Path, out: Path | None = None) -> dict:
    """``cdem compare``: the run's curve against a laboratory CSV, in the lab test's curve
    (cdem.postproc.compare.compare_with_experiment); writes compare_<name>.png and .json into ``out``
    (default analysis/compare_<name>/ in the folder, where the next ``cdem report`` finds the figure)."""
    paths = RunPaths(Path(folder))
    case = load_case(paths.case)
    out = Path(out) if out is not None else paths.analysis(f"compare_{Path(csv_path).stem}")
    return compare_with_experiment(folder, csv_path, lab_test(case).curve, out)
