"""Typed, validated case files (TOML). Units are SI throughout: m, s, kg, Pa, N.

``load_case(path)`` returns a ``Case`` or raises ``CaseError`` listing every problem as
``file: dotted.key: message``. Nothing here imports an engine.
"""

from __future__ import annotations

import hashlib
import json
import math
import re
import tomllib
from pathlib import Path
from typing import Any, Literal, Optional

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from cdem.errors import CaseError

SAFE_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]{0,63}$")


class Section(BaseModel):
    """Base for every case section: unknown keys are errors, no silent type coercion."""

    model_config = ConfigDict(extra="forbid", strict=True, frozen=True)


class Meta(Section):
    name: str = Field(description="run name; letters, digits, '_', '-', '.' (reaches decks and paths)")
    description: str = ""
    seed: int = Field(ge=1, le=2**31 - 1, description="random seed for the specimen")

    @field_validator("name")
    @classmethod
    def _safe(cls, v: str) -> str:
        if not SAFE_NAME.match(v):
            raise ValueError("must match [A-Za-z0-9][A-Za-z0-9_.-]{0,63} (it is used in file names and decks)")
        return v


class Specimen(Section):
    shape: Literal["cylinder"] = "cylinder"
    diameter: float = Field(gt=0.0, le=5.0, description="m")
    height: float = Field(gt=0.0, le=10.0, description="m")


class Grading(Section):
    """Sieve curve: cumulative passing fraction (by volume/mass) at each sieve size (m)."""

    sieve_sizes: list[float] = Field(min_length=1, description="m, strictly increasing")
    passing: list[float] = Field(min_length=1, description="fraction in [0, 1], non-decreasing, last = 1.0")
    d_min: float = Field(gt=0.0, description="m, smallest particle diameter (<= first sieve size)")
    porosity: float = Field(gt=0.05, lt=0.9, description="target porosity of the packed specimen")
    max_particles: int = Field(default=500_000, ge=10, le=20_000_000)

    @model_validator(mode="after")
    def _curve(self) -> "Grading":
        s, p = self.sieve_sizes, self.passing
        if len(s) != len(p):
            raise ValueError(f"passing: has {len(p)} entries but sieve_sizes has {len(s)}")
        if any(b <= a for a, b in zip(s, s[1:])):
            raise ValueError("sieve_sizes: must be strictly increasing")
        if any(b < a for a, b in zip(p, p[1:])):
            raise ValueError("passing: must be non-decreasing (a sieve curve is monotone)")
        if any(x < 0.0 or x > 1.0 for x in p):
            raise ValueError("passing: fractions must lie in [0, 1]")
        if abs(p[-1] - 1.0) > 1e-9:
            raise ValueError(f"passing: must reach 1.0 at the largest sieve, got {p[-1]}")
        if self.d_min > s[0]:
            raise ValueError(f"d_min: must not exceed the first sieve size ({s[0]}), got {self.d_min}")
        return self


class Material(Section):
    """Macro targets of the concrete (what calibration aims at and micro-macro relations start from)."""

    density: float = Field(gt=100.0, le=20000.0, description="kg/m^3")
    young_modulus: float = Field(gt=1e6, le=1e12, description="Pa")
    poisson_ratio: float = Field(ge=0.0, lt=0.5)
    tensile_strength: float = Field(gt=0.0, le=1e9, description="Pa")
    cohesion: float = Field(gt=0.0, le=1e13, description="Pa")
    friction_angle: float = Field(ge=0.0, lt=90.0, description="degrees")
    compressive_strength: float = Field(gt=0.0, le=1e10, description="Pa, target fc")


class Contacts(Section):
    """Linear contact springs (PFC 'deformability' form): kn = E* pi rmin^2 / (Ra + Rb), ks = kn / ratio."""

    young_modulus: Optional[float] = Field(default=None, gt=1e6, le=1e12, description="Pa, effective modulus E*")
    stiffness_ratio: Optional[float] = Field(default=None, ge=1.0, le=100.0, description="kn/ks")
    friction: float = Field(ge=0.0, le=10.0)
    damping_ratio: float = Field(ge=0.0, lt=1.0, description="fraction of critical damping, normal")


class Bonds(Section):
    """Parallel-bond quantities, mapped onto LAMMPS bpm/rotational (see README)."""

    model: Literal["bpm/rotational"] = "bpm/rotational"
    gap: float = Field(ge=0.0, le=0.1, description="m, surface gap within which neighbours are bonded")
    radius_multiplier: float = Field(default=1.0, gt=0.0, le=2.0, description="lambda: R_bond = lambda min(Ra, Rb)")
    young_modulus: Optional[float] = Field(default=None, gt=1e6, le=1e12, description="Pa, bond modulus E_b")
    stiffness_ratio: Optional[float] = Field(default=None, ge=1.0, le=100.0, description="kn/ks of the bond")
    tensile_strength: float = Field(gt=0.0, le=1e10, description="Pa, sigma_t (pb_ten)")
    cohesion: float = Field(gt=0.0, le=1e13, description="Pa, c (pb_coh)")
    friction_angle: float = Field(default=0.0, ge=0.0, lt=90.0, description="degrees (pb_fa); bpm/rotational has no friction term")
    damping_ratio: Optional[float] = Field(default=None, ge=0.0, lt=1.0, description="defaults to contacts.damping_ratio")


