"""What the design codes and the fracture-mechanics literature predict for a concrete of given fcm, Ecm, fctm
and G_F: the references the toolkit's results are drawn against (SI units in and out unless a name says
otherwise).

- EN 1992-1-1:2004, Table 3.1 (eps_c1) and eq. (3.14) (the stress-strain curve for structural analysis), and
  eq. (3.23) (the flexural tensile strength).
- fib Model Code 2010, eq. (5.1-8) (flexural from axial tensile strength), eq. (5.1-9) (fracture energy),
  the bilinear stress-crack opening law of 5.1.5.2, and eq. (5.1-26) with Table 5.1-8 (the stress-strain curve
  in compression).
- Hillerborg, Modeer and Petersson (1976): the characteristic length l_ch = E G_F / ft^2.
- Bazant (1984): the size effect law sigma_N = B ft / sqrt(1 + D / D0).
"""

from __future__ import annotations

import math

import numpy as np

MPA = 1e6


def ec2_peak_strain(fcm: float) -> float:
    """EN 1992-1-1 Table 3.1: strain at the peak stress, eps_c1 = 0.7 fcm^0.31 per mille (fcm in MPa), at most
    2.8 per mille. ``fcm`` in Pa; returns a strain (-)."""
    return min(0.7 * (fcm / MPA) ** 0.31, 2.8) * 1e-3


def ec2_curve(strain: np.ndarray, fcm: float, ecm: float) -> np.ndarray:
    """EN 1992-1-1 eq. (3.14): sigma / fcm = (k eta - eta^2) / (1 + (k - 2) eta), eta = eps / eps_c1,
    k = 1.05 Ecm eps_c1 / fcm; Pa at each strain (compression positive), zero past eps_cu1 = 3.5 per mille
    and where the formula turns negative."""
    eps_c1 = ec2_peak_strain(fcm)
    k = 1.05 * ecm * eps_c1 / fcm
    eta = np.asarray(strain, dtype=float) / eps_c1
    sigma = fcm * (k * eta - eta**2) / (1.0 + (k - 2.0) * eta)
    return np.where((eta >= 0.0) & (np.asarray(strain) <= 3.5e-3) & (sigma > 0.0), sigma, 0.0)


EC2_FCM_RANGE = (20e6, 98e6)  # Pa: Table 3.1's classes C12/15-C90/105 (fcm = fck + 8 MPa)

# fib Model Code 2010 Table 5.1-8, normal weight concrete: fck (MPa), Ec1 = fcm / eps_c1 (GPa), eps_c,lim (per mille)
MC2010_TABLE = (
    (12, 11.1, 3.5),
    (16, 12.2, 3.5),
    (20, 13.3, 3.5),
    (25, 14.9, 3.5),
    (30, 16.5, 3.5),
    (35, 18.2, 3.5),
    (40, 20.0, 3.5),
    (45, 21.6, 3.5),
    (50, 23.2, 3.4),
    (55, 24.7, 3.4),
    (60, 26.2, 3.3),
    (70, 28.9, 3.2),
    (80, 31.4, 3.1),
    (90, 33.8, 3.0),
    (100, 36.0, 3.0),
    (110, 39.3, 3.0),
    (120, 43.2, 3.0),
)
MC2010_FCM_RANGE = (20e6, 128e6)  # Pa: C12-C120


def mc2010_peak_strain(fcm: float) -> float:
    """fib Model Code 2010 Table 5.1-8: eps_c1 = fcm / Ec1 with Ec1 interpolated at fck = fcm - 8 MPa (clamped
    to the table's C12-C120); a strain (-), ``fcm`` in Pa."""
    fck = fcm / MPA - 8.0
    grades = [row[0] for row in MC2010_TABLE]
    ec1 = float(np.interp(fck, grades, [row[1] for row in MC2010_TABLE])) * 1e9
    return fcm / ec1


def mc2010_curve(strain: np.ndarray, fcm: float, ecm: float) -> np.ndarray:
    """fib Model Code 2010 eq. (5.1-26): sigma / fcm = (k eta - eta^2) / (1 + (k - 2) eta), eta = eps / eps_c1,
    k = Eci / Ec1, with Eci = Ecm / alpha_i (eq. 5.1-21, alpha_i = 0.8 + 0.2 fcm / 88 MPa, at most 1) and
    Ec1 = fcm / eps_c1 (Table 5.1-8); Pa at each strain (compression positive), zero past eps_c,lim."""
    eps_c1 = mc2010_peak_strain(fcm)
    alpha = min(0.8 + 0.2 * (fcm / MPA) / 88.0, 1.0)
    k = (ecm / alpha) / (fcm / eps_c1)
    fck = fcm / MPA - 8.0
    lim = float(np.interp(fck, [row[0] for row in MC2010_TABLE], [row[2] for row in MC2010_TABLE])) * 1e-3
    eta = np.asarray(strain, dtype=float) / eps_c1
    sigma = fcm * (k * eta - eta**2) / (1.0 + (k - 2.0) * eta)
    return np.where((eta >= 0.0) & (np.asarray(strain) <= lim) & (sigma > 0.0), sigma, 0.0)


