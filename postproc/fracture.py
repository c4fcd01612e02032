"""Fracture quantities from a run's curves (SI units): the work of fracture of a notched beam after RILEM
TC 50-FMC (1985), and the stress-crack opening curve of a direct tension test."""

from __future__ import annotations

import numpy as np


def work_of_fracture(
    deflection: np.ndarray, load: np.ndarray, ligament_area: float, weight_between_supports: float = 0.0
) -> dict[str, float]:
    """RILEM TC 50-FMC: G_F = (W0 + m g delta0) / A_lig.

    ``deflection`` (m) and ``load`` (N) from the start of loading to the end of the test; W0 (J) is the area
    under the curve, delta0 the deflection at the end, m g (N) the weight of the beam between the supports
    (zero without gravity: nothing but the jack then loads the beam) and A_lig (m^2) the ligament's area
    b (h - a0). The test should end near zero load: ``end_load_fraction`` says how near it came (the work
    beyond the end is missing from W0)."""
    d = np.asarray(deflection, dtype=float)
    p = np.asarray(load, dtype=float)
    if len(d) < 2 or len(d) != len(p):
        raise ValueError(
            f"work of fracture: need two or more (deflection, load) points of equal count, got {len(d)} and {len(p)}"
        )
    if not ligament_area > 0.0:
        raise ValueError(f"work of fracture: the ligament area must be > 0 m^2, got {ligament_area}")
    d = d - d[0]
    w0 = float(np.trapezoid(p, d))
    delta0 = float(d[-1])
    peak = float(p.max())
    gf = (w0 + weight_between_supports * delta0) / ligament_area
    return {
        "fracture_energy_J_per_m2": gf,
        "work_of_load_J": w0,
        "self_weight_work_J": weight_between_supports * delta0,
        "final_deflection_m": delta0,
        "end_load_fraction": float(p[-1] / peak) if peak > 0 else float("nan"),
    }


def elastic_compliance(elongation: np.ndarray, stress: np.ndarray, fraction: float = 0.4) -> float:
    """m/Pa: the secant compliance of a tension specimen's rising branch at ``fraction`` of its peak stress,
    elongation over stress, interpolated between the two records around it (the elastic part the crack
    opening leaves out)."""
    u, s = np.asarray(elongation, dtype=float), np.asarray(stress, dtype=float)
    ip = int(np.argmax(s))
    target = fraction * s[ip]
    above = np.nonzero(s[: ip + 1] >= target)[0]
    if s[ip] <= 0 or not len(above) or above[0] == 0:
        raise ValueError(
            f"the rising branch has no record below {fraction:g} of its peak stress to read its compliance from"
        )
    i = int(above[0])
    t = (target - s[i - 1]) / (s[i] - s[i - 1])
    return float((u[i - 1] + t * (u[i] - u[i - 1])) / target)


def crack_opening(elongation: np.ndarray, stress: np.ndarray, compliance: float) -> np.ndarray:
    """m: the crack opening of a direct tension test, the elongation of the length that holds the crack
    less its elastic part, w = u - sigma C (u in m, sigma in Pa, C in m/Pa; tension positive)."""
    return np.asarray(elongation, dtype=float) - np.asarray(stress, dtype=float) * compliance


def softening_curve(elongation: np.ndarray, stress: np.ndarray, compliance: float) -> dict:
    """The stress-crack opening curve after the peak of a direct tension test: openings (m, from the opening at
    the peak) and stresses (Pa), and the fracture energy it dissipates, the area under it to its end (J/m^2;
    what lies beyond the end is missing: ``end_stress_fraction`` says how far it came)."""
    s = np.asarray(stress, dtype=float)
    ip = int(np.argmax(s))
    w = crack_opening(elongation, s, compliance)[ip:]
    w = np.maximum.accumulate(w - w[0])  # the crack does not close while the stress falls
    sig = s[ip:]
    return {
        "opening_m": w,
        "stress_Pa": sig,
        "fracture_energy_J_per_m2": float(np.trapezoid(sig, w)),
        "end_stress_fraction": float(sig[-1] / sig[0]) if sig[0] > 0 else float("nan"),
    }
