"""The LIGGGHTS stage with the real LIGGGHTS 3.8.0 (never mocked): errors, servo, hand-over, crushing."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from cdem.errors import EngineError
from cdem.generator.handover import read_assembly
from cdem.generator.liggghts_packing import plan_liggghts_packing
from cdem.labtests import load_case
from cdem.running import liggghts

DATA = Path(__file__).parent / "data"
CASE = DATA / "ucs_tiny_liggghts.toml"
pytestmark = pytest.mark.two_ranks  # LIGGGHTS packs on 2 ranks of the system OpenMPI


@pytest.fixture(scope="module")
def packed(tmp_path_factory, liggghts_ready, copy_case):
    """The tiny cylinder packed by LIGGGHTS on 2 ranks of the system OpenMPI (its packing.ranks = 2) and
    bonded (about 40 s)."""
    from cdem.runner import Runner

    folder = tmp_path_factory.mktemp("liggghts")
    case = copy_case(CASE, folder, {'engine = "liggghts"': 'engine = "liggghts"\nranks = 2'})
    (folder / "ucs_tiny.toml").write_text((DATA / "ucs_tiny.toml").read_text())  # its base
    out = folder / "ucs_tiny_liggghts"
    Runner(case, out, progress=False, echo=None).run(specimen_only=True)
    assert json.loads((out / "liggghts" / "liggghts.json").read_text())["ranks"] == 2
    return out


def test_a_bad_command_names_its_line_and_leaves_the_caller_alive(tmp_path, liggghts_ready):
    deck = liggghts.SMOKE_DECK + "# a comment\nfix oops all no/such/style 1 2 3\nrun 1\n"
    line = deck.splitlines().index("fix oops all no/such/style 1 2 3") + 1
    (tmp_path / "bad.lig").write_text(deck)
    with pytest.raises(EngineError) as info:
        liggghts.run_stage({"deck": "bad.lig", "out": "x.npz"}, tmp_path, poll_s=0.1)
    text = str(info.value)
    assert f"bad.lig line {line}: fix oops all no/such/style 1 2 3" in text
    assert "Invalid fix style" in text.split("\n")[0]  # LIGGGHTS' own message
    assert liggghts.smoke_test().startswith("LIGGGHTS (Version")  # this process goes on, and so does LIGGGHTS


def test_servo_holds_the_platen_at_the_target_force(packed):
    result = json.loads((packed / "liggghts" / "liggghts.json").read_text())
    assert result["converged"]
    window = load_case(CASE).packing.liggghts.hold_window
    last = [h["ratio"] for h in result["history"][-window:]]
    assert all(abs(r - 1.0) <= 0.01 for r in last), last  # chunk-averaged force within 1 % for the whole window
    # independent check from the packed state: the bottom platen (a fixed mesh at z = -height/2) carries
    # the same force in equilibrium (no gravity now, frictionless mould). Its static Hertz force, with
    # Y* = Y / (2 (1 - nu^2)) and R* = r for a wall, comes from the gathered positions alone; the
    # assembly is at rest, so the damping part is nil. 1.5 %: the servo's 1 % plus its last creep.
    case = load_case(CASE)
    plan = plan_liggghts_packing(case, str(CASE), "t")
    a = read_assembly(packed / "liggghts" / "assembly.npz")
    overlap = a.r - (a.x[:, 2] - plan.z_bottom)
    touching = overlap > 0.0
    y_star = case.packing.liggghts.young_modulus / (2.0 * (1.0 - 0.25**2))
    force = np.sum(4.0 / 3.0 * y_star * np.sqrt(a.r[touching]) * overlap[touching] ** 1.5)
    assert touching.sum() >= 5
    assert force == pytest.approx(plan.target_force, rel=0.015)


def test_both_ends_are_seated_on_their_platens(packed):
    """The loading platens of the LAMMPS stage press on the particles that touch the packing's platens.
    Grown in the closed mould, the top end forms against its platen as the bottom one does, so about
    as many particles touch each (a gravity-settled bed under a servo platen touched half as many at the
    top of ucs_small: the loading then crushed the top end first, 27 % below the LAMMPS-packed peak).
    The counts are judged with a tolerance of 2 % of the smallest radius; 0.75: the tiny cylinder has
    about 40 particles on each end, so a quarter covers the scatter of a random packing."""
    case = load_case(CASE)
    plan = plan_liggghts_packing(case, str(CASE), "t")
    a = read_assembly(packed / "liggghts" / "assembly.npz")
    result = json.loads((packed / "liggghts" / "liggghts.json").read_text())
    top_face = result["platen_z_m"] - plan.plate_thickness / 2.0
    tol = 0.02 * a.r.min()
    on_top = int(np.sum(a.x[:, 2] + a.r >= top_face - tol))
    on_bottom = int(np.sum(a.x[:, 2] - a.r <= plan.z_bottom + tol))
    assert on_bottom >= 15
    assert on_top >= 0.75 * on_bottom, (on_top, on_bottom)


def test_hand_over_keeps_count_radii_and_positions_exactly(packed, monkeypatch):
    from cdem.running.engine import Lammps

    monkeypatch.chdir(packed)  # decks name files by relative paths only
    a = read_assembly(packed / "liggghts" / "assembly.npz")
    result = json.loads((packed / "liggghts" / "liggghts.json").read_text())
    assert a.n == result["n_particles"] == plan_liggghts_packing(load_case(CASE), str(CASE), "t").n_particles
    with Lammps() as lmp:
        lmp.commands(
            [
                "units si",
                "atom_style bpm/sphere",
                "boundary f f f",
                "atom_modify map array",
                "read_data specimen/packed.data",
            ]
        )
        x = lmp.gather("x", 3)
        r = lmp.gather("radius", 1)
    assert len(r) == a.n
    assert np.array_equal(x, a.x) and np.array_equal(r, a.r)  # bit for bit
    report = json.loads((packed / "specimen" / "specimen.json").read_text())
    assert report["engine"] == "liggghts"
    assert report["n_particles"] + report["n_removed_floaters"] == a.n


def _passing(run: Path) -> np.ndarray:
    from cdem.generator.grading import passing_fractions
    from cdem.generator.specimen import read_specimen

    report = json.loads((run / "specimen" / "specimen.json").read_text())
    spec = read_specimen(run / "specimen" / "specimen.data", None, 2500.0, report["n_bond_types"])
    return passing_fractions(spec.r, load_case(CASE).grading.sieve_sizes)


def test_liggghts_and_lammps_packings_agree(packed, tiny_run):
    """Same case, two packing engines. The LIGGGHTS grading follows the sieve curve (its templates
    carry each bin's exact share) and both achieved curves agree to within the LAMMPS packing's own
    deviation from the sieve curve plus 1 %; both porosities are those of a dense random packing of
    the same particles in the same small mould (wall effect included) and agree to 0.05."""
    lig = json.loads((packed / "specimen" / "specimen.json").read_text())
    lmp = json.loads((tiny_run.out / "specimen" / "specimen.json").read_text())
    assert lig["grading_max_error"] < 0.01
    assert np.max(np.abs(_passing(packed) - _passing(tiny_run.out))) <= lmp["grading_max_error"] + 0.01
    assert lig["porosity"] == pytest.approx(lmp["porosity"], abs=0.05)


def test_liggghts_packed_specimen_crushes_with_peak_and_softening(packed):
    from cdem.runner import Runner

    case = packed.parent / CASE.name  # the fixture's copy, which packs on 2 ranks
    result = Runner(case, packed, progress=False, echo=None).run()  # reuses the packed specimen
    s = result.summary
    assert s["peak_stress_Pa"] > 1e6
    rows = (packed / "history.csv").read_text().splitlines()
    header = rows[0].split(",")
    stress = np.array([float(r.split(",")[header.index("stress_Pa")]) for r in rows[1:]])
    assert stress.max() == pytest.approx(s["peak_stress_Pa"], rel=1e-6)
    assert stress[-1] < 0.8 * stress.max()  # past the peak: softening to the stop criterion
    assert (packed / "summary.json").exists()
