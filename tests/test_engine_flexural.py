"""Bending and steel on the real LAMMPS engine: the tiny three-point beam (gravity, cracks, force balance),
an elastic beam against Timoshenko beam theory, the tiny reinforced four-point beam, the bar tension test.

The beams load on 2 ranks (`cdem run --ranks 2`; CI has two cores); the bar runs in-process.
"""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from conftest import ROOT, run_on_two_ranks

from cdem.generator.micro import RadiusClasses, TypeMap
from cdem.generator.specimen import read_specimen
from cdem.labtests import load_case
from cdem.postproc.broken import read_broken_bonds

pytestmark = [pytest.mark.engine, pytest.mark.two_ranks]
DATA = Path(__file__).parent / "data"


def _specimen(out: Path):
    rep = json.loads((out / "specimen" / "specimen.json").read_text())
    rc, tm = rep["radius_classes"], rep["type_map"]
    spec = read_specimen(
        out / "specimen" / "specimen.data",
        RadiusClasses(np.array(rc["edges"]), np.array(rc["representative"])),
        2500.0,
        rep["n_bond_types"],
        TypeMap(tm["n_concrete"], tuple(tm["steel_radii"])),
    )
    return spec, rep


@pytest.fixture(scope="module")
def beam(tmp_path_factory, packed_specimens):
    """The tiny three-point beam to its stop criterion on 2 ranks (gravity on, a long hold on the supports)."""
    out = tmp_path_factory.mktemp("beams") / "beam_tiny"
    summ = run_on_two_ranks(DATA / "beam_tiny.toml", out, timeout=1200, specimen=packed_specimens["beam_tiny.toml"])
    return out, summ


# the tiny reinforced beam in both steel bonds: the toolkit's own (bond style cdem: parallel-bond concrete,
# cdem steel and interface) in CI; bpm concrete with bpm/spring/plastic steel under bond_style hybrid in the
# long suite (about 5 min on 2 cores)
@pytest.fixture(
    scope="module", params=[pytest.param("beam_tiny_rc.toml", marks=pytest.mark.long), "beam_tiny_rc_cdem.toml"]
)
def rc_beam(tmp_path_factory, request, packed_specimens):
    out = tmp_path_factory.mktemp("beams") / Path(request.param).stem
    summ = run_on_two_ranks(DATA / request.param, out, timeout=1200, specimen=packed_specimens.get(request.param))
    return out, summ


def _lattice_beam(case):
    """A 20 x 5 x 5 simple-cubic beam of bonded 4 mm spheres (160 x 40 x 40 mm): a flat bottom face, so
    each roller bears on a whole row of spheres across the width."""
    from cdem.generator.micro import radius_classes
    from cdem.generator.specimen import Specimen

    r = 0.004
    idx = np.array([(i, j, k) for i in range(20) for j in range(5) for k in range(5)])
    x = (idx - np.array([9.5, 2.0, 2.0])) * 2 * r
    radii = np.full(len(x), r)
    classes = radius_classes(radii, 1)
    lookup = {tuple(t): n for n, t in enumerate(idx)}
    bonds = [
        (lookup[tuple(t)], lookup[(t[0] + dx, t[1] + dy, t[2] + dz)])
        for t in idx
        for dx, dy, dz in ((1, 0, 0), (0, 1, 0), (0, 0, 1))
        if (t[0] + dx, t[1] + dy, t[2] + dz) in lookup
    ]
    bonds = np.array(bonds)
    return Specimen(
        x=x,
        r=radii,
        types=classes.classify(radii),
        classes=classes,
        density=2500.0,
        bonds=bonds,
        bond_types=np.ones(len(bonds), dtype=int),
        n_bond_types=1,
    )


def test_beam_on_its_supports_carries_its_weight(tmp_path):
    """Rollers and their force measurement: a flat-bottomed bonded beam resting on its two supports under
    gravity (loading roller not yet moving) settles, and the support reactions sum to its weight within 1 %,
    half on each support."""
    from cdem.generator.case import case_hash
    from cdem.io import working_dir
    from cdem.labtests import plan_loading
    from cdem.running.engine import Lammps
    from cdem.running.plugin_build import copy_into

    case = load_case(DATA / "beam_tiny.toml")
    spec = _lattice_beam(case)
    copy_into(tmp_path)  # the deck loads the folder's copy of the plugin (load cell and energy powers)
    (tmp_path / "specimen").mkdir()
    spec.write_data(tmp_path / "specimen" / "lattice.data", "lattice beam", 0.02)
    plan = plan_loading(case, spec, "beam_tiny.toml", case_hash(case), "specimen/lattice.data", 100)
    assert plan.hold_steps >= 10_000 and plan.weight == pytest.approx(float(spec.masses().sum()) * 9.81)
    with working_dir(tmp_path), Lammps(log_file="log.lammps") as lmp:
        lmp.run_deck(plan.deck, "load_bending.lmp")
        lmp.command("run 0")
        for _ in range(100):  # 10,000 of the hold's steps
            lmp.command("run 100 pre yes post no")
        support = lmp.scalar("support_force_avg")
        s1, s2 = lmp.scalar("support1_force_avg"), lmp.scalar("support2_force_avg")
        load = lmp.scalar("load_force_avg")
    assert abs(support - plan.weight) / plan.weight < 0.01
    assert abs(s1 - s2) < 0.01 * plan.weight
    assert abs(load) < 1e-6 * plan.weight


