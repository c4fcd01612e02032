"""The tiny cylinder run on the real LAMMPS engine: physics, preparation rules, outputs, MPI, determinism."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from conftest import run_on_two_ranks

from cdem.generator.assembly import coordination, neighbour_pairs, solid_fraction
from cdem.generator.case_geometry import specimen_volume
from cdem.generator.grading import grading_error
from cdem.generator.micro import RadiusClasses
from cdem.generator.specimen import read_specimen
from cdem.io import write_json
from cdem.labtests import load_case

pytestmark = pytest.mark.engine


def _history(run) -> pd.DataFrame:
    return pd.read_csv(run.out / "history.csv")


def _specimen(run):
    rep = json.loads((run.out / "specimen" / "specimen.json").read_text())
    rc = rep["radius_classes"]
    classes = RadiusClasses(np.array(rc["edges"]), np.array(rc["representative"]))
    return read_specimen(run.out / "specimen" / "specimen.data", classes, 2500.0, rep["n_bond_types"]), rep


def test_curve_rises_peaks_and_softens(tiny_run):
    df = _history(tiny_run)
    s = df["stress_Pa"].to_numpy()
    ip = int(np.argmax(s))
    assert 5 < ip < len(s) - 2, "the peak must be an interior point of the curve"
    assert s[ip] > 0.2e6  # a bonded cylinder, not a loose heap
    assert s[-1] < 0.7 * s[ip], "run stops only once stress fell below 70 % of peak"
    assert tiny_run.summary["stop_reason"] == "stop_fraction"
    # rising branch: stress at 10 %, 50 % and 100 % of the peak strain increases
    e = df["platen_strain"].to_numpy()
    probe = [np.interp(f * e[ip], e[: ip + 1], s[: ip + 1]) for f in (0.1, 0.5, 1.0)]
    assert probe[0] < probe[1] < probe[2]


def test_broken_bonds_never_decrease_and_grow_after_peak(tiny_run):
    b = _history(tiny_run)["broken_bonds"].to_numpy()
    assert np.all(np.diff(b) >= 0)
    summ = tiny_run.summary
    assert summ["n_broken_end"] > summ["n_broken_at_peak"] >= 0
    assert summ["n_broken_end"] == b[-1]


def test_platen_stress_equals_love_weber_stress(tiny_run):
    """Before the peak, mean platen force / area equals the volume-averaged stress from all contact and
    bond forces (virial plus platen contacts): a check of the force bookkeeping and of equilibrium."""
    df = _history(tiny_run)
    s = df["stress_Pa"].to_numpy()
    ip = int(np.argmax(s))
    sel = (np.arange(len(s)) < ip) & (s > 0.3 * s[ip]) & (s < 0.9 * s[ip])
    err = np.abs(df["love_stress_Pa"].to_numpy() - s) / np.maximum(s, 1e-30)
    assert sel.sum() >= 5
    assert np.median(err[sel]) < 0.01
    # at equilibrium (kinetic energy below 0.1 % of the platen work) every row agrees within 3 %;
    # rows caught during a burst of bond breaks carry inertia and may not
    calm = sel & (df["kinetic_J"].to_numpy() < 1e-3 * df["boundary_work_J"].to_numpy())
    assert calm.sum() >= 5
    assert err[calm].max() < 0.03


def test_loading_was_quasi_static(tiny_run):
    summ = tiny_run.summary
    assert summ["quasi_static_ok"]
    assert summ["kinetic_to_work_median_prepeak"] < 0.01
    assert summ["platen_force_imbalance_median_prepeak"] < 0.05


def test_specimen_follows_the_preparation_rules(tiny_run, tiny_case):
    """Recompute from specimen.data what the preparation report claims."""
    case = load_case(tiny_case)
    spec, rep = _specimen(tiny_run)
    volume = specimen_volume(case)
    # porosity as reported, and a packed (jammed) assembly: solid fraction above random loose packing
    assert 1.0 - solid_fraction(spec.r, volume) == pytest.approx(rep["porosity"], abs=1e-9)
    assert 0.55 <= solid_fraction(spec.r, volume) <= 1.0 - case.grading.porosity + 1e-9
    # bonds: exactly the neighbour pairs within the bonding gap
    pairs, _ = neighbour_pairs(spec.x, spec.r, case.bonds.gap)
    as_set = {tuple(p) for p in np.sort(pairs, axis=1)}
    assert as_set == {tuple(p) for p in np.sort(spec.bonds, axis=1)}
    # no floaters; under-coordinated particles counted right, grown by < 1 %, never more of them after
    # the growth than before. The rule does not hold for every particle: particles caged in the voids
    # of larger ones are farther from a fourth neighbour than a 1 % growth reaches; the report says how many.
    z = coordination(spec.bonds, spec.n)
    assert z.min() >= 1
    assert int(np.sum(z < case.packing.min_contacts)) == rep["n_under_coordinated"]
    assert 0.0 < rep["max_growth_applied"] < case.packing.max_coordination_growth
    assert rep["n_under_coordinated"] <= rep["n_under_coordinated_before_growth"]
    # locked-in isotropic stress below 1 % of the target strength before bonding
    assert rep["locked_in_stress_Pa"] <= 0.01 * case.material.compressive_strength
    # no overlap left when the bonds take their reference state
    _, gaps = neighbour_pairs(spec.x, spec.r, 0.0)
    assert len(gaps) == 0 or gaps.min() >= -1e-12
    assert grading_error(spec.r, case.grading.sieve_sizes, case.grading.passing) == pytest.approx(
        rep["grading_max_error"]
    )


def test_run_folder_holds_every_output(tiny_run):
    out = tiny_run.out
    for rel in (
        "case.toml",
        "run.json",
        "decks/pack.lmp",
        "decks/load_ucs.lmp",
        "decks/load_ucs_standalone.lmp",
        "specimen/specimen.data",
        "specimen/specimen.json",
        "log.pack.lammps",
        "log.load.lammps",
        "history.csv",
        "broken_bonds.dump",
        "dumps/atoms.initial.dump",
        "dumps/atoms.final.dump",
        "summary.json",
    ):
        assert (out / rel).exists(), rel
    summ = json.loads((out / "summary.json").read_text())
    for key in (
        "peak_stress_Pa",
        "strain_at_peak",
        "secant_modulus_Pa",
        "poisson_ratio",
        "n_particles",
        "n_bonds",
        "n_broken_at_peak",
        "n_broken_end",
        "porosity",
        "grading_max_error",
        "steps",
        "wall_time_s",
        "ranks",
        "packing_ranks",
        "quasi_static_ok",
    ):
        assert key in summ, key
    assert json.loads((out / "run.json").read_text())["status"] == "complete"
    deck = (out / "decks" / "load_ucs.lmp").read_text()
    assert "case hash" in deck and "units           si" in deck
    # broken-bond dump: one row per broken bond
    rows = [ln for ln in (out / "broken_bonds.dump").read_text().splitlines() if ln and not ln.startswith("ITEM")]
    n_items = sum(int(n) for n in _counts(out / "broken_bonds.dump"))
    assert n_items == summ["n_broken_end"]
    assert len(rows) >= n_items


def _counts(path: Path):
    lines = path.read_text().splitlines()
    for i, ln in enumerate(lines):
        if ln.startswith("ITEM: NUMBER OF ENTRIES"):
            yield lines[i + 1]


def test_report_writes_plot_and_markdown(tiny_run):
    from cdem.report import make_report

    summ = make_report(tiny_run.out)
    assert (tiny_run.out / "stress_strain.png").stat().st_size > 10_000
    md = (tiny_run.out / "report.md").read_text()
    assert "Against the dissertation" not in md or "Gap in peak stress" in md
    assert f"{summ['peak_stress_Pa'] / 1e6:.4g} MPa" in md


def test_completed_folder_is_not_rerun(tiny_run, tiny_case):
    from cdem.runner import Runner

    before = (tiny_run.out / "history.csv").stat().st_mtime_ns
    again = Runner(tiny_case, tiny_run.out, progress=False, echo=None).run()
    assert again.summary["peak_stress_Pa"] == pytest.approx(tiny_run.summary["peak_stress_Pa"], rel=1e-8)
    assert (tiny_run.out / "history.csv").stat().st_mtime_ns == before


def _with_specimen(tiny_run, folder: Path) -> None:
    folder.mkdir(parents=True)
    shutil.copytree(tiny_run.out / "specimen", folder / "specimen")


def test_one_rank_curve_is_deterministic(tiny_run, tiny_case, tmp_path, copy_case):
    from cdem.runner import Runner

    curves = []
    for name, every in (("a", 0), ("b", 500)):  # no checkpoint, and one every 500 steps: the same curve
        (tmp_path / name).mkdir()
        case = copy_case(
            tiny_case,
            tmp_path / name,
            {"max_strain = 0.02": "max_strain = 0.00012", "[output]\n": f"[output]\ncheckpoint_every = {every}\n"},
        )
        _with_specimen(tiny_run, tmp_path / f"{name}_run")
        Runner(case, tmp_path / f"{name}_run", progress=False, echo=None).run()
        curves.append((tmp_path / f"{name}_run" / "history.csv").read_text())
    assert curves[0] == curves[1]


def test_packing_is_deterministic(tiny_case, tmp_path, copy_case):
    """Same seed, same specimen: two packings of a smaller cylinder give identical data files."""
    from cdem.runner import Runner

    case = copy_case(
        tiny_case,
        tmp_path,
        {
            "diameter = 0.04": "diameter = 0.03",
            "height = 0.08": "height = 0.05",
            "max_strain = 0.02": "max_strain = 0.00002",
            "history_every = 100": "history_every = 20",
        },
    )
    texts = []
    for name in ("a", "b"):
        Runner(case, tmp_path / name, progress=False, echo=None).run()
        texts.append((tmp_path / name / "specimen" / "specimen.data").read_text())
    assert texts[0] == texts[1]


@pytest.fixture(scope="module")
def two_rank_run(tiny_case, tmp_path_factory, copy_case):
    """The tiny cylinder with `cdem run --ranks 2` in a fresh folder, checkpointing every 2,000 steps:
    (the case file, the folder, its summary)."""
    tmp = tmp_path_factory.mktemp("two_ranks")
    case = copy_case(tiny_case, tmp, {"[output]\n": "[output]\ncheckpoint_every = 2000\n"})
    out = tmp / "mpi"
    return case, out, run_on_two_ranks(case, out, timeout=900)


@pytest.mark.two_ranks
def test_two_ranks_give_the_same_specimen_and_material(tiny_run, two_rank_run):
    """The same case with `cdem run --ranks 2` in a fresh folder (with checkpoints on the way: a run after
    write_restart must set up again once atoms have migrated between ranks): the very specimen of the
    one-rank run (packed on the case's packing.ranks = 1), the same elastic branch, a close peak."""
    _, out, summ = two_rank_run
    assert summ["specimen_fingerprint"] == tiny_run.summary["specimen_fingerprint"]
    assert (out / "specimen" / "specimen.data").read_bytes() == (
        tiny_run.out / "specimen" / "specimen.data"
    ).read_bytes()
    # the elastic branch is the same material on any number of ranks: the secant modulus at one stress
    # level for both (each run's own 40 % of its peak would also compare two different peaks)
    one_rows, two_rows = _history(tiny_run), pd.read_csv(out / "history.csv")
    level = 0.4 * min(one_rows["stress_Pa"].max(), two_rows["stress_Pa"].max())

    def secant(h):
        rising = h.loc[: h["stress_Pa"].idxmax()]
        return level / np.interp(level, rising["stress_Pa"].cummax(), rising["gauge_strain"])

    assert secant(two_rows) == pytest.approx(secant(one_rows), rel=0.01)
    # the peak of a 650-particle cylinder hangs on a handful of bonds and amplifies the round-off of
    # another domain decomposition (measured 5.5 %; a 0.02 % perturbation at a restart gave 3 %);
    # the 3 % criterion is checked on ucs_small (4,300 particles) by the long test below
    assert summ["peak_stress_Pa"] == pytest.approx(tiny_run.summary["peak_stress_Pa"], rel=0.10)
    # each rank kept the last states of its bonds; merged, every crack has a failure mode
    from cdem.postproc.run_folder import RunFolder

    assert sorted(p.name for p in (out / "bond_states").glob("rank*.npz")) == ["rank0.npz", "rank1.npz"]
    cracks = RunFolder(out).cracks
    assert len(cracks) == summ["n_broken_end"] and (cracks["mode"] != "unknown").all()
    assert (cracks["state_step"] <= cracks["step"]).all()
    # the energies each rank samples add up: the same elastic energy as one rank, and a closed budget
    from cdem.postproc.energy import energy_budget

    one, two = _history(tiny_run), pd.read_csv(out / "history.csv")
    early = one.index[(one["broken_bonds"] == 0) & (one["bond_energy_J"] > 0.1 * one["bond_energy_J"].max())][:5]
    assert two.loc[early, "bond_energy_J"].to_numpy() == pytest.approx(
        one.loc[early, "bond_energy_J"].to_numpy(), rel=0.01
    )
    budget = energy_budget(two, cracks, summ["timestep_s"])
    at_peak = budget.loc[(budget["step"] - two.loc[two["stress_Pa"].idxmax(), "step"]).abs().idxmin(), "closure_error"]
    assert at_peak < 0.05
    # after the peak the bursts of breaks make the chunk-end samples of the dashpot and friction
    # powers noisy (this run: 5.4 % at the end; the 5 % acceptance is held on one rank, above)
    assert budget["closure_error"].iloc[-1] < 0.10


def _rank_processes(out: Path) -> list[int]:
    """The pids of processes whose command line names the run folder ``out`` (ranks, mpiexec, cdem)."""
    found = []
    for proc in Path("/proc").iterdir():
        try:
            args = (proc / "cmdline").read_bytes().split(b"\0")
        except OSError:
            continue
        if proc.name.isdigit() and str(out).encode() in args:
            found.append(int(proc.name))
    return found


def _interrupt_two_ranks(cmd: list[str], out: Path, after: int, send) -> str:
    """Start ``cmd`` (a `cdem run --ranks 2`) in a session of its own, wait for history past step ``after``,
    call ``send(proc)``; then check what an interrupted run must leave, and return its output."""
    import time

    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, start_new_session=True)
    _wait_for(lambda: _history_steps(out) >= after, proc, f"step {after:,}")
    send(proc)
    text, _ = proc.communicate(timeout=300)
    assert proc.returncode == 130, text
    t0 = time.time()
    while _rank_processes(out) and time.time() - t0 < 10:
        time.sleep(0.2)
    assert not _rank_processes(out), f"processes outlived the command: {_rank_processes(out)}"
    info = json.loads((out / "run.json").read_text())
    assert info["status"] == "interrupted", info
    stopped = _history_steps(out)
    assert info["checkpoint_step"] == stopped
    assert (out / "checkpoint" / f"step{stopped:010d}").is_dir()
    assert not list((out / "checkpoint").glob(".*")), "a half-written checkpoint was left"
    said = [line for line in text.splitlines() if "--resume" in line]
    assert (
        len(said) == 1 and f"interrupted at step {stopped} on 2 ranks" in said[0] and "--ranks 2 --resume" in said[0]
    ), text
    return text


