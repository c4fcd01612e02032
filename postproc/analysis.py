"""The crack and structure analyses of a run folder, each writing its tables and figures into the folder.

``analyse_run`` runs them all (what ``cdem report`` calls) and returns the numbers that go into
summary.json; the CLI's ``cracks`` and ``sphere`` commands call the single analyses.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from cdem.bond_states import MODES
from cdem.errors import CdemError
from cdem.io import output_dir, output_root, root_for, write_npz, write_text
from cdem.paths import safe_name

from . import crack_plots
from .apertures import ApertureTracker
from .cracks import rosette, rosette_peaks, trace_angle, write_catalogue, write_table
from .energy import budget_summary, energy_budget, has_budget, plot_budget
from .fragments import bond_break_steps, fragment_stats, id_lookup
from .run_folder import RunFolder
from .spheres import Sphere, coordination, porosity_inside, sphere_strain, sphere_stress
from .vtk_export import VtkSeries

COMPONENTS = (("xx", 0, 0), ("yy", 1, 1), ("zz", 2, 2), ("xy", 0, 1), ("xz", 0, 2), ("yz", 1, 2))


def cracks_at(run: RunFolder, step: int) -> pd.DataFrame:
    c = run.cracks
    return c[c["step"] <= step]


STATE_WORDS = ("initial", "peak", "end", "final")
PLANES = ("xz", "xy", "yz")


def check_states(states: list[str]) -> list[str]:
    """Load states as ``step_of`` takes them (initial, peak, end, final or a step number), checked before
    any of them names an output folder."""
    for s in states:
        if s not in STATE_WORDS and not (s.isascii() and s.isdigit() and len(s) <= 12):
            raise CdemError(f"unknown state {s!r} (use initial, peak, end or a step number)")
    if not states:
        raise CdemError("name at least one state (initial, peak, end or a step number)")
    return states


def crack_analysis(
    run: RunFolder,
    states: list[str],
    plane: str = "xz",
    bin_deg: float = 10.0,
    weighted: bool = False,
    out: Path | None = None,
) -> dict[str, Any]:
    """Catalogue (cracks.csv, cracks.parquet), rosettes and a stereonet at the given load states, written into
    ``out`` (default the run folder, where the report puts them)."""
    check_states(states)
    if plane not in PLANES:
        raise CdemError(f"plane {plane!r}: use one of {', '.join(PLANES)}")
    with output_root(root_for(run.path, out)):
        return _crack_analysis(run, states, plane, bin_deg, weighted, _out_folder(run, out))


def _crack_analysis(
    run: RunFolder, states: list[str], plane: str, bin_deg: float, weighted: bool, out: Path
) -> dict[str, Any]:
    write_catalogue(run.catalogue, out)
    by_state = {s: cracks_at(run, run.step_of(s)) for s in states}
    suffix = "_area" if weighted else ""
    hist = crack_plots.plot_rosettes(
        by_state, plane, bin_deg, out / f"rosette_{plane}{suffix}.png", weighted, run.case.meta.name
    )
    last = states[-1]
    crack_plots.plot_stereonet(
        by_state[last],
        out / "stereonet.png",
        f"{run.case.meta.name}: poles of {len(by_state[last])} crack planes at {last}\n(lower hemisphere, equal area)",
    )
    peaks = {s: rosette_peaks(*hist[s], n=4) for s in states}
    return {
        "plane": plane,
        "bin_deg": bin_deg,
        "weighted": weighted,
        "states": states,
        "n_cracks": {s: int(len(by_state[s])) for s in states},
        "rosette_peaks_deg": peaks,
    }


def default_spheres(run: RunFolder) -> list[Sphere]:
    """The case's spheres, or one at the specimen's centre (radius 0.4 x its smallest half size)."""
    if run.case.spheres:
        return [Sphere(tuple(s.centre), s.radius, s.name or f"sphere{i + 1}") for i, s in enumerate(run.case.spheres)]
    half = [h for h in run.case.specimen.half_extents() if h > 0]
    return [Sphere((0.0, 0.0, 0.0), 0.4 * min(half), "centre")]


def _interp(run: RunFolder, step: int, column: str) -> float:
    h = run.history
    return float(np.interp(step, h["step"], h[column]))


def sphere_row(run: RunFolder, sphere: Sphere, step: int, label: str, frame: pd.DataFrame) -> dict[str, Any]:
    """Stress, strain, porosity and coordination inside the sphere in one frame."""
    x = frame[["x", "y", "z"]].to_numpy()
    sig = sphere_stress(sphere, frame)
    eps = sphere_strain(sphere, run.initial, frame)
    row: dict[str, Any] = {"step": step, "label": label}
    for c in (run.travel_key, run.load_key):
        row[c] = _interp(run, step, c)
    for name, i, j in COMPONENTS:
        row[f"stress_{name}_Pa"] = float(sig[i, j])
        row[f"strain_{name}"] = float(eps[i, j])
    row["porosity"] = porosity_inside(sphere, x, frame["radius"].to_numpy())
    row.update(coordination(frame, sphere.inside(x)))
    return row


def sphere_series(run: RunFolder, sphere: Sphere) -> pd.DataFrame:
    """The sphere's row at every frame (one frame in memory at a time)."""
    return pd.DataFrame([sphere_row(run, sphere, ref.step, ref.label, f.data) for ref, f in run.iter_frames()])


