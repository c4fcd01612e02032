"""Typed, validated case files (TOML). Units are SI throughout: m, s, kg, Pa, N.

``load_case(path)`` returns a ``Case`` or raises ``CaseError`` listing every problem as
``file: dotted.key: message``. Nothing here imports an engine.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import re
import tomllib
import typing
from pathlib import Path
from typing import Any, ClassVar, Generic, Literal, Optional, TypeVar

from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    ValidationError,
    field_validator,
    model_validator,
)

from cdem.errors import CaseError

SAFE_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]{0,63}")  # used with fullmatch: no trailing newline slips by
# free text (descriptions, sources): no control characters, no line or paragraph separators
_UNSAFE_TEXT = re.compile(r"[\x00-\x1f\x7f-\x9f\u2028\u2029]")

# a loading whose estimated steps to its maximum strain or displacement exceed this is refused: at the
# 1e5-1e6 particle-steps per second of two cores it would not end within weeks
MAX_LOADING_STEPS = 200_000_000
# packing steps (growth and relaxation, or LIGGGHTS compaction) allowed in all
MAX_PACKING_STEPS = 100_000_000
# the stop criterion is checked once per history chunk: a run must span at least this many chunks
MIN_CHUNKS = 5


def free_text(v: str) -> str:
    """Refuse control characters and line separators in free text (it reaches reports and JSON)."""
    bad = _UNSAFE_TEXT.search(v)
    if bad:
        raise ValueError(f"control or line-separator character U+{ord(bad.group()):04X} is not allowed")
    return v


class Section(BaseModel):
    """Base for every case section: unknown keys are errors, no silent type coercion."""

    model_config = ConfigDict(extra="forbid", strict=True, frozen=True, allow_inf_nan=False)


class Meta(Section):
    name: str = Field(description="run name; letters, digits, '_', '-', '.' (reaches decks and paths)")
    description: str = Field(default="", max_length=2000)
    seed: int = Field(ge=1, le=2**31 - 1, description="random seed for the specimen")
    calibration: str | None = Field(default=None, max_length=500,
                                    description="the calibration record (cdem calibrate's JSON) of this concrete, relative to the case file")

    @field_validator("name")
    @classmethod
    def _safe(cls, v: str) -> str:
        if not SAFE_NAME.fullmatch(v):
            raise ValueError("must match [A-Za-z0-9][A-Za-z0-9_.-]{0,63} (it is used in file names and decks)")
        return v

    @field_validator("description", "calibration")
    @classmethod
    def _text(cls, v: str | None) -> str | None:
        return v if v is None else free_text(v)


SHAPE_KEYS = {"cylinder": ("diameter", "height"), "prism": ("length", "width", "height"), "bar": ("length",)}


class Specimen(Section):
    """Geometry, centred at the origin. cylinder: axis z; prism: length along x, width y, height z;
    bar: a single steel bar along x (its radius is the bar's, under [reinforcement])."""

    shape: Literal["cylinder", "prism", "bar"] = "cylinder"
    diameter: Optional[float] = Field(default=None, gt=0.0, le=5.0, description="m (cylinder)")
    length: Optional[float] = Field(default=None, gt=0.0, le=20.0, description="m, along x (prism, bar)")
    width: Optional[float] = Field(default=None, gt=0.0, le=5.0, description="m, along y (prism)")
    height: Optional[float] = Field(default=None, gt=0.0, le=10.0, description="m, along z (cylinder, prism)")

    @model_validator(mode="after")
    def _keys_for_shape(self) -> "Specimen":
        need = SHAPE_KEYS[self.shape]
        for key in ("diameter", "length", "width", "height"):
            value = getattr(self, key)
            if key in need and value is None:
                raise ValueError(f"{key}: required for shape {self.shape!r} (it needs {', '.join(need)})")
            if key not in need and value is not None:
                raise ValueError(f"{key}: not used by shape {self.shape!r} (it needs {', '.join(need)})")
        return self

    def half_extents(self) -> tuple[float, float, float]:
        """Half sizes (m) of the bounding box along x, y, z (bar: its length only, y = z = 0)."""
        if self.shape == "cylinder":
            return self.diameter / 2.0, self.diameter / 2.0, self.height / 2.0
        if self.shape == "prism":
            return self.length / 2.0, self.width / 2.0, self.height / 2.0
        return self.length / 2.0, 0.0, 0.0


class Grading(Section):
    """Sieve curve: cumulative passing fraction (by volume/mass) at each sieve size (m)."""

    sieve_sizes: list[float] = Field(min_length=1, max_length=64, description="m, strictly increasing")
    passing: list[float] = Field(min_length=1, max_length=64, description="fraction in [0, 1], non-decreasing, last = 1.0")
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
    rolling_friction: Optional[float] = Field(
        default=None, ge=0.0, le=1.0,
        description="mu_r: rolling (spring-dashpot-slider, k_roll = kt) and twisting (Marshall) resistance of "
                    "concrete contacts, the rolling torque limited to mu_r Fn r_eff; default none")


BOND_MODELS = ("bpm", "parallel_bond", "hentz")


class Bonds(Section):
    """Concrete bonds. ``model``: "bpm" maps the parallel-bond quantities onto LAMMPS bpm/rotational;
    "parallel_bond" (PFC's linear parallel bond) and "hentz" (Hentz's cohesive law with softening) run
    in the toolkit's own bond style (see README, "Bond models")."""

    model: Literal["bpm", "parallel_bond", "hentz"] = "bpm"
    gap: float = Field(ge=0.0, le=0.1, description="m, surface gap within which neighbours are bonded")
    radius_multiplier: float = Field(default=1.0, gt=0.0, le=2.0, description="lambda: R_bond = lambda min(Ra, Rb)")
    young_modulus: Optional[float] = Field(default=None, gt=1e6, le=1e12, description="Pa, bond modulus E_b")
    stiffness_ratio: Optional[float] = Field(default=None, ge=1.0, le=100.0, description="kn/ks of the bond")
    tensile_strength: float = Field(gt=0.0, le=1e10, description="Pa, sigma_t (pb_ten; Hentz's T)")
    cohesion: float = Field(gt=0.0, le=1e13, description="Pa, c (pb_coh; Hentz's c)")
    friction_angle: float = Field(default=0.0, ge=0.0, lt=90.0,
                                  description="degrees (pb_fa; Hentz's phi_i); bpm/rotational has no friction term")
    damping_ratio: Optional[float] = Field(default=None, ge=0.0, lt=1.0, description="defaults to contacts.damping_ratio")
    moment_factor: Optional[float] = Field(default=None, ge=0.0, le=1.0,
                                           description="beta (pb_mcf), parallel_bond only; default 1")
    softening: Optional[float] = Field(default=None, ge=0.0, le=100.0,
                                       description="Hentz's softening factor (D_max = D_eq + (softening + 1) F_max / K_n), hentz only; default 0")
    interaction_range: Optional[float] = Field(default=None, ge=1.0, le=2.0,
                                               description="gamma, hentz only: also bond pairs with D <= gamma (Ra + Rb)")

    strength_scatter: Optional[float] = Field(
        default=None, ge=0.0, le=0.5,
        description="coefficient of variation of each bond's sigma_t and c (normal, truncated at 0.1 of the mean, "
                    "drawn per bond from meta.seed); parallel_bond and hentz only")

    @model_validator(mode="after")
    def _keys_of_model(self) -> "Bonds":
        only = {"moment_factor": "parallel_bond", "softening": "hentz", "interaction_range": "hentz"}
        for key, model in only.items():
            if getattr(self, key) is not None and self.model != model:
                raise ValueError(f"{key}: only bonds.model = {model!r} uses it, got model {self.model!r}")
        if self.strength_scatter and self.model == "bpm":
            raise ValueError("strength_scatter: bpm/rotational has one strength per bond type; use bonds.model = "
                             "\"parallel_bond\" or \"hentz\" for a per-bond scatter")
        return self

    @property
    def beta(self) -> float:
        return 1.0 if self.moment_factor is None else self.moment_factor

    @property
    def softening_factor(self) -> float:
        return 0.0 if self.softening is None else self.softening


class LiggghtsPacking(Section):
    """The LIGGGHTS packing stage (``packing.engine = "liggghts"``): insertion into a mesh mould,
    radius growth or gravity settling, servo compaction by the top platen, hold until the servo force
    is steady."""

    compaction: Literal["grow", "pour"] = Field(
        default="grow", description="grow: inserted at reduced radii into the closed mould and grown to full size "
                                    "(to growth_fraction, still loose), then compacted by the servo platen; pour: "
                                    "inserted loose above the bottom platen, settled under gravity, then compacted "
                                    "by the servo platen")
    growth_fraction: float = Field(default=0.6, ge=0.3, le=0.64,
                                   description="grow: solid fraction the particles reach at full size in the closed mould, "
                                               "below jamming, so that the servo platen compacts them from there")
    young_modulus: float = Field(default=1.0e10, gt=1e6, le=1e12,
                                 description="Pa, Hertz contact modulus while LIGGGHTS packs: stiff enough that the "
                                             "overlaps at the servo stress, which the bonding removes, leave flat ends")
    templates_per_bin: int = Field(default=3, ge=1, le=20,
                                   description="constant-radius templates per sieve bin (LIGGGHTS 3.8 has no radius ranges)")
    mesh_edge: Optional[float] = Field(default=None, gt=0.0, le=1.0,
                                       description="m, longest mesh edge of the walls; default 2 x grading.d_min")
    insertion_fraction: float = Field(default=0.25, ge=0.05, le=0.4,
                                      description="solid fraction of the loose insertion (pour: of the volume above the bottom "
                                                  "platen; grow: of the closed mould, at the reduced radii)")
    servo_stress: Optional[float] = Field(default=None, gt=0.0, le=1e8,
                                          description="Pa, compaction stress on the top platen; default half of "
                                                      "packing.locked_in_stress_fraction x material.compressive_strength")
    servo_velocity: float = Field(default=1.0, gt=0.0, le=20.0, description="m/s, the servo platen's speed before it touches")
    servo_contact_velocity: float = Field(default=0.1, gt=0.0, le=5.0,
                                          description="m/s, the servo platen's largest speed in contact (LIGGGHTS auto mode)")
    servo_tolerance: float = Field(default=0.01, gt=0.0, le=0.2, description="hold ends when |F / F_target - 1| stays below this")
    hold_window: int = Field(default=5, ge=1, le=1000, description="consecutive checks within tolerance that end the hold")
    check_every: int = Field(default=1000, ge=10, le=1_000_000, description="steps between servo checks")
    max_steps: int = Field(default=1_000_000, ge=1000, le=100_000_000, description="steps before the compaction gives up")
    friction: float = Field(default=0.0, ge=0.0, le=2.0, description="particle and wall friction while packing")
    restitution: float = Field(default=0.1, gt=0.0, le=1.0, description="coefficient of restitution while packing")


class Packing(Section):
    engine: Literal["lammps", "liggghts"] = Field(
        default="lammps", description="lammps: radius growth in a rigid mould; liggghts: insertion and servo compaction "
                                      "between STL mesh walls, then bonded in LAMMPS")
    liggghts: LiggghtsPacking = LiggghtsPacking()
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


# the test of a [loading] section that names none
DEFAULT_TEST = "uniaxial_compression"
VELOCITY_KEYS = ("platen_velocity", "roller_velocity", "grip_velocity")


class Loading(Section):
    """The [loading] section's keys. Each lab test (``cdem.labtests``) validates a case with its own
    subclass, which sets the class variables below (what its boundary is) and adds its own cross-section
    rules (``check_case``) and its travel to the stop (``travel``). This class itself reads a run
    folder's copy of a case, validated when it ran, without a test's rules."""

    # the boundary of the lab test: its speed's key, the specimen shape it loads, and which optional
    # parts it has (rollers with gravity, a settling hold and bearing zones; glued grips; a stress-rate servo)
    velocity_key: ClassVar[Optional[str]] = None
    shape: ClassVar[Optional[str]] = None
    on_rollers: ClassVar[bool] = False
    glued_grips: ClassVar[bool] = False
    stress_rate_servo: ClassVar[bool] = False

    test: str = Field(default=DEFAULT_TEST, max_length=64, description="the lab test (cdem.labtests lists them)")
    platen_velocity: Optional[float] = Field(default=None, gt=0.0, le=10.0,
                                             description="m/s, each platen (uniaxial compression, Brazilian splitting); "
                                                         "with control = stress_rate the ceiling and the post-peak speed")
    control: Literal["displacement", "stress_rate"] = Field(
        default="displacement", description="uniaxial compression: platens at constant speed, or a servo that keeps the "
                                            "stress rising at stress_rate until the peak, then constant speed")
    stress_rate: Optional[float] = Field(default=None, gt=0.0, le=1e14, description="Pa/s (control = stress_rate)")
    roller_velocity: Optional[float] = Field(default=None, gt=0.0, le=10.0, description="m/s, loading roller(s) down (bending)")
    grip_velocity: Optional[float] = Field(default=None, gt=0.0, le=10.0, description="m/s, each grip outwards (bar or direct tension)")
    grip_depth: Optional[float] = Field(default=None, gt=0.0, le=1.0,
                                        description="m (uniaxial_tension): particles whose centre lies this close to an end "
                                                    "are glued to its grip; default 0.1 x specimen height")
    stop_fraction: float = Field(default=0.7, gt=0.0, lt=1.0, description="stop when stress or force < fraction x peak")
    local_damping: float = Field(default=0.1, ge=0.0, lt=1.0)
    max_strain: float = Field(default=0.05, gt=0.0, le=0.5, description="platen or bar strain at which to stop anyway")
    max_displacement: float = Field(default=0.01, gt=0.0, le=1.0, description="m, jack travel at which a bending test stops anyway")
    gravity: bool = Field(default=False, description="gravity (9.81 m/s^2, -z) during loading")
    hold_steps: int = Field(default=0, ge=0, le=10_000_000, description="steps with stationary rollers/platens before loading (settle under gravity)")
    hold_time: Optional[float] = Field(default=None, gt=0.0, le=1.0,
                                       description="s with stationary rollers before loading, instead of hold_steps: the "
                                                   "same settling time whatever the time step")
    bearing_zone: float = Field(default=0.0, ge=0.0, le=0.5,
                                description="m (bending): concrete bonds whose two particles lie within this distance of a "
                                            "roller's contact line do not break, as under a bearing plate; 0: off")
    timestep_rule: Literal["stability", "eigen", "legacy"] = Field(
        default="stability", description="stability: a guaranteed bound from each bond model's kinematics; eigen: the "
                                         "exact highest frequency of the linearised assembly (Lanczos), a step 1.5-1.7 "
                                         "times longer; legacy: the first rule, 0.2 x sqrt(m / sum k) with bpm's lever "
                                         "arm (README, \"Time step\")")
    timestep_safety: Optional[float] = Field(default=None, gt=0.0, le=1.0,
                                             description="fraction of the rule's step; default 0.8 (stability), 0.2 (legacy)")
    gauge_fraction: float = Field(default=0.25, gt=0.0, lt=0.5, description="gauge slabs at z = +-fraction x height")
    quasi_static_ke_ratio: float = Field(default=0.01, gt=0.0, lt=1.0, description="max kinetic / boundary work before peak")

    @property
    def safety(self) -> float:
        """The fraction of the time step rule's bound in use."""
        from cdem.generator.timestep import DEFAULT_SAFETY  # noqa: PLC0415

        return self.timestep_safety if self.timestep_safety is not None else DEFAULT_SAFETY[self.timestep_rule]

    @model_validator(mode="after")
    def _legacy_safety(self) -> "Loading":
        if self.timestep_rule == "legacy" and self.timestep_safety is not None and self.timestep_safety > 0.5:
            raise ValueError(f"timestep_safety: at most 0.5 with timestep_rule = \"legacy\", got {self.timestep_safety}")
        return self

    @model_validator(mode="after")
    def _boundary_keys(self) -> "Loading":
        if self.hold_time is not None and self.hold_steps:
            raise ValueError(f"hold_time: give the hold in seconds (hold_time) or in steps (hold_steps), not both; "
                             f"got hold_time = {self.hold_time} and hold_steps = {self.hold_steps}")
        want = self.velocity_key
        if want is None:  # a run folder's copy: no test's rules
            return self
        if getattr(self, want) is None:
            raise ValueError(f"{want}: required for test {self.test!r}")
        if not self.on_rollers:
            if self.gravity:
                raise ValueError(f"gravity: only the bending tests apply gravity, not {self.test!r}")
            for key in ("hold_steps", "hold_time"):
                if getattr(self, key):
                    raise ValueError(f"{key}: only the bending tests hold before loading, not {self.test!r}")
            if self.bearing_zone:
                raise ValueError(f"bearing_zone: only the bending tests have rollers, not {self.test!r}")
        if self.grip_depth is not None and not self.glued_grips:
            raise ValueError(f"grip_depth: test {self.test!r} has no glued grips")
        if self.control == "stress_rate" and not self.stress_rate_servo:
            raise ValueError(f"control: test {self.test!r} has no stress-rate servo (only the platens of uniaxial "
                             f"compression have one)")
        for key in VELOCITY_KEYS:
            if key != want and getattr(self, key) is not None:
                raise ValueError(f"{key}: not used by test {self.test!r} (it uses {want})")
        return self

    @property
    def velocity(self) -> float:
        """m/s of the moving boundary (each platen, the loading roller(s), or each grip)."""
        key = self.velocity_key or next(k for k in VELOCITY_KEYS if getattr(self, k) is not None)
        return getattr(self, key)

    def check_case(self, case: "Case") -> None:
        """The lab test's own rules across sections (raise ValueError("dotted.key: ...")); none here."""

    def travel(self, case: "Case") -> Optional[float]:
        """m: how far the moving boundary goes to the loading's maximum strain or displacement (None: unknown)."""
        return None

    def hold_steps_at(self, timestep: float) -> int:
        """Steps of the settling hold at this time step (s): hold_steps, or hold_time / timestep rounded up."""
        if self.hold_time is None:
            return self.hold_steps
        return int(math.ceil(self.hold_time / timestep - 1e-9))


class Roller(Section):
    """A cylinder along y at (x, z): a fixed support or a loading roller moving down."""

    role: Literal["support", "load"]
    x: float = Field(ge=-10.0, le=10.0, description="m")
    z: float = Field(ge=-10.0, le=10.0, description="m, axis height")
    radius: float = Field(gt=0.0, le=1.0, description="m")


class Steel(Section):
    """Steel of bars and stirrups, elastic-perfectly plastic in tension and compression, in one of two bonds:
    ``cdem`` (the toolkit's bond style: axial, shear, bending and twisting springs, each capped at its yield:
    f_y A, the shear yield x A, the plastic moment f_y 4 R^3 / 3 and the twist c 2 pi R^3 / 3) or ``bpm``
    (LAMMPS' bpm/spring/plastic: an axial spring only). By default the concrete's bond style decides:
    ``cdem`` for bonds.model parallel_bond or hentz, ``bpm`` for bpm and for a bare bar."""

    bond: Optional[Literal["cdem", "bpm"]] = Field(default=None, description="steel bond: cdem or bpm (default: as the concrete)")
    young_modulus: float = Field(default=210e9, gt=1e9, le=1e13, description="Pa")
    poisson_ratio: float = Field(default=0.25, ge=0.0, lt=0.5, description="cdem: sets kn/ks = 2 (1 + nu); bpm: recorded only")
    yield_strength: float = Field(gt=1e6, le=1e10, description="Pa")
    shear_yield_strength: Optional[float] = Field(default=None, gt=1e5, le=1e10,
                                                  description="Pa, cdem only (default yield_strength / sqrt(3), von Mises)")
    fracture_strain: float = Field(default=0.1, gt=0.0, le=1.0, description="bond strain at which steel breaks")
    density: float = Field(default=8050.0, gt=100.0, le=30000.0, description="kg/m^3 of the bar (mass per length preserved)")
    damping_ratio: float = Field(default=0.5, ge=0.0, lt=1.0, description="fraction of critical damping of the axial spring")

    @model_validator(mode="after")
    def _plastic_before_fracture(self) -> "Steel":
        if self.yield_strength / self.young_modulus >= self.fracture_strain:
            raise ValueError(f"fracture_strain: must exceed the yield strain yield_strength / young_modulus "
                             f"({self.yield_strength / self.young_modulus:.3g}), got {self.fracture_strain}")
        return self


class Interface(Section):
    """Steel-concrete bonds, parallel-bond quantities as in [bonds]: bpm/rotational beside bpm concrete; in
    bond style cdem the concrete's bond model (parallel bond or Hentz) with these constants, its own bond type."""

    gap: float = Field(ge=0.0, le=0.05, description="m, surface gap within which steel and concrete are bonded")
    young_modulus: float = Field(gt=1e6, le=1e13, description="Pa")
    stiffness_ratio: float = Field(ge=1.0, le=100.0, description="kn/ks")
    tensile_strength: float = Field(gt=0.0, le=1e10, description="Pa")
    cohesion: float = Field(gt=0.0, le=1e13, description="Pa")
    friction_angle: float = Field(default=0.0, ge=0.0, lt=90.0, description="degrees (recorded; no friction term in bpm/rotational)")
    friction: float = Field(default=0.364, ge=0.0, le=10.0, description="contact friction steel-concrete after breakage")
    damping_ratio: float = Field(default=0.5, ge=0.0, lt=1.0)


class Bar(Section):
    """A straight bar along x: a line of overlapping spheres of the bar's radius at the given pitch."""

    radius: float = Field(gt=0.0, le=0.1, description="m")
    pitch: float = Field(gt=0.0, le=0.2, description="m, centre spacing (<= 2 radius: spheres overlap)")
    y: float = Field(default=0.0, ge=-5.0, le=5.0, description="m, axis")
    z: float = Field(default=0.0, ge=-5.0, le=5.0, description="m, axis")
    x_start: Optional[float] = Field(default=None, description="m, first centre (default: the specimen's end + radius)")
    x_end: Optional[float] = Field(default=None, description="m, last centre at most (default: the other end - radius)")

    @model_validator(mode="after")
    def _continuous(self) -> "Bar":
        if self.pitch > 2.0 * self.radius:
            raise ValueError(f"pitch: must be <= 2 x radius ({2 * self.radius:g} m) for a continuous bar, got {self.pitch}")
        if self.x_start is not None and self.x_end is not None and self.x_end <= self.x_start:
            raise ValueError(f"x_end: must exceed x_start ({self.x_start}), got {self.x_end}")
        return self


class Stirrups(Section):
    """Rectangular hoops in y-z planes at x = x_first + k pitch: spheres on a grid along the hoop's edges."""

    count: int = Field(ge=1, le=10_000)
    x_first: float = Field(ge=-10.0, le=10.0, description="m")
    pitch: float = Field(gt=0.0, le=10.0, description="m, along x")
    y_min: float
    y_max: float
    z_min: float
    z_max: float
    sphere_radius: float = Field(gt=0.0, le=0.1, description="m")
    spacing: float = Field(gt=0.0, le=0.2, description="m, grid spacing along the hoop (<= 2 sphere_radius)")

    @model_validator(mode="after")
    def _hoop(self) -> "Stirrups":
        if self.y_max <= self.y_min:
            raise ValueError(f"y_max: must exceed y_min ({self.y_min}), got {self.y_max}")
        if self.z_max <= self.z_min:
            raise ValueError(f"z_max: must exceed z_min ({self.z_min}), got {self.z_max}")
        if self.spacing > 2.0 * self.sphere_radius:
            raise ValueError(f"spacing: must be <= 2 x sphere_radius ({2 * self.sphere_radius:g} m) for a continuous hoop, got {self.spacing}")
        if self.count > 1 and self.pitch < 2.0 * self.sphere_radius:
            raise ValueError(f"pitch: hoops overlap (pitch {self.pitch} m < 2 x sphere_radius = {2 * self.sphere_radius:g} m)")
        return self


class Reinforcement(Section):
    bars: list[Bar] = Field(default_factory=list, max_length=64)
    stirrups: Optional[Stirrups] = None


class Output(Section):
    history_every: int = Field(default=200, ge=1, le=10_000_000, description="steps between history rows")
    history_interval: Optional[float] = Field(default=None, gt=0.0, le=1.0,
                                              description="s between history rows, instead of history_every: the same "
                                                          "spacing in time whatever the time step (rounded to whole "
                                                          "multiples of energy_every steps)")
    dump_every: int = Field(default=0, ge=0, le=100_000_000, description="steps; 0 = first and last state only")
    checkpoint_every: int = Field(default=20_000, ge=0, le=100_000_000, description="steps; 0 = none")
    # the energy budget's powers of the walls, local damping and gravity: one sample every this many
    # steps, averaged over each history chunk. 1 = every step (exact), which costs the engine 65 %
    # more time per step on the 4,300-particle cylinder; every 10 steps costs 8 % (measured)
    energy_every: int = Field(default=10, ge=1, le=10_000, description="steps; must divide history_every")

    @model_validator(mode="after")
    def _energy_every_divides_chunk(self):
        if self.history_interval is not None:
            if "history_every" in self.model_fields_set:
                raise ValueError(f"history_interval: give the row spacing in seconds (history_interval) or in steps "
                                 f"(history_every), not both; got history_interval = {self.history_interval} and "
                                 f"history_every = {self.history_every}")
        elif self.history_every % self.energy_every:
            raise ValueError(f"energy_every: must divide history_every ({self.history_every}), got {self.energy_every}")
        return self

    def chunk_steps(self, timestep: float) -> int:
        """Steps per history row at this time step (s): history_every, or history_interval / timestep
        rounded to the nearest multiple of energy_every (at least one)."""
        if self.history_interval is None:
            return self.history_every
        return max(1, round(self.history_interval / (timestep * self.energy_every))) * self.energy_every


class MeasurementSphere(Section):
    """A measurement sphere of the post-processing: stress, strain, porosity and coordination inside."""

    name: str = Field(default="", pattern=r"^[A-Za-z0-9_.-]{0,32}$")
    centre: list[float] = Field(min_length=3, max_length=3, description="m, (x, y, z)")
    radius: float = Field(gt=0.0, le=1.0, description="m")


class Reference(Section):
    """Published figures to compare with (never used by the simulation)."""

    source: str = Field(default="", max_length=2000)
    peak_stress: Optional[float] = Field(default=None, gt=0.0, description="Pa")
    strain_at_peak: Optional[float] = Field(default=None, gt=0.0)
    peak_force: Optional[float] = Field(default=None, gt=0.0, description="N")
    displacement_at_peak: Optional[float] = Field(default=None, gt=0.0, description="m, jack travel")

    @field_validator("source")
    @classmethod
    def _text(cls, v: str) -> str:
        return free_text(v)


LoadingT = TypeVar("LoadingT", bound=Loading)


class Case(Section, Generic[LoadingT]):
    """A whole case; ``Case[S]`` validates its [loading] with the lab test's section ``S`` (``parse_case``)."""

    meta: Meta
    specimen: Specimen
    grading: Optional[Grading] = None
    material: Optional[Material] = None
    contacts: Optional[Contacts] = None
    bonds: Optional[Bonds] = None
    packing: Packing = Packing()
    loading: LoadingT
    rollers: list[Roller] = Field(default_factory=list, max_length=4)
    steel: Optional[Steel] = None
    interface: Optional[Interface] = None
    reinforcement: Reinforcement = Reinforcement()
    output: Output = Output()
    spheres: list[MeasurementSphere] = Field(default_factory=list, max_length=64)
    reference: Reference = Reference()

    @model_validator(mode="after")
    def _cross(self) -> "Case":
        check_case(self)
        return self

    @property
    def has_concrete(self) -> bool:
        return self.specimen.shape != "bar"

    @property
    def has_steel(self) -> bool:
        r = self.reinforcement
        return bool(r.bars) or r.stirrups is not None

    @property
    def steel_bond(self) -> str | None:
        """'cdem' or 'bpm': the bond the steel runs with (None without steel)."""
        if self.steel is None:
            return None
        if self.steel.bond is not None:
            return self.steel.bond
        return "cdem" if self.bonds is not None and self.bonds.model != "bpm" else "bpm"

    @property
    def own_bond_style(self) -> bool:
        """True when the deck runs the toolkit's bond style (cdem concrete or cdem steel)."""
        return (self.bonds is not None and self.bonds.model != "bpm") or (self.has_steel and self.steel_bond == "cdem")

    @property
    def steel_shear_yield(self) -> float:
        """Pa: the steel's shear yield stress (von Mises f_y / sqrt(3) unless given)."""
        st = self.steel
        return st.shear_yield_strength if st.shear_yield_strength is not None else st.yield_strength / math.sqrt(3.0)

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


def check_case(case: "Case") -> None:
    """Cross-section rules; each failure names its dotted key."""
    s, L = case.specimen, case.loading
    want = L.shape
    if want is not None and s.shape != want:
        raise ValueError(f"specimen.shape: test {L.test!r} needs shape {want!r}, got {s.shape!r}")
    if case.has_concrete:
        for key in ("grading", "material", "contacts", "bonds"):
            if getattr(case, key) is None:
                raise ValueError(f"{key}: section required for a concrete specimen")
        largest = case.grading.sieve_sizes[-1]
        smallest_side = min(v for v in (s.diameter, s.width, s.height) if v is not None)
        side = "diameter" if s.shape == "cylinder" else ("width" if s.width == smallest_side else "height")
        if largest >= smallest_side:
            raise ValueError(f"grading.sieve_sizes: largest particle ({largest} m) must be smaller than specimen.{side} ({smallest_side} m)")
    if case.has_steel and case.steel is None:
        raise ValueError("steel: section required when [reinforcement] has bars or stirrups")
    if case.has_steel and case.has_concrete and case.interface is None:
        raise ValueError("interface: section required (steel-concrete bonds) when a concrete specimen has reinforcement")
    if case.has_steel and case.has_concrete and case.bonds.model == "bpm" and case.steel_bond == "cdem":
        raise ValueError("steel.bond: 'cdem' steel needs concrete in the same bond style (bonds.model 'parallel_bond' "
                         "or 'hentz'); bonds.model 'bpm' takes steel.bond = 'bpm' (bpm/spring/plastic)")
    if case.has_steel and case.has_concrete and case.bonds.model != "bpm" and case.steel_bond == "bpm":
        raise ValueError(f"steel.bond: bonds.model {case.bonds.model!r} has no bpm/spring/plastic steel (its bond style "
                         f"is cdem); use steel.bond = 'cdem' (or leave it out)")
    if case.has_steel and case.has_concrete and case.interface is not None and case.steel is not None:
        _check_interface(case)
    if s.shape == "cylinder" and case.has_steel:
        raise ValueError("reinforcement: only prisms and bars take reinforcement")
    if L.control == "stress_rate" and L.stress_rate is None:
        raise ValueError("loading.stress_rate: required with control = 'stress_rate' (Pa/s)")
    if L.control == "displacement" and L.stress_rate is not None:
        raise ValueError("loading.stress_rate: only used with control = 'stress_rate'")
    if case.packing.engine == "liggghts" and (case.has_steel or not case.has_concrete):
        raise ValueError("packing.engine: 'liggghts' packs plain concrete cylinders and prisms; "
                         "reinforced specimens and bars use 'lammps'")
    lg = case.packing.liggghts
    if case.packing.engine == "liggghts" and lg.compaction == "grow" and lg.insertion_fraction >= lg.growth_fraction:
        raise ValueError(f"packing.liggghts.insertion_fraction: with compaction = 'grow' it must be below "
                         f"packing.liggghts.growth_fraction ({lg.growth_fraction:g}; the particles grow from the one to "
                         f"the other), got {lg.insertion_fraction}")
    if L.velocity_key is not None and not L.on_rollers and case.rollers:
        raise ValueError(f"rollers: not used by test {L.test!r}")
    L.check_case(case)
    _check_reinforcement(case)
    _check_budget(case)
    half = s.half_extents()
    for i, sp in enumerate(case.spheres):
        for k, axis in enumerate("xyz"):
            if abs(sp.centre[k]) >= half[k] and half[k] > 0:
                raise ValueError(f"spheres[{i}].centre: {axis} = {sp.centre[k]:g} m lies outside the specimen "
                                 f"(|{axis}| must be < {half[k]:g} m)")


def estimated_particles(case: "Case") -> int:
    """Expected concrete particle count of the sieve curve (eq. 3.1 per bin), before any sampling."""
    from cdem.generator.grading import particle_counts, size_bins  # noqa: PLC0415

    g = case.grading
    bins = size_bins(g.sieve_sizes, g.passing, g.d_min)
    return int(sum(particle_counts(bins, specimen_volume(case) * (1.0 - g.porosity))))


def _check_interface(case: "Case") -> None:
    """The steel-concrete bond is the weakest link between the two: it may not be stronger than the bar it
    holds (steel.yield_strength), and in bond style cdem not stiffer than the steel."""
    f, st = case.interface, case.steel
    for key in ("tensile_strength", "cohesion"):
        v = getattr(f, key)
        if v > st.yield_strength:
            raise ValueError(f"interface.{key}: must not exceed steel.yield_strength ({st.yield_strength:g} Pa): "
                             f"the bond would be stronger than the bar it holds; got {v:g} Pa")
    if case.steel_bond == "cdem" and f.young_modulus > st.young_modulus:
        raise ValueError(f"interface.young_modulus: must not exceed steel.young_modulus ({st.young_modulus:g} Pa), "
                         f"got {f.young_modulus:g} Pa")


def estimated_timestep(case: "Case") -> float:
    """s, the order of the loading step: 0.5 x safety x r sqrt(rho / E) of the smallest sphere with the
    stiffest modulus (the specimen's own rule, applied later, is within a factor of a few of it)."""
    safety = case.loading.safety
    candidates = []
    if case.has_concrete:
        modulus = max(case.contact_modulus, case.bond_modulus)
        candidates.append(case.grading.d_min / 2.0 * math.sqrt(case.material.density / modulus))
    if case.has_steel:
        radii = [b.radius for b in case.reinforcement.bars]
        if case.reinforcement.stirrups is not None:
            radii.append(case.reinforcement.stirrups.sphere_radius)
        candidates.append(min(radii) * math.sqrt(case.steel.density / case.steel.young_modulus))
    return 0.5 * safety * min(candidates)


def estimated_loading_steps(case: "Case") -> Optional[float]:
    """Steps to the loading's maximum strain or jack travel at the estimated step (None: the section has no test)."""
    travel = case.loading.travel(case)
    return None if travel is None else travel / (case.loading.velocity * estimated_timestep(case))


def _check_budget(case: "Case") -> None:
    """Refuse what could never finish: more particles than allowed, loadings or packings of too many steps."""
    if case.has_concrete:
        n = estimated_particles(case)
        if n > case.grading.max_particles:
            raise ValueError(f"grading.max_particles: the sieve curve gives about {n:,} particles in this specimen "
                             f"(eq. 3.1), more than max_particles = {case.grading.max_particles:,}; raise it (at most "
                             f"20,000,000) or coarsen grading.d_min")
        p = case.packing
        steps = p.growth_increments * p.steps_per_increment + p.max_relax_steps
        if p.engine == "lammps" and steps > MAX_PACKING_STEPS:
            raise ValueError(f"packing.steps_per_increment: growth_increments x steps_per_increment + max_relax_steps "
                             f"= {steps:,} packing steps, more than the {MAX_PACKING_STEPS:,} allowed")
    steps = estimated_loading_steps(case)
    if steps is None:
        return
    key = f"loading.{case.loading.velocity_key}"
    if steps > MAX_LOADING_STEPS:
        raise ValueError(f"{key}: about {steps:.3g} steps to the maximum {'displacement' if case.loading.on_rollers else 'strain'} "
                         f"at this velocity (time step about {estimated_timestep(case):.2g} s), more than the "
                         f"{MAX_LOADING_STEPS:,} allowed; raise the velocity or lower the maximum")
    chunk = case.output.chunk_steps(estimated_timestep(case))
    if steps < MIN_CHUNKS * chunk:
        key = "output.history_every" if case.output.history_interval is None else "output.history_interval"
        raise ValueError(f"{key}: {chunk:,} steps per history row, but the whole loading takes about "
                         f"{steps:.3g} steps; at least {MIN_CHUNKS} rows are needed (the stop criterion is checked once a row)")


def _check_reinforcement(case: "Case") -> None:
    s = case.specimen
    hx, hy, hz = s.half_extents()
    tol = 1e-9
    for i, b in enumerate(case.reinforcement.bars):
        key = f"reinforcement.bars[{i}]"
        if s.shape == "prism":
            if abs(b.y) + b.radius > hy + tol:
                raise ValueError(f"{key}.y: bar outside the section (|y| + radius must be <= width/2 = {hy:g} m), got y = {b.y}")
            if abs(b.z) + b.radius > hz + tol:
                raise ValueError(f"{key}.z: bar outside the section (|z| + radius must be <= height/2 = {hz:g} m), got z = {b.z}")
        for end in ("x_start", "x_end"):
            v = getattr(b, end)
            if v is not None and abs(v) + b.radius > hx + tol:
                raise ValueError(f"{key}.{end}: bar end outside the specimen (|x| + radius must be <= length/2 = {hx:g} m), got {v}")
    st = case.reinforcement.stirrups
    if st is not None:
        key = "reinforcement.stirrups"
        r = st.sphere_radius
        if min(st.y_min, -st.y_max) - r < -hy - tol or max(st.y_max, -st.y_min) + r > hy + tol:
            raise ValueError(f"{key}.y_min: hoop outside the section (y_min - r >= {-hy:g} and y_max + r <= {hy:g} m needed)")
        if st.z_min - r < -hz - tol or st.z_max + r > hz + tol:
            raise ValueError(f"{key}.z_min: hoop outside the section (z_min - r >= {-hz:g} and z_max + r <= {hz:g} m needed)")
        x_last = st.x_first + (st.count - 1) * st.pitch
        if st.x_first - r < -hx - tol or x_last + r > hx + tol:
            raise ValueError(f"{key}.x_first: hoops from x = {st.x_first:g} to {x_last:g} m leave the specimen (length/2 = {hx:g} m)")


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
        if sub is not None and isinstance(value, list):
            out[name] = [_coerce_ints(sub, v) for v in value]
        elif sub is not None:
            out[name] = _coerce_ints(sub, value)
        elif _wants_float(ann) and isinstance(value, int) and not isinstance(value, bool):
            out[name] = float(value)
        elif _wants_float_list(ann) and isinstance(value, list):
            out[name] = [float(v) if isinstance(v, int) and not isinstance(v, bool) else v for v in value]
    return out


def _section_type(ann):
    """The section model behind ``Model``, ``Optional[Model]`` or ``list[Model]``, else None."""
    for cand in (ann, *typing.get_args(ann)):
        if isinstance(cand, type) and issubclass(cand, BaseModel):
            return cand
    return None


def _wants_float(ann) -> bool:
    return ann is float or ann == Optional[float]


def _wants_float_list(ann) -> bool:
    return ann == list[float]


_FIELD_PREFIX = re.compile(r"^([a-z_][a-z0-9_.\[\]]*): ")


class FolderLoading(Loading):
    """A run folder's copy of a [loading] section, validated with its lab test's rules when it ran: the
    common keys are read and checked as ever, the test's own keys are kept as they are."""

    model_config = ConfigDict(extra="allow")


def loading_section(data: dict[str, Any], path: str, sections: Optional[dict[str, type[Loading]]]) -> type[Loading]:
    """The [loading] section class of the test the case names: ``sections`` maps test names to the lab
    tests' sections (``cdem.labtests.SECTIONS``); None takes ``FolderLoading`` (a run folder's copy)."""
    if sections is None:
        return FolderLoading
    loading = data.get("loading") if isinstance(data, dict) else None
    test = loading.get("test", DEFAULT_TEST) if isinstance(loading, dict) else DEFAULT_TEST
    if not isinstance(test, str) or test not in sections:
        raise CaseError(path, [("loading.test", f"unknown test {test!r}; the lab tests are {', '.join(sorted(sections))}")])
    return sections[test]


def parse_case(data: dict[str, Any], path: str = "<case>", *, sections: Optional[dict[str, type[Loading]]]) -> Case:
    """Validate a parsed TOML mapping with the [loading] section of its test (``loading_section``);
    raise CaseError naming every bad key."""
    model = Case[loading_section(data, path, sections)]
    try:
        return model.model_validate(_coerce_ints(model, data))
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


CASE_FILE_LIMIT = 1_000_000  # bytes: a case file is a few kB
MAX_NESTING = 8  # tables and arrays within each other
MAX_BASES = 8  # meta.base files in one chain


def _depth(value: Any) -> int:
    """Nesting depth of parsed TOML (tables and arrays), without recursion."""
    deepest, stack = 0, [(value, 0)]
    while stack:
        node, level = stack.pop()
        deepest = max(deepest, level)
        if isinstance(node, dict):
            stack.extend((v, level + 1) for v in node.values())
        elif isinstance(node, list):
            stack.extend((v, level + 1) for v in node)
    return deepest


def _read_toml(path: Path, label: str) -> dict[str, Any]:
    from cdem.io import UnreadableFile, read_user_text  # noqa: PLC0415

    where = "" if str(path) == label else f"base file {path}: "
    try:
        text = read_user_text(path, CASE_FILE_LIMIT)
    except UnreadableFile as exc:
        raise CaseError(label, [("", f"case file: {exc}")]) from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise CaseError(label, [("", f"{where}not valid TOML: {exc}")]) from None
    except RecursionError:
        raise CaseError(label, [("", f"{where}arrays or tables nested too deeply (at most {MAX_NESTING} levels)")]) from None
    if _depth(data) > MAX_NESTING:
        raise CaseError(label, [("", f"{where}arrays or tables nested too deeply (at most {MAX_NESTING} levels)")])
    return data


def _merge(base: dict[str, Any], over: dict[str, Any], top: bool = True) -> dict[str, Any]:
    """``over`` on top of ``base``: tables merge key by key, anything else (numbers, arrays) is
    replaced; a [loading] table that names its ``test`` replaces the base's whole (another test
    takes other keys) and drops the base's [reference] unless this file has its own."""
    out = dict(base)
    if top and "test" in over.get("loading", {}) and "reference" not in over:
        out.pop("reference", None)  # the base's reference values belong to the base's test
    for key, value in over.items():
        whole = top and key == "loading" and isinstance(value, dict) and "test" in value
        mergeable = isinstance(value, dict) and isinstance(out.get(key), dict) and not whole
        out[key] = _merge(out[key], value, top=False) if mergeable else value
    return out


def resolved_case_data(path: str | Path) -> dict[str, Any]:
    """The case file's TOML with its ``meta.base`` chain applied: ``base`` names another case file
    (relative to this one) whose keys this file overrides, table by table."""
    path = Path(path)
    label = str(path)
    data = _read_toml(path, label)
    seen = [path.resolve()]
    while isinstance(data.get("meta"), dict) and "base" in data["meta"]:
        base_name = data["meta"].pop("base")
        if not isinstance(base_name, str):
            raise CaseError(label, [("meta.base", f"must be a file name (string), got {base_name!r}")])
        base_path = (seen[-1].parent / base_name).resolve()
        if base_path in seen:
            raise CaseError(label, [("meta.base", f"{base_name}: the base chain comes back to {base_path}")])
        seen.append(base_path)
        if len(seen) > MAX_BASES + 1:
            raise CaseError(label, [("meta.base", f"more than {MAX_BASES} base files in one chain")])
        base = _read_toml(base_path, label)
        _rebase_calibration(base, base_path.parent, path.parent)
        data = _merge(base, data)
    return data


def _rebase_calibration(data: dict[str, Any], declared_in: Path, case_dir: Path) -> None:
    """A base file's ``meta.calibration`` is relative to the base file: make it relative to the case file."""
    meta = data.get("meta")
    if isinstance(meta, dict) and isinstance(meta.get("calibration"), str):
        meta["calibration"] = os.path.relpath((declared_in / meta["calibration"]).resolve(), case_dir.resolve())


def load_case(path: str | Path, *, sections: Optional[dict[str, type[Loading]]]) -> Case:
    """Read and validate a case file (with its ``meta.base`` chain, if any); ``sections`` as in
    ``parse_case`` (``cdem.labtests.load_case`` passes the lab tests')."""
    return parse_case(resolved_case_data(path), str(path), sections=sections)


# keys added after case hashes were first recorded: at their defaults they leave a case's hash (and
# its cached specimens and run folders) as it was
LATER_KEYS = {("loading", "control"): "displacement", ("loading", "stress_rate"): None}


def _hashed_dump(case: Case) -> dict[str, Any]:
    """The case as hashed: the LIGGGHTS settings count only when LIGGGHTS packs, later keys only when set."""
    d = case.model_dump(mode="json")
    d["meta"].pop("calibration", None)  # where the record lies is not what the case computes
    if d["packing"]["engine"] == "lammps":
        d["packing"] = {k: v for k, v in d["packing"].items() if k != "liggghts"}
    for (section, key), default in LATER_KEYS.items():
        if d.get(section) is not None and d[section].get(key, default) == default:
            d[section].pop(key, None)
    return d


def case_hash(case: Case) -> str:
    """Stable hash of the validated case (independent of comments and key order)."""
    blob = json.dumps(_hashed_dump(case), sort_keys=True).encode()
    return hashlib.sha256(blob).hexdigest()[:16]


def specimen_hash(case: Case) -> str:
    """Hash of what decides the specimen (seed, geometry, grading, packing, bonding gaps, density, steel layout)."""
    d = _hashed_dump(case)
    keep = {"seed": d["meta"]["seed"], "specimen": d["specimen"], "grading": d["grading"], "packing": d["packing"],
            "gap": (d["bonds"] or {}).get("gap"), "density": (d["material"] or {}).get("density"),
            "strength": (d["material"] or {}).get("compressive_strength"),
            "reinforcement": d["reinforcement"], "interface_gap": (d["interface"] or {}).get("gap"),
            "steel_density": (d["steel"] or {}).get("density")}
    if (d["bonds"] or {}).get("interaction_range") is not None:
        keep["interaction_range"] = d["bonds"]["interaction_range"]
    return hashlib.sha256(json.dumps(keep, sort_keys=True).encode()).hexdigest()[:16]


def with_changes(case: Case, changes: dict[str, Any], path: str = "<case>") -> Case:
    """A copy of the case with dotted keys replaced (revalidated). Only the keys the case set are carried
    over, so defaults that exclude one another (history_every beside history_interval) stay unset."""
    data = case.model_dump(mode="python", exclude_unset=True)
    for dotted, value in changes.items():
        node = data
        keys = dotted.split(".")
        for key in keys[:-1]:
            node = node.setdefault(key, {})
        node[keys[-1]] = value
    return parse_case(data, path, sections={case.loading.test: type(case.loading)})


def bending_geometry(case: Case) -> dict[str, float]:
    """Span L (between the supports), shear span a (support to the nearest loading roller), width b and
    depth d of a bending case, all in m."""
    sup = sorted(r.x for r in case.rollers if r.role == "support")
    loads = [r.x for r in case.rollers if r.role == "load"]
    a = min(min(x - sup[0], sup[1] - x) for x in loads)
    return {"span_m": sup[1] - sup[0], "shear_span_m": a, "width_m": case.specimen.width, "depth_m": case.specimen.height}


def first_bending_period(case: Case) -> float:
    """s: period of the first bending mode of a bending case's beam, simply supported on its span.

    A Timoshenko beam of the concrete's macro E and nu (``material``) and the packed mass per unit
    length (density x (1 - porosity) x b h; the bars left out): the Euler-Bernoulli bending mode and
    the shear mode, (pi/L)^2 sqrt(E I / rho A) and (pi/L) sqrt(k G / rho) with k = 5/6, are combined
    by Dunkerley's rule, 1/w^2 = 1/w_b^2 + 1/w_s^2. It sets the time scales of the settling hold
    and of the rollers' start (generator.loading)."""
    g = bending_geometry(case)
    m = case.material
    span, h = g["span_m"], g["depth_m"]
    rho = m.density * (1.0 - case.grading.porosity)
    w_bend = (math.pi / span) ** 2 * math.sqrt(m.young_modulus * h**2 / (12.0 * rho))
    shear_modulus = m.young_modulus / (2.0 * (1.0 + m.poisson_ratio))
    w_shear = (math.pi / span) * math.sqrt(5.0 / 6.0 * shear_modulus / rho)
    omega = 1.0 / math.sqrt(1.0 / w_bend**2 + 1.0 / w_shear**2)
    return 2.0 * math.pi / omega


def specimen_volume(case: Case) -> float:
    """m^3 of the specimen's envelope (a bar: its cylinder)."""
    s = case.specimen
    if s.shape == "cylinder":
        return math.pi * (s.diameter / 2.0) ** 2 * s.height
    if s.shape == "prism":
        return s.length * s.width * s.height
    r = case.reinforcement.bars[0].radius
    return math.pi * r**2 * s.length