@pytest.mark.two_ranks
def test_an_interrupted_two_rank_run_checkpoints_and_resumes_to_the_same_history(two_rank_run, tiny_run, tmp_path):
    """`cdem run --ranks 2` stopped twice, as a batch system does (SIGTERM to cdem alone) and as Ctrl-C does
    (SIGINT to its process group): each time every rank finishes its chunk, checkpoints and stops, run.json
    says interrupted, the --resume line comes once, and no process outlives the command. Resumed to the end,
    the history and the breaks are the uninterrupted 2-rank run's, byte for byte."""
    import os
    import signal

    case, reference, _ = two_rank_run
    out = tmp_path / "interrupted"
    _with_specimen(tiny_run, out)
    cmd = [sys.executable, "-m", "cdem.cli", "run", str(case), "--out", str(out), "--no-progress", "--ranks", "2"]
    _interrupt_two_ranks(cmd, out, 2100, lambda proc: proc.send_signal(signal.SIGTERM))
    first = _history_steps(out)
    assert (reference / "history.csv").read_text().startswith((out / "history.csv").read_text())
    _interrupt_two_ranks(cmd + ["--resume"], out, first + 2100, lambda proc: os.killpg(proc.pid, signal.SIGINT))
    res = subprocess.run(cmd + ["--resume"], capture_output=True, text=True, timeout=900)
    assert res.returncode == 0, res.stdout + res.stderr
    for name in ("history.csv", "broken_bonds.dump"):
        assert (out / name).read_bytes() == (reference / name).read_bytes(), name


