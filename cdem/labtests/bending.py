"""Three- and four-point bending of a prism, plain or reinforced (EN 12390-5; thesis 4.3 and 4.4).

The beam rests on two support rollers and is loaded by one roller at mid-span or two at the thirds,
moving down; gravity, a settling hold before loading and bearing zones under the rollers are optional.
The mid-span deflection is read like an LVDT, against the supports.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import ClassVar, Literal, Optional

import numpy as np
from pydantic import Field

from cdem.generator.case import Case
from cdem.generator.case_geometry import bending_geometry, first_bending_period
from cdem.generator.loading import (
    GRAVITY,
    LoadingPlan,
    base_ctx,
    energy_sampling,
    mass_centre_z,
    plan_start,
    steel_groups,
    wall_ctx,
)
from cdem.generator.loading_section import Loading
from cdem.generator.render import num, render
from cdem.generator.specimen import Specimen
from cdem.postproc.flexural import summarize_bending
from cdem.postproc.hand_calc import (
    beam_of_case,
    concrete_of_case,
    cross_check,
    hand_calculation,
    load_point_deflection_at_yield,
)
from cdem.postproc.hand_calc import yield_travel_warnings as beam_warnings
from cdem.postproc.report_bending import (
    headline_bending,
    plot_force_displacement,
    report_markdown_bending,
)
from cdem.records import RunFacts
from cdem.running.measure import BendingMeasure, estimated_bending_peak
from cdem.running.progress import NONLINEAR, SOFTENING

from .base import Curve, LabTest, Table, cell


class BendingLoading(Loading):
    velocity_key = "roller_velocity"
    shape = "prism"
    on_rollers = True
    loading_rollers: ClassVar[int] = 0  # how many rollers press on the beam
    adaptive_rate_supported = True

    support_friction: float = Field(
        default=0.0,
        ge=0.0,
        le=10.0,
        description="friction coefficient between the beam and its support rollers; 0 (default): rollers free to "
        "turn, as a laboratory's are, so the supports carry no horizontal thrust (EN 12390-5, RILEM "
        "TC 50-FMC); the loading roller(s) keep contacts.friction",
    )
    ductility_stop: Optional[float] = Field(
        default=None,
        gt=1.0,
        le=100.0,
        description="reinforced beams: stop once the mid-span deflection reaches this multiple of its value at the "
        "first yield of a bar, or when a bar reaches steel.fracture_strain (max_displacement still bounds "
        "the travel)",
    )

    def check_case(self, case: Case) -> None:
        check_rollers(case, self.loading_rollers)
        if self.ductility_stop is not None and not case.has_steel:
            raise ValueError(
                f"loading.ductility_stop: needs reinforcement (the multiple of the bars' first-yield "
                f"deflection), got {self.ductility_stop:g} for a beam without steel"
            )

    def travel(self, case: Case, height: float | None = None) -> float:
        return self.max_displacement


class ThreePointLoading(BendingLoading):
    loading_rollers = 1

    test: Literal["three_point_bending"]


class FourPointLoading(BendingLoading):
    loading_rollers = 2

    test: Literal["four_point_bending"]


def check_rollers(case: Case, n_load: int) -> None:
    """Two supports under the beam and ``n_load`` loading rollers on it, none cutting into it, none too far
    off, the loads between the supports, and bearing zones that do not overlap."""
    L, s = case.loading, case.specimen
    rollers = case.rollers
    supports = [r for r in rollers if r.role == "support"]
    loads = [r for r in rollers if r.role == "load"]
    if len(supports) != 2 or len(loads) != n_load:
        raise ValueError(
            f"rollers: {L.test} needs 2 support rollers and {n_load} loading roller(s), "
            f"got {len(supports)} and {len(loads)}"
        )
    hx, _, hz = s.half_extents()
    tol = 1e-6
    for i, r in enumerate(rollers):
        if r.radius > 2 * hz:
            raise ValueError(
                f"rollers[{i}].radius: a roller larger than the specimen (radius {r.radius:g} m; at most "
                f"specimen.height = {2 * hz:g} m)"
            )
        if abs(r.x) >= hx:
            raise ValueError(
                f"rollers[{i}].x: roller outside the specimen (|x| must be < length/2 = {hx:g} m), got {r.x}"
            )
        if r.role == "support":
            top = r.z + r.radius
            if top > -hz + tol:
                raise ValueError(
                    f"rollers[{i}].z: support roller cuts into the specimen (its top z + radius = {top:g} m "
                    f"must be <= the bottom face {-hz:g} m)"
                )
            if top < -hz - 0.1 * 2 * hz:
                raise ValueError(
                    f"rollers[{i}].z: support roller too far below the specimen (top {top:g} m, bottom face {-hz:g} m; "
                    "allowed gap 0.1 x height)"
                )
        else:
            bottom = r.z - r.radius
            if bottom < hz - tol:
                raise ValueError(
                    f"rollers[{i}].z: loading roller cuts into the specimen (its bottom z - radius = {bottom:g} m "
                    f"must be >= the top face {hz:g} m)"
                )
            if bottom > hz + 0.1 * 2 * hz:
                raise ValueError(
                    f"rollers[{i}].z: loading roller too far above the specimen (bottom {bottom:g} m, top face "
                    f"{hz:g} m; "
                    "allowed gap 0.1 x height)"
                )
    xs = sorted(r.x for r in supports)
    span = xs[1] - xs[0]
    if span <= 0.0:
        raise ValueError(f"rollers: span (distance between the two supports) must be > 0, got {span:g} m")
    for i, a in enumerate(rollers):
        for j in range(i + 1, len(rollers)):
            b = rollers[j]
            if a.role == b.role and abs(a.x - b.x) < a.radius + b.radius:
                raise ValueError(
                    f"rollers[{j}].x: rollers[{i}] and rollers[{j}] overlap (their axes are {abs(a.x - b.x):g} m "
                    f"apart, less than the sum of their radii {a.radius + b.radius:g} m)"
                )
    for i, r in enumerate(rollers):
        if r.role == "load" and not xs[0] < r.x < xs[1]:
            raise ValueError(
                f"rollers[{i}].x: loading roller must lie between the supports ({xs[0]:g}, {xs[1]:g}) m, got {r.x}"
            )
    zone = L.bearing_zone
    if zone:
        if zone >= hz:
            raise ValueError(f"loading.bearing_zone: must be < height/2 = {hz:g} m, got {zone:g}")
        faces = [(r.x, -hz if r.role == "support" else hz) for r in rollers]
        for i in range(len(faces)):
            for j in range(i + 1, len(faces)):
                d = math.dist(faces[i], faces[j])
                if d <= 2.0 * zone:
                    raise ValueError(
                        f"loading.bearing_zone: the zones of rollers[{i}] and rollers[{j}] overlap (their contact "
                        f"lines are {d:g} m apart; bearing_zone must be < {d / 2:g} m), got {zone:g}"
                    )


def _lvdt_slab(spec: Specimen, x0: float, half_x: float, z_bottom: float, thickness: float) -> float:
    """z (m) of the mass centre of the concrete particles near the bottom face around x0."""
    return mass_centre_z(
        spec, (~spec.is_steel) & (np.abs(spec.x[:, 0] - x0) <= half_x) & (spec.x[:, 2] <= z_bottom + thickness)
    )


def roller_gap(spec: Specimen, x: float, z: float, radius: float) -> float:
    """Smallest surface gap (m) between a roller (axis along y at x, z) and the particles (negative: overlap)."""
    d = np.hypot(spec.x[:, 0] - x, spec.x[:, 2] - z) - radius - spec.r
    return float(d.min())


def seated_z(spec: Specimen, x: float, z: float, radius: float, up: bool) -> float:
    """z (m) of a roller moved vertically until it just touches the specimen (iterated: the nearest
    particle need not lie straight above or below the axis)."""
    for _ in range(100):
        gap = roller_gap(spec, x, z, radius)
        if abs(gap) < 1e-12:
            break
        z = z + gap if up else z - gap
    return z


def contact_line(x: float, z: float, radius: float, role: str) -> tuple[float, float]:
    """(x, z) m of the line where a roller meets the specimen: the top of a support, the bottom of a load."""
    return x, z + radius if role == "support" else z - radius


def bearing_bonds(spec: Specimen, lines: list[tuple[float, float]], zone: float) -> np.ndarray:
    """Mask of the concrete bonds whose two particles both lie within ``zone`` (m, in the x-z plane) of
    one contact line: the bonds a bearing plate keeps from breaking."""
    n_concrete_kinds = sum(1 for k, _, _ in spec.type_map.bond_kinds() if k == "concrete")
    near = np.zeros(spec.n, dtype=bool)
    for x, z in lines:
        near |= np.hypot(spec.x[:, 0] - x, spec.x[:, 2] - z) <= zone
    near &= ~spec.is_steel
    if not len(spec.bonds):
        return np.zeros(0, dtype=bool)
    return near[spec.bonds[:, 0]] & near[spec.bonds[:, 1]] & (spec.bond_types <= n_concrete_kinds)


# The beam settling onto its supports under gravity is slower than its first bending mode (first_bending_period):
# the overhangs' mass, the few particles that first touch each support and the assembly's own compliance
# there. Measured on 3pb_small_calibrated (span 200 mm, T1 0.33 ms), the supports' reaction approached the
# weight with a time constant of 0.56 ms under a drag of 26 us, as a mode of 2.3 T1 would: the drag damps a
# mode of SETTLING_PERIODS x T1 critically, and the hold lasts HOLD_PERIODS x T1 at least
SETTLING_PERIODS = 2.0
HOLD_PERIODS = 3.0  # holds shorter than this many first-mode periods leave the beam still sinking onto its supports


def plan_bending(
    case, spec, case_file, case_hash, data_file, chunk, restart_file, cmod: dict | None = None
) -> LoadingPlan:
    """Rollers (cylinders along y) as granular walls, supports fixed and the loading roller(s) moving down
    after a settling hold; an LVDT-like mid-span deflection relative to the supports; ``cmod``: a clip gauge
    across a notch's mouth (``cdem.labtests.notched.cmod_gauge``), or None."""
    L = case.loading
    # seating: each roller is moved along z until it touches the nearest particle (a lab seats the
    # beam on its supports and brings the loading roller into contact before the test starts)
    seated = [seated_z(spec, r.x, r.z, r.radius, up=r.role == "support") for r in case.rollers]
    data_specimen = None
    n_bearing = 0
    if L.bearing_zone:
        spec, n_bearing = _with_bearing_bonds(case, spec, seated)
        data_specimen, data_file = spec, "specimen/loading.data"
    start = plan_start(case, spec, chunk, bearing=bool(L.bearing_zone))
    model, table, w, dt, chunk = start.model, start.table, start.wall, start.timestep, start.chunk
    rollers = _roller_ctx(case, seated)
    lvdt, deflection0 = _lvdt_ctx(case, spec, rollers)
    weight = float(np.sum(spec.masses())) * GRAVITY if L.gravity else 0.0
    hold_steps = int(math.ceil(L.hold_steps_at(dt) / chunk)) * chunk  # the runner swaps damping at a chunk's end
    hold_time = hold_steps * dt
    # the beam's first bending mode sets both time scales of the start: the rollers' speed rises linearly
    # over one period T1, a ramp that leaves that mode unexcited (a step start sends a wave that can lift
    # the beam off its supports), and the settling drag damps critically a mode of SETTLING_PERIODS x T1
    period = first_bending_period(case)
    settle, after_hold = _settling(case, spec, period) if hold_steps and restart_file is None else (None, [])
    groups = steel_groups(spec)
    ctx = base_ctx(
        case, f"{L.test.replace('_', ' ')} loading", case_file, case_hash, data_file, restart_file, chunk, model, dt
    )
    ctx.update(
        velocity=num(L.roller_velocity),
        hold_time=num(hold_time),
        ramp_time=num(period),
        settle=settle,
        rollers=rollers,
        wall=wall_ctx(w),
        support_wall=wall_ctx(replace(w, friction=L.support_friction)),
        gravity=L.gravity,
        g=num(GRAVITY),
        lvdt=lvdt,
        deflection0=num(deflection0),
        cmod=cmod,
        cmod_control=L.control == "cmod",
        adaptive=num(L.adaptive_rate) if L.adaptive_rate is not None else None,
        n_steel=spec.n_steel,
        steel_types=f"{spec.type_map.n_concrete + 1}:{spec.type_map.n_types}" if spec.n_steel else "",
        steel_groups=groups,
        bearing={"zone": num(L.bearing_zone), "n_bonds": n_bearing} if L.bearing_zone else None,
        # the loading rollers move down at the roller velocity once the hold is over
        energy={
            **energy_sampling(case, chunk),
            "walls": [r["name"] for r in rollers],
            "gamma": num(L.local_damping),
            "gravity": num(GRAVITY) if L.gravity else None,
            # with a hold the runner creates the damping after the gravity fix, so it damps gravity too
            "gravity_after_damping": num(GRAVITY) if L.gravity and not settle else None,
            "boundary": "v_jack_speed*v_load_force",
        },
    )
    deck = render("lammps", "load_bending.lmp.j2", ctx)
    return LoadingPlan(
        deck,
        dt,
        chunk,
        len(spec.bonds),
        table,
        L.test,
        speed=L.velocity,
        travel=L.travel(case),
        rollers=[{k: r[k] for k in ("name", "role", "x", "z", "radius", "seating_shift")} for r in rollers],
        weight=weight,
        hold_time=hold_time,
        hold_steps=hold_steps,
        ramp_time=period,
        after_hold=after_hold,
        steel_types=groups,
        data_specimen=data_specimen,
        data_file=data_file,
        n_bearing_bonds=n_bearing,
        contact_table=model["contacts"],
        has_energy_budget=True,
    )