def _out_folder(run: RunFolder, out: Path | None) -> Path:
    """Where an analysis writes: ``out`` (made if need be, checked by ``cdem.io.output_dir``), or the run folder."""
    return run.path if out is None else output_dir(out)


def _sphere_outputs(run: RunFolder, sphere: Sphere, series: pd.DataFrame, out: Path | None = None) -> dict[str, Any]:
    safe_name(sphere.name, "sphere name")
    out = _out_folder(run, out)
    write_text(out / f"sphere_{sphere.name}.csv", series.to_csv(index=False))
    crack_plots.plot_sphere_series(
        series,
        run.travel_key,
        out / f"sphere_{sphere.name}.png",
        f"{run.case.meta.name}: measurement sphere '{sphere.name}': centre "
        f"{tuple(round(c, 4) for c in sphere.centre)} m, "
        f"radius {sphere.radius:g} m",
        specimen_porosity=run.specimen_report.get("porosity"),
    )
    peak = series[series["label"] == "peak"]
    at = peak.iloc[0] if len(peak) else series.iloc[int(np.argmax(series[run.load_key].to_numpy()))]
    return {
        "centre_m": list(sphere.centre),
        "radius_m": sphere.radius,
        "step": int(at["step"]),
        **{f"stress_{n}_Pa": float(at[f"stress_{n}_Pa"]) for n, _, _ in COMPONENTS},
        "porosity": float(at["porosity"]),
    }


def sphere_analysis(run: RunFolder, spheres: list[Sphere], out: Path | None = None) -> dict[str, Any]:
    """Each measurement sphere's history (sphere_<name>.csv and .png, into ``out``, default the run folder)
    and its state at the peak."""
    for s in spheres:
        safe_name(s.name, "sphere name")
    with output_root(root_for(run.path, out)):
        return {s.name: _sphere_outputs(run, s, sphere_series(run, s), out) for s in spheres}


def structure_row(
    run: RunFolder,
    step: int,
    label: str,
    frame: pd.DataFrame,
    intact: np.ndarray,
    volumes: np.ndarray,
    lookup: np.ndarray,
) -> dict[str, Any]:
    row: dict[str, Any] = {"step": step, "label": label, run.travel_key: _interp(run, step, run.travel_key)}
    row.update(coordination(frame))
    row.update(fragment_stats(run.initial["id"].to_numpy(), volumes, intact, lookup))
    return row


def state_frames(run: RunFolder, states: list[str]) -> dict[str, int]:
    """Step of the frame that represents each state: the latest frame at or before the state's step."""
    steps = sorted({r.step for r in run.frames})
    return {s: max((k for k in steps if k <= run.step_of(s)), default=steps[0]) for s in states}


def density_analysis(run: RunFolder, cell: float | None = None) -> dict[str, Any]:
    """Crack density map (cracks per m^3) on cubic cells, default two of the largest particle diameters."""
    ini = run.initial
    lo = (ini[["x", "y", "z"]].to_numpy() - ini["radius"].to_numpy()[:, None]).min(axis=0)
    hi = (ini[["x", "y", "z"]].to_numpy() + ini["radius"].to_numpy()[:, None]).max(axis=0)
    cell = cell or 2.0 * 2.0 * float(ini["radius"].max())
    dens, edges = crack_plots.crack_density(run.cracks, lo, hi, cell)
    solid = crack_plots.solid_fraction_cells(
        ini[["x", "y", "z"]].to_numpy(), 4.0 / 3.0 * np.pi * ini["radius"].to_numpy() ** 3, edges
    )
    crack_plots.plot_density_slices(dens, edges, run.path / "crack_density.png", solid, run.case.meta.name)
    write_npz(run.path / "crack_density.npz", density_per_m3=dens, x_edges=edges[0], y_edges=edges[1], z_edges=edges[2])
    i = np.unravel_index(int(np.argmax(dens)), dens.shape)
    out = {
        "crack_density_cell_m": cell,
        "crack_density_max_per_m3": float(dens.max()),
        "crack_density_max_at_m": [float(0.5 * (edges[k][i[k]] + edges[k][i[k] + 1])) for k in range(3)],
    }
    out.update(localization_analysis(run, lo, hi))
    return out


