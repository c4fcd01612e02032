"""The parts of a run folder's report: each test's curve plot and report.md section, the banner of an
incomplete run, report.html. ``cdem.report.make_report`` puts them together for the folder's lab test.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from cdem.io import write_text

from .figures import finish as _finish
from .figures import pyplot as _pyplot


def _panels(ncols: int):
    plt = _pyplot()
    fig, axes = plt.subplots(1, ncols, figsize=(6.2 * ncols, 4.4), squeeze=False)
    return plt, fig, axes


def _broken_bonds_axis(ax, x, broken, label: str) -> None:
    """The cumulative broken-bond count on a second y axis of ``ax``, one legend for both."""
    ax2 = ax.twinx()
    ax2.plot(x, broken, color="C3", lw=1.0, label=label)
    ax2.set_ylabel("broken bonds (cumulative)", color="C3")
    h1, l1 = ax.get_legend_handles_labels()
    h2, l2 = ax2.get_legend_handles_labels()
    ax.legend(h1 + h2, l1 + l2, loc="upper left", fontsize=8)


def _against_reference(bx, x, y, label: str, ref_x: float, ref_y: float, peak_y: float, xlabel: str, ylabel: str,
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


def plot_stress_strain(df, summary: dict, path: Path, words: tuple[str, str, str]) -> None:
    """Left: the run at its own scale with the broken-bond count; right: the run against the dissertation.
    ``words``: the test's title, its sign convention and what its ends are ("platens", "grips")."""
    title, sign, ends = words
    ref = summary.get("reference")
    plt, fig, axes = _panels(2 if ref and ref.get("strain_at_peak") else 1)
    ncols = axes.shape[1]
    ax = axes[0, 0]
    ax.plot(df["platen_strain"], df["stress_Pa"] / 1e6, color="C0", label=f"vs {ends[:-1]} strain")
    ax.plot(df["gauge_strain"], df["stress_Pa"] / 1e6, color="C0", ls="--", alpha=0.7, label="vs gauge strain")
    ax.set_xlabel(f"axial strain ({sign})")
    ax.set_ylabel("axial stress (MPa)")
    ax.set_title(f"{summary['case']}: {title}")
    _broken_bonds_axis(ax, df["platen_strain"], df["broken_bonds"], f"broken bonds (vs {ends[:-1]} strain)")
    if ncols == 2:
        cal = summary.get("calibration_check")
        targets = ({"fc": cal["targets"]["fc"] / 1e6, "E": cal["targets"]["E"] / 1e6}
                   if cal and {"fc", "E"} <= set(cal["targets"]) else None)
        _against_reference(axes[0, 1], df["platen_strain"], df["stress_Pa"] / 1e6, "this run (platen strain)",
                           ref["strain_at_peak"], ref["peak_stress_Pa"] / 1e6, summary["peak_stress_Pa"] / 1e6,
                           "axial strain (platens)", "axial stress (MPa)", targets)
    _finish(plt, fig, path)


def _fmt(v, unit="", scale=1.0, digits=4):
    if v is None:
        return "n/a"
    return f"{v / scale:.{digits}g}{unit}"


