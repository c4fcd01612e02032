"""The progress bar's total: the expected stop of a run, from the rows so far (cdem.running.progress)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from cdem.running.progress import RunEstimate

DATA = Path(__file__).parent / "data"


def hognestad_rows(fc=30e6, peak_step=20_000, chunk=500, stop_fraction=0.7, fall=0.6):
    """Rows of a concrete-like curve (Hognestad's parabola to the peak, then a linear fall of ``fall`` x fc per
    peak strain) up to the stop criterion's row; and the step at which it stops."""
    rows, step = [], 0
    while True:
        x = step / peak_step
        stress = fc * (2 * x - x * x) if x <= 1 else fc * (1 - fall * (x - 1))
        rows.append({"step": step, "stress_Pa": stress})
        if x > 1 and stress < stop_fraction * fc:
            return rows, step
        step += chunk


def estimates(rows, est):
    """(step, load, estimated total) after every row from the third on."""
    out = []
    for n in range(3, len(rows) + 1):
        part = rows[:n]
        peak_idx = int(np.argmax([r["stress_Pa"] for r in part]))
        out.append((part[-1]["step"], part[-1]["stress_Pa"], est.total(part, peak_idx)))
    return out


def test_the_estimate_tracks_the_stop_of_the_calibrated_cylinder():
    """The history of `make demo` (cases/ucs_small_calibrated.toml, 2 ranks): peak 29.9 MPa at step 13,400,
    stopped at 14,800; its ceiling (loading.max_strain) lies at 30,011 steps."""
    h = pd.read_csv(DATA / "ucs_small_calibrated_history.csv").to_dict("records")
    stop, peak = h[-1]["step"], max(r["stress_Pa"] for r in h)
    totals = estimates(h, RunEstimate("stress_Pa", 30e6, 0.7, ceiling=30_011))
    # once the load passes 30 % of the peak, every estimate lies within 15 % of the true stop
    rising = [t for s, v, t in totals if v > 0.3 * peak]
    assert all(abs(t / stop - 1.0) <= 0.15 for t in rising), (stop, rising)
    assert all(s <= t <= 30_011 for s, v, t in totals)  # never past the ceiling, never behind the steps run


def test_a_concrete_curve_is_followed_after_its_peak():
    """A curve that falls to 70 % of its peak within half the peak strain: after the peak, within 10 %."""
    rows, stop = hognestad_rows()
    totals = estimates(rows, RunEstimate("stress_Pa", 30e6, 0.7, ceiling=2_000_000))
    falling = [t for s, v, t in totals if s > 1.2 * 20_000]
    assert falling and all(abs(t / stop - 1.0) <= 0.1 for t in falling), (stop, falling)
    assert all(s <= t <= 2_000_000 for s, v, t in totals)


def test_a_slow_softening_is_followed_once_it_is_seen():
    """A curve that softens four times slower: the estimate before the peak is short, the one after is right."""
    rows, stop = hognestad_rows(fall=0.15)
    totals = estimates(rows, RunEstimate("stress_Pa", 30e6, 0.7, ceiling=2_000_000))
    falling = [t for s, v, t in totals if s > 1.2 * 20_000]
    assert falling and all(abs(t / stop - 1.0) <= 0.1 for t in falling), (stop, falling)


def test_an_under_estimated_peak_moves_the_estimate_on():
    """A concrete twice as strong as its targets: the estimate grows as the load passes the expected peak."""
    rows, stop = hognestad_rows(fc=60e6)
    est = RunEstimate("stress_Pa", 30e6, 0.7, ceiling=2_000_000)
    early = est.total(rows[:10], 9)
    late = est.total(rows[:35], 34)  # the load is past 30 MPa here
    assert late > early
    assert rows[34]["stress_Pa"] > 30e6
