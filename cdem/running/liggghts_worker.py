"""The child process that runs a LIGGGHTS stage: ``python -m cdem.running.liggghts_worker PLAN.json``.

It runs in the stage's folder. Before each deck command it records the line in
``liggghts.progress.json``, so that when LIGGGHTS aborts the parent can name it. After the deck it
runs the hold loop: chunks of ``check_every`` steps until the top platen's servo force has been
within ``tolerance`` of ``target_force`` for ``window`` checks in a row (or ``max_steps``). Then it
gathers the assembly and writes ``out`` (.npz: id, x, radius, density, type, all float64/int32 as the
engine holds them) and ``liggghts.json``. Its own errors are printed as ``CDEM-ERROR: ...``.
Only this module touches LIGGGHTS; it never loads the toolkit's LAMMPS (another MPI library).
"""

from __future__ import annotations

import io
import os
import sys
import time
from pathlib import Path

import numpy as np

from cdem.bounded import read_json, read_text
from cdem.errors import CdemError
from cdem.generator.deck_guard import check_command
from cdem.generator.deck_guard import deck_commands as guarded_commands
from cdem.io import write_bytes, write_json
from cdem.running.liggghts import (
    PROGRESS_FILE,
    Liggghts,
    mpi_finalize,
    unbuffered_stdout,
    worker_rank,
)


class StageFailed(Exception):
    pass


def deck_commands(text: str, name: str = "deck") -> list[tuple[int, str]]:
    """(line number, command) of every command, blanks collapsed, '&' joined; every line checked by
    ``cdem.generator.deck_guard`` (printable ASCII, commands the toolkit's LIGGGHTS decks use) before any runs."""
    return guarded_commands(text, "LIGGGHTS", name)


def run(plan: dict) -> dict:
    """Run the deck, then the servo hold until the platen force stays within tolerance of the target; write
    the assembly (``plan["out"]``, npz) and liggghts.json; returns the result."""
    rank = worker_rank()
    t0 = time.time()
    lmp = Liggghts(["-log", plan.get("log", "log.liggghts"), "-echo", "none"])
    deck_file = plan["deck"]
    for number, command in deck_commands(read_text(deck_file, "text"), deck_file):
        if rank == 0:
            write_json(PROGRESS_FILE, {"deck": deck_file, "line": number, "command": command})
        lmp.command(command)
    if rank == 0:
        write_json(PROGRESS_FILE, {"deck": deck_file, "stage": "hold"})
    t_deck = time.time() - t0
    n_want = plan.get("n_particles")
    n = lmp.natoms()
    if n_want is not None and n != n_want:
        raise StageFailed(
            f"inserted {n} of {n_want} particles: the insertion volume is too full "
            "(lower packing.liggghts.insertion_fraction)"
        )
    hold = plan.get("target_force") is not None
    t1 = time.time()
    history, steps, converged = _hold(lmp, plan, rank) if hold else ([], 0, True)
    t_hold = time.time() - t1
    result = {
        "n_particles": int(n),
        "converged": bool(converged),
        "hold_steps": steps,
        "platen_z_m": lmp.fix_vector(plan["servo_fix"], 8) if hold else None,
        "final_force_N": history[-1]["force_N"] if history else None,
        "final_ratio": history[-1]["ratio"] if history else None,
        "target_force_N": plan.get("target_force"),
        "tolerance": plan.get("tolerance"),
        "deck_wall_time_s": t_deck,
        "hold_wall_time_s": t_hold,
        "wall_time_s": time.time() - t0,
        "ranks": int(os.environ.get("OMPI_COMM_WORLD_SIZE", "1")),
        "atom_steps_per_s": n * steps / t_hold if t_hold > 0 and steps else None,
        "history": history,
        "token": plan.get("token"),
    }
    _write_assembly(lmp, plan["out"], rank)
    if rank == 0:
        write_json("liggghts.json", result)
    lmp.close()
    return result


def _hold(lmp, plan: dict, rank: int) -> tuple[list[dict], int, bool]:
    """The servo hold in chunks of check_every steps: (force history, steps, converged), converged once the
    platen force (N) has stayed within tolerance of the target for ``window`` checks in a row."""
    history = []
    steps, inside = 0, 0
    while steps < plan["max_steps"]:
        command = f"run {int(plan['check_every'])}"
        check_command(command, "LIGGGHTS", "hold loop")
        lmp.command(command)
        steps += plan["check_every"]
        force = lmp.fix_scalar(plan["force_fix"])  # N, +z: the particles push the platen up
        ratio = force / plan["target_force"]
        history.append({"step": steps, "force_N": force, "ratio": ratio})
        inside = inside + 1 if abs(ratio - 1.0) <= plan["tolerance"] else 0
        if rank == 0:
            write_json("liggghts.status.json", {"step": steps, "max_steps": plan["max_steps"], "ratio": ratio})
        if inside >= plan["window"]:
            return history, steps, True
    return history, steps, False


def _write_assembly(lmp, out: str, rank: int) -> None:
    """The packed particles (id, x, radius, density, type) gathered to rank 0 and written as npz."""
    ids = lmp.gather("id", 1, integer=True)
    x = lmp.gather("x", 3)
    radius = lmp.gather("radius", 1)
    density = lmp.gather("density", 1)
    types = lmp.gather("type", 1, integer=True)
    if rank == 0:
        buffer = io.BytesIO()
        np.savez(buffer, id=ids, x=x, radius=radius, density=density, type=types)
        write_bytes(out, buffer.getvalue())


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    plan = read_json(Path(argv[0]))  # bounded: the plan the toolkit wrote
    unbuffered_stdout()
    code = 0
    try:
        run(plan)
    except (StageFailed, CdemError) as exc:
        print("CDEM-ERROR: " + " / ".join(str(exc).splitlines()), flush=True)
        code = 3
    finally:
        if "OMPI_COMM_WORLD_SIZE" in os.environ:
            mpi_finalize()
    return code


if __name__ == "__main__":
    sys.exit(main())
