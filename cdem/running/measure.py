"""What the runner reads from the engine after every chunk, per test: one history row (SI units).

Each measure names the column whose peak decides the stop criterion (``load_key``), the number of
steps the test may take at most, and the row it reads from the deck's variables.
"""

from __future__ import annotations

import numpy as np

from cdem.generator.case import Case
from cdem.generator.case_geometry import bending_geometry
from cdem.generator.loading import LoadingPlan
from cdem.generator.specimen import Specimen
from cdem.running.servo import (
    AdaptiveRate,
    CmodServo,
    StressRateServo,
    cmod_control_summary,
    control_summary,
    damaged_bonds,
)

BOND_COLUMNS = ["intact_bonds", "broken_bonds", "kinetic_J", "boundary_work_J"]  # every row ends with these


class Measure:
    """A test's history row. A test whose row is the deck's variables as they are names them in ``scalars``
    (history column -> deck variable) and the boundary's work in ``work_disp`` and ``work_force``; a test
    that derives its columns overrides ``row`` and sets ``columns`` itself."""

    scalars: dict[str, str] = {}
    work_disp = ""  # the column of the displacement along which the boundary does work
    columns: list[str] = []
    load_key = ""
    unit = ""
    scale = 1.0  # for the progress text
    limit_reason = "max_strain"  # the stop reason when the loading reaches its travel limit (max_steps)
    travel_key = "platen_strain"  # the history column the load is plotted against (strain or displacement)

    def __init__(self, case: Case, plan: LoadingPlan, spec: Specimen):
        self.case = case
        self.plan = plan
        self.n0 = plan.n_bonds
        if self.scalars:
            self.columns = ["step", "time_s", *self.scalars, *BOND_COLUMNS]

    def max_steps(self) -> int:
        raise NotImplementedError

    def steps_for(self, seconds: float) -> int:
        """Steps of the plan's time step in ``seconds`` (rounded up)."""
        return int(np.ceil(seconds / self.plan.timestep))

    def expected_peak(self) -> float:
        """The peak the case's targets lead one to expect (load_key units): the progress bar's first estimate."""
        raise NotImplementedError

    def min_peak(self) -> float:
        """Peaks below this (in load_key units) are seating noise, not the specimen's peak: 2 % of the expected."""
        return 0.02 * self.expected_peak()

    def monitor_floor(self) -> float:
        """The quasi-static monitor looks at rows above this load only (the start-up has little boundary work)."""
        return self.min_peak()

    def row(self, lmp, prev: dict | None) -> dict:
        """The history row of the engine's state now; ``prev`` the row before (None for the first)."""
        row = {"step": lmp.step(), "time_s": self.time_s(lmp), **{c: lmp.scalar(v) for c, v in self.scalars.items()}}
        self._bonds(lmp, row)
        row["boundary_work_J"] = self._work(row, prev, self.work_disp, self.work_force)
        return row

    def time_s(self, lmp) -> float:
        """s of loading now."""
        return lmp.step_time()

    def work_force(self, row: dict) -> float:
        """N: the force that does work along ``work_disp``."""
        raise NotImplementedError

    # a test whose boundary is controlled between chunks (a servo) overrides these
    def start(self, lmp) -> None:
        """On a fresh run, before the first row: set the boundary's first state."""

    def control(self, lmp, row: dict) -> str | None:
        """After each history row (the first one included), before it is written: set the boundary for
        the next chunk (and add to ``row`` what the control did); returns a line for the log, or None."""
        return None

    def resume(self, lmp, row: dict) -> None:
        """On resume, after ``restore``: set the boundary as it was when the checkpoint's row was taken."""

    def state(self) -> dict | None:
        """What a checkpoint keeps of the control (JSON), None without one."""
        return None

    def restore(self, state: dict) -> None:
        """The control as ``state`` left it."""

    def provenance(self, rows: list[dict]) -> dict:
        """What summary.json records of the control beside the test's summary (keys of
        ``cdem.records.Provenance``); nothing without one."""
        return {}

    def stop_reason(self, row: dict, rows: list[dict]) -> str | None:
        """A stop of the test's own besides the stop fraction and the travel limit (its reason), or None;
        ``rows`` holds every row so far (``row`` the last)."""
        return None

    def stop_fraction_applies(self, rows: list[dict]) -> bool:
        """Whether the stop fraction may end the run now (``rows``: every row so far)."""
        return True

    def _bonds(self, lmp, row: dict) -> None:
        row["intact_bonds"] = int(round(lmp.scalar("intact_bonds")))
        row["broken_bonds"] = self.n0 - row["intact_bonds"]
        row["kinetic_J"] = lmp.scalar("kinetic")

    @staticmethod
    def _work(row: dict, prev: dict | None, disp_key: str, force) -> float:
        """J: boundary work so far, trapezoid rule over the chunk; ``force(row)`` is the force doing work
        along ``disp_key``."""
        if prev is None:
            return 0.0
        return prev["boundary_work_J"] + 0.5 * (row[disp_key] - prev[disp_key]) * (force(row) + force(prev))

    def postfix(self, row: dict, peak: float) -> str:
        return (
            f"{self.load_key.split('_')[0]} {row[self.load_key] / self.scale:.3g} {self.unit}, "
            f"peak {peak / self.scale:.3g}, broken {row['broken_bonds']}"
        )