@pytest.mark.two_ranks
def test_a_specimen_packed_on_two_ranks_is_the_same_from_one_run_to_the_next(tiny_case, tmp_path):
    """packing.ranks = 2: packed under the wheel's mpiexec on 2 ranks whatever the loading's --ranks, the
    same specimen both times (about 13 s each, by the converged relaxation rules: 26 s by the default ones)."""
    case = tmp_path / "ucs_tiny_packed_on_two.toml"
    case.write_text(
        f'[meta]\nbase = "{tiny_case}"\nname = "ucs_tiny_packed_on_two"\n[packing]\nranks = 2\n'
        'relax_until = "stress_plateau"\nshrink_rule = "secant"\n'
    )
    texts = []
    for name in ("a", "b"):
        res = subprocess.run(
            [
                sys.executable,
                "-m",
                "cdem.cli",
                "run",
                str(case),
                "--out",
                str(tmp_path / name),
                "--specimen-only",
                "--no-progress",
            ],
            capture_output=True,
            text=True,
            timeout=600,
        )
        assert res.returncode == 0, res.stdout + res.stderr
        assert res.stdout.count("specimen of") == 1  # said once, by the packing's rank 0
        texts.append((tmp_path / name / "specimen" / "specimen.data").read_text())
    assert texts[0] == texts[1]


