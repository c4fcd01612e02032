"""The [loading] section and its rollers: what every lab test shares (SI units). A lab test
(``cdem.labtests``) validates a case with its own subclass of ``Loading``."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, ClassVar, Literal, Optional

from pydantic import (
    ConfigDict,
    Field,
    model_validator,
)

from cdem.generator.sections import Section
from cdem.generator.timestep import DEFAULT_SAFETY

DEFAULT_TEST = "uniaxial_compression"
VELOCITY_KEYS = ("platen_velocity", "roller_velocity", "grip_velocity")

if TYPE_CHECKING:  # annotations only: the case module imports this one
    from cdem.generator.case import Case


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
    cmod_servo: ClassVar[bool] = False  # a clip gauge that can drive the loading roller (notched beams)
    adaptive_rate_supported: ClassVar[bool] = False  # the runner can set the boundary's speed between chunks

    test: str = Field(default=DEFAULT_TEST, max_length=64, description="the lab test (cdem.labtests lists them)")
    platen_velocity: Optional[float] = Field(
        default=None,
        gt=0.0,
        le=10.0,
        description="m/s, each platen (uniaxial compression, Brazilian splitting); "
        "with control = stress_rate the ceiling and the post-peak speed",
    )
    control: Literal["displacement", "stress_rate", "cmod"] = Field(
        default="displacement",
        description="displacement: the boundary at constant speed; stress_rate (uniaxial "
        "compression): a servo that keeps the stress rising at stress_rate until the "
        "peak, then constant speed; cmod (notched bending): a servo on the roller's "
        "speed that opens the crack mouth at cmod_rate",
    )
    stress_rate: Optional[float] = Field(default=None, gt=0.0, le=1e14, description="Pa/s (control = stress_rate)")
    cmod_rate: Optional[float] = Field(
        default=None,
        gt=0.0,
        le=1.0,
        description="m/s of crack mouth opening (control = cmod); roller_velocity is the roller's ceiling",
    )
    roller_velocity: Optional[float] = Field(
        default=None, gt=0.0, le=10.0, description="m/s, loading roller(s) down (bending)"
    )
    grip_velocity: Optional[float] = Field(
        default=None, gt=0.0, le=10.0, description="m/s, each grip outwards (bar or direct tension)"
    )
    grip_depth: Optional[float] = Field(
        default=None,
        gt=0.0,
        le=1.0,
        description="m (uniaxial_tension): particles whose centre lies this close to an end "
        "are glued to its grip; default 0.1 x specimen height",
    )
    stop_fraction: float = Field(default=0.7, gt=0.0, lt=1.0, description="stop when stress or force < fraction x peak")
    stop_confirm_travel: float = Field(
        default=0.25,
        ge=0.0,
        le=5.0,
        description="the stop counts once the load has stayed below stop_fraction x peak over this fraction of the "
        "travel to the peak, or has fallen below half of it: a local drop that recovers does not end the "
        "run (0: two rows below the fraction suffice)",
    )
    local_damping: float = Field(default=0.1, ge=0.0, lt=1.0)
    max_strain: float = Field(default=0.05, gt=0.0, le=0.5, description="platen or bar strain at which to stop anyway")
    max_displacement: float = Field(
        default=0.01, gt=0.0, le=1.0, description="m, jack travel at which a bending test stops anyway"
    )
    gravity: bool = Field(default=False, description="gravity (9.81 m/s^2, -z) during loading")
    hold_steps: int = Field(
        default=0,
        ge=0,
        le=10_000_000,
        description="steps with stationary rollers/platens before loading (settle under gravity)",
    )
    hold_time: Optional[float] = Field(
        default=None,
        gt=0.0,
        le=1.0,
        description="s with stationary rollers before loading, instead of hold_steps: the "
        "same settling time whatever the time step",
    )
    bearing_zone: float = Field(
        default=0.0,
        ge=0.0,
        le=0.5,
        description="m (bending): concrete bonds whose two particles lie within this distance of a "
        "roller's contact line do not break, as under a bearing plate; 0: off",
    )
    timestep_rule: Literal["stability", "eigen", "legacy"] = Field(
        default="stability",
        description="stability: a guaranteed bound from each bond model's kinematics; eigen: the "
        "exact highest frequency of the linearised assembly (Lanczos), a step 1.5-1.7 "
        "times longer; legacy: the first rule, 0.2 x sqrt(m / sum k) with bpm's lever "
        'arm (docs/method/step-by-step.md, "Time step")',
    )
    timestep_safety: Optional[float] = Field(
        default=None, gt=0.0, le=1.0, description="fraction of the rule's step; default 0.8 (stability), 0.2 (legacy)"
    )
    gauge_fraction: float = Field(default=0.25, gt=0.0, lt=0.5, description="gauge slabs at z = +-fraction x height")
    quasi_static_ke_ratio: float = Field(
        default=0.01, gt=0.0, lt=1.0, description="max kinetic / boundary work before peak"
    )
    adaptive_rate: Optional[float] = Field(
        default=None,
        gt=1.0,
        le=20.0,
        description="up to this multiple of the loading speed while no bond is damaged and the kinetic energy is low, "
        "back to the case's speed when bonds break or soften (uniaxial compression and bending under "
        'displacement control; docs/validation/speed.md, "Adaptive loading rate")',
    )

    @property
    def safety(self) -> float:
        """The fraction of the time step rule's bound in use."""
        return self.timestep_safety if self.timestep_safety is not None else DEFAULT_SAFETY[self.timestep_rule]

    @model_validator(mode="after")
    def _legacy_safety(self) -> Loading:
        if self.timestep_rule == "legacy" and self.timestep_safety is not None and self.timestep_safety > 0.5:
            raise ValueError(f'timestep_safety: at most 0.5 with timestep_rule = "legacy", got {self.timestep_safety}')
        return self

    @model_validator(mode="after")
    def _boundary_keys(self) -> Loading:
        if self.hold_time is not None and self.hold_steps:
            raise ValueError(
                f"hold_time: give the hold in seconds (hold_time) or in steps (hold_steps), not both; "
                f"got hold_time = {self.hold_time} and hold_steps = {self.hold_steps}"
            )
        want = self.velocity_key
        if want is None:  # a run folder's copy: no test's rules
            return self
        if self.adaptive_rate is not None and not self.adaptive_rate_supported:
            raise ValueError(
                f"adaptive_rate: only uniaxial compression and three- and four-point bending take it, "
                f"got test {self.test!r}"
            )
        if self.adaptive_rate is not None and getattr(self, "control", "displacement") != "displacement":
            raise ValueError(f"adaptive_rate: only under displacement control, got control = {self.control!r}")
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
            raise ValueError(
                f"control: test {self.test!r} has no stress-rate servo (only the platens of uniaxial "
                f"compression have one)"
            )
        if self.control == "cmod" and not self.cmod_servo:
            raise ValueError(
                f"control: 'cmod' drives the loading roller from a clip gauge across a notch's mouth; test "
                f"{self.test!r} has none (only 'notched_three_point_bending' has one; allowed here: "
                f"{' or '.join(repr(c) for c in self.allowed_controls())})"
            )
        for key in VELOCITY_KEYS:
            if key != want and getattr(self, key) is not None:
                raise ValueError(f"{key}: not used by test {self.test!r} (it uses {want})")
        return self

    def allowed_controls(self) -> list[str]:
        """The values of ``control`` this test takes."""
        return (
            ["displacement"]
            + (["stress_rate"] if self.stress_rate_servo else [])
            + (["cmod"] if self.cmod_servo else [])
        )

    @property
    def velocity(self) -> float:
        """m/s of the moving boundary (each platen, the loading roller(s), or each grip)."""
        key = self.velocity_key or next(k for k in VELOCITY_KEYS if getattr(self, k) is not None)
        return getattr(self, key)

    def check_case(self, case: Case) -> None:
        """The lab test's own rules across sections (raise ValueError("dotted.key: ...")); none here."""

    def travel(self, case: Case, height: Optional[float] = None) -> Optional[float]:
        """m: how far the moving boundary goes to the loading's maximum strain or displacement (None: unknown);
        ``height``: the packed specimen's height between the ends (m), where the test's strain is taken over
        it (default: the case's nominal height). The one formula of the travel: the cost before a run and
        the loading plan (``LoadingPlan.travel``) both ask it."""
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


class FolderLoading(Loading):
    """A run folder's copy of a [loading] section, validated with its lab test's rules when it ran: the
    common keys are read and checked as ever, the test's own keys are kept as they are."""

    model_config = ConfigDict(extra="allow")