class UniaxialMeasure(Measure):
    scalars = {
        "platen_disp_m": "platen_disp",
        "platen_strain": "platen_strain",
        "gauge_strain": "gauge_strain",
        "lateral_strain": "lateral_strain",
        "stress_Pa": "stress",
        "love_stress_Pa": "love_stress",
        "top_force_N": "top_force",
        "bottom_force_N": "bottom_force",
    }
    work_disp = "platen_disp_m"
    load_key = "stress_Pa"
    unit = "MPa"
    scale = 1e6

    def __init__(self, case: Case, plan: LoadingPlan, spec: Specimen):
        super().__init__(case, plan, spec)
        L = case.loading
        # under loading.control = "stress_rate" the platens' speed is set between chunks (cdem.running.servo)
        self.servo = None
        if L.control == "stress_rate":
            self.servo = StressRateServo(
                L.stress_rate, plan.speed, plan.height, case.material.young_modulus, floor=self.min_peak()
            )
            self.columns = self.columns + ["platen_speed_m_s"]
        self.adaptive = None
        if L.adaptive_rate is not None:
            self.adaptive = AdaptiveRate(plan.speed, L.adaptive_rate, L.quasi_static_ke_ratio)
            self.columns = self.columns + ["platen_speed_m_s"]
        self.first_row = False  # True from start() until the first row's control

    def start(self, lmp) -> None:
        if self.servo is not None:
            self.servo.start()
            self._set_platen_speed(lmp, 0.0, 0.0, self.servo.velocity)
            self.first_row = True

    def control(self, lmp, row: dict) -> str | None:
        """Stress-rate control or the adaptive rate: the speed of the chunk just run into the row, the next
        chunk's speed to the deck."""
        if self.adaptive is not None:
            a = self.adaptive
            row["platen_speed_m_s"] = a.velocity
            a.next_velocity(
                row["time_s"],
                row["platen_disp_m"],
                damaged_bonds(row),
                self.n0,
                row["kinetic_J"],
                row["boundary_work_J"],
                row[self.load_key] > self.monitor_floor(),
                self.plan.chunk * self.plan.timestep,
            )
            self._set_platen_speed(lmp, row["platen_disp_m"], row["time_s"], a.velocity)
            return None
        servo = self.servo
        if servo is None:
            return None
        row["platen_speed_m_s"] = servo.velocity
        if self.first_row:  # the first row: the servo's start speed runs the first chunk
            self.first_row = False
            return None
        before = servo.mode
        servo.next_velocity(row["time_s"], row["stress_Pa"], row["platen_strain"], self.plan.chunk * self.plan.timestep)
        self._set_platen_speed(lmp, row["platen_disp_m"], row["time_s"], servo.velocity)
        if servo.mode != before:
            return (
                f"stress-rate control ends at {row['stress_Pa'] / 1e6:.4g} MPa (step {row['step']}): the platens "
                f"need more than {servo.v_max} m/s; constant speed from here"
            )
        return None

    def resume(self, lmp, row: dict) -> None:
        speed = self.servo or self.adaptive
        if speed is not None:
            self._set_platen_speed(lmp, row["platen_disp_m"], row["time_s"], speed.velocity)

    def state(self) -> dict | None:
        if self.adaptive is not None:
            return {"adaptive": self.adaptive.state()}
        return {"servo": self.servo.state()} if self.servo is not None else None

    def restore(self, state: dict) -> None:
        if self.adaptive is not None:
            self.adaptive = AdaptiveRate.from_state(state["adaptive"])
        if self.servo is not None:
            self.servo = StressRateServo.from_state(state["servo"])

    def provenance(self, rows: list[dict]) -> dict:
        return {"stress_rate_control": control_summary(self.servo.state(), rows)} if self.servo is not None else {}

    def _set_platen_speed(self, lmp, disp: float, time_s: float, velocity: float) -> None:
        """The platens go on from ``disp`` (m) at ``time_s`` (s) at ``velocity`` (m/s each)."""
        lmp.commands(
            [
                f"variable disp0 equal {disp:.17g}",
                f"variable t0 equal {time_s:.17g}",
                f"variable platen_vel equal {velocity:.17g}",
            ],
            "stress-rate servo" if self.servo is not None else "adaptive rate",
        )

    def max_steps(self) -> int:
        """Steps to loading.max_strain at the platen speed; under stress-rate control plus 1.5 x the time
        the servo needs to reach material.compressive_strength."""
        L = self.case.loading
        t = self.plan.travel / self.plan.speed
        if L.control == "stress_rate":
            t += 1.5 * self.case.material.compressive_strength / L.stress_rate
        return self.steps_for(t)

    def expected_peak(self) -> float:
        return self.case.material.compressive_strength

    def time_s(self, lmp) -> float:
        L = self.case.loading
        if L.control == "stress_rate" or L.adaptive_rate is not None:  # the platens' speed changes: the engine's time
            return lmp.step_time()
        return lmp.scalar("platen_disp") / self.plan.speed

    def work_force(self, row: dict) -> float:
        return row["top_force_N"] + row["bottom_force_N"]


