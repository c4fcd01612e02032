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

The engine is driven through the object passed in (``cdem.engine.Lammps``); nothing is imported here.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from .assembly import coordination, cylinder_wall_overlaps, isotropic_stress, k_core, neighbour_pairs, solid_fraction
from .case import Case, specimen_volume
from .grading import grading_error
from .micro import bond_type_of, contact_coeffs, type_pairs, wall_coeffs
from .render import header_context, num, render
from .specimen import Specimen, initial_assembly


@dataclass
class PackingPlan:
    """Everything the packing deck and loop need, decided before the engine starts."""

    specimen: Specimen  # at placement size, scaled density
    radii: np.ndarray  # full-size radii (m)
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
    reps = spec.classes.representative
    n = spec.classes.n
    kn = np.zeros((n, n))
    rows = []
    for i, j in type_pairs(n):
        c = contact_coeffs(reps[i - 1], reps[j - 1], p.young_modulus, 1.0, 0.0, 0.3, rho)
        kn[i - 1, j - 1] = kn[j - 1, i - 1] = c.kn
        rows.append({"i": i, "j": j, "kn": num(c.kn), "eta": num(c.eta)})
    r_wall = float(np.average(radii, weights=radii**3))
    w = wall_coeffs(r_wall, p.young_modulus, 1.0, 0.0, 0.3, rho)
    # stable step: each class (scaled mass, placement size) against ~12 of its stiffest contacts
    r_ref = float(radii.min())
    small = reps * scale
    mass = packing_masses(small, rho, r_ref)
    k_each = np.array([max(kn[i].max() * scale, w.kn * scale) for i in range(n)])
    dt = p.timestep_safety * float(np.min(np.sqrt(mass / (12.0 * k_each))))
    s = case.specimen
    ctx = header_context("packing", case_file, case.meta.name, case_hash, case.meta.seed)
    ctx.update(
        data_file=data_file,
        skin=num(0.3 * float(radii.min())),
        modulus=num(p.young_modulus),
        contacts=rows,
        radius=num(s.diameter / 2.0),
        zlo=num(-s.height / 2.0),
        zhi=num(s.height / 2.0),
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


def _set_radii(engine, r: np.ndarray, density: float, r_ref: float) -> None:
    engine.scatter("radius", r)
    engine.scatter("rmass", packing_masses(r, density, r_ref))


def pack(case: Case, plan: PackingPlan, engine, log: Callable[[str], None] = lambda s: None) -> tuple[Specimen, dict]:
    """Run the packing procedure; return the final specimen (true density, bonded) and its report."""
    p = case.packing
    s = case.specimen
    volume = specimen_volume(case)
    zlo, zhi, radius = -s.height / 2.0, s.height / 2.0, s.diameter / 2.0
    types = plan.specimen.types
    tpi = types - 1
    engine.run_deck(plan.deck, "pack.lmp")
    steps = 0
    _set_radii(engine, plan.radii * plan.scale, plan.density, plan.r_ref)

    def relax(max_steps: int) -> float:
        nonlocal steps
        block = p.steps_per_increment
        done = 0
        ratio = engine.scalar("force_ratio")
        while done < max_steps and not ratio < p.force_ratio:
            engine.command(f"run {block}")
            done += block
            ratio = engine.scalar("force_ratio")
        steps += done
        return ratio

    def state():
        x = engine.gather("x", 3)
        rr = engine.gather("radius", 1)
        pairs, gaps = neighbour_pairs(x, rr, case.bonds.gap)
        touching = gaps <= 0.0
        kn = plan.kn_table[tpi[pairs[touching, 0]], tpi[pairs[touching, 1]]]
        walls = cylinder_wall_overlaps(x, rr, radius, zlo, zhi)
        stress = isotropic_stress(x, rr, pairs[touching], gaps[touching], kn, walls, plan.kn_wall, volume)
        return x, rr, pairs, gaps, stress

    def mean_overlap(r, pairs, gaps) -> float:
        touching = gaps < 0.0
        return float(np.mean(-gaps[touching] / (r[pairs[touching, 0]] + r[pairs[touching, 1]]))) if touching.any() else 0.0

    # 1. grow to full size (the target porosity) in increments; stress is judged on relaxed states only
    limit = p.locked_in_stress_fraction * case.material.compressive_strength
    for k in range(1, p.growth_increments + 1):
        size = plan.scale + (1.0 - plan.scale) * k / p.growth_increments
        _set_radii(engine, plan.radii * size, plan.density, plan.r_ref)
        engine.command(f"run {p.steps_per_increment}")
        steps += p.steps_per_increment
    ratio = relax(p.max_relax_steps)
    x, r, pairs, gaps, stress = state()
    shrink_total = 1.0
    log(f"grown to full size in {steps} steps: stress {stress:.3g} Pa, force ratio {ratio:.2g}, "
        f"solid fraction {solid_fraction(r, volume):.3f}")

    # 2. locked-in stress above the limit: shrink all radii in halving steps (the assembly stays jammed)
    def reduce_stress():
        nonlocal shrink_total, x, r, pairs, gaps, stress, ratio
        for _ in range(40):
            if stress <= limit:
                return
            eps = max(0.5 * mean_overlap(r, pairs, gaps) * (1.0 - limit / stress), 1e-6)
            shrink_total *= 1.0 - eps
            r = r * (1.0 - eps)
            _set_radii(engine, r, plan.density, plan.r_ref)
            ratio = relax(p.max_relax_steps)
            x, r, pairs, gaps, stress = state()

    reduce_stress()
    log(f"locked-in stress {stress:.3g} Pa (limit {limit:.3g} Pa), radii x{shrink_total:.5f}, force ratio {ratio:.2g}")

    # 3. coordination: grow under-coordinated particles in steps, never by more than the allowance
    grown = np.ones(len(r))
    step = (1.0 + 0.99 * p.max_coordination_growth) ** 0.25  # four steps stay just under the allowance
    n_under_before = int(np.sum(coordination(pairs, len(r)) < p.min_contacts))
    for _ in range(4):
        z = coordination(pairs, len(r))
        under = (z < p.min_contacts) & (grown * step < 1.0 + p.max_coordination_growth)
        if not under.any() or p.max_coordination_growth == 0.0:
            break
        grown[under] *= step
        r = r.copy()
        r[under] *= step
        _set_radii(engine, r, plan.density, plan.r_ref)
        ratio = relax(max(p.steps_per_increment * 5, p.max_relax_steps // 10))
        x, r, pairs, gaps, stress = state()
    n_grown = int(np.sum(grown > 1.0))
    reduce_stress()  # growth adds overlap: bring the stress back under the limit
    log(f"coordination: {n_grown} particles grown; locked-in stress {stress:.3g} Pa, force ratio {ratio:.2g}")

    # 4. bonds carry the load from here on: remove the packing overlaps so that a broken bond's contact
    #    starts force-free, as PFC's reset of the linear contact force at bonding does (the engine's
    #    contact law is absolute in the overlap). Each particle shrinks by half its largest overlap,
    #    which leaves every pair at least touching-free; the mean change is tiny, so grading and the
    #    coordination growth survive.
    touching_before = gaps <= 0.0
    z_packed = coordination(pairs[touching_before], len(r))  # contacts of the packed state
    half = np.zeros(len(r))
    if touching_before.any():
        over = -gaps[touching_before] / 2.0 * (1.0 + 1e-9)
        np.maximum.at(half, pairs[touching_before, 0], over)
        np.maximum.at(half, pairs[touching_before, 1], over)
    overlap_shrink = half / r
    r = r - half
    pairs, gaps = neighbour_pairs(x, r, case.bonds.gap)  # bonds: partners within the gap, final sizes

    # 5. floaters: particles without any partner
    keep = k_core(pairs, len(r), 1)
    index = -np.ones(len(r), dtype=int)
    index[keep] = np.arange(int(keep.sum()))
    live = keep[pairs[:, 0]] & keep[pairs[:, 1]]
    bonds = index[pairs[live]]
    x_k, r_k, t_k = x[keep], r[keep], types[keep]
    z_k = coordination(bonds, len(r_k))
    n_cls = plan.specimen.classes.n
    spec = Specimen(x=x_k, r=r_k, types=t_k, classes=plan.specimen.classes, density=case.material.density,
                    bonds=bonds, bond_types=bond_type_of(t_k[bonds[:, 0]], t_k[bonds[:, 1]], n_cls),
                    n_bond_types=len(type_pairs(n_cls)))
    z_touch = z_packed[keep]
    g = case.grading
    report = {
        "n_placed": int(len(r)),
        "n_particles": int(len(r_k)),
        "n_removed_floaters": int(len(r) - len(r_k)),
        "n_grown_for_contacts": n_grown,
        "n_bonds": int(len(bonds)),
        "bonds_per_particle": float(2 * len(bonds) / max(len(r_k), 1)),
        "min_partners": int(z_k.min()) if len(z_k) else 0,
        "min_partners_rule": p.min_contacts,
        "n_under_coordinated_before_growth": n_under_before,
        "n_under_coordinated": int(np.sum(z_k < p.min_contacts)),
        "fraction_under_coordinated": float(np.mean(z_k < p.min_contacts)) if len(z_k) else 0.0,
        "max_growth_applied": float(grown.max() - 1.0),
        "contact_coordination_Z": float(z_touch.mean()) if len(z_touch) else 0.0,
        "porosity_target": g.porosity,
        "porosity": 1.0 - solid_fraction(r_k, volume),
        "grading_max_error": grading_error(r_k, g.sieve_sizes, g.passing),
        "grading_max_error_sampled": grading_error(plan.radii, g.sieve_sizes, g.passing),
        "locked_in_stress_Pa": float(stress),
        "locked_in_stress_limit_Pa": float(limit),
        "locked_in_stress_ok": bool(stress <= limit),
        "radius_shrink_factor": float(shrink_total),
        "overlap_removal_max": float(overlap_shrink.max()),
        "overlap_removal_mean": float(overlap_shrink.mean()),
        "force_ratio": float(ratio),
        "force_ratio_target": p.force_ratio,
        "packing_steps": int(steps),
        "packing_timestep_s": plan.timestep,
    }
    return spec, report
