"""Run a case end to end: specimen (packing) -> bonded deck -> chunked loading -> history and summary.

The engine is driven through ``cdem.run.engine.Lammps``; under ``mpiexec`` every rank makes the same
calls and only rank 0 writes files (the engine reads data and restart files on rank 0 only).

Run folder layout::

    case.toml                 copy of the case file
    run.json                  status, case hash, versions, ranks, timings
    decks/pack.lmp            rendered packing deck
    decks/load_<test>.lmp     rendered loading deck (the runner adds the run commands)
    specimen/initial.data     placement before densification
    specimen/specimen.data    the bonded specimen handed to the loading stage
    specimen/specimen.json    preparation report (grading, porosity, contacts, locked-in stress)
    log.pack.lammps, log.load.lammps
    history.csv               one row per chunk
    broken_bonds.dump         every broken concrete or steel-concrete bond (dump local)
    broken_steel_bonds.dump   every broken steel bond (reinforced and bar cases)
    dumps/atoms.*.dump        particle states
    checkpoint/               restart file + runner state for --resume
    summary.json
"""

from __future__ import annotations

import json
import os
import shutil
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cdem import __version__
from cdem.errors import RunFolderError, RunInterrupted
from cdem.generator.case import Case, case_hash, specimen_hash
from cdem.generator.case_file import resolved_case_data
from cdem.generator.loading import FRAME_COLUMNS
from cdem.io import working_dir, write_json, write_text
from cdem.labtests import lab_test, load_case


@dataclass
class RunResult:
    out: Path
    summary: dict


def case_warnings(case_file: str | Path, case: Case) -> list[str]:
    """Everything `cdem validate` and `cdem run` warn about before an engine starts: a calibration record
    that does not vouch for the case, a settling hold too short for the beam, a jack stopping before the bars yield."""
    from cdem.calibration_record import case_warnings as record_warnings  # noqa: PLC0415

    return record_warnings(case_file) + lab_test(case).warnings(case)