def report_markdown(summary: dict, specimen: dict, words: tuple[str, str, str]) -> str:
    """report.md of a cylinder's uniaxial test; ``words`` as in ``plot_stress_strain``."""
    s = summary
    title, _, ends = words
    love = ([f"| platen stress vs Love-Weber stress, relative gap | {_fmt(s['love_vs_platen_stress_error_median_prepeak'])} | "
             f"{_fmt(s['love_vs_platen_stress_error_max_prepeak'])} |"] if "love_vs_platen_stress_error_median_prepeak" in s else [])
    lines = [
        f"# {s['case']}: {title}", "",
        "![stress-strain](stress_strain.png)", "",
        "## Result", "",
        "| quantity | value |", "|---|---|",
        f"| peak stress | {_fmt(s['peak_stress_Pa'], ' MPa', 1e6)} |",
        f"| strain at peak ({ends}) | {_fmt(s['strain_at_peak'])} |",
        f"| strain at peak (gauge) | {_fmt(s['gauge_strain_at_peak'])} |",
        f"| secant modulus 0-40 % of peak (gauge) | {_fmt(s['secant_modulus_Pa'], ' GPa', 1e9)} |",
        f"| secant modulus 0-40 % of peak ({ends}) | {_fmt(s['secant_modulus_platen_Pa'], ' GPa', 1e9)} |",
        f"| Poisson's ratio (gauge) | {_fmt(s['poisson_ratio'])} |",
        f"| secant modulus at the peak / at 40 % of it | {_fmt(s.get('peak_to_initial_secant_ratio'))} (C30/37 concrete: about 0.52, EN 1992-1-1 Table 3.1) |",
        f"| first broken bond at strain | {_fmt(s['strain_at_first_break'])} |",
        f"| broken bonds at peak / end | {s['n_broken_at_peak']} / {s['n_broken_end']} of {s['n_bonds']} ({_fmt(100 * s['broken_fraction_at_peak'], ' %', 1, 3)} at the peak) |",
        f"| stop | {s['stop_reason']} (final stress {_fmt(s['final_stress_fraction_of_peak'] * 100, ' %')} of peak) |",
        "",
    ]
    cal = s.get("calibration_check")
    if cal:
        names = {"E": ("E (secant 0-40 %)", " GPa", 1e9), "nu": ("Poisson's ratio", "", 1.0), "fc": ("fc", " MPa", 1e6)}
        d, h = cal["calibration_cylinder_m"]
        lines += ["## Against the calibration targets", "",
                  f"The concrete was calibrated by `cdem calibrate` on a {d * 1e3:.0f} x {h * 1e3:.0f} mm cylinder to these targets "
                  f"(and ft {_fmt(cal['target_ft_Pa'], ' MPa', 1e6)}, reached there as {_fmt(cal['calibrated_ft_Pa'], ' MPa', 1e6)} "
                  "in direct tension).", "",
                  "| quantity | target | calibration cylinder | this run | this run vs target |", "|---|---|---|---|---|"]
        for k, t in cal["targets"].items():
            label, unit, scale = names[k]
            lines.append(f"| {label} | {_fmt(t, unit, scale)} | {_fmt(cal['calibration_cylinder'][k], unit, scale)} | "
                         f"{_fmt(cal['this_run'][k], unit, scale)} | {cal['relative_error'][k]:+.1%} |")
        lines.append("")
    ref = s.get("reference")
    if ref:
        lines += ["## Against the dissertation", "",
                  "| | this run | dissertation | ratio |", "|---|---|---|---|",
                  f"| peak stress | {_fmt(s['peak_stress_Pa'], ' MPa', 1e6)} | {_fmt(ref['peak_stress_Pa'], ' MPa', 1e6)} | {_fmt(ref['peak_stress_ratio'])} |"]
        if ref.get("strain_at_peak"):
            lines.append(f"| strain at peak | {_fmt(s['strain_at_peak'])} | {_fmt(ref['strain_at_peak'])} | {_fmt(ref['strain_at_peak_ratio'])} |")
        gap = (1.0 - ref["peak_stress_ratio"]) * 100.0
        lines += ["", f"Gap in peak stress: {abs(gap):.1f} % {'below' if gap > 0 else 'above'} the dissertation ({ref['source']}).", ""]
    lines += [
        "## Specimen", "",
        "| quantity | value |", "|---|---|",
        f"| particles | {s['n_particles']} (removed floaters {specimen.get('n_removed_floaters', 'n/a')}) |",
        f"| bonds | {s['n_bonds']} ({_fmt(specimen.get('bonds_per_particle'))} per particle) |",
        f"| porosity | {_fmt(s['porosity'])} (target {s['porosity_target']}) |",
        f"| grading: max deviation in passing fraction | {_fmt(s['grading_max_error'])} |",
        f"| locked-in isotropic stress | {_fmt(s['locked_in_stress_Pa'], ' MPa', 1e6)} (limit {_fmt(specimen.get('locked_in_stress_limit_Pa'), ' MPa', 1e6)}) |",
        f"| particles with fewer than {specimen.get('min_partners_rule')} bond partners | {specimen.get('n_under_coordinated')} ({_fmt(100 * specimen.get('fraction_under_coordinated', 0), ' %', 1, 3)}) after growing them by at most {_fmt(100 * specimen.get('max_growth_applied', 0), ' %', 1, 2)} |",
        f"| contact coordination Z | {_fmt(specimen.get('contact_coordination_Z'))} |",
        "",
        "## Quasi-static check", "",
        "| rising branch above 20 % of peak | median | worst row |", "|---|---|---|",
        f"| kinetic energy / platen work (limit {s['kinetic_to_work_limit']} on the median) | {_fmt(s['kinetic_to_work_median_prepeak'])} | {_fmt(s['kinetic_to_work_max_prepeak'])} |",
        f"| {ends} force imbalance abs(top - bottom) / mean | {_fmt(s['platen_force_imbalance_median_prepeak'])} | {_fmt(s['platen_force_imbalance_max_prepeak'])} |",
        *love,
        "",
        f"Quasi-static: **{'yes' if s['quasi_static_ok'] else 'no, lower the loading velocity'}** (decided on the "
        "median: bursts of kinetic energy when bonds break are the material's, not the loading rate's).",
        "",
        "## Run", "",
        f"{s['steps']} steps of {_fmt(s['timestep_s'], ' s')} at {s['platen_velocity_m_per_s']} m/s per {ends[:-1]}, "
        f"{s['ranks']} rank(s), {_fmt(s['wall_time_s'], ' s', 1, 3)} wall time.", "",
    ]
    return "\n".join(lines)


