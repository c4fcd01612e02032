"""Servos through the library loop: stress-rate control of the uniaxial platens (``loading.control =
"stress_rate"``), crack-mouth-opening control of a notched beam's loading roller (``loading.control = "cmod"``,
``CmodServo`` below) and the adaptive loading rate (``loading.adaptive_rate``, ``AdaptiveRate`` below).

A lab press loads a cylinder at a constant stress rate (EN 12390-3: 0.6 +- 0.2 MPa/s) up to failure.
Between chunks the runner asks ``StressRateServo`` for the platens' next speed: the rate itself plus
the gap to ``rate x t`` spread over a few chunks, divided by the specimen's tangent modulus fitted to
the last few checks (the material's modulus before that), gives the strain rate and so the speed
(each platen moves half of it). Speeds are kept between 0 and ``v_max`` (the case's ``platen_velocity``). While the
platens seat, the servo runs at ``v_max`` and the stress rises. Once the stress has fallen over
``patience`` chunks in a row at ``v_max`` (above ``floor``, below which it is seating noise), the
press cannot keep it rising: the peak is passed (or a local maximum close below it, after a burst
of breaks), and from then on the platens move at ``v_max`` (displacement control), so the rest of the
curve is recorded as in a displacement-controlled test. Units: Pa, Pa/s, m, m/s, s.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np


@dataclass
class StressRateServo:
    rate: float  # Pa/s, target stress rate
    v_max: float  # m/s per platen: the ceiling and the post-peak speed
    height: float  # m, specimen height between the platens
    modulus_guess: float  # Pa, for the first chunks
    patience: int = 3  # chunks at v_max with falling stress before displacement control takes over
    floor: float = 0.0  # Pa: falls below this stress are seating noise (the stop criterion's min_peak)
    window: int = 5  # chunks over which the tangent modulus is fitted
    closing_chunks: float = 5.0  # a stress error is closed over this many chunks
    mode: str = "stress"  # "stress" or "displacement"
    velocity: float = 0.0  # m/s per platen, the speed of the chunk now running
    at_ceiling: int = 0
    switched_at_time: float | None = None  # s
    switched_at_stress: float | None = None  # Pa
    recent: list = field(default_factory=list)  # [time, stress, strain] of the last `window` checks

    def start(self) -> float:
        """Speed for the first chunk (m/s per platen): the elastic guess."""
        self.velocity = min(self.v_max, self.rate * self.height / (2.0 * self.modulus_guess))
        return self.velocity

    def tangent_modulus(self) -> float:
        """Least-squares slope of stress over platen strain in the recent checks (Pa), kept within
        0.05 to 2 x the guess (seating and noise)."""
        if len(self.recent) >= 3:
            strain = [r[2] for r in self.recent]
            stress = [r[1] for r in self.recent]
            n = len(strain)
            ms, mt = sum(strain) / n, sum(stress) / n
            var = sum((e - ms) ** 2 for e in strain)
            if var > 0.0:
                slope = sum((e - ms) * (t - mt) for e, t in zip(strain, stress)) / var
                return min(max(slope, 0.05 * self.modulus_guess), 2.0 * self.modulus_guess)
        return self.modulus_guess

    def next_velocity(self, time: float, stress: float, strain: float, chunk_time: float) -> float:
        """Speed for the chunk from ``time`` (s) to ``time + chunk_time``, given the stress (Pa) and
        platen strain now: the speed that keeps the rate (feed-forward) plus the speed that closes the
        gap to ``rate x time`` over ``closing_chunks`` chunks, both through the tangent modulus."""
        if self.mode == "displacement":
            return self.velocity
        falling = bool(self.recent) and self.floor < stress < self.recent[-1][1]
        self.recent = (self.recent + [[time, stress, strain]])[-self.window :]
        modulus = self.tangent_modulus()
        strain_rate = (self.rate + (self.rate * time - stress) / (self.closing_chunks * chunk_time)) / modulus
        v = min(self.v_max, max(0.0, strain_rate * self.height / 2.0))
        # chunks in a row run at full speed that ended with less stress than they began with
        self.at_ceiling = self.at_ceiling + 1 if (falling and self.velocity >= self.v_max) else 0
        if self.at_ceiling >= self.patience:
            self.mode = "displacement"
            self.switched_at_time, self.switched_at_stress = time, stress
            v = self.v_max
        self.velocity = v
        return v

    def state(self) -> dict:
        return asdict(self)

    @classmethod
    def from_state(cls, state: dict) -> StressRateServo:
        return cls(**state)


def control_summary(state: dict, rows: list[dict]) -> dict:
    """What the servo achieved: the stress rate fitted (least squares, Pa/s) to the rows between 10 % and
    90 % of the stress at which it handed over (or of the peak, if it never did)."""
    t = np.array([r["time_s"] for r in rows])
    sig = np.array([r["stress_Pa"] for r in rows])
    end = state["switched_at_time"] if state["switched_at_time"] is not None else float(t[int(np.argmax(sig))])
    top = float(np.interp(end, t, sig))
    use = (t <= end) & (sig >= 0.1 * top) & (sig <= 0.9 * top)
    achieved = float(np.polyfit(t[use], sig[use], 1)[0]) if use.sum() >= 3 else None
    return {
        "target_Pa_s": state["rate"],
        "achieved_Pa_s": achieved,
        "achieved_relative_error": achieved / state["rate"] - 1.0 if achieved is not None else None,
        "switched_at_stress_Pa": state["switched_at_stress"],
        "switched_at_time_s": state["switched_at_time"],
        "rows_fitted": int(use.sum()),
    }


# ---- CMOD control of a notched beam (loading.control = "cmod") ------------------------------------------
@dataclass
class CmodServo:
    """The loading roller's speed set between chunks so that the crack mouth opens at a constant rate
    (RILEM TC 50-FMC and EN 14651 drive the jack from the clip gauge so that the softening branch is stable).

    After the settling hold the speed for the next chunk is the rate plus the gap to ``rate x t`` spread over
    ``closing_time``, divided by the opening per jack travel fitted over the last ``window_time``
    (``compliance_guess`` before that). It is kept between 0 and ``v_max`` (the case's ``roller_velocity``)
    and changes, up or down, by at most ``v_max`` per ``ramp_time`` (the beam's first bending period, as
    the displacement ramp). Both times default to that period: a servo that answers faster than the beam
    can respond drives the beam's first mode (the roller stops, the beam rebounds, the load saws by a
    third), and a fit over one period averages the beam's own oscillation out. When the crack runs ahead of
    the target the roller slows to a stop and waits until the opening has caught up. Units: m, m/s, s."""

    rate: float  # m/s of crack mouth opening
    v_max: float  # m/s, the roller's ceiling
    hold_time: float  # s before the roller moves
    ramp_time: float  # s over which the speed may change from 0 to v_max (either way)
    compliance_guess: float = 1.0  # CMOD per jack travel for the first chunks (-)
    closing_time: float | None = None  # s over which an opening error is closed (default ramp_time)
    window_time: float | None = None  # s of checks over which the opening per travel is fitted (default ramp_time)
    velocity: float = 0.0  # m/s, the speed of the chunk now running
    disp0: float = 0.0  # m, the jack's travel when the chunk now running began
    time0: float = 0.0  # s, when it began
    started: list | None = None  # [time, cmod] when the hold ended
    fitted: float | None = None  # the last CMOD per travel fitted (-)
    recent: list = field(default_factory=list)  # [time, jack travel, cmod] of the checks within window_time

    def __post_init__(self):
        if self.closing_time is None:
            self.closing_time = self.ramp_time
        if self.window_time is None:
            self.window_time = self.ramp_time

    def compliance(self) -> float:
        """CMOD per jack travel: the least-squares slope over the recent checks, at least 0.05 x the guess
        (seating: the roller moves, the mouth hardly opens); while the roller has moved less than 0.1 um over
        the window (it waits for the crack) the last slope fitted, the guess before any."""
        if len(self.recent) >= 3:
            travel = np.array([r[1] for r in self.recent])
            opening = np.array([r[2] for r in self.recent])
            if np.ptp(travel) > 1e-7:
                self.fitted = max(float(np.polyfit(travel, opening, 1)[0]), 0.05 * self.compliance_guess)
        return self.fitted if self.fitted is not None else self.compliance_guess

    def next_velocity(self, time: float, jack_disp: float, cmod: float, chunk_time: float) -> float:
        """Speed (m/s) for the chunk from ``time`` (s) on, given the jack's travel and the opening now (m)."""
        self.disp0, self.time0 = jack_disp, time
        if time < self.hold_time * (1.0 - 1e-9):
            self.velocity = 0.0
            return 0.0
        if self.started is None:
            self.started = [time, cmod]
        keep = max(self.window_time, 3.0 * chunk_time)
        self.recent = [r for r in self.recent if time - r[0] < keep * (1.0 - 1e-9)] + [[time, jack_disp, cmod]]
        t0, c0 = self.started
        gap = self.rate * (time - t0) - (cmod - c0)  # m the opening lags its target by
        closing = max(self.closing_time, chunk_time)
        wanted = (self.rate + gap / closing) / self.compliance()
        step = self.v_max * chunk_time / self.ramp_time if self.ramp_time > 0.0 else self.v_max
        wanted = min(max(wanted, 0.0), self.v_max)
        self.velocity = min(max(wanted, self.velocity - step), self.velocity + step)
        return self.velocity

    def state(self) -> dict:
        return asdict(self)

    @classmethod
    def from_state(cls, state: dict) -> CmodServo:
        return cls(**state)