class TensionMeasure(UniaxialMeasure):
    """Direct tension of a cylinder: stress and strains tension positive (extension of the gauge)."""

    scalars = {k: v for k, v in UniaxialMeasure.scalars.items() if k != "love_stress_Pa"}

    def max_steps(self) -> int:
        return self.steps_for(self.plan.travel / self.plan.speed)

    def expected_peak(self) -> float:
        return self.case.material.tensile_strength

    def time_s(self, lmp) -> float:
        return lmp.step_time()


class BrazilianMeasure(Measure):
    """Brazilian splitting: ``stress_Pa`` is the splitting tensile stress 2P/(pi l D), P the mean of the two
    platen forces (N); ``platen_strain`` the diametral shortening 2 x platen displacement / D."""

    scalars = {
        "platen_disp_m": "platen_disp",
        "platen_strain": "platen_strain",
        "stress_Pa": "stress",
        "right_force_N": "right_force",
        "left_force_N": "left_force",
    }
    work_disp = "platen_disp_m"
    load_key = "stress_Pa"
    unit = "MPa"
    scale = 1e6

    def max_steps(self) -> int:
        return self.steps_for(self.plan.travel / self.plan.speed)

    def expected_peak(self) -> float:
        return self.case.material.tensile_strength

    def work_force(self, row: dict) -> float:
        return row["right_force_N"] + row["left_force_N"]


def estimated_bending_peak(case: Case) -> float:
    """N: the force at which the elastic bottom fibre reaches the bond tensile strength (order of the peak):
    M = F a / 2 with a the shear span, which is L / 2 for a single load at mid-span."""
    g = bending_geometry(case)
    b, d = g["width_m"], g["depth_m"]
    return b * d**2 * case.bonds.tensile_strength / (3.0 * g["shear_span_m"])