@pytest.mark.two_ranks
def test_an_mpiexec_of_ones_own_on_a_fresh_folder_is_told_to_pack_first(tiny_case, tmp_path):
    """Under `mpiexec -n 2` the tiny cylinder (packing.ranks = 1) is not packed on 2 ranks: a one-line
    refusal that says how, before anything is written."""
    out = tmp_path / "fresh"
    mpiexec = Path(sys.executable).parent / "mpiexec"
    res = subprocess.run(
        [
            str(mpiexec),
            "-n",
            "2",
            sys.executable,
            "-m",
            "cdem.cli",
            "run",
            str(tiny_case),
            "--out",
            str(out),
            "--no-progress",
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert res.returncode != 0
    assert "packing.ranks = 1" in res.stderr and "--specimen-only" in res.stderr and "--ranks 2" in res.stderr
    assert "Traceback" not in res.stderr and not (out / "run.json").exists()


@pytest.mark.long
def test_ucs_small_on_two_ranks_peaks_within_3_percent(tmp_path):
    """ucs_small on 1 and on 2 ranks, one specimen: peaks within 3 % (about 8 minutes on 2 cores)."""
    from cdem.runner import Runner

    root = Path(__file__).resolve().parent.parent
    case = root / "cases" / "ucs_small.toml"
    one = Runner(case, tmp_path / "one", progress=False, echo=None).run().summary
    two_dir = tmp_path / "two"
    two_dir.mkdir()
    shutil.copytree(tmp_path / "one" / "specimen", two_dir / "specimen")
    two = run_on_two_ranks(case, two_dir, timeout=3600)
    assert two["peak_stress_Pa"] == pytest.approx(one["peak_stress_Pa"], rel=0.03)


def test_engine_error_names_the_deck_line():
    from cdem.errors import EngineError
    from cdem.running.engine import Lammps

    with Lammps() as lmp:
        with pytest.raises(EngineError) as info:
            lmp.run_deck("units si\natom_style bpm/sphere\nfix 1 all nosuchfix\n", "broken.lmp")
    assert "broken.lmp:3" in str(info.value)
    assert "fix 1 all nosuchfix" in str(info.value)


TIMING_KEYS = ("wall_time_s", "packing_wall_time_s", "loading_wall_time_s")


def _same_run(folder: Path, reference) -> None:
    """``folder`` holds the same run as ``reference`` (a RunResult): history and break records byte for
    byte, the run's summary equal but for wall times (the reference's summary as the run returned it; where a
    report was written into ``folder`` its summary.json also holds the analyses' keys, beside the same numbers)."""
    for name in ("history.csv", "broken_bonds.dump"):
        assert (folder / name).read_bytes() == (reference.out / name).read_bytes(), name
    a = json.loads((folder / "summary.json").read_text())
    write_json(folder / "reference_summary.tmp", reference.summary)  # as the run wrote it
    b = json.loads((folder / "reference_summary.tmp").read_text())
    (folder / "reference_summary.tmp").unlink()
    assert {k: v for k, v in a.items() if k in b and k not in TIMING_KEYS} == {
        k: v for k, v in b.items() if k not in TIMING_KEYS
    }


def _wait_for(predicate, proc, what: str, limit: float = 300.0) -> None:
    import time

    t0 = time.time()
    while not predicate():
        assert proc.poll() is None, f"the run ended before {what}: {proc.stdout.read() if proc.stdout else ''}"
        assert time.time() - t0 < limit, f"no {what} within {limit} s"
        time.sleep(0.1)


def _history_steps(out: Path) -> int:
    path = out / "history.csv"
    if not path.exists():
        return 0
    lines = path.read_text().splitlines()
    return int(lines[-1].split(",")[0]) if len(lines) > 1 else 0


def test_interrupted_runs_resume_bit_for_bit(tiny_run, tiny_case, tmp_path, copy_case):
    """SIGTERM, then SIGKILL in the middle of a chunk, then a corrupt newest checkpoint: each resume
    continues from a checkpoint, and the finished run is the uninterrupted one, bit for bit. The run
    checkpoints every 2,000 steps, the reference every 20,000 (the default): through the breaks and the
    sliding contacts of the whole run, the checkpoints change nothing either."""
    import signal

    case = copy_case(tiny_case, tmp_path, {"[output]\n": "[output]\ncheckpoint_every = 2000\n"})
    out = tmp_path / "resumed"
    _with_specimen(tiny_run, out)
    cmd = [sys.executable, "-m", "cdem.cli", "run", str(case), "--out", str(out), "--no-progress"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    # early: the uninterrupted run stops at its stop fraction after about 9,000 steps
    _wait_for(lambda: _history_steps(out) >= 2100, proc, "step 2,100")
    # a second run into the folder in use is refused
    res = subprocess.run(cmd + ["--resume"], capture_output=True, text=True, timeout=120)
    assert res.returncode == 1 and "another cdem run is using this folder" in res.stderr
    proc.send_signal(signal.SIGTERM)
    text, _ = proc.communicate(timeout=300)
    assert proc.returncode == 130, text
    assert "--resume" in text
    info = json.loads((out / "run.json").read_text())
    assert info["status"] == "interrupted"
    stopped = _history_steps(out)
    assert (out / "checkpoint" / f"step{stopped:010d}").is_dir()  # a checkpoint at the chunk it stopped after
    # the history so far is the uninterrupted run's
    assert tiny_run.out.joinpath("history.csv").read_text().startswith((out / "history.csv").read_text())
    # resumed, then killed in the middle of a chunk after the next checkpoint
    proc = subprocess.Popen(cmd + ["--resume"], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    after = (stopped // 2000 + 1) * 2000 + 250  # mid-chunk, past the next checkpoint
    _wait_for(lambda: _history_steps(out) >= after, proc, f"step {after:,}")
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert json.loads((out / "run.json").read_text())["status"] == "running"
    res = subprocess.run(
        [sys.executable, "-m", "cdem.cli", "report", str(out)], capture_output=True, text=True, timeout=600
    )
    assert res.returncode == 0, res.stderr
    assert "incomplete (status interrupted)" in res.stdout
    assert (out / "report.md").read_text().startswith("> **Incomplete run**")
    # without --resume the folder is protected
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert res.returncode == 1 and "--resume" in res.stderr
    # the newest checkpoint truncated: the resume falls back to the one before
    newest = sorted((out / "checkpoint").glob("step*"))[-1]
    restart = newest / "load.restart"
    restart.write_bytes(restart.read_bytes()[: restart.stat().st_size // 2])
    res = subprocess.run(cmd + ["--resume"], capture_output=True, text=True, timeout=900)
    assert res.returncode == 0, res.stdout + res.stderr
    assert f"checkpoint {newest.name} is not usable" in res.stdout + res.stderr
    _same_run(out, tiny_run)


def test_rate_study_reuses_the_specimen_and_tabulates_peaks(tiny_run, tiny_case, tmp_path):
    """Two rates on one specimen: both peaks reported, relative to the base rate."""
    from cdem.rate_study import rate_study

    out = tmp_path / "rates"
    # seed the first folder with the session's specimen, as a second study of the same case would find it
    (out / "v0.01").mkdir(parents=True)
    shutil.copytree(tiny_run.out / "specimen", out / "v0.01" / "specimen")
    table = rate_study(str(tiny_case), str(out), [1.0, 2.0], progress=False)
    runs = table["runs"]
    assert [r["velocity_m_per_s"] for r in runs] == pytest.approx([0.01, 0.02])
    assert runs[0]["peak_relative_to_base"] == pytest.approx(1.0)
    assert runs[0]["peak_stress_Pa"] == pytest.approx(tiny_run.summary["peak_stress_Pa"], rel=1e-9)
    a = (out / "v0.01" / "specimen" / "specimen.data").read_text()
    b = (out / "v0.02" / "specimen" / "specimen.data").read_text()
    assert a == b
    assert (out / "rate_study.json").exists()
    assert table["peak_spread_relative"] == pytest.approx(
        abs(runs[1]["peak_stress_Pa"] - runs[0]["peak_stress_Pa"]) / runs[0]["peak_stress_Pa"]
    )


@pytest.mark.parametrize("rule", ["stability", "legacy"])
def test_small_sphere_bonded_to_a_large_one_is_stable(rule):
    """Worst lever arm of the thesis grading (1.15 mm bonded to 11.3 mm, bpm/rotational's midpoint lever)
    at each rule's planned time step: a spun small sphere must not gain energy nor break its bond."""
    import math

    from cdem.generator.micro import bond_coeffs
    from cdem.generator.render import num
    from cdem.generator.timestep import (
        DEFAULT_SAFETY,
        MIDPOINT,
        BondStiffness,
        legacy_timestep,
        levers,
        stability_timestep,
    )
    from cdem.running.engine import Lammps

    ra, rb, rho = 0.00115, 0.0113, 2500.0
    b = bond_coeffs(ra, rb, 30e9, 2.4, 1.0, 5.4e6, 10.5e6, 0.5, rho)
    L = ra + rb
    radii = np.array([ra, rb])
    masses = 4.0 / 3.0 * math.pi * radii**3 * rho
    la, lb = levers(MIDPOINT, radii[:1], radii[1:], np.array([L]))
    springs = BondStiffness(
        np.array([[0, 1]]), np.array([b.kr / L]), np.array([b.ks / L]), np.array([b.kb]), np.array([b.kt]), la, lb
    )
    if rule == "legacy":
        dt = DEFAULT_SAFETY[rule] * legacy_timestep(radii, masses, springs)
    else:
        dt = DEFAULT_SAFETY[rule] * stability_timestep(radii, masses, springs, damping_ratio=0.5)
    deck = f"""units si
atom_style bpm/sphere
atom_modify map array
boundary f f f
newton on off
comm_modify vel yes
special_bonds lj 0 1 1 coul 1 1 1
region box block -0.03 0.03 -0.03 0.03 -0.03 0.03 units box
create_box 1 box bond/types 1 extra/bond/per/atom 2 extra/special/per/atom 4
create_atoms 1 single 0 0 0 units box
create_atoms 1 single 0 0 {num(L)} units box
set atom 1 diameter {num(2 * ra)}
set atom 2 diameter {num(2 * rb)}
set group all density {num(rho)}
pair_style granular
pair_coeff * * hooke 1e6 0 tangential linear_nohistory 0 0
bond_style bpm/rotational normalize yes
bond_coeff 1 {" ".join(num(v) for v in b.args())}
create_bonds single/bond 1 1 2
fix integrate all nve/bpm/sphere
compute nb all nbond/atom
compute nbs all reduce sum c_nb
compute rot all erotate/sphere
compute tr all ke
variable energy equal c_rot+c_tr
variable bonds equal c_nbs/2
timestep {num(dt)}
thermo_style custom step v_energy v_bonds
run 0
"""
    with Lammps() as lmp:
        lmp.run_deck(deck, "pair.lmp")
        omega = 0.02 * math.sqrt(b.ks / L / (4.0 / 3.0 * math.pi * ra**3 * rho)) * 1.0
        lmp.command(f"set atom 1 omega {num(omega)} {num(omega)} 0")
        lmp.command("run 0")
        e0 = lmp.scalar("energy")
        lmp.command("run 20000")
        assert lmp.scalar("bonds") == 1.0
        assert lmp.scalar("energy") <= 1.5 * e0  # elastic exchange only; growth means instability


def test_a_report_written_during_the_run_is_rewritten_when_it_ends(tiny_run, tiny_case, tmp_path, copy_case):
    """`cdem report` while the run goes on says so (and stays true); the run, once complete, rewrites it."""
    import time

    case = copy_case(tiny_case, tmp_path, {"platen_velocity = 0.01": "platen_velocity = 0.005"})
    out = tmp_path / "live"
    _with_specimen(tiny_run, out)
    run = subprocess.Popen(
        [sys.executable, "-m", "cdem.cli", "run", str(case), "--out", str(out), "--no-progress"],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    try:
        t0 = time.time()
        while not ((out / "history.csv").exists() and len((out / "history.csv").read_text().splitlines()) > 20):
            assert run.poll() is None and time.time() - t0 < 300, "the run ended before 20 history rows"
            time.sleep(0.2)
        mid = subprocess.run(
            [sys.executable, "-m", "cdem.cli", "report", str(out)], capture_output=True, text=True, timeout=300
        )
        assert mid.returncode == 0, mid.stdout + mid.stderr
        written_while_running = json.loads((out / "summary.json").read_text())["run_status"] == "running"
        text = (out / "report.md").read_text()
        stdout, _ = run.communicate(timeout=600)
    finally:
        run.kill()
    assert run.returncode == 0, stdout
    assert written_while_running, "the run ended before the report was written: nothing was tested"
    assert "was still running when this report was written" in text
    assert "rewritten for the finished run" in stdout
    final = (out / "report.md").read_text()
    assert "Incomplete run" not in final and json.loads((out / "summary.json").read_text())["run_status"] == "complete"
