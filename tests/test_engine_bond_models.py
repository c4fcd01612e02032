"""The toolkit's bond models (parallel_bond, hentz) in full runs of the tiny cylinder: compression and
direct tension peak and soften, every recorded break met its criterion, the energy budget closes,
a killed run resumes from its checkpoint, and in the elastic range the parallel bond and
bpm/rotational with matched stiffness give the same Young's modulus."""

from __future__ import annotations

import json
import math
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from conftest import kill_after_first_checkpoint

pytestmark = pytest.mark.engine

DATA = Path(__file__).parent / "data"
TINY = DATA / "ucs_tiny.toml"
TENSION = (
    '[loading]\ntest = "uniaxial_tension"\ngrip_velocity = 0.005\ngrip_depth = 0.01\nstop_fraction = 0.3\n'
    "max_strain = 0.003\n"
)
MODELS = {
    "parallel_bond": '[bonds]\nmodel = "parallel_bond"\n',
    "hentz": '[bonds]\nmodel = "hentz"\nsoftening = 2.0\n',
    # w_c = 18.5 um, 13 times the elastic opening at the strength of the tiny cylinder's longest bond
    "cohesive": '[bonds]\nmodel = "cohesive"\nfracture_energy = 20.0\nmoment_factor = 0.0\n',
}


def _case(folder: Path, name: str, extra: str) -> Path:
    path = folder / f"{name}.toml"
    path.write_text(f'[meta]\nbase = "{TINY}"\nname = "{name}"\n\n{extra}')
    return path


def _run(case: Path, out: Path, specimen_from: Path):
    from cdem.runner import Runner

    out.mkdir(parents=True)
    shutil.copytree(specimen_from, out / "specimen")
    return Runner(case, out, progress=False, echo=None).run()


@pytest.fixture(scope="module")
def runs(tiny_run, tmp_path_factory):
    """Compression with the three models and direct tension with the parallel and the cohesive bond, on the
    tiny specimen (1 rank), each reported (crack catalogue, energy budget)."""
    from cdem.report import make_report

    folder = tmp_path_factory.mktemp("bond_models")
    out = {}
    for name, extra in [
        ("ucs_parallel_bond", MODELS["parallel_bond"]),
        ("ucs_hentz", MODELS["hentz"]),
        ("ut_parallel_bond", MODELS["parallel_bond"] + "\n" + TENSION),
        ("ucs_cohesive", MODELS["cohesive"]),
        ("ut_cohesive", MODELS["cohesive"] + "\n" + TENSION),
    ]:
        result = _run(_case(folder, name, extra), folder / name, tiny_run.out / "specimen")
        out[name] = (result.out, make_report(result.out))
    return out


@pytest.mark.parametrize("name", ["ucs_parallel_bond", "ucs_hentz", "ut_parallel_bond", "ucs_cohesive", "ut_cohesive"])
def test_curve_peaks_then_softens_with_growing_damage(runs, name):
    folder, s = runs[name]
    h = pd.read_csv(folder / "history.csv")
    ip = int(h["stress_Pa"].idxmax())
    assert s["stop_reason"] == "stop_fraction"
    assert 0 < ip < len(h) - 2
    assert h["stress_Pa"].iloc[-1] < 0.75 * h["stress_Pa"].iloc[ip]
    broken = h["broken_bonds"].to_numpy()
    assert np.all(np.diff(broken) >= 0)
    assert broken[-1] > 1.5 * max(broken[ip], 1)
    assert s["secant_modulus_Pa"] > 5e9  # bonds of 30 GPa: a solid, not a loose packing


def test_direct_tension_is_weaker_than_compression(runs):
    fc = runs["ucs_parallel_bond"][1]["peak_stress_Pa"]
    ft = runs["ut_parallel_bond"][1]["peak_stress_Pa"]
    assert 0 < ft < fc / 2
    assert runs["ut_parallel_bond"][1]["poisson_ratio"] > 0  # the cylinder narrows as it stretches


def _breaks_with_geometry(folder: Path, multiplier: float):
    """The break records with each bond's radius R, area A and moments of inertia I, J (SI)."""
    from cdem.postproc.broken import read_broken_bonds
    from cdem.postproc.dumps import read_frame

    b = read_broken_bonds(folder / "broken_bonds.dump")
    ini = read_frame(folder / "dumps" / "atoms.initial.dump", "initial").data
    radius = pd.Series(ini["radius"].to_numpy(), index=ini["id"].to_numpy())
    r = multiplier * np.minimum(radius.loc[b["id1"]].to_numpy(), radius.loc[b["id2"]].to_numpy())
    return b, r, math.pi * r**2, math.pi * r**4 / 4.0, math.pi * r**4 / 2.0


