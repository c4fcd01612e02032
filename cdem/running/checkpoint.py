"""Checkpoints of the loading stage: ``checkpoint/step<N>/`` holds the engine's restart file, the
runner's state (``state.json``: every history row so far, the servo, the wall time) and what the
run had written of its append-only files at that step (their sizes), plus the bond-state tables.

A checkpoint appears whole or not at all: it is written into a hidden folder and renamed. The last
``KEEP`` are kept. ``state.json`` records the restart file's size and SHA-256, so a truncated or
corrupt checkpoint is recognised before the engine reads it, and the previous one is used instead.
Resuming puts the run folder back to the checkpoint's step: the history is rewritten from the
saved rows and the break records are cut back to their size at that step, so that breaks recorded
between the checkpoint and the interruption are not listed twice.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import shutil
from dataclasses import dataclass
from pathlib import Path

from cdem.bounded import read_json
from cdem.errors import CdemError
from cdem.io import write_text

KEEP = 2
FOLDER = "checkpoint"
RESTART = "load.restart"
STATE = "state.json"
# files the engine appends to during loading; a resume cuts them back to their size at the checkpoint
APPENDED = ("broken_bonds.dump", "broken_steel_bonds.dump")
_NAME = re.compile(r"step(\d{10})")


@dataclass
class Checkpoint:
    step: int
    path: Path
    state: dict

    @property
    def restart(self) -> str:
        """The restart file relative to the run folder (as the deck reads it)."""
        return f"{FOLDER}/{self.path.name}/{RESTART}"


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _validate(path: Path) -> dict:
    """The checkpoint's state, or ValueError saying what is wrong with it."""
    try:
        state = read_json(path / STATE, path)  # bounded: a regular file of this checkpoint's own
    except CdemError as exc:
        raise ValueError(f"{path / STATE} is unreadable ({str(exc).splitlines()[0]})") from None
    if not isinstance(state, dict) or not isinstance(state.get("history"), list) or not state["history"]:
        raise ValueError(f"{path / STATE} has no history rows")
    restart = path / RESTART
    if not restart.exists():
        raise ValueError(f"{restart} is missing")
    if restart.is_symlink() or not restart.is_file():
        raise ValueError(f"{restart} is not a regular file of the checkpoint's own")
    if restart.stat().st_size != state.get("restart_bytes") or _sha256(restart) != state.get("restart_sha256"):
        raise ValueError(f"{restart} does not match its record (truncated or changed)")
    return state


def find(out: Path, echo=None) -> list[Checkpoint]:
    """The run folder's valid checkpoints, newest first; each corrupt one is reported through ``echo``."""
    folder = out / FOLDER
    if not folder.is_dir():
        return []
    found = []
    for path in sorted(folder.iterdir(), reverse=True):
        m = _NAME.fullmatch(path.name)
        if not m or not path.is_dir():
            continue
        try:
            found.append(Checkpoint(int(m.group(1)), path, _validate(path)))
        except ValueError as exc:
            if echo:
                echo(f"checkpoint {path.name} is not usable: {exc}; falling back to an earlier one")
    return found


def begin(out: Path, step: int) -> Path:
    """A fresh hidden folder for the checkpoint of ``step`` (the engine writes its restart file there)."""
    tmp = out / FOLDER / f".step{step:010d}.tmp"
    if tmp.exists():
        shutil.rmtree(tmp)
    tmp.mkdir(parents=True)
    return tmp


def finish(out: Path, tmp: Path, step: int, state: dict, bond_states: Path | None) -> None:
    """Complete a checkpoint begun with ``begin`` (rank 0, after the engine wrote the restart file):
    record the sizes of the appended files, copy the bond states, write the state, rename, prune."""
    restart = tmp / RESTART
    state = dict(
        state,
        step=step,
        restart_bytes=restart.stat().st_size,
        restart_sha256=_sha256(restart),
        appended_bytes={name: (out / name).stat().st_size for name in APPENDED if (out / name).exists()},
    )
    if bond_states is not None and bond_states.is_dir():
        for f in bond_states.glob("rank*.npz"):
            shutil.copyfile(f, tmp / f.name)
    write_text(tmp / STATE, json.dumps(state))  # Python's JSON keeps NaN rows as they were
    final = out / FOLDER / f"step{step:010d}"
    if final.exists():
        shutil.rmtree(final)
    os.replace(tmp, final)
    for old in find(out)[KEEP:]:
        shutil.rmtree(old.path, ignore_errors=True)


def restore(out: Path, ck: Checkpoint, bond_states: Path | None) -> None:
    """Put the run folder back to the checkpoint's step (rank 0, before the engine starts)."""
    sizes = ck.state.get("appended_bytes", {})
    for name in APPENDED:
        path = out / name
        if not path.exists():
            continue
        keep = sizes.get(name, 0)
        with open(path, "r+b") as fh:
            fh.truncate(keep)
    if bond_states is not None:
        bond_states.mkdir(parents=True, exist_ok=True)
        for f in bond_states.glob("rank*.npz"):
            f.unlink()
        for f in ck.path.glob("rank*.npz"):
            shutil.copyfile(f, bond_states / f.name)
