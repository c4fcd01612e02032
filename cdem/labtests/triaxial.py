"""Triaxial compression of a cylinder: a confining pressure on its lateral surface, then axial loading to
the peak and past it (the conventional triaxial test, sigma_2 = sigma_3 = p).

The lateral boundary is a frictionless rigid cylinder whose radius a servo sets after every history
chunk so that the lateral stress (the wall's radial force over its area 2 pi R h) stays at p, as the
servo-controlled walls of bonded-particle triaxial tests (Potyondy and Cundall 2004). The wall's
force, like the platens', is the engine's own contact force at every step, so its work enters the
energy budget exactly. A flexible membrane (the pressure as forces on the outermost particles, set
between chunks) was tried first: its forces jump from particle to particle at every update, and the
contact dashpots, sampled once a chunk, then miss most of what those jumps dissipate (energy closure
6-77 % on the tiny cylinder, against 1-2 % for uniaxial compression). The rigid wall holds the whole
surface at one radius, so it stiffens the specimen after the peak, where a membrane would let a shear
band open: the post-peak branch is the bounded one of a rigid-wall cell.

Stages: ``confining``: the pressure rises linearly to p over ``loading.confining_time`` while the
platens, under a servo of their own, bring the axial stress along with it (a hydrostatic state);
``holding``: a few chunks at p; ``shearing``: the platens move at ``platen_velocity`` each, the wall
keeps p. The axial, radial and volumetric strains of the curves start at the end of the hold.
Compression and contraction are positive (axial and volumetric strain); the radial strain is positive
outwards. q = sigma_1 - sigma_3 with both measured (the servo keeps sigma_3 within a few per cent of p).
"""

from __future__ import annotations

import json
import math
from typing import Literal, Optional

import numpy as np
from pydantic import Field

from cdem.generator.case import Case
from cdem.generator.loading import (
    LoadingPlan,
    base_ctx,
    energy_sampling,
    plan_start,
    wall_ctx,
)
from cdem.generator.loading_section import Loading
from cdem.generator.render import num, render
from cdem.io import write_text
from cdem.postproc.figures import finish, pyplot
from cdem.postproc.report_common import fmt
from cdem.postproc.summary import interp_rising, quasi_static_checks, series
from cdem.records import RunFacts
from cdem.running.measure import Measure

from .base import LabTest, Table, cell
from .uniaxial import cylinder_gauges

STAGES = ("confining", "holding", "shearing")  # history.csv's stage column holds the index
HOLD_CHUNKS = 3  # chunks at the full pressure before the axial loading, at least
HOLD_MAX_CHUNKS = 40  # ... and at most, while the stresses settle to within HOLD_TOLERANCE of the pressure
HOLD_TOLERANCE = 0.03
# the pressure rises this many times slower than the axial stress would at the platens' speed, so that
# the platens' servo keeps the state hydrostatic
RAMP_FACTOR = 10.0
# the lateral wall may move this many times faster than the platens: the specimen's rough lateral surface
# (the particles that touched the mould stand out) is softer than its ends, so the wall travels further
WALL_SPEED_FACTOR = 4.0
SERVO_CHUNKS = 2.0  # each servo closes its stress gap over this many chunks
WALL_GAIN = 0.5  # the fraction of its stress gap the lateral wall's servo closes each chunk (its proportional part)
WALL_INTEGRAL = 0.1  # ... and the fraction it adds to its lasting speed each chunk (its integral part: the specimen
# swells steadily as the axial load rises, which a proportional servo follows only with a lag)


