"""Brazilian splitting of a cylinder (EN 12390-6): flat platens normal to x squeeze it across a diameter;
the splitting stress is 2 P / (pi l D)."""

from __future__ import annotations

from typing import Literal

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
from cdem.postproc.report import (
    headline_brazilian,
    plot_brazilian,
    report_markdown_brazilian,
)
from cdem.postproc.summary import summarize_brazilian
from cdem.records import RunFacts
from cdem.running.measure import BrazilianMeasure

from .base import Calibration, LabTest


class BrazilianLoading(Loading):
    velocity_key = "platen_velocity"
    shape = "cylinder"

    test: Literal["brazilian_splitting"]

    def travel(self, case: Case, height: float | None = None) -> float:
        return self.max_strain * case.specimen.diameter / 2.0


def plan_brazilian(case, spec, case_file, case_hash, data_file, chunk, restart_file) -> LoadingPlan:
    """Brazilian splitting: flat platens normal to x squeeze the cylinder across a diameter; the splitting
    stress is 2P/(pi l D) with the nominal diameter D and thickness l (specimen.height)."""
    L = case.loading
    start = plan_start(case, spec, chunk)
    model, table, w, dt, chunk = start.model, start.table, start.wall, start.timestep, start.chunk
    ctx = base_ctx(case, "Brazilian splitting", case_file, case_hash, data_file, restart_file, chunk, model, dt)
    ctx.update(
        velocity=num(L.platen_velocity),
        time0="0",
        wall=wall_ctx(w),
        xright=num(float((spec.x[:, 0] + spec.r).max())),
        xleft=num(float((spec.x[:, 0] - spec.r).min())),
        diameter=num(case.specimen.diameter),
        thickness=num(case.specimen.height),
        energy={
            **energy_sampling(case, chunk),
            "walls": ["right", "left"],
            "gamma": num(L.local_damping),
            "gravity": None,
            "gravity_after_damping": None,
            "boundary": f"{num(L.platen_velocity)}*(v_right_force+v_left_force)",
        },
    )
    deck = render("lammps", "load_brazilian.lmp.j2", ctx)
    return LoadingPlan(
        deck,
        dt,
        chunk,
        len(spec.bonds),
        table,
        L.test,
        speed=L.velocity,
        travel=L.travel(case),
        height=case.specimen.height,
        contact_table=model["contacts"],
        has_energy_budget=True,
    )


def summarize(case: Case, run: RunFacts) -> dict:
    return summarize_brazilian(case, run)


def report(df, summary: dict, specimen: dict, folder) -> str:
    plot_brazilian(df, summary, folder / "stress_strain.png")
    return report_markdown_brazilian(summary)


def on_cylinder(old: dict, geometry: tuple[float, float]) -> tuple[dict, dict]:
    """A disc of the calibration diameter, half as thick, squeezed across a diameter."""
    return {"height": round(0.5 * geometry[0], 4)}, {
        "test": "brazilian_splitting",
        "platen_velocity": 0.01,
        "stop_fraction": 0.5,
        "local_damping": old.get("local_damping", 0.1),
        "max_strain": 0.01,
    }


BRAZILIAN_SPLITTING = LabTest(
    name="brazilian_splitting",
    title="Brazilian splitting",
    section=BrazilianLoading,
    template="load_brazilian",
    plan=plan_brazilian,
    measure=BrazilianMeasure,
    summarize=summarize,
    report=report,
    headline=headline_brazilian,
    sweep_keys=(
        "splitting_strength_Pa",
        "peak_force_N",
        "strain_at_peak",
        "broken_fraction_at_peak",
        "quasi_static_ok",
    ),
    peak_key="peak_stress_Pa",
    x_at_peak_key="strain_at_peak",
    calibration=Calibration("brazilian", on_cylinder, lambda s: {"ft_sp": s["splitting_strength_Pa"]}),
)
