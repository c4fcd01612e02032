"""What a valid case may still get wrong as a concrete test: warned before a run, never refused.

- the specimen's smallest dimension against the largest aggregate (EN 12390-1 asks for at least 3.5 times
  the nominal upper aggregate size);
- sieve bins that hold nothing or have no width (the curve's step lands on d_min);
- the loading's inertial number I = strain rate x d50 x sqrt(rho / fc), the ratio of the time a grain takes
  to rearrange under the stress fc to the loading's time scale; granular flows are quasi-static below about
  1e-3 (GDR MiDi, Eur. Phys. J. E 14, 2004, 341-365), far above it inertia carries part of the load.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # annotations only
    from cdem.generator.case import Case

EN_12390_RATIO = 3.5  # smallest specimen dimension / largest aggregate, at least
INERTIAL_LIMIT = 1e-3  # inertial number above which loading is no longer quasi-static


def concrete_warnings(case: "Case") -> list[str]:
    """Every warning of this module for a concrete case (none for a steel bar)."""
    if not case.has_concrete:
        return []
    return specimen_size_warnings(case) + sieve_bin_warnings(case) + inertial_warnings(case)


def specimen_size_warnings(case: "Case") -> list[str]:
    s, largest = case.specimen, case.grading.sieve_sizes[-1]
    sides = {k: v for k, v in (("diameter", s.diameter), ("width", s.width), ("height", s.height)) if v is not None}
    key, side = min(sides.items(), key=lambda kv: kv[1])
    if side >= EN_12390_RATIO * largest:
        return []
    return [f"specimen.{key}: {side * 1e3:.4g} mm is {side / largest:.2g} x the largest aggregate "
            f"(grading.sieve_sizes[-1] = {largest * 1e3:.4g} mm); EN 12390-1 asks for at least {EN_12390_RATIO:g} x, "
            f"below it a few grains carry the section and the strength scatters widely"]


def sieve_bin_warnings(case: "Case") -> list[str]:
    g = case.grading
    out = []
    lo, p_lo = g.d_min, 0.0
    for i, (size, p) in enumerate(zip(g.sieve_sizes, g.passing)):
        share = p - p_lo
        if share <= 0.0:
            out.append(f"grading.passing[{i}]: the bin {lo * 1e3:.4g}-{size * 1e3:.4g} mm holds nothing (passing stays at "
                       f"{p:g}); it is left out")
        elif size <= lo:
            out.append(f"grading.passing[{i}]: the bin {lo * 1e3:.4g}-{size * 1e3:.4g} mm has no width (d_min equals "
                       f"sieve_sizes[0]): its {share:.1%} of the volume are particles of exactly {size * 1e3:.4g} mm; "
                       f"lower grading.d_min to spread them")
        lo, p_lo = size, p
    return out


def inertial_number(case: "Case") -> float:
    """The loading's inertial number (see the module docstring), from the boundary's speed over half the
    specimen's loaded length (height, or a bar's length) and the median sieve size."""
    s, g = case.specimen, case.grading
    length = s.height if s.height is not None else s.length
    strain_rate = case.loading.velocity / (0.5 * length)
    d50 = _median_size(g.sieve_sizes, g.passing, g.d_min)
    return strain_rate * d50 * math.sqrt(case.material.density / case.material.compressive_strength)


def inertial_warnings(case: "Case") -> list[str]:
    inertial = inertial_number(case)
    if inertial <= INERTIAL_LIMIT:
        return []
    key = f"loading.{case.loading.velocity_key or 'platen_velocity'}"
    return [f"{key}: {case.loading.velocity:g} m/s gives an inertial number of {inertial:.2g} (strain rate x d50 x "
            f"sqrt(density / fc)), above the quasi-static limit of about {INERTIAL_LIMIT:g}: inertia will carry part "
            f"of the load and raise the peak; lower the speed"]


def _median_size(sizes: list[float], passing: list[float], d_min: float) -> float:
    """m: the size at which half the volume passes (linear between sieves)."""
    return float(_interp(0.5, [0.0, *passing], [d_min, *sizes]))


def _interp(x: float, xs: list[float], ys: list[float]) -> float:
    for (x0, y0), (x1, y1) in zip(zip(xs, ys), zip(xs[1:], ys[1:])):
        if x0 <= x <= x1 and x1 > x0:
            return y0 + (x - x0) / (x1 - x0) * (y1 - y0)
    return ys[-1]