def test_beam_peaks_softens_and_balances_forces(beam):
    out, summ = beam
    df = pd.read_csv(out / "history.csv")
    f = df["load_force_N"].to_numpy()
    ip = int(np.argmax(f))
    assert 5 < ip < len(f) - 2
    assert summ["stop_reason"] == "stop_fraction" and f[-1] < 0.3 * f[ip]
    assert summ["n_broken_end"] > summ["n_broken_at_peak"]
    b = df["broken_bonds"].to_numpy()
    assert np.all(np.diff(b) >= 0)
    # supports = load + weight on the loaded rising branch (quasi-static equilibrium), but for the specimen's
    # inertia and the local damping's net force, which the summary measures (the tiny beam's specimen packed
    # on one rank by the default relaxation rules: 3.9 % imbalance, 4.2 % of it damping, 1.3 % inertia; by the
    # converged rules, as now: 3.0 %)
    assert summ["force_balance_error"] < 0.06
    explained = summ["force_balance_damping_share"] + summ["force_balance_inertia_share"]
    assert summ["force_balance_error"] <= explained + 0.01
    assert summ["quasi_static_ok"]
    # the deflection relative to the supports is smaller than the jack travel (roller indentation, seating)
    assert 0 < summ["deflection_at_peak_m"] < summ["displacement_at_peak_m"]
    # modulus of rupture by 3FL/(2bd^2)
    assert summ["modulus_of_rupture_Pa"] == pytest.approx(3 * summ["peak_force_N"] * 0.12 / (2 * 0.04 * 0.04**2))
    for key in (
        "peak_force_N",
        "displacement_at_peak_m",
        "deflection_at_peak_m",
        "modulus_of_rupture_Pa",
        "initial_stiffness_N_per_m",
        "n_broken_at_peak",
        "n_broken_end",
        "force_balance_error",
        "steps",
        "wall_time_s",
    ):
        assert key in summ


def test_three_point_beam_cracks_first_at_midspan_bottom(beam):
    """Away from the rollers' contact zones (local crushing under a rigid roller on a few spheres), the
    first ten broken bonds lie at mid-span (middle sixth of the 0.12 m span) in the tension half."""
    out, summ = beam
    assert summ["first_cracks_abs_x_m"] < 0.02
    assert summ["first_cracks_z_m"] < 0.0
    # contact crushing stays a minority of the damage up to the peak
    assert summ["n_broken_bearing_at_peak"] < 0.5 * summ["n_broken_at_peak"]
    broken = read_broken_bonds(out / "broken_bonds.dump")
    assert len(broken) == summ["n_broken_end"]


def test_beam_report_writes_plot_and_tables(beam):
    from figure_checks import captured_figures, figure_problems

    from cdem.report import make_report

    out, summ = beam
    with captured_figures() as seen:
        s = make_report(out)
    assert "force_displacement.png" in {path.name for path, _ in seen}
    assert [p for path, fig in seen for p in figure_problems(path, fig, summ["case"])] == []
    assert (out / "force_displacement.png").stat().st_size > 10_000
    text = (out / "report.md").read_text()
    assert "modulus of rupture" in text and "force balance" in text
    assert s["peak_force_N"] == pytest.approx(summ["peak_force_N"])


def _timoshenko_stiffness(E: float, nu: float, span: float, b: float, d: float) -> float:
    """N/m at mid-span of a simply supported beam under a central load: bending plus shear (kappa 5/6)."""
    I, A = b * d**3 / 12.0, b * d
    G = E / (2.0 * (1.0 + nu))
    return 1.0 / (span**3 / (48.0 * E * I) + span / (4.0 * (5.0 / 6.0) * G * A))


