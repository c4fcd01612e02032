"""Micro parameters of contacts and bonds per radius class, and the stable time step.

Radius classes ("types") are log-spaced between the smallest and largest radius; each class is
represented by the mean radius of its members. Stiffness follows PFC's deformability form
(kn = E* A / L with A = pi rmin^2, L = Ra + Rb) and the parallel-bond geometry
(R_b = lambda min(Ra, Rb), A = pi R_b^2, I = pi R_b^4 / 4, J = pi R_b^4 / 2). SI units.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class RadiusClasses:
    edges: np.ndarray  # m, n+1 edges
    representative: np.ndarray  # m, mean radius per class

    @property
    def n(self) -> int:
        return len(self.representative)

    def classify(self, radii: np.ndarray) -> np.ndarray:
        """1-based type of each radius."""
        t = np.searchsorted(self.edges[1:-1], radii, side="right") + 1
        return t.astype(int)


def radius_classes(radii: np.ndarray, n_types: int) -> RadiusClasses:
    lo, hi = float(radii.min()), float(radii.max())
    if hi / lo < 1.0 + 1e-9 or n_types == 1:
        return RadiusClasses(np.array([lo, hi]), np.array([radii.mean()]))
    edges = np.geomspace(lo, hi * (1 + 1e-12), n_types + 1)
    t = np.searchsorted(edges[1:-1], radii, side="right")
    rep = np.array(
        [radii[t == k].mean() if np.any(t == k) else math.sqrt(edges[k] * edges[k + 1]) for k in range(n_types)]
    )
    return RadiusClasses(edges, rep)


def type_pairs(n: int) -> list[tuple[int, int]]:
    """Unordered 1-based type pairs (i <= j), in bond-type order."""
    return [(i, j) for i in range(1, n + 1) for j in range(i, n + 1)]


def bond_type_of(ti: np.ndarray, tj: np.ndarray, n: int) -> np.ndarray:
    """1-based bond type for each pair of 1-based atom types (order-independent)."""
    a = np.minimum(ti, tj)
    b = np.maximum(ti, tj)
    # index of (a, b) in type_pairs order
    return ((a - 1) * n - (a - 1) * (a - 2) // 2 + (b - a) + 1).astype(int)


@dataclass(frozen=True)
class TypeMap:
    """Atom types: concrete radius classes 1..n_concrete, then one steel type per steel radius.

    Bond types, in this order: concrete pairs (``type_pairs``), steel-concrete (each concrete class with
    each steel type), steel-steel (steel type pairs). A case without steel keeps the concrete numbering.
    """

    n_concrete: int
    steel_radii: tuple[float, ...] = ()

    @property
    def n_types(self) -> int:
        return self.n_concrete + len(self.steel_radii)

    def steel_types(self, radii: np.ndarray) -> np.ndarray:
        """1-based atom type of each steel sphere radius."""
        ref = np.array(self.steel_radii)
        return (self.n_concrete + 1 + np.argmin(np.abs(radii[:, None] - ref[None, :]), axis=1)).astype(int)

    def bond_kinds(self, bearing: bool = False) -> list[tuple[str, int, int]]:
        """(kind, type a, type b) of each bond type; kind is 'concrete', 'interface' or 'steel'.

        With ``bearing`` the loading stage appends one 'bearing' type per concrete pair (unbreakable
        concrete bonds under the rollers): concrete bond type k becomes ``bearing_type(k)`` there.
        """
        nc, ns = self.n_concrete, len(self.steel_radii)
        out = [("concrete", i, j) for i, j in type_pairs(nc)]
        out += [("interface", c, nc + s) for c in range(1, nc + 1) for s in range(1, ns + 1)]
        out += [("steel", nc + i, nc + j) for i, j in type_pairs(ns)]
        if bearing:
            out += [("bearing", i, j) for i, j in type_pairs(nc)]
        return out

    def bearing_type(self, bond_type: np.ndarray) -> np.ndarray:
        """Bearing bond type (1-based) of concrete bond types (1-based)."""
        return np.asarray(bond_type) + len(self.bond_kinds())

    def bond_type_of(self, ti: np.ndarray, tj: np.ndarray) -> np.ndarray:
        """1-based bond type of each pair of 1-based atom types (order-independent)."""
        table = np.zeros((self.n_types + 1, self.n_types + 1), dtype=int)
        for k, (_, a, b) in enumerate(self.bond_kinds(), start=1):
            table[a, b] = table[b, a] = k
        return table[ti, tj]


def sphere_mass(r: float, density: float) -> float:
    return 4.0 / 3.0 * math.pi * r**3 * density


@dataclass(frozen=True)
class ContactCoeffs:
    """pair granular hooke: kn (N/m), eta (1/s, mass_velocity damping), kt (N/m), friction."""

    kn: float
    eta: float
    kt: float
    friction: float


def contact_coeffs(
    ra: float,
    rb: float,
    modulus: float,
    ratio: float,
    friction: float,
    damping_ratio: float,
    density: float,
    density_b: float | None = None,
) -> ContactCoeffs:
    kn = modulus * math.pi * min(ra, rb) ** 2 / (ra + rb)
    ma, mb = sphere_mass(ra, density), sphere_mass(rb, density if density_b is None else density_b)
    m_eff = ma * mb / (ma + mb)
    eta = 2.0 * damping_ratio * math.sqrt(kn / m_eff)  # F = eta m_eff v  ->  2 beta sqrt(m k)
    return ContactCoeffs(kn, eta, kn / ratio, friction)


def wall_coeffs(
    r: float, modulus: float, ratio: float, friction: float, damping_ratio: float, density: float
) -> ContactCoeffs:
    """Ball-wall contact: kn = E* pi r^2 / r (the wall counts as an infinitely large ball, L = r)."""
    kn = modulus * math.pi * r
    m = sphere_mass(r, density)
    eta = 2.0 * damping_ratio * math.sqrt(kn / m)
    return ContactCoeffs(kn, eta, kn / ratio, friction)


@dataclass(frozen=True)
class BondCoeffs:
    """bpm/rotational with normalize yes: kr, ks in N (divided by r0 by the engine)."""

    radius: float  # m, bond radius
    kr: float  # N (x strain)
    ks: float  # N (x shear strain)
    kt: float  # N m / rad, twisting
    kb: float  # N m / rad, bending
    fcr: float  # N, tensile force limit
    fcs: float  # N, shear force limit
    tct: float  # N m, twisting torque limit
    tcb: float  # N m, bending torque limit
    gn: float  # N s/m
    gs: float  # N s/m (0: no shear dashpot)

    def args(self) -> list[float]:
        """bond_coeff arguments in the engine's actual order (kr ks kt kb fcr fcs tct tcb gn gs gr gt)."""
        return [self.kr, self.ks, self.kt, self.kb, self.fcr, self.fcs, self.tct, self.tcb, self.gn, self.gs, 0.0, 0.0]


