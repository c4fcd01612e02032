"""Densify a placed assembly in the engine and enforce the preparation rules (thesis 3.1.3).

1. grow all radii from the placement size to full size (the target porosity) in increments, with
   damped motion inside the closed mould (frictionless; masses proportional to the radius, which
   is PFC's density scaling: packing only), then relax towards the mean force ratio;
2. while the locked-in isotropic stress exceeds the case's fraction of the target strength, shrink
   all radii in halving steps (the assembly stays jammed) and relax again;
3. grow particles with fewer than ``min_contacts`` partners by < ``max_coordination_growth`` in four
   steps; partners are neighbours within the bonding gap (the bond network is what the rule is for);
   then bring the stress back under the limit;
4. shrink each particle by half its largest overlap, so that bonds start from a force-free state;
5. drop floaters (no partner at all: they could not be bonded and carry no load) and report how many
   particles still have fewer than ``min_contacts`` partners. Those are kept: deleting them (the
   ``min_contacts``-core of the partner graph) removed 42 % of a 4,400-particle assembly of the
   thesis grading and spoilt its sieve curve; a bpm/rotational bond carries moments, so one bond
   already fixes a particle, unlike PFC's contact bonds for which the rule was written.

This module decides the plan and the rules (no engine); ``cdem.running.packing`` drives the engine through
steps 1-3 and hands the packed assembly to ``bond_packed`` for steps 4 and 5.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cdem.generator.case import Case

from .assembly import coordination, k_core, neighbour_pairs, solid_fraction
from .grading import grading_error
from .micro import contact_coeffs, type_pairs, wall_coeffs
from .reinforcement import steel_pairs
from .render import header_context, num, render
from .specimen import Specimen, initial_assembly


@dataclass
class PackingPlan:
    """Everything the packing deck and loop need, decided before the engine starts."""

    specimen: Specimen  # at placement size, scaled density (steel last, at full size)
    radii: np.ndarray  # full-size radii (m) of the concrete particles
    scale: float
    density: float  # packing density (scaled), kg/m^3
    kn_table: np.ndarray  # (ntypes, ntypes) N/m
    kn_wall: float
    timestep: float
    deck: str
    r_ref: float  # m, radius whose true-size mass the scaled masses are built on


def plan_packing(case: Case, case_file: str, case_hash: str, data_file: str) -> PackingPlan:
    spec, radii, scale = initial_assembly(case)
    p = case.packing
    rho = case.material.density * p.density_scale
    reps = np.concatenate([spec.classes.representative, np.array(spec.type_map.steel_radii)])
    n = spec.type_map.n_types
    kn = np.zeros((n, n))
    rows = []
    for i, j in type_pairs(n):  # steel types included: the concrete packs against the cage
        c = contact_coeffs(reps[i - 1], reps[j - 1], p.young_modulus, 1.0, 0.0, 0.3, rho)
        kn[i - 1, j - 1] = kn[j - 1, i - 1] = c.kn
        rows.append({"i": i, "j": j, "kn": num(c.kn), "eta": num(c.eta)})
    r_wall = float(np.average(radii, weights=radii**3))
    w = wall_coeffs(r_wall, p.young_modulus, 1.0, 0.0, 0.3, rho)
    # stable step: each class (scaled mass, placement size) against ~12 of its stiffest contacts
    r_ref = float(radii.min())
    nc = spec.type_map.n_concrete  # only the concrete moves while packing
    small = reps[:nc] * scale
    mass = packing_masses(small, rho, r_ref)
    k_each = np.array([max(kn[i].max() * scale, w.kn * scale) for i in range(nc)])
    dt = p.timestep_safety * float(np.min(np.sqrt(mass / (12.0 * k_each))))
    s = case.specimen
    hx, hy, hz = s.half_extents()
    if s.shape == "cylinder":
        mould_region = f"cylinder z 0.0 0.0 {num(hx)} {num(-hz)} {num(hz)}"
        mould_text = f"closed cylinder of radius {num(hx)} m from z = {num(-hz)} to {num(hz)} m"
    else:
        mould_region = f"block {num(-hx)} {num(hx)} {num(-hy)} {num(hy)} {num(-hz)} {num(hz)}"
        mould_text = f"closed box {num(2 * hx)} x {num(2 * hy)} x {num(2 * hz)} m centred at the origin"
    ctx = header_context("packing", case_file, case.meta.name, case_hash, case.meta.seed)
    ctx.update(
        data_file=data_file,
        skin=num(0.3 * float(radii.min())),
        modulus=num(p.young_modulus),
        contacts=rows,
        mould_region=mould_region,
        mould_text=mould_text,
        n_steel=spec.n_steel,
        steel_types=f"{nc + 1}:{n}" if spec.n_steel else "",
        wall={"kn": num(w.kn), "eta": num(w.eta)},
        local_damping=num(p.local_damping),
        timestep=num(dt),
        thermo_every=p.steps_per_increment,
    )
    spec.density = rho
    return PackingPlan(spec, radii, scale, rho, kn, w.kn, dt, render("lammps", "pack.lmp.j2", ctx), r_ref)


def packing_masses(r: np.ndarray, density: float, r_ref: float) -> np.ndarray:
    """Scaled masses for packing only (kg): m = density (4/3) pi r_ref^2 r, proportional to the radius.

    A contact's stiffness grows with the radius, so masses proportional to r give every particle the same
    critical time step (PFC's density scaling); large particles then settle as fast as small ones.
    Static equilibrium does not depend on the masses.
    """
    return density * 4.0 / 3.0 * np.pi * r_ref**2 * r


def bond_packed(
    case: Case, x: np.ndarray, r: np.ndarray, types: np.ndarray, classes, tmap, layout, concrete_volume: float
) -> tuple[Specimen, dict]:
    """Steps 4 and 5 on a packed assembly (either engine's): overlap removal, bonds, floaters.

    ``x`` (n, 3) m and ``r`` (n,) m hold the concrete first and the steel (``layout``, or None) last;
    ``concrete_volume`` (m^3) is the volume the concrete fills, for the porosity. Returns the bonded
    specimen at true density and the part of the packing report that these steps decide.
    """
    x, r, types = _cut_notch(case, x, r, types, tmap)
    conc = types <= tmap.n_concrete
    nconc = int(conc.sum())
    r, overlap_shrink, z_packed = _remove_overlaps(case, x, r, conc)
    pairs = _bond_pairs(case, x, r, conc, layout, nconc)
    pairs = pairs[~across_notch(case, x, pairs)]
    # 5. floaters: concrete particles without any partner (the steel is always kept)
    keep = k_core(pairs, len(r), 1) | ~conc
    index = -np.ones(len(r), dtype=int)
    index[keep] = np.arange(int(keep.sum()))
    live = keep[pairs[:, 0]] & keep[pairs[:, 1]]
    bonds = index[pairs[live]]
    x_k, r_k, t_k = x[keep], r[keep], types[keep]
    spec = Specimen(
        x=x_k,
        r=r_k,
        types=t_k,
        classes=classes,
        density=case.material.density,
        bonds=bonds,
        bond_types=tmap.bond_type_of(t_k[bonds[:, 0]], t_k[bonds[:, 1]]),
        n_bond_types=len(tmap.bond_kinds()),
        type_map=tmap,
        steel_density=layout.density if layout is not None else np.empty(0),
    )
    report = _bonding_report(case, spec, conc[keep], nconc, z_packed[keep & conc], overlap_shrink, concrete_volume)
    return spec, report


def notch_tip_z(case: Case) -> float | None:
    """z (m) of the notch's tip (the prism's bottom face + specimen.notch_depth), None without a notch."""
    s = case.specimen
    if s.notch_depth is None:
        return None
    return -s.height / 2.0 + s.notch_depth


def _cut_notch(case: Case, x: np.ndarray, r: np.ndarray, types: np.ndarray, tmap):
    """The packed assembly without the concrete particles whose centre lies inside the notch (|x| < width / 2,
    z below the tip), as a saw cut of specimen.notch_width removes them before the bonds are made."""
    tip = notch_tip_z(case)
    width = case.specimen.notch_width or 0.0
    if tip is None or width == 0.0:
        return x, r, types
    inside = (np.abs(x[:, 0]) < width / 2.0) & (x[:, 2] < tip) & (types <= tmap.n_concrete)
    return x[~inside], r[~inside], types[~inside]


def across_notch(case: Case, x: np.ndarray, pairs: np.ndarray) -> np.ndarray:
    """Mask of the pairs (k, 2) whose bond would cross the notch: centres on either side of its middle plane
    x = 0 (none lies inside a notch of some width: ``_cut_notch``) where the bond passes it below the tip."""
    tip = notch_tip_z(case)
    if tip is None or not len(pairs):
        return np.zeros(len(pairs), dtype=bool)
    xa, xb = x[pairs[:, 0]], x[pairs[:, 1]]
    crosses = (xa[:, 0] < 0.0) != (xb[:, 0] < 0.0)
    dx = np.where(crosses, xb[:, 0] - xa[:, 0], 1.0)
    z_mid = xa[:, 2] - xa[:, 0] / dx * (xb[:, 2] - xa[:, 2])  # where the bond meets x = 0
    return crosses & (z_mid < tip)


def _remove_overlaps(case: Case, x: np.ndarray, r: np.ndarray, conc: np.ndarray):
    """Step 4: (radii without the packing overlaps, each concrete particle's shrink / radius, the concrete
    contact coordination of the packed state per particle).

    Bonds carry the load from here on: the packing overlaps are removed so that a broken bond's contact
    starts force-free, as PFC's reset of the linear contact force at bonding does (the engine's contact
    law is absolute in the overlap). Each concrete particle shrinks by half its largest overlap with
    concrete and by all of its largest overlap with steel (the steel keeps its size), which leaves every
    such pair at least touching-free; the mean change is tiny, so grading and the coordination growth survive."""
    pairs, gaps = neighbour_pairs(x, r, case.bonds.gap)
    touching = (gaps <= 0.0) & (conc[pairs[:, 0]] | conc[pairs[:, 1]])
    tp = pairs[touching]
    z_packed = coordination(tp[conc[tp[:, 0]] & conc[tp[:, 1]]], len(r))
    shrink = np.zeros(len(r))
    if touching.any():
        tg = -gaps[touching] * (1.0 + 1e-9)
        both = conc[tp[:, 0]] & conc[tp[:, 1]]
        np.maximum.at(shrink, tp[both, 0], tg[both] / 2.0)
        np.maximum.at(shrink, tp[both, 1], tg[both] / 2.0)
        mixed = ~both
        owner = np.where(conc[tp[mixed, 0]], tp[mixed, 0], tp[mixed, 1])
        np.maximum.at(shrink, owner, tg[mixed])
    shrink[~conc] = 0.0
    return r - shrink, shrink[conc] / r[conc], z_packed


def _bond_pairs(case: Case, x: np.ndarray, r: np.ndarray, conc: np.ndarray, layout, nconc: int) -> np.ndarray:
    """The bonded pairs (k, 2): concrete partners within bonds.gap (with bonds.interaction_range gamma, also
    concrete pairs with D <= gamma (Ra + Rb)), steel-concrete within interface.gap, the cage's own bonds."""
    gamma = case.bonds.interaction_range
    range_gap = (gamma - 1.0) * 2.0 * float(r[conc].max()) if gamma is not None else 0.0
    gap_all = max(case.bonds.gap, range_gap, case.interface.gap if case.interface is not None else 0.0)
    pairs, gaps = neighbour_pairs(x, r, gap_all)
    cc = conc[pairs[:, 0]] & conc[pairs[:, 1]]
    sc = conc[pairs[:, 0]] != conc[pairs[:, 1]]
    within = gaps <= case.bonds.gap
    if gamma is not None:
        sum_r = r[pairs[:, 0]] + r[pairs[:, 1]]
        within |= sum_r + gaps <= gamma * sum_r
    keep_pair = cc & within
    if layout is not None:
        keep_pair |= sc & (gaps <= case.interface.gap)
    pairs = pairs[keep_pair]
    if layout is not None:
        pairs = np.vstack([pairs, steel_pairs(layout) + nconc])
    return pairs


