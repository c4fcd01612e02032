"""What ``cdem calibrate`` writes: the calibrated case (a ``meta.base`` file over the original) and
the record's report, calibration.md."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import tomli_w

from cdem.generator.case_validation import set_dotted


def micro_parameters(data: dict[str, Any]) -> dict[str, Any]:
    """The fitted micro parameters of a case's data, by dotted key (None: the case leaves it to its default)."""
    b, c = data["bonds"], data.get("contacts", {})
    return {
        "bonds.model": b.get("model", "bpm"),
        "bonds.young_modulus": b.get("young_modulus"),
        "bonds.stiffness_ratio": b.get("stiffness_ratio"),
        "bonds.tensile_strength": b["tensile_strength"],
        "bonds.cohesion": b["cohesion"],
        "bonds.fracture_energy": b.get("fracture_energy"),
        "contacts.young_modulus": c.get("young_modulus"),
        "contacts.stiffness_ratio": c.get("stiffness_ratio"),
    }


def calibrated_case(
    case_file: str,
    case_path: Path,
    record_path: Path,
    fitted: dict,
    fixed: dict,
    name: str,
    targets: dict,
    result: dict,
) -> str:
    """The calibrated case as a ``meta.base`` file over the original: only the fitted (and fixed) keys,
    and ``meta.calibration`` naming the record."""
    rel = os.path.relpath(Path(case_file).resolve(), case_path.resolve().parent)
    rec = os.path.relpath(record_path.resolve(), case_path.resolve().parent)
    over: dict[str, Any] = {
        "meta": {
            "base": rel,
            "name": case_path.stem,
            "calibration": rec,
            "description": f"{fitted['meta'].get('description', name)}, calibrated by cdem calibrate",
        }
    }
    for k in fixed:
        set_dotted(over, k, fixed[k])
    for dotted, v in micro_parameters(fitted).items():
        if dotted != "bonds.model" and v is not None:
            set_dotted(over, dotted, v)
    ach = ", ".join(
        f"{k} {result['measured'][k]:.4g} ({result['relative_errors'][k]:+.1%})" for k in result["relative_errors"]
    )
    head = (
        f"# {case_file} with micro parameters fitted by `cdem calibrate` to "
        + ", ".join(f"{k} = {v:g}" for k, v in targets.items())
        + f".\n# Achieved on the calibration cylinder: {ach}.\n"
    )
    return head + tomli_w.dumps(over)