class Runner:
    """One run of one case into one folder."""

    def __init__(self, case_file: str | Path, out: str | Path, progress: bool = True, echo=print, liggghts_ranks: int = 1):
        self.case_file = Path(case_file)
        self.case: Case = load_case(case_file)
        self.hash = case_hash(self.case)
        self.out = Path(out).resolve()
        self.progress = progress
        self.echo = echo
        self.rank = 0
        self.nprocs = 1
        self.liggghts_ranks = liggghts_ranks  # the LIGGGHTS child's ranks (system OpenMPI), see `cdem run --ranks`
        self.servo = None  # the stress-rate servo of a run under loading.control = "stress_rate"
        self.lock = None  # the folder's lock while the run holds it (rank 0)

    # ---- helpers ----------------------------------------------------------------------------
    def _write(self, rel: str, text: str) -> None:
        if self.rank == 0:
            write_text(self.out / rel, text)

    def _json(self, rel: str, data) -> None:
        if self.rank == 0:
            write_json(self.out / rel, data)

    def _say(self, msg: str) -> None:
        if self.rank == 0 and self.echo:
            self.echo(msg)

    def _check_folder(self) -> dict | None:
        from cdem.folder import read_marker  # noqa: PLC0415

        info = read_marker(self.out)
        if info is None:
            return None
        if info.get("case_hash") != self.hash and not self._holds_my_specimen_only(info):
            raise RunFolderError(
                f"{self.out} holds a run of another case (hash {info.get('case_hash')}, this case {self.hash}); "
                "choose another --out or pass --force to overwrite it"
            )
        return info

    def _holds_my_specimen_only(self, info: dict) -> bool:
        """True for a folder that `cdem run --specimen-only` left with this case's specimen (same specimen
        hash) and nothing run on it: any case with that specimen may load it."""
        if info.get("status") != "specimen":
            return False
        try:
            report = json.loads((self.out / "specimen" / "specimen.json").read_text(encoding="utf-8"))
        except (OSError, ValueError):
            return False
        return report.get("specimen_hash") == specimen_hash(self.case)

    # ---- stages -----------------------------------------------------------------------------
    def run(self, resume: bool = False, force: bool = False, specimen_only: bool = False) -> RunResult:
        """Pack (or reuse) the specimen and run the test; ``specimen_only`` stops after the specimen
        (the folder then holds specimen/ for later runs of cases with the same specimen hash)."""
        from cdem.run.engine import Lammps, preload_mpi  # noqa: PLC0415

        preload_mpi()
        t_start = time.time()
        probe = Lammps(log_file=None)
        self.rank, self.nprocs = probe.rank, probe.nprocs
        probe.close()
        self._claim_folder(force)
        try:
            return self._run_claimed(resume, specimen_only, t_start)
        finally:
            self.lock.release()

    def _claim_folder(self, force: bool) -> None:
        """Check the folder (cdem writes only into a new, empty or its own run folder; ``--force`` clears only
        its own entries), then take its lock; every rank agrees on the outcome before anything is written."""
        from cdem import folder as run_folder  # noqa: PLC0415
        from cdem.run.engine import mpi_any  # noqa: PLC0415

        problem = None
        try:
            (run_folder.check_removable if force else run_folder.check_writable)(self.out, self.case_file)
        except RunFolderError as exc:
            problem = exc
        if mpi_any(problem is not None):
            raise problem or RunFolderError(f"{self.out}: refused on another rank")
        self.lock = run_folder.FolderLock(self.out)
        locked = self.lock.acquire() if self.rank == 0 else True
        if mpi_any(not locked):
            raise RunFolderError(f"{self.out}: another cdem run is using this folder (it holds {self.out / run_folder.LOCK_NAME}); "
                                 "wait for it to end or choose another --out")
        if force and self.rank == 0:
            run_folder.clear(self.out)
        self._all_ranks_done()

    def _run_claimed(self, resume: bool, specimen_only: bool, t_start: float) -> RunResult:
        info = self._check_folder()
        if info and info.get("status") == "complete":
            self._say(f"{self.out}: already complete for this case (hash {self.hash}); use --force to rerun")
            return RunResult(self.out, json.loads((self.out / "summary.json").read_text()))
        self._warn_about_case()
        has_checkpoint = bool(self._checkpoints())
        if info and not resume and has_checkpoint:
            how = ("its process is gone (run.json still says 'running')" if info.get("status") == "running"
                   else f"status '{info.get('status')}'")
            raise RunFolderError(
                f"{self.out} holds an interrupted run of this case with a checkpoint ({how}); "
                "pass --resume to continue it or --force to discard it"
            )
        if resume and not has_checkpoint:
            self._say(f"{self.out}: no checkpoint to resume from; the loading starts at step 0")
        if self.rank == 0:
            for sub in ("decks", "specimen", "dumps", "checkpoint"):
                (self.out / sub).mkdir(parents=True, exist_ok=True)
            write_case_copy(self.case_file, self.out / "case.toml")
        meta = {
            "toolkit": "concrete-dem", "version": __version__, "case_file": str(self.case_file),
            "case_name": self.case.meta.name, "case_hash": self.hash, "seed": self.case.meta.seed,
            "ranks": self.nprocs, "status": "running", "started": time.strftime("%Y-%m-%dT%H:%M:%S"),
        }
        self._json("run.json", meta)
        self.meta = meta  # the loading adds the history's load and travel columns (cdem.postproc.run_folder)

        try:
            spec, spec_report, t_pack = self._specimen()
            if specimen_only:
                meta.update(status="specimen", finished=time.strftime("%Y-%m-%dT%H:%M:%S"))
                self._json("run.json", meta)
                self._all_ranks_done()
                return RunResult(self.out, {"specimen": spec_report})
            self._install_signal_handlers()
            try:
                history, t_load = self._load(spec, resume)
            finally:
                self._restore_signal_handlers()
        except (RunInterrupted, KeyboardInterrupt) as exc:
            meta.update(status="interrupted", error=str(exc) or "interrupted (no checkpoint written by a second signal)",
                        finished=time.strftime("%Y-%m-%dT%H:%M:%S"), wall_time_s=time.time() - t_start)
            self._json("run.json", meta)
            raise
        except BaseException as exc:
            meta.update(status="failed", error=str(exc).splitlines()[0] if str(exc) else type(exc).__name__,
                        finished=time.strftime("%Y-%m-%dT%H:%M:%S"), wall_time_s=time.time() - t_start)
            self._json("run.json", meta)
            raise

        from cdem.postproc.broken import read_broken_bonds  # noqa: PLC0415
        from cdem.report import build_summary  # noqa: PLC0415
        from cdem.run.servo import control_summary  # noqa: PLC0415

        history["broken"] = read_broken_bonds(self.out / "broken_bonds.dump")
        provenance = {
            "stress_rate_control": control_summary(history["servo"], history["rows"]) if "servo" in history else None,
            "specimen_hash": specimen_hash(self.case),
            "specimen_fingerprint": spec.fingerprint(),  # of the specimen as read back, which the loading used
            "toolkit_version": __version__,
            "packing_wall_time_s": spec_report.get("wall_time_s", t_pack),  # also when the specimen is reused
            "loading_wall_time_s": t_load,  # includes the time before a checkpoint when resumed
        }
        summary = build_summary(self.case, history, spec_report, ranks=self.nprocs, wall_time_s=time.time() - t_start,
                                n_bonds=len(spec.bonds), folder=self.out, provenance=provenance)
        ratio, limit = summary.get("kinetic_to_work_median_prepeak"), summary.get("kinetic_to_work_limit")
        if ratio is not None and limit is not None:
            self._say(f"quasi-static check (median kinetic energy / boundary work on the rising branch above 20 % of the "
                      f"peak): {ratio:.2%}, limit {limit:.1%}: {'passed' if summary.get('quasi_static_ok') else 'FAILED'}")
        self._json("summary.json", summary)
        meta.update(status="complete", finished=time.strftime("%Y-%m-%dT%H:%M:%S"), wall_time_s=time.time() - t_start)
        self._json("run.json", meta)
        self._all_ranks_done()
        return RunResult(self.out, summary)

    def _warn_about_case(self) -> None:
        """Say so when the case names a calibration record that does not vouch for it (cdem.calibration_record),
        and what its lab test warns of (a beam under gravity that settles too briefly, a reinforced beam's jack
        that stops before its bars can yield: cdem.labtests.bending)."""
        if self.rank == 0:
            for warning in case_warnings(self.case_file, self.case):
                self._say(f"warning: {warning}")

    def _all_ranks_done(self) -> None:
        """Every rank waits here for rank 0's files: under mpiexec a rank that left first could let the
        launcher end the job before summary.json was written (seen as exit code 0 without a summary)."""
        if self.nprocs > 1:
            from cdem.run.engine import mpi_barrier  # noqa: PLC0415

            mpi_barrier()

    def _specimen(self):
        """Pack the specimen, or reuse the one already in the folder for this case. Either way the loading
        starts from the specimen as read back from specimen/specimen.data, so that a fresh run, a run on a
        reused specimen and a resumed run render the same decks to the last digit."""
        reused = self._read_specimen()
        if reused is not None:
            self._say("specimen: reusing specimen/specimen.data")
            return reused
        if not self.case.has_concrete:
            _, _, t_pack = self._bar_specimen()
        elif self.case.packing.engine == "liggghts":
            _, _, t_pack = self._liggghts_specimen()
        else:
            _, _, t_pack = self._lammps_specimen()
        self._all_ranks_done()  # rank 0 has written the data file
        spec, report, _ = self._read_specimen()
        return spec, report, t_pack

    def _read_specimen(self):
        """(specimen, report, 0.0) from the folder's specimen/ when it holds this case's specimen, else None."""
        from cdem.generator.specimen import read_folder_specimen  # noqa: PLC0415

        report_path = self.out / "specimen" / "specimen.json"
        if not report_path.exists():
            return None
        report = json.loads(report_path.read_text())
        if report.get("specimen_hash") != specimen_hash(self.case):
            return None
        spec = read_folder_specimen(self.out / "specimen", self.case, report)
        return spec, report, 0.0

    def _lammps_specimen(self):
        """Pack with LAMMPS: placement, radius growth in the mould, relaxation, bonding."""
        from cdem.generator.packing import plan_packing  # noqa: PLC0415
        from cdem.run.engine import Lammps  # noqa: PLC0415
        from cdem.run.packing import pack  # noqa: PLC0415

        t0 = time.time()
        plan = plan_packing(self.case, str(self.case_file), self.hash, "specimen/initial.data")
        if self.rank == 0:
            plan.specimen.write_data(self.out / "specimen" / "initial.data", f"{self.case.meta.name} placement", 0.02)
        self._write("decks/pack.lmp", plan.deck)
        self._say(f"specimen: {plan.specimen.n} particles placed; densifying (packing deck decks/pack.lmp)")
        with working_dir(self.out), Lammps(log_file="log.pack.lammps") as lmp:
            spec, report = pack(self.case, plan, lmp, log=self._say)
        self._save_specimen(spec, report, t0, f"locked-in stress {report['locked_in_stress_Pa'] / 1e6:.3f} MPa")
        return spec, report, time.time() - t0

    def _save_specimen(self, spec, report: dict, t0: float, detail: str) -> None:
        """Complete the preparation report, write specimen.data and specimen.json, say what was built."""
        report["case_hash"] = self.hash
        report["specimen_hash"] = specimen_hash(self.case)
        report["toolkit_version"] = __version__
        report["wall_time_s"] = time.time() - t0
        report["radius_classes"] = {"edges": spec.classes.edges.tolist(), "representative": spec.classes.representative.tolist()}
        report["type_map"] = {"n_concrete": spec.type_map.n_concrete, "steel_radii": list(spec.type_map.steel_radii)}
        report["n_bond_types"] = spec.n_bond_types
        if self.rank == 0:
            spec.write_data(self.out / "specimen" / "specimen.data", f"{self.case.meta.name} bonded specimen", 0.02)
        self._json("specimen/specimen.json", report)
        self._say(
            f"specimen: {report['n_particles']} particles, {report['n_bonds']} bonds, porosity {report['porosity']:.3f} "
            f"(target {report['porosity_target']}), grading error {report['grading_max_error']:.4f}, {detail}")

    def _liggghts_specimen(self):
        """Pack with LIGGGHTS in a child process (rank 0 only; other ranks wait for its files), then
        bond the packed assembly here (the same rules as the LAMMPS packing's last steps)."""
        from cdem.errors import SpecimenError  # noqa: PLC0415
        from cdem.generator.deck_guard import deck_commands  # noqa: PLC0415
        from cdem.generator.grading import grading_error  # noqa: PLC0415
        from cdem.generator.handover import (  # noqa: PLC0415
            concrete_volume,
            packed_specimen,
            read_assembly,
        )
        from cdem.generator.liggghts_packing import (  # noqa: PLC0415
            plan_liggghts_packing,
            template_radii,
        )
        from cdem.generator.packing import bond_packed  # noqa: PLC0415
        from cdem.run.liggghts import run_stage  # noqa: PLC0415

        t0 = time.time()
        case = self.case
        plan = plan_liggghts_packing(case, str(self.case_file), self.hash)
        deck_commands(plan.deck, "LIGGGHTS", "decks/pack.lig")  # refused here, before the child starts
        stage = self.out / "liggghts"
        result_file = stage / "liggghts.json"
        if self.rank == 0:
            for name, text in plan.meshes.items():
                write_text(stage / "meshes" / name, text)
            write_text(stage / "pack.lig", plan.deck)
            self._write("decks/pack.lig", plan.deck)
            self._say(f"specimen: LIGGGHTS packs {plan.n_particles} particles in {len(plan.templates)} templates "
                      f"(deck liggghts/pack.lig, meshes liggghts/meshes/)")
            (stage / "failed").unlink(missing_ok=True)
            try:
                result = run_stage(plan.worker_plan("pack.lig", "assembly.npz") | {"token": specimen_hash(case)}, stage,
                                   ranks=self.liggghts_ranks,
                                   on_status=self._liggghts_status())
            except BaseException as exc:
                write_text(stage / "failed", f"{exc}\n")  # lets the other ranks stop waiting
                raise
        else:  # the other ranks sleep (they must not spin in MPI while LIGGGHTS has the cores)
            result = {}
            while result.get("token") != specimen_hash(case):  # a file left by another case is not this one's
                if (stage / "failed").exists():
                    raise SpecimenError(f"the LIGGGHTS stage failed on rank 0: {(stage / 'failed').read_text().strip()}")
                time.sleep(0.5)
                result = json.loads(result_file.read_text()) if result_file.exists() else {}
        if not result["converged"]:
            raise SpecimenError(
                f"LIGGGHTS servo compaction did not settle within packing.liggghts.max_steps = "
                f"{case.packing.liggghts.max_steps} steps: the platen force is {result['final_ratio']:.3f} x the target "
                f"(tolerance {case.packing.liggghts.servo_tolerance}); raise max_steps or servo_tolerance"
                + ("; a force that stays above the target means the grown assembly was already jammed: lower "
                   "packing.liggghts.growth_fraction" if case.packing.liggghts.compaction == "grow" else ""))
        assembly = read_assembly(stage / "assembly.npz")
        packed = packed_specimen(case, assembly)
        if self.rank == 0:
            packed.write_data(self.out / "specimen" / "packed.data", f"{case.meta.name} LIGGGHTS-packed assembly", 0.02,
                              exact=True)
        spec, report = bond_packed(case, packed.x, packed.r, packed.types, packed.classes, packed.type_map, None,
                                   concrete_volume(case, assembly))
        g = case.grading
        stress = result["final_force_N"] / plan.area
        limit = case.packing.locked_in_stress_fraction * case.material.compressive_strength
        report.update({
            "engine": "liggghts",
            "grading_max_error_sampled": grading_error(template_radii(plan.templates), g.sieve_sizes, g.passing),
            "packed_height_m": assembly.height(),
            "locked_in_stress_Pa": float(stress),
            "locked_in_stress_limit_Pa": float(limit),
            "locked_in_stress_ok": bool(stress <= limit),
            "packing_steps": int(result["hold_steps"]),
            "packing_timestep_s": plan.timestep,
            "liggghts": {k: v for k, v in result.items() if k != "history"} | {
                "servo_stress_Pa": plan.servo_stress, "n_templates": len(plan.templates),
                "templates": [{"radius_m": t.radius, "count": t.count} for t in plan.templates]},
        })
        self._save_specimen(spec, report, t0, f"servo stress {stress / 1e6:.3f} MPa after {result['hold_steps']} steps "
                                              f"({result['wall_time_s']:.0f} s in LIGGGHTS)")
        return spec, report, time.time() - t0

    def _liggghts_status(self):
        """A progress bar over the compaction's steps (or nothing)."""
        if not self.progress:
            return None
        from tqdm import tqdm  # noqa: PLC0415

        bar = tqdm(total=self.case.packing.liggghts.max_steps, unit="step", desc="LIGGGHTS compaction", leave=False)

        def update(status: dict) -> None:
            bar.n = status.get("step", 0)
            bar.set_postfix(force_ratio=f"{status.get('ratio', 0.0):.3f}")
            bar.refresh()

        return update

    def _bar_specimen(self):
        """A steel bar needs no packing: its spheres and bonds come from the layout."""
        from cdem.generator.specimen import bar_specimen  # noqa: PLC0415

        spec = bar_specimen(self.case)
        report = {"n_particles": 0, "n_steel": spec.n_steel, "n_bonds": int(len(spec.bonds)),
                  "case_hash": self.hash, "specimen_hash": specimen_hash(self.case), "wall_time_s": 0.0,
                  "radius_classes": None, "n_bond_types": spec.n_bond_types,
                  "type_map": {"n_concrete": 0, "steel_radii": list(spec.type_map.steel_radii)}}
        if self.rank == 0:
            spec.write_data(self.out / "specimen" / "specimen.data", f"{self.case.meta.name} steel bar", 0.02)
        self._json("specimen/specimen.json", report)
        self._say(f"specimen: steel bar of {spec.n_steel} spheres and {len(spec.bonds)} bonds")
        return spec, report, 0.0

    def _load(self, spec, resume: bool):
        from cdem.labtests import plan_loading  # noqa: PLC0415
        from cdem.run.engine import Lammps  # noqa: PLC0415

        case = self.case
        chunk = None  # steps per history row: the plan's, or on resume the run's own
        restart = None
        rows: list[dict] = []
        earlier = 0.0  # loading wall time (s) spent before the checkpoint
        servo = None
        if case.loading.control == "stress_rate":
            from cdem.run.servo import StressRateServo  # noqa: PLC0415

            servo = StressRateServo(case.loading.stress_rate, case.loading.platen_velocity, 1.0, case.material.young_modulus)
        found = self._checkpoints(echo=self._say) if resume else []
        self.resumed_from = found[0] if found else None
        if self.resumed_from is not None:
            ck = self.resumed_from
            state = ck.state
            restart = ck.restart
            rows = state["history"]
            chunk = int(state.get("chunk_steps", case.output.history_every))  # checkpoints before history_interval
            earlier = float(state.get("loading_wall_time_s", 0.0))
            if servo is not None:
                servo = StressRateServo.from_state(state["servo"])
            if self.rank == 0:
                from cdem.run import checkpoint  # noqa: PLC0415

                recorded = case.has_concrete and case.bonds.model == "bpm"  # the bond-state recorder's tables
                checkpoint.restore(self.out, ck, self.out / "bond_states" if recorded else None)
            self._all_ranks_done()
            self._say(f"resuming from the checkpoint at step {rows[-1]['step']} ({ck.path.name})")
        plan = plan_loading(case, spec, str(self.case_file), self.hash, "specimen/specimen.data", chunk, restart)
        chunk = plan.chunk
        self.chunk = chunk
        if plan.data_specimen is not None and self.rank == 0:
            plan.data_specimen.write_data(self.out / plan.data_file, f"{case.meta.name} loading stage", 0.02)
        lab = lab_test(case)
        deck_name = lab.deck_name
        # the run's time step as first planned (a resumed plan reads the specimen back from its data file)
        self.timestep = plan.timestep if self.resumed_from is None else self.resumed_from.state.get("timestep_s", plan.timestep)
        deck_file = f"decks/{deck_name}.lmp" if restart is None else f"decks/{deck_name}_resume.lmp"
        self._write(deck_file, plan.deck)
        measure = lab.measure(case, plan, spec)
        self.measure = measure  # its control's state goes into every checkpoint
        self.meta.update(load_key=measure.load_key, travel_key=measure.travel_key)
        self._json("run.json", self.meta)
        self.columns = measure.columns
        if restart is None:
            self._write(f"decks/{deck_name}_standalone.lmp", plan.deck + standalone_tail(measure.max_steps()))
        L = case.loading
        key = measure.load_key
        max_steps = measure.max_steps()
        t0 = time.time() - earlier
        bar = None
        if self.progress and self.rank == 0:
            from tqdm import tqdm  # noqa: PLC0415

            # the bar runs to the case's maximum strain or displacement; the stop criterion usually ends the run earlier
            bar = tqdm(total=max_steps, unit="step", desc=f"{case.meta.name} loading", dynamic_ncols=True)
        own_style = case.own_bond_style
        if own_style:
            from cdem.run.plugin_build import copy_into  # noqa: PLC0415

            if self.rank == 0:
                copy_into(self.out)  # compiled once per source version; the deck loads the folder's copy
            self._all_ranks_done()
        with working_dir(self.out), Lammps(log_file="log.load.lammps" if restart is None else "log.load.resumed.lammps") as lmp:
            lmp.run_deck(plan.deck, deck_file)
            states = energy = None
            if case.has_concrete:
                from cdem.run.bond_recorder import BondStateRecorder  # noqa: PLC0415
                from cdem.run.energy_states import (  # noqa: PLC0415
                    BondReference,
                    EnergySampler,
                    SteelTable,
                )

                # the bonds' reference state: the specimen the loading deck reads
                reference = BondReference(plan.data_specimen if plan.data_specimen is not None else spec)
                if not own_style:  # the toolkit's bond style records modes and energies itself
                    states = BondStateRecorder(plan.bond_table, reference, self.rank, Path("bond_states"))
                    lmp.commands(states.commands(), "bond-state recorder")
                    if restart is not None:
                        states.load_existing()
                if plan.has_energy_budget:
                    # bpm/spring/plastic steel is sampled here; bond style cdem tallies its steel itself
                    steel = SteelTable(plan.bond_table) if spec.n_steel and case.steel_bond == "bpm" else None
                    energy = EnergySampler(plan.contact_table, engine_bonds=own_style, steel=steel, reference=reference)
                    lmp.commands(energy.commands(), "energy sampler")
                    self.columns = measure.columns + energy.all_columns
            if servo is not None:
                if restart is None:
                    servo.height, servo.floor = plan.height, measure.min_peak()
                    servo.start()
                    self._set_platen_speed(lmp, servo.velocity, 0.0, 0.0)
                else:
                    self._set_platen_speed(lmp, servo.velocity, rows[-1]["platen_disp_m"], rows[-1]["time_s"])
            self.servo = servo
            if servo is not None and "platen_speed_m_s" not in self.columns:
                self.columns = self.columns + ["platen_speed_m_s"]
            if restart is None:
                lmp.command("run 0")
                rows.append(self._row(lmp, measure, None, states, energy))
                if servo is not None:
                    rows[-1]["platen_speed_m_s"] = servo.velocity
                self._write_frame(lmp, "initial")
                self._start_history(rows)
                measure.control(lmp, rows[-1])
            else:
                # no 'run 0' and no sample at the checkpoint step: every setup caps the tangential history of
                # sliding contacts at the friction limit (pair granular, fix wall/gran/region), so a second
                # setup at this step would change the trajectory; the bond states come back with the
                # checkpoint, and no dump writes again at this step (its files were cut back to it)
                self._start_history(rows)
                self._delay_dumps(lmp, plan.deck, rows[-1]["step"])
                if self.resumed_from.state.get("measure") is not None:
                    measure.restore(self.resumed_from.state["measure"])
                measure.resume(lmp, rows[-1])
            peak = max((r[key] for r in rows), default=0.0)
            peak_idx = int(np.argmax([r[key] for r in rows])) if rows else 0
            steps_done = rows[-1]["step"] - rows[0]["step"] if rows else 0
            if bar is not None:
                bar.update(steps_done)
            reason = measure.limit_reason
            min_peak = measure.min_peak()
            monitor = QuasiStaticMonitor(L.quasi_static_ke_ratio, measure.monitor_floor(), key)
            while steps_done < max_steps:
                # every chunk sets up again ('pre yes'): skipping it ('pre no') let a 2-rank run of the
                # tiny cylinder fail at 42 % of its strength (measured) and a run after write_restart
                # abort; the setup costs no measurable time at these chunk lengths
                lmp.command(f"run {chunk} pre yes post no")
                steps_done += chunk
                stop = self._stop_requested()
                if stop and steps_done < plan.hold_steps:
                    raise RunInterrupted(f"interrupted during the settling hold at step {lmp.step()}, before loading: no "
                                         f"checkpoint (a resumed deck starts after the hold); run the case again")
                every = case.output.checkpoint_every
                # checkpoints from the end of the hold on (the resumed deck has the loading's damping, not the hold's)
                due = stop or (bool(every) and lmp.step() % every < chunk and steps_done >= plan.hold_steps)
                if due:
                    # the restart file is written before anything samples the state: compute pair/local (the
                    # energy sampler) calls pair granular's single(), which caps the tangential history of
                    # sliding contacts in the neighbour list, and write_restart copies that list into the
                    # atoms (fix NEIGH_HISTORY), so after sampling it would carry the change into the run;
                    # without a checkpoint the next setup discards it
                    self._write_restart(lmp, lmp.step())
                if plan.after_hold and steps_done == plan.hold_steps:
                    for line in plan.after_hold:  # the hold is over: the loading's damping from here on
                        lmp.command(line)
                row = self._row(lmp, measure, rows[-1], states, energy)
                rows.append(row)
                self._append_history(row)
                measure.control(lmp, row)
                if servo is not None:
                    row["platen_speed_m_s"] = servo.velocity  # the speed of the chunk just run
                    before = servo.mode
                    v = servo.next_velocity(row["time_s"], row["stress_Pa"], row["platen_strain"], chunk * self.timestep)
                    self._set_platen_speed(lmp, v, row["platen_disp_m"], row["time_s"])
                    if servo.mode != before:
                        self._say(f"stress-rate control ends at {row['stress_Pa'] / 1e6:.4g} MPa (step {row['step']}): "
                                  f"the platens need more than {servo.v_max} m/s; constant speed from here")
                if row[key] > peak:
                    peak, peak_idx = row[key], len(rows) - 1
                    self._write_frame(lmp, "peak")  # the highest load so far (replaced until the peak is passed)
                warning = monitor.check(rows, peak_idx)
                if warning and self.rank == 0:
                    (bar.write if bar is not None else self._say)(warning)
                if bar is not None:
                    bar.update(chunk)
                    bar.set_postfix_str(measure.postfix(row, peak))
                if past_stop_fraction(rows, peak_idx, L.stop_fraction, min_peak, key):
                    reason = "stop_fraction"
                    break
                if due:
                    self._checkpoint(rows, time.time() - t0, states)
                if stop:
                    raise RunInterrupted(self._interrupted_message(row["step"]))
            if bar is not None:
                bar.close()
            self._write_history(rows)  # before the engine closes: nothing measured is lost if it fails then
            if states is not None:
                states.save()
            self._write_frame(lmp, "final")
        self._write_history(rows)
        self._say(f"loading stopped ({reason}) after {steps_done} steps; peak {peak / measure.scale:.4g} {measure.unit}")
        out = {"rows": rows, "stop_reason": reason, "timestep_s": self.timestep, "steps": steps_done,
               "n_bearing_bonds": plan.n_bearing_bonds}
        if servo is not None:
            out["servo"] = servo.state()
        return out, time.time() - t0

    @staticmethod
    def _set_platen_speed(lmp, velocity: float, disp: float, time_s: float) -> None:
        """Stress-rate control: the platens go on from ``disp`` (m) at ``time_s`` (s) at ``velocity`` (m/s each)."""
        lmp.commands([f"variable disp0 equal {disp:.17g}", f"variable t0 equal {time_s:.17g}",
                      f"variable platen_vel equal {velocity:.17g}"], "stress-rate servo")

    @staticmethod
    def _sample(lmp, states, energy, chunk_done: bool = False) -> dict:
        """Bond states (kept for the crack modes) and the energy columns of this step's row; the
        engine's chunk-averaged powers exist once a chunk has run (``chunk_done``), zero before."""
        from cdem.run.energy_states import ENGINE_COLUMNS, AtomArrays, engine_powers  # noqa: PLC0415

        arrays = AtomArrays(lmp)
        bonds = states.record(lmp, lmp.step(), arrays) if states is not None else None
        if energy is None:
            return {}
        powers = engine_powers(lmp) if chunk_done else dict.fromkeys(ENGINE_COLUMNS, 0.0)
        return {**energy.sample(lmp, arrays, bonds), **powers}

    def _row(self, lmp, measure, prev: dict | None, states, energy) -> dict:
        row = measure.row(lmp, prev)
        if states is not None or energy is not None:
            row.update(self._sample(lmp, states, energy, chunk_done=prev is not None))
        return row

    def _history_line(self, row: dict) -> str:
        return ",".join(f"{row[c]:.10g}" if isinstance(row[c], float) else str(row[c]) for c in self.columns) + "\n"

    def _write_history(self, rows: list[dict]) -> None:
        self._write("history.csv", ",".join(self.columns) + "\n" + "".join(self._history_line(r) for r in rows))

    def _start_history(self, rows: list[dict]) -> None:
        """history.csv with the rows so far (atomically), to which every chunk then appends its row."""
        self._write_history(rows)

    def _append_history(self, row: dict) -> None:
        """One row appended to history.csv in one write (a crash keeps every finished chunk's row)."""
        if self.rank == 0:
            fd = os.open(self.out / "history.csv", os.O_WRONLY | os.O_APPEND)
            try:
                os.write(fd, self._history_line(row).encode("ascii"))
            finally:
                os.close(fd)

    def _write_frame(self, lmp, label: str) -> None:
        """dumps/atoms.<label>.dump, written by the engine's rank 0 under a temporary name, then renamed."""
        lmp.command(f"write_dump all custom dumps/atoms.{label}.dump.tmp {FRAME_COLUMNS}")
        if self.rank == 0:  # complete when the collective command returns
            os.replace(f"dumps/atoms.{label}.dump.tmp", f"dumps/atoms.{label}.dump")

    def _checkpoints(self, echo=None) -> list:
        from cdem.run import checkpoint  # noqa: PLC0415

        return checkpoint.find(self.out, echo)

    def _write_restart(self, lmp, step: int) -> None:
        """The engine's restart file of ``step`` into a fresh hidden checkpoint folder (collective)."""
        from cdem.run import checkpoint  # noqa: PLC0415

        if self.rank == 0:
            checkpoint.begin(self.out, step)
        self._all_ranks_done()
        lmp.command(f"write_restart {checkpoint.FOLDER}/.step{step:010d}.tmp/{checkpoint.RESTART}")

    def _checkpoint(self, rows: list[dict], elapsed: float, states) -> None:
        """Complete checkpoint/step<N>/ begun by ``_write_restart``: runner state, bond states and the appended
        files' sizes; the last two checkpoints are kept."""
        from cdem.run import checkpoint  # noqa: PLC0415

        if states is not None:
            states.save()  # every rank's table, before rank 0 copies them
        self._all_ranks_done()
        if self.rank == 0:
            step = rows[-1]["step"]
            state = {"history": rows, "loading_wall_time_s": elapsed, "timestep_s": self.timestep, "chunk_steps": self.chunk,
                     "measure": self.measure.state()}
            if self.servo is not None:
                state["servo"] = self.servo.state()
            tmp = self.out / checkpoint.FOLDER / f".step{step:010d}.tmp"
            checkpoint.finish(self.out, tmp, step, state, self.out / "bond_states" if states is not None else None)
        self._all_ranks_done()

    @staticmethod
    def _delay_dumps(lmp, deck: str, step: int) -> None:
        """On resume: no dump writes again at the checkpoint step (the first chunk's setup would write an
        empty break record and frames with setup forces there)."""
        for line in deck.split("\n"):
            words = line.split()
            if len(words) > 1 and words[0] == "dump":
                lmp.command(f"dump_modify {words[1]} delay {step + 1}", "resume")

    # ---- interruptions ------------------------------------------------------------------------
    def _install_signal_handlers(self) -> None:
        """SIGINT and SIGTERM ask the loading loop to stop after its chunk (checkpoint, history, status);
        a second signal stops at once."""
        import signal  # noqa: PLC0415

        self._signals = 0

        def handler(signum, frame):
            self._signals += 1
            if self._signals > 1:
                raise KeyboardInterrupt
        self._old_handlers = {sig: signal.signal(sig, handler) for sig in (signal.SIGINT, signal.SIGTERM)}

    def _restore_signal_handlers(self) -> None:
        import signal  # noqa: PLC0415

        for sig, old in getattr(self, "_old_handlers", {}).items():
            signal.signal(sig, old)
        self._old_handlers = {}

    def _stop_requested(self) -> bool:
        from cdem.run.engine import mpi_any  # noqa: PLC0415

        return mpi_any(getattr(self, "_signals", 0) > 0) if self.nprocs > 1 else getattr(self, "_signals", 0) > 0

    def _interrupted_message(self, step: int) -> str:
        return (f"interrupted at step {step}: checkpoint and history written; continue with "
                f"`cdem run {self.case_file} --out {self.out} --resume`")


