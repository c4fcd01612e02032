"""Seed studies: one case's headline figures over N specimens packed from N seeds.

``cdem sweep CASE --seeds N`` runs the case with ``meta.seed`` = the case's seed, seed + 1, ...,
seed + N - 1 (each its own packing, so its own specimen), and writes beside the sweep's table:

- ``scatter.csv`` / ``scatter.md``: per headline figure the number of runs, mean, sample standard
  deviation (n - 1), coefficient of variation (std / |mean|), minimum and maximum;
- ``scatter.png``: one panel per figure, each seed's value with the mean and the band of one std.

With ``--set`` as well, every grid point gets its N seeds and its own rows (the ``variant`` column).
"""

from __future__ import annotations

import csv
import io
import math
import re
import statistics
from pathlib import Path
from typing import Any

from cdem.io import write_text
from cdem.labtests import LAB_TESTS
from cdem.postproc.figures import finish, pyplot

SEED_KEY = "meta.seed"
COUNT_KEYS = ("n_broken_at_peak", "n_broken_end")  # the crack counts, for every test

# how a figure is named and drawn: (label with its unit, factor from SI to that unit)
LABELS = {
    "peak_stress_Pa": ("peak stress (MPa)", 1e-6),
    "secant_modulus_Pa": ("secant modulus E (GPa)", 1e-9),
    "poisson_ratio": ("Poisson's ratio (-)", 1.0),
    "strain_at_peak": ("strain at peak (per mille)", 1e3),
    "broken_fraction_at_peak": ("bonds broken at peak (%)", 100.0),
    "splitting_strength_Pa": ("splitting strength (MPa)", 1e-6),
    "peak_force_N": ("peak force (kN)", 1e-3),
    "displacement_at_peak_m": ("displacement at peak (mm)", 1e3),
    "initial_stiffness_N_per_m": ("initial stiffness (kN/mm)", 1e-6),
    "n_broken_at_peak": ("broken bonds at peak", 1.0),
    "n_broken_end": ("broken bonds at the end", 1.0),
}


def seeds_of(base_seed: int, n: int) -> list[int]:
    """The seeds of a study of ``n`` specimens: the case's own first."""
    return [base_seed + i for i in range(n)]


def label(key: str) -> tuple[str, float]:
    if key in LABELS:
        return LABELS[key]
    if key.endswith("_Pa"):
        return f"{key[:-3].replace('_', ' ')} (MPa)", 1e-6
    return key.replace("_", " "), 1.0


def headline_keys(summary: dict[str, Any]) -> list[str]:
    """The numeric headline figures of the summary's test (its sweep keys) and the crack counts."""
    keys = list(LAB_TESTS[summary["test"]].sweep_keys) + list(COUNT_KEYS)
    return [k for k in keys if _number(summary.get(k)) is not None]


def _number(v: Any) -> float | None:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        return None
    return float(v)


def _group(record: dict[str, Any]) -> str:
    """The grid point of a record: its set keys other than the seed ('' for a plain seed study)."""
    return ", ".join(f"{k}={v}" for k, v in record["changes"].items() if k != SEED_KEY)


def scatter_rows(records: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Per grid point and headline figure: n, mean, std (n - 1), cv, min, max (SI units), over the
    complete runs; failed runs are counted in ``n_failed``."""
    groups: dict[str, list[dict[str, Any]]] = {}
    for r in records:
        groups.setdefault(_group(r), []).append(r)
    rows = []
    for group, members in groups.items():
        done = [r["summary"] for r in members if r["status"] == "complete"]
        if not done:
            continue
        for key in headline_keys(done[0]):
            values = [v for v in (_number(s.get(key)) for s in done) if v is not None]
            mean = statistics.fmean(values)
            std = statistics.stdev(values) if len(values) > 1 else float("nan")
            rows.append(
                {
                    "variant": group,
                    "quantity": key,
                    "n": len(values),
                    "n_failed": len(members) - len(done),
                    "mean": mean,
                    "std": std,
                    "cv": std / abs(mean) if mean else float("nan"),
                    "min": min(values),
                    "max": max(values),
                }
            )
    return rows


def write_scatter(records: list[dict[str, Any]], out: Path) -> str:
    """scatter.csv, scatter.md and scatter.png in ``out``; returns scatter.md's text."""
    rows = scatter_rows(records)
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=["variant", "quantity", "n", "n_failed", "mean", "std", "cv", "min", "max"])
    w.writeheader()
    w.writerows(rows)
    write_text(out / "scatter.csv", buf.getvalue())
    markdown = scatter_markdown(rows, records)
    write_text(out / "scatter.md", markdown)
    if rows:
        plot_scatter(records, rows, out / "scatter.png")
    return markdown