def calibration_report(rec: dict) -> str:
    """calibration.md: targets, each iteration's parameters and responses, final errors."""
    t = rec["targets"]
    lines = [
        f"# Calibration of {rec['case']}",
        "",
        f"Method: {rec['method']}; tolerance {rec['tolerance']:.0%}; "
        f"{'converged' if rec['converged'] else 'NOT converged'} (best iteration {rec['best_iteration']}).",
        f"Calibration cylinder: {rec['rve']['diameter_m'] * 1e3:.0f} x {rec['rve']['height_m'] * 1e3:.0f} mm, "
        f"tests {', '.join(rec['rve']['tests'])}; wall time {rec['wall_time_s'] / 60:.1f} min.",
        f"Calibrated case: `{rec['calibrated_case']}`. Command: `{rec.get('command', '')}`.",
        "Every virtual test run: `sweep.csv` / `sweep.md` in this folder.",
        "",
        "| iteration | E_b GPa | kn/ks | c MPa | sigma_t MPa | G_b J/m^2 | E GPa | nu | fc MPa | ft MPa | fc/ft | "
        "G_F N/m "
        "| max error |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for it in rec["iterations"]:
        p, m = it["params"], it["measured"]

        def g(key, scale=1.0, fmt=".3g", m=m):
            return format(m[key] / scale, fmt) if key in m else ""

        gb = format(p["fracture_energy"], ".3g") if "fracture_energy" in p else ""
        lines.append(
            f"| {it['iteration']} | {p['modulus'] / 1e9:.3g} | {p['stiffness_ratio']:.3g} | "
            f"{p['cohesion'] / 1e6:.3g} | "
            f"{p['tensile_strength'] / 1e6:.3g} | {gb} | {g('E', 1e9)} | {g('nu')} | {g('fc', 1e6)} | {g('ft', 1e6)} | "
            f"{g('fc_over_ft')} | {g('GF')} | {_pct(it['max_abs_error'])} |"
        )
    weights = rec.get("weights", {})  # records before the shape targets weighed every target 1
    lines += ["", "| target | weight | wanted | achieved | error |", "|---|---|---|---|---|"]
    for k, v in t.items():
        lines.append(
            f"| {k} | {weights.get(k, 1.0):g} | {v:.4g} | {rec['achieved'][k]:.4g} | {rec['relative_errors'][k]:+.1%} |"
        )
    lines += ["", "Fitted micro parameters:", ""] + [f"- `{k}` = {v}" for k, v in rec["parameters"].items()]
    tests = rec.get("virtual_tests", {})
    if tests:
        lines += [
            "",
            f"The final virtual tests (iteration {rec['best_iteration']}), at their peak:",
            "",
            "| test | particles | bonds | strain at peak (platen) | gauge strain at peak | secant at peak / initial "
            "secant "
            "| bonds broken at peak | specimen hash | specimen fingerprint | cdem |",
            "|---|---|---|---|---|---|---|---|---|---|",
        ]
        for test, t in tests.items():

            def f(key, fmt, t=t):
                return "" if t.get(key) is None else format(t[key], fmt)

            lines.append(
                f"| {test} | {t.get('n_particles')} | {t.get('n_bonds')} | {f('strain_at_peak', '.3e')} | "
                f"{f('gauge_strain_at_peak', '.3e')} | {f('peak_to_initial_secant_ratio', '.3f')} | "
                f"{f('broken_fraction_at_peak', '.1%')} | `{t.get('specimen_hash')}` | "
                f"`{t.get('specimen_fingerprint')}` "
                f"| {t.get('toolkit_version')} |"
            )
        lines += [
            "",
            "The initial secant is at 40 % of the peak (the E above); for C30/37 concrete EN 1992-1-1 Table 3.1 "
            "gives a secant at the peak of about 0.52 of it (fcm 38 MPa / strain 2.2e-3 / Ecm 33 GPa) and a strain "
            "at the peak of 2.2e-3.",
        ]
    lines += scatter_lines(rec.get("scatter", {}), rec["rve"])
    return "\n".join(lines) + "\n"


def _pct(value: float | None) -> str:
    return "" if value is None else f"{value:.1%}"


# the headline figures of a virtual test in the record's scatter table: (summary key, name, factor, unit)
SCATTER_FIGURES = (
    ("peak_stress_Pa", "strength", 1e-6, "MPa"),
    ("splitting_strength_Pa", "splitting ft", 1e-6, "MPa"),
    ("secant_modulus_Pa", "E", 1e-9, "GPa"),
    ("poisson_ratio", "nu", 1.0, ""),
    ("strain_at_peak", "strain at peak", 1e3, "per mille"),
    ("n_broken_end", "broken bonds at the end", 1.0, ""),
)


def scatter_lines(scatter: dict, rve: dict) -> list[str]:
    """The record's scatter between specimens (seed studies of its virtual tests), as markdown lines."""
    if not scatter:
        return []
    lines = [
        "",
        f"Scatter between specimens of the calibrated concrete on the {rve['diameter_m'] * 1e3:.0f} x "
        f"{rve['height_m'] * 1e3:.0f} mm calibration cylinder (`cdem sweep CASE --seeds N --record RECORD`; "
        "one specimen per seed, sample standard deviation):",
        "",
        "| test | seeds | figure | mean | std | CV | min | max |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for test, entry in scatter.items():
        seeds = f"{len(entry['seeds'])} ({entry['seeds'][0]}-{entry['seeds'][-1]})"
        for key, name, factor, unit in SCATTER_FIGURES:
            r = entry["figures"].get(key)
            if r is None:
                continue
            if key == "peak_stress_Pa":
                name = {"compression": "fc", "tension": "ft"}.get(test, name)
            u = f" {unit}" if unit else ""
            std = "" if r["std"] is None else f"{r['std'] * factor:.3g}{u}"  # null for a single specimen
            lines.append(
                f"| {test} | {seeds} | {name} | {r['mean'] * factor:.4g}{u} | {std} | "
                f"{_pct(r['cv'])} | {r['min'] * factor:.4g} | {r['max'] * factor:.4g} |"
            )
    return lines
