"""Notched three-point bending after RILEM TC 50-FMC (1985): the fracture energy by the work of fracture.

A prism notched at mid-span from its bottom face (``specimen.notch_depth``, ``specimen.notch_width``: cut
before bonding) rests on two support rollers and is loaded by one roller above the notch. Besides the
bending test's load, jack displacement and mid-span deflection, a clip gauge reads the crack mouth opening
displacement (CMOD): the change of distance along x between the mass centres of two small groups of
bottom-face particles on either side of the notch's mouth. The run stops at a fraction of the peak or at
``loading.cmod_limit``. The summary gives G_F = (W0 + m g delta0) / A_lig (W0 the area under the
load-deflection curve, m g the weight between the supports when gravity is on, A_lig = b (h - a0)), beside
fib Model Code 2010's G_F = 73 fcm^0.18 and Hillerborg's characteristic length, and the nominal strength
sigma_N = P / (b h) that the size effect law takes.
"""

from __future__ import annotations

from typing import ClassVar, Literal, Optional

import numpy as np
from pydantic import Field

from cdem.generator.case import Case
from cdem.generator.case_geometry import bending_geometry
from cdem.generator.grading import size_bins
from cdem.generator.loading import LoadingPlan
from cdem.generator.render import num
from cdem.generator.specimen import Specimen
from cdem.postproc.design_codes import characteristic_length, mc2010_fracture_energy
from cdem.postproc.flexural import summarize_bending
from cdem.postproc.fracture import work_of_fracture
from cdem.postproc.hand_calc import concrete_of_case
from cdem.postproc.report_notched import (
    headline_notched,
    plot_notched,
    report_markdown_notched,
)
from cdem.postproc.summary import folder_record
from cdem.records import RunFacts
from cdem.running.measure import NotchedMeasure

from .base import LabTest, Table, cell
from .bending import BENDING_CURVE, ThreePointLoading, plan_bending


class NotchedLoading(ThreePointLoading):
    cmod_servo: ClassVar[bool] = True
    adaptive_rate_supported: ClassVar[bool] = False  # its roller speed is the CMOD servo's

    test: Literal["notched_three_point_bending"]  # type: ignore[assignment]
    cmod_limit: Optional[float] = Field(
        default=None,
        gt=0.0,
        le=0.1,
        description="m: stop once the crack mouth opening exceeds it (besides the stop fraction and max_displacement)",
    )

    def check_case(self, case: Case) -> None:
        super().check_case(case)
        s = case.specimen
        if s.notch_depth is None:
            raise ValueError(
                "specimen.notch_depth: required for test 'notched_three_point_bending' (RILEM TC 50-FMC: "
                f"half the depth, {s.height / 2.0:g} m here)"
            )
        load = next(r for r in case.rollers if r.role == "load")
        mouth = max(s.notch_width or 0.0, 2.0 * case.grading.d_min)
        if abs(load.x) > mouth / 2.0:
            raise ValueError(
                f"rollers: the loading roller must stand above the notch (x = 0, within {mouth / 2.0:g} m), "
                f"got x = {load.x:g}"
            )


def cmod_gauge(case: Case, spec: Specimen) -> dict:
    """The clip gauge's two groups (bottom-face particles beside the notch's mouth: x boxes, z box, m) and
    its reading at the start (m): the distance along x between the two groups' mass centres."""
    half = (case.specimen.notch_width or 0.0) / 2.0
    conc = ~spec.is_steel
    r_mean = float(np.mean(spec.r[conc]))
    zbottom = float((spec.x[conc, 2] - spec.r[conc]).min())
    reach = 3.0 * r_mean
    z = (zbottom - 1.0, zbottom + 2.5 * r_mean)
    boxes = {"left": (-half - reach, -half), "right": (half, half + reach)}
    centres = {}
    for side, (lo, hi) in boxes.items():
        sel = conc & (spec.x[:, 0] >= lo) & (spec.x[:, 0] <= hi) & (spec.x[:, 2] <= z[1])
        if not sel.any():
            raise ValueError(
                f"specimen: no bottom-face particle beside the notch's mouth on the {side} (x {lo:g} to {hi:g} m)"
            )
        m = spec.r[sel] ** 3
        centres[side] = float(np.sum(spec.x[sel, 0] * m) / np.sum(m))
    return {
        "left": [num(v) for v in boxes["left"]],
        "right": [num(v) for v in boxes["right"]],
        "z": [num(v) for v in z],
        "x0": num(centres["right"] - centres["left"]),
    }


def plan_notched(case, spec, case_file, case_hash, data_file, chunk, restart_file) -> LoadingPlan:
    """The three-point bending deck with the CMOD clip gauge."""
    return plan_bending(case, spec, case_file, case_hash, data_file, chunk, restart_file, cmod=cmod_gauge(case, spec))


