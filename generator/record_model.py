"""The calibration record (the JSON ``cdem calibrate`` writes; a case names it with ``meta.calibration``),
typed and validated like the case: strict types, unknown keys refused, every number finite.

``read_record(path)`` reads a record through a bounded read (a regular file of at most
``RECORD_FILE_LIMIT`` bytes: a device, a FIFO or a huge file is refused before anything is read), parses it
as JSON and validates it with ``CalibrationRecord``; it returns the record as parsed (a dict, which
``cdem sweep --record`` writes back with every key it held) or raises ``RecordError`` in one line,
``file: key: message``. Nothing here imports an engine.
"""

from __future__ import annotations

import json
import math
import os
import re
from pathlib import Path
from typing import Any, Literal, Optional

from pydantic import (
    ConfigDict,
    Field,
    ValidationError,
    field_validator,
    model_validator,
)

from cdem.errors import RecordError
from cdem.generator.case_validation import dotted_location, error_message
from cdem.generator.sections import Bonds, Section, free_text
from cdem.io import UnreadableFile, read_user_text

RECORD_FILE_LIMIT = 4 * 1024 * 1024  # bytes: a record is some 10 kB, its scatter studies add a few kB each

# the macro targets of a calibration (cdem calibrate --targets), their open ranges and units
TARGETS = ("E", "nu", "fc", "ft", "GF", "eps_c1", "eps_c80", "eps_c90")
SHAPE_TARGETS = ("eps_c1", "eps_c80", "eps_c90")  # compression gauge strains: at the peak, at 0.8 and 0.9 fc (rising)
TARGET_RANGE = {
    "E": (1e8, 1e12),
    "nu": (0.0, 0.5),
    "fc": (1e5, 1e9),
    "ft": (1e4, 1e8),
    "GF": (1.0, 1e4),
    **dict.fromkeys(SHAPE_TARGETS, (1e-5, 0.05)),
}
TARGET_UNITS = {"E": "Pa", "nu": "", "fc": "Pa", "ft": "Pa", "GF": "J/m^2", **dict.fromkeys(SHAPE_TARGETS, "")}
MAX_WEIGHT = 10.0  # cdem calibrate --weights: each in (0, MAX_WEIGHT]

# the record's names of its virtual tests (the lab tests' calibration names; a test keeps them in step)
VirtualTestName = Literal["compression", "tension", "brazilian"]
BondModel = Bonds.model_fields["model"].annotation  # the case's bond models
HASH = r"^[0-9a-f]{16}$"  # a specimen hash or fingerprint
Measured = Optional[float]  # a measured quantity: null where a run gave none (write_json writes NaN as null)


class VirtualTest(Section):
    """One final virtual test: its specimen (seed, hash, fingerprint), the toolkit version, the state at the
    peak and, beside these, the quantities it measured (E, nu, fc; ft, E_tension, GF ...: numbers)."""

    model_config = ConfigDict(extra="allow")
    __pydantic_extra__: dict[str, Measured]

    seed: int = Field(ge=1, le=2**31 - 1)
    specimen_hash: str = Field(pattern=HASH)
    specimen_fingerprint: Optional[str] = Field(default=None, pattern=HASH)
    toolkit_version: Optional[str] = Field(default=None, max_length=64)
    n_particles: Optional[int] = Field(default=None, ge=0)
    n_bonds: Optional[int] = Field(default=None, ge=0)
    ranks: Optional[int] = Field(default=None, ge=1)
    packing_ranks: Optional[int] = Field(default=None, ge=1, le=64)  # none in records made before: 1
    strain_at_peak: Measured = None
    gauge_strain_at_peak: Measured = None
    peak_to_initial_secant_ratio: Measured = None
    broken_fraction_at_peak: Optional[float] = Field(default=None, ge=0.0, le=1.0)
    peak_stress_Pa: Measured = None
    secant_modulus_Pa: Measured = None
    poisson_ratio: Measured = None
    platen_velocity_m_per_s: Optional[float] = Field(default=None, gt=0.0, le=100.0)
    wall_time_s: Optional[float] = Field(default=None, ge=0.0)


class Rve(Section):
    """The calibration cylinder (m) and the virtual tests run on it."""

    diameter_m: float = Field(gt=0.0, le=5.0)
    height_m: float = Field(gt=0.0, le=10.0)
    tests: list[VirtualTestName] = Field(min_length=1, max_length=3)


