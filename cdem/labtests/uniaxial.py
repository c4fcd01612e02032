"""Uniaxial compression and direct tension of a cylinder (EN 12390-3; thesis 4.2).

Compression: planar platens at both ends, at constant speed or under a stress-rate servo. Tension: the
particles within ``loading.grip_depth`` of each end are glued to their grip, which moves outwards.
Both read the platen and gauge strains, the lateral strain at mid-height and the stress.
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np

from cdem.generator.case import Case
from cdem.generator.loading import (
    LoadingPlan,
    base_ctx,
    energy_sampling,
    plan_start,
    slab_mass_centre,
    wall_ctx,
)
from cdem.generator.loading_section import Loading
from cdem.generator.render import num, render
from cdem.generator.specimen import Specimen
from cdem.postproc.design_codes import (
    EC2_FCM_RANGE,
    MC2010_FCM_RANGE,
    ec2_peak_strain,
    ec2_strain_at,
    mc2010_fracture_energy,
    mc2010_peak_strain,
    within,
)
from cdem.postproc.fracture import elastic_compliance, softening_curve
from cdem.postproc.hand_calc import concrete_of_case
from cdem.postproc.report import (
    headline_uniaxial,
    plot_softening,
    plot_stress_strain,
    report_markdown,
)
from cdem.postproc.run_folder import RunFolder, RunFolderError
from cdem.postproc.summary import (
    calibration_check,
    folder_record,
    interp_rising,
    summarize_uniaxial,
)
from cdem.records import RunFacts
from cdem.running.measure import TensionMeasure, UniaxialMeasure
from cdem.running.progress import COHESIVE_SOFTENING, NONLINEAR, SOFTENING

from .base import Calibration, Curve, LabTest, Table, cell


class CompressionLoading(Loading):
    velocity_key = "platen_velocity"
    shape = "cylinder"
    stress_rate_servo = True
    adaptive_rate_supported = True

    test: Literal["uniaxial_compression"] = "uniaxial_compression"

    def travel(self, case: Case, height: float | None = None) -> float:
        return self.max_strain * (case.specimen.height if height is None else height) / 2.0


class TensionLoading(Loading):
    velocity_key = "grip_velocity"
    shape = "cylinder"
    glued_grips = True

    test: Literal["uniaxial_tension"]

    def check_case(self, case: Case) -> None:
        h = case.specimen.height
        if self.grip_depth is not None and self.grip_depth >= 0.4 * h:
            raise ValueError(
                f"loading.grip_depth: must be below 0.4 x specimen.height ({0.4 * h:g} m), got {self.grip_depth}"
            )

    def travel(self, case: Case, height: float | None = None) -> float:
        return self.max_strain * (case.specimen.height if height is None else height) / 2.0


def cylinder_gauges(case: Case, spec: Specimen) -> dict:
    """Ends, height and area of a cylinder, and its gauge slabs (at +-gauge_fraction x height) and
    mid-height slab for the lateral strain, as template context (m, m^2)."""
    ztop = float((spec.x[:, 2] + spec.r).max())
    zbottom = float((spec.x[:, 2] - spec.r).min())
    height = ztop - zbottom
    half = max(2.0 * float(np.mean(spec.r)), 0.04 * height)
    zc = 0.5 * (ztop + zbottom)
    z_lo = zc - case.loading.gauge_fraction * height
    z_hi = zc + case.loading.gauge_fraction * height
    zl = slab_mass_centre(spec, z_lo, half)
    zh = slab_mass_centre(spec, z_hi, half)
    mid = np.abs(spec.x[:, 2] - zc) <= half
    rho_mid0 = float(np.mean(np.hypot(spec.x[mid, 0], spec.x[mid, 1])))
    return {
        "ztop": ztop,
        "zbottom": zbottom,
        "height": height,
        "area": math.pi * (case.specimen.diameter / 2.0) ** 2,
        "gauge_low": [num(z_lo - half), num(z_lo + half)],
        "gauge_high": [num(z_hi - half), num(z_hi + half)],
        "gauge_mid": [num(zc - half), num(zc + half)],
        "gauge_length": num(zh - zl),
        "rho_mid0": num(rho_mid0),
    }


def plan_compression(case, spec, case_file, case_hash, data_file, chunk, restart_file) -> LoadingPlan:
    """Uniaxial compression: planar platens at both ends move towards each other; gauge slabs at
    +-gauge_fraction x height give the strain, a mid-height slab the lateral strain."""
    L = case.loading
    start = plan_start(case, spec, chunk)
    model, table, w, dt, chunk = start.model, start.table, start.wall, start.timestep, start.chunk
    g = cylinder_gauges(case, spec)
    height = g["height"]
    ctx = base_ctx(case, "uniaxial loading", case_file, case_hash, data_file, restart_file, chunk, model, dt)
    ctx.update(g)
    servo = L.control == "stress_rate"
    variable_speed = servo or L.adaptive_rate is not None
    ctx.update(
        velocity=num(L.platen_velocity),
        time0="0",
        servo={"rate": num(L.stress_rate)} if servo else None,
        adaptive=num(L.adaptive_rate) if L.adaptive_rate is not None else None,
        ztop=num(g["ztop"]),
        zbottom=num(g["zbottom"]),
        wall=wall_ctx(w),
        area=num(g["area"]),
        height=num(height),
        energy={
            **energy_sampling(case, chunk),
            "walls": ["top", "bottom"],
            "gamma": num(L.local_damping),
            "gravity": None,
            "gravity_after_damping": None,
            "boundary": f"{'v_platen_vel' if variable_speed else num(L.platen_velocity)}*(v_top_force+v_bottom_force)",
        },
    )
    deck = render("lammps", "load_ucs.lmp.j2", ctx)
    return LoadingPlan(
        deck,
        dt,
        chunk,
        len(spec.bonds),
        table,
        L.test,
        speed=L.velocity,
        travel=L.travel(case, height),
        height=height,
        contact_table=model["contacts"],
        has_energy_budget=True,
    )


def plan_tension(case, spec, case_file, case_hash, data_file, chunk, restart_file) -> LoadingPlan:
    """Direct tension of a cylinder: the particles within loading.grip_depth of each end move with
    their grip (glued ends), the rest is free."""
    L = case.loading
    start = plan_start(case, spec, chunk, walls=False)
    model, table, dt, chunk = start.model, start.table, start.timestep, start.chunk
    g = cylinder_gauges(case, spec)
    depth = L.grip_depth if L.grip_depth is not None else 0.1 * case.specimen.height
    ctx = base_ctx(case, "direct tension", case_file, case_hash, data_file, restart_file, chunk, model, dt)
    ctx.update(g)
    ctx.update(
        velocity=num(L.grip_velocity),
        time0="0",
        area=num(g["area"]),
        height=num(g["height"]),
        grip_depth=num(depth),
        z_grip_top=num(g["ztop"] - depth),
        z_grip_bottom=num(g["zbottom"] + depth),
    )
    deck = render("lammps", "load_tension.lmp.j2", ctx)
    return LoadingPlan(
        deck,
        dt,
        chunk,
        len(spec.bonds),
        table,
        L.test,
        speed=L.velocity,
        travel=L.travel(case, g["height"]),
        height=g["height"],
        contact_table=model["contacts"],
    )


def summarize_compression(case: Case, run: RunFacts) -> dict:
    """The uniaxial summary, the curve against EN 1992-1-1 eq. (3.14) at the run's own fc and E, and this run
    against its concrete's calibration record when the folder has one."""
    out = summarize_uniaxial(case, run)
    out["design_code"] = compression_against_ec2(run.history.rows, out["peak_stress_Pa"], out["secant_modulus_Pa"])
    record = folder_record(run.folder)
    if record is not None:
        out["calibration_check"] = calibration_check(out, record)
    return out