def bond_coeffs(
    ra: float,
    rb: float,
    modulus: float,
    ratio: float,
    multiplier: float,
    tensile: float,
    cohesion: float,
    damping_ratio: float,
    density: float,
    density_b: float | None = None,
) -> BondCoeffs:
    rbond = multiplier * min(ra, rb)
    area = math.pi * rbond**2
    inertia = math.pi * rbond**4 / 4.0
    polar = math.pi * rbond**4 / 2.0
    length = ra + rb
    kn_force = modulus * area / length  # N/m
    ma, mb = sphere_mass(ra, density), sphere_mass(rb, density if density_b is None else density_b)
    m_eff = ma * mb / (ma + mb)
    return BondCoeffs(
        radius=rbond,
        kr=modulus * area,
        ks=modulus * area / ratio,
        kt=modulus / ratio * polar / length,
        kb=modulus * inertia / length,
        fcr=tensile * area,
        fcs=cohesion * area,
        tct=cohesion * polar / rbond,
        tcb=tensile * inertia / rbond,
        gn=2.0 * damping_ratio * math.sqrt(m_eff * kn_force),
        # no shear dashpot, as PFC's default (dp_sratio 0; the thesis sets the normal ratio only). The
        # engine applies the shear force at the bond midpoint: on a small particle bonded to a large one
        # a shear dashpot acts through a lever of half the bond length and made the explicit step
        # unstable (measured: 1.15 mm spheres bonded to 11 mm ones broke their bonds within 50 steps).
        gs=0.0,
    )


# bond state values the toolkit's bond style keeps per bond (BondCdem::NHIST in cdem/plugin/bond_cdem.h)
CDEM_BOND_STATE_SIZE = 15
CDEM_MODEL_CODES = {"parallel_bond": 1, "hentz": 2, "steel": 3, "cohesive": 4}
# the cohesive bond's softening laws (BondCdem::Law) and k of their critical opening w_c = k G_b / sigma_t
CDEM_LAW_CODES = {None: 0, "linear": 1, "bilinear": 2, "exponential": 3}
SOFTENING_K = {"linear": 2.0, "bilinear": 5.0, "exponential": math.log(100.0) / 0.99}