def cmod_control_summary(state: dict, rows: list[dict]) -> dict:
    """What the CMOD servo achieved: the opening rate fitted (least squares, m/s) to the rows from the end of
    the hold on, the largest departure of the opening from its target line (m), and the roller's mean speed
    before and after the peak (m/s)."""
    t = np.array([r["time_s"] for r in rows])
    cmod = np.array([r["cmod_m"] for r in rows])
    load = np.array([r["load_force_N"] for r in rows])
    speed = np.array([r.get("roller_speed_m_s", np.nan) for r in rows])
    out = {
        "target_m_s": state["rate"],
        "achieved_m_s": None,
        "achieved_relative_error": None,
        "max_lag_m": None,
        "speed_before_peak_m_s": None,
        "speed_after_peak_m_s": None,
    }
    if state["started"] is None:
        return out
    t0, c0 = state["started"]
    use = t >= t0
    if use.sum() >= 3:
        achieved = float(np.polyfit(t[use], cmod[use], 1)[0])
        ip = int(np.argmax(np.where(use, load, -np.inf)))
        out.update(
            achieved_m_s=achieved,
            achieved_relative_error=achieved / state["rate"] - 1.0,
            max_lag_m=float(np.max(np.abs(state["rate"] * (t[use] - t0) - (cmod[use] - c0)))),
            speed_before_peak_m_s=float(np.nanmean(speed[use & (t <= t[ip])])),
            speed_after_peak_m_s=float(np.nanmean(speed[use & (t > t[ip])])) if ip < len(t) - 1 else None,
        )
    return out