class TriaxialLoading(Loading):
    velocity_key = "platen_velocity"
    shape = "cylinder"

    test: Literal["triaxial_compression"]
    confining_stress: float = Field(
        ge=0.0,
        le=2e8,
        description="Pa, the confining pressure p on the lateral surface "
        "(the wall's servo; and the platens' while it rises)",
    )
    confining_time: Optional[float] = Field(
        default=None,
        gt=0.0,
        le=1.0,
        description="s over which the pressure rises to p; default RAMP_FACTOR x the "
        "time the platens take at platen_velocity to strain the specimen by p / E",
    )

    def travel(self, case: Case, height: float | None = None) -> float:
        return self.max_strain * (case.specimen.height if height is None else height) / 2.0

    def ramp_time(self, case: Case) -> float:
        """s of the pressure's rise."""
        if self.confining_time is not None:
            return self.confining_time
        strain = self.confining_stress / case.material.young_modulus
        return RAMP_FACTOR * strain * case.specimen.height / 2.0 / self.platen_velocity


def plan_triaxial(case, spec, case_file, case_hash, data_file, chunk, restart_file) -> LoadingPlan:
    """Platens as planes and the lateral wall as a cylinder, whose speeds the toolkit sets every chunk, and the
    energy budget over all three walls."""
    L = case.loading
    start = plan_start(case, spec, chunk)
    model, table, w, dt, chunk = start.model, start.table, start.wall, start.timestep, start.chunk
    g = cylinder_gauges(case, spec)
    ctx = base_ctx(case, "triaxial compression", case_file, case_hash, data_file, restart_file, chunk, model, dt)
    ctx.update(g)
    ctx.update(
        ztop=num(g["ztop"]),
        zbottom=num(g["zbottom"]),
        wall=wall_ctx(w),
        area=num(g["area"]),
        height=num(g["height"]),
        r_wall=num(float(np.max(np.hypot(spec.x[:, 0], spec.x[:, 1]) + spec.r))),  # touching the outermost particle
        energy={
            **energy_sampling(case, chunk),
            "walls": ["top", "bottom", "side"],
            "gamma": num(L.local_damping),
            "gravity": None,
            "gravity_after_damping": None,
            "boundary": "v_platen_vel*(v_top_force+v_bottom_force)-v_r_rate*v_side_force",
        },
    )
    deck = render("lammps", "load_triaxial.lmp.j2", ctx)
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
        has_energy_budget=True,
        wall_stiffness=w.kn,
    )