def test_every_parallel_bond_break_met_its_criterion(runs):
    """From the recorded forces and moments (10 digits in the dump): tension/bending breaks reached
    sigma_t, shear/twisting breaks stayed below it and reached c - sigma tan(phi); the mode names the
    larger term. Tolerance 1e-4: the radii come from the initial frame, written with 6 digits."""
    from cdem.labtests import load_case

    case = load_case(runs["ucs_parallel_bond"][0] / "case.toml")
    bd = case.bonds
    b, r, area, inertia, polar = _breaks_with_geometry(runs["ucs_parallel_bond"][0], bd.radius_multiplier)
    assert len(b) > 50
    axial = b["normal_force_N"] / area
    bend = bd.beta * b["bending_moment_Nm"] * r / inertia
    shear = b["shear_force_N"] / area
    twist = bd.beta * b["twisting_moment_Nm"] * r / polar
    tensile = b["mode_code"].isin([1, 3]).to_numpy()
    assert np.all(axial[tensile] + bend[tensile] >= bd.tensile_strength * (1 - 1e-4))
    assert np.all((axial >= bend)[b["mode_code"] == 1]) and np.all((axial < bend)[b["mode_code"] == 3])
    sliding = ~tensile
    assert sliding.sum() > 0
    strength = bd.cohesion - axial[sliding] * math.tan(math.radians(bd.friction_angle))
    assert np.all(axial[sliding] + bend[sliding] < bd.tensile_strength)
    assert np.all(shear[sliding] + twist[sliding] >= strength - 1e-4 * np.abs(strength))
    # energy at breakage: the elastic energy of the four springs, positive
    assert np.all(b["energy_J"] > 0)


def test_every_hentz_break_met_its_criterion(runs):
    """Tension breaks at D_max carry no force any more (softening > 0); shear breaks reached
    c A + F_n tan(phi_i) with F_n the compressive force."""
    from cdem.labtests import load_case

    case = load_case(runs["ucs_hentz"][0] / "case.toml")
    bd = case.bonds
    b, r, area, _, _ = _breaks_with_geometry(runs["ucs_hentz"][0], bd.radius_multiplier)
    assert len(b) > 20 and set(b["mode_code"]) <= {1, 2}
    t = b[b["mode_code"] == 1]
    assert np.allclose(t["normal_force_N"], 0.0, atol=1e-9 * bd.tensile_strength * area.max())
    s = b["mode_code"] == 2
    limit = bd.cohesion * area[s] - b.loc[s, "normal_force_N"] * math.tan(math.radians(bd.friction_angle))
    assert np.all(b.loc[s, "shear_force_N"] >= limit - 1e-4 * np.abs(limit))
    assert runs["ucs_hentz"][1]["n_cracks_bending"] == 0 and runs["ucs_hentz"][1]["n_cracks_twisting"] == 0


@pytest.mark.parametrize("name", ["ucs_parallel_bond", "ucs_hentz", "ucs_cohesive"])
def test_energy_budget_closes_with_the_engine_tallies(runs, name):
    s = runs[name][1]
    assert s["energy_closure_error_at_peak"] < 0.05
    assert s["energy_closure_error"] < 0.10
    part = s["energy_budget_J"]
    assert part["bond_breakage_J"]["end"] > 0 and part["bond_strain_J"]["peak"] > 0
    if name in ("ucs_hentz", "ucs_cohesive"):
        assert part["bond_softening_J"]["end"] > 0  # the softening branch dissipates
    else:
        assert part["bond_softening_J"]["end"] == 0
    n_modes = sum(s[f"n_cracks_{m}"] for m in ("tension", "shear", "bending", "twisting"))
    assert n_modes == s["n_cracks"] and s["n_cracks_unknown"] == 0


def test_cohesive_tension_softens_gradually_and_dissipates_more_than_the_brittle_bond(runs):
    """Direct tension, the same specimen: the cohesive bond's softening branch is longer than the parallel
    bond's (gauge strain from the peak to the stop), and bonds soften on the way (micro-cracks at the end)."""
    spans = {}
    for name in ("ut_parallel_bond", "ut_cohesive"):
        folder, s = runs[name]
        h = pd.read_csv(folder / "history.csv")
        ip = int(h["stress_Pa"].idxmax())
        spans[name] = h["gauge_strain"].iloc[-1] - h["gauge_strain"].iloc[ip]
    assert spans["ut_cohesive"] > 1.5 * spans["ut_parallel_bond"] > 0
    assert runs["ut_cohesive"][1]["n_microcracks"] > 0 and runs["ut_parallel_bond"][1]["n_microcracks"] == 0


def test_cohesive_tension_reads_a_fracture_energy_of_the_bonds_order_wherever_it_cracks(runs):
    """The stress-crack opening curve is read over the free length between the grips, so the crack counts
    wherever it forms: its area, G_F to 30 % of the peak, is of the order of the bonds' own fracture energy
    (the bond law's G_b is per bond area; a macro crack crosses bonds at angles and leaves a tail, so not
    equal, but not the near zero a gauge misses a crack with), and the free length's modulus is the gauge's
    within 20 %."""
    s = runs["ut_cohesive"][1]
    soft = s["softening"]
    g_b = 20.0
    assert 0.3 * g_b < soft["fracture_energy_J_per_m2"] < 3.0 * g_b
    assert soft["opening_end_m"] > soft["opening_at_half_strength_m"] > 0
    assert soft["free_length_modulus_Pa"] == pytest.approx(s["secant_modulus_Pa"], rel=0.2)
    assert soft["n_cracked_bonds"] > 0 and abs(soft["crack_height_m"]) < soft["free_length_m"] / 2


