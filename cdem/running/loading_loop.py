"""The loading stage of a run: the loading deck in chunks, one history row after each (the lab test's
``Measure``), the boundary's control between chunks, the bond-state recorder and the energy sampler,
checkpoints, the peak frame, the quasi-static watch and the stop criterion.

On resume the run folder is first put back to a checkpoint (``resume_point``); the loop then starts
from the checkpoint's restart file and its saved rows.
"""

from __future__ import annotations

import os
import signal
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

import numpy as np

from cdem.errors import RunInterrupted
from cdem.generator.case import Case
from cdem.generator.loading import FRAME_COLUMNS, LoadingPlan
from cdem.generator.specimen import Specimen
from cdem.io import working_dir
from cdem.paths import RunPaths
from cdem.records import LoadingHistory
from cdem.running import checkpoint
from cdem.running.bars import progress_bar
from cdem.running.bond_recorder import BondStateRecorder
from cdem.running.energy_states import (
    ENGINE_COLUMNS,
    AtomArrays,
    BondReference,
    EnergySampler,
    SteelTable,
    engine_powers,
)
from cdem.running.engine import Lammps, mpi_any
from cdem.running.measure import Measure
from cdem.running.plugin_build import copy_into
from cdem.running.progress import RunEstimate
from cdem.running.rank_io import RankIO
from cdem.running.stopping import RANK_STOP_SIGNAL, STOP_SIGNALS


def past_stop_fraction(
    rows: list[dict],
    peak_idx: int,
    fraction: float,
    min_peak: float,
    key: str = "stress_Pa",
    travel_key: str | None = None,
    confirm: float = 0.0,
) -> bool:
    """True once ``key`` (stress or force) has fallen below ``fraction`` x peak on the last two rows after the
    peak, and stayed there while ``travel_key`` advanced by ``confirm`` x its travel to the peak (or fell below
    half of that fraction: a specimen that has failed). A local drop that recovers does not end the run.

    ``min_peak`` (same unit) keeps the seating noise at the very start of loading from counting as a peak.
    """
    peak = rows[peak_idx][key]
    if peak <= min_peak or len(rows) - 1 <= peak_idx + 1:
        return False
    below = fraction * peak
    if not (rows[-1][key] < below and rows[-2][key] < below):
        return False
    if confirm <= 0.0 or travel_key is None or (rows[-1][key] < 0.5 * below and rows[-2][key] < 0.5 * below):
        return True
    first = len(rows) - 1  # the first row of this stretch below the fraction
    while first - 1 > peak_idx and rows[first - 1][key] < below:
        first -= 1
    to_peak = abs(rows[peak_idx][travel_key] - rows[0][travel_key])
    return abs(rows[-1][travel_key] - rows[first][travel_key]) >= confirm * to_peak


def standalone_tail(steps: int) -> str:
    """Run commands that make the loading deck runnable by the bare ``lmp`` binary (fixed length)."""
    return (
        "\n# standalone: a fixed number of steps (the runner instead stops at the case's fraction of peak)\n"
        f"variable        nsteps index {steps}\n"
        "run             ${nsteps}\n"
    )


def uses_bond_recorder(case: Case) -> bool:
    """True when the run keeps bond-state tables (bpm concrete: the toolkit's own bond style records itself)."""
    return case.has_concrete and case.bonds.model == "bpm"


def resume_point(io: RankIO, case: Case) -> checkpoint.Checkpoint | None:
    """The newest sound checkpoint of the run folder, with the folder put back to its step (rank 0; every
    rank waits), or None when there is none."""
    found = checkpoint.find(io.out, io.say)
    if not found:
        return None
    ck = found[0]
    if io.rank == 0:
        checkpoint.restore(io.out, ck, RunPaths(io.out).bond_states if uses_bond_recorder(case) else None)
    io.barrier()
    io.say(f"resuming from the checkpoint at step {ck.state['history'][-1]['step']} ({ck.path.name})")
    return ck