class TriaxialMeasure(Measure):
    columns = [
        "step",
        "time_s",
        "stage",
        "platen_disp_m",
        "platen_strain",
        "axial_strain",
        "radial_strain",
        "volumetric_strain",
        "axial_stress_Pa",
        "lateral_stress_Pa",
        "target_pressure_Pa",
        "deviator_Pa",
        "shear_load_Pa",
        "wall_radius_m",
        "top_force_N",
        "bottom_force_N",
        "side_force_N",
        "side_contacts",
        "intact_bonds",
        "broken_bonds",
        "kinetic_J",
        "boundary_work_J",
    ]
    load_key = "shear_load_Pa"  # the deviator once the axial loading runs, 0 before (the stop criterion's load)
    travel_key = "axial_strain"
    unit = "MPa"
    scale = 1e6

    def __init__(self, case: Case, plan: LoadingPlan, spec):
        super().__init__(case, plan, spec)
        L = case.loading
        self.p = L.confining_stress
        self.ramp = L.ramp_time(case)
        self.stage, self.velocity, self.r_rate = "confining", 0.0, 0.0
        self.held = 0  # chunks of the hold so far
        self.wall_kn = plan.wall_stiffness  # N/m, the normal stiffness of one wall contact
        self.wall_integral = 0.0  # m/s inwards, the integral part of the wall's servo
        self.origin = {"platen_strain": 0.0, "radius": None}  # the state at the end of the hold

    def max_steps(self) -> int:
        t = self.ramp + self.plan.travel / self.plan.speed
        return int(np.ceil(t / self.plan.timestep)) + (HOLD_MAX_CHUNKS + 2) * self.plan.chunk

    def min_peak(self) -> float:
        return 0.02 * self.case.material.compressive_strength

    def expected_peak(self) -> float:
        """Pa of deviator: fc plus four times the confinement (a friction angle near 37 degrees)."""
        return self.case.material.compressive_strength + 4.0 * self.p

    def target(self, time_s: float) -> float:
        """Pa: the confining pressure at ``time_s`` (its linear rise, then p)."""
        return self.p * min(1.0, time_s / self.ramp) if self.ramp > 0 else self.p

    def row(self, lmp, prev):
        eps, radius = lmp.scalar("platen_strain"), lmp.scalar("r_side")
        top, bottom, side = lmp.scalar("top_force"), lmp.scalar("bottom_force"), lmp.scalar("side_force")
        height = self.plan.height * (1.0 - eps)
        axial = 0.5 * (top + bottom) / (math.pi * radius**2)
        lateral = side / (2.0 * math.pi * radius * height)
        r0 = self.origin["radius"] or radius
        row = {
            "step": lmp.step(),
            "time_s": lmp.step_time(),
            "stage": STAGES.index(self.stage),
            "platen_disp_m": lmp.scalar("platen_disp"),
            "platen_strain": eps,
            "axial_strain": eps - self.origin["platen_strain"],
            "radial_strain": (radius - r0) / r0,
            "axial_stress_Pa": axial,
            "lateral_stress_Pa": lateral,
            "target_pressure_Pa": self.target(lmp.step_time()),
            "deviator_Pa": axial - lateral,
            "shear_load_Pa": axial - lateral if self.stage == "shearing" else 0.0,
            "wall_radius_m": radius,
            "top_force_N": top,
            "bottom_force_N": bottom,
            "side_force_N": side,
            "side_contacts": lmp.scalar("side_contacts"),
        }
        row["volumetric_strain"] = row["axial_strain"] - 2.0 * row["radial_strain"]
        self._bonds(lmp, row)
        row["boundary_work_J"] = self._work(
            row, prev, "platen_disp_m", lambda r: r["top_force_N"] + r["bottom_force_N"]
        )
        return row

    def control(self, lmp, row: dict) -> None:
        """Between chunks: the stage, and the wall's and the platens' speeds for the next chunk."""
        self.advance(row)
        self.apply(lmp, row)

    def resume(self, lmp, row: dict) -> None:
        self.apply(lmp, row)

    def advance(self, row: dict) -> None:
        """The stage after ``row`` and the walls' speeds over the next chunk.

        The platens follow the pressure through the material's modulus: its rise over the chunk
        (feed-forward) plus the gap between the axial stress and it, closed over SERVO_CHUNKS chunks. The
        lateral wall is servo-controlled as the walls of PFC's triaxial tests, through the stiffness of its
        contacts (N_c k_n over its area, dsigma / dR) in series with the cylinder's (E / R): a proportional
        part closes WALL_GAIN of its stress gap each chunk, an integral part follows the specimen's steady
        swelling; without a contact it closes in at full speed."""
        dt_chunk = self.plan.chunk * self.plan.timestep
        if self.stage == "confining" and row["time_s"] >= self.ramp:
            self.stage = "holding"
        elif self.stage == "holding":
            self.held += 1
            settled = (
                all(abs(row[k] / self.p - 1.0) < HOLD_TOLERANCE for k in ("axial_stress_Pa", "lateral_stress_Pa"))
                if self.p > 0
                else True
            )
            if (self.held >= HOLD_CHUNKS and settled) or self.held >= HOLD_MAX_CHUNKS:
                self.stage = "shearing"
                self.origin = {"platen_strain": row["platen_strain"], "radius": row["wall_radius_m"]}
        now, end = self.target(row["time_s"]), self.target(row["time_s"] + dt_chunk)
        rise = (end - now) / dt_chunk
        v_max = self.plan.speed
        v_wall = WALL_SPEED_FACTOR * v_max
        radius = row["wall_radius_m"]
        area = 2.0 * math.pi * radius * self.plan.height * (1.0 - row["platen_strain"])
        contacts = row["side_contacts"] * self.wall_kn / area  # Pa/m, the wall's contacts
        if contacts <= 0.0:
            inward = v_wall if end > 0 else 0.0
        else:  # the contacts in series with the cylinder's own radial stiffness, about E / R
            stiffness = 1.0 / (1.0 / contacts + radius / self.case.material.young_modulus)
            gap = (end - row["lateral_stress_Pa"]) / (stiffness * dt_chunk)  # m/s that would close the gap in a chunk
            self.wall_integral = float(np.clip(self.wall_integral + WALL_INTEGRAL * gap, -v_wall, v_wall))
            inward = WALL_GAIN * gap + self.wall_integral + rise / stiffness
        self.r_rate = -float(np.clip(inward, -v_wall, v_wall))
        if self.stage == "shearing":
            self.velocity = v_max
        else:  # the platens follow the pressure
            rate = (
                rise + (end - row["axial_stress_Pa"]) / (SERVO_CHUNKS * dt_chunk)
            ) / self.case.material.young_modulus
            self.velocity = float(np.clip(rate * self.plan.height / 2.0, -v_max, v_max))

    def apply(self, lmp, row: dict) -> None:
        """The walls go on from where ``row`` found them at the speeds of the next chunk."""
        lmp.commands(
            [
                f"variable disp0 equal {row['platen_disp_m']:.17g}",
                f"variable t0 equal {row['time_s']:.17g}",
                f"variable platen_vel equal {self.velocity:.17g}",
                f"variable r0 equal {row['wall_radius_m']:.17g}",
                f"variable r_rate equal {self.r_rate:.17g}",
            ],
            "triaxial control",
        )

    def state(self) -> dict:
        return {
            "stage": self.stage,
            "velocity": self.velocity,
            "r_rate": self.r_rate,
            "held": self.held,
            "origin": self.origin,
            "wall_integral": self.wall_integral,
        }

    def restore(self, state: dict) -> None:
        self.stage, self.velocity, self.r_rate = state["stage"], state["velocity"], state["r_rate"]
        self.held, self.origin, self.wall_integral = state["held"], state["origin"], state["wall_integral"]

    def postfix(self, row: dict, peak: float) -> str:
        return (
            f"{self.stage}, q {row['deviator_Pa'] / 1e6:.3g} MPa at sigma_3 {row['lateral_stress_Pa'] / 1e6:.3g}, "
            f"peak {peak / 1e6:.3g}, broken {row['broken_bonds']}"
        )


