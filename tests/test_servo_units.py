"""The stress-rate servo on a synthetic specimen (no engine): it follows the rate, then hands over after the peak."""

from __future__ import annotations

import numpy as np
import pytest

from cdem.running.servo import StressRateServo, control_summary


def _specimen(strain: float, e_true: float, peak_strain: float) -> float:
    """Linear up to 80 % of the peak, parabolic to the peak, linear softening after it (Pa)."""
    fc = e_true * peak_strain * 0.6
    x = strain / peak_strain
    return fc * (2 * x - x**2) if x <= 1.0 else max(0.0, fc * (1.0 - 2.0 * (x - 1.0)))


def _run(rate, e_guess, noise, seed=1, chunks=4000):
    rng = np.random.default_rng(seed)
    h, dt_chunk, e_true, peak_strain = 0.08, 4e-6, 20e9, 1e-3
    servo = StressRateServo(rate, 0.05, h, e_guess, floor=0.02 * 12e6)
    v = servo.start()
    strain, t, rows = 0.0, 0.0, []
    for _ in range(chunks):
        strain += 2.0 * v * dt_chunk / h
        t += dt_chunk
        stress = _specimen(strain, e_true, peak_strain) * (1.0 + noise * rng.standard_normal())
        rows.append({"time_s": t, "stress_Pa": stress, "platen_strain": strain, "mode": servo.mode})
        v = servo.next_velocity(t, stress, strain, dt_chunk)
        if servo.mode == "displacement" and strain > 2.0 * peak_strain:
            break
    return servo, rows


@pytest.mark.parametrize("e_guess", [10e9, 20e9, 40e9])  # a guess off by 2x either way
def test_stress_follows_the_rate_until_the_peak(e_guess):
    rate = 2e9
    servo, rows = _run(rate, e_guess, noise=0.0)
    pre = [r for r in rows if r["mode"] == "stress" and 0.1 * 12e6 < r["stress_Pa"] < 0.9 * 12e6]
    assert len(pre) > 100
    err = max(abs(r["stress_Pa"] - rate * r["time_s"]) / (rate * r["time_s"]) for r in pre)
    assert err < 0.03  # within 3 % of rate x t from 10 % to 90 % of fc, whatever the initial guess
    s = control_summary(servo.state(), rows)
    assert s["achieved_Pa_s"] == pytest.approx(rate, rel=0.02)


def test_hands_over_after_the_peak_not_before_even_with_noise():
    servo, rows = _run(2e9, 20e9, noise=0.01)
    stress = np.array([r["stress_Pa"] for r in rows])
    peak = int(np.argmax(stress))
    switch = next(i for i, r in enumerate(rows) if r["mode"] == "displacement")
    assert switch > peak  # the servo keeps the stress rising up to the peak
    assert servo.switched_at_stress > 0.5 * stress[peak]
    assert servo.velocity == servo.v_max  # displacement control at the ceiling speed after the peak


def test_state_round_trips_for_a_resumed_run():
    servo, _ = _run(2e9, 20e9, noise=0.0, chunks=50)
    again = StressRateServo.from_state(servo.state())
    assert again == servo
    assert again.next_velocity(1e-3, 1e6, 5e-5, 4e-6) == servo.next_velocity(1e-3, 1e6, 5e-5, 4e-6)