class StopRequests:
    """SIGINT, SIGTERM, SIGHUP and SIGUSR1 (what ``cdem.running.stopping`` passes on to the ranks of a job it started)
    ask the loop to stop after its chunk (checkpoint, history, status); a second signal stops at once. Use as
    a context manager around the loading."""

    def __init__(self, nprocs: int):
        self.nprocs = nprocs
        self.signals = 0
        self.old: dict = {}

    def __enter__(self) -> StopRequests:
        def handler(signum, frame):
            self.signals += 1
            if self.signals > 1:
                raise KeyboardInterrupt

        self.old = {sig: signal.signal(sig, handler) for sig in (*STOP_SIGNALS, RANK_STOP_SIGNAL)}
        return self

    def __exit__(self, *exc) -> None:
        for sig, old in self.old.items():
            signal.signal(sig, old)
        self.old = {}

    def requested(self) -> bool:
        """Whether any rank had a signal (collective under MPI)."""
        return mpi_any(self.signals > 0) if self.nprocs > 1 else self.signals > 0


class Watch(Protocol):
    """Looks at the rows after every chunk while the load rises; returns a warning line or None."""

    def check(self, rows: list[dict], peak_idx: int) -> str | None: ...


@dataclass
class Recorders:
    """What samples the engine beside the measure: the bond states (bpm) and the energy budget."""

    states: BondStateRecorder | None = None
    energy: EnergySampler | None = None

    def sample(self, lmp, chunk_done: bool) -> dict:
        """Bond states (kept for the crack modes) and the energy columns of this step's row; the engine's
        chunk-averaged powers exist once a chunk has run (``chunk_done``), zero before."""
        if self.states is None and self.energy is None:
            return {}
        if lmp.nprocs > 1:  # the ghosts' velocities as the owned atoms' now, not half a step old
            lmp.command("cdem_ghosts")
        arrays = AtomArrays(lmp)
        bonds = self.states.record(lmp, lmp.step(), arrays) if self.states is not None else None
        if self.energy is None:
            return {}
        powers = engine_powers(lmp) if chunk_done else dict.fromkeys(ENGINE_COLUMNS, 0.0)
        return {**self.energy.sample(lmp, arrays, bonds), **powers}