def summarize(case: Case, run: RunFacts) -> dict:
    """Peak deviator q and axial stress sigma_1 = q + p at the peak, the strains there, the secant modulus of the
    deviatoric branch (0-40 % of q), the volumetric strain's turning point (onset of dilatancy) and the checks."""
    rows = [r for r in run.history.rows if r["stage"] == STAGES.index("shearing")] or run.history.rows
    q, ea, ev = series(rows, "deviator_Pa", "axial_strain", "volumetric_strain")
    ip = int(np.argmax(q))
    peak = float(q[ip])
    rising = slice(0, ip + 1)
    level = 0.4 * peak
    strain = interp_rising(q[rising], ea[rising], level)
    secant = float(level / strain) if strain > 0 else float("nan")
    iv = int(np.argmax(ev[rising]))
    p = case.loading.confining_stress
    q_checks = quasi_static_checks(
        [{**r, "stress_Pa": r["deviator_Pa"]} for r in rows], case.loading.quasi_static_ke_ratio
    )
    return {
        **run.common(case.meta.name, case.loading.test),
        "confining_stress_Pa": p,
        "peak_deviator_Pa": peak,
        "peak_axial_stress_Pa": float(rows[ip]["axial_stress_Pa"]),
        "lateral_stress_at_peak_Pa": float(rows[ip]["lateral_stress_Pa"]),
        "axial_strain_at_peak": float(ea[ip]),
        "volumetric_strain_at_peak": float(ev[ip]),
        "radial_strain_at_peak": float(rows[ip]["radial_strain"]),
        "secant_modulus_Pa": secant,
        "dilatancy_onset_axial_strain": float(ea[iv]),
        "dilatancy_onset_deviator_Pa": float(q[iv]),
        "final_deviator_fraction_of_peak": float(q[-1] / peak) if peak > 0 else float("nan"),
        "softened": bool(peak > 0 and q[ip:].min() < 0.95 * peak and ip < len(q) - 1),
        "n_broken_at_peak": int(rows[ip]["broken_bonds"]),
        "n_broken_end": int(rows[-1]["broken_bonds"]),
        **run.specimen_keys("porosity"),
        "platen_velocity_m_per_s": case.loading.velocity,
        **q_checks,
    }