def test_elastic_beam_stiffness_matches_timoshenko(beam, tmp_path, copy_case, packed_specimens):
    """Bonds unbreakable: the mid-span stiffness (load vs LVDT deflection) is within 25 % of Timoshenko beam
    theory with the E and nu measured on a cylinder of the same material (same grading and micro parameters)."""
    out, _ = beam
    elastic = {
        "tensile_strength = 5e6": "tensile_strength = 1e10",
        "gravity = true": "gravity = false",
        "hold_steps = 10000": "hold_steps = 0",
        "max_displacement = 0.0003": "max_displacement = 0.00003",
        "roller_velocity = 0.01": "roller_velocity = 0.02",
    }
    case = copy_case(DATA / "beam_tiny.toml", tmp_path, elastic)
    folder = tmp_path / "elastic_beam"
    folder.mkdir()
    shutil.copytree(out / "specimen", folder / "specimen")  # the same beam specimen
    summ = run_on_two_ranks(case, folder, timeout=900)
    assert summ["n_broken_end"] == 0
    k_beam = summ["initial_stiffness_N_per_m"]

    cyl = DATA / "ucs_tiny_beam_material.toml"  # the beam's grading, contacts and bonds, unbreakable
    csumm = run_on_two_ranks(cyl, tmp_path / "elastic_cylinder", timeout=900, specimen=packed_specimens[cyl.name])
    E, nu = csumm["secant_modulus_Pa"], csumm["poisson_ratio"]
    assert 5e9 < E < 60e9 and 0.0 < nu < 0.45
    k_theory = _timoshenko_stiffness(E, nu, 0.12, 0.04, 0.04)
    assert k_beam == pytest.approx(k_theory, rel=0.25), (k_beam, k_theory, E, nu)


def test_reinforced_beam_layout_bonds_and_cracks(rc_beam):
    out, summ = rc_beam
    spec, rep = _specimen(out)
    steel = spec.is_steel
    case = load_case(out / "case.toml")
    from cdem.generator.reinforcement import steel_layout

    lay = steel_layout(case)
    assert steel.sum() == lay.n == rep["n_steel"]
    assert np.allclose(spec.x[steel], lay.x) and np.allclose(spec.r[steel], lay.r)
    # no concrete sphere overlaps the steel
    from scipy.spatial import cKDTree

    xc, rc = spec.x[~steel], spec.r[~steel]
    tree = cKDTree(xc)
    for p, r in zip(spec.x[steel], spec.r[steel]):
        near = tree.query_ball_point(p, r + rc.max())
        if near:
            assert np.all(np.linalg.norm(xc[near] - p, axis=1) >= r + rc[near] - 1e-9)
    kinds = rep["n_bonds_by_kind"]
    assert kinds["steel"] > 0 and kinds["interface"] > 0 and kinds["concrete"] > 0
    # four-point: the first cracks (away from the rollers) open between the loading rollers at x = +-0.02 m
    # (half a particle of tolerance), in the tension half
    assert summ["first_cracks_abs_x_m"] < 0.02 + 0.0025
    assert summ["first_cracks_z_m"] < 0.0
    # the bars carry tension once the concrete has cracked
    assert summ["steel_peak_stress_Pa"] > 0.0
    assert summ["modulus_of_rupture_Pa"] == pytest.approx(3 * summ["peak_force_N"] * 0.04 / (0.04 * 0.04**2))


def test_reinforced_beam_energy_budget_closes(rc_beam):
    """Every bond holds no energy before the rollers move, and with the steel's energies the budget
    closes. bpm (bond_style hybrid): each bond rebuilt from its own reference, the steel's elastic energy,
    plastic work and dashpots sampled; measured on 2 ranks 8.5 % at the peak, 4.4 % at the end (a burst of
    breakage at 0.053 mm of jack travel is the gap); bonds rebuilt from the hybrid style's extras gave 1e18 %.
    Bond style cdem: the engine's own totals (steel in the bonds' energy and the plastic work total);
    measured 1.9 % at the peak and at the end."""
    import pandas as pd

    from cdem.report import make_report

    out, _ = rc_beam
    history = pd.read_csv(out / "history.csv")
    assert abs(history["bond_energy_J"].iloc[0]) < 1e-9
    s = make_report(out)
    if "steel_elastic_J" in history:  # bpm/spring/plastic steel
        assert history["steel_elastic_J"].iloc[0] < 1e-9
        assert s["energy_budget_J"]["steel_elastic_J"]["peak"] > 0.0
    else:
        assert "bond_plastic_total_J" in history and s["energy_budget_J"]["bond_strain_J"]["peak"] > 0.0
    assert s["energy_closure_error_at_peak"] < 0.15 and s["energy_closure_error"] < 0.10


def test_reinforced_beam_report_carries_the_hand_calculation(rc_beam):
    """The cross-check of every beam report: hand-calculated stiffness, cracking and (reinforced) yield and
    ultimate loads, and the DEM / hand ratios in summary.json."""
    from cdem.report import make_report

    out, _ = rc_beam
    s = make_report(out)
    h = s["hand_calculation"]
    assert h["yield_force_N"] > h["cracking_force_N"] > 0.0 and h["ultimate_force_N"] > h["cracking_force_N"]
    assert h["dem_over_hand"]["stiffness"] == pytest.approx(s["initial_stiffness_N_per_m"] / h["stiffness_N_per_m"])
    assert s["cracking_force_N"] is not None and 0.0 < s["cracking_force_N"] < s["peak_force_N"]
    assert "Against hand calculation" in (out / "report.md").read_text()


