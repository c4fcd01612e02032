"""How long a loading will run: the progress bar's total, estimated from the stop criterion and updated
after every chunk (the case's maximum strain or displacement is only the ceiling; most runs stop long
before it, once the load has fallen to ``stop_fraction`` of its peak).

Before the peak: the peak comes after ``NONLINEAR`` x the steps the elastic slope (the steepest rise so far,
load per step) needs to reach the expected peak load (a concrete's strain at its peak is about twice the
elastic strain fc / E: EN 1992-1-1 Table 3.1 gives 2.2e-3 against fcm / Ecm = 1.15e-3 for C30/37), and the
softening after it takes ``SOFTENING`` of that. Once the load has fallen below its peak: the steps until it
reaches ``stop_fraction`` x peak at its current rate of fall. Every estimate lies between the steps already
run and the ceiling.
"""

from __future__ import annotations

NONLINEAR = 2.0  # steps to the peak / steps to the expected peak at the elastic slope
SOFTENING = 0.5  # steps from the peak to the stop / steps to the peak (before the fall is seen)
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
        if peak > 0 and load < 0.98 * peak and peak_idx < len(rows) - 1:  # past the peak: falling
            rate = self._rate(rows[-WINDOW:])
            if rate < 0:
                remaining = (load - self.stop_fraction * peak) / -rate
            else:
                remaining = SOFTENING * (rows[peak_idx]["step"] - start)
            return self._clip(done, done + remaining)
        elastic = max((self._rate(rows[i:i + WINDOW]) for i in range(0, peak_idx - WINDOW + 2)), default=0.0)
        if elastic <= 0:
            return self.ceiling
        expected = max(self.expected_peak, 1.1 * peak)
        to_peak = max(NONLINEAR * expected / elastic, float(rows[peak_idx]["step"] - start))
        return self._clip(done, (1.0 + SOFTENING) * to_peak)

    def _clip(self, done: int, total: float) -> int:
        return int(min(self.ceiling, max(done + 1, total)))

    @staticmethod
    def _rate_of(rows: list[dict], key: str) -> float:
        steps = [r["step"] for r in rows]
        loads = [r[key] for r in rows]
        n = len(rows)
        ms, ml = sum(steps) / n, sum(loads) / n
        var = sum((s - ms) ** 2 for s in steps)
        return sum((s - ms) * (v - ml) for s, v in zip(steps, loads)) / var if var > 0 else 0.0

    def _rate(self, rows: list[dict]) -> float:
        """Load per step over ``rows`` (least squares)."""
        return self._rate_of(rows, self.key)