def summarize_tension(case: Case, run: RunFacts) -> dict:
    """The uniaxial summary and the stress-crack opening curve after the peak against fib Model Code 2010."""
    out = summarize_uniaxial(case, run, tension=True)
    out["softening"] = tension_softening(case, run, out["peak_stress_Pa"])
    return out


def compression_against_ec2(rows: list[dict], fc: float, modulus: float) -> dict:
    """The gauge strains at the peak and at 0.4, 0.8 and 0.9 fc on the rising branch beside EN 1992-1-1's:
    eps_c1 of Table 3.1 and the strains of eq. (3.14), both at the run's own fc and E (Pa)."""
    stress = np.array([r["stress_Pa"] for r in rows])
    strain = np.array([r["gauge_strain"] for r in rows])
    ip = int(np.argmax(stress))
    out = {"fcm_Pa": fc, "Ecm_Pa": modulus, "eps_c1": ec2_peak_strain(fc), "strain_at_peak": float(strain[ip])}
    out["strain_at_peak_ratio"] = out["strain_at_peak"] / out["eps_c1"]
    out["eps_c1_mc2010"] = mc2010_peak_strain(fc)
    out["strain_at_peak_ratio_mc2010"] = out["strain_at_peak"] / out["eps_c1_mc2010"]
    out["within_ec2_classes"] = within(fc, EC2_FCM_RANGE)  # Table 3.1 holds for fcm 20-98 MPa only
    out["within_mc2010_classes"] = within(fc, MC2010_FCM_RANGE)
    for fraction in (0.4, 0.8, 0.9):
        key = f"strain_at_{int(round(fraction * 100))}"
        run_value = interp_rising(stress[: ip + 1], strain[: ip + 1], fraction * fc)
        code = ec2_strain_at(fraction, fc, modulus)
        out[key] = run_value
        out[f"{key}_ec2"] = code
        out[f"{key}_ratio"] = run_value / code
    out["peak_secant_ratio"] = (fc / out["strain_at_peak"]) / modulus if out["strain_at_peak"] > 0 else float("nan")
    out["peak_secant_ratio_ec2"] = fc / out["eps_c1"] / modulus
    return out