def headline_uniaxial(s: dict) -> str:
    """One line with a uniaxial test's main result."""
    return (f"peak {s['peak_stress_Pa'] / 1e6:.3f} MPa at strain {s['strain_at_peak']:.5f}, "
            f"secant E {s['secant_modulus_Pa'] / 1e9:.2f} GPa, nu {s['poisson_ratio']:.3f}, {s['n_broken_end']} broken bonds")


def headline_brazilian(s: dict) -> str:
    return (f"splitting strength {s['splitting_strength_Pa'] / 1e6:.3f} MPa (peak force {s['peak_force_N'] / 1e3:.2f} kN) "
            f"at diametral strain {s['strain_at_peak']:.5f}, {s['n_broken_end']} broken bonds")


def headline_bar(s: dict) -> str:
    ys = s["yield_stress_Pa"]
    return (f"E {s['young_modulus_Pa'] / 1e9:.1f} GPa, yield {ys / 1e6:.1f} MPa" if ys else
            f"E {s['young_modulus_Pa'] / 1e9:.1f} GPa, no yield reached") + f", peak {s['peak_stress_Pa'] / 1e6:.1f} MPa"


def headline_bending(s: dict) -> str:
    text = (f"peak {s['peak_force_N'] / 1e3:.3f} kN at jack displacement {s['displacement_at_peak_m'] * 1e3:.3f} mm "
            f"(deflection {s['deflection_at_peak_m'] * 1e3:.3f} mm), modulus of rupture {s['modulus_of_rupture_Pa'] / 1e6:.2f} MPa, "
            f"{s['n_broken_end']} broken bonds")
    if "steel_yielded" in s:
        text += f", steel peak {s['steel_peak_stress_Pa'] / 1e6:.0f} MPa ({'yielded' if s['steel_yielded'] else 'elastic'})"
    return text


def plot_force_displacement(df, summary: dict, path: Path) -> None:
    """Left: force vs jack displacement and vs mid-span deflection, with broken bonds; right: against the dissertation."""
    ref = summary.get("reference")
    plt, fig, axes = _panels(2 if ref and ref.get("displacement_at_peak_m") else 1)
    ncols = axes.shape[1]
    ax = axes[0, 0]
    ax.plot(df["jack_disp_m"] * 1e3, df["load_force_N"] / 1e3, color="C0", label="vs jack displacement")
    ax.plot(df["deflection_m"] * 1e3, df["load_force_N"] / 1e3, color="C2", ls="--", label="vs mid-span deflection")
    ax.set_xlabel("displacement (mm)")
    ax.set_ylabel("load (kN)")
    ax.set_title(f"{summary['case']}: {summary['test'].replace('_', ' ')}")
    _broken_bonds_axis(ax, df["jack_disp_m"] * 1e3, df["broken_bonds"], "broken bonds (jack)")
    if ncols == 2:
        _against_reference(axes[0, 1], df["jack_disp_m"] * 1e3, df["load_force_N"] / 1e3, "this run (jack)",
                           ref["displacement_at_peak_m"] * 1e3, ref["peak_force_N"] / 1e3, summary["peak_force_N"] / 1e3,
                           "jack displacement (mm)", "load (kN)")
    _finish(plt, fig, path)


