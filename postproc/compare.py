"""Validation against a laboratory curve given as CSV.

Uniaxial runs take ``strain`` and ``stress_MPa`` (or ``stress_Pa``) columns, compression positive;
bending runs take ``displacement_mm`` (or ``displacement_m``, jack travel) and ``force_kN`` (or
``force_N``). The comparison plot shows both curves with the dissertation's peak marked, and
``compare_<name>.json`` gives both peaks, their ratio and the root-mean-square gap between the curves
on their common range, relative to the experiment's peak.
"""

from __future__ import annotations

import io
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from cdem.errors import CdemError
from cdem.io import UnreadableFile, output_dir, read_user_text, write_json
from cdem.paths import RunPaths, safe_name

from .checks import require_columns
from .figures import finish, pyplot
from .run_folder import RunFolder

CSV_LIMIT = 50_000_000  # bytes of a laboratory curve
UNITS = {
    "uniaxial": ({"strain": 1.0}, {"stress_MPa": 1e6, "stress_Pa": 1.0}),
    "bending": ({"displacement_mm": 1e-3, "displacement_m": 1.0}, {"force_kN": 1e3, "force_N": 1.0}),
}


def read_experiment(path: str | Path, kind: str) -> tuple[np.ndarray, np.ndarray]:
    """(x, y) in SI units from a lab CSV; errors name the file and the columns it needs."""
    path = Path(path)
    try:
        text = read_user_text(path, CSV_LIMIT)
    except UnreadableFile as exc:
        raise CdemError(str(exc)) from None
    try:
        df = pd.read_csv(io.StringIO(text), comment="#")
    except pd.errors.EmptyDataError:
        raise CdemError(f"{path}: empty CSV file (needs a header and at least 2 rows)") from None
    except (pd.errors.ParserError, ValueError) as exc:
        raise CdemError(f"{path}: not a readable CSV file ({str(exc).splitlines()[0]})") from None
    xs, ys = UNITS[kind]
    xcol = next((c for c in xs if c in df), None)
    ycol = next((c for c in ys if c in df), None)
    if xcol is None or ycol is None:
        raise CdemError(
            f"{path}: needs a column {' or '.join(xs)} and a column {' or '.join(ys)} "
            f"for a {kind} run, found {', '.join(df.columns)}"
        )
    x = pd.to_numeric(df[xcol], errors="coerce").to_numpy() * xs[xcol]
    y = pd.to_numeric(df[ycol], errors="coerce").to_numpy() * ys[ycol]
    bad = ~np.isfinite(x) | ~np.isfinite(y)
    if bad.any():
        row = int(np.argmax(bad)) + 2  # 1-based, after the header
        raise CdemError(f"{path}: row {row}: {xcol} and {ycol} must be numbers")
    if len(x) < 2:
        raise CdemError(f"{path}: needs at least 2 rows, got {len(x)}")
    if (x < 0).any():
        row = int(np.argmax(x < 0)) + 2
        raise CdemError(f"{path}: row {row}: {xcol} must be >= 0 (strain and displacement grow from 0)")
    if not np.ptp(x) > 0:
        raise CdemError(f"{path}: {xcol} does not vary (all rows at {x[0]:g})")
    if not y.max() > 0:
        raise CdemError(
            f"{path}: {ycol} never exceeds 0; the curve needs a positive peak (compression and loads are positive)"
        )
    order = np.argsort(x, kind="stable")
    return x[order], y[order]


def compare_with_experiment(folder: str | Path, csv_path: str | Path, curve, out: Path | None = None) -> dict[str, Any]:
    """The run's curve against a laboratory CSV; ``curve``: the lab test's curve (``cdem.labtests.base.Curve``:
    history columns, the CSV's column set, labels, the case's reference keys), None for a test without one.
    Writes compare_<name>.png and .json into ``out`` (default the run folder).

    The gap is the root mean square of run minus experiment over the experiment's whole range, relative to
    its peak; where the run did not reach (it stopped, or failed early) it counts as zero load, so a run that
    covers a sliver of the curve cannot look close. Beside it: the peak ratio, the ratio of the abscissae at
    the peaks and the share of the experiment's range the run covers."""
    run = RunFolder(folder)
    if curve is None:
        raise CdemError(
            f"compare: {run.case.loading.test} runs have no laboratory curve format; use a uniaxial "
            "compression or bending run"
        )
    kind = curve.kind
    ex, ey = read_experiment(csv_path, kind)
    h = run.history
    require_columns(h, (curve.x, curve.y), RunPaths(run.path).history, "the history")
    rx, ry = h[curve.x].to_numpy(), h[curve.y].to_numpy()
    xlabel, ylabel, xs, ys = curve.xlabel, curve.ylabel, curve.x_scale, curve.y_scale
    ref = (getattr(run.case.reference, curve.reference_x), getattr(run.case.reference, curve.reference_y))
    grid = np.linspace(ex.min(), ex.max(), 400)
    run_on_grid = np.where(grid <= rx.max(), np.interp(grid, rx, ry), 0.0)
    rms = float(np.sqrt(np.mean((run_on_grid - np.interp(grid, ex, ey)) ** 2)) / ey.max()) if ey.max() > 0 else None
    covered = float(np.mean((grid >= rx.min()) & (grid <= rx.max())))
    run_x_peak, ex_x_peak = float(rx[int(np.argmax(ry))]), float(ex[int(np.argmax(ey))])
    name = safe_name(Path(csv_path).stem, "the laboratory curve's file name (without .csv)")
    out_dir = output_dir(Path(out)) if out is not None else run.path
    out = {
        "experiment": str(csv_path),
        "kind": kind,
        "run_peak": float(ry.max()),
        "experiment_peak": float(ey.max()),
        "peak_ratio": float(ry.max() / ey.max()) if ey.max() > 0 else None,
        "run_x_at_peak": run_x_peak,
        "experiment_x_at_peak": ex_x_peak,
        "x_at_peak_ratio": run_x_peak / ex_x_peak if ex_x_peak > 0 else None,
        "experiment_range": [float(ex.min()), float(ex.max())],
        "run_covers_fraction_of_range": covered,
        "rms_gap_relative_to_experiment_peak": rms,
        "units": "Pa and strain" if kind == "uniaxial" else "N and m",
    }
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7.0, 4.6))
    ax.plot(rx * xs, ry * ys, color="C0", label=f"this run ({run.case.meta.name})")
    ax.plot(ex * xs, ey * ys, color="k", ls="--", label=f"experiment ({name})")
    if ref[0] and ref[1]:
        ax.plot([ref[0] * xs], [ref[1] * ys], "r*", ms=12, label="dissertation peak")
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.legend(fontsize=8)
    ax.set_xlim(left=0.0)
    ax.set_ylim(bottom=0.0)
    ax.set_title(
        f"{run.case.meta.name} against {name}: peak ratio {out['peak_ratio']:.3g}, rms gap "
        f"{rms:.1%} of the experiment's peak over its whole range",
        fontsize=9,
    )
    finish(plt, fig, out_dir / f"compare_{name}.png")
    write_json(out_dir / f"compare_{name}.json", out)
    return out
