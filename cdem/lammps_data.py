"""LAMMPS data files (``specimen/specimen.data``: the bonded specimen the loading reads), read line by line
through ``cdem.bounded`` and checked whole before anything uses them.

A data file is complete when its header's counts match its sections: as many ``Atoms`` rows as ``atoms``
(and ``Velocities`` rows, where there are any), as many ``Bonds`` rows as ``bonds``, as many ``Masses`` as
``atom types``. The atom ids are unique whole numbers from 1 to ``cdem.bounded.ATOM_ID_LIMIT``, every
number is finite, diameters and densities are positive, types lie within the header's, and every bond joins
two different atoms of the file. Anything else is a one-line ``RunFolderError`` naming the file and line.
"""

from __future__ import annotations

import os
import re
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from cdem.bounded import ATOM_ID_LIMIT, Lines, open_text
from cdem.errors import RunFolderError

# sections a data file may hold (LAMMPS' read_data), and the header count their rows must match (None: not checked)
SECTIONS = {
    "Atoms": "atoms",
    "Velocities": "atoms",
    "Bonds": "bonds",
    "Masses": "atom types",
    "Bond Coeffs": "bond types",
    "Pair Coeffs": "atom types",
    "Angles": "angles",
    "Dihedrals": "dihedrals",
    "Impropers": "impropers",
    "PairIJ Coeffs": None,
    "Angle Coeffs": None,
    "Dihedral Coeffs": None,
    "Improper Coeffs": None,
    "Ellipsoids": None,
    "Lines": None,
    "Triangles": None,
    "Bodies": None,
}
_COUNT = re.compile(
    r"^\s*(\d+)\s+(atoms|bonds|angles|dihedrals|impropers|atom types|bond types|angle types|"
    r"dihedral types|improper types|extra bond per atom|extra special per atom|extra angle per atom)\s*$"
)
_BOX = re.compile(r"^\s*(\S+)\s+(\S+)\s+(xlo xhi|ylo yhi|zlo zhi)\s*$")
BLOCK = 65536  # lines parsed at once


@dataclass
class DataFile:
    """A checked data file: header counts, box (3, 2), the atom style named after ``Atoms #``, each section's
    rows as a float array (``sections['Atoms']``: id mol type diameter density x y z ... for bpm/sphere) and
    the line each section's first row is on."""

    path: Path
    counts: dict[str, int]
    box: np.ndarray
    atom_style: str = ""
    sections: dict[str, np.ndarray] = field(default_factory=dict)
    first_line: dict[str, int] = field(default_factory=dict)

    @property
    def atoms(self) -> np.ndarray:
        return self.sections.get("Atoms", np.empty((0, 8)))

    @property
    def bonds(self) -> np.ndarray:
        """(m, 4) int64: bond id, type, atom a, atom b."""
        b = self.sections.get("Bonds")
        return np.empty((0, 4), dtype=np.int64) if b is None else b.astype(np.int64)


def _parse_block(lines: list[str], first: int, src: Lines, what: str) -> np.ndarray:
    widths = [len(line.split()) for line in lines]
    if len(set(widths)) > 1:
        i = next(k for k, w in enumerate(widths) if w != widths[0])
        raise src.error(
            f"{what} row with {widths[i]} values where the rows above have {widths[0]} (a cut or corrupt file?)",
            first + i,
        )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # numpy warns of text it cannot read: the size check says it
        values = np.fromstring("".join(lines), sep=" ")
    if values.size != len(lines) * widths[0]:
        for k, line in enumerate(lines):
            try:
                [float(v) for v in line.split()]
            except ValueError:
                raise src.error(
                    f"{what} row holds something that is not a number: {line.strip()[:60]!r}", first + k
                ) from None
        raise src.error(f"{what} rows could not be read as numbers", first)
    arr = values.reshape(len(lines), widths[0])
    bad = ~np.isfinite(arr)
    if bad.any():
        i, j = np.argwhere(bad)[0]
        raise src.error(f"{what} row, value {j + 1} is {arr[i, j]} (every number must be finite)", first + int(i))
    return arr


def _read_section(src: Lines, name: str) -> tuple[np.ndarray, int, str | None]:
    """Rows of one section up to the next section header (which is returned, or None at the end)."""
    parts, block, start, first = [], [], 0, 0
    nxt = None
    while (line := src.next()) is not None:
        s = line.split("#", 1)[0].strip()
        if not s:
            continue
        if s[0].isalpha():
            nxt = line
            break
        if not block:
            start = src.number
            first = first or start
        block.append(line)
        if len(block) >= BLOCK:
            parts.append(_parse_block(block, start, src, name))
            block = []
    if block:
        parts.append(_parse_block(block, start, src, name))
    if not parts:
        return np.empty((0, 0)), first, nxt
    if len({p.shape[1] for p in parts}) > 1:
        raise src.error(f"{name} rows change their number of values", first)
    return np.concatenate(parts), first, nxt


def _header(src: Lines) -> tuple[dict[str, int], np.ndarray, str | None]:
    counts: dict[str, int] = {}
    box = np.zeros((3, 2))
    src.next()  # the title
    while (line := src.next()) is not None:
        s = line.split("#", 1)[0].strip()
        if not s:
            continue
        if s in SECTIONS or s.split()[0] in SECTIONS:
            return counts, box, line
        m, b = _COUNT.match(s), _BOX.match(s)
        if m:
            counts[m.group(2)] = int(m.group(1))
        elif b:
            try:
                lo, hi = float(b.group(1)), float(b.group(2))
            except ValueError:
                raise src.error(f"box bounds {s!r} are not numbers") from None
            if not (np.isfinite(lo) and np.isfinite(hi) and lo <= hi):
                raise src.error(f"box bounds {s!r} must be finite with lo <= hi")
            box["xyz".index(b.group(3)[0])] = (lo, hi)
        elif not re.match(r"^\s*[-+0-9.eE\s]+\s+[a-z ]+$", s):
            raise src.error(f"not a header line of a LAMMPS data file: {s[:60]!r}")
    return counts, box, None