def localization_analysis(run: RunFolder, lo: np.ndarray, hi: np.ndarray) -> dict[str, Any]:
    """Share of the solid volume holding half the breaks, at the peak and at the end, on cells of
    1/8 of the specimen's smallest side; beside each, the same measure for as many breaks placed at
    random particles (probability by volume, seed 0): what damage spread evenly would give."""
    ini = run.initial
    centres = ini[["x", "y", "z"]].to_numpy()
    volumes = 4.0 / 3.0 * np.pi * ini["radius"].to_numpy() ** 3
    cell = float((hi - lo).min()) / 8.0
    cracks = run.cracks
    rng = np.random.default_rng(0)
    out: dict[str, Any] = {"localization_cell_m": cell}
    for state in ("peak", "end"):
        sel = cracks["step"].to_numpy() <= run.step_of(state)
        breaks = cracks.loc[sel, ["x", "y", "z"]].to_numpy()
        even = centres[rng.choice(len(centres), size=len(breaks), p=volumes / volumes.sum())]
        out[f"half_breaks_volume_share_{state}"] = crack_plots.half_breaks_volume_share(
            breaks, centres, volumes, lo, hi, cell
        )
        out[f"half_breaks_volume_share_even_{state}"] = crack_plots.half_breaks_volume_share(
            even, centres, volumes, lo, hi, cell
        )
    return out


def energy_analysis(run: RunFolder) -> dict[str, Any]:
    """energy.csv, energy_budget.png and the summary entries; nothing for runs without the budget columns."""
    if not has_budget(run.history):
        return {}
    b = energy_budget(run.history, run.cracks, run.timestep)
    write_text(run.path / "energy.csv", b.to_csv(index=False))
    plot_budget(b, run.travel_key, run.path / "energy_budget.png", run.case.meta.name)
    return budget_summary(b, run.step_of("peak"))


def analyse_run(
    folder: str | Path, plane: str = "xz", vtk: bool = True, run: RunFolder | None = None
) -> dict[str, Any]:
    """Every analysis of a run folder in one pass over its frames; returns the summary.json additions.
    ``run``: the folder already open (what it has read is not read again)."""
    run = run if run is not None else RunFolder(folder)
    with output_root(run.path):
        return _analyse_run(run, plane, vtk)


def _analyse_run(run: RunFolder, plane: str, vtk: bool) -> dict[str, Any]:
    states = ["peak", "end"]
    spheres = default_spheres(run)
    # the frames first: each is read and checked before any figure is drawn
    sphere_rows, structure, by_state = _frame_pass(run, states, spheres, vtk)
    out = _crack_outputs(run, states, plane)
    out.update(energy_analysis(run))
    out.update(_aperture_outputs(run, by_state, states))
    out["sphere_stress_Pa"] = {s.name: _sphere_outputs(run, s, pd.DataFrame(sphere_rows[s.name])) for s in spheres}
    out.update(_structure_outputs(run, pd.DataFrame(structure)))
    out.update(density_analysis(run))
    return out


def _same_direction(a: list[float], b: list[float], bin_deg: float) -> bool:
    """Whether two rosettes' largest bins (deg, axial: 0 and 180 are one direction) lie within one bin."""
    if not a or not b:
        return not a and not b
    gap = abs(a[0] - b[0]) % 180.0
    return min(gap, 180.0 - gap) <= bin_deg + 1e-9


