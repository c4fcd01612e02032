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


def test_without_a_terminal_progress_is_whole_lines_every_five_percent(monkeypatch, capsys):
    """A log file or a batch job's output gets one readable line per 5 % (no carriage returns)."""
    from cdem.running.bars import COLUMNS_ENV, PlainProgress, progress_bar

    monkeypatch.delenv(COLUMNS_ENV, raising=False)
    bar = progress_bar(10_000, "ucs_tiny loading")
    assert isinstance(bar, PlainProgress)
    for _ in range(100):
        bar.update(100)
        bar.set_postfix_str("stress 2.5 MPa, peak 2.6, broken 12")
    bar.close()
    err = capsys.readouterr().err
    assert "\r" not in err
    lines = err.splitlines()
    assert len(lines) == 20  # 5 %, 10 %, ..., 100 %
    assert lines[0].startswith("ucs_tiny loading: 5 % (500 of about 10,000 steps)")
    assert lines[-1].startswith("ucs_tiny loading: 100 %") and lines[-1].endswith("broken 12")


def test_a_bar_for_the_ranks_of_a_job_fits_the_starters_terminal(monkeypatch):
    """Under a job cdem started, the ranks write through pipes: the width the starter put in the
    environment sets the bar, and a long case name and postfix are cut to it, not wrapped."""
    from tqdm import tqdm

    from cdem.running.bars import COLUMNS_ENV, progress_bar

    monkeypatch.setenv(COLUMNS_ENV, "80")
    bar = progress_bar(2_000_000, "4pb_rc_thesis_calibrated loading")
    try:
        assert isinstance(bar, tqdm) and bar.ncols == 80
        bar.update(130)
        bar.set_postfix_str("load 1.78 kN, peak 1.81, broken 0, and a long tail that would wrap")
        line = bar.format_meter(**bar.format_dict)
        assert len(line) <= 80
    finally:
        bar.close()


def test_a_load_that_rises_again_after_its_peak_keeps_the_bar_below_its_end():
    """After a drop, the load climbs back without a new peak: the estimate stays ahead of the steps run."""
    rows = [
        {"step": 500 * k, "stress_Pa": v}
        for k, v in enumerate([0, 5, 10, 15, 20, 25, 30, 24, 20, 21, 22, 23, 24, 25, 26, 27, 28, 28.5, 29, 29.5])
    ]
    est = RunEstimate("stress_Pa", 30.0, 0.7, ceiling=2_000_000)
    for n in range(12, len(rows) + 1):  # from where the fit over the rows since the peak rises
        part = rows[:n]
        done = part[-1]["step"]
        assert est.total(part, 6) >= 1.1 * done, n
