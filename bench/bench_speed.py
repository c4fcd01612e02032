"""Benchmark (not a test): time to result of the calibration cylinder, 3pb_small and 4pb_rc_small with
the first settings ("before": timestep_rule legacy, energy sampled every 10 steps) and the current
defaults ("after"), on the same specimen, and the changes of peak and initial stiffness.

    .venv/bin/python bench/bench_speed.py [--ranks 2] [--only NAME ...] [--bare-steps 2000] [--out FILE]

Each case is packed once (bench/runs/speed/<name>/specimen); both variants start from a copy of it.
For each run it prints: loading wall time, steps, time step, atom-steps/s of the runner, atom-steps/s of
the bare `lmp` on the same standalone deck, peak, initial stiffness, quasi-static verdict and energy
closure. The figures of each case are kept in bench/results/speed.json (a later `--only` run replaces
its own cases and keeps the others, each with the machine and date it ran on), and the table of all of
them is written as Markdown (default bench/results/speed.md).

Both variants keep the case's own settling hold and history-row spacing: the beams give them in seconds
(`loading.hold_time`, `output.history_interval`), so the comparison changes the time step alone.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))

from bench_overhead import run_bare  # noqa: E402  (the bare-engine timing, shared)

from cdem.io import write_json, write_text  # noqa: E402

CASES = {
    "calibration_cylinder": ROOT / "cases" / "calibration" / "ucs_thesis_rve.toml",
    "3pb_small": ROOT / "cases" / "3pb_small.toml",
    "4pb_rc_small": ROOT / "cases" / "4pb_rc_small.toml",
}
# the settings before the speed work, as case keys (everything else is the case's own)
BEFORE = {"loading": {"timestep_rule": "legacy"}, "output": {"energy_every": 10}}
AFTER: dict = {}


def variant_file(case: Path, folder: Path, name: str, changes: dict) -> Path:
    """A case file in ``folder`` that takes ``case`` as its base and overrides ``changes``."""
    lines = ["[meta]", f'base = "{os.path.relpath(case, folder)}"', ""]
    for section, keys in changes.items():
        lines.append(f"[{section}]")
        lines += [f"{k} = {json.dumps(v)}" for k, v in keys.items()]
        lines.append("")
    path = folder / f"{name}.toml"
    path.write_text("\n".join(lines))
    return path


def cdem(*args: str) -> None:
    subprocess.run([sys.executable, "-m", "cdem.cli", *args], check=True, capture_output=True, text=True)


def run_variant(case: Path, base: Path, name: str, changes: dict, ranks: int, reuse: bool) -> dict:
    """Run one variant from a copy of the packed specimen (``reuse``: keep a finished run of the same
    variant file), then `cdem report` for the energy budget."""
    folder = base / name
    variant = variant_file(case, base, f"{name}_case", changes)
    done = folder / "summary.json"
    if not (
        reuse
        and done.exists()
        and json.loads((folder / "run.json").read_text()).get("status") == "complete"
        and (folder / "case.toml").exists()
    ):
        if folder.exists():
            shutil.rmtree(folder)
        folder.mkdir(parents=True)
        shutil.copytree(base / "specimen", folder / "specimen")
        cdem("run", str(variant), "--out", str(folder), "--no-progress", "--ranks", str(ranks))
    cdem("report", str(folder))
    s = json.loads(done.read_text())
    return {"name": name, "folder": folder, "summary": s}


def figures(r: dict, ranks: int, bare_steps: int) -> dict:
    s = r["summary"]
    n = s["n_particles"]
    t_load = s["loading_wall_time_s"]
    flexural = "peak_force_N" in s and "peak_stress_Pa" not in s
    t_bare = run_bare(r["folder"], ranks, bare_steps)
    return {
        "variant": r["name"],
        "time_to_result_s": t_load,
        "steps": s["steps"],
        "timestep_s": s["timestep_s"],
        "atom_steps_per_s": n * s["steps"] / t_load,
        "bare_atom_steps_per_s": n * bare_steps / t_bare,
        "peak": s["peak_force_N"] if flexural else s["peak_stress_Pa"],
        "stiffness": s["initial_stiffness_N_per_m"] if flexural else s["secant_modulus_Pa"],
        "peak_unit": "N" if flexural else "Pa",
        "stiffness_unit": "N/m" if flexural else "Pa",
        "quasi_static_ok": s.get("quasi_static_ok"),
        "energy_closure_error": s.get("energy_closure_error"),
        "stop_reason": s["stop_reason"],
        "n_particles": n,
    }


def cpu_name() -> str:
    """The CPU's model name from /proc/cpuinfo ("unknown CPU" where it has none)."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return "unknown CPU"