def free_length(case: Case) -> float:
    """m: the length between a tension cylinder's grips, where it can crack (its glued ends move rigidly)."""
    L = case.loading
    depth = L.grip_depth if L.grip_depth is not None else 0.1 * case.specimen.height
    return case.specimen.height - 2.0 * depth


def tension_curve(height: float, platen_strain, stress) -> dict:
    """The stress-crack opening curve after the peak of a direct tension test, read over the free length
    between the grips so that it holds the crack wherever it forms: w = u - sigma C, u the grips'
    separation (platen strain x height) and C the free length's own secant compliance at 0.4 ft."""
    elongation = np.asarray(platen_strain, dtype=float) * height
    compliance = elastic_compliance(elongation, stress)
    return {**softening_curve(elongation, stress, compliance), "compliance_m_per_Pa": compliance}


def tension_softening(case: Case, run: RunFacts, ft: float) -> dict:
    """The stress-crack opening curve after the peak (``tension_curve``), its area (the fracture energy to the
    end of the test) beside fib Model Code 2010's G_F at the concrete's fcm, and where the crack formed
    (``crack_position``)."""
    rows = run.history.rows
    stress_rows = [r["stress_Pa"] for r in rows]
    curve = tension_curve(case.specimen.height, [r["platen_strain"] for r in rows], stress_rows)
    fcm = concrete_of_case(case, folder_record(run.folder)).fc
    stress, opening = curve["stress_Pa"], curve["opening_m"]
    half = np.nonzero(stress <= 0.5 * ft)[0]
    length = free_length(case)
    gauge = 2.0 * case.loading.gauge_fraction * case.specimen.height
    out = {
        "free_length_m": length,
        "gauge_length_m": gauge,
        "specimen_height_m": case.specimen.height,
        "free_length_modulus_Pa": length / curve["compliance_m_per_Pa"],
        "fracture_energy_J_per_m2": curve["fracture_energy_J_per_m2"],
        "end_stress_fraction": curve["end_stress_fraction"],
        "opening_end_m": float(opening[-1]),
        "opening_at_half_strength_m": float(opening[half[0]]) if len(half) else None,
        "fracture_energy_mc2010_J_per_m2": mc2010_fracture_energy(fcm),
        "fcm_Pa": fcm,
    }
    mc_half = 0.625 * mc2010_fracture_energy(fcm) / ft  # the law's sigma = ft / 2 at w = 0.625 w1
    out["opening_at_half_strength_mc2010_m"] = mc_half
    out.update(crack_position(run.folder, gauge))
    return out


CRACKED_DAMAGE = 0.9  # a bond past 90 % of its softening is part of the crack


