"""Measure the largest stable time step of a packed specimen (``cdem timestep``).

The specimen is run free (no walls), undamped and with unbreakable bonds, from random velocities,
at multiples of the undamped stability bound of ``cdem.generator.timestep``. Energy can then only be
exchanged between kinetic and elastic forms; an unstable step makes the kinetic energy grow
exponentially. A step counts as stable when the largest kinetic energy of the run's second half is
at most ``GROWTH_LIMIT`` times that of its first half.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cdem.bounded import read_json
from cdem.generator.case import Case
from cdem.generator.loading import model_context
from cdem.generator.render import header_context, num, render
from cdem.generator.specimen import Specimen, read_folder_specimen
from cdem.generator.timestep import frequency_bound, highest_frequency, verlet_limit
from cdem.io import working_dir
from cdem.paths import RunPaths
from cdem.running.engine import Lammps
from cdem.running.plugin_build import copy_into

GROWTH_LIMIT = 2.0
CHECK_EVERY = 10  # steps between kinetic energy checks
BLOW_UP = 1e3  # kinetic energy / the initial one: the run is stopped as unstable
BOLTZMANN = 1.380649e-23  # J/K (LAMMPS units si)
PROBE_SPEED = 1e-3  # m/s, rms of the random velocities


@dataclass(frozen=True)
class Probe:
    """One run: the step as a multiple of the undamped bound, the kinetic energy growth, stability."""

    factor: float
    timestep_s: float
    growth: float  # max KE of the second half / max KE of the first half
    intact_bonds: int
    stable: bool


def unbreakable(case: Case, damped: bool = False) -> Case:
    """The case with bonds that cannot break or soften, and (``damped`` False) every dashpot removed."""
    changes: dict = {}
    if case.bonds is not None:
        changes.update({"bonds.tensile_strength": 1e10, "bonds.cohesion": 1e13})
        if case.bonds.model == "hentz":
            changes["bonds.softening"] = 0.0
    if case.steel is not None:
        changes.update({"steel.fracture_strain": 1.0, "steel.yield_strength": 1e10})
    if case.interface is not None:
        # 10 GPa: out of reach in a probe, and no stronger than the bar (the case checks refuse that)
        changes.update({"interface.tensile_strength": 1e10, "interface.cohesion": 1e10})
    if not damped:
        changes["contacts.damping_ratio"] = 0.0
        for section in ("bonds", "steel", "interface"):
            if getattr(case, section) is not None:
                changes[f"{section}.damping_ratio"] = 0.0
    return case.with_changes(changes)


def folder_specimen(folder: Path, case: Case) -> Specimen:
    """The packed specimen of a run folder (specimen/specimen.data and its report)."""
    report = read_json(RunPaths(folder).specimen_report, folder)  # bounded, of the folder's own
    return read_folder_specimen(folder / "specimen", case, report)


def undamped_bound(case: Case, spec: Specimen) -> float:
    """s: the undamped stability bound of the free specimen (no wall), generator.timestep."""
    _, _, stiffness = model_context(case, spec)
    return verlet_limit(frequency_bound(spec.r, spec.masses(), stiffness.bonds))


def undamped_exact(case: Case, spec: Specimen) -> float:
    """s: the undamped limit for the exact highest frequency of the free specimen (timestep_rule "eigen")."""
    _, _, stiffness = model_context(case, spec)
    return verlet_limit(highest_frequency(spec.x, spec.r, spec.masses(), stiffness.bonds))


def probe_deck(case: Case, spec: Specimen, timestep: float, steps: int, seed: int) -> str:
    chunk = max(1, steps // 20)  # thermo rows
    model, _, _ = model_context(case, spec)
    ctx = header_context("time step probe", "case.toml", case.meta.name, "-", seed)
    ctx.update(model)
    temperature = float(np.mean(spec.masses())) * PROBE_SPEED**2 / BOLTZMANN
    ctx.update(
        data_file="specimen/specimen.data",
        restart_file=None,
        timestep=num(timestep),
        thermo_every=chunk,
        broken_every=chunk,
        speed=num(PROBE_SPEED),
        temperature=num(temperature),
        seed=seed,
    )
    return render("lammps", "stability.lmp.j2", ctx)


def run_probe(case: Case, spec: Specimen, factor: float, bound: float, steps: int = 4000, seed: int = 4321) -> Probe:
    """Run ``steps`` steps at ``factor`` x ``bound`` (the working directory is the run folder)."""
    chunks = max(2, steps // CHECK_EVERY)
    deck = probe_deck(case, spec, factor * bound, steps, seed)
    kinetic = []
    blew_up = False
    with Lammps() as lmp:
        lmp.run_deck(deck, "stability.lmp")
        lmp.command("run 0")
        start = lmp.scalar("kinetic")
        for _ in range(chunks):
            lmp.command(f"run {max(1, steps // chunks)}")
            kinetic.append(lmp.scalar("kinetic"))
            # an unstable step: stop before the particles fly apart (the neighbour bins would follow them)
            if not math.isfinite(kinetic[-1]) or kinetic[-1] > BLOW_UP * start:
                blew_up = True
                break
        bonds = int(round(lmp.scalar("intact_bonds")))
    half = chunks // 2
    first, second = max(kinetic[:half]), max(kinetic[half:], default=0.0)
    growth = math.inf if blew_up or first <= 0 else second / first
    return Probe(factor, factor * bound, growth, bonds, stable=growth <= GROWTH_LIMIT and bonds == len(spec.bonds))


def probe_folder(
    folder: str | Path, own: Case, chosen: float, factors: list[float], steps: int = 4000, damped: bool = False
) -> dict:
    """Probe a run folder's specimen (of the case ``own``, whose loading deck takes the step ``chosen``, s)
    at each factor x the undamped bound; the first unstable factor bounds the empirical limit from above.
    ``damped``: keep the case's dashpots (the bound stays the undamped one, so that the two measurements
    share a scale)."""
    folder = Path(folder)
    case = unbreakable(own, damped)
    spec = folder_specimen(folder, case)
    bound = undamped_bound(case, spec)
    copy_into(folder)
    with working_dir(folder):
        probes = [run_probe(case, spec, f, bound, steps) for f in sorted(factors)]
    stable = [p.factor for p in probes if p.stable]
    unstable = [p.factor for p in probes if not p.stable]
    return {
        "bound_s": bound,
        "exact_s": undamped_exact(case, spec),
        "case_timestep_s": chosen,
        "case_factor": chosen / bound,
        "damped": damped,
        "probes": [p.__dict__ for p in probes],
        "largest_stable_factor": max(stable) if stable else None,
        "smallest_unstable_factor": min(unstable) if unstable else None,
    }