def plot_bar_tension(df, summary: dict, path: Path) -> None:
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6.2, 4.4))
    ax.plot(df["bar_strain"] * 100, df["bar_stress_Pa"] / 1e6, color="C0", label="this run (gauge)")
    ax.axhline(summary["yield_strength_input_Pa"] / 1e6, color="k", ls=":", lw=1, label="input yield strength")
    eps = df["bar_strain"].to_numpy()
    ax.plot(eps * 100, summary["young_modulus_input_Pa"] * eps / 1e6, color="k", ls="--", lw=0.8, label="input E")
    ax.set_ylim(0, 1.3 * max(summary["peak_stress_Pa"], summary["yield_strength_input_Pa"]) / 1e6)
    ax.set_xlabel("bar strain (%)")
    ax.set_ylabel("bar stress (MPa)")
    ax.set_title(f"{summary['case']}: bar tension")
    ax.legend(loc="lower right", fontsize=8)
    _finish(plt, fig, path)


def plot_brazilian(df, summary: dict, path: Path) -> None:
    """Splitting stress 2P/(pi l D) against the diametral strain, with the broken-bond count."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6.2, 4.4))
    ax.plot(df["platen_strain"], df["stress_Pa"] / 1e6, color="C0", label="splitting stress 2P/(pi l D)")
    ax.set_xlabel("diametral strain (2 x platen displacement / D)")
    ax.set_ylabel("splitting stress (MPa)")
    ax.set_title(f"{summary['case']}: Brazilian splitting")
    bx = ax.twinx()
    bx.plot(df["platen_strain"], df["broken_bonds"], color="C3", lw=0.8, alpha=0.7)
    bx.set_ylabel("broken bonds", color="C3")
    ax.legend(loc="upper left", fontsize=8)
    _finish(plt, fig, path)


def report_markdown_brazilian(s: dict) -> str:
    lines = [
        f"# {s['case']}: Brazilian splitting", "", "![splitting stress](stress_strain.png)", "",
        "| quantity | value |", "|---|---|",
        f"| splitting tensile strength ft,sp = 2 P / (pi l D) | {_fmt(s['splitting_strength_Pa'], ' MPa', 1e6)} |",
        f"| peak force P | {_fmt(s['peak_force_N'], ' kN', 1e3)} (D {_fmt(s['diameter_m'], ' m')}, l {_fmt(s['thickness_m'], ' m')}) |",
        f"| diametral strain at peak | {_fmt(s['strain_at_peak'])} |",
        f"| broken bonds at peak / end | {s['n_broken_at_peak']} / {s['n_broken_end']} |",
        f"| softened after the peak | {'yes' if s['softened'] else 'no'} (last {_fmt(s['final_stress_fraction_of_peak'])} of the peak) |",
        f"| kinetic / platen work before the peak (median) | {_fmt(s['kinetic_to_work_median_prepeak'])} "
        f"({'quasi-static' if s['quasi_static_ok'] else 'NOT quasi-static'}) |",
        "",
        f"{s['steps']} steps of {_fmt(s['timestep_s'], ' s')} at {s['platen_velocity_m_per_s']} m/s per platen, "
        f"{s['ranks']} rank(s), {_fmt(s['wall_time_s'], ' s', 1, 3)} wall time.", "",
    ]
    return "\n".join(lines)


def hand_calculation_markdown(s: dict) -> list[str]:
    """The engineer's cross-check: DEM beside what hand calculation predicts from the same concrete."""
    h = s.get("hand_calculation")
    if not h:
        return []
    c, r = h["concrete"], h["dem_over_hand"]

    def row(label, dem, hand, ratio, unit, scale):
        dem_text = _fmt(dem, unit, scale) if dem is not None else "none"
        return f"| {label} | {dem_text} | {_fmt(hand, unit, scale)} | {_fmt(ratio) if ratio is not None else ''} |"

    lines = ["## Against hand calculation", "",
             f"Concrete: E {_fmt(c['E_Pa'], ' GPa', 1e9)}, nu {_fmt(c['nu'])}, fc {_fmt(c['fc_Pa'], ' MPa', 1e6)}, "
             f"ft {_fmt(c['ft_Pa'], ' MPa', 1e6)} ({c['source']}). Method: {h['method']}.", "",
             "| quantity | DEM | hand calculation | DEM / hand |", "|---|---|---|---|",
             row("mid-span stiffness (Timoshenko, with shear)", s.get("initial_stiffness_N_per_m"), h["stiffness_N_per_m"],
                 r.get("stiffness"), " kN/mm", 1e6),
             f"| of which bending alone | | {_fmt(h['stiffness_bending_only_N_per_m'], ' kN/mm', 1e6)} | |",
             row("cracking load (bottom fibre at ft; DEM: first concrete bond broken in the tension zone away from the rollers)",
                 s.get("cracking_force_N"), h["cracking_force_N"], r.get("cracking_force"), " kN", 1e3),
             row(f"cracking load with the flexural size effect (EN 1992-1-1 eq. 3.23: {_fmt(h['flexural_tensile_strength_Pa'], ' MPa', 1e6)})",
                 s.get("cracking_force_N"), h["cracking_force_size_effect_N"], r.get("cracking_force_size_effect"), " kN", 1e3)]
    if "yield_force_N" in h:
        lines += [row("first yield of the bottom bars (cracked elastic section)", s.get("steel_yield_force_N"), h["yield_force_N"],
                      r.get("yield_force"), " kN", 1e3),
                  row("mid-span deflection at first yield (Branson's effective inertia)", s.get("steel_yield_deflection_m"),
                      h["yield_deflection_m"], r.get("yield_deflection"), " mm", 1e-3),
                  row("ultimate load (rectangular stress block) vs the DEM peak", s.get("peak_force_N"), h["ultimate_force_N"],
                      r.get("peak_force_over_ultimate"), " kN", 1e3),
                  "",
                  f"Section: cracked neutral axis {_fmt(h['cracked_neutral_axis_m'], ' mm', 1e-3)}, at first yield the top fibre "
                  f"at {_fmt(h['concrete_stress_at_yield_Pa'], ' MPa', 1e6)} (elastic; fc {_fmt(c['fc_Pa'], ' MPa', 1e6)}); "
                  f"ultimate neutral axis {_fmt(h['ultimate_neutral_axis_m'], ' mm', 1e-3)}, bottom bars at strain "
                  f"{_fmt(h['ultimate_bottom_steel_strain'])}: {'under' if h['under_reinforced'] else 'over'}-reinforced "
                  f"(the bars {'yield' if h['under_reinforced'] else 'do not yield'} before the concrete crushes)."]
    else:
        lines.append(row("peak load vs the cracking load (a plain beam fails as it cracks)", s.get("peak_force_N"),
                         h["cracking_force_N"], r.get("peak_force_over_cracking"), " kN", 1e3))
    return lines + [""]


