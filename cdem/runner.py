"""Run a case end to end: specimen (packing) -> bonded deck -> chunked loading -> history and summary.

The engine is driven through ``cdem.engine.Lammps``; under ``mpiexec`` every rank makes the same
calls and only rank 0 writes files (the engine reads data and restart files on rank 0 only).

Run folder layout::

    case.toml                 copy of the case file
    run.json                  status, case hash, versions, ranks, timings
    decks/pack.lmp            rendered packing deck
    decks/load_ucs.lmp        rendered loading deck (the runner adds the run commands)
    specimen/initial.data     placement before densification
    specimen/specimen.data    the bonded specimen handed to the loading stage
    specimen/specimen.json    preparation report (grading, porosity, contacts, locked-in stress)
    log.pack.lammps, log.load.lammps
    history.csv               one row per chunk
    broken_bonds.dump         every broken bond (dump local)
    dumps/atoms.*.dump        particle states
    checkpoint/               restart file + runner state for --resume
    summary.json
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Iterator

import numpy as np

from cdem import __version__
from cdem.errors import RunFolderError
from cdem.io import write_json, write_text
from generator.case import Case, case_hash, load_case, specimen_hash

HISTORY_COLUMNS = [
    "step", "time_s", "platen_disp_m", "platen_strain", "gauge_strain", "lateral_strain", "stress_Pa",
    "love_stress_Pa", "top_force_N", "bottom_force_N", "intact_bonds", "broken_bonds", "kinetic_J",
    "boundary_work_J",
]


@contextlib.contextmanager
def working_dir(path: Path) -> Iterator[None]:
    old = Path.cwd()
    os.chdir(path)
    try:
        yield
    finally:
        os.chdir(old)


@dataclass
class RunResult:
    out: Path
    summary: dict


class Runner:
    """One run of one case into one folder."""

    def __init__(self, case_file: str | Path, out: str | Path, progress: bool = True, echo=print):
        self.case_file = Path(case_file)
        self.case: Case = load_case(case_file)
        self.hash = case_hash(self.case)
        self.out = Path(out).resolve()
        self.progress = progress
        self.echo = echo
        self.rank = 0
        self.nprocs = 1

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
        meta = self.out / "run.json"
        if not meta.exists():
            return None
        info = json.loads(meta.read_text())
        if info.get("case_hash") != self.hash:
            raise RunFolderError(
                f"{self.out} holds a run of another case (hash {info.get('case_hash')}, this case {self.hash}); "
                "choose another --out or pass --force to overwrite it"
            )
        return info

    # ---- stages -----------------------------------------------------------------------------
    def run(self, resume: bool = False, force: bool = False) -> RunResult:
        from cdem.engine import Lammps, preload_mpi  # noqa: PLC0415

        preload_mpi()
        t_start = time.time()
        probe = Lammps(log_file=None)
        self.rank, self.nprocs = probe.rank, probe.nprocs
        probe.close()
        if force and self.rank == 0 and self.out.exists():
            shutil.rmtree(self.out)
        info = None if force else self._check_folder()
        if info and info.get("status") == "complete":
            self._say(f"{self.out}: already complete for this case (hash {self.hash}); use --force to rerun")
            return RunResult(self.out, json.loads((self.out / "summary.json").read_text()))
        if info and not resume and (self.out / "checkpoint" / "state.json").exists():
            raise RunFolderError(
                f"{self.out} holds an interrupted run of this case with a checkpoint; "
                "pass --resume to continue it or --force to discard it"
            )
        if self.rank == 0:
            for sub in ("decks", "specimen", "dumps", "checkpoint"):
                (self.out / sub).mkdir(parents=True, exist_ok=True)
            shutil.copyfile(self.case_file, self.out / "case.toml")
        meta = {
            "toolkit": "concrete-dem", "version": __version__, "case_file": str(self.case_file),
            "case_name": self.case.meta.name, "case_hash": self.hash, "seed": self.case.meta.seed,
            "ranks": self.nprocs, "status": "running", "started": time.strftime("%Y-%m-%dT%H:%M:%S"),
        }
        self._json("run.json", meta)

        try:
            spec, spec_report, t_pack = self._specimen()
            history, t_load = self._load(spec, resume)
        except BaseException as exc:
            meta.update(status="failed", error=str(exc).splitlines()[0] if str(exc) else type(exc).__name__)
            self._json("run.json", meta)
            raise

        from postproc.summary import summarize  # noqa: PLC0415

        summary = summarize(self.case, history, spec_report, ranks=self.nprocs,
                            wall_time_s=time.time() - t_start, n_bonds=len(spec.bonds))
        summary["packing_wall_time_s"] = spec_report.get("wall_time_s", t_pack)  # also when the specimen is reused
        summary["loading_wall_time_s"] = t_load  # includes the time before a checkpoint when resumed
        self._json("summary.json", summary)
        meta.update(status="complete", finished=time.strftime("%Y-%m-%dT%H:%M:%S"), wall_time_s=time.time() - t_start)
        self._json("run.json", meta)
        return RunResult(self.out, summary)

    def _specimen(self):
        """Pack the specimen, or reuse the one already in the folder for this case."""
        from cdem.engine import Lammps  # noqa: PLC0415
        from generator.packing import pack, plan_packing  # noqa: PLC0415
        from generator.specimen import read_specimen  # noqa: PLC0415

        report_path = self.out / "specimen" / "specimen.json"
        if report_path.exists():
            report = json.loads(report_path.read_text())
            if report.get("specimen_hash") == specimen_hash(self.case):
                self._say("specimen: reusing specimen/specimen.data")
                from generator.micro import RadiusClasses  # noqa: PLC0415

                rc = report["radius_classes"]
                classes = RadiusClasses(np.array(rc["edges"]), np.array(rc["representative"]))
                spec = read_specimen(self.out / "specimen" / "specimen.data", classes, self.case.material.density,
                                     report["n_bond_types"])
                return spec, report, 0.0
        t0 = time.time()
        plan = plan_packing(self.case, str(self.case_file), self.hash, "specimen/initial.data")
        if self.rank == 0:
            plan.specimen.write_data(self.out / "specimen" / "initial.data", f"{self.case.meta.name} placement", 0.02)
        self._write("decks/pack.lmp", plan.deck)
        self._say(f"specimen: {plan.specimen.n} particles placed; densifying (packing deck decks/pack.lmp)")
        with working_dir(self.out), Lammps(log_file="log.pack.lammps") as lmp:
            spec, report = pack(self.case, plan, lmp, log=self._say)
        report["case_hash"] = self.hash
        report["specimen_hash"] = specimen_hash(self.case)
        report["wall_time_s"] = time.time() - t0
        report["radius_classes"] = {"edges": spec.classes.edges.tolist(), "representative": spec.classes.representative.tolist()}
        report["n_bond_types"] = spec.n_bond_types
        if self.rank == 0:
            spec.write_data(self.out / "specimen" / "specimen.data", f"{self.case.meta.name} bonded specimen", 0.02)
        self._json("specimen/specimen.json", report)
        self._say(
            f"specimen: {report['n_particles']} particles, {report['n_bonds']} bonds, porosity {report['porosity']:.3f} "
            f"(target {report['porosity_target']}), grading error {report['grading_max_error']:.4f}, "
            f"locked-in stress {report['locked_in_stress_Pa'] / 1e6:.3f} MPa"
        )
        return spec, report, time.time() - t0

    def _load(self, spec, resume: bool):
        from cdem.engine import Lammps  # noqa: PLC0415
        from generator.loading import plan_loading  # noqa: PLC0415

        case = self.case
        chunk = case.output.history_every
        state_path = self.out / "checkpoint" / "state.json"
        restart = None
        rows: list[dict] = []
        earlier = 0.0  # loading wall time (s) spent before the checkpoint
        if resume and state_path.exists():
            state = json.loads(state_path.read_text())
            restart = "checkpoint/load.restart"
            rows = state["history"]
            earlier = float(state.get("loading_wall_time_s", 0.0))
            self._say(f"resuming from step {rows[-1]['step']}")
        plan = plan_loading(case, spec, str(self.case_file), self.hash, "specimen/specimen.data", chunk, restart)
        self._write("decks/load_ucs.lmp", plan.deck)
        if restart is None:
            self._write("decks/load_ucs_standalone.lmp", plan.deck + standalone_tail(case, plan))
        L = case.loading
        max_disp = L.max_strain * plan.height / 2.0
        max_steps = int(np.ceil(max_disp / L.platen_velocity / plan.timestep))
        t0 = time.time() - earlier
        n0 = plan.n_bonds
        bar = None
        if self.progress and self.rank == 0:
            from tqdm import tqdm  # noqa: PLC0415

            # the bar runs to loading.max_strain; the stop criterion usually ends the run earlier
            bar = tqdm(total=max_steps, unit="step", desc=f"{case.meta.name} loading (to max_strain)", dynamic_ncols=True)
        with working_dir(self.out), Lammps(log_file="log.load.lammps" if restart is None else "log.load.resumed.lammps") as lmp:
            lmp.run_deck(plan.deck, "decks/load_ucs.lmp")
            lmp.command("run 0")
            if restart is None:
                rows.append(self._row(lmp, n0, None))
                lmp.command("write_dump all custom dumps/atoms.initial.dump id type radius x y z vx vy vz fx fy fz c_bonds_per_atom")
            peak = max((r["stress_Pa"] for r in rows), default=0.0)
            peak_idx = int(np.argmax([r["stress_Pa"] for r in rows])) if rows else 0
            steps_done = rows[-1]["step"] - rows[0]["step"] if rows else 0
            if bar is not None:
                bar.update(steps_done)
            reason = "max_strain"
            min_peak = 0.02 * case.material.compressive_strength
            monitor = QuasiStaticMonitor(L.quasi_static_ke_ratio, min_peak)
            setup = "no"
            while steps_done < max_steps:
                # a run after write_restart needs its setup again (atoms migrated, special lists rebuilt)
                lmp.command(f"run {chunk} pre {setup} post no")
                setup = "no"
                steps_done += chunk
                row = self._row(lmp, n0, rows[-1])
                rows.append(row)
                if row["stress_Pa"] > peak:
                    peak, peak_idx = row["stress_Pa"], len(rows) - 1
                warning = monitor.check(rows, peak_idx)
                if warning and self.rank == 0:
                    (bar.write if bar is not None else self._say)(warning)
                if bar is not None:
                    bar.update(chunk)
                    bar.set_postfix_str(f"stress {row['stress_Pa'] / 1e6:.2f} MPa, peak {peak / 1e6:.2f}, broken {row['broken_bonds']}")
                if past_stop_fraction(rows, peak_idx, L.stop_fraction, min_peak):
                    reason = "stop_fraction"
                    break
                if case.output.checkpoint_every and row["step"] % case.output.checkpoint_every < chunk:
                    self._checkpoint(lmp, rows, time.time() - t0)
                    setup = "yes"
            if bar is not None:
                bar.close()
            lmp.command("write_dump all custom dumps/atoms.final.dump id type radius x y z vx vy vz fx fy fz c_bonds_per_atom")
        self._write_history(rows)
        self._say(f"loading stopped ({reason}) after {steps_done} steps; peak {peak / 1e6:.3f} MPa")
        return {"rows": rows, "stop_reason": reason, "timestep_s": plan.timestep, "height_m": plan.height,
                "area_m2": plan.area, "steps": steps_done}, time.time() - t0

    def _row(self, lmp, n0: int, prev: dict | None) -> dict:
        v = self.case.loading.platen_velocity
        t = lmp.scalar("platen_disp") / v
        row = {
            "step": lmp.step(),
            "time_s": t,
            "platen_disp_m": lmp.scalar("platen_disp"),
            "platen_strain": lmp.scalar("platen_strain"),
            "gauge_strain": lmp.scalar("gauge_strain"),
            "lateral_strain": lmp.scalar("lateral_strain"),
            "stress_Pa": lmp.scalar("stress"),
            "love_stress_Pa": lmp.scalar("love_stress"),
            "top_force_N": lmp.scalar("top_force"),
            "bottom_force_N": lmp.scalar("bottom_force"),
            "intact_bonds": int(round(lmp.scalar("intact_bonds"))),
            "kinetic_J": lmp.scalar("kinetic"),
        }
        row["broken_bonds"] = n0 - row["intact_bonds"]
        work = 0.0
        if prev is not None:
            dd = row["platen_disp_m"] - prev["platen_disp_m"]
            work = prev["boundary_work_J"] + 0.5 * dd * (row["top_force_N"] + row["bottom_force_N"] + prev["top_force_N"] + prev["bottom_force_N"])
        row["boundary_work_J"] = work
        return row

    def _write_history(self, rows: list[dict]) -> None:
        lines = [",".join(HISTORY_COLUMNS)]
        for r in rows:
            lines.append(",".join(f"{r[c]:.10g}" if isinstance(r[c], float) else str(r[c]) for c in HISTORY_COLUMNS))
        self._write("history.csv", "\n".join(lines) + "\n")

    def _checkpoint(self, lmp, rows: list[dict], elapsed: float) -> None:
        lmp.command("write_restart checkpoint/load.restart.tmp")
        if self.rank == 0:
            os.replace(self.out / "checkpoint" / "load.restart.tmp", self.out / "checkpoint" / "load.restart")
            write_json(self.out / "checkpoint" / "state.json", {"history": rows, "loading_wall_time_s": elapsed})
        self._write_history(rows)


def past_stop_fraction(rows: list[dict], peak_idx: int, fraction: float, min_peak: float) -> bool:
    """True once the stress has fallen below ``fraction`` x peak on the last two rows after the peak.

    ``min_peak`` (Pa) keeps the seating noise at the very start of loading from counting as a peak.
    """
    peak = rows[peak_idx]["stress_Pa"]
    if peak <= min_peak or len(rows) - 1 <= peak_idx + 1:
        return False
    return rows[-1]["stress_Pa"] < fraction * peak and rows[-2]["stress_Pa"] < fraction * peak


class QuasiStaticMonitor:
    """Warns once if, on the rising branch, the kinetic energy stays above ``limit`` x the platen work.

    Rows below ``min_stress`` (Pa) are the start-up of loading, when the platen work is still tiny.
    """

    window = 20

    def __init__(self, limit: float, min_stress: float):
        self.limit = limit
        self.min_stress = min_stress
        self.warned = False

    def check(self, rows: list[dict], peak_idx: int) -> str | None:
        if self.warned or peak_idx != len(rows) - 1 or len(rows) <= self.window:
            return None
        if min(r["stress_Pa"] for r in rows[-self.window:]) <= self.min_stress:
            return None
        recent = [r["kinetic_J"] / max(r["boundary_work_J"], 1e-30) for r in rows[-self.window:]]
        if float(np.median(recent)) <= self.limit:
            return None
        self.warned = True
        return (f"warning: kinetic energy stays above {self.limit:.1%} of the platen work (step {rows[-1]['step']}): "
                "loading is not quasi-static, lower loading.platen_velocity")


def standalone_tail(case: Case, plan) -> str:
    """Run commands that make the loading deck runnable by the bare ``lmp`` binary (fixed length)."""
    steps = int(np.ceil(case.loading.max_strain * plan.height / 2.0 / case.loading.platen_velocity / plan.timestep))
    return (
        "\n# standalone: a fixed number of steps (the runner instead stops at the case's fraction of peak)\n"
        "variable        nsteps index {steps}\n"
        "run             ${{nsteps}}\n"
    ).format(steps=steps)
