"""What a run will cost before it starts: its time step, the steps to the expected stop and to the travel
limit, and a wall-time range on the given ranks.

Before packing (``cdem validate``) the particle count is the sieve curve's (eq. 3.1 per bin) and the time
step the case-only order of ``estimated_timestep`` times ``TIMESTEP_FACTOR``, the range of the specimen's
own rule over that order on the shipped cases. Once the specimen is packed, ``cdem run`` states the plan's
own step and particle count, so only the throughput is left uncertain.

The throughputs are atom-steps per second per rank, measured with the current code on a 2-core x86-64
machine (the CI machine type) and printed by ``bench/bench_estimate.py``, which also sets each estimate
against the measured run: a machine twice as fast halves the times. The expected stop is the lab test's
(``LabTest.stop_travel``); a test without one is costed to its travel limit only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional

from cdem.generator.case import Case
from cdem.generator.case_checks import estimated_particles, estimated_timestep

from .base import LabTest

# the specimen's time step / estimated_timestep(case): 0.66-0.87 over the shipped thesis, small and
# triaxial cases (stability and eigen rules)
TIMESTEP_FACTOR = (0.6, 0.9)
# atom-steps/s per rank, (slow, fast): loading (bonded, with the energy budget sampled) and packing (contacts
# only), on 2 ranks of a 2-core x86-64 machine (bench/bench_estimate.py, bench/results/estimate.md): loading
# 4.0e5 (the thesis cylinder, 34,326 particles, the machine shared with other work) to 1.4e6 (the calibration
# cylinder, 3,940), 6.8e5 on the small beam, 7.5e5 on the thesis reinforced beam; packing on one rank
# 1.4e6-2.9e6 over 40 specimens of 1,900-34,000 particles
LOADING_RATE = (4.0e5, 1.5e6)
PACKING_RATE = (1.4e6, 3.0e6)
# packing relaxations of max_relax_steps each (after the growth): 10-43 in the specimens packed so far
PACKING_RELAXATIONS = (10, 43)


@dataclass(frozen=True)
class RunCost:
    """A run's cost, each figure as (low, high)."""

    ranks: int
    particles: int
    particles_known: bool  # from the packed specimen, else the sieve curve's expectation
    timestep_s: tuple[float, float]
    hold_steps: tuple[int, int]
    stop_steps: Optional[tuple[int, int]]  # to the expected stop, the hold included (None: no estimate)
    limit_steps: Optional[tuple[int, int]]  # to the travel limit, the hold included (None: no limit)
    packing_s: Optional[tuple[float, float]]  # None: the specimen is there already
    packing_ranks: int = 1

    def loading_s(self, steps: tuple[int, int]) -> tuple[float, float]:
        """s of loading for ``steps`` on ``ranks`` ranks (low: fast machine and fewer steps)."""
        return (
            steps[0] * self.particles / (LOADING_RATE[1] * self.ranks),
            steps[1] * self.particles / (LOADING_RATE[0] * self.ranks),
        )

    def wall_s(self) -> tuple[float, float]:
        """s from now to the expected stop (the travel limit where there is no estimate of the stop)."""
        steps = self.stop_steps or self.limit_steps or (0, 0)
        low, high = self.loading_s(steps)
        if self.packing_s is not None:
            low, high = low + self.packing_s[0], high + self.packing_s[1]
        return low, high

    def lines(self) -> list[str]:
        """What `cdem validate` and `cdem run` print, one aligned block."""
        dt = (
            f"{self.timestep_s[0]:.3g} s"
            if self.timestep_s[0] == self.timestep_s[1]
            else f"{self.timestep_s[0]:.2g}-{self.timestep_s[1]:.2g} s (the specimen's rule fixes it)"
        )
        n = f"{self.particles:,} particles" + ("" if self.particles_known else " (expected)")
        out = [f"  cost       : time step {dt}, {n}, {self.ranks} rank{'s' if self.ranks > 1 else ''}"]
        if self.packing_s is not None:
            out.append(
                f"               packing        {span(self.packing_s)} on {self.packing_ranks} "
                f"rank{'s' if self.packing_ranks > 1 else ''}"
            )
        if self.hold_steps[1]:
            out.append(f"               settling hold  {steps_text(self.hold_steps)} steps")
        if self.stop_steps is not None:
            out.append(
                f"               expected stop  {steps_text(self.stop_steps)} steps, loading "
                f"{span(self.loading_s(self.stop_steps))}"
            )
        if self.limit_steps is not None:
            out.append(
                f"               travel limit   {steps_text(self.limit_steps)} steps, loading "
                f"{span(self.loading_s(self.limit_steps))}"
            )
        out.append(
            f"               in all about {span(self.wall_s())} on a 2-core x86-64 machine of 2026 "
            "(bench/results/estimate.md)"
        )
        return out