@pytest.mark.parametrize("case", ["bar_tension.toml", "bar_tension_cdem.toml"])
def test_bar_tension_is_elastic_perfectly_plastic(tmp_path, case):
    """bpm/spring/plastic and the cdem steel bond: E within 5 % of 210 GPa, the 0.2 % yield within 5 % of
    500 MPa, and a flat plateau (no snap)."""
    from cdem.runner import Runner

    res = Runner(ROOT / "cases" / case, tmp_path / "bar", progress=False, echo=None).run()
    s = res.summary
    assert s["young_modulus_Pa"] == pytest.approx(210e9, rel=0.05)
    assert s["yield_stress_Pa"] == pytest.approx(500e6, rel=0.05)
    assert s["n_broken_end"] == 0
    assert s["plateau_strain_range"][1] > 3 * 500e6 / 210e9  # the plateau reaches well past the yield strain
    assert s["plateau_stress_spread"] < 0.02  # flat: elastic-perfectly plastic, not hardening or snapping
    df = pd.read_csv(tmp_path / "bar" / "history.csv")
    late = df[df["bar_strain"] > 2 * 500e6 / 210e9]
    assert len(late) > 5 and late["bar_stress_Pa"].min() > 0.95 * 500e6
    assert math.isfinite(s["young_modulus_error"])


@pytest.mark.long  # about 5.5 min on 2 cores (the legacy run holds 53,000 steps); `make test-long`
def test_beam_result_unchanged_by_the_time_step_rule(beam, tmp_path):
    """The tiny beam with the first time step rule (`timestep_rule = "legacy"`, a step about 5x smaller)
    on the same specimen, holding on its supports for the same time (the hold is counted in steps):
    peak force and initial stiffness within 2 % of the default rule's."""
    from cdem.labtests import plan_loading

    out, summ = beam
    legacy = tmp_path / "legacy"
    legacy.mkdir()
    shutil.copytree(out / "specimen", legacy / "specimen")
    case = tmp_path / "beam_tiny_legacy.toml"
    text = f'[meta]\nbase = "{DATA / "beam_tiny.toml"}"\n\n[loading]\ntimestep_rule = "legacy"\n'
    case.write_text(text)
    spec, _ = _specimen(out)
    old_case = load_case(case)
    dt_old = plan_loading(
        old_case, spec, case.name, "-", "specimen/specimen.data", old_case.output.history_every
    ).timestep
    hold = round(old_case.loading.hold_steps * summ["timestep_s"] / dt_old)
    case.write_text(text + f"hold_steps = {hold}\n")
    old = run_on_two_ranks(case, legacy, timeout=1800)
    assert old["timestep_s"] == pytest.approx(dt_old)
    assert old["timestep_s"] < 0.5 * summ["timestep_s"]
    assert summ["peak_force_N"] == pytest.approx(old["peak_force_N"], rel=0.02)
    assert summ["initial_stiffness_N_per_m"] == pytest.approx(old["initial_stiffness_N_per_m"], rel=0.02)


@pytest.mark.long  # about 55 min on 2 cores (203,000 steps of 204 ns): `make test-long`
def test_flexural_reinforced_beam_yields_and_keeps_its_plateau(tmp_path):
    """The small flexural beam of the thesis' reinforced section on the calibrated concrete (a/d 3.0, the
    toolkit's steel bond): its bottom bars yield, at a load within 25 % of the hand calculation's first
    yield (an under-reinforced section's yield load is the bars' force times the lever arm, which the
    concrete changes little), and the beam is ductile: from first yield until a bar bond reaches the
    steel's fracture strain (or the end) the load stays above 90 % of the yield load, over a jack travel
    of at least half the travel to first yield (displacement ductility 1.5 or more)."""
    out = tmp_path / "flexural"
    summ = run_on_two_ranks(ROOT / "cases" / "4pb_rc_flexural_calibrated.toml", out, timeout=3 * 3600)
    assert summ["steel_yielded"]
    assert summ["steel_yield_force_N"] == pytest.approx(summ["hand_calculation"]["yield_force_N"], rel=0.25)
    assert summ["steel_plateau_min_force_N"] >= 0.9 * summ["steel_yield_force_N"]
    plateau_end = summ["steel_fracture_displacement_m"] or float(
        pd.read_csv(out / "history.csv")["jack_disp_m"].iloc[-1]
    )
    assert plateau_end - summ["steel_yield_displacement_m"] >= 0.5 * summ["steel_yield_displacement_m"]
    assert summ["stop_reason"] == "max_displacement"
    assert summ["quasi_static_ok"] and summ["energy_closure_error"] < 0.05