class Packing(Section):
    engine: Literal["lammps"] = "lammps"
    n_types: int = Field(default=6, ge=1, le=16, description="radius classes for per-type stiffness")
    initial_fraction: float = Field(default=0.30, gt=0.05, le=0.5, description="solid fraction of the random placement")
    young_modulus: float = Field(default=1.0e9, gt=1e5, le=1e12, description="Pa, contact modulus during packing")
    density_scale: float = Field(default=100.0, ge=1.0, le=1e8, description="density scaling while packing only")
    local_damping: float = Field(default=0.7, ge=0.0, lt=1.0)
    growth_increments: int = Field(default=40, ge=1, le=10_000)
    steps_per_increment: int = Field(default=200, ge=10, le=1_000_000)
    force_ratio: float = Field(default=1e-4, gt=0.0, lt=1.0, description="mean unbalanced / mean contact force")
    max_relax_steps: int = Field(default=20_000, ge=100, le=100_000_000)
    min_contacts: int = Field(default=4, ge=0, le=12)
    max_coordination_growth: float = Field(default=0.01, ge=0.0, lt=0.05, description="radius growth allowed for under-coordinated particles")
    locked_in_stress_fraction: float = Field(default=0.01, gt=0.0, lt=1.0, description="of material.compressive_strength")
    timestep_safety: float = Field(default=0.2, gt=0.0, le=0.5)


class Loading(Section):
    test: Literal["uniaxial_compression"] = "uniaxial_compression"
    platen_velocity: float = Field(gt=0.0, le=10.0, description="m/s, each platen")
    stop_fraction: float = Field(default=0.7, gt=0.0, lt=1.0, description="stop when stress < fraction x peak")
    local_damping: float = Field(default=0.1, ge=0.0, lt=1.0)
    max_strain: float = Field(default=0.05, gt=0.0, le=0.5, description="platen strain at which to stop anyway")
    timestep_safety: float = Field(default=0.2, gt=0.0, le=0.5)
    gauge_fraction: float = Field(default=0.25, gt=0.0, lt=0.5, description="gauge slabs at z = +-fraction x height")
    quasi_static_ke_ratio: float = Field(default=0.01, gt=0.0, lt=1.0, description="max kinetic / boundary work before peak")


class Output(Section):
    history_every: int = Field(default=200, ge=1, le=10_000_000, description="steps")
    dump_every: int = Field(default=0, ge=0, le=100_000_000, description="steps; 0 = first and last state only")
    checkpoint_every: int = Field(default=20_000, ge=0, le=100_000_000, description="steps; 0 = none")


class Reference(Section):
    """Published figures to compare with (never used by the simulation)."""

    source: str = ""
    peak_stress: Optional[float] = Field(default=None, gt=0.0)
    strain_at_peak: Optional[float] = Field(default=None, gt=0.0)


class Case(Section):
    meta: Meta
    specimen: Specimen
    grading: Grading
    material: Material
    contacts: Contacts
    bonds: Bonds
    packing: Packing = Packing()
    loading: Loading
    output: Output = Output()
    reference: Reference = Reference()

    @model_validator(mode="after")
    def _cross(self) -> "Case":
        largest = self.grading.sieve_sizes[-1]
        if largest >= self.specimen.diameter:
            raise ValueError(
                f"grading.sieve_sizes: largest particle ({largest} m) must be smaller than specimen.diameter ({self.specimen.diameter} m)"
            )
        return self

    # ---- derived, documented choices ---------------------------------------------------
    @property
    def contact_modulus(self) -> float:
        return self.contacts.young_modulus or self.material.young_modulus

    @property
    def contact_ratio(self) -> float:
        return self.contacts.stiffness_ratio or stiffness_ratio_from_poisson(self.material.poisson_ratio)

    @property
    def bond_modulus(self) -> float:
        return self.bonds.young_modulus or self.material.young_modulus

    @property
    def bond_ratio(self) -> float:
        return self.bonds.stiffness_ratio or stiffness_ratio_from_poisson(self.material.poisson_ratio)

    @property
    def bond_damping(self) -> float:
        return self.contacts.damping_ratio if self.bonds.damping_ratio is None else self.bonds.damping_ratio


# micro-macro constants (thesis 2.5.2 after Liao 1997 / Rousseau 2009), a first guess only
ALPHA, BETA, GAMMA = 3.7, 2.198, 3.79