def report_markdown_bending(s: dict, specimen: dict) -> str:
    lines = [
        f"# {s['case']}: {s['test'].replace('_', ' ')}", "",
        "![force-displacement](force_displacement.png)", "",
        "## Result", "",
        "| quantity | value |", "|---|---|",
        f"| peak force | {_fmt(s['peak_force_N'], ' kN', 1e3)} |",
        f"| jack displacement at peak | {_fmt(s['displacement_at_peak_m'], ' mm', 1e-3)} |",
        f"| mid-span deflection at peak (relative to the supports) | {_fmt(s['deflection_at_peak_m'], ' mm', 1e-3)} |",
        f"| modulus of rupture | {_fmt(s['modulus_of_rupture_Pa'], ' MPa', 1e6)} (span {_fmt(s['span_m'], ' m')}, b {_fmt(s['width_m'], ' m')}, d {_fmt(s['depth_m'], ' m')}) |",
        f"| initial stiffness 10-40 % of peak (deflection / jack) | {_fmt(s['initial_stiffness_N_per_m'], ' kN/mm', 1e6)} / {_fmt(s['initial_stiffness_jack_N_per_m'], ' kN/mm', 1e6)} |",
        f"| first broken bond at jack displacement | {_fmt(s['displacement_at_first_break_m'], ' mm', 1e-3) if s['displacement_at_first_break_m'] is not None else 'none'} |",
        f"| broken bonds at peak / end | {s['n_broken_at_peak']} / {s['n_broken_end']} of {s['n_bonds']} |",
        f"| of which in the rollers' contact zones (local crushing) | {s.get('n_broken_bearing_at_peak')} / {s.get('n_broken_bearing_end')} |",
        f"| first cracks away from the rollers (median of the first 10) | x {_fmt(s.get('first_cracks_x_m'), ' m')}, z {_fmt(s.get('first_cracks_z_m'), ' m')} |",
        f"| stop | {s['stop_reason']} (final force {_fmt(s['final_force_fraction_of_peak'] * 100, ' %')} of peak) |",
        "",
    ]
    if "steel_yielded" in s:
        when = (f"at {_fmt(s.get('steel_yield_force_N'), ' kN', 1e3)}, jack displacement {_fmt(s['steel_yield_displacement_m'], ' mm', 1e-3)}, "
                f"mid-span deflection {_fmt(s.get('steel_yield_deflection_m'), ' mm', 1e-3)}, x = {_fmt(s['steel_yield_x_m'], ' m')}"
                if s["steel_yielded"] else "no")
        lines += ["## Steel", "", "| quantity | value |", "|---|---|",
                  f"| largest axial tensile stress (engine bond forces) | {_fmt(s['steel_peak_stress_Pa'], ' MPa', 1e6)} (yield strength {_fmt(s['steel_yield_strength_Pa'], ' MPa', 1e6)}) |",
                  f"| axial stress at peak force | {_fmt(s['steel_stress_at_peak_force_Pa'], ' MPa', 1e6)} |",
                  f"| bars yielded | {when} |",
                  f"| lowest load from first yield to the first bar fracture (or the end): the plateau | "
                  f"{_fmt(s.get('steel_plateau_min_force_N'), ' kN', 1e3)} |",
                  "| first bar fracture (a bar bond at steel.fracture_strain) | "
                  + (f"at jack displacement {_fmt(s['steel_fracture_displacement_m'], ' mm', 1e-3)}, "
                     f"after {_fmt(s['steel_fracture_force_N'], ' kN', 1e3)}" if s.get("steel_fractured") else "none")
                  + " |",
                  f"| bar bonds past the yield strain at the end | {s['steel_bonds_yielded_end']} |", ""]
    lines += hand_calculation_markdown(s)
    ref = s.get("reference")
    if ref:
        lines += ["## Against the dissertation", "",
                  "| | this run | dissertation | ratio |", "|---|---|---|---|",
                  f"| peak force | {_fmt(s['peak_force_N'], ' kN', 1e3)} | {_fmt(ref['peak_force_N'], ' kN', 1e3)} | {_fmt(ref['peak_force_ratio'])} |"]
        if ref.get("displacement_at_peak_m"):
            lines.append(f"| jack displacement at peak | {_fmt(s['displacement_at_peak_m'], ' mm', 1e-3)} | "
                         f"{_fmt(ref['displacement_at_peak_m'], ' mm', 1e-3)} | {_fmt(ref['displacement_at_peak_ratio'])} |")
        lines += ["", f"Source: {ref['source']}.", ""]
    wb = s.get("weight_balance_error_at_hold_end")
    lines += [
        "## Specimen", "",
        "| quantity | value |", "|---|---|",
        f"| particles | {s['n_particles']} concrete, {s['n_steel']} steel |",
        f"| bonds | {s['n_bonds']} ({', '.join(f'{v} {k}' for k, v in specimen.get('n_bonds_by_kind', {}).items() if v)}) |",
        f"| porosity | {_fmt(s['porosity'])} (target {s['porosity_target']}) |",
        f"| grading: max deviation in passing fraction | {_fmt(s['grading_max_error'])} |",
        f"| locked-in isotropic stress | {_fmt(s['locked_in_stress_Pa'], ' MPa', 1e6)} |",
        "",
        "## Checks", "",
        "| check | median | worst row |", "|---|---|---|",
        f"| force balance abs(supports - load - weight) / (load + weight), above 20 % of peak | {_fmt(s['force_balance_error'])} | {_fmt(s['force_balance_error_max'])} |",
        f"| of which: net force of local damping / (load + weight) | {_fmt(s.get('force_balance_damping_share'))} | |",
        f"| of which: specimen inertia (sum of all particle forces) / (load + weight) | {_fmt(s.get('force_balance_inertia_share'))} | |",
        f"| kinetic energy / boundary work (limit {s['kinetic_to_work_limit']} on the median) | {_fmt(s['kinetic_to_work_median_prepeak'])} | {_fmt(s['kinetic_to_work_max_prepeak'])} |",
        "",
        f"Weight {_fmt(s['weight_N'], ' N')} (gravity {'on' if s['gravity'] else 'off'})"
        + (f"; at the end of the hold the supports carry it to within {_fmt(100 * wb, ' %', 1, 3)}." if wb is not None else "."),
        f"Quasi-static: **{'yes' if s['quasi_static_ok'] else 'no, lower loading.roller_velocity'}**.", "",
        "## Run", "",
        f"{s['steps']} steps of {_fmt(s['timestep_s'], ' s')} at {s['roller_velocity_m_per_s']} m/s, "
        f"{s['ranks']} rank(s), {_fmt(s['wall_time_s'], ' s', 1, 3)} wall time.", "",
    ]
    return "\n".join(lines)


