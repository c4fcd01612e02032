"""Figures of the crack analyses: rosettes, stereonets, apertures and sizes, crack count against the load,
crack density slices, measurement spheres, coordination and fragments. Every function writes one PNG."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from .cracks import rosette, trace_angle
from .figures import finish, pyplot


def plot_rosettes(cracks_by_state: dict[str, pd.DataFrame], plane: str, bin_deg: float, path: Path,
                  weighted: bool = False) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """One polar rosette per load state (axial histogram of trace angles in ``plane``)."""
    plt = pyplot()
    n = max(1, len(cracks_by_state))
    fig, axes = plt.subplots(1, n, figsize=(4.2 * n, 4.4), subplot_kw={"projection": "polar"}, squeeze=False)
    out = {}
    for ax, (state, c) in zip(axes[0], cracks_by_state.items()):
        normals = c[["nx", "ny", "nz"]].to_numpy()
        w = (np.pi * c["radius_m"].to_numpy() ** 2) if weighted else None
        centres, counts = rosette(trace_angle(normals, plane) if len(c) else np.empty(0), bin_deg, w)
        out[state] = (centres, counts)
        ax.bar(np.radians(centres), counts, width=np.radians(bin_deg) * 0.9, color="C0", edgecolor="k", lw=0.3)
        ax.set_title(f"{state}: {len(c)} cracks\ntrace angle in {plane[0]}-{plane[1]} "
                     f"(0 deg = +{plane[0]}, 90 deg = +{plane[1]})", fontsize=9)
        ax.set_theta_zero_location("E")
        ax.set_theta_direction(1)
    finish(plt, fig, path)
    return out


def equal_area(normals: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Lower-hemisphere equal-area (Schmidt) projection of plane normals: (x east, y north) in the unit disc."""
    n = np.asarray(normals, dtype=float).copy()
    n[n[:, 2] > 0] *= -1.0  # lower hemisphere poles
    plunge = np.arcsin(np.clip(-n[:, 2], -1.0, 1.0))
    trend = np.arctan2(n[:, 0], n[:, 1])
    rho = np.sqrt(2.0) * np.sin((np.pi / 2.0 - plunge) / 2.0)
    return rho * np.sin(trend), rho * np.cos(trend)


def plot_stereonet(cracks: pd.DataFrame, path: Path, title: str) -> None:
    """Poles of the crack planes, lower hemisphere, equal area, density-shaded."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(5.0, 5.0))
    if len(cracks):
        x, y = equal_area(cracks[["nx", "ny", "nz"]].to_numpy())
        hb = ax.hexbin(x, y, gridsize=30, extent=(-1, 1, -1, 1), cmap="viridis", mincnt=1)
        fig.colorbar(hb, ax=ax, shrink=0.8, label="poles per cell")
    t = np.linspace(0, 2 * np.pi, 361)
    ax.plot(np.sin(t), np.cos(t), "k", lw=1)
    for label, (px, py) in {"N (+y)": (0, 1.06), "E (+x)": (1.1, 0), "S": (0, -1.1), "W": (-1.1, 0)}.items():
        ax.text(px, py, label, ha="center", va="center", fontsize=8)
    ax.set_aspect("equal")
    ax.set_xlim(-1.2, 1.2)
    ax.set_ylim(-1.2, 1.2)
    ax.axis("off")
    ax.set_title(title, fontsize=9)
    finish(plt, fig, path)


def plot_apertures(by_state: dict[str, pd.DataFrame], cracks: pd.DataFrame, path: Path) -> None:
    """Aperture histograms and CDFs per state, and the crack size (diameter) distribution."""
    plt = pyplot()
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.2))
    for state, ap in by_state.items():
        a = ap["aperture_m"].to_numpy() * 1e6
        if len(a) == 0:
            continue
        axes[0].hist(a, bins=40, histtype="step", label=f"{state} ({len(a)})")
        s = np.sort(a)
        axes[1].plot(s, np.arange(1, len(s) + 1) / len(s), label=state)
    axes[0].set_xlabel("aperture: normal opening + tangential slip (um)")
    axes[0].set_ylabel("cracks")
    axes[1].set_xlabel("aperture (um)")
    axes[1].set_ylabel("cumulative fraction")
    for ax in axes[:2]:
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=8)
    if len(cracks):
        axes[2].hist(cracks["diameter_m"].to_numpy() * 1e3, bins=30, color="C2")
    axes[2].set_xlabel("crack diameter = 2 x bond radius (mm)")
    axes[2].set_ylabel("cracks")
    finish(plt, fig, path)


def plot_cracks_vs_load(history: pd.DataFrame, cracks: pd.DataFrame, travel: str, load: str, path: Path) -> None:
    """Load and the cumulative crack count (tension/shear where known) against the travel measure."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7.0, 4.4))
    scale, unit = (1e-6, "MPa") if load == "stress_Pa" else (1e-3, "kN")
    ax.plot(history[travel], history[load] * scale, color="C0", label=load.replace("_", " "))
    ax.set_xlabel(travel.replace("_", " "))
    ax.set_ylabel(f"{'stress' if load == 'stress_Pa' else 'force'} ({unit})")
    ax2 = ax.twinx()
    if len(cracks) and travel in cracks:
        c = cracks.sort_values("step")
        ax2.plot(c[travel], np.arange(1, len(c) + 1), color="C3", label="cracks (all)")
        if "mode" in c:
            for mode, colour in (("tension", "C1"), ("shear", "C2"), ("bending", "C4"), ("twisting", "C5")):
                m = c[c["mode"] == mode]
                if len(m):
                    ax2.plot(m[travel], np.arange(1, len(m) + 1), color=colour, lw=1, label=f"cracks ({mode})")
    ax2.set_ylabel("cracks (cumulative)")
    h1, l1 = ax.get_legend_handles_labels()
    h2, l2 = ax2.get_legend_handles_labels()
    ax.legend(h1 + h2, l1 + l2, loc="upper left", fontsize=8)
    finish(plt, fig, path)


