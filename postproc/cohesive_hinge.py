"""The cohesive (fictitious) crack hinge of Olesen (2001, J. Eng. Mech. 127:272-280) for a beam in three-point
bending: the peak load that a concrete of given E, ft and G_F carries, notched or not, with fib Model Code 2010's
bilinear stress-crack opening law (5.1.5.2). It is the fracture-mechanics reference the beams' peaks are drawn
against at each size, beside the design codes' flexural-strength formulas (which were fitted to such models).

The hinge is a band of width s = h_lig / 2 (h_lig: the depth of the uncut section above the notch) whose
layers act as springs: a layer at height y stretches by u(y) = theta (y - y0) for a hinge rotation theta and a
neutral axis y0. Uncracked layers are linear elastic (compression too: the concrete is far from crushing at the
flexural peak); a layer past ft opens a crack w = u - s sigma / E carrying the law's sigma(w). For each theta
the neutral axis is found from the zero axial force, the moment follows, and the peak of M(theta) is the
section's capacity. SI units throughout; the self-weight is left out.
"""

from __future__ import annotations

import numpy as np

N_LAYERS = 400  # layers across the ligament: the peak moment converges to 0.1 % by 200


def _layer_stress(u: np.ndarray, s: float, modulus: float, ft: float, gf: float) -> np.ndarray:
    """Pa in each layer for its elongation u (m) across a hinge of width s: elastic up to ft, then the bilinear
    law sigma = ft (a - b w) with w = u - s sigma / E, zero past w_c = 5 G_F / ft."""
    w1 = gf / ft
    sigma = modulus * u / s
    cracked = sigma > ft
    uc = u[cracked]
    # sigma = ft (a - b (u - s sigma / E))  ->  sigma = ft (a - b u) / (1 - ft b s / E), per branch; where the
    # branch falls faster than the hinge's elastic unloading (1 - ft b s / E <= 0, a snap-back within the layer)
    # the layer drops to the next branch at once
    branches = []
    for a, b in ((1.0, 0.8 / w1), (0.25, 0.05 / w1)):
        denom = 1.0 - ft * b * s / modulus
        branches.append(np.clip(ft * (a - b * uc) / denom, 0.0, ft) if denom > 0.0 else np.zeros_like(uc))
    first, second = branches
    on_first = uc - s * first / modulus <= w1
    on_second = uc - s * second / modulus <= 5.0 * w1
    sigma[cracked] = np.where(on_first, first, np.where(on_second, second, 0.0))
    return sigma


def _moment(theta: float, ligament: float, width: float, modulus: float, ft: float, gf: float) -> float:
    """N m carried by the hinge at rotation theta (rad over its width); the neutral axis from zero axial force."""
    s = ligament / 2.0
    y = (np.arange(N_LAYERS) + 0.5) / N_LAYERS * ligament  # from the notch tip (tension side) upwards
    dy = ligament / N_LAYERS

    def axial(y0: float) -> tuple[float, np.ndarray]:
        stress = _layer_stress(theta * (y0 - y), s, modulus, ft, gf)
        return float(stress.sum() * dy * width), stress

    lo, hi = 0.0, ligament  # the axial force grows with y0 (more of the section in tension)
    for _ in range(40):  # the axis to 1e-12 of the ligament
        mid = 0.5 * (lo + hi)
        if axial(mid)[0] > 0.0:
            hi = mid
        else:
            lo = mid
    y0 = 0.5 * (lo + hi)
    _, stress = axial(y0)
    return float(-(stress * (y - y0)).sum() * dy * width)


def peak_moment(ligament: float, width: float, modulus: float, ft: float, gf: float) -> float:
    """N m: the largest moment of the hinge over its rotation, for a ligament depth (m) and width (m)."""
    theta_el = ft / modulus  # the bottom fibre at ft with the axis at mid-depth: theta (h/2) / s = ft / E, s = h/2
    thetas = theta_el * np.geomspace(0.5, 400.0, 100)
    moments = np.array([_moment(t, ligament, width, modulus, ft, gf) for t in thetas])
    i = int(np.argmax(moments))
    lo, hi = thetas[max(i - 1, 0)], thetas[min(i + 1, len(thetas) - 1)]
    fine = np.linspace(lo, hi, 31)
    return max(_moment(t, ligament, width, modulus, ft, gf) for t in fine)


def three_point_peak_load(
    depth: float, width: float, span: float, notch_depth: float, modulus: float, ft: float, gf: float
) -> float:
    """N: the peak load of a beam in three-point bending (M = P S / 4 at mid-span), notched to ``notch_depth``
    (0 for none)."""
    if not 0.0 <= notch_depth < depth:
        raise ValueError(f"notch depth {notch_depth} m must lie in [0, depth {depth} m)")
    return 4.0 * peak_moment(depth - notch_depth, width, modulus, ft, gf) / span


def flexural_ratio(depth: float, modulus: float, ft: float, gf: float) -> float:
    """fct,fl / ft of an unnotched beam of this depth: MOR = 6 M / (b h^2) over ft (the width cancels)."""
    return 6.0 * peak_moment(depth, 1.0, modulus, ft, gf) / depth**2 / ft