def stiffness_ratio_from_poisson(nu: float) -> float:
    """kn/ks from nu = (1 - ks/kn) / (alpha + ks/kn) (regular-assembly form), clipped to [1, 100]."""
    r = (1.0 - ALPHA * nu) / (1.0 + nu)  # ks/kn
    if r <= 0.01:
        return 100.0
    return min(max(1.0 / r, 1.0), 100.0)


def _dotted(loc: tuple[Any, ...]) -> str:
    parts = []
    for item in loc:
        if isinstance(item, int):
            parts[-1] = f"{parts[-1]}[{item}]" if parts else f"[{item}]"
        else:
            parts.append(str(item))
    return ".".join(parts)


def _message(err: dict[str, Any]) -> str:
    kind = err["type"]
    ctx = err.get("ctx") or {}
    got = err.get("input")
    if kind == "extra_forbidden":
        return "unknown key"
    if kind == "missing":
        return "required key is missing"
    bounds = {"greater_than": "> {gt}", "greater_than_equal": ">= {ge}", "less_than": "< {lt}", "less_than_equal": "<= {le}"}
    if kind in bounds:
        return f"expected {bounds[kind].format(**ctx)}, got {got!r}"
    msg = err["msg"]
    if msg.startswith("Value error, "):
        msg = msg[len("Value error, "):]
    if kind not in ("value_error", "assertion_error"):
        msg = f"{msg}, got {got!r}"
    return msg


def _coerce_ints(model: type[BaseModel], data: Any) -> Any:
    """TOML writes 1 for 1.0: promote ints to float where the schema wants a float (nothing else)."""
    if not isinstance(data, dict):
        return data
    out = dict(data)
    for name, field in model.model_fields.items():
        if name not in out:
            continue
        ann = field.annotation
        value = out[name]
        sub = _section_type(ann)
        if sub is not None:
            out[name] = _coerce_ints(sub, value)
        elif _wants_float(ann) and isinstance(value, int) and not isinstance(value, bool):
            out[name] = float(value)
        elif _wants_float_list(ann) and isinstance(value, list):
            out[name] = [float(v) if isinstance(v, int) and not isinstance(v, bool) else v for v in value]
    return out


def _section_type(ann):
    return ann if isinstance(ann, type) and issubclass(ann, BaseModel) else None


def _wants_float(ann) -> bool:
    return ann is float or ann == Optional[float]


def _wants_float_list(ann) -> bool:
    return ann == list[float]


_FIELD_PREFIX = re.compile(r"^([a-z_][a-z0-9_.]*): ")


def parse_case(data: dict[str, Any], path: str = "<case>") -> Case:
    """Validate a parsed TOML mapping; raise CaseError naming every bad key."""
    try:
        return Case.model_validate(_coerce_ints(Case, data))
    except ValidationError as exc:
        problems = []
        for e in exc.errors():
            key, msg = _dotted(e["loc"]), _message(e)
            m = _FIELD_PREFIX.match(msg)
            if m:  # a model-level check that names its field: "passing: ..."
                key = f"{key}.{m.group(1)}" if key else m.group(1)
                msg = msg[m.end():]
            problems.append((key, msg))
        raise CaseError(path, problems) from None


def load_case(path: str | Path) -> Case:
    """Read and validate a case file."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise CaseError(str(path), [("", f"cannot read case file: {exc.strerror}")]) from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise CaseError(str(path), [("", f"not valid TOML: {exc}")]) from None
    return parse_case(data, str(path))


def case_hash(case: Case) -> str:
    """Stable hash of the validated case (independent of comments and key order)."""
    blob = json.dumps(case.model_dump(mode="json"), sort_keys=True).encode()
    return hashlib.sha256(blob).hexdigest()[:16]


def specimen_hash(case: Case) -> str:
    """Hash of what decides the specimen (seed, geometry, grading, packing, bonding gap, density)."""
    d = case.model_dump(mode="json")
    keep = {"seed": d["meta"]["seed"], "specimen": d["specimen"], "grading": d["grading"], "packing": d["packing"],
            "gap": d["bonds"]["gap"], "density": d["material"]["density"],
            "strength": d["material"]["compressive_strength"]}
    return hashlib.sha256(json.dumps(keep, sort_keys=True).encode()).hexdigest()[:16]


def with_changes(case: Case, changes: dict[str, Any], path: str = "<case>") -> Case:
    """A copy of the case with dotted keys replaced (revalidated)."""
    data = case.model_dump(mode="python")
    for dotted, value in changes.items():
        node = data
        keys = dotted.split(".")
        for key in keys[:-1]:
            node = node[key]
        node[keys[-1]] = value
    return parse_case(data, path)


def specimen_volume(case: Case) -> float:
    """m^3"""
    s = case.specimen
    return math.pi * (s.diameter / 2.0) ** 2 * s.height
