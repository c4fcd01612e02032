"""Drives the engine through the densification of a placed assembly (``cdem.generator.packing``
steps 1-3: growth in the mould, the locked-in stress limit, the coordination growth), then bonds the
packed assembly there (steps 4-5). Units SI."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from cdem.generator.assembly import (
    coordination,
    isotropic_stress,
    mould_overlaps,
    neighbour_pairs,
    solid_fraction,
)
from cdem.generator.case import Case
from cdem.generator.case_geometry import specimen_volume
from cdem.generator.grading import grading_error
from cdem.generator.packing import PackingPlan, bond_packed, packing_masses
from cdem.generator.reinforcement import steel_layout
from cdem.generator.specimen import Specimen, steel_volume

EXPECTED_RELAXATIONS = (
    20  # relaxations of max_relax_steps a packing usually takes (10-43 measured): a bar's first total
)


def pack(
    case: Case, plan: PackingPlan, engine, log: Callable[[str], None] = lambda s: None, bar=None
) -> tuple[Specimen, dict]:
    """Run the packing procedure in ``engine`` (``cdem.running.engine.Lammps``); return the final specimen
    (true density, bonded) and its preparation report. ``bar`` (``cdem.running.bars``) counts the steps."""
    return Densification(case, plan, engine, log, bar).run()


class Densification:
    """One packing run: the engine, the assembly's last relaxed state and the counters of its report."""

    def __init__(self, case: Case, plan: PackingPlan, engine, log: Callable[[str], None], bar=None):
        self.case, self.plan, self.engine, self.log, self.bar = case, plan, engine, log, bar
        self.p = case.packing
        self.layout = steel_layout(case) if case.has_steel else None
        self.v_steel = steel_volume(self.layout, case.steel.density) if self.layout is not None else 0.0
        self.volume = specimen_volume(case)
        self.conc = ~plan.specimen.is_steel  # concrete first, steel last
        self.steel_r = plan.specimen.r[~self.conc]
        self.limit = self.p.locked_in_stress_fraction * case.material.compressive_strength  # Pa
        self.steps = 0
        self.shrink_total = 1.0
        self.ratio = 0.0
        self.relaxations = 0
        # relaxed stress drop per shrink of one mean overlap: the secant rule's first guess (0.7 on the
        # tiny beam's first halving step), then what each step measured
        self.drop_per_shrink = 0.7

    # ---- engine ---------------------------------------------------------------------------------
    def run_steps(self, n: int) -> None:
        """``run n`` in the engine, counted in the report and on the bar."""
        self.engine.command(f"run {n}")
        self.steps += n
        if self.bar is not None:
            if self.steps >= self.bar.total:  # more relaxations than expected
                self.bar.total = self.steps + 5 * self.p.max_relax_steps
            self.bar.update(n)

    def set_radii(self, r: np.ndarray) -> None:
        """Radii (m) and packing masses of all atoms (the steel is never integrated while packing)."""
        self.engine.scatter("radius", r)
        self.engine.scatter("rmass", packing_masses(r, self.plan.density, self.plan.r_ref))

    def relax(self, max_steps: int, plateau: bool | None = None) -> float:
        """Run in blocks until the force ratio falls below the rule, the locked-in stress reaches its plateau
        (``plateau``, by default ``relax_until = "stress_plateau"``) or ``max_steps`` pass; the ratio. The
        state is measured on return."""
        p = self.p
        block, done = p.steps_per_increment, 0
        plateau = p.relax_until == "stress_plateau" if plateau is None else plateau
        ratio = self.engine.scalar("force_ratio")
        last, measured = None, False
        while done < max_steps and not ratio < p.force_ratio:
            self.run_steps(block)
            done += block
            ratio = self.engine.scalar("force_ratio")
            measured = False
            if plateau and done % p.plateau_check_every < block:
                self.measure()
                measured = True
                if last is not None and abs(self.stress - last) <= p.plateau_tolerance * last:
                    break
                last = self.stress
        self.relaxations += 1
        if not measured:
            self.measure()
        return ratio

    def measure(self) -> None:
        """Positions, radii, neighbour pairs and gaps, and the isotropic stress (Pa) of the state now."""
        x, rr = self.engine.gather("x", 3), self.engine.gather("radius", 1)
        pairs, gaps = neighbour_pairs(x, rr, self.case.bonds.gap)
        touching = gaps <= 0.0
        if self.layout is not None:  # the cage's own overlaps are steel bonds, not contacts
            touching &= self.conc[pairs[:, 0]] | self.conc[pairs[:, 1]]
        tpi = self.plan.specimen.types - 1
        kn = self.plan.kn_table[tpi[pairs[touching, 0]], tpi[pairs[touching, 1]]]
        walls = mould_overlaps(x, rr, self.case.specimen.shape, self.case.specimen.half_extents())
        stress = isotropic_stress(x, rr, pairs[touching], gaps[touching], kn, walls, self.plan.kn_wall, self.volume)
        self.x, self.r, self.pairs, self.gaps, self.stress = x, rr, pairs, gaps, stress
        if self.bar is not None:
            self.bar.set_postfix_str(f"locked-in stress {stress / 1e6:.3g} MPa, limit {self.limit / 1e6:.3g}")

    # ---- the steps --------------------------------------------------------------------------------
    def grow(self) -> None:
        """1. grow to full size (the target porosity) in increments; stress is judged on relaxed states only."""
        plan, p = self.plan, self.p
        self.engine.run_deck(plan.deck, "pack.lmp")
        self.set_radii(np.concatenate([plan.radii * plan.scale, self.steel_r]))
        for k in range(1, p.growth_increments + 1):
            size = plan.scale + (1.0 - plan.scale) * k / p.growth_increments
            self.set_radii(np.concatenate([plan.radii * size, self.steel_r]))
            self.run_steps(p.steps_per_increment)
        self.ratio = self.relax(p.max_relax_steps)
        self.log(
            f"grown to full size in {self.steps} steps: stress {self.stress:.3g} Pa, force ratio {self.ratio:.2g}, "
            f"solid fraction {solid_fraction(self.r[self.conc], self.volume - self.v_steel):.3f}"
        )

    def mean_overlap(self) -> float:
        """Mean overlap of the touching pairs over their radius sum."""
        r, pairs, gaps = self.r, self.pairs, self.gaps
        touching = gaps < 0.0
        return (
            float(np.mean(-gaps[touching] / (r[pairs[touching, 0]] + r[pairs[touching, 1]]))) if touching.any() else 0.0
        )

    def reduce_stress(self) -> None:
        """2. locked-in stress above the limit: shrink the concrete radii step by step (the assembly stays
        jammed), by the case's ``shrink_rule``."""
        p = self.p
        for _ in range(40):
            if self.stress <= self.limit:
                return
            mo, before = self.mean_overlap(), self.stress
            if p.shrink_rule == "halving":
                eps = max(0.5 * mo * (1.0 - self.limit / before), 1e-6)
            else:
                wanted = min(1.0 - p.stress_target * self.limit / before, 0.5)  # at most a factor 2 at once
                eps = max(min(wanted / self.drop_per_shrink, 0.9) * mo, 1e-6)
            self.shrink_total *= 1.0 - eps
            self.set_radii(np.where(self.conc, self.r * (1.0 - eps), self.r))
            self.ratio = self.relax(p.max_relax_steps)
            drop = 1.0 - self.stress / before
            if drop > 0.0:  # the relaxed stress drop per unit of shrink (in mean overlaps), for the next step
                self.drop_per_shrink = float(np.clip(drop / (eps / mo), 0.1, 2.0))

    def grow_for_contacts(self) -> tuple[np.ndarray, int]:
        """3. grow under-coordinated concrete particles in four steps, never by more than the allowance;
        returns each particle's growth factor and how many were under-coordinated before."""
        p = self.p
        grown = np.ones(len(self.r))
        step = (1.0 + 0.99 * p.max_coordination_growth) ** 0.25  # four steps stay just under the allowance
        n_under_before = int(np.sum(coordination(self.pairs, len(self.r))[self.conc] < p.min_contacts))
        for _ in range(4):
            z = coordination(self.pairs, len(self.r))
            under = self.conc & (z < p.min_contacts) & (grown * step < 1.0 + p.max_coordination_growth)
            if not under.any() or p.max_coordination_growth == 0.0:
                break
            grown[under] *= step
            r = self.r.copy()
            r[under] *= step
            self.set_radii(r)
            self.ratio = self.relax(max(p.steps_per_increment * 5, p.max_relax_steps // 10))
        return grown, n_under_before

    def run(self) -> tuple[Specimen, dict]:
        self.grow()
        self.reduce_stress()
        self.log(
            f"locked-in stress {self.stress:.3g} Pa (limit {self.limit:.3g} Pa), radii x{self.shrink_total:.5f}, "
            f"force ratio {self.ratio:.2g}"
        )
        grown, n_under_before = self.grow_for_contacts()
        n_grown = int(np.sum(grown > 1.0))
        self.reduce_stress()  # growth adds overlap: bring the stress back under the limit
        if self.p.relax_until == "stress_plateau":
            # the plateau only ends the relaxations that measure the stress for the next step: the state
            # that is bonded settles to the force ratio (or max_relax_steps), as every state did before
            self.ratio = self.relax(self.p.max_relax_steps, plateau=False)
            self.reduce_stress()  # should the settled stress lie above the limit
        self.log(
            f"coordination: {n_grown} particles grown; locked-in stress {self.stress:.3g} Pa, force ratio "
            f"{self.ratio:.2g}"
        )
        spec = self.plan.specimen
        bonded, report = bond_packed(
            self.case, self.x, self.r, spec.types, spec.classes, spec.type_map, self.layout, self.volume - self.v_steel
        )
        report.update(self.report(grown, n_under_before))
        return bonded, report

    def report(self, grown: np.ndarray, n_under_before: int) -> dict:
        """The part of the preparation report that steps 1-3 decide."""
        g, p = self.case.grading, self.p
        return {
            "n_grown_for_contacts": int(np.sum(grown > 1.0)),
            "n_under_coordinated_before_growth": n_under_before,
            "max_growth_applied": float(grown.max() - 1.0),
            "steel_volume_m3": self.v_steel,
            "grading_max_error_sampled": grading_error(self.plan.radii, g.sieve_sizes, g.passing),
            "locked_in_stress_Pa": float(self.stress),
            "locked_in_stress_limit_Pa": float(self.limit),
            "locked_in_stress_ok": bool(self.stress <= self.limit),
            "radius_shrink_factor": float(self.shrink_total),
            "force_ratio": float(self.ratio),
            "force_ratio_target": p.force_ratio,
            "packing_steps": int(self.steps),
            "packing_relaxations": self.relaxations,
            "relax_until": p.relax_until,
            "shrink_rule": p.shrink_rule,
            "packing_timestep_s": self.plan.timestep,
        }