def _with_bearing_bonds(case, spec, seated: list[float]):
    """(the specimen with its bonds under the rollers' bearing zones given the bearing types, their count)."""
    lines = [contact_line(r.x, z, r.radius, r.role) for r, z in zip(case.rollers, seated)]
    mask = bearing_bonds(spec, lines, case.loading.bearing_zone)
    types = spec.bond_types.copy()
    types[mask] = spec.type_map.bearing_type(types[mask])
    return replace(spec, bond_types=types, n_bond_types=len(spec.type_map.bond_kinds(bearing=True))), int(mask.sum())


def _roller_ctx(case, seated: list[float]) -> list[dict]:
    """The deck's rollers: name (support1.., load1..), role, seated position (m) and its cylinder region."""
    hy = case.specimen.width / 2.0
    rollers = []
    count = {"support": 0, "load": 0}
    for r, z in zip(case.rollers, seated):
        count[r.role] += 1
        rollers.append(
            {
                "name": f"{r.role}{count[r.role]}",
                "role": r.role,
                "x": r.x,
                "z": z,
                "radius": r.radius,
                "seating_shift": z - r.z,
                "c1": num(r.x),
                "c2": num(z),
                "R": num(r.radius),
                "ylo": num(-hy - 2.0 * r.radius),
                "yhi": num(hy + 2.0 * r.radius),
            }
        )
    return rollers


