"""Sieve curve -> size bins -> sampled radii, and the achieved grading of a set of radii.

One bin per sieve interval: bin 0 spans [d_min, s_0] with fraction p_0 (everything finer than the
first sieve is represented at the smallest sizes), bin i spans [s_{i-1}, s_i] with fraction
p_i - p_{i-1}. Radii are uniform in [d_lo/2, d_hi/2]. Diameters in m.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class SizeBin:
    d_lo: float  # m
    d_hi: float  # m
    fraction: float  # of the solid volume

    @property
    def mean_cubed_radius(self) -> float:
        """<R^3> of a radius uniform in [d_lo/2, d_hi/2] (m^3)."""
        a, b = self.d_lo / 2.0, self.d_hi / 2.0
        if b - a < 1e-15:
            return a**3
        return (b**4 - a**4) / (4.0 * (b - a))


def size_bins(sieve_sizes: list[float], passing: list[float], d_min: float) -> list[SizeBin]:
    bins = []
    lo, p_lo = d_min, 0.0
    for size, p in zip(sieve_sizes, passing):
        frac = p - p_lo
        if frac > 0.0:
            bins.append(SizeBin(lo, size, frac))
        lo, p_lo = size, p
    return bins


def particle_counts(bins: list[SizeBin], solid_volume: float) -> list[int]:
    """Eq. 3.1 per bin: N_i = 3 V_i / (4 pi <R^3>_i), V_i the bin's share of the solid volume."""
    return [max(0, int(round(3.0 * b.fraction * solid_volume / (4.0 * np.pi * b.mean_cubed_radius)))) for b in bins]


def sample_radii(bins: list[SizeBin], solid_volume: float, rng: np.random.Generator) -> np.ndarray:
    """Radii (m) whose volume per bin matches the sieve curve; stratified so small counts stay faithful."""
    out = []
    for b, n in zip(bins, particle_counts(bins, solid_volume)):
        if n == 0:
            continue
        u = (np.arange(n) + rng.random(n)) / n  # stratified uniform in [0, 1)
        rng.shuffle(u)
        out.append(b.d_lo / 2.0 + u * (b.d_hi - b.d_lo) / 2.0)
    return np.concatenate(out) if out else np.empty(0)


def passing_fractions(radii: np.ndarray, sieve_sizes: list[float]) -> np.ndarray:
    """Volume fraction of particles whose diameter is <= each sieve size."""
    vol = radii**3
    total = vol.sum()
    d = 2.0 * radii
    return np.array([vol[d <= s * (1 + 1e-12)].sum() / total for s in sieve_sizes])


def grading_error(radii: np.ndarray, sieve_sizes: list[float], passing: list[float]) -> float:
    """Largest absolute deviation between achieved and target passing fraction."""
    return float(np.max(np.abs(passing_fractions(radii, sieve_sizes) - np.asarray(passing))))