def report(df, summary: dict, specimen: dict, folder) -> str:
    s = summary
    shearing = df[df["stage"] == STAGES.index("shearing")]
    plt = pyplot()
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(12.4, 4.4))
    ax.plot(shearing["axial_strain"] * 1e3, shearing["deviator_Pa"] / 1e6, color="C0")
    ax.set_xlabel("axial strain (per mille, compression positive)")
    ax.set_ylabel(r"deviator stress $q = \sigma_1 - \sigma_3$ (MPa)")
    ax.set_title(f"{s['case']}: triaxial, p = {s['confining_stress_Pa'] / 1e6:.3g} MPa")
    bx.plot(shearing["axial_strain"] * 1e3, shearing["volumetric_strain"] * 1e3, color="C1")
    bx.axhline(0.0, color="0.6", lw=0.8)
    bx.set_xlabel("axial strain (per mille)")
    bx.set_ylabel("volumetric strain (per mille, contraction positive)")
    bx.plot(
        [s["dilatancy_onset_axial_strain"] * 1e3],
        [shearing["volumetric_strain"].max() * 1e3],
        "kv",
        ms=6,
        label="onset of dilatancy (largest contraction)",
    )
    bx.axvline(s["axial_strain_at_peak"] * 1e3, color="C0", ls=":", lw=1.0, label="peak of q")
    bx.legend(fontsize=8, loc="lower center")
    bx.set_title("volumetric strain")
    finish(plt, fig, folder / "stress_strain.png")
    lines = [
        f"# {s['case']}: triaxial compression",
        "",
        "![stress-strain](stress_strain.png)",
        "",
        "| quantity | value |",
        "|---|---|",
        f"| confining pressure p (the lateral stress at the peak) | {fmt(s['confining_stress_Pa'], ' MPa', 1e6)} "
        f"({fmt(s['lateral_stress_at_peak_Pa'], ' MPa', 1e6)}) |",
        f"| peak deviator q | {fmt(s['peak_deviator_Pa'], ' MPa', 1e6)} (sigma_1 = "
        f"{fmt(s['peak_axial_stress_Pa'], ' MPa', 1e6)}) |",
        f"| axial strain at peak | {fmt(s['axial_strain_at_peak'])} |",
        f"| volumetric strain at peak | {fmt(s['volumetric_strain_at_peak'])} |",
        f"| onset of dilatancy (volumetric strain's maximum) | axial strain {fmt(s['dilatancy_onset_axial_strain'])}, "
        f"q {fmt(s['dilatancy_onset_deviator_Pa'], ' MPa', 1e6)} |",
        f"| secant modulus 0-40 % of q (platens) | {fmt(s['secant_modulus_Pa'], ' GPa', 1e9)} |",
        f"| broken bonds at peak / end | {s['n_broken_at_peak']} / {s['n_broken_end']} of {s['n_bonds']} |",
        f"| stop | {s['stop_reason']} "
        f"(final q {fmt(100 * s['final_deviator_fraction_of_peak'], ' %', 1, 3)} of peak) |",
        f"| kinetic energy / boundary work (median, limit {s['kinetic_to_work_limit']}) | "
        f"{fmt(s['kinetic_to_work_median_prepeak'])} |",
        "",
        f"{s['steps']} steps of {fmt(s['timestep_s'], ' s')}, platens at {s['platen_velocity_m_per_s']} m/s each, "
        f"{s['ranks']} rank(s), {fmt(s['wall_time_s'], ' s', 1, 3)} wall time.",
        "",
    ]
    return "\n".join(lines)