def _lvdt_ctx(case, spec, rollers: list[dict]) -> tuple[dict, float]:
    """The LVDT slabs at mid-span (or the single load) and over the supports, and the initial deflection (m)."""
    sup_x = sorted(r["x"] for r in rollers if r["role"] == "support")
    load_x = [r["x"] for r in rollers if r["role"] == "load"]
    span = bending_geometry(case)["span_m"]
    x_mid = load_x[0] if len(load_x) == 1 else 0.5 * (sup_x[0] + sup_x[1])
    zbottom = float((spec.x[:, 2] - spec.r).min())
    r_mean = float(np.mean(spec.r[~spec.is_steel]))
    thickness = 2.5 * r_mean
    half_x = max(2.0 * r_mean, 0.03 * span)
    lvdt = {}
    for key, x0 in (("mid", x_mid), ("left", sup_x[0]), ("right", sup_x[1])):
        z0 = _lvdt_slab(spec, x0, half_x, zbottom, thickness)
        lvdt[key] = {
            "x": [num(x0 - half_x), num(x0 + half_x)],
            "z": [num(zbottom - 1.0), num(zbottom + thickness)],
            "z0": z0,
        }
    return lvdt, 0.5 * (lvdt["left"]["z0"] + lvdt["right"]["z0"]) - lvdt["mid"]["z0"]


