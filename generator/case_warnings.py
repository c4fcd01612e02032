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

from cdem.generator.case_geometry import specimen_volume
from cdem.generator.grading import particle_counts, size_bins
from cdem.generator.units import SI_NOTE, slip_warning

if TYPE_CHECKING:  # annotations only
    from cdem.generator.case import Case

EN_12390_RATIO = 3.5  # smallest specimen dimension / largest aggregate, at least
INERTIAL_LIMIT = 1e-3  # inertial number above which loading is no longer quasi-static


def concrete_warnings(case: Case) -> list[str]:
    """Every warning of this module for a concrete case (none for a steel bar)."""
    if not case.has_concrete:
        return []
    return (
        specimen_size_warnings(case)
        + sieve_bin_warnings(case)
        + inertial_warnings(case)
        + unit_warnings(case)
        + bond_strength_warnings(case)
    )


def largest_packed_size(case: Case) -> float:
    """m: the upper edge of the coarsest sieve bin that gets at least one particle in this specimen (eq. 3.1
    rounds a bin of a small share in a small specimen to none: the thesis grading's 20-28 mm bin holds 0.9 %)."""
    g = case.grading
    bins = size_bins(g.sieve_sizes, g.passing, g.d_min)
    counts = particle_counts(bins, specimen_volume(case) * (1.0 - g.porosity))
    filled = [b.d_hi for b, n in zip(bins, counts) if n > 0]
    return max(filled) if filled else g.sieve_sizes[-1]


def specimen_size_warnings(case: Case) -> list[str]:
    s, largest = case.specimen, largest_packed_size(case)
    sides = {k: v for k, v in (("diameter", s.diameter), ("width", s.width), ("height", s.height)) if v is not None}
    key, side = min(sides.items(), key=lambda kv: kv[1])
    if side >= EN_12390_RATIO * largest:
        return []
    return [
        f"specimen.{key}: {side * 1e3:.4g} mm is {side / largest:.2g} x the largest particle this specimen packs "
        f"({largest * 1e3:.4g} mm, the coarsest sieve bin that holds one); EN 12390-1 asks for at least "
        f"{EN_12390_RATIO:g} x the largest aggregate, below it a few grains carry the section and the strength "
        f"scatters widely"
    ]


def sieve_bin_warnings(case: Case) -> list[str]:
    g = case.grading
    out = []
    lo, p_lo = g.d_min, 0.0
    for i, (size, p) in enumerate(zip(g.sieve_sizes, g.passing)):
        share = p - p_lo
        if share <= 0.0:
            out.append(
                f"grading.passing[{i}]: the bin {lo * 1e3:.4g}-{size * 1e3:.4g} mm holds nothing (passing stays at "
                f"{p:g}); it is left out"
            )
        elif size <= lo and not g.point_bin:
            out.append(
                f"grading.passing[{i}]: the bin {lo * 1e3:.4g}-{size * 1e3:.4g} mm has no width (d_min equals "
                f"sieve_sizes[0]): its {share:.1%} of the volume are particles of exactly {size * 1e3:.4g} mm; "
                f"lower grading.d_min to spread them, or set grading.point_bin = true where this is meant"
            )
        lo, p_lo = size, p
    return out


def unit_warnings(case: Case) -> list[str]:
    """A stress or modulus below 1 kPa anywhere in the case: a value in MPa written as Pa (units.slip_warning)."""
    out = []
    for section, values in case.model_dump().items():
        if not isinstance(values, dict):
            continue
        for key, value in values.items():
            found = slip_warning(f"{section}.{key}", value) if isinstance(value, (int, float)) else None
            if found:
                out.append(found)
    return out


BOND_RATIO = (0.01, 100.0)  # a bond strength or modulus outside this multiple of the material's is warned about
UNBREAKABLE_PA = 1e10  # Pa: a bond strength above it breaks in no concrete (10 GPa)