def report_markdown_bar(s: dict) -> str:
    lines = [
        f"# {s['case']}: bar tension", "", "![stress-strain](stress_strain.png)", "",
        "| quantity | this run | input | error |", "|---|---|---|---|",
        f"| Young's modulus (10-50 % of peak) | {_fmt(s['young_modulus_Pa'], ' GPa', 1e9)} | {_fmt(s['young_modulus_input_Pa'], ' GPa', 1e9)} | {_fmt(100 * s['young_modulus_error'], ' %', 1, 3)} |",
        f"| yield stress (0.2 % offset) | {_fmt(s['yield_stress_Pa'], ' MPa', 1e6)} | {_fmt(s['yield_strength_input_Pa'], ' MPa', 1e6)} | "
        f"{_fmt(100 * s['yield_stress_error'], ' %', 1, 3) if s['yield_stress_error'] is not None else 'n/a'} |",
        "",
        f"Plateau: mean {_fmt(s['plateau_stress_mean_Pa'], ' MPa', 1e6)}, spread {_fmt(s['plateau_stress_spread'])} of the mean "
        f"over strains {s['plateau_strain_range']}. {s['n_broken_end']} bonds broken.", "",
        f"{s['steps']} steps of {_fmt(s['timestep_s'], ' s')}, grips at {s['grip_velocity_m_per_s']} m/s each, "
        f"{_fmt(s['wall_time_s'], ' s', 1, 3)} wall time.", "",
    ]
    return "\n".join(lines)