def headline(s: dict) -> str:
    return (
        f"p {s['confining_stress_Pa'] / 1e6:.3g} MPa: peak q {s['peak_deviator_Pa'] / 1e6:.3f} MPa "
        f"(sigma_1 {s['peak_axial_stress_Pa'] / 1e6:.3f} MPa) at axial strain {s['axial_strain_at_peak']:.5f}, "
        f"{s['n_broken_end']} broken bonds"
    )


def mohr_coulomb(rows: list[dict]) -> dict:
    """Friction angle and cohesion of the peaks sigma_1 against sigma_3 (the lateral stress measured at each peak):
    sigma_1 = sigma_c + k sigma_3 by
    least squares, k = (1 + sin phi) / (1 - sin phi), c = sigma_c (1 - sin phi) / (2 cos phi)."""
    s3 = np.array([r["lateral_stress_at_peak_Pa"] for r in rows], dtype=float)
    s1 = np.array([r["peak_axial_stress_Pa"] for r in rows], dtype=float)
    k, sigma_c = np.polyfit(s3, s1, 1)
    sin_phi = (k - 1.0) / (k + 1.0)
    phi = math.asin(min(max(sin_phi, -1.0), 1.0))
    fit = sigma_c + k * s3
    return {
        "points": [{"sigma_3_Pa": a, "sigma_1_Pa": b} for a, b in zip(s3.tolist(), s1.tolist())],
        "slope_k": float(k),
        "intercept_sigma_c_Pa": float(sigma_c),
        "friction_angle_deg": math.degrees(phi),
        "cohesion_Pa": float(sigma_c * (1.0 - sin_phi) / (2.0 * math.cos(phi))),
        "rms_residual_Pa": float(np.sqrt(np.mean((s1 - fit) ** 2))),
    }