def write_case_copy(case_file: Path, dst: Path) -> None:
    """The run folder's copy of the case: the file itself, or, when it names a ``meta.base``, the
    resolved case (every key in one file, so the folder stands alone)."""
    import tomllib  # noqa: PLC0415

    from cdem.calibration_record import record_path  # noqa: PLC0415

    if dst.exists() and dst.samefile(case_file):  # the run folder's own copy, run again
        return
    raw = tomllib.loads(Path(case_file).read_text(encoding="utf-8"))
    data = resolved_case_data(case_file)
    src = record_path(case_file, data)
    if src is not None:  # the concrete's calibration record travels with the folder (the report's cross-check)
        if src.is_file():
            write_text(dst.parent / "calibration.json", src.read_text(encoding="utf-8"))
            data["meta"]["calibration"] = "calibration.json"
        else:
            data["meta"].pop("calibration")
    elif "base" not in raw.get("meta", {}):
        shutil.copyfile(case_file, dst)
        return
    import tomli_w  # noqa: PLC0415

    write_text(dst, f"# {Path(case_file).name} with its base case(s) resolved\n" + tomli_w.dumps(data))


def past_stop_fraction(rows: list[dict], peak_idx: int, fraction: float, min_peak: float, key: str = "stress_Pa") -> bool:
    """True once ``key`` (stress or force) has fallen below ``fraction`` x peak on the last two rows after the peak.

    ``min_peak`` (same unit) keeps the seating noise at the very start of loading from counting as a peak.
    """
    peak = rows[peak_idx][key]
    if peak <= min_peak or len(rows) - 1 <= peak_idx + 1:
        return False
    return rows[-1][key] < fraction * peak and rows[-2][key] < fraction * peak