def test_cohesive_catalogue_holds_the_micro_cracks_with_their_damage(runs):
    """cracks.csv: the broken bonds (damage 1) and the softening bonds of the last frame (0 < D < 1); the history
    counts every bond that began to soften, at least as many as are broken or damaged at the end."""
    folder, s = runs["ucs_cohesive"]
    cat = pd.read_csv(folder / "cracks.csv")
    broken, damaged = cat[cat["state"] == "broken"], cat[cat["state"] == "damaged"]
    assert len(broken) == s["n_cracks"] > 0 and np.all(broken["damage"] == 1.0)
    assert len(damaged) == s["n_microcracks"] > 0
    assert np.all((damaged["damage"] > 0.0) & (damaged["damage"] < 1.0))
    h = pd.read_csv(folder / "history.csv")
    softened = h["softened_bonds_total"].to_numpy()
    assert np.all(np.diff(softened) >= 0) and softened[-1] >= len(broken) + len(damaged)
    # a parallel bond never softens: its catalogue has broken bonds only
    plain = pd.read_csv(runs["ucs_parallel_bond"][0] / "cracks.csv")
    assert set(plain["state"]) == {"broken"} and runs["ucs_parallel_bond"][1]["n_microcracks"] == 0


# the cohesive bond's state through a restart is checked bit for bit on two spheres in CI
# (test_bond_plugin.py); its full run on the tiny cylinder is long
@pytest.mark.parametrize("model", ["parallel_bond", pytest.param("cohesive", marks=pytest.mark.long)])
def test_killed_run_resumes_from_its_checkpoint(runs, tiny_run, tmp_path, model):
    """The bond states (per-atom array, damage included) and break totals come back from the restart file:
    killed after its first checkpoint and resumed, the run is the uninterrupted one bit for bit (one rank)."""
    case = _case(tmp_path, f"ucs_{model}", MODELS[model] + "\n[output]\ncheckpoint_every = 4000\n")
    out = tmp_path / "resumed"
    out.mkdir()
    shutil.copytree(tiny_run.out / "specimen", out / "specimen")
    cmd = [sys.executable, "-m", "cdem.cli", "run", str(case), "--out", str(out), "--no-progress"]
    kill_after_first_checkpoint(cmd, out)
    res = subprocess.run(cmd + ["--resume"], capture_output=True, text=True, timeout=900)
    assert res.returncode == 0, res.stdout + res.stderr
    reference = runs[f"ucs_{model}"][0]
    for name in ("history.csv", "broken_bonds.dump"):
        assert (out / name).read_bytes() == (reference / name).read_bytes(), name
    part = pd.read_csv(out / "history.csv")
    assert np.all(np.diff(part["bond_released_total_J"].to_numpy()) >= 0)  # carried on from the restart file
    summ = json.loads((out / "summary.json").read_text())
    # the reference was reported (its summary recomputed from the 10-digit history): equal to that precision
    assert summ["peak_stress_Pa"] == pytest.approx(runs[f"ucs_{model}"][1]["peak_stress_Pa"], rel=1e-9)


def test_elastic_modulus_matches_bpm_with_matched_stiffness(tmp_path):
    """One-size spheres bonded across gaps of at most 10 um (bond length = Ra + Rb within 0.2 %), so
    that bpm/rotational's stiffness per bond length and the parallel bond's per Ra + Rb agree; contacts
    nearly stiffness-free and bonds too strong to break: the gauge moduli agree within 2 %."""
    common = (
        "[grading]\nsieve_sizes = [0.006, 0.00601]\npassing = [0.0, 1.0]\nd_min = 0.006\nporosity = 0.4\n\n"
        "[contacts]\nyoung_modulus = 2e6\n\n[packing]\nn_types = 1\ninitial_fraction = 0.2\n\n"
        "[loading]\nmax_strain = 0.0002\n\n[output]\nhistory_every = 100\n"
    )
    strong = "tensile_strength = 5.4e9\ncohesion = 10.5e9\ngap = 1e-5\n"
    bpm = _case(tmp_path, "elastic_bpm", common + "\n[bonds]\n" + strong)
    pb = _case(tmp_path, "elastic_pb", common + '\n[bonds]\nmodel = "parallel_bond"\n' + strong)
    from cdem.runner import Runner

    first = Runner(bpm, tmp_path / "bpm", progress=False, echo=None).run()
    second = _run(pb, tmp_path / "pb", first.out / "specimen")
    for r in (first, second):
        assert r.summary["n_broken_end"] == 0
    e_bpm, e_pb = first.summary["secant_modulus_Pa"], second.summary["secant_modulus_Pa"]
    assert e_bpm > 1e9
    assert e_pb == pytest.approx(e_bpm, rel=0.02)