def _settling(case, spec, period: float) -> tuple[dict, list[str]]:
    """The settling hold's drag (critical for a mode of SETTLING_PERIODS x the first period, s) and the
    commands that end it (the loading's local damping from then on)."""
    tau = SETTLING_PERIODS * period / (4.0 * math.pi)
    masses = spec.masses()
    scale = [
        {"type": int(t), "factor": num(float(masses[spec.types == t].mean()) / tau)} for t in np.unique(spec.types)
    ]
    settle = {"tau": num(tau), "scale": scale, "period": num(SETTLING_PERIODS * period)}
    damping = num(case.loading.local_damping)
    return settle, ["unfix settle", f"fix damping all damping/cundall {damping} {damping}"]


def start_warnings(case: Case) -> list[str]:
    """Warnings for a bending case under gravity whose settling hold is too short for the beam to come to rest
    on its supports (see HOLD_PERIODS). A hold given in steps is not checked: its length in seconds waits
    for the packed specimen's time step."""
    L = case.loading
    if not L.gravity or L.hold_steps:
        return []
    period = first_bending_period(case)
    if L.hold_time is not None and L.hold_time >= HOLD_PERIODS * period:
        return []
    given = (
        f"loading.hold_time = {L.hold_time:g} s" if L.hold_time is not None else "no settling hold (loading.hold_time)"
    )
    return [
        f"{given} with gravity on: the beam's first bending mode has a period of {period:.3g} s, and the supports "
        f"carry its weight only after about {HOLD_PERIODS:g} periods; give loading.hold_time of at least "
        f"{HOLD_PERIODS * period:.3g} s (or set loading.gravity = false)"
    ]