def machine() -> str:
    return (
        f"{cpu_name()}, {os.cpu_count()} logical cores, {platform.system()} {platform.machine()}, "
        f"Python {platform.python_version()}"
    )


def _closure(value) -> str:
    return "not defined" if value is None or value != value else f"{value:.2%}"


def markdown(rows: dict[str, list[dict]]) -> str:
    """The table of every case in ``rows`` (case -> [before, after]), with where and when each ran."""
    out = [
        "# Speed: before and after, same specimen",
        "",
        "Command: `make bench-speed` (or `bench/bench_speed.py --only CASE ...`, which replaces those cases' rows). "
        'before = `loading.timestep_rule = "legacy"`, `output.energy_every = 10`; after = the defaults; both with '
        "the case's own hold and history spacing. Bare engine: the run's standalone deck under `lmp`.",
        "",
        "| case | ran on | ranks | bare steps |",
        "|---|---|---|---|",
    ]
    for case, (before, _) in rows.items():
        out.append(f"| {case} | {before['machine']}, {before['date']} | {before['ranks']} | {before['bare_steps']:,} |")
    out += [
        "",
        "| case | variant | time to result (s) | steps | time step (s) | atom-steps/s | bare atom-steps/s "
        "| peak | initial stiffness | quasi-static | energy closure | stop |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for case, (before, after) in rows.items():
        for r in (before, after):
            out.append(
                f"| {case} | {r['variant']} | {r['time_to_result_s']:.1f} | {r['steps']:,} | {r['timestep_s']:.3g} "
                f"| {r['atom_steps_per_s']:.3g} | {r['bare_atom_steps_per_s']:.3g} | {r['peak']:.4g} {r['peak_unit']} "
                f"| {r['stiffness']:.4g} {r['stiffness_unit']} | {r['quasi_static_ok']} "
                f"| {_closure(r['energy_closure_error'])} | {r['stop_reason']} |"
            )
    out += ["", "| case | speed-up (time to result) | peak change | stiffness change |", "|---|---|---|---|"]
    for case, (before, after) in rows.items():
        out.append(
            f"| {case} | x{before['time_to_result_s'] / after['time_to_result_s']:.2f} "
            f"| {after['peak'] / before['peak'] - 1:+.2%} | {after['stiffness'] / before['stiffness'] - 1:+.2%} |"
        )
    return "\n".join(out) + "\n"


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--ranks", type=int, default=2)
    ap.add_argument("--only", nargs="*", choices=sorted(CASES), default=None)
    ap.add_argument("--bare-steps", type=int, default=2000)
    ap.add_argument("--out", default=str(ROOT / "bench" / "results" / "speed.md"))
    ap.add_argument("--reuse", action="store_true", help="keep finished runs of the same variants (bench/runs/speed)")
    args = ap.parse_args()
    rows = {}
    for name in args.only or CASES:
        case = CASES[name]
        base = ROOT / "bench" / "runs" / "speed" / name
        base.mkdir(parents=True, exist_ok=True)
        if not (base / "specimen" / "specimen.data").exists():
            cdem("run", str(case), "--out", str(base), "--specimen-only", "--no-progress", "--ranks", str(args.ranks))
        pair = []
        for variant, changes in (("before", BEFORE), ("after", AFTER)):
            r = figures(run_variant(case, base, variant, changes, args.ranks, args.reuse), args.ranks, args.bare_steps)
            r.update(machine=machine(), date=time.strftime("%Y-%m-%d"), ranks=args.ranks, bare_steps=args.bare_steps)
            print(
                f"{name} {variant}: {r['time_to_result_s']:.1f} s, {r['steps']:,} steps of {r['timestep_s']:.3g} s, "
                f"{r['atom_steps_per_s']:.3g} atom-steps/s (bare {r['bare_atom_steps_per_s']:.3g}), "
                f"peak {r['peak']:.4g} {r['peak_unit']}, stiffness {r['stiffness']:.4g} {r['stiffness_unit']}, "
                f"quasi-static {r['quasi_static_ok']}, energy closure {_closure(r['energy_closure_error'])}",
                flush=True,
            )
            pair.append(r)
        rows[name] = pair
    store = Path(args.out).with_suffix(".json")
    kept = json.loads(store.read_text()) if store.exists() else {}
    kept.update(rows)
    kept = {name: kept[name] for name in CASES if name in kept}
    write_json(store, kept)
    text = markdown(kept)
    write_text(args.out, text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
