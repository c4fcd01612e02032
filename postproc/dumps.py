"""Streaming readers of LAMMPS (and LIGGGHTS) text dumps, one frame at a time.

Atom dumps (``dump custom`` / ``write_dump``: ``ITEM: ATOMS col ...``) and local dumps (``dump local``:
``ITEM: ENTRIES col ...``) share one layout; a file may hold any number of frames and the number of
rows may change from frame to frame. A run folder's frames are the files under ``dumps/``:
``atoms.initial.dump`` (start of loading), ``atoms.<step>.dump`` (every ``output.dump_every`` steps),
``atoms.peak.dump`` (the state at the highest load) and ``atoms.final.dump``.
"""

from __future__ import annotations

import re
import warnings
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from cdem.bounded import ATOM_ID_LIMIT, FRAME_VALUES_LIMIT, Lines, check_file, open_text
from cdem.errors import RunFolderError


@dataclass
class Frame:
    """One dump frame: its step, box bounds (3, 2) in m and one row per atom or entry."""

    step: int
    box: np.ndarray
    data: pd.DataFrame
    path: Path
    label: str = ""  # 'initial', 'peak', 'final' or '' for a periodic frame


INT_COLUMNS = ("id", "type", "id1", "id2", "step", "c_bonds_per_atom", "c_contacts", "mol")
BLOCK = 65536  # rows parsed at once
_ITEMS_OF_ONE_LINE = ("UNITS", "TIME")  # optional items of LAMMPS' dump_modify (units yes, time yes)


def _rows(src: Lines, n: int, cols: list[str]) -> np.ndarray:
    """The ``n`` rows after an ATOMS or ENTRIES item, parsed a block at a time into one (n, cols) array."""
    out = np.empty((n, len(cols)))
    done = 0
    while done < n:
        first = src.number + 1
        block = src.block(min(BLOCK, n - done))
        ended = len(block) < min(BLOCK, n - done)
        item = next((k for k, line in enumerate(block) if line.startswith("ITEM:")), None)
        if item is not None or ended:
            got = done + (item if item is not None else len(block))
            raise src.error(
                f"the frame ends after {got:,} of the {n:,} rows its NUMBER OF item gives "
                "(a cut or corrupt dump file?)",
                first + (item if item is not None else len(block)) - 1,
            )
        widths = [len(line.split()) for line in block]
        bad = next((k for k, w in enumerate(widths) if w != len(cols)), None)
        if bad is not None:
            raise src.error(f"a row of {widths[bad]} values under {len(cols)} columns", first + bad)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # numpy warns of text it cannot read: the size check says it
            values = np.fromstring("".join(block), sep=" ")  # the C text parser (rows end in newlines)
        if values.size != len(block) * len(cols):
            k = next((k for k, line in enumerate(block) if not _numbers(line)), 0)
            raise src.error(f"a row holds something that is not a number: {block[k].strip()[:60]!r}", first + k)
        arr = values.reshape(len(block), len(cols))
        nonfinite = ~np.isfinite(arr)
        if nonfinite.any():
            i, j = np.argwhere(nonfinite)[0]
            raise src.error(f"{cols[j]} is {arr[i, j]} (every value of a frame must be finite)", first + int(i))
        out[done : done + len(block)] = arr
        done += len(block)
    return out


def _numbers(line: str) -> bool:
    try:
        [float(v) for v in line.split()]
    except ValueError:
        return False
    return True


def _table(arr: np.ndarray, cols: list[str], src: Lines, first: int, atoms: bool) -> pd.DataFrame:
    """The frame's rows as a table: whole-number columns as int64, ids within 1..ATOM_ID_LIMIT, an atom
    frame's ids unique (built in one go: a local dump has a frame per chunk)."""
    data: dict[str, np.ndarray] = {}
    for j, c in enumerate(cols):
        v = arr[:, j]
        if c in INT_COLUMNS:
            frac = np.flatnonzero(v != np.round(v))
            if len(frac):
                raise src.error(f"{c} is {v[frac[0]]:g}, not a whole number", first + int(frac[0]))
            v = v.astype(np.int64)
            if c in ("id", "id1", "id2"):
                out = np.flatnonzero((v < 1) | (v > ATOM_ID_LIMIT))
                if len(out):
                    raise src.error(f"{c} {v[out[0]]} outside 1..{ATOM_ID_LIMIT:,}", first + int(out[0]))
        data[c] = v
    if atoms:
        if "id" not in data:
            raise src.error("an ATOMS item without an id column", first - 1)
        v = data["id"]
        _, at = np.unique(v, return_index=True)
        if len(at) != len(v):
            dup = int(np.setdiff1d(np.arange(len(v)), at)[0])
            raise src.error(f"atom id {v[dup]} repeats (every atom appears once in a frame)", first + dup)
    return pd.DataFrame(data, copy=False)


def _box(src: Lines) -> np.ndarray:
    box = np.zeros((3, 2))
    for k in range(3):
        line = src.next()
        try:
            lo, hi = (float(v) for v in (line or "").split()[:2])
        except ValueError:
            raise src.error(f"box bounds {(line or '').strip()[:60]!r} are not two numbers") from None
        if not (np.isfinite(lo) and np.isfinite(hi) and lo <= hi):
            raise src.error("box bounds must be finite, lo <= hi")
        box[k] = (lo, hi)
    return box


