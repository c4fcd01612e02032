"""What every test's report shares: figure panels, number formatting, the banner of an incomplete run,
report.html."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from cdem.io import write_text

from .figures import pyplot as _pyplot


def panels(ncols: int):
    plt = _pyplot()
    fig, axes = plt.subplots(1, ncols, figsize=(6.2 * ncols, 4.4), squeeze=False)
    return plt, fig, axes


def broken_bonds_axis(ax, x, broken, label: str) -> None:
    """The cumulative broken-bond count on a second y axis of ``ax``, one legend for both."""
    ax2 = ax.twinx()
    ax2.plot(x, broken, color="C3", lw=1.0, label=label)
    ax2.set_ylabel("broken bonds (cumulative)", color="C3")
    h1, l1 = ax.get_legend_handles_labels()
    h2, l2 = ax2.get_legend_handles_labels()
    ax.legend(h1 + h2, l1 + l2, loc="upper left", fontsize=8)


def against_reference(bx, x, y, label: str, ref_x: float, ref_y: float, peak_y: float, xlabel: str, ylabel: str,
                       targets: dict | None = None) -> None:
    """The run's curve with the dissertation's peak as a star, axes spanning both; ``targets`` (fc, E in the
    plot's units) drawn as the calibration's strength line and modulus slope."""
    bx.plot(x, y, color="C0", label=label)
    bx.plot([ref_x], [ref_y], "k*", ms=12, label="dissertation peak")
    if targets:
        bx.axhline(targets["fc"], color="C2", ls=":", lw=1.2, label=f"calibration target fc {targets['fc']:.3g} MPa")
        e = targets["E"]
        bx.plot([0.0, targets["fc"] / e], [0.0, targets["fc"]], color="C2", ls="--", lw=1.0,
                label=f"calibration target E {e / 1e3:.3g} GPa (gauge secant)")
    bx.set_xlim(0.0, 1.3 * max(ref_x, float(x.max())))
    bx.set_ylim(0.0, 1.2 * max(ref_y, peak_y))
    bx.set_xlabel(xlabel)
    bx.set_ylabel(ylabel)
    bx.set_title("against the dissertation")
    bx.legend(loc="lower right", fontsize=8)  # the curves rise from the lower left


def fmt(v, unit="", scale=1.0, digits=4):
    if v is None:
        return "n/a"
    return f"{v / scale:.{digits}g}{unit}"


def incomplete_banner(status: str, last_step: int) -> str:
    """The line at the top of report.md of a run that did not finish ('' for a complete run)."""
    if status == "complete":
        return ""
    what = {"interrupted": "was interrupted", "running": "is still running", "failed": "failed"}.get(status, f"has status '{status}'")
    return (f"> **Incomplete run**: this run {what} at step {last_step}; every number below describes the loading "
            "up to that step only. `cdem run ... --resume` continues it.\n\n")


def history_timestep(df) -> float | None:
    """s: the time step the history's rows were written at (a run that ended before its summary)."""
    steps, times = df["step"].diff().to_numpy()[1:], df["time_s"].diff().to_numpy()[1:]
    ok = steps > 0
    return float(np.median(times[ok] / steps[ok])) if ok.any() else None


def write_html(md_path: Path, html_path: Path) -> None:
    """report.html from report.md (figures referenced by their file names in the same folder)."""
    import markdown  # noqa: PLC0415  (only for report.html)

    body = markdown.markdown(md_path.read_text(), extensions=["tables"])
    page = ("<!DOCTYPE html>\n<html><head><meta charset='utf-8'><title>" + md_path.parent.name + "</title>"
            "<style>body{font-family:sans-serif;max-width:70em;margin:auto}img{max-width:100%}"
            "table{border-collapse:collapse}td,th{border:1px solid #999;padding:2px 6px}</style></head><body>\n"
            + body + "\n</body></html>\n")
    write_text(html_path, page)


def reference_markdown(s: dict, quantities: list[tuple[str, str, str, float]]) -> list[str]:
    """report.md's "Against the dissertation" section of a summary ``s`` with a reference: a row per
    (label, summary key, unit, scale) the reference gives, this run's value, the reference's and the ratio."""
    ref = s.get("reference")
    if not ref:
        return []
    lines = ["## Against the dissertation", "", "| | this run | dissertation | ratio |", "|---|---|---|---|"]
    for label, key, unit, scale in quantities:
        if ref.get(key):
            ratio = ref[re.sub(r"_(Pa|N|m)$", "", key) + "_ratio"]
            lines.append(f"| {label} | {fmt(s[key], unit, scale)} | {fmt(ref[key], unit, scale)} | {fmt(ratio)} |")
    return lines + [""]
