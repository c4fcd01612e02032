"""The stress-rate servo on a synthetic specimen (no engine): it follows the rate, then hands over after the peak."""

from __future__ import annotations

import numpy as np
import pytest

from cdem.running.servo import (
    CmodServo,
    StressRateServo,
    cmod_control_summary,
    control_summary,
)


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


# ---- the CMOD servo of a notched beam (loading.control = "cmod") ----------------------------------------
def _notched_beam(travel: float) -> float:
    """m of crack mouth opening at ``travel`` m of jack: 0.5 per unit travel up to 20 um of travel (the elastic
    beam), then 4 per unit (the crack runs: the mouth opens much faster than the jack moves)."""
    return 0.5 * travel if travel <= 20e-6 else 10e-6 + 4.0 * (travel - 20e-6)


def _run_cmod(rate=0.01, v_max=0.05, hold=1e-3, ramp=2e-4, chunk=2e-5, chunks=600):
    servo = CmodServo(rate, v_max, hold, ramp)
    t, travel, rows = 0.0, 0.0, []
    for _ in range(chunks):
        cmod = _notched_beam(travel)
        v = servo.next_velocity(t, travel, cmod, chunk)
        rows.append(
            {
                "time_s": t,
                "jack": travel,
                "cmod_m": cmod,
                "roller_speed_m_s": v,
                "load_force_N": min(travel, 20e-6) - max(travel - 20e-6, 0.0),
            }
        )
        travel += v * chunk
        t += chunk
    return servo, rows


def test_cmod_servo_holds_during_the_hold_then_opens_the_mouth_at_the_rate():
    servo, rows = _run_cmod()
    hold = [r for r in rows if r["time_s"] < 1e-3]
    assert all(r["roller_speed_m_s"] == 0.0 for r in hold)
    speeds = np.array([r["roller_speed_m_s"] for r in rows])
    assert speeds.max() <= 0.05 and speeds.min() >= 0.0
    assert np.all(np.abs(np.diff(speeds)) <= 0.05 * 2e-5 / 2e-4 + 1e-15)  # it changes no faster than the ramp
    # well past the start the opening follows rate x t: a small lag, and the slope is the rate
    late = [r for r in rows if r["time_s"] > 2e-3]
    t = np.array([r["time_s"] for r in late])
    cmod = np.array([r["cmod_m"] for r in late])
    assert np.polyfit(t, cmod, 1)[0] == pytest.approx(0.01, rel=0.03)
    t0, c0 = servo.started
    # the largest lag comes where the opening per travel jumps 8-fold within a chunk: the roller then slows
    # no faster than its ramp (from 0.02 to 0.0025 m/s in 70 us), during which the mouth runs 2-3 um ahead
    assert np.max(np.abs(0.01 * (t - t0) - (cmod - c0))) < 4e-6


def test_cmod_servo_slows_the_roller_once_the_crack_runs():
    """Before the crack (0.5 um of opening per um of travel) the roller runs at rate / 0.5; once the crack
    runs (4 per unit) it slows to rate / 4: the softening branch is followed, not jumped."""
    servo, rows = _run_cmod()
    before = [r["roller_speed_m_s"] for r in rows if 12e-6 < r["jack"] < 18e-6]
    after = [r["roller_speed_m_s"] for r in rows if r["jack"] > 25e-6]
    assert np.mean(before) == pytest.approx(0.01 / 0.5, rel=0.1)
    assert np.mean(after) == pytest.approx(0.01 / 4.0, rel=0.1)
    summary = cmod_control_summary(servo.state(), rows)
    assert summary["speed_after_peak_m_s"] < 0.5 * summary["speed_before_peak_m_s"]
    assert summary["target_m_s"] == 0.01 and abs(summary["achieved_relative_error"]) < 0.1


def test_cmod_servo_state_round_trips():
    servo, _ = _run_cmod(chunks=120)
    again = CmodServo.from_state(servo.state())
    assert again.state() == servo.state()
    assert again.next_velocity(2.4e-3, 3e-6, 1.5e-6, 2e-5) == servo.next_velocity(2.4e-3, 3e-6, 1.5e-6, 2e-5)


