"""The specimen stage of a run: pack the concrete (LAMMPS, or LIGGGHTS in a child process), lay out a
steel bar, or reuse the specimen already in the run folder; write specimen/specimen.data and its
preparation report, specimen/specimen.json."""

from __future__ import annotations

import time
from pathlib import Path

from cdem import __version__
from cdem.bounded import read_json, read_tail
from cdem.errors import SpecimenError
from cdem.generator.case import Case, specimen_hash
from cdem.generator.case_warnings import specimen_warnings
from cdem.generator.deck_guard import deck_commands
from cdem.generator.grading import grading_error
from cdem.generator.handover import concrete_volume, packed_specimen, read_assembly
from cdem.generator.liggghts_packing import plan_liggghts_packing, template_radii
from cdem.generator.packing import bond_packed, plan_packing
from cdem.generator.specimen import Specimen, bar_specimen, read_folder_specimen
from cdem.io import working_dir, write_text
from cdem.paths import RunPaths
from cdem.running.bars import progress_bar
from cdem.running.engine import Lammps
from cdem.running.liggghts import run_stage
from cdem.running.packing import EXPECTED_RELAXATIONS, pack
from cdem.running.rank_io import RankIO


class SpecimenStage:
    """Builds or reuses one case's specimen in one run folder (``io.out``)."""

    def __init__(self, case: Case, case_file: Path, case_hash: str, io: RankIO, progress: bool):
        self.case = case
        self.case_file = case_file
        self.hash = case_hash
        self.io = io
        self.paths = RunPaths(io.out)
        self.progress = progress

    def ready(self) -> bool:
        """True when the folder already holds this case's specimen (specimen.json of its specimen hash and
        specimen.data), which every stage then reuses."""
        if not (self.paths.specimen_report.is_file() and self.paths.specimen_data.is_file()):
            return False
        report = read_json(self.paths.specimen_report, self.paths.root)  # bounded, of the folder's own
        return report.get("specimen_hash") == specimen_hash(self.case)

    def check_ranks(self) -> None:
        """Refuse to pack on another rank count than the case's packing.ranks: an engine sums its forces in
        another order on another rank count, and a packing of tens of thousands of steps ends in another
        specimen. LAMMPS packs on packing.ranks ranks; LIGGGHTS packs in a child on packing.ranks ranks of its
        own, started by a single process. A bar is laid out, not packed."""
        if not self.case.has_concrete:
            return
        want = self.case.packing.ranks
        need = want if self.case.packing.engine == "lammps" else 1
        if self.io.nprocs == need:
            return
        raise SpecimenError(
            f"{self.case_file}: packing.ranks = {want}: this case's specimen is packed on {want} rank(s) "
            f"({self.case.packing.engine}), so that one case and seed give one specimen, but this process runs on "
            f"{self.io.nprocs} rank(s) and {self.io.out} holds no specimen of it yet; pack it first with "
            f"`cdem run {self.case_file} --out {self.io.out} --specimen-only`, or start the whole run with "
            f"`cdem run {self.case_file} --out {self.io.out} --ranks {self.io.nprocs}`, which does both"
        )

    def obtain(self) -> tuple[Specimen, dict, float]:
        """(specimen, preparation report, packing wall time in s). Either way the loading starts from the
        specimen as read back from specimen/specimen.data, so that a fresh run, a run on a reused specimen
        and a resumed run render the same decks to the last digit."""
        reused = self.read()
        if reused is not None:
            self.io.say("specimen: reusing specimen/specimen.data")
            return reused
        if not self.case.has_concrete:
            t_pack = self._bar()
        elif self.case.packing.engine == "liggghts":
            t_pack = self._liggghts()
        else:
            t_pack = self._lammps()
        self.io.barrier()  # rank 0 has written the data file
        spec, report, _ = self.read()
        return spec, report, t_pack

    def read(self) -> tuple[Specimen, dict, float] | None:
        """(specimen, report, 0.0) from the folder's specimen/ when it holds this case's specimen, else None."""
        if not self.paths.specimen_report.exists():
            return None
        report = read_json(self.paths.specimen_report, self.paths.root)  # bounded, of the folder's own
        if report.get("specimen_hash") != specimen_hash(self.case):
            return None
        return read_folder_specimen(self.paths.specimen_dir, self.case, report), report, 0.0

    def _lammps(self) -> float:
        """Pack with LAMMPS: placement, radius growth in the mould, relaxation, bonding."""
        t0 = time.time()
        plan = plan_packing(self.case, str(self.case_file), self.hash, RunPaths.INITIAL_DATA)
        if self.io.rank == 0:
            plan.specimen.write_data(self.io.out / RunPaths.INITIAL_DATA, f"{self.case.meta.name} placement", 0.02)
        self.io.write("decks/pack.lmp", plan.deck)
        self.io.say(f"specimen: {plan.specimen.n} particles placed; densifying (packing deck decks/pack.lmp)")
        bar = self._packing_bar()
        try:
            with working_dir(self.io.out), Lammps(log_file="log.pack.lammps") as lmp:
                spec, report = pack(self.case, plan, lmp, log=bar.write if bar is not None else self.io.say, bar=bar)
        finally:
            if bar is not None:
                bar.close()
        self._save(spec, report, t0, f"locked-in stress {report['locked_in_stress_Pa'] / 1e6:.3f} MPa")
        return time.time() - t0

    def _packing_bar(self):
        """A progress bar over the packing's steps on rank 0 (or None): the growth and the expected
        relaxations (``cdem.labtests.cost``'s middle count), raised as more are needed."""
        if not self.progress or self.io.rank != 0:
            return None
        p = self.case.packing
        total = p.growth_increments * p.steps_per_increment + EXPECTED_RELAXATIONS * p.max_relax_steps
        return progress_bar(total, f"{self.case.meta.name} packing")

    def _save(self, spec: Specimen, report: dict, t0: float, detail: str) -> None:
        """Complete the preparation report, write specimen.data and specimen.json, say what was built."""
        report["case_hash"] = self.hash
        report["specimen_hash"] = specimen_hash(self.case)
        report["toolkit_version"] = __version__
        report["wall_time_s"] = time.time() - t0
        report["radius_classes"] = {
            "edges": spec.classes.edges.tolist(),
            "representative": spec.classes.representative.tolist(),
        }
        report["type_map"] = {"n_concrete": spec.type_map.n_concrete, "steel_radii": list(spec.type_map.steel_radii)}
        report["n_bond_types"] = spec.n_bond_types
        if self.io.rank == 0:
            spec.write_data(self.paths.specimen_data, f"{self.case.meta.name} bonded specimen", 0.02)
        self.io.json(RunPaths.SPECIMEN_REPORT, report)
        self.io.say(
            f"specimen: {report['n_particles']} particles, {report['n_bonds']} bonds, porosity "
            f"{report['porosity']:.3f} "
            f"(target {report['porosity_target']}), grading error {report['grading_max_error']:.4f}, {detail}"
        )
        for warning in specimen_warnings(report):
            self.io.say(f"warning: specimen: {warning}")

    def _liggghts(self) -> float:
        """Pack with LIGGGHTS in a child process (rank 0 only; other ranks wait for its files), then
        bond the packed assembly here (the same rules as the LAMMPS packing's last steps)."""
        t0 = time.time()
        case = self.case
        plan = plan_liggghts_packing(case, str(self.case_file), self.hash)
        deck_commands(plan.deck, "LIGGGHTS", "decks/pack.lig")  # refused here, before the child starts
        stage = self.io.out / "liggghts"
        result = self._liggghts_child(plan, stage) if self.io.rank == 0 else self._wait_for_liggghts(stage)
        self._check_compaction(result)
        assembly = read_assembly(stage / "assembly.npz")
        packed = packed_specimen(case, assembly)
        if self.io.rank == 0:
            packed.write_data(
                self.paths.specimen_dir / "packed.data", f"{case.meta.name} LIGGGHTS-packed assembly", 0.02, exact=True
            )
        spec, report = bond_packed(
            case,
            packed.x,
            packed.r,
            packed.types,
            packed.classes,
            packed.type_map,
            None,
            concrete_volume(case, assembly),
        )
        stress = result["final_force_N"] / plan.area
        report.update(self._liggghts_report(plan, result, assembly, stress))
        self._save(
            spec,
            report,
            t0,
            f"servo stress {stress / 1e6:.3f} MPa after {result['hold_steps']} steps "
            f"({result['wall_time_s']:.0f} s in LIGGGHTS)",
        )
        return time.time() - t0

    def _liggghts_child(self, plan, stage: Path) -> dict:
        """Rank 0: write the LIGGGHTS deck and meshes, run the child, return its result (liggghts.json)."""
        for name, text in plan.meshes.items():
            write_text(stage / "meshes" / name, text)
        write_text(stage / "pack.lig", plan.deck)
        self.io.write("decks/pack.lig", plan.deck)
        self.io.say(
            f"specimen: LIGGGHTS packs {plan.n_particles} particles in {len(plan.templates)} templates "
            f"(deck liggghts/pack.lig, meshes liggghts/meshes/)"
        )
        (stage / "failed").unlink(missing_ok=True)
        try:
            return run_stage(
                plan.worker_plan("pack.lig", "assembly.npz") | {"token": specimen_hash(self.case)},
                stage,
                ranks=self.case.packing.ranks,
                on_status=self._liggghts_status(),
            )
        except BaseException as exc:
            write_text(stage / "failed", f"{exc}\n")  # lets the other ranks stop waiting
            raise

    def _wait_for_liggghts(self, stage: Path) -> dict:
        """The other ranks sleep (they must not spin in MPI while LIGGGHTS has the cores) until rank 0's
        child has written this specimen's result (a file left by another case is not this one's)."""
        result_file = stage / "liggghts.json"
        result: dict = {}
        while result.get("token") != specimen_hash(self.case):
            if (stage / "failed").exists():
                raise SpecimenError(
                    f"the LIGGGHTS stage failed on rank 0: {read_tail(stage / 'failed', stage, 4096).strip()}"
                )
            time.sleep(0.5)
            result = read_json(result_file, stage) if result_file.exists() else {}
        return result

    def _check_compaction(self, result: dict) -> None:

        lg = self.case.packing.liggghts
        if not result["converged"]:
            raise SpecimenError(
                f"LIGGGHTS servo compaction did not settle within packing.liggghts.max_steps = {lg.max_steps} steps: "
                f"the platen force is {result['final_ratio']:.3f} x the target (tolerance {lg.servo_tolerance}); raise "
                f"max_steps or servo_tolerance"
                + (
                    "; a force that stays above the target means the grown assembly was already jammed: lower "
                    "packing.liggghts.growth_fraction"
                    if lg.compaction == "grow"
                    else ""
                )
            )

    def _liggghts_report(self, plan, result: dict, assembly, stress: float) -> dict:
        """What the preparation report adds for a LIGGGHTS packing (stress in Pa)."""
        g = self.case.grading
        limit = self.case.packing.locked_in_stress_fraction * self.case.material.compressive_strength
        return {
            "engine": "liggghts",
            "grading_max_error_sampled": grading_error(template_radii(plan.templates), g.sieve_sizes, g.passing),
            "packed_height_m": assembly.height(),
            "locked_in_stress_Pa": float(stress),
            "locked_in_stress_limit_Pa": float(limit),
            "locked_in_stress_ok": bool(stress <= limit),
            "packing_steps": int(result["hold_steps"]),
            "packing_timestep_s": plan.timestep,
            "liggghts": {k: v for k, v in result.items() if k != "history"}
            | {
                "servo_stress_Pa": plan.servo_stress,
                "n_templates": len(plan.templates),
                "templates": [{"radius_m": t.radius, "count": t.count} for t in plan.templates],
            },
        }

    def _liggghts_status(self):
        """A progress bar over the compaction's steps (or nothing)."""
        if not self.progress:
            return None

        bar = progress_bar(self.case.packing.liggghts.max_steps, "LIGGGHTS compaction", leave=False)

        def update(status: dict) -> None:
            bar.update(max(status.get("step", 0) - bar.n, 0))
            bar.set_postfix_str(f"force ratio {status.get('ratio', 0.0):.3f}")

        return update

    def _bar(self) -> float:
        """A steel bar needs no packing: its spheres and bonds come from the layout."""
        spec = bar_specimen(self.case)
        report = {
            "n_particles": 0,
            "n_steel": spec.n_steel,
            "n_bonds": int(len(spec.bonds)),
            "case_hash": self.hash,
            "specimen_hash": specimen_hash(self.case),
            "wall_time_s": 0.0,
            "radius_classes": None,
            "n_bond_types": spec.n_bond_types,
            "type_map": {"n_concrete": 0, "steel_radii": list(spec.type_map.steel_radii)},
        }
        if self.io.rank == 0:
            spec.write_data(self.paths.specimen_data, f"{self.case.meta.name} steel bar", 0.02)
        self.io.json(RunPaths.SPECIMEN_REPORT, report)
        self.io.say(f"specimen: steel bar of {spec.n_steel} spheres and {len(spec.bonds)} bonds")
        return 0.0