class BendingMeasure(Measure):
    limit_reason = "max_displacement"
    travel_key = "jack_disp_m"
    load_key = "load_force_N"
    unit = "kN"
    scale = 1e3

    def __init__(self, case: Case, plan: LoadingPlan, spec: Specimen):
        super().__init__(case, plan, spec)
        self.roller_names = [r["name"] for r in plan.rollers]
        self.steel_names = [s["name"] for s in plan.steel_types]
        self.steel = SteelStrain(case, spec) if spec.n_steel else None
        self.yield_deflection: float | None = None  # m, at the first yield of a bar (ductility_stop)
        self.columns = (
            [
                "step",
                "time_s",
                "jack_disp_m",
                "deflection_m",
                "load_force_N",
                "support_force_N",
                "weight_N",
                "net_force_N",
                "damping_force_N",
            ]
            + [f"{n}_force_N" for n in self.roller_names]
            + [c for n in self.steel_names for c in (f"{n}_stress_max_Pa", f"{n}_stress_min_Pa")]
            + (SteelStrain.columns if self.steel else [])
            + ["intact_bonds", "broken_bonds", "kinetic_J", "boundary_work_J"]
        )
        L = case.loading
        self.adaptive = None
        if getattr(L, "adaptive_rate", None) is not None:
            self.adaptive = AdaptiveRate(
                plan.speed,
                L.adaptive_rate,
                L.quasi_static_ke_ratio,
                hold_time=plan.hold_time,
                ramp_time=plan.ramp_time,
            )
            at = self.columns.index("jack_disp_m") + 1
            self.columns = self.columns[:at] + ["roller_speed_m_s"] + self.columns[at:]

    def max_steps(self) -> int:
        p = self.plan
        return int(np.ceil((p.hold_time + 0.5 * p.ramp_time + p.travel / p.speed) / p.timestep))

    def expected_peak(self) -> float:
        return estimated_bending_peak(self.case)

    def monitor_floor(self) -> float:
        # settling under gravity leaves some kinetic energy while the boundary work is still small
        return 0.2 * estimated_bending_peak(self.case)

    def row(self, lmp, prev):
        # forces: the load cell's mean over the chunk (the very first row has no chunk behind it)
        avg = "" if prev is None else "_avg"
        row = {
            "step": lmp.step(),
            "time_s": lmp.step_time(),
            "jack_disp_m": lmp.scalar("jack_disp"),
            "deflection_m": lmp.scalar("deflection"),
            "load_force_N": lmp.scalar(f"load_force{avg}"),
            "support_force_N": lmp.scalar(f"support_force{avg}"),
            "weight_N": self.plan.weight,
            "net_force_N": lmp.scalar(f"net_force{avg}"),
        }
        # what local damping adds to the particles' vertical forces (not a reaction: no roller feels it)
        row["damping_force_N"] = row["net_force_N"] - (row["support_force_N"] - row["load_force_N"] - row["weight_N"])
        for n in self.roller_names:
            row[f"{n}_force_N"] = lmp.scalar(f"{n}_force{avg}")
        for n in self.steel_names:
            row[f"{n}_stress_max_Pa"] = lmp.scalar(f"{n}_smax")  # largest tension
            row[f"{n}_stress_min_Pa"] = lmp.scalar(f"{n}_smin")  # largest compression (negative)
        if self.steel is not None:
            row.update(self.steel.read(lmp))
        self._bonds(lmp, row)
        row["boundary_work_J"] = self._work(row, prev, "jack_disp_m", lambda r: r["load_force_N"])
        return row

    # the adaptive rate (NotchedMeasure has its own control: its loading takes no adaptive rate)
    def control(self, lmp, row: dict) -> str | None:
        """The adaptive rate: the speed of the chunk just run into the row, the next chunk's to the deck."""
        a = self.adaptive
        if a is None:
            return None
        row["roller_speed_m_s"] = a.velocity
        a.next_velocity(
            row["time_s"],
            row["jack_disp_m"],
            damaged_bonds(row),
            self.n0,
            row["kinetic_J"],
            row["boundary_work_J"],
            row[self.load_key] > self.monitor_floor(),
            self.plan.chunk * self.plan.timestep,
        )
        self._set_jack(lmp, a.disp0, a.time0, a.velocity)
        return None

    def resume(self, lmp, row: dict) -> None:
        if self.adaptive is not None:
            self._set_jack(lmp, row["jack_disp_m"], row["time_s"], self.adaptive.velocity)

    def state(self) -> dict | None:
        return {"adaptive": self.adaptive.state()} if self.adaptive is not None else None

    def restore(self, state: dict) -> None:
        if self.adaptive is not None:
            self.adaptive = AdaptiveRate.from_state(state["adaptive"])

    @staticmethod
    def _set_jack(lmp, disp0: float, time0: float, velocity: float) -> None:
        """The jack goes on from ``disp0`` (m) at ``time0`` (s) at ``velocity`` (m/s)."""
        lmp.commands(
            [
                f"variable jack_disp0 equal {disp0:.17g}",
                f"variable jack_t0 equal {time0:.17g}",
                f"variable jack_vel equal {velocity:.17g}",
            ],
            "adaptive rate",
        )

    def stop_fraction_applies(self, rows: list[dict]) -> bool:
        """With ``loading.ductility_stop`` the stop fraction counts only from the first yield of a bar on: the
        run is meant to end at the ductility or at bar fracture, and before yield a drop of the load is the
        seating of a long beam on its rollers (the thesis beam's load rose to 0.65 kN and fell below a tenth
        of it while the rollers began to move)."""
        if getattr(self.case.loading, "ductility_stop", None) is None or self.steel is None:
            return True
        return self._yield_deflection(rows) is not None

    def stop_reason(self, row: dict, rows: list[dict]) -> str | None:
        """With ``loading.ductility_stop``: "bar_fracture" once a bar bond reaches the steel's fracture strain,
        "ductility" once the mid-span deflection reaches that multiple of its value at the first row with a
        bar past its yield strain (the summary's ``steel_yield_deflection_m``)."""
        multiple = getattr(self.case.loading, "ductility_stop", None)
        if multiple is None or self.steel is None:
            return None
        if row["steel_strain_max"] >= self.case.steel.fracture_strain:
            return "bar_fracture"
        first = self._yield_deflection(rows)
        if first is not None and first > 0.0 and row["deflection_m"] >= multiple * first:
            return "ductility"
        return None

    def _yield_deflection(self, rows: list[dict]) -> float | None:
        """m: the mid-span deflection at the first row with a bar past its yield strain, None before; found
        once (a resumed run finds it in the rows it restored)."""
        if self.yield_deflection is None:
            first = next((r for r in rows if r["steel_bonds_yielded"] > 0), None)
            if first is not None:
                self.yield_deflection = first["deflection_m"]
        return self.yield_deflection