def read_data(path: str | os.PathLike, root: str | os.PathLike | None = None) -> DataFile:
    """The data file at ``path``, read and checked (module doc); sections it lacks are absent."""
    path = Path(path)
    with open_text(path, "data", root) as fh:
        src = Lines(fh, path)
        counts, box, header = _header(src)
        data = DataFile(path, counts, box)
        while header is not None:
            name = header.split("#", 1)[0].strip()
            if name not in SECTIONS:
                raise src.error(f"unknown section {name!r}")
            if name in data.sections:
                raise src.error(f"a second {name} section")
            if name == "Atoms" and "#" in header:
                data.atom_style = header.split("#", 1)[1].strip()
            rows, first, header = _read_section(src, name)
            data.sections[name], data.first_line[name] = rows, first
    check_data(data)
    return data


def _check_counts(d: DataFile) -> None:
    p = d.path
    if "atoms" not in d.counts or "Atoms" not in d.sections:
        raise RunFolderError(
            f"{p}: no {'atoms count in its header' if 'atoms' not in d.counts else 'Atoms section'} "
            "(a cut or corrupt data file?)"
        )
    for name, rows in d.sections.items():
        key = SECTIONS[name]
        if key is None:
            continue
        if key not in d.counts:
            raise RunFolderError(f"{p}: a {name} section without a '{key}' count in the header")
        if len(rows) != d.counts[key]:
            raise RunFolderError(
                f"{p}: the header says {d.counts[key]:,} {key}, the {name} section holds {len(rows):,} "
                "rows (a cut or corrupt data file?)"
            )
    if d.counts.get("bonds", 0) and "Bonds" not in d.sections:
        raise RunFolderError(
            f"{p}: the header says {d.counts['bonds']:,} bonds and there is no Bonds section "
            "(a cut or corrupt data file?)"
        )


def _whole(a: np.ndarray) -> bool:
    return bool(np.all(a == np.round(a)))


def check_data(d: DataFile) -> None:
    """The checks of the module doc on a data file already read."""
    _check_counts(d)
    p, atoms = d.path, d.atoms
    if len(atoms):
        if atoms.shape[1] < 8 and d.atom_style in ("", "bpm/sphere", "sphere/bpm"):
            raise RunFolderError(
                f"{p}: line {d.first_line['Atoms']}: an Atoms row has {atoms.shape[1]} values, fewer "
                "than the 8 of bpm/sphere (id mol type diameter density x y z)"
            )
        ids = atoms[:, 0]
        bad = np.flatnonzero((ids != np.round(ids)) | (ids < 1) | (ids > ATOM_ID_LIMIT))
        if len(bad):
            raise RunFolderError(
                f"{p}: line {d.first_line['Atoms'] + int(bad[0])}: atom id {ids[bad[0]]:g}; ids are "
                f"whole numbers from 1 to {ATOM_ID_LIMIT:,}"
            )
        uniq, first = np.unique(ids, return_index=True)
        if len(uniq) != len(ids):
            dup = np.setdiff1d(np.arange(len(ids)), first)[0]
            raise RunFolderError(f"{p}: line {d.first_line['Atoms'] + int(dup)}: atom id {int(ids[dup])} repeats")
        n_types = d.counts.get("atom types")
        if atoms.shape[1] >= 8:
            types = atoms[:, 2]
            if not _whole(types) or types.min() < 1 or (n_types is not None and types.max() > n_types):
                raise RunFolderError(f"{p}: atom types must be whole numbers from 1 to the header's {n_types}")
            bad = np.flatnonzero((atoms[:, 3] <= 0) | (atoms[:, 4] <= 0))
            if len(bad):
                raise RunFolderError(
                    f"{p}: line {d.first_line['Atoms'] + int(bad[0])}: diameter and density must be positive"
                )
    _check_bonds(d)


def _check_bonds(d: DataFile) -> None:
    b = d.sections.get("Bonds")
    if b is None or not len(b):
        return
    p, line = d.path, d.first_line["Bonds"]
    if b.shape[1] != 4 or not _whole(b):
        raise RunFolderError(f"{p}: line {line}: Bonds rows must be 4 whole numbers (id type atom1 atom2)")
    n_types = d.counts.get("bond types")
    if b[:, 1].min() < 1 or (n_types is not None and b[:, 1].max() > n_types):
        i = int(np.argmax((b[:, 1] < 1) | (b[:, 1] > (n_types or np.inf))))
        raise RunFolderError(f"{p}: line {line + i}: bond type {int(b[i, 1])} outside 1..{n_types}")
    ids = np.sort(d.atoms[:, 0])
    ends = b[:, 2:4]
    pos = np.clip(np.searchsorted(ids, ends), 0, len(ids) - 1)
    known = (ids[pos] == ends).all(axis=1) if len(ids) else np.zeros(len(b), dtype=bool)
    same = ends[:, 0] == ends[:, 1]
    bad = np.flatnonzero(~known | same)
    if len(bad):
        i = int(bad[0])
        what = "joins an atom to itself" if same[i] else "names an atom that the Atoms section lacks"
        raise RunFolderError(f"{p}: line {line + i}: bond {int(b[i, 0])} {what} ({int(ends[i, 0])}, {int(ends[i, 1])})")
