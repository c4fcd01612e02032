"""How long a loading will run: the progress bar's total, estimated from the stop criterion and updated
after every chunk (the case's maximum strain or displacement is only the ceiling; most runs stop long
before it, once the load has fallen to ``stop_fraction`` of its peak).

Before the peak: the peak comes after ``NONLINEAR`` x the steps the elastic slope (the steepest rise so far,
load per step) needs to reach the expected peak load (the case's target strength, or the measured peak once
passed), and the softening to the stop takes ``SOFTENING`` of that. Both are measured on the calibrated
cylinder (``cases/ucs_small_calibrated.toml``, history in tests/data): its peak came after 1.3 x the elastic
estimate, its stop 0.10 x the steps to the peak after it. Once the load has fallen below its peak: the steps
until it reaches ``stop_fraction`` x peak at its current rate of fall. Every estimate lies between the steps
already run and the ceiling. A concrete far weaker than its targets (an uncalibrated case) is estimated long
until its peak has passed.
"""

from __future__ import annotations

NONLINEAR = 1.3  # steps to the peak / steps to the expected peak at the elastic slope
SOFTENING = 0.15  # steps from the peak to the stop / steps to the peak (before the fall is seen)
# the same for a concrete whose bonds soften (bonds.fracture_energy): 0.35 on the thesis cylinder (peak at step
# 62,000, stop at 84,000), whose softening bonds carry the load down slowly
COHESIVE_SOFTENING = 0.35
WINDOW = 5  # rows over which a rate is fitted


class RunEstimate:
    """Expected total steps of a loading (from its first row) for a load column ``key`` (the stop criterion's)."""

    def __init__(self, key: str, expected_peak: float, stop_fraction: float, ceiling: int):
        self.key = key
        self.expected_peak = expected_peak  # in the load's unit: the test's target strength (or force)
        self.stop_fraction = stop_fraction
        self.ceiling = ceiling  # steps to the maximum strain or displacement

    def total(self, rows: list[dict], peak_idx: int) -> int:
        """Steps from the first row to the expected stop, given the rows so far."""
        start = rows[0]["step"]
        done = rows[-1]["step"] - start
        if len(rows) < WINDOW:
            return self.ceiling
        load, peak = rows[-1][self.key], rows[peak_idx][self.key]
        if peak_idx < len(rows) - 1:  # the highest load lies behind
            rate = self._rate(rows[peak_idx:][-WINDOW:])  # over the rows since the peak only
            if peak > 0 and load < 0.98 * peak and rate < 0:  # falling: at its rate of fall to the stop
                return self._clip(done, done + (load - self.stop_fraction * peak) / -rate)
            # not falling (a plateau, or a load that rose again): SOFTENING past the peak, or past the steps run
            # once those are beyond it, so that the bar does not sit at 100 % while the run goes on
            return self._clip(done, (1.0 + SOFTENING) * max(rows[peak_idx]["step"] - start, done))
        elastic = max((self._rate(rows[i : i + WINDOW]) for i in range(0, peak_idx - WINDOW + 2)), default=0.0)
        if elastic <= 0:
            return self.ceiling
        to_peak = max(NONLINEAR * max(self.expected_peak, peak) / elastic, float(done))
        return self._clip(done, (1.0 + SOFTENING) * to_peak)

    def _clip(self, done: int, total: float) -> int:
        return int(min(self.ceiling, max(done + 1, total)))

    def _rate(self, rows: list[dict]) -> float:
        """Load per step over ``rows`` (least squares)."""
        steps = [r["step"] for r in rows]
        loads = [r[self.key] for r in rows]
        n = len(rows)
        ms, ml = sum(steps) / n, sum(loads) / n
        var = sum((s - ms) ** 2 for s in steps)
        return sum((s - ms) * (v - ml) for s, v in zip(steps, loads)) / var if var > 0 else 0.0
