"""The explicit time step of a bonded assembly (s).

Two rules, chosen by ``loading.timestep_rule``:

``stability`` (default): a guaranteed bound on the highest natural frequency of the linearised
assembly, from each bond model's own kinematics, and the velocity-Verlet limit for that frequency.
Each particle carries three translational and three rotational degrees of freedom. A bond between
particles a and b (unit normal n, centre distance L) has a normal spring kn along n, a shear spring
ks acting at the bond's point, a bending spring kb and a twisting spring kt (N/m, N/m, N m/rad,
N m/rad). The bond's point lies ``la`` from a's centre and ``lb`` from b's:

* the toolkit's bond style ``cdem`` (parallel bond, Hentz) applies its shear force at the middle of
  the gap between the two surfaces, as PFC does: la = ra + (L - ra - rb)/2, lb = L - la;
* LAMMPS ``bpm/rotational`` applies it at the midpoint of the centres: la = lb = L/2 (a small
  particle bonded to a large one then turns against a lever far longer than its radius);
* ``bpm/spring/plastic`` (steel) has an axial spring only.

The stiffness blocks of one bond, in the particles' translations u and rotations t, have the
spectral norms  |K(ua,ua)| = |K(ua,ub)| = max(kn, ks),  |K(ua,ta)| = ks la,  |K(ua,tb)| = ks lb,
|K(ta,ta)| = max(ks la^2 + kb, kt),  |K(ta,tb)| = max(|ks la lb - kb|, kt).  By the block Gershgorin
theorem the largest eigenvalue of M^-1/2 K M^-1/2 (omega_max^2) is at most the largest row sum of
these norms scaled by 1/sqrt(m_i m_j) (masses, or moments of inertia 2/5 m r^2 for rotations).
A wall contact adds its normal and tangential springs to the particle's own blocks. The central
difference (velocity-Verlet) step is stable below dt = 2 (sqrt(1 + z^2) - z) / omega_max for a
viscous damping ratio z (Belytschko, Liu and Moran, Nonlinear Finite Elements, 2000, section 6.3).
The step used is ``timestep_safety`` x that bound: contacts that form later, nonlinear softening
and rounding are what the fraction covers. `cdem timestep CASE` measures the largest stable step
of the packed specimen against the bound.

``legacy``: the project's first rule, 0.2 x min over particles of sqrt(m / sum(kn + ks)) and
sqrt(I / sum(kb + ks (L/2)^2)), the (L/2)^2 lever arm being bpm/rotational's, applied to every
bond model. It is kept so that results can be compared with it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

RULES = ("stability", "legacy")
DEFAULT_SAFETY = {"stability": 0.8, "legacy": 0.2}

# where each bond style applies its shear force (see the module docstring)
CONTACT_POINT = "contact_point"
MIDPOINT = "midpoint"
AXIAL = "axial"
LEVER_OF_STYLE = {"cdem": CONTACT_POINT, "bpm/rotational": MIDPOINT, "bpm/spring/plastic": AXIAL}


@dataclass(frozen=True)
class BondStiffness:
    """Per bond (arrays of one length): particle indices (m, 2), springs and lever arms (m)."""

    pairs: np.ndarray
    kn: np.ndarray  # N/m
    ks: np.ndarray  # N/m
    kb: np.ndarray  # N m/rad
    kt: np.ndarray  # N m/rad
    lever_a: np.ndarray  # m, from the first particle's centre to where the shear force acts
    lever_b: np.ndarray  # m, from the second particle's centre


def levers(kind: str, ra: np.ndarray, rb: np.ndarray, length: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Lever arms (m) of each bond's shear force about its two particles' centres for one bond style."""
    if kind == CONTACT_POINT:
        la = ra + 0.5 * (length - ra - rb)
        return la, length - la
    if kind == MIDPOINT:
        return 0.5 * length, 0.5 * length
    return np.zeros_like(length), np.zeros_like(length)


