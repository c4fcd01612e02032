"""Geometry of a case's specimen: its volume, a bending case's span and shear span, and the period
of a beam's first bending mode (m, m^3, s)."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # annotations only: the case module imports this one
    from cdem.generator.case import Case


def bending_geometry(case: Case) -> dict[str, float]:
    """Span L (between the supports), shear span a (support to the nearest loading roller), width b and
    depth d of a bending case, all in m."""
    sup = sorted(r.x for r in case.rollers if r.role == "support")
    loads = [r.x for r in case.rollers if r.role == "load"]
    a = min(min(x - sup[0], sup[1] - x) for x in loads)
    return {
        "span_m": sup[1] - sup[0],
        "shear_span_m": a,
        "width_m": case.specimen.width,
        "depth_m": case.specimen.height,
    }


def first_bending_period(case: Case) -> float:
    """s: period of the first bending mode of a bending case's beam, simply supported on its span.

    A Timoshenko beam of the concrete's macro E and nu (``material``) and the packed mass per unit
    length (density x (1 - porosity) x b h; the bars left out): the Euler-Bernoulli bending mode and
    the shear mode, (pi/L)^2 sqrt(E I / rho A) and (pi/L) sqrt(k G / rho) with k = 5/6, are combined
    by Dunkerley's rule, 1/w^2 = 1/w_b^2 + 1/w_s^2. It sets the time scales of the settling hold
    and of the rollers' start (generator.loading)."""
    g = bending_geometry(case)
    m = case.material
    span, h = g["span_m"], g["depth_m"]
    rho = m.density * (1.0 - case.grading.porosity)
    w_bend = (math.pi / span) ** 2 * math.sqrt(m.young_modulus * h**2 / (12.0 * rho))
    shear_modulus = m.young_modulus / (2.0 * (1.0 + m.poisson_ratio))
    w_shear = (math.pi / span) * math.sqrt(5.0 / 6.0 * shear_modulus / rho)
    omega = 1.0 / math.sqrt(1.0 / w_bend**2 + 1.0 / w_shear**2)
    return 2.0 * math.pi / omega


def specimen_volume(case: Case) -> float:
    """m^3 of the specimen's envelope (a bar: its cylinder)."""
    s = case.specimen
    if s.shape == "cylinder":
        return math.pi * (s.diameter / 2.0) ** 2 * s.height
    if s.shape == "prism":
        return s.length * s.width * s.height
    r = case.reinforcement.bars[0].radius
    return math.pi * r**2 * s.length