class NotchedMeasure(BendingMeasure):
    """A notched beam's row: the bending row and the crack mouth opening (``cmod_m``, m); it also stops once
    the opening passes ``loading.cmod_limit``. Under ``loading.control = "cmod"`` a servo
    (``cdem.running.servo.CmodServo``) sets the roller's speed between chunks (``roller_speed_m_s``, the speed of
    the chunk that ended at the row) and the run also stops when the jack reaches ``loading.max_displacement``."""

    def __init__(self, case: Case, plan: LoadingPlan, spec: Specimen):
        super().__init__(case, plan, spec)
        at = self.columns.index("deflection_m") + 1
        self.columns = self.columns[:at] + ["cmod_m"] + self.columns[at:]
        L = case.loading
        self.servo = None
        if L.control == "cmod":
            self.servo = CmodServo(L.cmod_rate, plan.speed, plan.hold_time, plan.ramp_time)
            at = self.columns.index("jack_disp_m") + 1
            self.columns = self.columns[:at] + ["roller_speed_m_s"] + self.columns[at:]

    def row(self, lmp, prev):
        row = super().row(lmp, prev)
        row["cmod_m"] = lmp.scalar("cmod")
        if self.servo is not None:
            row["roller_speed_m_s"] = self.servo.velocity
        return {c: row[c] for c in self.columns}

    def control(self, lmp, row: dict) -> str | None:
        """CMOD control: the next chunk's roller speed from the opening now (the row keeps the last chunk's)."""
        if self.servo is None:
            return None
        self.servo.next_velocity(row["time_s"], row["jack_disp_m"], row["cmod_m"], self.plan.chunk * self.plan.timestep)
        self._set_roller_speed(lmp)
        return None

    def resume(self, lmp, row: dict) -> None:
        if self.servo is not None:
            self._set_roller_speed(lmp)

    def state(self) -> dict | None:
        return {"servo": self.servo.state()} if self.servo is not None else None

    def restore(self, state: dict) -> None:
        if self.servo is not None:
            self.servo = CmodServo.from_state(state["servo"])

    def provenance(self, rows: list[dict]) -> dict:
        return {"cmod_control": cmod_control_summary(self.servo.state(), rows)} if self.servo is not None else {}

    def _set_roller_speed(self, lmp) -> None:
        s = self.servo
        lmp.commands(
            [
                f"variable jack_disp0 equal {s.disp0:.17g}",
                f"variable jack_t0 equal {s.time0:.17g}",
                f"variable jack_vel equal {s.velocity:.17g}",
            ],
            "CMOD servo",
        )

    def max_steps(self) -> int:
        """Under CMOD control: the hold and the ramp, the jack's whole travel at its ceiling speed and the time
        the mouth takes to open by the CMOD limit (else by the travel) at the servo's rate."""
        L = self.case.loading
        if self.servo is None:
            return super().max_steps()
        opening = L.cmod_limit if L.cmod_limit is not None else L.max_displacement
        t = self.plan.hold_time + self.plan.ramp_time + self.plan.travel / self.plan.speed + opening / L.cmod_rate
        return self.steps_for(t)

    def expected_peak(self) -> float:
        """N: the net section's elastic estimate, b (h - a0)^2 sigma_t / (3 a) with a the shear span."""
        g = bending_geometry(self.case)
        ligament = self.case.specimen.ligament
        return g["width_m"] * ligament**2 * self.case.bonds.tensile_strength / (3.0 * g["shear_span_m"])

    def min_peak(self) -> float:
        """A notched beam's seating under the loading roller can reach a fifth of its peak and fall back (the tiny
        notched beam at 0.02 m/s: 136 N before its 0.7 kN peak): peaks below half the net-section estimate do
        not count."""
        return 0.5 * self.expected_peak()

    def stop_reason(self, row: dict, rows: list[dict]) -> str | None:
        L = self.case.loading
        if L.cmod_limit is not None and row["cmod_m"] >= L.cmod_limit:
            return "cmod_limit"
        if self.servo is not None and row["jack_disp_m"] >= L.max_displacement:
            return "max_displacement"
        return None


