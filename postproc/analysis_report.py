"""The report.md section of the crack and structure analyses, with the dissertation's findings next to ours."""

from __future__ import annotations

from pathlib import Path

from .energy import DISSIPATED, LABELS, STORED


def _fmt(v, scale=1.0, digits=3) -> str:
    return "n/a" if v is None else f"{v * scale:.{digits}g}"


def energy_lines(s: dict, findings: dict[str, str] | None = None) -> list[str]:
    """The energy budget at the peak and at the end, with the closure error; ``findings["energy"]``: what
    the dissertation reports for the same test."""
    b = s.get("energy_budget_J")
    if not b:
        return []

    def part(names, when):
        # the steel's terms only where the run has steel (and older summaries lack them)
        shown = [c for c in names if c in b and (not c.startswith("steel_") or any(b[c].values()))]
        return ", ".join(f"{LABELS[c]} {b[c][when] * 1e3:.3g}" for c in shown)

    out = []
    for when in ("peak", "end"):
        out.append(
            f"- energy at the {when} (mJ, since the start of loading): work in {b['work_in_J'][when] * 1e3:.3g} "
            f"(load cell: {b['work_boundary_J'][when] * 1e3:.3g}); stored: {part(STORED, when)}; "
            f"dissipated: {part(DISSIPATED, when)}"
        )
    out.append(
        f"- energy closure error |W - (stored + dissipated)| / W: {_fmt(s.get('energy_closure_error_at_peak'), 100)} % "
        f"at the peak, {_fmt(s.get('energy_closure_error'), 100)} % at the end (energy.csv; the dissertation gives "
        f"{(findings or {}).get('energy', 'n/a')})"
    )
    return out


def analysis_markdown(s: dict, compare_figures: list[str] = (), findings: dict[str, str] | None = None) -> str:
    """The section itself; ``findings``: the dissertation's findings for the same test ("rosette", "energy";
    cdem.labtests)."""
    findings = findings or {}
    peaks = s.get("rosette_peaks_deg", {})
    lines = ["", "## Cracks and structure", ""]
    modes = [m for m in ("tension", "shear", "bending", "twisting", "unknown") if f"n_cracks_{m}" in s]
    lines += [
        f"- cracks (broken bonds): {s.get('n_cracks')}"
        + (
            " (" + ", ".join(f"{s[f'n_cracks_{m}']} {m}" for m in modes) + "; the largest term of the breakage "
            "criterion in the bond's last state)"
            if modes
            else " (failure mode not recorded: see docs/method/cracks.md)"
        )
    ]
    for state, p in peaks.items():
        lines.append(
            f"- rosette maxima at {state} ({s.get('rosette_plane', 'xz')} plane, 10 deg bins, axial): crack traces at "
            + ", ".join(f"{a:g}" for a in p)
            + " deg, i.e. crack normals at "
            + ", ".join(f"{(a + 90) % 360:g}" for a in p)
            + " deg"
        )
    if s.get("rosette_area_drawn") is False:
        lines.append(
            "- weighted by crack area, the rosette's largest bins lie where the count's do (within one bin): "
            "it is not drawn"
        )
    lines.append(f"- dissertation: {findings.get('rosette', 'n/a')}")
    lines.append(
        f"- aperture at the end (normal opening + tangential slip): median {_fmt(s.get('aperture_median_m'), 1e6)} um, "
        f"90th percentile {_fmt(s.get('aperture_p90_m'), 1e6)} um"
    )
    lines.append(
        f"- coordination Z (contacts + bonds): {_fmt(s.get('coordination_initial'))} at the start, "
        f"{_fmt(s.get('coordination_end'))} at the end; bonds only {_fmt(s.get('coordination_bonds_initial'))} -> "
        f"{_fmt(s.get('coordination_bonds_end'))}"
    )
    lines.append(
        f"- fragments of more than one particle at the end: {s.get('n_fragments')}; the largest holds "
        f"{_fmt(s.get('largest_fragment_volume_fraction'), 100)} % of the volume"
    )
    if "half_breaks_volume_share_end" in s:
        lines.append(
            f"- localization (cells of {_fmt(s.get('localization_cell_m'), 1e3)} mm): half of the breaks lie in "
            f"{_fmt(100 * s['half_breaks_volume_share_peak'])} % of the solid volume at the peak and "
            f"{_fmt(100 * s['half_breaks_volume_share_end'])} % at the end (breaks spread evenly: "
            f"{_fmt(100 * s['half_breaks_volume_share_even_peak'])} % and "
            f"{_fmt(100 * s['half_breaks_volume_share_even_end'])} %)"
        )
    lines.append(
        f"- crack density (cells of {_fmt(s.get('crack_density_cell_m'), 1e3)} mm): highest "
        f"{_fmt(s.get('crack_density_max_per_m3'))} per m^3 at "
        f"{tuple(round(v * 1e3, 1) for v in s.get('crack_density_max_at_m', []))} mm"
    )
    for name, sp in (s.get("sphere_stress_Pa") or {}).items():
        comps = ", ".join(f"{c} {-sp[f'stress_{c}_Pa'] / 1e6:.3g}" for c in ("xx", "yy", "zz", "xy", "xz", "yz"))
        lines.append(
            f"- measurement sphere '{name}' (centre {tuple(round(c * 1e3, 1) for c in sp['centre_m'])} mm, "
            f"radius {sp['radius_m'] * 1e3:.1f} mm) at the peak: stress {comps} MPa (compression positive), "
            f"porosity {sp['porosity']:.3f}"
        )
    lines += energy_lines(s, findings)
    lines += [
        "",
        f"Frames analysed: {s.get('n_frames')} (dumps/). Tables: cracks.csv / cracks.parquet (one row per crack), "
        "apertures.csv, sphere_<name>.csv, structure.csv, crack_density.npz; VTK series in vtk/ (in ParaView: "
        "`paraview --script=open_in_paraview.py` from vtk/).",
        "",
    ]
    figs = [
        ("cracks_vs_load.png", "load and cumulative cracks"),
        (f"rosette_{s.get('rosette_plane', 'xz')}.png", "rosettes (count)"),
        *(
            [(f"rosette_{s.get('rosette_plane', 'xz')}_area.png", "rosettes (weighted by crack area)")]
            if s.get("rosette_area_drawn", True)
            else []
        ),
        ("stereonet.png", "crack-plane poles"),
        ("apertures.png", "apertures and crack sizes"),
        ("crack_density.png", "crack density"),
        ("structure.png", "coordination and fragments"),
        *([("energy_budget.png", "energy budget")] if "energy_budget_J" in s else []),
        *(
            [
                (
                    "particles_end.png",
                    "a section through the mid-plane at the end: the particles it cuts (colour: their broken bonds) "
                    "and the traces of the cracks near it (colour: failure mode); `cdem vtk` has the 3-D view",
                )
            ]
            if s.get("particles_picture", "particles_end.png")
            else []
        ),
    ]
    figs += [(f"sphere_{n}.png", f"measurement sphere '{n}'") for n in (s.get("sphere_stress_Pa") or {})]
    figs += [
        (name, f"against the laboratory curve {Path(name).stem[len('compare_') :]} (cdem compare)")
        for name in compare_figures
    ]
    for f, title in figs:
        lines += [f"### {title}", "", f"![{title}]({f})", ""]
    return "\n".join(lines)
