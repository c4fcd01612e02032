"""Plans of the loading stage: coefficient tables, time step, measurement groups, and the rendered deck.

``plan_loading`` picks the test from ``case.loading.test``:

- uniaxial compression: planar platens at both ends, gauge slabs at +-gauge_fraction x height;
- three- and four-point bending: rollers (cylinders along y) as granular walls, supports fixed and
  loading roller(s) moving down; an LVDT-like mid-span deflection relative to the supports;
- bar tension: the spheres at both ends of a steel bar are grips moving apart; a gauge in the middle.

Every number in a deck is decided here; the templates hold syntax only. SI units.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from .case import BENDING, Case, bending_geometry, first_bending_period
from cdem.paths import PLUGIN_FILE

from .micro import (CDEM_BOND_STATE_SIZE, CdemBondCoeffs, bond_coeffs, cdem_bond_stiffness, contact_coeffs,
                    steel_bond_coeffs, type_pairs, wall_coeffs)
from .timestep import LEVER_OF_STYLE, BondStiffness, eigen_timestep, legacy_timestep, levers, stability_timestep
from .render import header_context, num, render
from .specimen import Specimen

GRAVITY = 9.81  # m/s^2, along -z


@dataclass
class LoadingPlan:
    deck: str
    timestep: float  # s
    chunk: int  # steps per history row (the deck's thermo and break-record interval)
    n_bonds: int
    bond_table: list[dict]  # per bond type, for the report
    test: str
    # uniaxial
    height: float = 0.0  # m, initial specimen height between platens
    # bending
    rollers: list[dict] = field(default_factory=list)  # name, role, x, z, radius, seating_shift (m)
    weight: float = 0.0  # N, specimen weight (0 without gravity)
    hold_time: float = 0.0  # s before the loading roller moves
    hold_steps: int = 0  # steps of the hold (a multiple of the chunk)
    ramp_time: float = 0.0  # s over which the loading rollers' speed rises from 0 once the hold is over
    after_hold: list[str] = field(default_factory=list)  # commands the runner sends when the hold ends
    steel_types: list[dict] = field(default_factory=list)  # atom type, radius, area
    # a loading-stage copy of the specimen the runner writes to ``data_file`` before the deck runs
    # (bending with bearing zones: their bonds get the unbreakable bearing types); None: the specimen's own file
    data_specimen: Specimen | None = None
    data_file: str = ""
    n_bearing_bonds: int = 0
    # pair coefficients per type pair (i, j, kn N/m, eta 1/s, kt N/m, friction), for the energy budget
    contact_table: list[dict] = field(default_factory=list)
    has_energy_budget: bool = False  # the deck sums the walls' work, local damping and gravity (_energy.lmp.j2)


def _type_radius_density(spec: Specimen) -> tuple[np.ndarray, np.ndarray]:
    """Representative radius (m) and density (kg/m^3) of every atom type (1-based index - 1)."""
    tm = spec.type_map
    reps = list(spec.classes.representative) if spec.classes is not None else []
    rho = [spec.density] * tm.n_concrete
    dens = spec.densities()
    for k, r in enumerate(tm.steel_radii):
        t = tm.n_concrete + 1 + k
        reps.append(r)
        sel = spec.types == t
        rho.append(float(dens[sel].mean()) if sel.any() else spec.density)
    return np.array(reps), np.array(rho)


# per-atom columns of every frame (periodic dumps, and the initial, peak and final frames the runner writes)
FRAME_COLUMNS = ("id type radius x y z vx vy vz fx fy fz omegax omegay omegaz c_bonds_per_atom c_contacts "
                 + " ".join(f"c_stress[{k}]" for k in range(1, 7)))

# strength factor of the unbreakable bearing bonds (their stiffness is that of the concrete bonds)
BEARING_STRENGTH_FACTOR = 1e6


@dataclass(frozen=True)
class Stiffness:
    """What the time step rules need: per bond springs and levers (``bonds``: with the contact spring
    a bonded pair keeps in bond style cdem; ``legacy``: bond springs only, as the first rule took them),
    and the largest viscous damping ratio of any contact or bond."""

    bonds: BondStiffness
    legacy: BondStiffness
    damping_ratio: float


def model_context(case: Case, spec: Specimen, bearing: bool = False) -> tuple[dict, list[dict], Stiffness]:
    """Pair and bond coefficients for every type pair (shared by all loading decks).

    ``bearing``: the specimen carries the bearing bond types (bending with `loading.bearing_zone`).
    Returns (template context, bond table, the springs the time step rules need).
    """
    tm = spec.type_map
    reps, rho = _type_radius_density(spec)
    steel_t = set(range(tm.n_concrete + 1, tm.n_types + 1))
    contacts = []
    contact_by_pair: dict[tuple[int, int], object] = {}
    for i, j in type_pairs(tm.n_types):
        ra, rb = reps[i - 1], reps[j - 1]
        si, sj = i in steel_t, j in steel_t
        if not si and not sj:
            c = contact_coeffs(ra, rb, case.contact_modulus, case.contact_ratio, case.contacts.friction,
                               case.contacts.damping_ratio, rho[i - 1], rho[j - 1])
        elif si and sj:
            st = case.steel
            c = contact_coeffs(ra, rb, st.young_modulus, 2.0 * (1.0 + st.poisson_ratio), 0.0, st.damping_ratio,
                               rho[i - 1], rho[j - 1])
        else:
            f = case.interface
            c = contact_coeffs(ra, rb, f.young_modulus, f.stiffness_ratio, f.friction, f.damping_ratio,
                               rho[i - 1], rho[j - 1])
        mu_r = case.contacts.rolling_friction if not si and not sj else None
        # rolling resistance (sds: k_roll N/m, gamma_roll, mu_r) and twisting from the tangential model (marshall)
        extra = f" rolling sds {num(c.kt)} 0.0 {num(mu_r)} twisting marshall" if mu_r else ""
        contacts.append({"i": i, "j": j, "kn": num(c.kn), "eta": num(c.eta), "kt": num(c.kt), "friction": num(c.friction),
                         "extra": extra})
        contact_by_pair[(i, j)] = c

    lengths = np.linalg.norm(spec.x[spec.bonds[:, 0]] - spec.x[spec.bonds[:, 1]], axis=1) if len(spec.bonds) else np.empty(0)
    bonds, table = [], []
    kinds = tm.bond_kinds(bearing)
    own_style = case.own_bond_style
    for k, (kind, i, j) in enumerate(kinds, start=1):
        ra, rb = reps[i - 1], reps[j - 1]
        if own_style:
            b = _cdem_kind_coeffs(case, kind)
            style = "cdem"
        elif kind in ("concrete", "bearing"):
            f = BEARING_STRENGTH_FACTOR if kind == "bearing" else 1.0
            b = bond_coeffs(ra, rb, case.bond_modulus, case.bond_ratio, case.bonds.radius_multiplier,
                            f * case.bonds.tensile_strength, f * case.bonds.cohesion, case.bond_damping,
                            rho[i - 1], rho[j - 1])
            style = "bpm/rotational"
        elif kind == "interface":
            f = case.interface
            b = bond_coeffs(ra, rb, f.young_modulus, f.stiffness_ratio, 1.0, f.tensile_strength, f.cohesion,
                            f.damping_ratio, rho[i - 1], rho[j - 1])
            style = "bpm/rotational"
        else:
            st = case.steel
            sel = spec.bond_types == k
            pitch = float(np.median(lengths[sel])) if sel.any() else ra + rb
            ma = 4.0 / 3.0 * math.pi * ra**3 * rho[i - 1]
            mb = 4.0 / 3.0 * math.pi * rb**3 * rho[j - 1]
            b = steel_bond_coeffs(ra, rb, pitch, st.young_modulus, st.yield_strength, st.fracture_strain,
                                  st.damping_ratio, ma, mb)
            style = "bpm/spring/plastic"
        bonds.append({"type": k, "style": style, "args": " ".join(num(v) for v in b.args())})
        table.append({"bond_type": k, "kind": kind, "types": [i, j], "radius_a_m": float(ra), "radius_b_m": float(rb),
                      "style": style, **b.__dict__})
    # in bond style cdem bonded pairs keep their contact; steel spheres of a bar overlap (pitch < diameter),
    # so steel never touches steel there: its bonds carry it
    exclude = [(i, j) for i, j in type_pairs(tm.n_types) if i in steel_t and j in steel_t] if own_style else []
    styles = sorted({b["style"] for b in bonds}) or (["cdem"] if own_style else ["bpm/rotational"])
    hybrid = len(styles) > 1
    if not hybrid:
        for b in bonds:
            b["style"] = ""

    stiffness = _bond_stiffness(case, spec, table, lengths, contact_by_pair, exclude)
    degree = np.bincount(spec.bonds.ravel()).max() if len(spec.bonds) else 1
    ctx = {
        "own_style": own_style,
        "bond_model": " and ".join(m for m in (case.bonds.model if case.bonds is not None else None,
                                                 "steel" if case.has_steel and case.steel_bond == "cdem" else None) if m),
        "plugin_file": PLUGIN_FILE if own_style else "",
        # per-atom bond state: every bond of the most bonded particle (newton_bond off keeps both ends)
        "state_columns": int(degree) * CDEM_BOND_STATE_SIZE,
        "hybrid": hybrid,
        "has_rotational": "bpm/rotational" in styles,
        "has_steel_bonds": "bpm/spring/plastic" in styles,
        "exclude_pairs": exclude,
        "contacts": contacts,
        "bonds": bonds,
        "friction": num(case.contacts.friction if case.contacts is not None else 0.0),
        "skin": num(max(0.2 * float(spec.r.min()), 1.5 * (case.bonds.gap if case.bonds is not None else 0.0))),
    }
    return ctx, table, stiffness


def _bond_stiffness(case: Case, spec: Specimen, table: list[dict], lengths: np.ndarray, contact_by_pair: dict,
                    exclude: list[tuple[int, int]]) -> Stiffness:
    """Per bond: normal, shear, bending and twisting springs and the lever arms of its style
    (generator/timestep.py). In bond style cdem a bonded pair keeps its contact (PFC's parallel bond):
    its contact springs act in parallel at the same point."""
    nb = len(spec.bonds)
    kn, ks, kb, kt = (np.zeros(nb) for _ in range(4))
    ckn, ckt = np.zeros(nb), np.zeros(nb)
    la, lb = np.zeros(nb), np.zeros(nb)
    bt = spec.bond_types - 1 if nb else np.empty(0, dtype=int)
    ra = spec.r[spec.bonds[:, 0]] if nb else np.empty(0)
    rb = spec.r[spec.bonds[:, 1]] if nb else np.empty(0)
    zeta = [case.bond_damping] if case.bonds is not None else []
    for k, t in enumerate(table):
        sel = bt == k
        if not sel.any():
            continue
        if t["style"] == "cdem":
            c = _cdem_kind_coeffs(case, t["kind"])
            kn[sel], ks[sel], kb[sel] = cdem_bond_stiffness(ra[sel], rb[sel], c, lengths[sel])
            rbond = c.multiplier * np.minimum(ra[sel], rb[sel])
            kt[sel] = ks[sel] * rbond**2 / 2.0 if c.model != "hentz" else 0.0
            pair = tuple(sorted(t["types"]))
            if pair not in exclude:
                cc = contact_by_pair[pair]
                ckn[sel], ckt[sel] = cc.kn, cc.kt
        elif t["style"] == "bpm/rotational":
            kn[sel] = t["kr"] / lengths[sel]
            ks[sel] = t["ks"] / lengths[sel]
            kb[sel] = t["kb"]
            kt[sel] = t["kt"]
        else:
            kn[sel] = t["k"] / lengths[sel]
        la[sel], lb[sel] = levers(LEVER_OF_STYLE[t["style"]], ra[sel], rb[sel], lengths[sel])
    if case.has_concrete:
        zeta.append(case.contacts.damping_ratio)
    if case.steel is not None:
        zeta.append(case.steel.damping_ratio)
    if case.interface is not None:
        zeta.append(case.interface.damping_ratio)
    pairs = spec.bonds if nb else np.empty((0, 2), dtype=int)
    half = 0.5 * lengths if nb else np.empty(0)
    return Stiffness(bonds=BondStiffness(pairs, kn + ckn, ks + ckt, kb, kt, la, lb),
                     legacy=BondStiffness(pairs, kn, ks, kb, kt, half, half),
                     damping_ratio=float(max(zeta, default=0.0)))


def _cdem_coeffs(case: Case, strength_factor: float) -> CdemBondCoeffs:
    """Bond style cdem coefficients of the concrete bonds (strengths x ``strength_factor``: bearing bonds)."""
    b = case.bonds
    return CdemBondCoeffs(b.model, case.bond_modulus, case.bond_ratio, b.radius_multiplier, strength_factor * b.tensile_strength,
                          strength_factor * b.cohesion, b.friction_angle, b.beta, case.bond_damping, b.softening_factor,
                          b.strength_scatter or 0.0, case.meta.seed)


def _cdem_kind_coeffs(case: Case, kind: str) -> CdemBondCoeffs:
    """Bond style cdem coefficients of one bond kind: concrete, bearing (unbreakable concrete), interface, steel."""
    if kind == "interface":
        return _cdem_interface_coeffs(case)
    if kind == "steel":
        return _cdem_steel_coeffs(case)
    return _cdem_coeffs(case, BEARING_STRENGTH_FACTOR if kind == "bearing" else 1.0)


def _cdem_interface_coeffs(case: Case) -> CdemBondCoeffs:
    """Bond style cdem coefficients of the steel-concrete bonds: the concrete's bond model (and its moment
    factor and softening) with the [interface] constants, unit radius multiplier."""
    b, f = case.bonds, case.interface
    return CdemBondCoeffs(b.model, f.young_modulus, f.stiffness_ratio, 1.0, f.tensile_strength, f.cohesion,
                          f.friction_angle, b.beta, f.damping_ratio, b.softening_factor, 0.0, case.meta.seed)


def _cdem_steel_coeffs(case: Case) -> CdemBondCoeffs:
    """Bond style cdem coefficients of the steel bonds (model 3): E, kn/ks = E / G = 2 (1 + nu), the member's
    radius (multiplier 1: the smaller sphere's, the bar's), yield and shear yield stress, fracture strain."""
    st = case.steel
    return CdemBondCoeffs("steel", st.young_modulus, 2.0 * (1.0 + st.poisson_ratio), 1.0, st.yield_strength,
                          case.steel_shear_yield, 0.0, 1.0, st.damping_ratio, st.fracture_strain, 0.0, case.meta.seed)


def timestep_of(case: Case, spec: Specimen, stiffness: Stiffness, wall=None) -> float:
    """s: the loading step by ``loading.timestep_rule`` x ``loading.timestep_safety`` (generator/timestep.py).
    ``wall``: the contact coefficients of a platen or roller every particle may touch."""
    rule, safety = case.loading.timestep_rule, case.loading.safety
    masses = spec.masses()
    if rule == "legacy":
        return safety * legacy_timestep(spec.r, masses, stiffness.legacy, extra_k=wall.kn if wall is not None else 0.0)
    if rule == "eigen":
        return safety * eigen_timestep(spec.x, spec.r, masses, stiffness.bonds, stiffness.damping_ratio,
                                       wall_kn=wall.kn if wall is not None else 0.0,
                                       wall_kt=wall.kt if wall is not None else 0.0)
    return safety * stability_timestep(spec.r, masses, stiffness.bonds, stiffness.damping_ratio,
                                       wall_kn=wall.kn if wall is not None else 0.0,
                                       wall_kt=wall.kt if wall is not None else 0.0)


def _concrete_wall(case: Case, spec: Specimen):
    conc = ~spec.is_steel
    r = spec.r[conc]
    r_wall = float(np.average(r, weights=r**3))
    return wall_coeffs(r_wall, case.contact_modulus, case.contact_ratio, case.contacts.friction,
                       case.contacts.damping_ratio, case.material.density)


def _wall_ctx(w) -> dict:
    return {"kn": num(w.kn), "eta": num(w.eta), "kt": num(w.kt), "friction": num(w.friction)}


def _mass_centre_z(spec: Specimen, sel: np.ndarray) -> float:
    """z (m) of the mass centre of the selected particles (equal density: weights r^3, as the engine's xcm)."""
    m = spec.r[sel] ** 3
    return float(np.sum(spec.x[sel, 2] * m) / np.sum(m))


def _slab_mass_centre(spec: Specimen, centre: float, half: float) -> float:
    """z (m) of the mass centre of the particles whose centre lies within +-half of ``centre``."""
    return _mass_centre_z(spec, np.abs(spec.x[:, 2] - centre) <= half)


def plan_loading(case: Case, spec: Specimen, case_file: str, case_hash: str, data_file: str,
                 chunk: int | None = None, restart_file: str | None = None) -> LoadingPlan:
    """The loading deck and what the runner needs to drive it. ``chunk``: steps per history row;
    None takes the case's (``output.chunk_steps`` at the plan's time step); a resumed run passes
    the chunk of the run it continues."""
    test = case.loading.test
    if test == "uniaxial_compression":
        return _plan_uniaxial(case, spec, case_file, case_hash, data_file, chunk, restart_file)
    if test == "uniaxial_tension":
        return _plan_tension(case, spec, case_file, case_hash, data_file, chunk, restart_file)
    if test == "brazilian_splitting":
        return _plan_brazilian(case, spec, case_file, case_hash, data_file, chunk, restart_file)
    if test in BENDING:
        return _plan_bending(case, spec, case_file, case_hash, data_file, chunk, restart_file)
    return _plan_bar_tension(case, spec, case_file, case_hash, data_file, chunk, restart_file)


def _base_ctx(case: Case, stage: str, case_file: str, case_hash: str, data_file: str, restart_file: str | None,
              chunk: int, model: dict, dt: float) -> dict:
    ctx = header_context(stage, case_file, case.meta.name, case_hash, case.meta.seed)
    ctx.update(model)
    ctx.update(data_file=data_file, restart_file=restart_file, dump_every=case.output.dump_every,
               local_damping=num(case.loading.local_damping), timestep=num(dt), thermo_every=chunk,
               broken_every=chunk, frame_columns=FRAME_COLUMNS)
    return ctx


def _energy_sampling(case: Case, chunk: int) -> dict:
    """fix ave/time arguments of the energy budget's powers: every ``output.energy_every`` steps,
    averaged over the chunk."""
    every = case.output.energy_every if chunk % case.output.energy_every == 0 else 1
    return {"every": every, "samples": chunk // every}


def _cylinder_gauges(case: Case, spec: Specimen) -> dict:
    """Ends, height and area of a cylinder, and its gauge slabs (at +-gauge_fraction x height) and
    mid-height slab for the lateral strain, as template context (m, m^2)."""
    ztop = float((spec.x[:, 2] + spec.r).max())
    zbottom = float((spec.x[:, 2] - spec.r).min())
    height = ztop - zbottom
    half = max(2.0 * float(np.mean(spec.r)), 0.04 * height)
    zc = 0.5 * (ztop + zbottom)
    z_lo = zc - case.loading.gauge_fraction * height
    z_hi = zc + case.loading.gauge_fraction * height
    zl = _slab_mass_centre(spec, z_lo, half)
    zh = _slab_mass_centre(spec, z_hi, half)
    mid = np.abs(spec.x[:, 2] - zc) <= half
    rho_mid0 = float(np.mean(np.hypot(spec.x[mid, 0], spec.x[mid, 1])))
    return {"ztop": ztop, "zbottom": zbottom, "height": height, "area": math.pi * (case.specimen.diameter / 2.0) ** 2,
            "gauge_low": [num(z_lo - half), num(z_lo + half)], "gauge_high": [num(z_hi - half), num(z_hi + half)],
            "gauge_mid": [num(zc - half), num(zc + half)], "gauge_length": num(zh - zl), "rho_mid0": num(rho_mid0)}


def _plan_uniaxial(case, spec, case_file, case_hash, data_file, chunk, restart_file) -> LoadingPlan:
    L = case.loading
    model, table, stiffness = model_context(case, spec)
    w = _concrete_wall(case, spec)
    # each particle: its bonds plus at most one platen contact
    dt = timestep_of(case, spec, stiffness, w)
    chunk = chunk or case.output.chunk_steps(dt)
    g = _cylinder_gauges(case, spec)
    height = g["height"]
    ctx = _base_ctx(case, "uniaxial loading", case_file, case_hash, data_file, restart_file, chunk, model, dt)
    ctx.update(g)
    servo = L.control == "stress_rate"
    ctx.update(
        velocity=num(L.platen_velocity),
        time0="0",
        servo={"rate": num(L.stress_rate)} if servo else None,
        ztop=num(g["ztop"]),
        zbottom=num(g["zbottom"]),
        wall=_wall_ctx(w),
        area=num(g["area"]),
        height=num(height),
        energy={**_energy_sampling(case, chunk), "walls": ["top", "bottom"], "gamma": num(L.local_damping), "gravity": None,
                "gravity_after_damping": None,
                "boundary": f"{'v_platen_vel' if servo else num(L.platen_velocity)}*(v_top_force+v_bottom_force)"},
    )
    deck = render("lammps", "load_ucs.lmp.j2", ctx)
    return LoadingPlan(deck, dt, chunk, len(spec.bonds), table, L.test, height=height, contact_table=model["contacts"],
                       has_energy_budget=True)


def _lvdt_slab(spec: Specimen, x0: float, half_x: float, z_bottom: float, thickness: float) -> float:
    """z (m) of the mass centre of the concrete particles near the bottom face around x0."""
    return _mass_centre_z(spec, (~spec.is_steel) & (np.abs(spec.x[:, 0] - x0) <= half_x)
                          & (spec.x[:, 2] <= z_bottom + thickness))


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


def _plan_bending(case, spec, case_file, case_hash, data_file, chunk, restart_file) -> LoadingPlan:
    L = case.loading
    s = case.specimen
    hy = s.width / 2.0
    # seating: each roller is moved along z until it touches the nearest particle (a lab seats the
    # beam on its supports and brings the loading roller into contact before the test starts)
    seated = [seated_z(spec, r.x, r.z, r.radius, up=r.role == "support") for r in case.rollers]
    data_specimen = None
    n_bearing = 0
    if L.bearing_zone:
        lines = [contact_line(r.x, z, r.radius, r.role) for r, z in zip(case.rollers, seated)]
        mask = bearing_bonds(spec, lines, L.bearing_zone)
        n_bearing = int(mask.sum())
        types = spec.bond_types.copy()
        types[mask] = spec.type_map.bearing_type(types[mask])
        spec = replace(spec, bond_types=types, n_bond_types=len(spec.type_map.bond_kinds(bearing=True)))
        data_specimen, data_file = spec, "specimen/loading.data"
    model, table, stiffness = model_context(case, spec, bearing=bool(L.bearing_zone))
    w = _concrete_wall(case, spec)
    dt = timestep_of(case, spec, stiffness, w)
    chunk = chunk or case.output.chunk_steps(dt)
    rollers = []
    n_sup = n_load = 0
    for r in case.rollers:
        if r.role == "support":
            n_sup += 1
            name = f"support{n_sup}"
        else:
            n_load += 1
            name = f"load{n_load}"
        z = seated[len(rollers)]
        rollers.append({"name": name, "role": r.role, "x": r.x, "z": z, "radius": r.radius, "seating_shift": z - r.z,
                        "c1": num(r.x), "c2": num(z), "R": num(r.radius),
                        "ylo": num(-hy - 2.0 * r.radius), "yhi": num(hy + 2.0 * r.radius)})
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
        lvdt[key] = {"x": [num(x0 - half_x), num(x0 + half_x)], "z": [num(zbottom - 1.0), num(zbottom + thickness)], "z0": z0}
    deflection0 = 0.5 * (lvdt["left"]["z0"] + lvdt["right"]["z0"]) - lvdt["mid"]["z0"]
    weight = float(np.sum(spec.masses())) * GRAVITY if L.gravity else 0.0
    hold_steps = int(math.ceil(L.hold_steps_at(dt) / chunk)) * chunk  # the runner swaps damping at a chunk's end
    hold_time = hold_steps * dt
    # the beam's first bending mode sets both time scales of the start: the rollers' speed rises linearly
    # over one period T1, a ramp that leaves that mode unexcited (a step start sends a wave that can lift
    # the beam off its supports), and the settling drag damps critically a mode of SETTLING_PERIODS x T1
    period = first_bending_period(case)
    settle = None
    after_hold: list[str] = []
    if hold_steps and restart_file is None:
        tau = SETTLING_PERIODS * period / (4.0 * math.pi)
        masses = spec.masses()
        scale = [{"type": int(t), "factor": num(float(masses[spec.types == t].mean()) / tau)}
                 for t in np.unique(spec.types)]
        settle = {"tau": num(tau), "scale": scale, "period": num(SETTLING_PERIODS * period)}
        after_hold = ["unfix settle", f"fix damping all damping/cundall {num(L.local_damping)} {num(L.local_damping)}"]
    steel_groups = _steel_groups(spec)
    ctx = _base_ctx(case, f"{L.test.replace('_', ' ')} loading", case_file, case_hash, data_file, restart_file,
                    chunk, model, dt)
    ctx.update(
        velocity=num(L.roller_velocity),
        hold_time=num(hold_time),
        ramp_time=num(period),
        settle=settle,
        rollers=rollers,
        wall=_wall_ctx(w),
        gravity=L.gravity,
        g=num(GRAVITY),
        lvdt=lvdt,
        deflection0=num(deflection0),
        n_steel=spec.n_steel,
        steel_types=f"{spec.type_map.n_concrete + 1}:{spec.type_map.n_types}" if spec.n_steel else "",
        steel_groups=steel_groups,
        bearing={"zone": num(L.bearing_zone), "n_bonds": n_bearing} if L.bearing_zone else None,
        # the loading rollers move down at the roller velocity once the hold is over
        energy={**_energy_sampling(case, chunk), "walls": [r["name"] for r in rollers], "gamma": num(L.local_damping),
                "gravity": num(GRAVITY) if L.gravity else None,
                # with a hold the runner creates the damping after the gravity fix, so it damps gravity too
                "gravity_after_damping": num(GRAVITY) if L.gravity and not settle else None,
                "boundary": "v_jack_speed*v_load_force"},
    )
    deck = render("lammps", "load_bending.lmp.j2", ctx)
    return LoadingPlan(deck, dt, chunk, len(spec.bonds), table, L.test,
                       rollers=[{k: r[k] for k in ("name", "role", "x", "z", "radius", "seating_shift")} for r in rollers],
                       weight=weight, hold_time=hold_time, hold_steps=hold_steps, ramp_time=period, after_hold=after_hold,
                       steel_types=steel_groups, data_specimen=data_specimen, data_file=data_file,
                       n_bearing_bonds=n_bearing, contact_table=model["contacts"],
                       has_energy_budget=True)


def _steel_groups(spec: Specimen) -> list[dict]:
    """One entry per steel atom type: its radius and the cross-section area of its members."""
    tm = spec.type_map
    out = []
    for k, r in enumerate(tm.steel_radii):
        t = tm.n_concrete + 1 + k
        out.append({"type": t, "name": f"steel_t{t}", "radius": float(r), "area": math.pi * r**2, "area_text": num(math.pi * r**2)})
    return out


def _plan_brazilian(case, spec, case_file, case_hash, data_file, chunk, restart_file) -> LoadingPlan:
    """Brazilian splitting: flat platens normal to x squeeze the cylinder across a diameter; the splitting
    stress is 2P/(pi l D) with the nominal diameter D and thickness l (specimen.height)."""
    L = case.loading
    model, table, stiffness = model_context(case, spec)
    w = _concrete_wall(case, spec)
    dt = timestep_of(case, spec, stiffness, w)
    chunk = chunk or case.output.chunk_steps(dt)
    ctx = _base_ctx(case, "Brazilian splitting", case_file, case_hash, data_file, restart_file, chunk, model, dt)
    ctx.update(
        velocity=num(L.platen_velocity), time0="0", wall=_wall_ctx(w),
        xright=num(float((spec.x[:, 0] + spec.r).max())), xleft=num(float((spec.x[:, 0] - spec.r).min())),
        diameter=num(case.specimen.diameter), thickness=num(case.specimen.height),
        energy={**_energy_sampling(case, chunk), "walls": ["right", "left"], "gamma": num(L.local_damping), "gravity": None,
                "gravity_after_damping": None, "boundary": f"{num(L.platen_velocity)}*(v_right_force+v_left_force)"},
    )
    deck = render("lammps", "load_brazilian.lmp.j2", ctx)
    return LoadingPlan(deck, dt, chunk, len(spec.bonds), table, L.test, height=case.specimen.height,
                       contact_table=model["contacts"], has_energy_budget=True)


def _plan_tension(case, spec, case_file, case_hash, data_file, chunk, restart_file) -> LoadingPlan:
    """Direct tension of a cylinder: the particles within loading.grip_depth of each end move with
    their grip (glued ends), the rest is free."""
    L = case.loading
    model, table, stiffness = model_context(case, spec)
    dt = timestep_of(case, spec, stiffness)
    chunk = chunk or case.output.chunk_steps(dt)
    g = _cylinder_gauges(case, spec)
    depth = L.grip_depth if L.grip_depth is not None else 0.1 * case.specimen.height
    ctx = _base_ctx(case, "direct tension", case_file, case_hash, data_file, restart_file, chunk, model, dt)
    ctx.update(g)
    ctx.update(velocity=num(L.grip_velocity), time0="0", area=num(g["area"]), height=num(g["height"]),
               grip_depth=num(depth), z_grip_top=num(g["ztop"] - depth), z_grip_bottom=num(g["zbottom"] + depth))
    deck = render("lammps", "load_tension.lmp.j2", ctx)
    return LoadingPlan(deck, dt, chunk, len(spec.bonds), table, L.test, height=g["height"], contact_table=model["contacts"])


def _plan_bar_tension(case, spec, case_file, case_hash, data_file, chunk, restart_file) -> LoadingPlan:
    L = case.loading
    model, table, stiffness = model_context(case, spec)
    dt = timestep_of(case, spec, stiffness)
    chunk = chunk or case.output.chunk_steps(dt)
    bar = case.reinforcement.bars[0]
    order = np.argsort(spec.x[:, 0])
    n = len(order)
    n_grip = max(2, n // 20)
    left_ids = order[:n_grip] + 1
    right_ids = order[-n_grip:] + 1
    i_lo, i_hi = order[n // 4], order[(3 * n) // 4]
    gauge_length = float(spec.x[i_hi, 0] - spec.x[i_lo, 0])
    ctx = _base_ctx(case, "bar tension", case_file, case_hash, data_file, restart_file, chunk, model, dt)
    ctx.update(
        velocity=num(L.grip_velocity),
        left_ids=" ".join(str(i) for i in left_ids),
        right_ids=" ".join(str(i) for i in right_ids),
        gauge_ids=[int(i_lo + 1), int(i_hi + 1)],
        gauge_length=num(gauge_length),
        area=num(math.pi * bar.radius**2),
    )
    deck = render("lammps", "load_bar.lmp.j2", ctx)
    return LoadingPlan(deck, dt, chunk, len(spec.bonds), table, L.test, steel_types=_steel_groups(spec),
                       contact_table=model["contacts"])


def start_warnings(case: Case) -> list[str]:
    """Warnings for a bending case under gravity whose settling hold is too short for the beam to come to rest
    on its supports (see HOLD_PERIODS). A hold given in steps is not checked: its length in seconds waits
    for the packed specimen's time step."""
    L = case.loading
    if L.test not in BENDING or not L.gravity or L.hold_steps:
        return []
    period = first_bending_period(case)
    if L.hold_time is not None and L.hold_time >= HOLD_PERIODS * period:
        return []
    given = f"loading.hold_time = {L.hold_time:g} s" if L.hold_time is not None else "no settling hold (loading.hold_time)"
    return [f"{given} with gravity on: the beam's first bending mode has a period of {period:.3g} s, and the supports "
            f"carry its weight only after about {HOLD_PERIODS:g} periods; give loading.hold_time of at least "
            f"{HOLD_PERIODS * period:.3g} s (or set loading.gravity = false)"]
