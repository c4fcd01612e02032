"""Names inside a run folder that more than one layer uses (decks, the runner, the readers).

Every deck refers to files by these relative names, so a run folder can be moved or copied to
another machine and its decks still run there under the bare ``lmp`` binary.
"""

import re
from dataclasses import dataclass
from pathlib import Path

from cdem.errors import CdemError

# the run folder's copy of the bond-style plugin (bond style cdem, fix cdem/bond/breaks), loaded by
# ``plugin load`` with this relative path: no machine's absolute path and no build hash in a deck
PLUGIN_FILE = "plugin/cdem_bonds.so"

# what a name that reaches a file name or a deck may be (meta.name, --name, sphere names, labels, the file
# stem of a laboratory curve): used with fullmatch, so no trailing newline slips by, and no '/' nor a
# leading '.' can climb out of a folder
SAFE_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]{0,63}")
SAFE_NAME_RULE = "[A-Za-z0-9][A-Za-z0-9_.-]{0,63}"


def safe_name(value: str, what: str) -> str:
    """``value`` when it matches SAFE_NAME; a one-line ``CdemError`` naming ``what`` otherwise."""
    if not isinstance(value, str) or not SAFE_NAME.fullmatch(value):
        raise CdemError(f"{what}: {value!r} must match {SAFE_NAME_RULE} (it becomes part of a file name)")
    return value


@dataclass(frozen=True)
class RunPaths:
    """The files of one run folder, by what they hold (``RunPaths(folder).summary`` ...). Decks and
    the engine name the same files relative to the folder: ``RunPaths.rel`` gives those names."""

    root: Path

    # names relative to the run folder
    CASE = "case.toml"  # the run's copy of its case file (base chain resolved)
    RUN = "run.json"  # status, hashes, versions, ranks, timings, the history's load and travel columns
    HISTORY = "history.csv"  # one row per chunk
    SUMMARY = "summary.json"
    SPECIMEN_DIR = "specimen"
    SPECIMEN_DATA = "specimen/specimen.data"  # the bonded specimen the loading reads
    SPECIMEN_REPORT = "specimen/specimen.json"  # the preparation report
    INITIAL_DATA = "specimen/initial.data"  # placement before densification
    BROKEN_BONDS = "broken_bonds.dump"  # every broken concrete or steel-concrete bond (dump local)
    BROKEN_STEEL_BONDS = "broken_steel_bonds.dump"
    DUMPS = "dumps"  # particle frames
    DECKS = "decks"
    CHECKPOINTS = "checkpoint"
    BOND_STATES = "bond_states"
    REPORT = "report.md"
    REPORT_HTML = "report.html"
    ANALYSIS = "analysis"  # what `cdem cracks`, `sphere`, `vtk` and `compare` write, one subfolder each

    @property
    def case(self) -> Path:
        return self.root / self.CASE

    @property
    def run(self) -> Path:
        return self.root / self.RUN

    @property
    def history(self) -> Path:
        return self.root / self.HISTORY

    @property
    def summary(self) -> Path:
        return self.root / self.SUMMARY

    @property
    def specimen_dir(self) -> Path:
        return self.root / self.SPECIMEN_DIR

    @property
    def specimen_data(self) -> Path:
        return self.root / self.SPECIMEN_DATA

    @property
    def specimen_report(self) -> Path:
        return self.root / self.SPECIMEN_REPORT

    @property
    def broken_bonds(self) -> Path:
        return self.root / self.BROKEN_BONDS

    @property
    def broken_steel_bonds(self) -> Path:
        return self.root / self.BROKEN_STEEL_BONDS

    @property
    def dumps(self) -> Path:
        return self.root / self.DUMPS

    def frame(self, label: str) -> Path:
        """dumps/atoms.<label>.dump: 'initial', 'peak', 'final' or a step."""
        return self.dumps / f"atoms.{label}.dump"

    @property
    def bond_states(self) -> Path:
        return self.root / self.BOND_STATES

    @property
    def report(self) -> Path:
        return self.root / self.REPORT

    @property
    def report_html(self) -> Path:
        return self.root / self.REPORT_HTML

    def analysis(self, name: str) -> Path:
        """analysis/<name>/: where an analysis command writes by default (never over the report's files)."""
        return self.root / self.ANALYSIS / name