def incomplete_banner(status: str, last_step: int) -> str:
    """The line at the top of report.md of a run that did not finish ('' for a complete run)."""
    if status == "complete":
        return ""
    what = {"interrupted": "was interrupted", "running": "is still running", "failed": "failed"}.get(status, f"has status '{status}'")
    return (f"> **Incomplete run**: this run {what} at step {last_step}; every number below describes the loading "
            "up to that step only. `cdem run ... --resume` continues it.\n\n")


def _history_timestep(df) -> float | None:
    """s: the time step the history's rows were written at (a run that ended before its summary)."""
    steps, times = df["step"].diff().to_numpy()[1:], df["time_s"].diff().to_numpy()[1:]
    ok = steps > 0
    return float(np.median(times[ok] / steps[ok])) if ok.any() else None


def write_html(md_path: Path, html_path: Path) -> None:
    """report.html from report.md (figures referenced by their file names in the same folder)."""
    import markdown  # noqa: PLC0415

    body = markdown.markdown(md_path.read_text(), extensions=["tables"])
    page = ("<!DOCTYPE html>\n<html><head><meta charset='utf-8'><title>" + md_path.parent.name + "</title>"
            "<style>body{font-family:sans-serif;max-width:70em;margin:auto}img{max-width:100%}"
            "table{border-collapse:collapse}td,th{border:1px solid #999;padding:2px 6px}</style></head><body>\n"
            + body + "\n</body></html>\n")
    write_text(html_path, page)