class Parameters(Section):
    """The fitted micro parameters, by the case's dotted keys (null: the case left it to its default)."""

    bonds_model: BondModel = Field(alias="bonds.model")
    bonds_young_modulus: Optional[float] = Field(default=None, gt=0.0, alias="bonds.young_modulus")
    bonds_stiffness_ratio: Optional[float] = Field(default=None, gt=0.0, alias="bonds.stiffness_ratio")
    bonds_tensile_strength: float = Field(gt=0.0, alias="bonds.tensile_strength")
    bonds_cohesion: float = Field(gt=0.0, alias="bonds.cohesion")
    bonds_fracture_energy: Optional[float] = Field(default=None, gt=0.0, alias="bonds.fracture_energy")
    contacts_young_modulus: Optional[float] = Field(default=None, gt=0.0, alias="contacts.young_modulus")
    contacts_stiffness_ratio: Optional[float] = Field(default=None, gt=0.0, alias="contacts.stiffness_ratio")


class IterationParams(Section):
    """One iteration's micro parameters (cdem.calibrate.PARAMS; G_b only with a cohesive bond)."""

    modulus: float = Field(gt=0.0)
    stiffness_ratio: float = Field(gt=0.0)
    cohesion: float = Field(gt=0.0)
    tensile_strength: float = Field(gt=0.0)
    fracture_energy: Optional[float] = Field(default=None, gt=0.0)


class Iteration(Section):
    iteration: int = Field(ge=0)
    params: IterationParams
    measured: dict[str, Measured]
    relative_errors: dict[str, Measured]
    max_abs_error: Optional[float] = Field(ge=0.0)


class ScatterFigure(Section):
    n: int = Field(ge=0)
    mean: float
    std: Measured  # null for a single specimen
    cv: Measured
    min: float
    max: float


class Scatter(Section):
    """A seed study of one virtual test (cdem sweep CASE --seeds N --record RECORD)."""

    seeds: list[int] = Field(min_length=1)
    n_failed: int = Field(ge=0)
    case: str = Field(max_length=1000)
    figures: dict[str, ScatterFigure]
    toolkit_version: str = Field(max_length=64)


DOTTED_KEY = re.compile(r"[a-z_]+\.[a-z_]+")


class CalibrationRecord(Section):
    """What ``cdem calibrate`` writes (cdem.calibrate.Calibration._write_record), and ``--record`` adds."""

    case: str = Field(min_length=1, max_length=1000)
    command: str = Field(default="", max_length=10_000)
    calibrated_case: str = Field(min_length=1, max_length=1000)
    targets: dict[str, float] = Field(min_length=1)
    weights: dict[str, float] = Field(default_factory=dict)  # records before the shape targets weighed every target 1
    achieved: dict[str, Measured]
    relative_errors: dict[str, Measured]
    converged: bool
    tolerance: float = Field(gt=0.0, le=1.0)
    best_iteration: int = Field(ge=0)
    parameters: Parameters
    fixed: dict[str, Any] = Field(default_factory=dict)
    rve: Rve
    method: str = Field(max_length=2000)
    virtual_tests: dict[VirtualTestName, VirtualTest] = Field(default_factory=dict)  # none before records carried one
    toolkit_version: Optional[str] = Field(default=None, max_length=64)
    iterations: list[Iteration] = Field(min_length=1, max_length=10_000)
    wall_time_s: float = Field(ge=0.0)
    cores: Optional[int] = Field(default=None, ge=1)
    scatter: dict[VirtualTestName, Scatter] = Field(default_factory=dict)

    @field_validator("case", "command", "calibrated_case", "method")
    @classmethod
    def _text(cls, v: str) -> str:
        return free_text(v)

    @field_validator("targets")
    @classmethod
    def _targets(cls, v: dict[str, float]) -> dict[str, float]:
        for key, value in v.items():
            if key not in TARGET_RANGE:
                raise ValueError(f"{key}: not a calibration target (they are {', '.join(TARGETS)})")
            lo, hi = TARGET_RANGE[key]
            if not lo < value < hi:
                raise ValueError(
                    f"{key}: must lie in ({lo:g}, {hi:g}) {TARGET_UNITS[key]}, got {value:g}".replace(" ,", ",")
                )
        return v

    @field_validator("fixed")
    @classmethod
    def _fixed(cls, v: dict[str, Any]) -> dict[str, Any]:
        for key, value in v.items():
            if not DOTTED_KEY.fullmatch(key):
                raise ValueError(f"{key}: not a case key (section.key)")
            if not isinstance(value, (str, int, float)) or (isinstance(value, float) and not math.isfinite(value)):
                raise ValueError(f"{key}: must be a string or a finite number, got {value!r}")
        return v

    @model_validator(mode="after")
    def _cross(self) -> CalibrationRecord:
        for key, w in self.weights.items():
            if key not in self.targets:
                raise ValueError(f"weights.{key}: not one of the record's targets ({', '.join(self.targets)})")
            if not 0.0 < w <= MAX_WEIGHT:
                raise ValueError(f"weights.{key}: must lie in (0, {MAX_WEIGHT:g}], got {w:g}")
        for section in ("achieved", "relative_errors"):
            for key in self.targets:
                if getattr(self, section).get(key) is None:
                    raise ValueError(f"{section}.{key}: required for the target {key} (a number)")
        if self.best_iteration not in {it.iteration for it in self.iterations}:
            raise ValueError(f"best_iteration: {self.best_iteration} is none of the record's iterations")
        test = self.virtual_tests.get("compression")
        for key in ("E", "fc") if test is not None else ():
            value = (test.model_extra or {}).get(key)
            if value is None or value <= 0.0:
                raise ValueError(
                    f"virtual_tests.compression.{key}: required (what cdem recheck compares), a number > 0"
                )
        return self


