"""Benchmark (not a test): time to result of one case from an empty run folder (packing, loading and the
report: the whole `cdem run`), for an older commit and the current code, back to back on one machine.

    .venv/bin/python bench/bench_time_to_result.py --against REV [--case NAME|FILE] [--ranks 2] [--repeat 2]
        [--out bench/results/time_to_result.md] [--keep-tree]

The older commit runs from its own worktree, as in bench_commits.py (its own `cdem`, its own plugin build,
checked before timing). Old and current alternate for --repeat rounds; each round's wall time is the whole
process's, from start to exit, and the table also gives the packing and loading times of each summary.
Each code runs the case file as its own tree holds it (an older commit knows only its own keys) and packs
its own specimen, so the peaks differ where the specimens differ.
"""

from __future__ import annotations

import argparse
import json
import shlex
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))

from bench_commits import (  # noqa: E402  (after the path set-up)
    BASE,
    BenchError,
    Code,
    checkout,
    commit_line,
    figures,
    fresh,
    machine,
    remove_tree,
    resolve_case,
)

from cdem.io import write_text  # noqa: E402


def own_case(code: Code, case: Path) -> Path:
    """The case file as the code's own tree holds it (an older commit knows only its own keys), else ``case``."""
    try:
        mine = code.tree / case.resolve().relative_to(ROOT)
    except ValueError:
        return case
    return mine if mine.is_file() else case


def one_run(code: Code, case: Path, folder: Path, ranks: int) -> dict:
    """`cdem run` of ``case`` into the empty ``folder``: wall time (s) of the process and the summary's figures."""
    t0 = time.perf_counter()
    res = code.cdem(
        ["run", str(case), "--out", str(folder), "--no-progress", "--ranks", str(ranks)],
        log=folder.parent / f"{folder.name}.log",
        check=False,
    )
    wall = time.perf_counter() - t0
    if res.returncode != 0:
        raise BenchError(f"{code.label}: cdem run ended with exit code {res.returncode} (log {folder}.log)")
    f = figures(folder)  # the loading's figures, as bench_commits reads them
    if f["status"] != "complete":
        raise BenchError(f"{folder}: run status {f['status']!r}, not complete")
    packing = json.loads((folder / "summary.json").read_text()).get("packing_wall_time_s")
    return {
        "wall_s": wall,
        "packing_s": packing,
        "loading_s": f["wall_s"],
        "steps": f["steps"],
        "n_particles": f["n_particles"],
        "peak": f["peak"],
        "unit": f["peak_unit"],
    }


def markdown(rows: list[tuple[int, str, dict]], args, old_c, new_c, case: Path) -> str:
    out = [
        "# Time to result against an older commit, back to back on one machine",
        "",
        f"Command: `{shlex.join(['bench/bench_time_to_result.py', *sys.argv[1:]])}`",
        "",
        f"- machine: {machine()}",
        f"- date: {time.strftime('%Y-%m-%d %H:%M %Z')}",
        f"- old: `{old_c[0]}` {old_c[1]}",
        f"- current: `{new_c[0]}` {new_c[1]}",
        f"- case `{case.name}` (each code's own version of it), each run from an empty folder on {args.ranks} rank(s), "
        f"old and current alternating",
        "",
        "| round | code | time to result (s) | packing (s) | loading (s) | steps | particles | peak |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for k, label, f in rows:
        out.append(
            f"| {k} | {label} | {f['wall_s']:.1f} | {f['packing_s']:.1f} | {f['loading_s']:.1f} | {f['steps']:,} "
            f"| {f['n_particles']:,} | {f['peak']:.5g} {f['unit']} |"
        )
    med = {label: statistics.median(f["wall_s"] for _, lab, f in rows if lab == label) for label in ("old", "current")}
    out += [
        "",
        f"Median time to result: old {med['old']:.1f} s, current {med['current']:.1f} s, "
        f"speed-up x{med['old'] / med['current']:.2f}.",
    ]
    return "\n".join(out) + "\n"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--against", required=True, metavar="REV", help="the older commit (any git revision)")
    ap.add_argument("--case", default=str(ROOT / "cases" / "calibration" / "ucs_thesis_rve.toml"))
    ap.add_argument("--ranks", type=int, default=2)
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--out", default=str(ROOT / "bench" / "results" / "time_to_result.md"))
    ap.add_argument("--keep-tree", action="store_true")
    args = ap.parse_args()
    case = resolve_case(args.case)
    tree, keep = checkout(args.against, args.keep_tree)
    old, new = Code("old", tree, isolated=True), Code("current", ROOT, isolated=False)
    try:
        old.verify()
        new.verify()
        rows = []
        for k in range(1, args.repeat + 1):
            for code in (old, new):
                f = one_run(
                    code, own_case(code, case), fresh(BASE / "ttr" / case.stem / f"{code.label}_{k}", None), args.ranks
                )
                rows.append((k, code.label, f))
                print(
                    f"round {k} {code.label}: {f['wall_s']:.1f} s (packing {f['packing_s']:.1f} s, loading "
                    f"{f['loading_s']:.1f} s, {f['steps']:,} steps), peak {f['peak']:.5g} {f['unit']}",
                    flush=True,
                )
        text = markdown(rows, args, commit_line(tree, False), commit_line(ROOT, True), case)
        write_text(Path(args.out), text)
        print(text)
    finally:
        if not keep:
            remove_tree(tree)
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except BenchError as e:
        print(f"bench_time_to_result: {e}", file=sys.stderr)
        sys.exit(1)
