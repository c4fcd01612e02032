"""Tension of a bare steel bar: the bar's own stress-strain curve (elastic modulus, yield plateau), the
check of the steel bond against its inputs."""

from __future__ import annotations

import math
from typing import Literal

import numpy as np

from cdem.generator.case import Case
from cdem.generator.loading import (
    LoadingPlan,
    base_ctx,
    plan_start,
    steel_groups,
)
from cdem.generator.loading_section import Loading
from cdem.generator.render import num, render
from cdem.postproc.bar_tension import summarize_bar_tension
from cdem.postproc.report import headline_bar, plot_bar_tension, report_markdown_bar
from cdem.records import RunFacts
from cdem.running.measure import BarTensionMeasure

from .base import LabTest


class BarLoading(Loading):
    velocity_key = "grip_velocity"
    shape = "bar"

    test: Literal["bar_tension"]

    def check_case(self, case: Case) -> None:
        bars = case.reinforcement.bars
        if len(bars) != 1:
            raise ValueError(f"reinforcement.bars: bar_tension needs exactly one bar, got {len(bars)}")
        if case.reinforcement.stirrups is not None:
            raise ValueError("reinforcement.stirrups: not used by bar_tension")

    def travel(self, case: Case, height: float | None = None) -> float:
        return self.max_strain * case.specimen.length / 2.0


def plan_bar_tension(case, spec, case_file, case_hash, data_file, chunk, restart_file) -> LoadingPlan:
    """The spheres at both ends of the bar (a twentieth each) are grips moving apart; the gauge spans
    its middle half."""
    L = case.loading
    start = plan_start(case, spec, chunk, walls=False)
    model, table, dt, chunk = start.model, start.table, start.timestep, start.chunk
    bar = case.reinforcement.bars[0]
    order = np.argsort(spec.x[:, 0])
    n = len(order)
    n_grip = max(2, n // 20)
    left_ids = order[:n_grip] + 1
    right_ids = order[-n_grip:] + 1
    i_lo, i_hi = order[n // 4], order[(3 * n) // 4]
    gauge_length = float(spec.x[i_hi, 0] - spec.x[i_lo, 0])
    ctx = base_ctx(case, "bar tension", case_file, case_hash, data_file, restart_file, chunk, model, dt)
    ctx.update(
        velocity=num(L.grip_velocity),
        left_ids=" ".join(str(i) for i in left_ids),
        right_ids=" ".join(str(i) for i in right_ids),
        gauge_ids=[int(i_lo + 1), int(i_hi + 1)],
        gauge_length=num(gauge_length),
        area=num(math.pi * bar.radius**2),
    )
    deck = render("lammps", "load_bar.lmp.j2", ctx)
    return LoadingPlan(
        deck,
        dt,
        chunk,
        len(spec.bonds),
        table,
        L.test,
        speed=L.velocity,
        travel=L.travel(case),
        steel_types=steel_groups(spec),
        contact_table=model["contacts"],
    )


def summarize(case: Case, run: RunFacts) -> dict:
    return summarize_bar_tension(case, run)


def report(df, summary: dict, specimen: dict, folder) -> str:
    plot_bar_tension(df, summary, folder / "stress_strain.png")
    return report_markdown_bar(summary)


BAR_TENSION = LabTest(
    name="bar_tension",
    title="bar tension",
    section=BarLoading,
    template="load_bar",
    plan=plan_bar_tension,
    measure=BarTensionMeasure,
    summarize=summarize,
    report=report,
    headline=headline_bar,
    sweep_keys=("yield_stress_Pa",),
    peak_key="peak_stress_Pa",
    x_at_peak_key="strain_at_peak",
    concrete_analyses=False,
)