def test_cmod_servo_waits_while_the_crack_runs_ahead():
    """An opening ahead of its target (an unstable burst) brings the roller to a stop within one ramp time,
    never faster than the ramp, and it stays there until the target catches up."""
    servo = CmodServo(0.01, 0.05, 0.0, 1e-4)
    for k in range(40):  # 0.5 um of opening per um of travel: the roller settles at 0.02 m/s
        servo.next_velocity(k * 2e-5, k * 2e-5 * 0.02, k * 2e-5 * 0.01, 2e-5)
    assert servo.velocity == pytest.approx(0.02)
    speeds = []
    for j in range(8):  # the mouth jumps 50 um ahead and stays there
        speeds.append(servo.next_velocity((40 + j) * 2e-5, 40 * 2e-5 * 0.02, 50e-6 + 40 * 2e-5 * 0.01, 2e-5))
    step = 0.05 * 2e-5 / 1e-4
    assert np.all(np.diff([0.02, *speeds]) >= -step - 1e-15)  # slowing no faster than the ramp
    assert speeds[1] == 0.0 and speeds[-1] == 0.0  # stopped after 0.02 / 0.01 = 2 chunks, and waiting


def _beam_with_inertia(servo: CmodServo, duration=24e-3, chunk=17e-6, dt=0.5e-6):
    """A notched 75 mm beam as one oscillator: its first mode (modal mass 0.59 kg, 2 % damping) between the
    roller's contact (135 MN/m) and the beam's stiffness (79 MN/m, softening linearly after 2.35 kN to zero
    over 200 um); CMOD = 1.07 x the modal deflection. Its first period is 330 us. Returns rows per chunk."""
    kc, kb, m, fp, ys = 135e6, 79e6, 0.59, 2.35e3, 200e-6
    c = 2 * 0.02 * m * np.sqrt((kb + kc) / m)
    y = v = travel = t = 0.0
    rows = []
    for _ in range(int(duration / chunk)):
        speed = servo.next_velocity(t, travel, 1.07 * y, chunk)
        for _ in range(int(round(chunk / dt))):
            beam = kb * y if y <= fp / kb else max(0.0, fp * (1 - (y - fp / kb) / ys))
            v += (max(0.0, kc * (travel - y)) - beam - c * v) / m * dt
            y += v * dt
            travel += speed * dt
            t += dt
        rows.append((t, max(0.0, kc * (travel - y))))
    return np.array(rows)


def _saw(rows: np.ndarray, period=330e-6) -> tuple[float, float]:
    """Largest departure of the load from its running mean over two periods, before and after the peak, as a
    fraction of the peak."""
    t, f = rows[:, 0], rows[:, 1]
    k = int(round(2 * period / (t[1] - t[0])))
    mean = np.convolve(f, np.ones(k) / k, mode="same")
    ip = int(np.argmax(mean))
    idx = np.arange(len(f))
    pre = (mean > 0.2 * mean[ip]) & (idx < ip) & (idx > k)
    post = (idx > ip) & (idx < len(f) - k)
    return (
        float(np.max(np.abs(f[pre] - mean[pre])) / mean[ip]),
        float(np.max(np.abs(f[post] - mean[post])) / mean[ip]),
    )


def test_cmod_servo_does_not_drive_the_beams_first_mode():
    """With its defaults (closing time and fit window of one bending period) the servo keeps the load within a
    few per cent of its running mean on both branches; answering over five chunks (85 us) instead, as it
    first did, makes the load saw at the beam's period."""
    calm = _saw(_beam_with_inertia(CmodServo(0.005, 0.01, 0.0, 330e-6)))
    fast = _saw(_beam_with_inertia(CmodServo(0.005, 0.01, 0.0, 330e-6, closing_time=85e-6, window_time=85e-6)))
    assert calm[0] < 0.05 and calm[1] < 0.08
    assert calm[0] < 0.7 * fast[0] and calm[1] < 0.7 * fast[1]