def bond_strength_warnings(case: Case) -> list[str]:
    """A bond strength or modulus far from the material target it is fitted to (a unit slip, or a
    calibration that drove it off), and a bond strength so high that its failure mode never happens."""
    b, m = case.bonds, case.material
    out = []
    for key, target in (
        ("tensile_strength", "tensile_strength"),
        ("cohesion", "cohesion"),
        ("young_modulus", "young_modulus"),
    ):
        value, aim = getattr(b, key), getattr(m, target)
        if not (value and aim):
            continue
        ratio = value / aim
        if key != "young_modulus" and value > UNBREAKABLE_PA:
            mode = "tension" if key == "tensile_strength" else "shear"
            out.append(
                f"bonds.{key} = {value:.3g} Pa ({ratio:.3g} x material.{target}): no bond can fail in {mode}, "
                f"so that failure mode is switched off; lower it (or say so) if a {mode} failure is wanted"
            )
        elif not BOND_RATIO[0] <= ratio <= BOND_RATIO[1]:
            out.append(
                f"bonds.{key} = {value:.3g} Pa is {ratio:.3g} x material.{target} = {aim:.3g} Pa: far from the "
                f"target it is fitted to; {SI_NOTE}"
            )
    return out


GRADING_ERROR = 0.05  # largest difference of the packed curve from the sieve curve (passing fraction)
POROSITY_OFF = 0.05  # packed porosity against its target
UNDER_COORDINATED = 0.10  # share of particles with fewer than min_contacts bonded partners


def specimen_warnings(report: dict) -> list[str]:
    """What a packed specimen's report (specimen.json) says against it: a grading, a porosity or a
    coordination the specimen did not reach."""
    out = []
    err = report.get("grading_max_error")
    if isinstance(err, (int, float)) and err > GRADING_ERROR:
        out.append(
            f"the packed grading departs from the sieve curve by up to {err:.1%} of passing (more than "
            f"{GRADING_ERROR:.0%}): too few particles in the coarse bins for this specimen size"
        )
    por, target = report.get("porosity"), report.get("porosity_target")
    if isinstance(por, (int, float)) and isinstance(target, (int, float)) and abs(por - target) > POROSITY_OFF:
        out.append(
            f"the packed porosity is {por:.3f} against the target {target:g}: the packing could not reach it "
            "(walls, a narrow grading or the locked-in stress limit); stiffness and strength follow the "
            "porosity, so calibrate on this specimen rather than trust the target"
        )
    share, rule = report.get("fraction_under_coordinated"), report.get("min_partners_rule", 4)
    if isinstance(share, (int, float)) and share > UNDER_COORDINATED:
        out.append(
            f"{share:.0%} of the particles have fewer than {rule} bonded partners (more than "
            f"{UNDER_COORDINATED:.0%}): loosely held grains that rattle and break off early"
        )
    return out


def inertial_number(case: Case) -> float:
    """The loading's inertial number (see the module docstring), from the boundary's speed over half the
    specimen's loaded length (height, or a bar's length) and the median sieve size."""
    s, g = case.specimen, case.grading
    length = s.height if s.height is not None else s.length
    strain_rate = case.loading.velocity / (0.5 * length)
    d50 = _median_size(g.sieve_sizes, g.passing, g.d_min)
    return strain_rate * d50 * math.sqrt(case.material.density / case.material.compressive_strength)


def inertial_warnings(case: Case) -> list[str]:
    inertial = inertial_number(case)
    if inertial <= INERTIAL_LIMIT:
        return []
    key = f"loading.{case.loading.velocity_key or 'platen_velocity'}"
    return [
        f"{key}: {case.loading.velocity:g} m/s gives an inertial number of {inertial:.2g} (strain rate x d50 x "
        f"sqrt(density / fc)), above the quasi-static limit of about {INERTIAL_LIMIT:g}: inertia will carry part "
        f"of the load and raise the peak; lower the speed"
    ]


def _median_size(sizes: list[float], passing: list[float], d_min: float) -> float:
    """m: the size at which half the volume passes (linear between sieves)."""
    return float(_interp(0.5, [0.0, *passing], [d_min, *sizes]))


def _interp(x: float, xs: list[float], ys: list[float]) -> float:
    for (x0, y0), (x1, y1) in zip(zip(xs, ys), zip(xs[1:], ys[1:])):
        if x0 <= x <= x1 and x1 > x0:
            return y0 + (x - x0) / (x1 - x0) * (y1 - y0)
    return ys[-1]