def crack_density(cracks: pd.DataFrame, lo: np.ndarray, hi: np.ndarray, cell: float) -> tuple[np.ndarray, list[np.ndarray]]:
    """Cracks per m^3 on a regular grid of cubic cells of side ``cell`` (m) over the box lo..hi."""
    edges = [np.arange(lo[k], hi[k] + cell, cell) for k in range(3)]
    xyz = cracks[["x", "y", "z"]].to_numpy() if len(cracks) else np.empty((0, 3))
    counts, _ = np.histogramdd(xyz, bins=edges)
    return counts / cell**3, edges


def half_breaks_volume_share(breaks: np.ndarray, centres: np.ndarray, volumes: np.ndarray, lo: np.ndarray,
                             hi: np.ndarray, cell: float) -> float:
    """Smallest share of the solid volume that holds half of the breaks: cubic cells of side ``cell``
    (m) over lo..hi, ranked by breaks per solid volume (particle volumes by centre); nan without breaks.
    Breaks spread evenly give about 0.5; a localized crack band much less."""
    if len(breaks) == 0:
        return float("nan")
    edges = [np.arange(lo[k], hi[k] + cell, cell) for k in range(3)]
    counts = np.histogramdd(breaks, bins=edges)[0].ravel()
    solid = np.histogramdd(centres, bins=edges, weights=volumes)[0].ravel()
    density = counts / np.maximum(solid, 1e-300)
    order = np.argsort(-density, kind="stable")
    k = int(np.searchsorted(np.cumsum(counts[order]), 0.5 * counts.sum()))
    return float(solid[order][: k + 1].sum() / solid.sum())


def plot_density_slices(density: np.ndarray, edges: list[np.ndarray], path: Path) -> None:
    """Crack density averaged through y (x-z map) and through x (y-z map)."""
    plt = pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.4))
    for ax, axis, (a, b) in ((axes[0], 1, (0, 2)), (axes[1], 0, (1, 2))):
        m = density.mean(axis=axis)
        im = ax.pcolormesh(edges[a] * 1e3, edges[b] * 1e3, m.T, cmap="jet", shading="flat")
        ax.set_aspect("equal")
        ax.set_xlabel(f"{'xyz'[a]} (mm)")
        ax.set_ylabel(f"{'xyz'[b]} (mm)")
        fig.colorbar(im, ax=ax, shrink=0.8, label="cracks per m^3")
    axes[0].set_title("crack density, mean through y")
    axes[1].set_title("crack density, mean through x")
    finish(plt, fig, path)


def plot_sphere_series(series: pd.DataFrame, travel: str, path: Path, title: str) -> None:
    """Stress and strain components of a measurement sphere over the test (Figure 58)."""
    plt = pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.4))
    for comp in ("xx", "yy", "zz", "xy", "xz", "yz"):
        axes[0].plot(series[travel], series[f"stress_{comp}_Pa"] / 1e6, label=comp)
        axes[1].plot(series[travel], series[f"strain_{comp}"], label=comp)
    axes[0].set_ylabel("stress (MPa, compression negative)")
    axes[1].set_ylabel("strain (extension positive)")
    for ax in axes:
        ax.set_xlabel(travel.replace("_", " "))
        ax.legend(fontsize=8, ncol=3)
    fig.suptitle(title, fontsize=10)
    finish(plt, fig, path)


def plot_structure_series(series: pd.DataFrame, travel: str, path: Path) -> None:
    """Coordination numbers and fragments over the test."""
    plt = pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.2))
    for col, label in (("Z_bonds", "Z bonds"), ("Z_contacts", "Z contacts"), ("Z_all", "Z all"), ("Zm_all", "Z_m all")):
        if col in series:
            axes[0].plot(series[travel], series[col], marker="o", ms=3, label=label)
    axes[0].set_ylabel("coordination number")
    axes[0].legend(fontsize=8)
    axes[1].plot(series[travel], series["n_fragments_multi_particle"], marker="o", ms=3, color="C3", label="fragments (>1 particle)")
    axes[1].set_ylabel("fragments")
    ax2 = axes[1].twinx()
    ax2.plot(series[travel], series["largest_fragment_volume_fraction"], marker="s", ms=3, color="C0", label="largest fragment")
    ax2.set_ylabel("volume fraction of the largest fragment")
    for ax in axes:
        ax.set_xlabel(travel.replace("_", " "))
    finish(plt, fig, path)