def sweep_report(summaries: list[dict], out) -> list[str]:
    """After a sweep over the confinement: the Mohr-Coulomb fit (mohr_coulomb.json), sigma_1 against sigma_3
    and the fitted envelope in the Mohr plane (mohr_coulomb.png), and report lines."""
    done = sorted((s for s in summaries if s), key=lambda s: s["confining_stress_Pa"])
    if len({s["confining_stress_Pa"] for s in done}) < 2:
        return ["Mohr-Coulomb: needs complete runs at two confining pressures at least."]
    mc = mohr_coulomb(done)
    write_text(out / "mohr_coulomb.json", json.dumps(mc, indent=2) + "\n")
    plt = pyplot()
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(12.4, 4.6))
    s3 = np.array([p["sigma_3_Pa"] for p in mc["points"]]) / 1e6
    s1 = np.array([p["sigma_1_Pa"] for p in mc["points"]]) / 1e6
    grid = np.linspace(0.0, s3.max() * 1.1 + 1e-9, 50)
    ax.plot(s3, s1, "o", color="C0", label="peaks of the runs")
    ax.plot(
        grid,
        mc["intercept_sigma_c_Pa"] / 1e6 + mc["slope_k"] * grid,
        color="k",
        ls="--",
        label=rf"fit: $\sigma_1$ = {mc['intercept_sigma_c_Pa'] / 1e6:.3g} MPa + {mc['slope_k']:.3g} $\sigma_3$",
    )
    ax.set_xlabel(r"lateral stress at the peak $\sigma_3$ (MPa)")
    ax.set_ylabel(r"peak axial stress $\sigma_1$ (MPa)")
    ax.set_xlim(0.0, None)
    ax.set_title("peak strength against confinement")
    ax.legend(fontsize=8, loc="upper left")
    for a, b in zip(s3, s1):
        t = np.linspace(0.0, math.pi, 100)
        bx.plot(0.5 * (a + b) + 0.5 * (b - a) * np.cos(t), 0.5 * (b - a) * np.sin(t), color="C0", lw=1.0)
    sig = np.linspace(0.0, s1.max(), 50)
    phi = math.radians(mc["friction_angle_deg"])
    bx.plot(
        sig,
        mc["cohesion_Pa"] / 1e6 + sig * math.tan(phi),
        color="k",
        ls="--",
        label=rf"$\tau = c + \sigma \tan\varphi$: c = {mc['cohesion_Pa'] / 1e6:.3g} MPa, "
        rf"$\varphi$ = {mc['friction_angle_deg']:.1f}$^\circ$",
    )
    bx.set_xlabel(r"normal stress $\sigma$ (MPa, compression positive)")
    bx.set_ylabel(r"shear stress $\tau$ (MPa)")
    bx.set_aspect("equal")
    bx.set_xlim(0.0, 1.05 * s1.max())
    bx.set_ylim(0.0, 0.6 * s1.max())
    bx.set_title("Mohr circles at the peaks and the envelope")
    bx.legend(fontsize=8, loc="upper left")
    finish(plt, fig, out / "mohr_coulomb.png")
    return [
        "## Mohr-Coulomb envelope of the peaks",
        "",
        "![Mohr-Coulomb](mohr_coulomb.png)",
        "",
        "| sigma_3 (MPa) | sigma_1 at the peak (MPa) |",
        "|---|---|",
        *[f"| {p['sigma_3_Pa'] / 1e6:.3g} | {p['sigma_1_Pa'] / 1e6:.4g} |" for p in mc["points"]],
        "",
        f"Fit sigma_1 = {mc['intercept_sigma_c_Pa'] / 1e6:.4g} MPa + {mc['slope_k']:.4g} sigma_3 (rms residual "
        f"{mc['rms_residual_Pa'] / 1e6:.3g} MPa): friction angle {mc['friction_angle_deg']:.1f} deg, cohesion "
        f"{mc['cohesion_Pa'] / 1e6:.3g} MPa.",
        "",
    ]


TRIAXIAL_TABLE = Table(
    "Triaxial compression",
    (
        ("particles", lambda s: str(s["n_particles"])),
        ("p", lambda s: cell(s["confining_stress_Pa"], 1e6, 3, " MPa")),
        ("sigma_3 at peak", lambda s: cell(s["lateral_stress_at_peak_Pa"], 1e6, 4, " MPa")),
        ("peak q", lambda s: cell(s["peak_deviator_Pa"], 1e6, 4, " MPa")),
        ("sigma_1 at peak", lambda s: cell(s["peak_axial_stress_Pa"], 1e6, 4, " MPa")),
        ("axial strain at peak, 1e-3", lambda s: cell(s["axial_strain_at_peak"], 1e-3, 3)),
        ("secant modulus", lambda s: cell(s["secant_modulus_Pa"], 1e9, 4, " GPa")),
    ),
)

TRIAXIAL_COMPRESSION = LabTest(
    name="triaxial_compression",
    title="triaxial compression",
    section=TriaxialLoading,
    template="load_triaxial",
    plan=plan_triaxial,
    measure=TriaxialMeasure,
    summarize=summarize,
    report=report,
    headline=headline,
    sweep_keys=(
        "confining_stress_Pa",
        "peak_deviator_Pa",
        "peak_axial_stress_Pa",
        "axial_strain_at_peak",
        "volumetric_strain_at_peak",
        "quasi_static_ok",
    ),
    peak_key="peak_deviator_Pa",
    x_at_peak_key="axial_strain_at_peak",
    curve=None,
    sweep_report=sweep_report,
    table=TRIAXIAL_TABLE,
)