def _crack_outputs(run: RunFolder, states: list[str], plane: str) -> dict[str, Any]:
    """The crack catalogue and its figures (rosettes, cracks against the load); the counts by failure mode."""
    cr = _crack_analysis(run, states, plane, 10.0, False, run.path)
    by_state = {s: cracks_at(run, run.step_of(s)) for s in states}
    area_peaks = {
        s: rosette_peaks(
            *rosette(
                trace_angle(c[["nx", "ny", "nz"]].to_numpy(), plane) if len(c) else np.empty(0),
                cr["bin_deg"],
                np.pi * c["radius_m"].to_numpy() ** 2,
            ),
            n=4,
        )
        for s, c in by_state.items()
    }
    # the area-weighted rosette is drawn only where it says something the count's does not: a largest bin
    # more than one bin away from the count's at some state
    same = all(_same_direction(cr["rosette_peaks_deg"][s], area_peaks[s], cr["bin_deg"]) for s in states)
    area_png = run.path / f"rosette_{plane}_area.png"
    if same:
        area_png.unlink(missing_ok=True)  # a stale one of an earlier report
    else:
        crack_plots.plot_rosettes(by_state, plane, cr["bin_deg"], area_png, weighted=True, run_name=run.case.meta.name)
    c = run.cracks
    out: dict[str, Any] = {"n_cracks": int(len(c)), "n_microcracks": int(len(run.microcracks))}
    if "mode" in c:
        for mode in (*MODES, "unknown"):
            out[f"n_cracks_{mode}"] = int((c["mode"] == mode).sum())
    out["rosette_plane"] = plane
    out["rosette_peaks_deg"] = cr["rosette_peaks_deg"]
    out["rosette_area_peaks_deg"] = area_peaks
    out["rosette_area_drawn"] = not same
    crack_plots.plot_cracks_vs_load(
        run.history, c, run.travel_key, run.load_key, run.path / "cracks_vs_load.png", run.case.meta.name
    )
    return out


def _frame_pass(run: RunFolder, states: list[str], spheres, vtk: bool):
    """One pass over the frames, one in memory at a time: (measurement-sphere rows by sphere, structure rows,
    the crack apertures at each of ``states``); the VTK series on the way when ``vtk``."""
    at_state = state_frames(run, states)
    tracker = ApertureTracker(run.cracks, run.initial)
    vols = 4.0 / 3.0 * np.pi * run.initial["radius"].to_numpy() ** 3
    sphere_rows: dict[str, list] = {s.name: [] for s in spheres}
    structure, by_state = [], {}
    series = VtkSeries(run) if vtk else None
    bonds, broke_at = bond_break_steps(run.bonds_at_start, run.broken)
    lookup = id_lookup(run.initial["id"].to_numpy())
    for ref, frame in run.iter_frames():
        f = frame.data
        intact = bonds[broke_at > ref.step]
        for s in spheres:
            sphere_rows[s.name].append(sphere_row(run, s, ref.step, ref.label, f))
        structure.append(structure_row(run, ref.step, ref.label, f, intact, vols, lookup))
        ap = tracker.measure(f, ref.step)
        for state, step in at_state.items():
            if step == ref.step and state not in by_state:
                by_state[state] = ap
        if series is not None:
            series.add(ref, f, intact)
    if series is not None:
        series.finish()
    return sphere_rows, structure, by_state


def _aperture_outputs(run: RunFolder, by_state: dict, states: list[str]) -> dict[str, Any]:
    """apertures.png and apertures.csv; the median and 90th percentile aperture (m) at the last state."""
    crack_plots.plot_apertures(by_state, run.cracks, run.path / "apertures.png", run.case.meta.name)
    table = pd.concat([a.assign(state=s) for s, a in by_state.items()], ignore_index=True)
    write_table(table, run.path / "apertures.csv", "csv")
    last = by_state[states[-1]]["aperture_m"]
    return {
        "aperture_median_m": float(last.median()) if len(last) else None,
        "aperture_p90_m": float(last.quantile(0.9)) if len(last) else None,
    }


def _structure_outputs(run: RunFolder, st: pd.DataFrame) -> dict[str, Any]:
    """structure.csv and structure.png; coordination and fragments at the start and the end."""
    write_text(run.path / "structure.csv", st.to_csv(index=False))
    crack_plots.plot_structure_series(st, run.travel_key, run.path / "structure.png", run.case.meta.name)
    return {
        "coordination_initial": float(st["Z_all"].iloc[0]),
        "coordination_end": float(st["Z_all"].iloc[-1]),
        "coordination_bonds_initial": float(st["Z_bonds"].iloc[0]),
        "coordination_bonds_end": float(st["Z_bonds"].iloc[-1]),
        "n_fragments": int(st["n_fragments_multi_particle"].iloc[-1]),
        "largest_fragment_volume_fraction": float(st["largest_fragment_volume_fraction"].iloc[-1]),
        "n_frames": int(len(st)),
    }
