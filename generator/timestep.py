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

``eigen``: the same velocity-Verlet limit for the exact highest frequency of the linearised bonded
assembly instead of its bound. The stiffness is written as K = C^T C, one row of C per bond mode
(normal, two shears at the bond's point, two bendings, twist) holding sqrt(k) times that mode's
deformation per unit displacement or rotation of the two particles; Lanczos iteration (scipy's eigsh on
the operator M^-1/2 C^T C M^-1/2, never formed) finds its largest eigenvalue. Wall contacts are added
by Weyl's inequality: omega_max^2 <= lambda_max(bonds) + the largest wall term of any particle, as in
the bound. On the packed specimens here the exact frequency is 0.6-0.66 of the bound, so the step is
1.5-1.7 times longer; ``cdem timestep`` measures how far the engine stays stable beyond it.

``legacy``: the project's first rule, 0.2 x min over particles of sqrt(m / sum(kn + ks)) and
sqrt(I / sum(kb + ks (L/2)^2)), the (L/2)^2 lever arm being bpm/rotational's, applied to every
bond model. It is kept so that results can be compared with it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

RULES = ("stability", "eigen", "legacy")
DEFAULT_SAFETY = {"stability": 0.8, "eigen": 0.8, "legacy": 0.2}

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


def _wall_rows(radii: np.ndarray, masses: np.ndarray, wall_kn: float, wall_kt: float) -> tuple[np.ndarray, np.ndarray]:
    """rad^2/s^2 per particle: one wall contact's share of its translation and rotation rows, the
    tangential spring acting at the particle's surface (``masses`` as floats)."""
    inertia = 0.4 * masses * radii**2
    sm, si = np.sqrt(masses), np.sqrt(inertia)
    row_u = wall_kn / masses + wall_kt * radii / (sm * si)
    row_t = wall_kt * radii**2 / inertia + wall_kt * radii / (sm * si)
    return np.array(row_u, dtype=float) * np.ones(len(radii)), np.array(row_t, dtype=float) * np.ones(len(radii))


def frequency_bound(
    radii: np.ndarray, masses: np.ndarray, bonds: BondStiffness, wall_kn: float = 0.0, wall_kt: float = 0.0
) -> float:
    """Upper bound (rad/s) on the highest natural frequency of the linearised assembly (block Gershgorin).

    ``wall_kn``, ``wall_kt`` (N/m): one wall contact on every particle, its tangential spring acting
    at the particle's surface.
    """
    m = np.asarray(masses, dtype=float)
    inertia = 0.4 * m * radii**2
    sm, si = np.sqrt(m), np.sqrt(inertia)
    row_u, row_t = _wall_rows(radii, m, wall_kn, wall_kt)
    if len(bonds.pairs):
        a, b = bonds.pairs[:, 0], bonds.pairs[:, 1]
        la, lb = bonds.lever_a, bonds.lever_b
        k_tr = np.maximum(bonds.kn, bonds.ks)
        for i, j, li, lj in ((a, b, la, lb), (b, a, lb, la)):
            u = k_tr / m[i] + k_tr / (sm[i] * sm[j]) + bonds.ks * li / (sm[i] * si[i]) + bonds.ks * lj / (sm[i] * si[j])
            t = (
                np.maximum(bonds.ks * li**2 + bonds.kb, bonds.kt) / inertia[i]
                + np.maximum(np.abs(bonds.ks * li * lj - bonds.kb), bonds.kt) / (si[i] * si[j])
                + bonds.ks * li / (si[i] * sm[i])
                + bonds.ks * li / (si[i] * sm[j])
            )
            np.add.at(row_u, i, u)
            np.add.at(row_t, i, t)
    g = float(max(row_u.max(initial=0.0), row_t.max(initial=0.0)))
    return math.sqrt(g) if g > 0 else 0.0


def _wall_terms(radii: np.ndarray, masses: np.ndarray, wall_kn: float, wall_kt: float) -> float:
    """rad^2/s^2: the largest row of one wall contact on any particle (translation or rotation)."""
    if not len(radii):
        return 0.0
    row_u, row_t = _wall_rows(radii, np.asarray(masses, dtype=float), wall_kn, wall_kt)
    return float(max(row_u.max(), row_t.max()))


def bond_modes_operator(positions: np.ndarray, radii: np.ndarray, masses: np.ndarray, bonds: BondStiffness):
    """The sparse matrix C M^-1/2 (6 rows per bond, 6 columns per particle: translations then rotations)
    whose Gram matrix is the mass-scaled stiffness M^-1/2 K M^-1/2 of the bonds (see the module docstring)."""
    from scipy import sparse  # noqa: PLC0415  (scipy, only for the eigen rule)

    n, nb = len(radii), len(bonds.pairs)
    a, b = bonds.pairs[:, 0], bonds.pairs[:, 1]
    d = positions[b] - positions[a]
    nrm = d / np.linalg.norm(d, axis=1)[:, None]
    ref = np.where(np.abs(nrm[:, [0]]) < 0.9, np.array([[1.0, 0.0, 0.0]]), np.array([[0.0, 1.0, 0.0]]))
    t1 = np.cross(nrm, ref)
    t1 /= np.linalg.norm(t1, axis=1)[:, None]
    t2 = np.cross(nrm, t1)
    zero = np.zeros_like(nrm)
    # per mode: stiffness and the deformation per unit (u_a, theta_a, u_b, theta_b); the shear at the bond's
    # point is t . (u_b - u_a - la theta_a x n - lb theta_b x n), and t . (theta x n) = theta . (n x t)
    modes = [(bonds.kn, -nrm, zero, nrm, zero), (bonds.kt, zero, -nrm, zero, nrm)]
    for t in (t1, t2):
        nt = np.cross(nrm, t)
        modes.append((bonds.ks, -t, -bonds.lever_a[:, None] * nt, t, -bonds.lever_b[:, None] * nt))
        modes.append((bonds.kb, zero, -t, zero, t))
    m = np.asarray(masses, dtype=float)
    inertia = 0.4 * m * radii**2
    scale = 1.0 / np.sqrt(np.stack([m, m, m, inertia, inertia, inertia], axis=1).ravel())
    rows, cols, vals = [], [], []
    base = np.arange(nb)
    for q, (k, *blocks) in enumerate(modes):
        root = np.sqrt(k)
        for block, particle, offset in zip(blocks, (a, a, b, b), (0, 3, 0, 3)):
            for j in range(3):
                col = 6 * particle + offset + j
                rows.append(q * nb + base)
                cols.append(col)
                vals.append(root * block[:, j] * scale[col])
    return sparse.csr_matrix(
        (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(6 * nb, 6 * n)
    )


def highest_frequency(
    positions: np.ndarray,
    radii: np.ndarray,
    masses: np.ndarray,
    bonds: BondStiffness,
    wall_kn: float = 0.0,
    wall_kt: float = 0.0,
) -> float:
    """rad/s: the highest natural frequency of the linearised bonded assembly (Lanczos), with one wall
    contact on every particle added by Weyl's inequality; never above ``frequency_bound``."""
    from scipy.sparse.linalg import LinearOperator, eigsh  # noqa: PLC0415  (scipy, only for the eigen rule)

    lam = 0.0
    if len(bonds.pairs):
        c = bond_modes_operator(positions, radii, masses, bonds)
        ct = c.T.tocsr()
        op = LinearOperator((c.shape[1], c.shape[1]), matvec=lambda v: ct @ (c @ v), dtype=float)
        start = np.random.default_rng(0).standard_normal(c.shape[1])  # a fixed start: the same step every time
        lam = float(eigsh(op, k=1, which="LA", tol=1e-8, v0=start, return_eigenvectors=False)[0])
    omega = math.sqrt(max(lam, 0.0) + _wall_terms(radii, masses, wall_kn, wall_kt))
    return min(omega, frequency_bound(radii, masses, bonds, wall_kn, wall_kt))


def verlet_limit(omega_max: float, damping_ratio: float = 0.0) -> float:
    """s: the largest stable central-difference step for frequency ``omega_max`` (rad/s) and viscous
    damping ratio ``damping_ratio``."""
    if omega_max <= 0.0:
        return math.inf
    z = damping_ratio
    return 2.0 * (math.sqrt(1.0 + z * z) - z) / omega_max


def stability_timestep(
    radii: np.ndarray,
    masses: np.ndarray,
    bonds: BondStiffness,
    damping_ratio: float,
    wall_kn: float = 0.0,
    wall_kt: float = 0.0,
) -> float:
    """s: the guaranteed-stable step of the linearised assembly (before any safety fraction)."""
    return verlet_limit(frequency_bound(radii, masses, bonds, wall_kn, wall_kt), damping_ratio)


def eigen_timestep(
    positions: np.ndarray,
    radii: np.ndarray,
    masses: np.ndarray,
    bonds: BondStiffness,
    damping_ratio: float,
    wall_kn: float = 0.0,
    wall_kt: float = 0.0,
) -> float:
    """s: the stable step for the exact highest frequency of the linearised assembly (before any safety fraction)."""
    return verlet_limit(highest_frequency(positions, radii, masses, bonds, wall_kn, wall_kt), damping_ratio)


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