@dataclass(frozen=True)
class CdemBondCoeffs:
    """The toolkit's bond style ``cdem`` (one bond type): material constants; the geometry (R, A, I,
    J, L) comes from each bond's own two radii in the engine."""

    # "parallel_bond" | "hentz" | "cohesive" | "steel" (tensile: yield stress, cohesion: shear yield, softening:
    # fracture strain)
    model: str
    modulus: float  # Pa, E_b
    ratio: float  # kn/ks
    multiplier: float  # lambda
    tensile: float  # Pa, sigma_t (Hentz: T)
    cohesion: float  # Pa
    friction_angle: float  # degrees
    moment_factor: float  # beta (parallel bond)
    damping_ratio: float  # normal dashpot, fraction of critical
    softening: float  # Hentz's softening factor; the cohesive bond's fracture energy G_b (J/m^2)
    scatter: float = 0.0  # coefficient of variation of each bond's strengths
    seed: int = 0  # of the strength draw
    law: str | None = None  # the cohesive bond's softening law

    def args(self) -> list[float]:
        """bond_coeff arguments: model E krat lambda sigma_t c phi beta zeta softening cv seed law."""
        return [
            CDEM_MODEL_CODES[self.model],
            self.modulus,
            self.ratio,
            self.multiplier,
            self.tensile,
            self.cohesion,
            self.friction_angle,
            self.moment_factor,
            self.damping_ratio,
            self.softening,
            self.scatter,
            self.seed,
            CDEM_LAW_CODES[self.law],
        ]


_M64 = (1 << 64) - 1


def _mix64(z: np.ndarray) -> np.ndarray:
    """splitmix64 on uint64 arrays (wrapping arithmetic), as the bond style computes it."""
    with np.errstate(over="ignore"):
        z = z + np.uint64(0x9E3779B97F4A7C15)
        z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
        z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
        return z ^ (z >> np.uint64(31))


def bond_strength_factors(pairs: np.ndarray, cv: float, seed: int) -> np.ndarray:
    """The factor on both strengths of each bond (atom ids, lower first) that bond style cdem draws for
    ``bonds.strength_scatter`` = cv: 1 + cv z, z standard normal (Box-Muller on a hash of the two ids and
    the seed), truncated below at 0.1."""
    pairs = np.asarray(pairs, dtype=np.uint64)
    if cv <= 0.0:
        return np.ones(len(pairs))
    with np.errstate(over="ignore"):
        salt = np.uint64(seed) * np.uint64(0x632BE59BD9B4E019)
        h1 = _mix64(_mix64(pairs[:, 0]) ^ _mix64(pairs[:, 1] + salt))
    h2 = _mix64(h1)
    u1 = ((h1 >> np.uint64(11)).astype(np.float64) + 0.5) / 9007199254740992.0
    u2 = (h2 >> np.uint64(11)).astype(np.float64) / 9007199254740992.0
    z = np.sqrt(-2.0 * np.log(u1)) * np.cos(2.0 * np.pi * u2)
    return np.maximum(0.1, 1.0 + cv * z)


def cdem_bond_stiffness(
    ra: np.ndarray, rb: np.ndarray, c: CdemBondCoeffs, rest_length: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per bond: normal kn (N/m), shear ks (N/m) and bending kb (N m/rad) stiffness, as the engine
    builds them: kn = E A / L, ks = kn / krat, kb = E I / L (PFC's parallel-bond stiffness), with
    L = Ra + Rb, or for steel the bond's ``rest_length`` (m, the centre distance at bonding)."""
    rbond = c.multiplier * np.minimum(ra, rb)
    length = rest_length if c.model == "steel" else ra + rb
    if length is None:
        raise ValueError("steel bonds' stiffness needs their rest length")
    kn = c.modulus * np.pi * rbond**2 / length
    kb = c.modulus * np.pi * rbond**4 / 4.0 / length
    return kn, kn / c.ratio, (kb if c.model != "hentz" else np.zeros_like(kb))


@dataclass(frozen=True)
class SteelBondCoeffs:
    """bpm/spring/plastic with normalize yes: F = k (r - r_eq) / r0; plastic beyond strain eps_p, breaks at eps_c."""

    radius: float  # m, cross-section radius of the member (the smaller sphere)
    k: float  # N (x strain): E A
    eps_c: float  # fracture strain
    gamma: float  # N s/m, axial dashpot
    eps_p: float  # yield strain

    def args(self) -> list[float]:
        """bond_coeff arguments: k ecrit gamma eplastic."""
        return [self.k, self.eps_c, self.gamma, self.eps_p]


def steel_bond_coeffs(
    ra: float,
    rb: float,
    pitch: float,
    modulus: float,
    yield_strength: float,
    fracture_strain: float,
    damping_ratio: float,
    mass_a: float,
    mass_b: float,
) -> SteelBondCoeffs:
    """A member of radius min(ra, rb) between centres ``pitch`` apart: E A per unit strain, yield at fy / E."""
    r = min(ra, rb)
    k = modulus * math.pi * r**2
    m_eff = mass_a * mass_b / (mass_a + mass_b)
    return SteelBondCoeffs(
        radius=r,
        k=k,
        eps_c=fracture_strain,
        gamma=2.0 * damping_ratio * math.sqrt(m_eff * k / pitch),
        eps_p=yield_strength / modulus,
    )