_KEY_PREFIX = re.compile(r"^([A-Za-z_][A-Za-z0-9_.\[\]]*): ")
SHOWN_PROBLEMS = 3  # problems one error line names


class _Shown:
    """An input as an error line shows it: its repr, cut short."""

    def __init__(self, value: Any, limit: int = 60):
        text = repr(value)
        self.text = text if len(text) <= limit else text[:limit] + "..."

    def __repr__(self) -> str:
        return self.text


def _problem(err: dict[str, Any]) -> str:
    """The case's wording of a pydantic error (``cdem.generator.case_file``), its input cut short."""
    kind = {"model_type": "a JSON object", "dict_type": "a JSON object", "list_type": "a JSON array"}.get(err["type"])
    if kind is not None:
        return f"must be {kind}, got {_Shown(err.get('input'))!r}"
    return error_message({**err, "input": _Shown(err.get("input"))})


def validate_record(data: Any, path: str | Path) -> CalibrationRecord:
    """The record ``data`` (parsed JSON) validated; RecordError names ``path`` and the first keys at fault."""
    if not isinstance(data, dict):
        raise RecordError(f"{path}: not a calibration record (a JSON {type(data).__name__}, not an object)")
    try:
        return CalibrationRecord.model_validate(data)
    except ValidationError as exc:
        problems: list[str] = []
        for e in exc.errors():
            loc, msg = tuple(e["loc"]), _problem(e)
            if loc and loc[-1] == "[key]":  # a bad name of a mapping's entry
                loc, msg = loc[:-1], f"not an allowed name: {msg}"
            key = dotted_location(loc)
            m = _KEY_PREFIX.match(msg)
            if m:  # a check that names its key: "virtual_tests.compression.fc: ..."
                key = f"{key}.{m.group(1)}" if key else m.group(1)
                msg = msg[m.end() :]
            if f"{key}: {msg}" not in problems:
                problems.append(f"{key}: {msg}" if key else msg)
        more = len(problems) - SHOWN_PROBLEMS
        text = "; ".join(problems[:SHOWN_PROBLEMS]) + (f"; and {more} more" if more > 0 else "")
        raise RecordError(f"{path}: not a calibration record: {text}") from None


def read_record_text(path: str | Path) -> tuple[str, dict[str, Any]]:
    """The record's text (for a copy of it, byte for byte) and the record it parses to, validated."""
    p = Path(path)
    if not os.path.exists(p):
        raise RecordError(f"{p}: no such calibration record")
    try:
        text = read_user_text(p, RECORD_FILE_LIMIT)
    except UnreadableFile as exc:
        reason = str(exc).replace(str(p), "it")
        raise RecordError(f"{p}: not a calibration record ({reason})") from None
    try:
        data = json.loads(text)
    except RecursionError:
        raise RecordError(f"{p}: not a calibration record (JSON nested too deeply)") from None
    except ValueError as exc:  # json.JSONDecodeError, and integers too long to read
        raise RecordError(f"{p}: not a calibration record (not JSON: {exc})") from None
    validate_record(data, p)
    return text, data


def read_record(path: str | Path) -> dict[str, Any]:
    """The calibration record at ``path``, validated (see the module's text)."""
    return read_record_text(path)[1]