class BarTensionMeasure(Measure):
    scalars = {
        "grip_disp_m": "grip_disp",
        "bar_strain": "bar_strain",
        "bar_stress_Pa": "bar_stress",
        "grip_force_N": "grip_force",
    }
    work_disp = "grip_disp_m"
    load_key = "bar_stress_Pa"
    travel_key = "bar_strain"
    unit = "MPa"
    scale = 1e6

    def max_steps(self) -> int:
        return self.steps_for(self.plan.travel / self.plan.speed)

    def expected_peak(self) -> float:
        return self.case.steel.yield_strength

    def work_force(self, row: dict) -> float:
        return 2.0 * row["grip_force_N"]  # both grips move: twice the force times one grip's displacement


class SteelStrain:
    """Axial strain of every steel bond from the atom positions (collective gather): the largest, where
    it is (x of the bond's midpoint, m), and how many bonds are past the yield strain fy / E."""

    columns = ["steel_strain_max", "steel_strain_max_x_m", "steel_bonds_yielded"]

    def __init__(self, case: Case, spec: Specimen):
        kinds = spec.type_map.bond_kinds()
        steel_types = [k for k, (kind, _, _) in enumerate(kinds, start=1) if kind == "steel"]
        sel = np.isin(spec.bond_types, steel_types)
        # only bar bonds along x: ties and hoops are not what "the steel yielded" means in bending
        pairs = spec.bonds[sel]
        d = spec.x[pairs[:, 1]] - spec.x[pairs[:, 0]]
        along_x = np.abs(d[:, 0]) > 0.9 * np.linalg.norm(d, axis=1)
        self.pairs = pairs[along_x]
        self.l0 = np.linalg.norm(d[along_x], axis=1)
        self.eps_y = case.steel.yield_strength / case.steel.young_modulus

    def read(self, lmp) -> dict:
        x = lmp.gather("x", 3)
        if len(self.pairs) == 0:
            return {"steel_strain_max": 0.0, "steel_strain_max_x_m": 0.0, "steel_bonds_yielded": 0}
        a, b = self.pairs[:, 0], self.pairs[:, 1]
        eps = np.linalg.norm(x[b] - x[a], axis=1) / self.l0 - 1.0
        k = int(np.argmax(eps))
        return {
            "steel_strain_max": float(eps[k]),
            "steel_strain_max_x_m": float(0.5 * (x[a[k], 0] + x[b[k], 0])),
            "steel_bonds_yielded": int(np.sum(eps >= self.eps_y)),
        }


__all__ = ["Measure", "UniaxialMeasure", "TensionMeasure", "BrazilianMeasure", "BendingMeasure", "BarTensionMeasure"]
