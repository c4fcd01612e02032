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


class Measure:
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

    def max_steps(self) -> int:
        raise NotImplementedError

    def min_peak(self) -> float:
        """Peaks below this (in load_key units) are seating noise, not the specimen's peak."""
        raise NotImplementedError

    def monitor_floor(self) -> float:
        """The quasi-static monitor looks at rows above this load only (the start-up has little boundary work)."""
        return self.min_peak()

    def row(self, lmp, prev: dict | None) -> dict:
        raise NotImplementedError

    # a test whose boundary is controlled between chunks (a membrane, a servo) overrides these four
    def control(self, lmp, row: dict) -> None:
        """After each history row (the first one included): set the boundary for the next chunk."""

    def resume(self, lmp, row: dict) -> None:
        """On resume, after ``restore``: set the boundary as it was when the checkpoint's row was taken."""

    def state(self) -> dict | None:
        """What a checkpoint keeps of the control (JSON), None without one."""
        return None

    def restore(self, state: dict) -> None:
        """The control as ``state`` left it."""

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
        return (f"{self.load_key.split('_')[0]} {row[self.load_key] / self.scale:.3g} {self.unit}, "
                f"peak {peak / self.scale:.3g}, broken {row['broken_bonds']}")


class UniaxialMeasure(Measure):
    columns = ["step", "time_s", "platen_disp_m", "platen_strain", "gauge_strain", "lateral_strain", "stress_Pa",
               "love_stress_Pa", "top_force_N", "bottom_force_N", "intact_bonds", "broken_bonds", "kinetic_J",
               "boundary_work_J"]
    load_key = "stress_Pa"
    unit = "MPa"
    scale = 1e6

    def max_steps(self) -> int:
        """Steps to loading.max_strain at the platen speed; under stress-rate control plus 1.5 x the time
        the servo needs to reach material.compressive_strength."""
        L = self.case.loading
        t = L.max_strain * self.plan.height / 2.0 / L.platen_velocity
        if L.control == "stress_rate":
            t += 1.5 * self.case.material.compressive_strength / L.stress_rate
        return int(np.ceil(t / self.plan.timestep))

    def min_peak(self) -> float:
        return 0.02 * self.case.material.compressive_strength

    def row(self, lmp, prev):
        v = self.case.loading.platen_velocity
        servo = self.case.loading.control == "stress_rate"  # the platens' speed changes: time from the engine
        row = {
            "step": lmp.step(),
            "time_s": lmp.step_time() if servo else lmp.scalar("platen_disp") / v,
            "platen_disp_m": lmp.scalar("platen_disp"),
            "platen_strain": lmp.scalar("platen_strain"),
            "gauge_strain": lmp.scalar("gauge_strain"),
            "lateral_strain": lmp.scalar("lateral_strain"),
            "stress_Pa": lmp.scalar("stress"),
            "love_stress_Pa": lmp.scalar("love_stress"),
            "top_force_N": lmp.scalar("top_force"),
            "bottom_force_N": lmp.scalar("bottom_force"),
        }
        self._bonds(lmp, row)
        row["boundary_work_J"] = self._work(row, prev, "platen_disp_m", lambda r: r["top_force_N"] + r["bottom_force_N"])
        return row


class TensionMeasure(UniaxialMeasure):
    """Direct tension of a cylinder: stress and strains tension positive (extension of the gauge)."""

    columns = ["step", "time_s", "platen_disp_m", "platen_strain", "gauge_strain", "lateral_strain", "stress_Pa",
               "top_force_N", "bottom_force_N", "intact_bonds", "broken_bonds", "kinetic_J", "boundary_work_J"]

    def max_steps(self) -> int:
        L = self.case.loading
        return int(np.ceil(L.max_strain * self.plan.height / 2.0 / L.grip_velocity / self.plan.timestep))

    def min_peak(self) -> float:
        return 0.02 * self.case.material.tensile_strength

    def row(self, lmp, prev):
        row = {
            "step": lmp.step(),
            "time_s": lmp.step_time(),
            "platen_disp_m": lmp.scalar("platen_disp"),
            "platen_strain": lmp.scalar("platen_strain"),
            "gauge_strain": lmp.scalar("gauge_strain"),
            "lateral_strain": lmp.scalar("lateral_strain"),
            "stress_Pa": lmp.scalar("stress"),
            "top_force_N": lmp.scalar("top_force"),
            "bottom_force_N": lmp.scalar("bottom_force"),
        }
        self._bonds(lmp, row)
        row["boundary_work_J"] = self._work(row, prev, "platen_disp_m", lambda r: r["top_force_N"] + r["bottom_force_N"])
        return row


