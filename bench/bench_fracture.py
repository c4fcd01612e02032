"""The fracture bands of the calibrated concrete, read from committed results: prints one table (band,
value, verdict) and writes bench/results/fracture.md.

    .venv/bin/python bench/bench_fracture.py [--validation validation/fracture] [--record RECORD]
        [--out bench/results/fracture.md]

Every value comes from a summary.json of a run (validation/fracture/<name>.summary.json) or a calibration record;
a band whose run is not there reads "not measured". The references are EN 1992-1-1 (Table 3.1, eqs. 3.14
and 3.23) and fib Model Code 2010 (eqs. 5.1-8 and 5.1-9), computed by cdem.postproc.design_codes.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from cdem.errors import CdemError
from cdem.postproc.cohesive_hinge import flexural_ratio
from cdem.postproc.design_codes import mc2010_flexural_ratio, mc2010_fracture_energy
from cdem.postproc.size_effect import read_member, size_effect

ROOT = Path(__file__).resolve().parent.parent
# which committed result measures what (validation/fracture/<name>.summary.json)
COMPRESSION = "fracture_ucs_rve_cohesive"  # the calibration cylinder in compression, softening bonds
BEAMS = {0.075: "fracture_3pb_75_cohesive", 0.1: "fracture_3pb_100_cohesive", 0.15: "fracture_3pb_150_cohesive"}
NOTCHED = ("fracture_3pbn_75_cohesive", "fracture_3pbn_75_cohesive_cmod")  # run to 0.6 mm of CMOD: G_F, the tail
SIZE_SERIES = ("fracture_3pbn_75_size", "fracture_3pbn_100_size", "fracture_3pbn_150_size")  # run past the peak only
THESIS_BEAM = "fracture_3pb_150_cohesive"  # the thesis' plain beam (150 x 150 mm, span 400 mm)
TRIAXIAL = ROOT / "validation" / "triaxial_small_sweep.mohr_coulomb.json"
RECORD = ROOT / "cases" / "calibration" / "3pb_thesis.calibration.json"
# the two other gradings' cohesive calibrations, shown beside the beam grading's (their own bands)
OTHER_RECORDS = {
    "cylinder grading, ucs_thesis": ROOT / "cases" / "calibration" / "ucs_thesis.calibration.json",
    "reinforced beam grading, 4pb_rc_thesis": ROOT / "cases" / "calibration" / "4pb_rc_thesis.calibration.json",
}


def _summary(folder: Path, name: str) -> dict | None:
    p = folder / f"{name}.summary.json"
    return json.loads(p.read_text()) if p.exists() else None


def _within(value: float | None, lo: float, hi: float) -> str:
    if value is None:
        return "not measured"
    return "in band" if lo <= value <= hi else "missed"


def bands(folder: Path, record_path: Path) -> list[tuple[str, str, str, str]]:
    """(quantity, band, value, verdict) rows."""
    rows = []
    record = json.loads(record_path.read_text()) if record_path.exists() else None
    for key in ("fc", "E", "nu", "ft"):
        err = (record or {}).get("relative_errors", {}).get(key)
        rows.append(
            (
                f"{key} against its calibration target",
                "within 5 %",
                "n/a" if err is None else f"{err:+.1%}",
                _within(None if err is None else abs(err), 0.0, 0.05),
            )
        )
    ratio = (record or {}).get("achieved", {}).get("fc_over_ft")
    rows.append(("fc / ft", "8 to 14", "n/a" if ratio is None else f"{ratio:.2f}", _within(ratio, 8.0, 14.0)))
    gf_rec = (record or {}).get("achieved", {}).get("GF")
    code = (_summary(folder, COMPRESSION) or {}).get("design_code", {})
    for label, key in (
        ("eps_c1 / EN 1992-1-1 Table 3.1", "strain_at_peak_ratio"),
        ("strain at 0.8 fc / eq. (3.14)", "strain_at_80_ratio"),
        ("strain at 0.9 fc / eq. (3.14)", "strain_at_90_ratio"),
    ):
        v = code.get(key)
        rows.append((label, "0.85 to 1.15", "n/a" if v is None else f"{v:.2f}", _within(v, 0.85, 1.15)))
    for name in NOTCHED:
        s = _summary(folder, name)
        v = s.get("fracture_energy_ratio_to_mc2010") if s else None
        rows.append(
            (
                f"G_F by the work of fracture / 73 fcm^0.18 ({name})",
                "0.8 to 1.2",
                "n/a" if v is None else f"{v:.2f} ({s['fracture_energy_J_per_m2']:.0f} N/m)",
                _within(v, 0.8, 1.2),
            )
        )
    if gf_rec is not None:
        rows.append(
            (
                "G_F of direct tension on the calibration cylinder (N/m, to 5 % of ft)",
                "108 to 162 (0.8 to 1.2 x 135)",
                f"{gf_rec:.0f}",
                _within(gf_rec, 108.0, 162.0),
            )
        )
    rows += _other_gradings()
    achieved = (record or {}).get("achieved", {})
    ft = achieved.get("ft")
    gf_code = mc2010_fracture_energy(achieved["fc"]) if achieved.get("fc") else None
    previous = None
    for depth, name in BEAMS.items():
        s = _summary(folder, name)
        mor = s["modulus_of_rupture_Pa"] / ft if s and ft else None
        ref = mc2010_flexural_ratio(depth)
        hinge = flexural_ratio(depth, achieved["E"], ft, gf_code) if ft and gf_code and achieved.get("E") else None
        rel = None if mor is None else mor / ref
        falling = (
            "" if mor is None or previous is None else (", falls with depth" if mor < previous else ", does NOT fall")
        )
        hinge_words = "" if hinge is None else f"; cohesive hinge {hinge:.2f}"
        rows.append(
            (
                f"MOR / ft at h = {depth * 1e3:.0f} mm (Model Code 2010: {ref:.2f}{hinge_words})",
                "within 10 % of MC2010, falling",
                "n/a" if mor is None else f"{mor:.2f} ({rel:.2f} x MC2010{falling})",
                _within(rel, 0.9, 1.1),
            )
        )
        previous = mor if mor is not None else previous
    rows += _size_effect_rows(folder)
    s = _summary(folder, THESIS_BEAM)
    peak = s["peak_force_N"] / 1e3 if s else None
    rows.append(
        (
            "thesis plain beam peak (kN)",
            "21.25 to 28.75 (25 kN +- 15 %)",
            "n/a" if peak is None else f"{peak:.1f}",
            _within(peak, 21.25, 28.75),
        )
    )
    for depth, name in BEAMS.items():  # the band is the 150 mm beam's; the smaller ones are shown beside it
        s = _summary(folder, name)
        half = s.get("post_peak_half_deflection_m") if s else None
        rows.append(
            (
                f"{depth * 1e3:.0f} mm beam: mid-span deflection from the peak to half of it (mm)",
                ">= 0.02 (150 mm)" if depth == 0.15 else "(no band)",
                "n/a" if half is None else f"{half * 1e3:.3f}",
                _within(None if half is None else half * 1e3, 0.02, 1e9) if depth == 0.15 or half is None else "shown",
            )
        )
    for name in NOTCHED:
        s = _summary(folder, name)
        end = s.get("end_load_fraction") if s else None
        rows.append(
            (
                f"notched beam softens stably below 10 % of its peak ({name})",
                "end load / peak < 0.10",
                "n/a" if end is None else f"{end:.2f}",
                _within(end, 0.0, 0.10),
            )
        )
    tri = TRIAXIAL
    phi = json.loads(tri.read_text()).get("friction_angle_deg") if tri.exists() else None
    rows.append(
        (
            "triaxial friction angle (deg; the cohesive concrete, validation/triaxial_small_sweep)",
            "30 to 45",
            "n/a" if phi is None else f"{phi:.1f}",
            _within(phi, 30.0, 45.0),
        )
    )
    return rows


def _other_gradings() -> list[tuple[str, str, str, str]]:
    """E, nu, fc, ft and the direct tension G_F of the other gradings' calibration records."""
    rows = []
    for label, path in OTHER_RECORDS.items():
        record = json.loads(path.read_text()) if path.exists() else {}
        errors = record.get("relative_errors", {})
        keys = [k for k in ("E", "nu", "fc", "ft") if k in errors]
        worst = max((abs(errors[k]) for k in keys), default=None)
        rows.append(
            (
                f"E, nu, fc, ft against their targets ({label})",
                "each within 5 %",
                ", ".join(f"{k} {errors[k]:+.1%}" for k in keys) or "n/a",
                _within(worst, 0.0, 0.05),
            )
        )
        gf = record.get("achieved", {}).get("GF")
        rows.append(
            (
                f"G_F of direct tension on the calibration cylinder (N/m; {label})",
                "108 to 162 (0.8 to 1.2 x 135)",
                "n/a" if gf is None else f"{gf:.0f}",
                _within(gf, 108.0, 162.0),
            )
        )
    return rows