def _bonding_report(
    case: Case,
    spec: Specimen,
    conc_k: np.ndarray,
    nconc: int,
    z_touch: np.ndarray,
    overlap_shrink: np.ndarray,
    concrete_volume: float,
) -> dict:
    """The packing report's part that bonding decides: counts, coordination, porosity, grading, overlaps."""
    p, g, tmap, bonds = case.packing, case.grading, spec.type_map, spec.bonds
    z_k = coordination(bonds, len(spec.r))[conc_k]
    rc_k = spec.r[conc_k]
    kinds = np.array([k for k, _, _ in tmap.bond_kinds()])[spec.bond_types - 1] if len(bonds) else np.array([])
    return {
        "n_placed": int(nconc),
        "n_particles": int(len(rc_k)),
        "n_steel": int(spec.n_steel),
        "n_removed_floaters": int(nconc - len(rc_k)),
        "n_bonds": int(len(bonds)),
        "n_bonds_by_kind": {k: int(np.sum(kinds == k)) for k in ("concrete", "interface", "steel")},
        "bonds_per_particle": float(2 * np.sum(kinds == "concrete") / max(len(rc_k), 1)),
        "min_partners": int(z_k.min()) if len(z_k) else 0,
        "min_partners_rule": p.min_contacts,
        "n_under_coordinated": int(np.sum(z_k < p.min_contacts)),
        "fraction_under_coordinated": float(np.mean(z_k < p.min_contacts)) if len(z_k) else 0.0,
        "contact_coordination_Z": float(z_touch.mean()) if len(z_touch) else 0.0,
        "porosity_target": g.porosity,
        "porosity": 1.0 - solid_fraction(rc_k, concrete_volume),
        "grading_max_error": grading_error(rc_k, g.sieve_sizes, g.passing),
        "overlap_removal_max": float(overlap_shrink.max()) if len(overlap_shrink) else 0.0,
        "overlap_removal_mean": float(overlap_shrink.mean()) if len(overlap_shrink) else 0.0,
    }