class BrazilianMeasure(Measure):
    """Brazilian splitting: ``stress_Pa`` is the splitting tensile stress 2P/(pi l D), P the mean of the two
    platen forces (N); ``platen_strain`` the diametral shortening 2 x platen displacement / D."""

    columns = ["step", "time_s", "platen_disp_m", "platen_strain", "stress_Pa", "right_force_N", "left_force_N",
               "intact_bonds", "broken_bonds", "kinetic_J", "boundary_work_J"]
    load_key = "stress_Pa"
    unit = "MPa"
    scale = 1e6

    def max_steps(self) -> int:
        L = self.case.loading
        return int(np.ceil(L.max_strain * self.case.specimen.diameter / 2.0 / L.platen_velocity / self.plan.timestep))

    def min_peak(self) -> float:
        return 0.02 * self.case.material.tensile_strength

    def row(self, lmp, prev):
        row = {
            "step": lmp.step(),
            "time_s": lmp.step_time(),
            "platen_disp_m": lmp.scalar("platen_disp"),
            "platen_strain": lmp.scalar("platen_strain"),
            "stress_Pa": lmp.scalar("stress"),
            "right_force_N": lmp.scalar("right_force"),
            "left_force_N": lmp.scalar("left_force"),
        }
        self._bonds(lmp, row)
        row["boundary_work_J"] = self._work(row, prev, "platen_disp_m", lambda r: r["right_force_N"] + r["left_force_N"])
        return row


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
        self.columns = (["step", "time_s", "jack_disp_m", "deflection_m", "load_force_N", "support_force_N", "weight_N",
                         "net_force_N", "damping_force_N"]
                        + [f"{n}_force_N" for n in self.roller_names]
                        + [c for n in self.steel_names for c in (f"{n}_stress_max_Pa", f"{n}_stress_min_Pa")]
                        + (SteelStrain.columns if self.steel else [])
                        + ["intact_bonds", "broken_bonds", "kinetic_J", "boundary_work_J"])

    def max_steps(self) -> int:
        L = self.case.loading
        return int(np.ceil((self.plan.hold_time + 0.5 * self.plan.ramp_time + L.max_displacement / L.roller_velocity)
                           / self.plan.timestep))

    def min_peak(self) -> float:
        return 0.02 * estimated_bending_peak(self.case)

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


class BarTensionMeasure(Measure):
    columns = ["step", "time_s", "grip_disp_m", "bar_strain", "bar_stress_Pa", "grip_force_N", "intact_bonds",
               "broken_bonds", "kinetic_J", "boundary_work_J"]
    load_key = "bar_stress_Pa"
    travel_key = "bar_strain"
    unit = "MPa"
    scale = 1e6

    def max_steps(self) -> int:
        L = self.case.loading
        return int(np.ceil(L.max_strain * self.case.specimen.length / 2.0 / L.grip_velocity / self.plan.timestep))

    def min_peak(self) -> float:
        return 0.02 * self.case.steel.yield_strength

    def row(self, lmp, prev):
        row = {
            "step": lmp.step(),
            "time_s": lmp.step_time(),
            "grip_disp_m": lmp.scalar("grip_disp"),
            "bar_strain": lmp.scalar("bar_strain"),
            "bar_stress_Pa": lmp.scalar("bar_stress"),
            "grip_force_N": lmp.scalar("grip_force"),
        }
        self._bonds(lmp, row)
        # both grips move: the work is twice the force times one grip's displacement
        row["boundary_work_J"] = self._work(row, prev, "grip_disp_m", lambda r: 2.0 * r["grip_force_N"])
        return row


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
        return {"steel_strain_max": float(eps[k]), "steel_strain_max_x_m": float(0.5 * (x[a[k], 0] + x[b[k], 0])),
                "steel_bonds_yielded": int(np.sum(eps >= self.eps_y))}


__all__ = ["Measure", "UniaxialMeasure", "TensionMeasure", "BrazilianMeasure", "BendingMeasure", "BarTensionMeasure"]
