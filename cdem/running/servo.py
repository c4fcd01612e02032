"""Stress-rate control of the uniaxial platens through the library loop (``loading.control = "stress_rate"``).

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
        self.recent = (self.recent + [[time, stress, strain]])[-self.window:]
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
    def from_state(cls, state: dict) -> "StressRateServo":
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
    return {"target_Pa_s": state["rate"], "achieved_Pa_s": achieved,
            "achieved_relative_error": achieved / state["rate"] - 1.0 if achieved is not None else None,
            "switched_at_stress_Pa": state["switched_at_stress"], "switched_at_time_s": state["switched_at_time"],
            "rows_fitted": int(use.sum())}
