"""The records a run writes and its readers take, typed once: the loading's history, the specimen's
preparation report, what every summary records of the run, and the run's provenance. Units are SI.

``history.csv``, ``specimen/specimen.json`` and ``summary.json`` stay plain CSV and JSON on disk (a
user's script reads them without the toolkit); these types say which keys they always hold.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields
from pathlib import Path
from typing import Any, Optional, TypedDict, cast


class HistoryRow(TypedDict):
    """The columns of history.csv that every lab test writes; each test's measure adds its own
    (``cdem.running.measure``: stresses, strains, forces, displacements)."""

    step: int
    time_s: float  # s of loading
    intact_bonds: int
    broken_bonds: int  # since the start of loading
    kinetic_J: float  # J, kinetic energy of all particles
    boundary_work_J: float  # J, work done by the moving boundary so far


class SpecimenReport(TypedDict, total=False):
    """specimen/specimen.json: the preparation report. Every specimen has the first group; a packed
    concrete specimen also the second."""

    n_particles: int  # concrete particles (0 for a steel bar)
    n_steel: int  # steel spheres
    n_bonds: int
    n_bond_types: int
    case_hash: str
    specimen_hash: str  # what decides the specimen (generator.case.specimen_hash)
    toolkit_version: str
    wall_time_s: float  # s, packing and bonding
    radius_classes: Optional[dict]  # {"edges": [m], "representative": [m]}
    type_map: dict  # {"n_concrete": int, "steel_radii": [m]}

    porosity: float
    porosity_target: float
    grading_max_error: float  # largest gap between the packed and the target sieve curve (passing fraction)
    locked_in_stress_Pa: float  # Pa, mean stress the packing leaves in the mould
    min_partners: int
    engine: str  # "lammps" or "liggghts"


@dataclass
class LoadingHistory:
    """What the loading stage measured and how it ended: the rows (``HistoryRow`` and the test's columns,
    one per chunk), the stop reason, the time step (s), the steps run, and the broken-bond records
    (``cdem.postproc.broken``, read once the run is over)."""

    rows: list[dict]
    stop_reason: str
    timestep_s: float
    steps: int
    n_bearing_bonds: int = 0  # bonds under the rollers' bearing zones (bending)
    broken: Any = None
    expected_peak: Optional[float] = None  # the load the case's targets lead one to expect (the load's unit)


@dataclass
class RunFacts:
    """What a lab test's summary is made from besides the case: the history, the specimen report, the
    bonds at the start of loading, the MPI ranks, the wall time (s) and the run folder."""

    history: LoadingHistory
    specimen: SpecimenReport
    n_bonds: int
    ranks: int = 1
    wall_time_s: Optional[float] = None
    folder: Optional[Path] = None

    def common(self, case_name: str, test: str) -> dict[str, Any]:
        """The summary keys every lab test records of its run."""
        h = self.history
        return {
            "case": case_name,
            "test": test,
            "n_particles": self.specimen.get("n_particles", 0),
            "n_steel": self.specimen.get("n_steel", 0),
            "n_bonds": self.n_bonds,
            "steps": h.steps,
            "timestep_s": h.timestep_s,
            "stop_reason": h.stop_reason,
            "wall_time_s": self.wall_time_s,
            "ranks": self.ranks,
        }

    def specimen_keys(self, *keys: str) -> dict[str, Any]:
        """The specimen report's ``keys`` (a packed concrete specimen has them all)."""
        report = cast(dict[str, Any], self.specimen)
        return {k: report[k] for k in keys}


@dataclass
class Provenance:
    """What summary.json records of where the run came from, beside the test's summary; ``cdem report``
    keeps it from the runner's summary."""

    specimen_hash: Optional[str] = None
    specimen_fingerprint: Optional[str] = None  # of the specimen as read back, which the loading used
    toolkit_version: Optional[str] = None
    packing_wall_time_s: Optional[float] = None  # s, also when the specimen was reused
    loading_wall_time_s: Optional[float] = None  # s, the time before a checkpoint included
    stress_rate_control: Optional[dict] = None  # what a stress-rate servo achieved (cdem.running.servo)
    cmod_control: Optional[dict] = None  # what a notched beam's CMOD servo achieved (cdem.running.servo)

    def as_dict(self) -> dict[str, Any]:
        """The keys that are set."""
        return {k: v for k, v in asdict(self).items() if v is not None}

    @classmethod
    def of_summary(cls, summary: dict[str, Any]) -> Provenance:
        """The provenance an earlier summary.json recorded."""
        return cls(**{f.name: summary.get(f.name) for f in fields(cls)})
