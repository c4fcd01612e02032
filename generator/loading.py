"""Plan of the bonded uniaxial test: coefficient tables, time step, gauges, and the rendered deck."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .case import Case
from .micro import bond_coeffs, contact_coeffs, critical_timestep, type_pairs, wall_coeffs
from .render import header_context, num, render
from .specimen import Specimen


@dataclass
class LoadingPlan:
    deck: str
    timestep: float  # s
    area: float  # m^2, platen contact area used for stress
    height: float  # m, initial specimen height between platens
    gauge_length: float  # m
    n_bonds: int
    bond_table: list[dict]  # per bond type, for the report


def _slab_mass_centre(spec: Specimen, centre: float, half: float) -> float:
    """z (m) of the mass centre of the particles whose centre lies within +-half of ``centre``."""
    sel = np.abs(spec.x[:, 2] - centre) <= half
    m = spec.r[sel] ** 3
    return float(np.sum(spec.x[sel, 2] * m) / np.sum(m))


def plan_loading(case: Case, spec: Specimen, case_file: str, case_hash: str, data_file: str,
                 chunk: int, restart_file: str | None = None) -> LoadingPlan:
    L = case.loading
    reps = spec.classes.representative
    n = spec.classes.n
    rho = case.material.density
    contacts, bonds, table = [], [], []
    for k, (i, j) in enumerate(type_pairs(n), start=1):
        ra, rb = reps[i - 1], reps[j - 1]
        c = contact_coeffs(ra, rb, case.contact_modulus, case.contact_ratio, case.contacts.friction,
                           case.contacts.damping_ratio, rho)
        contacts.append({"i": i, "j": j, "kn": num(c.kn), "eta": num(c.eta), "kt": num(c.kt), "friction": num(c.friction)})
        b = bond_coeffs(ra, rb, case.bond_modulus, case.bond_ratio, case.bonds.radius_multiplier,
                        case.bonds.tensile_strength, case.bonds.cohesion, case.bond_damping, rho)
        bonds.append({"type": k, "args": " ".join(num(v) for v in b.args())})
        table.append({"bond_type": k, "classes": [i, j], "radius_a_m": ra, "radius_b_m": rb, **b.__dict__})
    r_wall = float(np.average(spec.r, weights=spec.r**3))
    w = wall_coeffs(r_wall, case.contact_modulus, case.contact_ratio, case.contacts.friction,
                    case.contacts.damping_ratio, rho)

    # time step from the actual bond network (bond stiffness per bond from its class pair)
    bt = spec.bond_types - 1
    lengths = np.linalg.norm(spec.x[spec.bonds[:, 0]] - spec.x[spec.bonds[:, 1]], axis=1)
    kr = np.array([t["kr"] for t in table])[bt] / lengths
    ks = np.array([t["ks"] for t in table])[bt] / lengths
    kb = np.array([t["kb"] for t in table])[bt]
    # each particle: its bonds plus at most one platen contact
    dt = L.timestep_safety * critical_timestep(spec.r, rho, spec.bonds, kr, ks, kb, lengths, extra_k=w.kn)

    ztop = float((spec.x[:, 2] + spec.r).max())
    zbottom = float((spec.x[:, 2] - spec.r).min())
    height = ztop - zbottom
    area = math.pi * (case.specimen.diameter / 2.0) ** 2
    half = max(2.0 * float(np.mean(spec.r)), 0.04 * height)
    zc = 0.5 * (ztop + zbottom)
    z_lo = zc - L.gauge_fraction * height
    z_hi = zc + L.gauge_fraction * height
    zl = _slab_mass_centre(spec, z_lo, half)
    zh = _slab_mass_centre(spec, z_hi, half)
    mid = np.abs(spec.x[:, 2] - zc) <= half
    rho_mid0 = float(np.mean(np.hypot(spec.x[mid, 0], spec.x[mid, 1])))
    ctx = header_context("uniaxial loading", case_file, case.meta.name, case_hash, case.meta.seed)
    ctx.update(
        data_file=data_file,
        restart_file=restart_file,
        skin=num(max(0.2 * float(spec.r.min()), 1.5 * case.bonds.gap)),
        friction=num(case.contacts.friction),
        contacts=contacts,
        bonds=bonds,
        broken_every=chunk,
        dump_every=case.output.dump_every,
        velocity=num(L.platen_velocity),
        time0="0",
        ztop=num(ztop),
        zbottom=num(zbottom),
        wall={"kn": num(w.kn), "eta": num(w.eta), "kt": num(w.kt), "friction": num(w.friction)},
        local_damping=num(L.local_damping),
        area=num(area),
        height=num(height),
        gauge_low=[num(z_lo - half), num(z_lo + half)],
        gauge_high=[num(z_hi - half), num(z_hi + half)],
        gauge_mid=[num(zc - half), num(zc + half)],
        gauge_length=num(zh - zl),
        rho_mid0=num(rho_mid0),
        timestep=num(dt),
        thermo_every=chunk,
    )
    deck = render("lammps", "load_ucs.lmp.j2", ctx)
    return LoadingPlan(deck, dt, area, height, zh - zl, len(spec.bonds), table)