def frequency_bound(radii: np.ndarray, masses: np.ndarray, bonds: BondStiffness,
                    wall_kn: float = 0.0, wall_kt: float = 0.0) -> float:
    """Upper bound (rad/s) on the highest natural frequency of the linearised assembly (block Gershgorin).

    ``wall_kn``, ``wall_kt`` (N/m): one wall contact on every particle, its tangential spring acting
    at the particle's surface.
    """
    n = len(radii)
    m = np.asarray(masses, dtype=float)
    inertia = 0.4 * m * radii**2
    sm, si = np.sqrt(m), np.sqrt(inertia)
    row_u = (wall_kn / m) + wall_kt * radii / (sm * si)
    row_t = wall_kt * radii**2 / inertia + wall_kt * radii / (sm * si)
    row_u = np.array(row_u, dtype=float) * np.ones(n)
    row_t = np.array(row_t, dtype=float) * np.ones(n)
    if len(bonds.pairs):
        a, b = bonds.pairs[:, 0], bonds.pairs[:, 1]
        la, lb = bonds.lever_a, bonds.lever_b
        k_tr = np.maximum(bonds.kn, bonds.ks)
        for i, j, li, lj in ((a, b, la, lb), (b, a, lb, la)):
            u = (k_tr / m[i] + k_tr / (sm[i] * sm[j]) + bonds.ks * li / (sm[i] * si[i]) + bonds.ks * lj / (sm[i] * si[j]))
            t = (np.maximum(bonds.ks * li**2 + bonds.kb, bonds.kt) / inertia[i]
                 + np.maximum(np.abs(bonds.ks * li * lj - bonds.kb), bonds.kt) / (si[i] * si[j])
                 + bonds.ks * li / (si[i] * sm[i]) + bonds.ks * li / (si[i] * sm[j]))
            np.add.at(row_u, i, u)
            np.add.at(row_t, i, t)
    g = float(max(row_u.max(initial=0.0), row_t.max(initial=0.0)))
    return math.sqrt(g) if g > 0 else 0.0


def verlet_limit(omega_max: float, damping_ratio: float = 0.0) -> float:
    """s: the largest stable central-difference step for frequency ``omega_max`` (rad/s) and viscous
    damping ratio ``damping_ratio``."""
    if omega_max <= 0.0:
        return math.inf
    z = damping_ratio
    return 2.0 * (math.sqrt(1.0 + z * z) - z) / omega_max


def stability_timestep(radii: np.ndarray, masses: np.ndarray, bonds: BondStiffness, damping_ratio: float,
                       wall_kn: float = 0.0, wall_kt: float = 0.0) -> float:
    """s: the guaranteed-stable step of the linearised assembly (before any safety fraction)."""
    return verlet_limit(frequency_bound(radii, masses, bonds, wall_kn, wall_kt), damping_ratio)


def legacy_timestep(radii: np.ndarray, masses: np.ndarray, bonds: BondStiffness, extra_k: float = 0.0) -> float:
    """s: min over particles of sqrt(m / sum(kn + ks)) and sqrt(I / sum(kb + ks (L/2)^2)), whatever the
    bond style (the first rule; see the module docstring). ``extra_k`` (N/m): one wall contact."""
    n = len(radii)
    m = np.asarray(masses, dtype=float)
    inertia = 0.4 * m * radii**2
    k_tr = np.full(n, float(extra_k))
    k_rot = np.zeros(n)
    half = 0.5 * (bonds.lever_a + bonds.lever_b)  # the centre distance / 2 (bonds hold L = la + lb)
    for col in (0, 1):
        np.add.at(k_tr, bonds.pairs[:, col], bonds.kn + bonds.ks)
        np.add.at(k_rot, bonds.pairs[:, col], bonds.kb + bonds.ks * half**2)
    # a particle without stiffness of one kind (e.g. a steel sphere with axial springs only) sets no limit
    with np.errstate(divide="ignore"):
        t_tr = np.where(k_tr > 0, np.sqrt(m / np.where(k_tr > 0, k_tr, 1.0)), np.inf)
        t_rot = np.where(k_rot > 0, np.sqrt(inertia / np.where(k_rot > 0, k_rot, 1.0)), np.inf)
    return float(min(t_tr.min(), t_rot.min()))