def within(fcm: float, bounds: tuple[float, float]) -> bool:
    """Whether ``fcm`` (Pa) lies in a code's range of classes."""
    return bounds[0] <= fcm <= bounds[1]


def ec2_strain_at(fraction: float, fcm: float, ecm: float) -> float:
    """The strain (-) on the rising branch of eq. (3.14) where sigma = fraction x fcm (0 < fraction <= 1)."""
    if not 0.0 < fraction <= 1.0:
        raise ValueError(f"fraction must lie in (0, 1], got {fraction}")
    eps_c1 = ec2_peak_strain(fcm)
    k = 1.05 * ecm * eps_c1 / fcm
    # eta^2 + (f (k - 2) - k) eta + f = 0, the smaller root
    b = fraction * (k - 2.0) - k
    disc = max(b * b - 4.0 * fraction, 0.0)
    return eps_c1 * (-b - math.sqrt(disc)) / 2.0


def ec2_flexural_ratio(height: float) -> float:
    """EN 1992-1-1 eq. (3.23): fctm,fl / fctm = max(1.6 - h / 1000, 1) with h in mm (``height`` in m)."""
    return max(1.6 - height * 1e3 / 1000.0, 1.0)


def mc2010_flexural_ratio(height: float) -> float:
    """fib Model Code 2010 eq. (5.1-8): fctm,fl / fctm = (1 + 0.06 h^0.7) / (0.06 h^0.7), h in mm."""
    a = 0.06 * (height * 1e3) ** 0.7
    return (1.0 + a) / a


def mc2010_fracture_energy(fcm: float) -> float:
    """fib Model Code 2010 eq. (5.1-9): G_F = 73 fcm^0.18 N/m (fcm in MPa; ``fcm`` in Pa)."""
    return 73.0 * (fcm / MPA) ** 0.18


def mc2010_softening(w: np.ndarray, ft: float, gf: float) -> np.ndarray:
    """fib Model Code 2010 5.1.5.2, the bilinear stress-crack opening law: sigma = ft (1 - 0.8 w / w1) to
    w1 = G_F / ft, then ft (0.25 - 0.05 w / w1) to w_c = 5 w1, zero beyond (Pa at openings w in m)."""
    w = np.asarray(w, dtype=float)
    w1 = gf / ft
    first = ft * (1.0 - 0.8 * w / w1)
    second = ft * (0.25 - 0.05 * w / w1)
    return np.where(w <= w1, first, np.where(w <= 5.0 * w1, second, 0.0))


def characteristic_length(modulus: float, gf: float, ft: float) -> float:
    """m: Hillerborg's l_ch = E G_F / ft^2."""
    return modulus * gf / ft**2


def size_effect_fit(depths: np.ndarray, sigma_n: np.ndarray) -> dict[str, float]:
    """Bazant's size effect law fitted to nominal strengths at geometrically similar sizes: 1 / sigma_N^2 is
    linear in D, 1 / sigma_N^2 = (1 + D / D0) / (B ft)^2 (least squares). Returns B ft (Pa), D0 (m) and the
    fit's largest relative error in sigma_N; D0 is inf where the strengths do not fall with size."""
    d = np.asarray(depths, dtype=float)
    s = np.asarray(sigma_n, dtype=float)
    if len(d) < 2 or len(np.unique(d)) < 2:
        raise ValueError("the size effect law needs nominal strengths at two sizes at least")
    y = 1.0 / s**2
    slope, intercept = np.polyfit(d, y, 1)
    if intercept <= 0.0:  # strengths falling faster than the law allows: LEFM-like, B ft from the slope alone
        raise ValueError(
            "nominal strengths fall faster than the size effect law allows (its intercept is not positive)"
        )
    bft = 1.0 / math.sqrt(intercept)
    d0 = intercept / slope if slope > 0.0 else math.inf
    fitted = bft / np.sqrt(1.0 + d / d0) if math.isfinite(d0) else np.full_like(d, bft)
    return {"B_ft_Pa": bft, "D0_m": d0, "max_error": float(np.max(np.abs(fitted / s - 1.0)))}