@dataclass
class AdaptiveRate:
    """The loading speed set between chunks (``loading.adaptive_rate``): up to ``factor_max`` times the case's
    speed while the response is elastic, the case's own speed when bonds break or the kinetic energy rises.

    After each chunk the factor (1 at the start) grows by ``GROWTH`` when no bond has yet begun to soften or
    broken and the kinetic energy is below ``CALM`` x the quasi-static limit of the boundary work; it falls back
    to 1 when more than ``BUSY`` of the bonds were damaged in a chunk or the kinetic energy passes ``BUSY_KE`` x
    that limit, and once bonds are damaged it stays 1 for the rest of the run: the tiny cylinder's peak moves
    by 2-4 % under a 10 % change of a constant speed, so speeding up between bursts of breaks before the peak
    would move it. The kinetic energy counts only once the load has passed the
    quasi-static monitor's floor (before, the boundary work is too small to compare with). Under the
    displacement ramp of a beam (``ramp_time`` after ``hold_time``) the speed follows the ramp and the factor
    stays 1. Units: m, m/s, s."""

    GROWTH = 1.25
    CALM = 0.1
    BUSY = 1e-4
    BUSY_KE = 0.3

    base: float  # m/s, the case's speed (each platen, or the loading rollers)
    factor_max: float
    ke_limit: float  # loading.quasi_static_ke_ratio
    hold_time: float = 0.0  # s before the boundary moves
    ramp_time: float = 0.0  # s over which the speed rises from 0 to base after the hold
    factor: float = 1.0
    velocity: float = 0.0  # m/s, the speed of the chunk now running
    disp0: float = 0.0  # m, the travel when the chunk now running began
    time0: float = 0.0  # s, when it began
    damaged: int = 0  # bonds damaged (softened or broken) at the last check

    def next_velocity(
        self,
        time: float,
        disp: float,
        damaged: int,
        n_bonds: int,
        kinetic: float,
        work: float,
        loaded: bool,
        chunk_time: float,
    ) -> float:
        """Speed (m/s) for the chunk from ``time`` (s) on, the travel then ``disp`` (m), given the bonds damaged
        so far, the kinetic energy and the boundary work (J) now, and whether the load is past the floor."""
        self.disp0, self.time0 = disp, time
        new, self.damaged = damaged - self.damaged, damaged
        if time < self.hold_time * (1.0 - 1e-9):
            self.velocity = 0.0
            return 0.0
        ramp = 1.0
        if self.ramp_time > 0.0:
            ramp = min(1.0, max(0.0, (time + 0.5 * chunk_time - self.hold_time) / self.ramp_time))
        if ramp >= 1.0:
            ke = kinetic / work if (loaded and work > 0.0) else 0.0
            if new > self.BUSY * n_bonds or ke > self.BUSY_KE * self.ke_limit:
                self.factor = 1.0
            elif self.damaged == 0 and ke < self.CALM * self.ke_limit:
                self.factor = min(self.factor_max, self.factor * self.GROWTH)
        self.velocity = self.base * ramp * self.factor
        return self.velocity

    def state(self) -> dict:
        return asdict(self)

    @classmethod
    def from_state(cls, state: dict) -> AdaptiveRate:
        return cls(**state)


def damaged_bonds(row: dict) -> int:
    """Bonds broken or (cohesive bonds) begun to soften, from a history row."""
    return max(int(row["broken_bonds"]), int(row.get("softened_bonds_total", 0) or 0))
