"""The report.md section of the crack and structure analyses, with the dissertation's findings next to ours."""

from __future__ import annotations

# what the dissertation reports for the same pictures (thesis 4.2.4, 4.3.3)
DISSERTATION = {
    "uniaxial_compression": "rosette maxima at 0, 20, 60 and 340 deg in the x-z plane (Figure 50); crack opening "
                            "diameters 4.0-5.0 mm",
    "three_point_bending": "rosette maxima at 0, 20 and 180 deg in the x-z plane (Figure 65); zz stress the highest "
                           "in the measurement sphere; crack opening diameters 4.0-5.1 mm",
    "four_point_bending": "no rosette is given for the reinforced beam",
}


def _fmt(v, scale=1.0, digits=3) -> str:
    return "n/a" if v is None else f"{v * scale:.{digits}g}"


def analysis_markdown(s: dict, compare_figures: list[str] = ()) -> str:
    test = s.get("test", "")
    peaks = s.get("rosette_peaks_deg", {})
    lines = ["", "## Cracks and structure", ""]
    lines += [f"- cracks (broken bonds): {s.get('n_cracks')}"
              + (f" ({s['n_cracks_tension']} tension, {s['n_cracks_shear']} shear)" if "n_cracks_tension" in s else
                 " (failure mode not recorded by this bond model: see README)")]
    for state, p in peaks.items():
        lines.append(f"- rosette maxima at {state} ({s.get('rosette_plane', 'xz')} plane, 10 deg bins, axial): crack traces at "
                     + ", ".join(f"{a:g}" for a in p) + " deg, i.e. crack normals at "
                     + ", ".join(f"{(a + 90) % 360:g}" for a in p) + " deg")
    lines.append(f"- dissertation: {DISSERTATION.get(test, 'n/a')}")
    lines.append(f"- aperture at the end (normal opening + tangential slip): median {_fmt(s.get('aperture_median_m'), 1e6)} um, "
                 f"90th percentile {_fmt(s.get('aperture_p90_m'), 1e6)} um")
    lines.append(f"- coordination Z (contacts + bonds): {_fmt(s.get('coordination_initial'))} at the start, "
                 f"{_fmt(s.get('coordination_end'))} at the end; bonds only {_fmt(s.get('coordination_bonds_initial'))} -> "
                 f"{_fmt(s.get('coordination_bonds_end'))}")
    lines.append(f"- fragments of more than one particle at the end: {s.get('n_fragments')}; the largest holds "
                 f"{_fmt(s.get('largest_fragment_volume_fraction'), 100)} % of the volume")
    lines.append(f"- crack density (cells of {_fmt(s.get('crack_density_cell_m'), 1e3)} mm): highest "
                 f"{_fmt(s.get('crack_density_max_per_m3'))} per m^3 at "
                 f"{tuple(round(v * 1e3, 1) for v in s.get('crack_density_max_at_m', []))} mm")
    for name, sp in (s.get("sphere_stress_Pa") or {}).items():
        comps = ", ".join(f"{c} {sp[f'stress_{c}_Pa'] / 1e6:.3g}" for c in ("xx", "yy", "zz", "xy", "xz", "yz"))
        lines.append(f"- measurement sphere '{name}' (centre {tuple(round(c * 1e3, 1) for c in sp['centre_m'])} mm, "
                     f"radius {sp['radius_m'] * 1e3:.1f} mm) at the peak: stress {comps} MPa (compression negative), "
                     f"porosity {sp['porosity']:.3f}")
    lines += ["", f"Frames analysed: {s.get('n_frames')} (dumps/). Tables: cracks.csv / cracks.parquet (one row per crack), "
              "apertures.csv, sphere_<name>.csv, structure.csv, crack_density.npz; VTK series in vtk/ (open the .pvd "
              "files in ParaView).", ""]
    figs = [("cracks_vs_load.png", "load and cumulative cracks"),
            (f"rosette_{s.get('rosette_plane', 'xz')}.png", "rosettes (count)"),
            (f"rosette_{s.get('rosette_plane', 'xz')}_area.png", "rosettes (weighted by crack area)"),
            ("stereonet.png", "crack-plane poles"), ("apertures.png", "apertures and crack sizes"),
            ("crack_density.png", "crack density"), ("structure.png", "coordination and fragments"),
            ("particles_end.png", "particles (colour: broken bonds) and cracks at the end, from the VTK files")]
    figs += [(f"sphere_{n}.png", f"measurement sphere '{n}'") for n in (s.get("sphere_stress_Pa") or {})]
    figs += [(name, f"against the laboratory curve {name[len('compare_'):-4]} (cdem compare)") for name in compare_figures]
    for f, title in figs:
        lines += [f"### {title}", "", f"![{title}]({f})", ""]
    return "\n".join(lines)