class LoadingLoop:
    """One loading of one specimen in one run folder (``io.out``), fresh or from ``resumed``."""

    def __init__(
        self,
        io: RankIO,
        case: Case,
        spec: Specimen,
        plan: LoadingPlan,
        measure: Measure,
        *,
        deck_file: str,
        resumed: checkpoint.Checkpoint | None,
        timestep: float,
        progress: bool,
        watch: Watch,
        stops: StopRequests,
        interrupted_message: Callable[[int], str],
    ):
        self.io, self.case, self.spec, self.plan, self.measure = io, case, spec, plan, measure
        self.paths = RunPaths(io.out)
        self.deck_file = deck_file
        self.resumed = resumed
        self.timestep = timestep  # s, the run's step as first planned (kept in every checkpoint)
        self.progress = progress and io.rank == 0
        self.watch = watch
        self.stops = stops
        self.interrupted_message = interrupted_message
        self.columns = list(measure.columns)
        self.bar = None
        self.occasional_fix = False  # cdem/occasional defined for a resumed run's first chunk
        self.estimate = RunEstimate(
            measure.load_key, measure.expected_peak(), case.loading.stop_fraction, measure.max_steps()
        )

    # ---- the run ------------------------------------------------------------------------------
    def run(self) -> tuple[LoadingHistory, float]:
        """(what the loading measured; its wall time in s, the time before the checkpoint included)."""
        case, plan, measure = self.case, self.plan, self.measure
        earlier = float(self.resumed.state.get("loading_wall_time_s", 0.0)) if self.resumed else 0.0
        t0 = time.time() - earlier
        if self.io.rank == 0:
            copy_into(self.io.out)  # compiled once per source version; the deck loads the folder's copy
        self.io.barrier()
        log = "log.load.lammps" if self.resumed is None else "log.load.resumed.lammps"
        with working_dir(self.io.out), Lammps(log_file=log) as lmp:
            lmp.run_deck(plan.deck, self.deck_file)
            rec = self._recorders(lmp)
            rows = self._first_rows(lmp, rec)
            peak_idx = int(np.argmax([r[measure.load_key] for r in rows]))
            if self.progress:
                # the bar's total is the expected stop (cdem.running.progress), updated after every chunk; on resume
                # it starts where the run is and rates only the steps run since
                self.bar = progress_bar(
                    self.estimate.total(rows, peak_idx),
                    f"{case.meta.name} loading",
                    initial=rows[-1]["step"] - rows[0]["step"],
                )
            reason, steps_done, peak = self._chunks(lmp, rows, rec, t0, peak_idx)
            if self.bar is not None:
                self.bar.total = self.bar.n  # the run is over: 100 %
                self.bar.close()
            self._write_history(rows)  # before the engine closes: nothing measured is lost if it fails then
            if rec.states is not None:
                rec.states.save()
            self._write_frame(lmp, "final")
        self._write_history(rows)
        self.io.say(
            f"loading stopped ({reason}) after {steps_done} steps; peak {peak / measure.scale:.4g} {measure.unit}"
        )
        history = LoadingHistory(
            rows=rows,
            stop_reason=reason,
            timestep_s=self.timestep,
            steps=steps_done,
            n_bearing_bonds=plan.n_bearing_bonds,
            expected_peak=measure.expected_peak(),
        )
        return history, time.time() - t0

    def _recorders(self, lmp) -> Recorders:
        """The bond-state recorder (bpm concrete) and the energy sampler, set up in the engine."""
        case, plan, spec = self.case, self.plan, self.spec
        rec = Recorders()
        if not case.has_concrete:
            return rec
        # the bonds' reference state: the specimen the loading deck reads
        reference = BondReference(plan.data_specimen if plan.data_specimen is not None else spec)
        if uses_bond_recorder(case):  # the toolkit's bond style records modes and energies itself
            rec.states = BondStateRecorder(plan.bond_table, reference, self.io.rank, Path(RunPaths.BOND_STATES))
            lmp.commands(rec.states.commands(), "bond-state recorder")
            if self.resumed is not None:
                rec.states.load_existing()
        if plan.has_energy_budget:
            # bpm/spring/plastic steel is sampled here; bond style cdem tallies its steel itself
            steel = SteelTable(plan.bond_table) if spec.n_steel and case.steel_bond == "bpm" else None
            rec.energy = EnergySampler(
                plan.contact_table, engine_bonds=case.own_bond_style, steel=steel, reference=reference
            )
            lmp.commands(rec.energy.commands(), "energy sampler")
            self.columns = self.columns + rec.energy.all_columns
        return rec

    def _first_rows(self, lmp, rec: Recorders) -> list[dict]:
        """A fresh run: the boundary's start and the row at step 0. A resumed run: the checkpoint's rows,
        the control as it was, and no sample at the checkpoint's step (every setup caps the tangential
        history of sliding contacts at the friction limit, so a second setup there would change the
        trajectory; the bond states come back with the checkpoint, and no dump writes again at that step,
        its files having been cut back to it)."""
        measure = self.measure
        if self.resumed is None:
            measure.start(lmp)
            lmp.command("run 0")
            row = self._row(lmp, None, rec)
            self._note(measure.control(lmp, row))
            rows = [row]
            self._write_frame(lmp, "initial")
            self._write_history(rows)
            return rows
        state = self.resumed.state
        rows = state["history"]
        self._write_history(rows)
        self._delay_dumps(lmp, rows[-1]["step"])
        saved = state.get("measure")
        if saved is None and "servo" in state:  # a checkpoint written before the servo moved into the measure
            saved = {"servo": state["servo"]}
        if saved is not None:
            measure.restore(saved)
        measure.resume(lmp, rows[-1])
        # LAMMPS' fix update/special/bonds (bond style bpm) edits every neighbour list when a bond breaks, the
        # occasional lists of computes included, which after read_restart hold nothing until their compute has
        # run: a break in the resumed run's first chunk wrote through unset memory (a segfault, four resumes in
        # six of the tiny cylinder). The plugin's fix builds them at that chunk's setup (reading positions only)
        lmp.command("fix             cdem_occasional all cdem/occasional")
        self.occasional_fix = True
        return rows

    def _chunks(self, lmp, rows: list[dict], rec: Recorders, t0: float, peak_idx: int) -> tuple[str, int, float]:
        """Run chunks from ``rows`` (the highest load at ``peak_idx``) until the stop criterion or the travel
        limit: (stop reason, steps, peak load)."""
        case, plan, measure = self.case, self.plan, self.measure
        key, chunk = measure.load_key, plan.chunk
        peak = rows[peak_idx][key]
        steps_done = rows[-1]["step"] - rows[0]["step"]
        max_steps, min_peak = measure.max_steps(), measure.min_peak()
        while steps_done < max_steps:
            # every chunk sets up again ('pre yes'): skipping it ('pre no') let a 2-rank run of the tiny
            # cylinder fail at 42 % of its strength (measured) and a run after write_restart abort; the
            # setup costs no measurable time at these chunk lengths
            lmp.command(f"run {chunk} pre yes post no")
            steps_done += chunk
            stop = self.stops.requested()
            if stop and steps_done < plan.hold_steps:
                raise RunInterrupted(
                    f"interrupted during the settling hold at step {lmp.step()}, before loading: no "
                    f"checkpoint (a resumed deck starts after the hold); run the case again"
                )
            every = case.output.checkpoint_every
            # checkpoints from the end of the hold on (the resumed deck has the loading's damping, not the hold's)
            due = stop or (bool(every) and lmp.step() % every < chunk and steps_done >= plan.hold_steps)
            if due:
                # the restart file is written before anything samples the state: compute pair/local (the energy
                # sampler) calls pair granular's single(), which caps the tangential history of sliding contacts
                # in the neighbour list, and write_restart copies that list into the atoms (fix NEIGH_HISTORY),
                # so after sampling it would carry the change into the run; without a checkpoint the next setup
                # discards it
                self._write_restart(lmp, lmp.step())
            if plan.after_hold and steps_done == plan.hold_steps:
                for line in plan.after_hold:  # the hold is over: the loading's damping from here on
                    lmp.command(line)
            row = self._row(lmp, rows[-1], rec)
            if self.occasional_fix:  # the samples have run every compute: their lists are filled from here on
                lmp.command("unfix           cdem_occasional")
                self.occasional_fix = False
            self._note(measure.control(lmp, row))
            rows.append(row)
            self._append_history(row)
            if row[key] > peak:
                peak, peak_idx = row[key], len(rows) - 1
                self._write_frame(lmp, "peak")  # the highest load so far (replaced until the peak is passed)
            self._watch(rows, peak_idx, peak)
            if measure.stop_fraction_applies(rows) and past_stop_fraction(
                rows,
                peak_idx,
                case.loading.stop_fraction,
                min_peak,
                key,
                measure.travel_key,
                case.loading.stop_confirm_travel,
            ):
                return "stop_fraction", steps_done, peak
            own = measure.stop_reason(row, rows)
            if own is not None:
                return own, steps_done, peak
            if due:
                self._checkpoint(rows, time.time() - t0, rec)
            if stop:
                raise RunInterrupted(self.interrupted_message(row["step"]), step=row["step"])
        return measure.limit_reason, steps_done, peak

    def _row(self, lmp, prev: dict | None, rec: Recorders) -> dict:
        row = self.measure.row(lmp, prev)
        row.update(rec.sample(lmp, chunk_done=prev is not None))
        return row

    def _note(self, line: str | None) -> None:
        if line:
            (self.bar.write if self.bar is not None else self.io.say)(line)

    def _watch(self, rows: list[dict], peak_idx: int, peak: float) -> None:
        """The quasi-static watch's warning, and the progress bar's step."""
        warning = self.watch.check(rows, peak_idx)
        if warning and self.io.rank == 0:
            self._note(warning)
        if self.bar is not None:
            self.bar.total = self.estimate.total(rows, peak_idx)
            self.bar.update(self.plan.chunk)
            self.bar.set_postfix_str(self.measure.postfix(rows[-1], peak))

    # ---- files --------------------------------------------------------------------------------
    @staticmethod
    def as_written(row: dict) -> dict:
        """The row as history.csv holds it (floats to 10 significant digits), as the report reads it back."""
        return {k: float(f"{v:.10g}") if isinstance(v, float) else v for k, v in row.items()}

    def _history_line(self, row: dict) -> str:
        return ",".join(f"{row[c]:.10g}" if isinstance(row[c], float) else str(row[c]) for c in self.columns) + "\n"

    def _write_history(self, rows: list[dict]) -> None:
        """history.csv with the rows so far (atomically), to which every chunk then appends its row."""
        self.io.write(RunPaths.HISTORY, ",".join(self.columns) + "\n" + "".join(self._history_line(r) for r in rows))

    def _append_history(self, row: dict) -> None:
        """One row appended to history.csv in one write (a crash keeps every finished chunk's row)."""
        if self.io.rank == 0:
            fd = os.open(self.paths.history, os.O_WRONLY | os.O_APPEND)
            try:
                os.write(fd, self._history_line(row).encode("ascii"))
            finally:
                os.close(fd)

    def _write_frame(self, lmp, label: str) -> None:
        """dumps/atoms.<label>.dump (and with softening bonds dumps/damage.<label>.dump, their damage), written by
        the engine's rank 0 under a temporary name, then renamed."""
        names = [("atoms", f"custom {{}} {FRAME_COLUMNS}")]
        if self.case.bonds is not None and self.case.bonds.model == "cohesive":
            names.append(
                (
                    "damage",
                    "local {} c_bond_pairs[1] c_bond_pairs[2] c_bond_damage "
                    "modify colname 1 id1 colname 2 id2 colname 3 damage",
                )
            )
        for name, style in names:
            tmp = f"{RunPaths.DUMPS}/{name}.{label}.dump.tmp"
            lmp.command(f"write_dump all {style.format(tmp)}")
            if self.io.rank == 0:  # complete when the collective command returns
                os.replace(tmp, f"{RunPaths.DUMPS}/{name}.{label}.dump")

    def _write_restart(self, lmp, step: int) -> None:
        """The engine's restart file of ``step`` into a fresh hidden checkpoint folder (collective)."""
        if self.io.rank == 0:
            checkpoint.begin(self.io.out, step)
        self.io.barrier()
        lmp.command(f"write_restart {checkpoint.FOLDER}/.step{step:010d}.tmp/{checkpoint.RESTART}")

    def _checkpoint(self, rows: list[dict], elapsed: float, rec: Recorders) -> None:
        """Complete checkpoint/step<N>/ begun by ``_write_restart``: the loop's state, the bond states and
        the appended files' sizes; the last two checkpoints are kept."""
        if rec.states is not None:
            rec.states.save()  # every rank's table, before rank 0 copies them
        self.io.barrier()
        if self.io.rank == 0:
            step = rows[-1]["step"]
            state = {
                "history": rows,
                "loading_wall_time_s": elapsed,
                "timestep_s": self.timestep,
                "chunk_steps": self.plan.chunk,
                "measure": self.measure.state(),
            }
            tmp = self.io.out / checkpoint.FOLDER / f".step{step:010d}.tmp"
            checkpoint.finish(self.io.out, tmp, step, state, self.paths.bond_states if rec.states is not None else None)
        self.io.barrier()

    def _delay_dumps(self, lmp, step: int) -> None:
        """On resume: no dump writes again at the checkpoint step (the first chunk's setup would write an
        empty break record and frames with setup forces there)."""
        for line in self.plan.deck.split("\n"):
            words = line.split()
            if len(words) > 1 and words[0] == "dump":
                lmp.command(f"dump_modify {words[1]} delay {step + 1}", "resume")
