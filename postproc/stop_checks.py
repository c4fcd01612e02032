"""Whether a run's end can be trusted: a peak far below what the case's targets lead one to expect (a stop
at a local drop, a specimen too small for its grading, an uncalibrated concrete), and a load that rose again
after it had fallen (a mechanism or a locked contact, or a first drop that was not the failure).

The summary keeps the figures under ``stop_checks``; the report opens with its warnings.
"""

from __future__ import annotations

from typing import Any, Optional

import numpy as np

FAR_BELOW = 0.5  # a peak under this fraction of the expected one is warned about
RISE = 0.10  # a rise after the lowest point since the peak of at least this fraction of the peak counts
DROP = 0.80  # ... once the load had fallen below this fraction of the peak


def stop_checks(
    rows: list[dict],
    key: str,
    expected_peak: Optional[float],
    unit: str = "",
    scale: float = 1.0,
    stop_fraction: Optional[float] = None,
    stop_reason: Optional[str] = None,
) -> dict[str, Any]:
    """The checks of one run's history (``key`` the load column; ``expected_peak`` in its unit, None where
    unknown; ``unit`` and ``scale`` for the warnings' numbers, e.g. "MPa" and 1e6; the case's stop fraction and
    how the run ended, for a residual load the stop fraction lies below)."""
    load = np.array([float(r[key]) for r in rows]) if rows else np.zeros(0)
    out: dict[str, Any] = {
        "peak_fraction_of_expected": None,
        "rose_again": None,
        "residual_fraction_of_peak": None,
        "warnings": [],
    }
    if load.size < 3:
        return out
    ip = int(np.argmax(load))
    peak = float(load[ip])
    if expected_peak and expected_peak > 0:
        frac = peak / expected_peak
        out["peak_fraction_of_expected"] = frac
        if frac < FAR_BELOW:
            out["warnings"].append(
                f"the peak, {peak / scale:.3g} {unit}, is {frac:.0%} of the {expected_peak / scale:.3g} {unit} the "
                "case's "
                "targets lead one to expect: a specimen too small for its grading, an uncalibrated concrete, or a "
                "stop at a local drop (look at the curve, or lower loading.stop_fraction)"
            )
    after = load[ip:]
    if peak > 0 and after.size > 2:
        low = int(np.argmin(after))
        if after[low] < DROP * peak and low < after.size - 1:
            high = low + int(np.argmax(after[low:]))
            rise = float(after[high] - after[low]) / peak
            if rise >= RISE:
                broken = [r.get("broken_bonds") for r in rows]
                new = (
                    None
                    if broken[ip + low] is None or broken[ip + high] is None
                    else int(broken[ip + high]) - int(broken[ip + low])
                )
                out["rose_again"] = {
                    "from_fraction_of_peak": float(after[low]) / peak,
                    "to_fraction_of_peak": float(after[high]) / peak,
                    "from_step": int(rows[ip + low]["step"]),
                    "to_step": int(rows[ip + high]["step"]),
                    "new_broken_bonds": new,
                }
                why = (
                    "with no new broken bond: a mechanism, a locked contact or the steel carrying it, not the concrete"
                    if new == 0
                    else f"with {new} more broken bonds"
                )
                out["warnings"].append(
                    f"after the peak the load fell to {after[low] / peak:.0%} of it and rose again to "
                    f"{after[high] / peak:.0%} (steps {rows[ip + low]['step']:,}-{rows[ip + high]['step']:,}), {why}; "
                    "a stop fraction below the low point could not end this run"
                )
    if (
        peak > 0
        and stop_fraction
        and stop_reason not in (None, "stop_fraction")
        and after.size > 6
        and after.min() < 0.5 * peak
    ):
        tail = after[-max(3, after.size // 3) :]
        residual = float(np.median(tail)) / peak
        out["residual_fraction_of_peak"] = residual
        if residual >= stop_fraction:
            out["warnings"].append(
                f"after the failure the load settled at {residual:.0%} of its peak, above the stop fraction "
                f"{stop_fraction:.0%}, and the run went on to its travel limit: contacts and friction carry that "
                f"residual; a loading.stop_fraction above it ends the run at the failure"
            )
    return out


def curve_warnings(summary: dict) -> list[str]:
    """What the summary's own figures say against the run: a Poisson's ratio outside 0-0.5."""
    nu = summary.get("poisson_ratio")
    if isinstance(nu, (int, float)) and not 0.0 <= nu <= 0.5:
        return [
            f"Poisson's ratio {nu:.3g} lies outside 0-0.5: the lateral strain at mid-height is not resolved on "
            f"this specimen (too few particles across it, or too few rows before the peak), so nu says nothing"
        ]
    return []


def warnings_banner(summary: dict) -> str:
    """The report's opening lines for the stop checks' warnings ("" when there are none)."""
    found = (summary.get("stop_checks") or {}).get("warnings") or []
    if not found:
        return ""
    return "".join(f"> **Check this run:** {w}.\n>\n" for w in found)[:-2] + "\n"