def scatter_markdown(rows: list[dict[str, Any]], records: list[dict[str, Any]]) -> str:
    seeds = sorted({r["changes"].get(SEED_KEY) for r in records})
    lines = [
        f"## Scatter over {len(seeds)} seeds ({', '.join(str(s) for s in seeds)})",
        "",
        "Sample standard deviation (n - 1); CV = std / |mean|.",
        "",
        "| variant | quantity | n | mean | std | CV | min | max |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        name, f = label(r["quantity"])
        lines.append(
            f"| {r['variant'] or 'case'} | {name} | {r['n']} | {r['mean'] * f:.4g} | {r['std'] * f:.3g} | "
            f"{r['cv']:.1%} | {r['min'] * f:.4g} | {r['max'] * f:.4g} |"
        )
    return "\n".join(lines) + "\n"


def plot_scatter(records: list[dict[str, Any]], rows: list[dict[str, Any]], path: Path) -> None:
    """One panel per headline figure: each seed's value (one marker per grid point), the mean and the
    band of one standard deviation (``rows``: ``scatter_rows(records)``), the CV in the panel's title."""
    plt = pyplot()
    done = [r for r in records if r["status"] == "complete"]
    stats = {(r["variant"], r["quantity"]): r for r in rows}
    keys = headline_keys(done[0]["summary"])
    groups = sorted({_group(r) for r in done})
    seeds = sorted({r["changes"].get(SEED_KEY) for r in done})
    ncol = min(3, len(keys))
    nrow = math.ceil(len(keys) / ncol)
    fig, axes = plt.subplots(nrow, ncol, figsize=(4.0 * ncol, 3.2 * nrow), squeeze=False)
    colours = plt.get_cmap("viridis")
    for ax, key in zip(axes.flat, keys):
        name, f = label(key)
        for gi, group in enumerate(groups):
            pts = [(r["changes"].get(SEED_KEY), _number(r["summary"].get(key))) for r in done if _group(r) == group]
            xs, values = zip(*[(x, v * f) for x, v in pts if v is not None])
            colour = colours(gi / max(1, len(groups) - 1) * 0.85)
            row = stats[(group, key)]
            mean, std = row["mean"] * f, (row["std"] * f if math.isfinite(row["std"]) else 0.0)
            ax.axhspan(mean - std, mean + std, color=colour, alpha=0.15, lw=0)
            ax.axhline(mean, color=colour, lw=1.0)
            ax.plot(xs, values, "o", color=colour, label=group or None)
        counts = sorted({stats[(g, key)]["n"] for g in groups})
        if len(groups) == 1:
            row = stats[(groups[0], key)]
            ax.set_title(
                f"CV {row['cv']:.1%} (n = {row['n']})" if math.isfinite(row["cv"]) else f"n = {row['n']}", fontsize=9
            )
        else:
            n_text = str(counts[0]) if len(counts) == 1 else f"{counts[0]} to {counts[-1]}"
            ax.set_title(f"n = {n_text} per point", fontsize=9)
        ax.set_xlabel("seed (meta.seed)")
        ax.set_ylabel(name)
        if len(seeds) <= 12:  # every seed named, not an offset axis
            ax.set_xticks(seeds, [str(x) for x in seeds], rotation=45 if len(seeds) > 6 else 0)
        else:
            ax.ticklabel_format(axis="x", useOffset=False, style="plain")
            ax.xaxis.get_major_locator().set_params(integer=True)
    for ax in list(axes.flat)[len(keys) :]:
        ax.set_visible(False)
    if len(groups) > 1:
        axes.flat[0].legend(fontsize=7)
    s0 = done[0]["summary"]
    case = re.sub(r"_\d{3}$", "", str(s0.get("case", "")))  # the sweep names its variants CASE_000, ...
    fig.suptitle(
        f"{case}, {s0['test'].replace('_', ' ')}: {len(done)} specimens; each seed, the mean "
        "(line) and one standard deviation (band)",
        fontsize=10,
    )
    finish(plt, fig, path)


__all__ = ["seeds_of", "scatter_rows", "write_scatter", "plot_scatter", "headline_keys", "SEED_KEY"]