def _size_effect_rows(folder: Path) -> list[tuple[str, str, str, str]]:
    """Bazant's fit to the notched size series beside the cohesive hinge's at the same sizes (no band: the issue
    asks for D0 beside l_ch)."""
    paths = [folder / f"{name}.summary.json" for name in SIZE_SERIES]
    label = "size effect law on the notched series (D0 / l_ch; the cohesive hinge at the same sizes)"
    if not all(p.exists() for p in paths):
        return [(label, "(shown)", "n/a", "not measured")]
    try:
        res = size_effect([read_member(p) for p in paths])
    except CdemError as exc:
        return [(label, "(shown)", f"no fit: {exc}", "shown")]
    fit, hinge = res["fit"], res["hinge_fit"]
    strengths = ", ".join(f"{m['nominal_strength_Pa'] / 1e6:.3f}" for m in res["members"])
    ratios = ", ".join(f"{m['nominal_strength_Pa'] / m['hinge_nominal_strength_Pa']:.2f}" for m in res["members"])
    return [
        (
            label,
            "(shown)",
            f"D0 {fit['D0_m'] * 1e3:.0f} mm = {res['D0_over_l_ch']:.2f} l_ch (hinge: "
            f"{hinge['D0_m'] * 1e3:.0f} mm = {res['hinge_D0_over_l_ch']:.2f} l_ch); sigma_N {strengths} MPa at D "
            + ", ".join(f"{m['depth_m'] * 1e3:.0f}" for m in res["members"])
            + f" mm, {ratios} x the hinge's",
            "shown",
        )
    ]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--validation", type=Path, default=ROOT / "validation" / "fracture")
    ap.add_argument("--record", type=Path, default=RECORD)
    ap.add_argument("--out", type=Path, default=ROOT / "bench" / "results" / "fracture.md")
    args = ap.parse_args(argv)
    rows = bands(args.validation, args.record)
    lines = ["| quantity | band | value | verdict |", "|---|---|---|---|"] + [f"| {' | '.join(r)} |" for r in rows]
    text = "\n".join(lines)
    print(text)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text("# Fracture bands (bench/bench_fracture.py)\n\n" + text + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