def run_cost(
    case: Case,
    test: LabTest,
    ranks: int,
    *,
    particles: int | None = None,
    timestep: float | None = None,
    packed: bool = False,
) -> RunCost:
    """The cost of ``case`` on ``ranks`` ranks; ``particles`` and ``timestep`` (s) from the packed specimen
    and its loading plan where known (``packed``: no packing left to do)."""
    n = particles if particles is not None else _expected_particles(case)
    if timestep is not None:
        dts = (timestep, timestep)
    else:
        est = estimated_timestep(case)
        dts = (TIMESTEP_FACTOR[0] * est, TIMESTEP_FACTOR[1] * est)
    L = case.loading
    hold = (L.hold_steps_at(dts[1]), L.hold_steps_at(dts[0]))  # more steps at the shorter step
    velocity = L.velocity

    def steps(travel: float | None) -> tuple[int, int] | None:
        if travel is None or not velocity:
            return None
        return (hold[0] + math.ceil(travel / (velocity * dts[1])), hold[1] + math.ceil(travel / (velocity * dts[0])))

    limit = L.travel(case)
    stop = test.stop_travel(case)
    if stop is not None and limit is not None:
        stop = min(stop, limit)
    return RunCost(
        ranks=ranks,
        particles=n,
        particles_known=particles is not None,
        timestep_s=dts,
        hold_steps=hold,
        stop_steps=steps(stop),
        limit_steps=steps(limit),
        packing_s=None if packed or not case.has_concrete else _packing_s(case, n),
        packing_ranks=case.packing.ranks,
    )


def _expected_particles(case: Case) -> int:
    n = estimated_particles(case) if case.has_concrete else 0
    if case.has_steel:
        from cdem.generator.reinforcement import steel_layout  # noqa: PLC0415

        n += int(steel_layout(case).n)
    return n


def _packing_s(case: Case, n: int) -> tuple[float, float]:
    """s of packing ``n`` particles on the case's packing ranks (the steel is placed, not packed)."""
    p = case.packing
    growth = p.growth_increments * p.steps_per_increment
    few, many = (growth + k * p.max_relax_steps for k in PACKING_RELAXATIONS)
    return few * n / (PACKING_RATE[1] * p.ranks), many * n / (PACKING_RATE[0] * p.ranks)


def span(seconds: tuple[float, float]) -> str:
    """'4-9 min', '1.2-3 h': a range of wall time in the unit of its upper end."""
    low, high = seconds
    for unit, size in (("h", 3600.0), ("min", 60.0), ("s", 1.0)):
        if high >= 2 * size or unit == "s":
            return f"{_round(low / size)}-{_round(high / size)} {unit}"
    raise AssertionError("unreachable")


def steps_text(steps: tuple[int, int]) -> str:
    """'31,000' or '26,000-39,000'."""
    low, high = (int(float(f"{s:.2g}")) for s in steps)
    return f"{low:,}" if low == high else f"{low:,}-{high:,}"


def _round(x: float) -> str:
    return f"{x:.0f}" if x >= 10 else f"{x:.2g}"