def summarize(case: Case, run: RunFacts) -> dict:
    """The bending summary and its hand-calculation cross-check (the concrete of the folder's calibration
    record when it has one)."""
    out = summarize_bending(case, run)
    out["hand_calculation"] = cross_check(case, out, run.folder)
    return out


def report(df, summary: dict, specimen: dict, folder) -> str:
    plot_force_displacement(df, summary, folder / "force_displacement.png")
    return report_markdown_bending(summary, specimen)


def warnings(case: Case) -> list[str]:
    """A settling hold too short for the beam, a jack that stops before the bars yield."""
    return start_warnings(case) + beam_warnings(case)


BENDING_KEYS = ("peak_force_N", "displacement_at_peak_m", "initial_stiffness_N_per_m")
BENDING_CURVE = Curve(
    "bending",
    "jack_disp_m",
    "load_force_N",
    "jack displacement (mm)",
    "force (kN)",
    1e3,
    1e-3,
    "displacement_at_peak",
    "peak_force",
)


def _first_yield(s: dict) -> str:
    """The bars' first yield against the hand calculation's; empty for a beam without bars."""
    hand = cell(s.get("hand_calculation", {}).get("yield_force_N"), 1e3, 3, " kN")
    if "steel_yielded" not in s:
        return ""
    return (
        f"{cell(s.get('steel_yield_force_N'), 1e3, 4, ' kN')} (hand {hand})"
        if s["steel_yielded"]
        else f"not reached (hand {hand})"
    )