def crack_position(folder, gauge: float) -> dict:
    """Where a tension cylinder cracked: the median height (m from mid-height) of its bonds broken or near
    the end of their softening (damage >= CRACKED_DAMAGE) at the end of the test, and their share inside the
    gauge length; {} for a run without frames. Diffuse damage (most bonds of a tension cylinder soften a
    little before its peak) does not mark the crack; a bond at the end of its softening does."""
    if folder is None:
        return {}
    try:
        catalogue = RunFolder(folder).catalogue
    except (OSError, RunFolderError):
        return {}
    cracked = catalogue[catalogue["damage"].to_numpy() >= CRACKED_DAMAGE] if len(catalogue) else catalogue
    if not len(cracked):
        return {}
    z = cracked["z"].to_numpy(dtype=float)
    return {
        "crack_height_m": float(np.median(z)),
        "cracked_in_gauge_share": float((np.abs(z) <= gauge / 2.0).mean()),
        "n_cracked_bonds": int(len(z)),
    }


# the title, the sign convention and the ends of each uniaxial test, in the plot and report.md
WORDS = {
    "uniaxial_compression": ("uniaxial compression", "compression positive", "platens"),
    "uniaxial_tension": ("direct tension", "tension positive", "grips"),
}


def report_uniaxial(df, summary: dict, specimen: dict, folder) -> str:
    words = WORDS[summary["test"]]
    plot_stress_strain(df, summary, folder / "stress_strain.png", words)
    if summary.get("softening"):
        curve = tension_curve(summary["softening"]["specimen_height_m"], df["platen_strain"], df["stress_Pa"])
        plot_softening(summary, curve["opening_m"], curve["stress_Pa"], folder / "softening.png")
    return report_markdown(summary, specimen, words)


def compression_on_cylinder(old: dict, geometry: tuple[float, float]) -> tuple[dict, dict]:
    """A compression case keeps its own rate and stop criterion (a small specimen's first local drop must
    not end the test before its peak); any other case is compressed at 0.02 m/s."""
    same = old.get("test", "uniaxial_compression") == "uniaxial_compression"
    return {}, {
        "test": "uniaxial_compression",
        "platen_velocity": old.get("platen_velocity", 0.02) if same else 0.02,
        "stop_fraction": old.get("stop_fraction", 0.7) if same else 0.7,
        "local_damping": old.get("local_damping", 0.1),
        "max_strain": 0.01,
    }


def tension_on_cylinder(old: dict, geometry: tuple[float, float]) -> tuple[dict, dict]:
    v = old.get("grip_velocity", 0.005) if old.get("test") == "uniaxial_tension" else 0.005
    return {}, {
        "test": "uniaxial_tension",
        "grip_velocity": v,
        "grip_depth": round(0.1 * geometry[1], 4),
        "stop_fraction": 0.5,
        "local_damping": old.get("local_damping", 0.1),
        "max_strain": 0.003,
    }


UNIAXIAL_KEYS = (
    "peak_stress_Pa",
    "secant_modulus_Pa",
    "poisson_ratio",
    "strain_at_peak",
    "broken_fraction_at_peak",
    "quasi_static_ok",
)


def travel_warnings(case: Case, strength: float, key: str) -> list[str]:
    """The loading stops at loading.max_strain: warn when that is less than twice the elastic strain at the
    peak, strength / E (Pa / Pa; a concrete's strain at the peak is about twice it)."""
    elastic = strength / case.material.young_modulus
    if case.loading.max_strain >= 2.0 * elastic:
        return []
    return [
        f"loading.max_strain: {case.loading.max_strain:g} is less than twice the elastic strain at the peak "
        f"(material.{key} / young_modulus = {elastic:.3g}): the run may stop before the peak; raise it"
    ]


def compression_warnings(case: Case) -> list[str]:
    return travel_warnings(case, case.material.compressive_strength, "compressive_strength")


def tension_warnings(case: Case) -> list[str]:
    return travel_warnings(case, case.material.tensile_strength, "tensile_strength")