def _int_line(src: Lines, what: str) -> int:
    line = src.next()
    try:
        v = int((line or "").split()[0])
    except (ValueError, IndexError):
        raise src.error(f"{what} {(line or '').strip()[:40]!r} is not a whole number") from None
    if v < 0:
        raise src.error(f"{what} {v} is negative")
    return v


def _frames(src: Lines, path: Path, label: str, size: int) -> Iterator[Frame]:
    step, n, box = None, None, np.zeros((3, 2))
    while (line := src.next_content()) is not None:
        if not line.startswith("ITEM:"):
            raise src.error(
                f"{line.strip()[:40]!r} where an ITEM: line was expected (more rows than the frame's "
                "NUMBER OF item gives?)"
            )
        item = line[5:].strip()
        if item.startswith("TIMESTEP"):
            if step is not None:
                raise src.error("a frame without its rows (ITEM: TIMESTEP twice)")
            step = _int_line(src, "step")
        elif item.startswith("NUMBER OF"):
            n = _int_line(src, "the number of rows")
        elif item.startswith("BOX BOUNDS"):
            box = _box(src)
        elif item.split()[0] in _ITEMS_OF_ONE_LINE:
            src.next()
        elif item.startswith("ATOMS") or item.startswith("ENTRIES"):
            cols = item.split()[1:]
            if step is None or n is None:
                raise src.error("a frame without ITEM: TIMESTEP or ITEM: NUMBER OF before its rows")
            if len(set(cols)) != len(cols) or not cols:
                raise src.error("the frame's columns are empty or repeat a name")
            if n * len(cols) > FRAME_VALUES_LIMIT or n * len(cols) * 2 > size:
                raise src.error(
                    f"{n:,} rows of {len(cols)} columns: more than the file holds or the "
                    f"{FRAME_VALUES_LIMIT:,} values a frame may hold"
                )
            first = src.number + 1
            df = _table(_rows(src, n, cols), cols, src, first, item.startswith("ATOMS"))
            after = src.next_content()  # more rows than the header says?
            if after is not None:
                if not after.startswith("ITEM:"):
                    raise src.error(f"the frame holds more rows than the {n:,} its NUMBER OF item gives")
                src.push_back(after)
            yield Frame(step=step, box=box, data=df, path=path, label=label)
            step, n = None, None
        else:
            raise src.error(f"unknown item {line.strip()[:40]!r}")
    if step is not None:
        raise src.error("the file ends in the middle of a frame (a cut dump file?)")


def iter_frames(path: str | Path, label: str = "", root: str | Path | None = None) -> Iterator[Frame]:
    """Yield the frames of one dump file in order, reading only one frame into memory at a time. The file
    is read through ``cdem.bounded`` (a regular file within its limits; a link only inside ``root``) and
    checked frame by frame: rows against the frame's count, every value finite, whole numbers where ids,
    types and steps are, unique atom ids; errors name the file and the line."""
    path = Path(path)
    if not path.exists() and not path.is_symlink():
        raise RunFolderError(f"{path}: no such dump file")
    size = check_file(path, "dump", root)
    with open_text(path, "dump", root) as fh:
        yield from _frames(Lines(fh, path), path, label, size)


def read_frame(path: str | Path, label: str = "", root: str | Path | None = None) -> Frame:
    """The first frame of a dump file."""
    for f in iter_frames(path, label, root):
        return f
    raise RunFolderError(f"{path}: no frame in the file")


_PERIODIC = re.compile(r"atoms\.(\d+)\.dump$")


@dataclass(frozen=True)
class FrameRef:
    """Where a frame is: its step, label and file (the frame is read only when asked)."""

    step: int
    label: str
    path: Path
    root: Path | None = None  # the run folder (a link may not lead out of it)

    def read(self) -> Frame:
        return read_frame(self.path, self.label, self.root)


def frame_index(folder: str | Path) -> list[FrameRef]:
    """All atom frames of a run folder, sorted by step (the labelled initial/peak/final frames included)."""
    d = Path(folder) / "dumps"
    if not d.is_dir():
        raise RunFolderError(f"{d}: no dumps folder (is this a run folder?)")
    refs: list[FrameRef] = []
    for p in d.glob("atoms.*.dump"):
        m = _PERIODIC.search(p.name)
        label = "" if m else p.name.split(".")[1]
        step = int(m.group(1)) if m else _first_step(p, Path(folder))
        refs.append(FrameRef(step, label, p, Path(folder)))
    # a periodic frame at the step of a labelled one is the same state: keep the labelled one
    labelled = {r.step for r in refs if r.label}
    refs = [r for r in refs if r.label or r.step not in labelled]
    order = {"initial": 0, "": 1, "peak": 2, "final": 3}
    return sorted(refs, key=lambda r: (r.step, order.get(r.label, 1)))


def _first_step(path: Path, root: Path) -> int:
    """The step of a labelled frame, from its first lines."""
    with open_text(path, "dump", root) as fh:
        src = Lines(fh, path)
        line = src.next_content()
        if line is None or not line.startswith("ITEM: TIMESTEP"):
            raise RunFolderError(f"{path}: not a dump file (it does not begin with ITEM: TIMESTEP)")
        return _int_line(src, "step")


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