def mean_diameter(case: Case) -> float:
    """m: the number-mean particle diameter of the case's sieve curve (radii uniform within each bin)."""
    bins = size_bins(case.grading.sieve_sizes, case.grading.passing, case.grading.d_min)
    counts = np.array([b.fraction / b.mean_cubed_radius for b in bins])
    return float(np.sum(counts * np.array([(b.d_lo + b.d_hi) / 2.0 for b in bins])) / counts.sum())


def fracture_metrics(case: Case, rows: list[dict], record: dict | None = None) -> dict:
    """The notched beam's fracture figures from its history rows (SI): the work of fracture over the loading
    (rows after the rollers start), the nominal and net-section strengths, CMOD at the peak and at the end,
    and the references of the concrete (the calibration record's, else the case's [material])."""
    g = bending_geometry(case)
    s, L = case.specimen, case.loading
    b, h, a0, span = g["width_m"], g["depth_m"], s.notch_depth, g["span_m"]
    loading = [r for r in rows if r["jack_disp_m"] > 0.0]
    load = np.array([r["load_force_N"] for r in loading])
    defl = np.array([r["deflection_m"] for r in loading])
    cmod = np.array([r["cmod_m"] for r in loading])
    ip = int(np.argmax(load))
    weight = rows[0]["weight_N"] * span / s.length if L.gravity else 0.0
    wof = work_of_fracture(defl, load, b * (h - a0), weight)
    concrete = concrete_of_case(case, record)
    gf_code = mc2010_fracture_energy(concrete.fc)
    peak = float(load[ip])
    return {
        "notch_depth_m": a0,
        "notch_width_m": s.notch_width or 0.0,
        "ligament_m": h - a0,
        "ligament_particles": (h - a0) / mean_diameter(case),
        "nominal_strength_Pa": peak / (b * h),
        "net_section_strength_Pa": 1.5 * peak * span / (b * (h - a0) ** 2),
        "cmod_at_peak_m": float(cmod[ip]),
        "cmod_end_m": float(cmod[-1]),
        "weight_between_supports_N": weight,
        **wof,
        "fracture_energy_mc2010_J_per_m2": gf_code,
        "fracture_energy_ratio_to_mc2010": wof["fracture_energy_J_per_m2"] / gf_code,
        "characteristic_length_m": characteristic_length(concrete.E, wof["fracture_energy_J_per_m2"], concrete.ft),
        "characteristic_length_mc2010_m": characteristic_length(concrete.E, gf_code, concrete.ft),
        "reference_concrete": {
            "fcm_Pa": concrete.fc,
            "E_Pa": concrete.E,
            "ft_Pa": concrete.ft,
            "source": concrete.source,
        },
    }


def summarize(case: Case, run: RunFacts) -> dict:
    """The bending summary (no hand calculation: a notched section's) and the fracture figures."""
    out = summarize_bending(case, run)
    out.update(fracture_metrics(case, run.history.rows, folder_record(run.folder)))
    return out


def report(df, summary: dict, specimen: dict, folder) -> str:
    plot_notched(df, summary, folder / "force_displacement.png")
    return report_markdown_notched(summary, specimen)


NOTCHED_KEYS = ("peak_force_N", "fracture_energy_J_per_m2", "nominal_strength_Pa", "cmod_at_peak_m")

NOTCHED_TABLE = Table(
    "Notched bending (RILEM TC 50-FMC)",
    (
        ("particles (across the ligament)", lambda s: f"{s['n_particles']} ({s['ligament_particles']:.1f})"),
        ("depth, notch", lambda s: f"{cell(s['depth_m'], 1e-3, 3, ' mm')}, {cell(s['notch_depth_m'], 1e-3, 3, ' mm')}"),
        ("peak force", lambda s: cell(s["peak_force_N"], 1e3, 4, " kN")),
        ("nominal strength P / (b h)", lambda s: cell(s["nominal_strength_Pa"], 1e6, 4, " MPa")),
        (
            "G_F work of fracture (MC2010)",
            lambda s: (
                f"{cell(s['fracture_energy_J_per_m2'], 1, 4, ' N/m')} "
                f"({cell(s['fracture_energy_mc2010_J_per_m2'], 1, 4, ' N/m')})"
            ),
        ),
        ("end load / peak", lambda s: cell(s["end_load_fraction"], 1, 2)),
    ),
)

NOTCHED_THREE_POINT_BENDING = LabTest(
    name="notched_three_point_bending",
    title="notched three-point bending",
    section=NotchedLoading,
    template="load_bending",
    plan=plan_notched,
    measure=NotchedMeasure,
    summarize=summarize,
    report=report,
    headline=headline_notched,
    sweep_keys=NOTCHED_KEYS,
    peak_key="peak_force_N",
    x_at_peak_key="displacement_at_peak_m",
    curve=BENDING_CURVE,
    table=NOTCHED_TABLE,
)