class QuasiStaticMonitor:
    """Warns once while the run goes on when the quasi-static rule of the summary
    (``cdem.postproc.summary.QUASI_STATIC_RULE``), applied to the rows so far, fails.

    It looks only while the load rises and once ``window`` rows lie above ``min_stress`` (the start-up
    of loading, when the boundary work is still tiny); the summary applies the same rule to the whole
    rising branch and decides."""

    window = 20

    def __init__(self, limit: float, min_stress: float, key: str = "stress_Pa"):
        self.limit = limit
        self.min_stress = min_stress
        self.key = key
        self.warned = False

    def check(self, rows: list[dict], peak_idx: int) -> str | None:
        from cdem.postproc.summary import prepeak_kinetic_ratio  # noqa: PLC0415

        if self.warned or peak_idx != len(rows) - 1 or len(rows) <= self.window:
            return None
        if sum(r[self.key] > self.min_stress for r in rows) < self.window:
            return None
        ratio = prepeak_kinetic_ratio(rows, self.key)
        if not ratio > self.limit:
            return None
        self.warned = True
        return (f"warning: so far the median kinetic energy is {ratio:.2%} of the boundary work on the rising branch "
                f"(limit {self.limit:.1%}, step {rows[-1]['step']}): loading may not be quasi-static; the summary "
                "applies the same rule to the whole rising branch")


def standalone_tail(steps: int) -> str:
    """Run commands that make the loading deck runnable by the bare ``lmp`` binary (fixed length)."""
    return (
        "\n# standalone: a fixed number of steps (the runner instead stops at the case's fraction of peak)\n"
        "variable        nsteps index {steps}\n"
        "run             ${{nsteps}}\n"
    ).format(steps=steps)
