"""Streaming readers of LAMMPS (and LIGGGHTS) text dumps, one frame at a time.

Atom dumps (``dump custom`` / ``write_dump``: ``ITEM: ATOMS col ...``) and local dumps (``dump local``:
``ITEM: ENTRIES col ...``) share one layout; a file may hold any number of frames and the number of
rows may change from frame to frame. A run folder's frames are the files under ``dumps/``:
``atoms.initial.dump`` (start of loading), ``atoms.<step>.dump`` (every ``output.dump_every`` steps),
``atoms.peak.dump`` (the state at the highest load) and ``atoms.final.dump``.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path
from typing import Iterator

import numpy as np
import pandas as pd

from cdem.errors import RunFolderError


@dataclass
class Frame:
    """One dump frame: its step, box bounds (3, 2) in m and one row per atom or entry."""

    step: int
    box: np.ndarray
    data: pd.DataFrame
    path: Path
    label: str = ""  # 'initial', 'peak', 'final' or '' for a periodic frame


def _lines_to_array(lines: list[str], n_cols: int) -> np.ndarray:
    if not lines:
        return np.empty((0, n_cols))
    values = np.fromstring("".join(lines), sep=" ")  # the C text parser (rows end in newlines)
    if values.size != len(lines) * n_cols:
        raise RunFolderError(f"ragged dump rows ({values.size} values for {len(lines)} rows of {n_cols} columns)")
    return values.reshape(len(lines), n_cols)


def iter_frames(path: str | Path, label: str = "") -> Iterator[Frame]:
    """Yield the frames of one dump file in order, reading only one frame into memory at a time."""
    path = Path(path)
    if not path.exists():
        raise RunFolderError(f"{path}: no such dump file")
    try:
        with path.open(encoding="utf-8") as fh:
            step, n, box = None, 0, np.zeros((3, 2))
            for line in fh:
                if not line.startswith("ITEM:"):
                    continue
                item = line[5:].strip()
                if item.startswith("TIMESTEP"):
                    step = int(next(fh).split()[0])
                elif item.startswith("NUMBER OF"):
                    n = int(next(fh).split()[0])
                elif item.startswith("BOX BOUNDS"):
                    box = np.array([[float(v) for v in next(fh).split()[:2]] for _ in range(3)])
                elif item.startswith("ATOMS") or item.startswith("ENTRIES"):
                    cols = item.split()[1:]
                    rows = [next(fh) for _ in range(n)]
                    arr = _lines_to_array(rows, len(cols))
                    df = pd.DataFrame(arr, columns=cols)
                    for c in ("id", "type", "id1", "id2", "step", "c_bonds_per_atom", "c_contacts"):
                        if c in df:
                            df[c] = df[c].astype(np.int64)
                    if step is None:
                        raise RunFolderError(f"{path}: frame without ITEM: TIMESTEP")
                    yield Frame(step=step, box=box, data=df, path=path, label=label)
                    step = None
    except StopIteration:
        raise RunFolderError(f"{path}: corrupt dump file (it ends in the middle of a frame); rerun or delete it") from None
    except (ValueError, IndexError, UnicodeDecodeError) as exc:
        raise RunFolderError(f"{path}: corrupt dump file ({type(exc).__name__}: {exc}); rerun or delete it") from None
    except RunFolderError as exc:
        if str(path) in str(exc):
            raise
        raise RunFolderError(f"{path}: corrupt dump file ({exc}); rerun or delete it") from None


def read_frame(path: str | Path, label: str = "") -> Frame:
    """The first frame of a dump file."""
    for f in iter_frames(path, label):
        return f
    raise RunFolderError(f"{path}: no frame in the file")


_PERIODIC = re.compile(r"atoms\.(\d+)\.dump$")


@dataclass(frozen=True)
class FrameRef:
    """Where a frame is: its step, label and file (the frame is read only when asked)."""

    step: int
    label: str
    path: Path

    def read(self) -> Frame:
        return read_frame(self.path, self.label)


def frame_index(folder: str | Path) -> list[FrameRef]:
    """All atom frames of a run folder, sorted by step (the labelled initial/peak/final frames included)."""
    d = Path(folder) / "dumps"
    if not d.is_dir():
        raise RunFolderError(f"{d}: no dumps folder (is this a run folder?)")
    refs: list[FrameRef] = []
    for p in d.glob("atoms.*.dump"):
        m = _PERIODIC.search(p.name)
        label = "" if m else p.name.split(".")[1]
        step = int(m.group(1)) if m else _first_step(p)
        refs.append(FrameRef(step, label, p))
    # a periodic frame at the step of a labelled one is the same state: keep the labelled one
    labelled = {r.step for r in refs if r.label}
    refs = [r for r in refs if r.label or r.step not in labelled]
    order = {"initial": 0, "": 1, "peak": 2, "final": 3}
    return sorted(refs, key=lambda r: (r.step, order.get(r.label, 1)))


def _first_step(path: Path) -> int:
    with path.open() as fh:
        for line in fh:
            if line.startswith("ITEM: TIMESTEP"):
                return int(next(fh).split()[0])
    raise RunFolderError(f"{path}: no ITEM: TIMESTEP")


def select_frames(refs: list[FrameRef], states: list[str] | str) -> list[FrameRef]:
    """Frames for states named 'initial', 'peak', 'final'/'end' or a step number (the nearest frame)."""
    if isinstance(states, str):
        states = [s.strip() for s in states.split(",") if s.strip()]
    out = []
    for s in states:
        key = "final" if s == "end" else s
        labelled = [r for r in refs if r.label == key]
        if labelled:
            out.append(labelled[0])
        elif key.isdigit():
            out.append(min(refs, key=lambda r: abs(r.step - int(key))))
        else:
            have = sorted({r.label for r in refs if r.label})
            raise RunFolderError(f"no frame for state {s!r} (have: {', '.join(have + ['<step>'])})")
    return out