def _uniaxial_stop_travel(case: Case, strength: float) -> float | None:
    """m each platen (or grip) travels to the expected stop: the elastic strain at ``strength``, x NONLINEAR
    to the peak and SOFTENING (COHESIVE_SOFTENING for softening bonds) more to the stop (the progress
    estimate's factors); None under a stress-rate servo, whose speed the response sets."""
    if getattr(case.loading, "control", "displacement") == "stress_rate":
        return None
    tail = COHESIVE_SOFTENING if case.has_concrete and case.bonds.fracture_energy is not None else SOFTENING
    strain = (1.0 + tail) * NONLINEAR * strength / case.material.young_modulus
    return strain * case.specimen.height / 2.0


def _reference(s: dict, key: str) -> float | None:
    return (s.get("reference") or {}).get(key)


COMPRESSION_TABLE = Table(
    "Uniaxial compression",
    (
        ("particles", lambda s: str(s["n_particles"])),
        (
            "fc (dissertation)",
            lambda s: (
                f"{cell(s['peak_stress_Pa'], 1e6, 4, ' MPa')} ({cell(_reference(s, 'peak_stress_Pa'), 1e6, 3, ' MPa')})"
            ),
        ),
        ("E", lambda s: cell(s["secant_modulus_Pa"], 1e9, 4, " GPa")),
        ("nu", lambda s: cell(s["poisson_ratio"], 1, 3)),
        (
            "platen strain at peak, 1e-3 (dissertation)",
            lambda s: f"{cell(s['strain_at_peak'], 1e-3, 3)} ({cell(_reference(s, 'strain_at_peak'), 1e-3, 3)})",
        ),
        (
            "vs the calibration targets",
            lambda s: ", ".join(
                f"{k} {v:+.1%}" for k, v in s.get("calibration_check", {}).get("relative_error", {}).items()
            ),
        ),
    ),
)

UNIAXIAL_COMPRESSION = LabTest(
    name="uniaxial_compression",
    title="uniaxial compression",
    section=CompressionLoading,
    template="load_ucs",
    plan=plan_compression,
    measure=UniaxialMeasure,
    summarize=summarize_compression,
    report=report_uniaxial,
    headline=headline_uniaxial,
    sweep_keys=UNIAXIAL_KEYS,
    peak_key="peak_stress_Pa",
    x_at_peak_key="strain_at_peak",
    curve=Curve(
        "uniaxial",
        "platen_strain",
        "stress_Pa",
        "axial strain",
        "stress (MPa)",
        1.0,
        1e-6,
        "strain_at_peak",
        "peak_stress",
    ),
    findings={
        "rosette": "rosette maxima at 0, 20, 60 and 340 deg in the x-z plane (Figure 50); crack opening "
        "diameters 4.0-5.0 mm",
        "energy": "strain energy peaks of 21 J in the contact springs and 28 J in the bonds (Figure 51)",
    },
    calibration=Calibration(
        "compression",
        compression_on_cylinder,
        lambda s: {
            "E": s["secant_modulus_Pa"],
            "nu": s["poisson_ratio"],
            "fc": s["peak_stress_Pa"],
            "eps_c1": s["design_code"]["strain_at_peak"],
            "eps_c80": s["design_code"]["strain_at_80"],
            "eps_c90": s["design_code"]["strain_at_90"],
        },
    ),
    table=COMPRESSION_TABLE,
    warnings=compression_warnings,
    stop_travel=lambda case: _uniaxial_stop_travel(case, case.material.compressive_strength),
)

UNIAXIAL_TENSION = LabTest(
    name="uniaxial_tension",
    title="direct tension",
    section=TensionLoading,
    template="load_tension",
    plan=plan_tension,
    measure=TensionMeasure,
    summarize=summarize_tension,
    report=report_uniaxial,
    headline=headline_uniaxial,
    sweep_keys=UNIAXIAL_KEYS,
    peak_key="peak_stress_Pa",
    x_at_peak_key="strain_at_peak",
    calibration=Calibration(
        "tension",
        tension_on_cylinder,
        lambda s: {
            "ft": s["peak_stress_Pa"],
            "E_tension": s["secant_modulus_Pa"],
            "nu_tension": s["poisson_ratio"],
            "GF": s["softening"]["fracture_energy_J_per_m2"],
        },
    ),
    warnings=tension_warnings,
    stop_travel=lambda case: _uniaxial_stop_travel(case, case.material.tensile_strength),
)