def _against_hand(s: dict, key: str) -> float | None:
    return s.get("hand_calculation", {}).get("dem_over_hand", {}).get(key)


BENDING_TABLE = Table(
    "Bending",
    (
        ("particles", lambda s: f"{s['n_particles']} + {s.get('n_steel', 0)} steel"),
        (
            "peak force (dissertation)",
            lambda s: (
                cell(s["peak_force_N"], 1e3, 4, " kN")
                + (
                    f" ({cell(s['reference']['peak_force_N'], 1e3, 3, ' kN')})"
                    if (s.get("reference") or {}).get("peak_force_N")
                    else ""
                )
            ),
        ),
        (
            "mid-span stiffness",
            lambda s: (
                f"{cell(s['initial_stiffness_N_per_m'], 1e6, 4, ' kN/mm')} "
                f"(x{cell(_against_hand(s, 'stiffness'), 1, 3)} hand)"
            ),
        ),
        (
            "cracking load",
            lambda s: (
                f"{cell(s.get('cracking_force_N'), 1e3, 4, ' kN')} (x{cell(_against_hand(s, 'cracking_force'), 1, 3)} "
                f"hand at ft, x{cell(_against_hand(s, 'cracking_force_size_effect'), 1, 3)} with the size effect)"
            ),
        ),
        ("first yield of the bars", _first_yield),
        ("modulus of rupture", lambda s: cell(s["modulus_of_rupture_Pa"], 1e6, 4, " MPa")),
    ),
)


def stop_travel(case: Case) -> float | None:
    """m the jack travels to the expected stop (seating left out): a plain beam to its estimated peak at the
    hand calculation's stiffness, x NONLINEAR and SOFTENING as the progress estimate; a reinforced beam with
    a ductility stop to that multiple of the hand calculation's deflection at first yield; None otherwise
    (a reinforced beam runs to its travel limit)."""
    beam = beam_of_case(case)
    hand = hand_calculation(beam, concrete_of_case(case))
    if not case.reinforcement.bars:
        return (1.0 + SOFTENING) * NONLINEAR * estimated_bending_peak(case) / hand["stiffness_N_per_m"]
    ductility = getattr(case.loading, "ductility_stop", None)
    if ductility is None:
        return None
    return ductility * load_point_deflection_at_yield(beam, hand)


THREE_POINT_BENDING = LabTest(
    name="three_point_bending",
    title="three-point bending",
    section=ThreePointLoading,
    template="load_bending",
    plan=plan_bending,
    measure=BendingMeasure,
    summarize=summarize,
    report=report,
    headline=headline_bending,
    sweep_keys=BENDING_KEYS,
    peak_key="peak_force_N",
    x_at_peak_key="displacement_at_peak_m",
    curve=BENDING_CURVE,
    warnings=warnings,
    findings={
        "rosette": "rosette maxima at 0, 20 and 180 deg in the x-z plane (Figure 65); zz stress the highest "
        "in the measurement sphere; crack opening diameters 4.0-5.1 mm",
        "energy": "strain energy peaks of 0.081 J in the contact springs and 0.122 J in the bonds (Figure 66)",
    },
    table=BENDING_TABLE,
    stop_travel=stop_travel,
)

FOUR_POINT_BENDING = LabTest(
    name="four_point_bending",
    title="four-point bending",
    section=FourPointLoading,
    template="load_bending",
    plan=plan_bending,
    measure=BendingMeasure,
    summarize=summarize,
    report=report,
    headline=headline_bending,
    sweep_keys=BENDING_KEYS,
    peak_key="peak_force_N",
    x_at_peak_key="displacement_at_peak_m",
    curve=BENDING_CURVE,
    warnings=warnings,
    findings={"rosette": "no rosette is given for the reinforced beam"},
    table=BENDING_TABLE,
    stop_travel=stop_travel,
)
