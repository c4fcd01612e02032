"""Benchmark (not a test): the speed-up of the current code over an older commit, the two run back to back on
the same machine and the same specimen (the project's rule for a speed-up), and the cost per bond per step
of each code's bond style under the bare `lmp`.

    .venv/bin/python bench/bench_commits.py --against REV [--cases NAME|FILE ...] [--ranks N] [--repeat K]
        [--bare-steps 2000] [--out bench/results/commits.md] [--keep-tree]

REV is checked out as a git worktree in bench/runs/commits/<REV short>/ and run with this venv's interpreter,
its own tree first on the path (so `cdem` and the folders the build maps into it, generator/, postproc/ and
templates/, resolve there, which is checked before anything runs) and its own bond plugin built in its
build/plugin/. Each case (default: tests/data/ucs_tiny.toml and beam_tiny_rc_cdem.toml) is packed once by
the current code; every loading run starts from a copy of that specimen/, old and current alternating for K
rounds (default 2), on N ranks (default 1). From each summary.json: loading wall time, steps, particles and
the peak; the speed-up is the ratio of the median loading wall times, and the peak change is printed. Where
the old commit refuses the specimen it packs its own, and the table says the specimens differ. After each
round, both run folders' standalone decks run `--bare-steps` steps on one rank under `lmp`: ns per
bond-step = the "Bond" row's seconds / (steps x bonds). The table (machine, date, command, both commits and
every round) is printed and written to --out; the worktree is removed at the end unless --keep-tree.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import platform
import re
import shlex
import shutil
import statistics
import subprocess
import sys
import time
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))

from bench_overhead import run_bare  # noqa: E402  (the bare-engine timing, shared)
from bench_speed import cpu_name  # noqa: E402  (the machine line, shared)

from cdem.io import write_text  # noqa: E402

DEFAULT_CASES = ["ucs_tiny", "beam_tiny_rc_cdem"]
BASE = ROOT / "bench" / "runs" / "commits"

# what the old and the current code import, printed as JSON by the interpreter each variant runs under;
# the plugin is built here (not inside a timed loading)
PROBE = """
import json, importlib
out = {}
for name in ("cdem", "cdem.generator", "cdem.postproc", "cdem.templates", "generator", "postproc"):
    try:
        out[name] = importlib.import_module(name).__file__
    except ImportError as e:
        out[name] = None
try:
    from cdem.running import plugin_build
except ImportError:
    out["plugin"] = None
else:
    out["plugin_dir"] = str(plugin_build.BUILD_DIR)
    out["plugin"] = str(plugin_build.plugin_path())
print("PROBE " + json.dumps(out))
"""


class BenchError(RuntimeError):
    pass


def git(*args: str, cwd: Path = ROOT) -> str:
    res = subprocess.run(["git", *args], check=False, cwd=cwd, capture_output=True, text=True)
    if res.returncode != 0:
        raise BenchError(f"git {' '.join(args)}: {res.stderr.strip()}")
    return res.stdout.strip()


class Code:
    """One code under test: the tree its `cdem` comes from, and how to start its interpreter there."""

    def __init__(self, label: str, tree: Path, isolated: bool):
        self.label = label
        self.tree = tree
        self.isolated = isolated  # the old tree: first on PYTHONPATH, working directory inside it

    def env(self) -> dict:
        env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
        if self.isolated:
            env["PYTHONPATH"] = str(self.tree)
        return env

    def python(self, args: list[str], log: Path | None = None, check: bool = True) -> subprocess.CompletedProcess:
        res = subprocess.run(
            [sys.executable, *args], check=False, cwd=self.tree, env=self.env(), capture_output=True, text=True
        )
        if log is not None:
            log.write_text(
                f"$ {shlex.join([sys.executable, *args])}\n(cwd {self.tree})\n\n--- stdout\n{res.stdout}\n"
                f"--- stderr\n{res.stderr}"
            )
        if check and res.returncode != 0:
            raise BenchError(
                f"{self.label}: {shlex.join(args)} ended with exit code {res.returncode}"
                f"{f' (log {log})' if log else ''}:\n{tail(res)}"
            )
        return res

    def cdem(self, args: list[str], log: Path | None = None, check: bool = True) -> subprocess.CompletedProcess:
        return self.python(["-m", "cdem.cli", *args], log, check)

    def verify(self) -> dict:
        """Import the package under this code's environment; fail loudly unless every part of it (and the
        plugin's build folder) lies in this code's tree. Builds the bond plugin of the tree on the way."""
        res = self.python(["-c", PROBE])
        line = next((ln for ln in res.stdout.splitlines() if ln.startswith("PROBE ")), None)
        if line is None:
            raise BenchError(f"{self.label}: the import probe printed nothing:\n{tail(res)}")
        found = json.loads(line[len("PROBE ") :])
        tree = self.tree.resolve()
        mapped = package_dirs(self.tree)
        for name in (
            "cdem",
            "cdem.generator",
            "cdem.postproc",
            "cdem.templates",
            "plugin_dir",
            "generator",
            "postproc",
        ):
            where = found.get(name)
            if where is None:
                if name == "cdem":
                    raise BenchError(f"{self.label}: `import cdem` failed in {self.tree}")
                continue  # an old layout without that part
            if name.startswith("cdem.") and name not in mapped and not (self.tree / "cdem" / name[5:]).is_dir():
                continue  # a layout without cdem.<part> (older commits import top-level generator/, postproc/)
            if "." not in name and name != "cdem" and not (self.tree / name / "__init__.py").exists():
                continue  # no top-level package of that name in this tree: its code cannot import one
            parents = Path(where).resolve().parents
            if tree not in parents or (not self.isolated and BASE.resolve() in parents):
                raise BenchError(
                    f"{self.label}: {name} resolves to {where}, not into {self.tree}: the comparison "
                    f"would mix the two codes"
                )
        return found


def tail(res: subprocess.CompletedProcess, n: int = 25) -> str:
    return "\n".join((res.stdout + "\n" + res.stderr).strip().splitlines()[-n:])


def package_dirs(tree: Path) -> dict[str, str]:
    """pyproject's [tool.setuptools.package-dir] of ``tree`` (package name -> folder), empty when it has none."""
    pyproject = tree / "pyproject.toml"
    if not pyproject.exists():
        return {}
    return tomllib.loads(pyproject.read_text()).get("tool", {}).get("setuptools", {}).get("package-dir", {})


def map_package_dirs(tree: Path) -> None:
    """The build maps top-level folders into the package (pyproject's [tool.setuptools.package-dir]:
    cdem.generator = generator/ ...). The main venv's editable finder maps those names to the MAIN tree
    whatever the path says, so the old tree gets links cdem/generator -> ../generator etc., which the
    path finder meets first."""
    for pkg, folder in package_dirs(tree).items():
        parts = pkg.split(".")
        if len(parts) != 2 or parts[0] != "cdem":
            continue
        link = tree / "cdem" / parts[1]
        if link.is_symlink() or link.exists():
            continue
        link.symlink_to(os.path.relpath(tree / folder, link.parent))


def checkout(rev: str, keep: bool) -> tuple[Path, bool]:
    """The worktree of ``rev`` in bench/runs/commits/<short> (reused when it is there at that commit)."""
    full = git("rev-parse", "--verify", f"{rev}^{{commit}}")
    short = git("rev-parse", "--short", full)
    tree = BASE / short
    if tree.exists():
        try:
            at = git("rev-parse", "HEAD", cwd=tree)
        except BenchError:
            at = None
        if at != full:
            raise BenchError(
                f"{tree}: exists but is not a worktree at {short}; remove it (git worktree remove --force {tree})"
            )
        print(f"reusing the worktree {tree}", flush=True)
    else:
        BASE.mkdir(parents=True, exist_ok=True)
        git("worktree", "add", "--detach", str(tree), full)
        print(f"worktree of {short} in {tree}", flush=True)
    map_package_dirs(tree)
    return tree, keep


def remove_tree(tree: Path) -> None:
    try:
        git("worktree", "remove", "--force", str(tree))
    except BenchError as e:
        print(f"could not remove the worktree: {e}", file=sys.stderr)
    git("worktree", "prune")


def resolve_case(name: str) -> Path:
    for p in (Path(name), ROOT / "tests" / "data" / f"{name}.toml", ROOT / "cases" / f"{name}.toml"):
        if p.is_file():
            return p.resolve()
    raise BenchError(f"{name}: no such case file (nor tests/data/{name}.toml, cases/{name}.toml)")


def sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()[:16] if path.exists() else ""


def fresh(folder: Path, specimen: Path | None) -> Path:
    if folder.exists():
        shutil.rmtree(folder)
    folder.mkdir(parents=True)
    if specimen is not None:
        shutil.copytree(specimen, folder / "specimen")
    return folder


def load(code: Code, case: Path, folder: Path, ranks: int) -> subprocess.CompletedProcess:
    return code.cdem(
        ["run", str(case), "--out", str(folder), "--no-progress", "--ranks", str(ranks)],
        log=folder.parent / f"{folder.name}.log",
        check=False,
    )


def figures(folder: Path) -> dict:
    s = json.loads((folder / "summary.json").read_text())
    status = json.loads((folder / "run.json").read_text()).get("status")
    peak_key = "peak_stress_Pa" if "peak_stress_Pa" in s else "peak_force_N"
    return {
        "wall_s": s["loading_wall_time_s"],
        "steps": s["steps"],
        "n_particles": s["n_particles"],
        "n_bonds": s.get("n_bonds"),
        "peak": s.get(peak_key),
        "peak_unit": "Pa" if peak_key == "peak_stress_Pa" else "N",
        "stop": s.get("stop_reason"),
        "status": status,
        "fingerprint": s.get("specimen_fingerprint"),
        "specimen_sha": sha(folder / "specimen" / "specimen.data"),
    }


def bond_cost(folder: Path, steps: int) -> dict:
    """The run folder's standalone deck for ``steps`` steps on one rank under the bare `lmp`
    (bench_overhead.run_bare, in folder/bare/): loop time, the timing breakdown's Bond row (avg s),
    the bond count read from the data file, and ns per bond-step."""
    loop = run_bare(folder, 1, steps)
    log = (folder / "bare" / "log.lammps").read_text()
    bond_rows = re.findall(r"^Bond\s*\|\s*[0-9.eE+-]+\s*\|\s*([0-9.eE+-]+)\s*\|", log, flags=re.MULTILINE)
    bonds = re.search(r"^\s+(\d+) bonds\s*$", log, flags=re.MULTILINE)
    n_bonds = int(bonds.group(1)) if bonds else json.loads((folder / "summary.json").read_text()).get("n_bonds")
    ran = re.findall(r"Loop time of [0-9.eE+-]+ on \d+ procs for (\d+) steps", log)
    n_steps = int(ran[-1]) if ran else steps
    bond_s = float(bond_rows[-1]) if bond_rows else float("nan")
    deck = next((folder / "decks").glob("*_standalone.lmp")).read_text()
    style = re.search(r"^bond_style\s+(\S+)", deck, flags=re.MULTILINE)
    return {
        "loop_s": loop,
        "bond_s": bond_s,
        "bonds": n_bonds,
        "bare_steps": n_steps,
        "style": style.group(1) if style else "?",
        "ns_per_bond_step": bond_s / (n_steps * n_bonds) * 1e9 if n_bonds else float("nan"),
    }


def machine() -> str:
    cpu = cpu_name()
    osname = f"{platform.system()} {platform.release()}"
    try:
        pretty = re.search(r'^PRETTY_NAME="?([^"\n]*)', Path("/etc/os-release").read_text(), flags=re.MULTILINE)
        if pretty:
            osname = f"{pretty.group(1)} ({osname})"
    except OSError:
        pass
    return f"{cpu}, {os.cpu_count()} logical cores, {osname} {platform.machine()}, Python {platform.python_version()}"


def commit_line(tree: Path, dirty_check: bool) -> tuple[str, str]:
    short = git("rev-parse", "--short", "HEAD", cwd=tree)
    if dirty_check and git("status", "--porcelain", "--untracked-files=no", cwd=tree):
        short += "+dirty"
    subject = git("log", "-1", "--format=%s", cwd=tree)
    return short, subject if len(subject) <= 120 else subject[:119] + "…"


def run_case(case: Path, old: Code, new: Code, ranks: int, repeat: int, bare_steps: int, tag: str) -> dict:
    base = BASE / tag / case.stem
    base.mkdir(parents=True, exist_ok=True)
    pack = fresh(base / "pack", None)
    print(f"{case.stem}: packing the specimen with the current code", flush=True)
    new.cdem(["run", str(case), "--specimen-only", "--out", str(pack), "--no-progress"], log=base / "pack.log")
    specimen = pack / "specimen"
    if not (specimen / "specimen.data").exists():
        raise BenchError(f"{case.stem}: the packing wrote no {specimen}/specimen.data")
    shared = sha(specimen / "specimen.data")
    old_specimen, notes = specimen, []
    rounds = []
    for k in range(1, repeat + 1):
        row = {}
        for code in (old, new):
            source = old_specimen if code is old else specimen
            folder = fresh(base / f"{code.label}_{k}", source)
            res = load(code, case, folder, ranks)
            if code is old and res.returncode != 0 and old_specimen is specimen:
                print(
                    f"{case.stem}: the old commit REFUSED the current code's specimen (exit {res.returncode}):\n"
                    f"{tail(res, 12)}\n-> falling back: the old commit packs its own specimen; the specimens DIFFER",
                    flush=True,
                )
                notes.append(
                    f"the old commit refused the current code's specimen (exit {res.returncode}: "
                    f"{tail(res, 1)}); it packed its own, so the specimens differ"
                )
                own = fresh(base / "pack_old", None)
                old.cdem(
                    ["run", str(case), "--specimen-only", "--out", str(own), "--no-progress"], log=base / "pack_old.log"
                )
                old_specimen = own / "specimen"
                source = old_specimen
                folder = fresh(folder, source)
                res = load(code, case, folder, ranks)
            if res.returncode != 0:
                raise BenchError(
                    f"{case.stem}: the {code.label} code's run ended with exit code {res.returncode} "
                    f"(log {folder.parent / (folder.name + '.log')}):\n{tail(res)}"
                )
            f = figures(folder)
            if f["status"] != "complete":
                raise BenchError(f"{folder}: run status {f['status']!r}, not complete")
            if f["specimen_sha"] != sha(source / "specimen.data"):
                # the code did not take the copied specimen (another specimen hash): it packed its own
                msg = (
                    f"the {code.label} code did not reuse the copied specimen (its specimen hash differs) and packed "
                    f"its own, so the specimens differ"
                )
                print(f"{case.stem}: {msg}", flush=True)
                notes.append(msg)
                if code is old:
                    kept = base / "pack_old" / "specimen"
                    if kept.exists():
                        shutil.rmtree(kept)
                    shutil.copytree(folder / "specimen", kept)
                    old_specimen = kept
            f["same_specimen"] = f["specimen_sha"] == shared
            row[code.label] = f
            print(
                f"{case.stem} round {k} {code.label}: loading {f['wall_s']:.2f} s, {f['steps']:,} steps, "
                f"{f['n_particles']:,} particles, peak {f['peak']:.6g} {f['peak_unit']} ({f['stop']})",
                flush=True,
            )
        for code in (old, new):
            c = bond_cost(base / f"{code.label}_{k}", bare_steps)
            row[code.label]["bare"] = c
            print(
                f"{case.stem} round {k} {code.label}: bare lmp 1 rank {c['bare_steps']:,} steps, loop "
                f"{c['loop_s']:.2f} s, "
                f"Bond {c['bond_s']:.3f} s, {c['bonds']:,} bonds (bond_style {c['style']}) -> "
                f"{c['ns_per_bond_step']:.2f} ns per bond-step",
                flush=True,
            )
        rounds.append(row)
        styles = [row[label]["bare"]["style"] for label in ("old", "current")]
        if any(style != "cdem" for style in styles):
            notes.append(
                f"the decks use bond_style {' / '.join(dict.fromkeys(styles))} (old / current), not cdem: "
                f"the ns per bond-step are that style's"
            )
    return {"case": case, "rounds": rounds, "notes": list(dict.fromkeys(notes))}


def med(rounds: list[dict], label: str, key: str, sub: str | None = None) -> float:
    vals = [r[label][sub][key] if sub else r[label][key] for r in rounds]
    return statistics.median(vals)


def markdown(results: list[dict], args: argparse.Namespace, old_c: tuple, new_c: tuple, host: str, load: str) -> str:
    out = [
        "# Speed-up against an older commit, back to back on one machine",
        "",
        f"Command: `{shlex.join(['bench/bench_commits.py', *sys.argv[1:]])}`",
        "",
        f"- machine: {host}; load average at the start {load}",
        f"- date: {time.strftime('%Y-%m-%d %H:%M %Z')}",
        f"- old: `{old_c[0]}` {old_c[1]}",
        f"- current: `{new_c[0]}` "
        f"{new_c[1]}{' (the working tree: HEAD and uncommitted changes)' if '+dirty' in new_c[0] else ''}",
        (
            f"- loading on {args.ranks} rank(s), {args.repeat} round(s) old/current alternating, each from a copy "
            "of one "
            "specimen packed by the current code; bare `lmp`: the run folder's standalone deck, "
            f"{args.bare_steps:,} steps "
            f"on 1 rank, ns per bond-step = Bond seconds / (steps x bonds)"
        ),
        "",
        (
            "| case | round | code | loading wall (s) | steps | particles | peak | stop | same specimen "
            "| bare loop (s) | Bond (s) | bonds | ns/bond-step |"
        ),
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in results:
        for k, row in enumerate(r["rounds"], 1):
            for label in ("old", "current"):
                f, c = row[label], row[label]["bare"]
                out.append(
                    f"| {r['case'].stem} | {k} | {label} | {f['wall_s']:.2f} | {f['steps']:,} | {f['n_particles']:,} "
                    f"| {f['peak']:.6g} {f['peak_unit']} | {f['stop']} | {'yes' if f['same_specimen'] else 'NO'} "
                    f"| {c['loop_s']:.2f} | {c['bond_s']:.3f} | {c['bonds']:,} | {c['ns_per_bond_step']:.2f} |"
                )
    out += [
        "",
        (
            "| case | old median (s) | current median (s) | speed-up (old / current) | peak change "
            "| steps old / current | bond style | ns/bond-step old | ns/bond-step current "
            "| bond cost ratio (old / current) |"
        ),
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in results:
        rs = r["rounds"]
        t_old, t_new = med(rs, "old", "wall_s"), med(rs, "current", "wall_s")
        p_old, p_new = med(rs, "old", "peak"), med(rs, "current", "peak")
        b_old, b_new = med(rs, "old", "ns_per_bond_step", "bare"), med(rs, "current", "ns_per_bond_step", "bare")
        steps = f"{int(med(rs, 'old', 'steps')):,} / {int(med(rs, 'current', 'steps')):,}"
        styles = " / ".join(dict.fromkeys(row[label]["bare"]["style"] for row in rs for label in ("old", "current")))
        out.append(
            f"| {r['case'].stem} | {t_old:.2f} | {t_new:.2f} | x{t_old / t_new:.3f} | {p_new / p_old - 1:+.3%} "
            f"| {steps} | {styles} | {b_old:.2f} | {b_new:.2f} | x{b_old / b_new:.3f} |"
        )
    notes = [f"- {r['case'].stem}: {n}" for r in results for n in r["notes"]]
    if notes:
        out += ["", "Notes:", *notes]
    return "\n".join(out) + "\n"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--against", required=True, metavar="REV", help="the older commit (any git revision)")
    ap.add_argument("--cases", nargs="+", default=DEFAULT_CASES, help="tests/data or cases/ names, or case files")
    ap.add_argument("--ranks", type=int, default=1, help="MPI ranks of the loading (default 1)")
    ap.add_argument("--repeat", type=int, default=2, help="rounds of old/current (default 2)")
    ap.add_argument("--bare-steps", type=int, default=2000, help="steps of the bare-lmp bond timing (default 2000)")
    ap.add_argument("--out", default=str(ROOT / "bench" / "results" / "commits.md"))
    ap.add_argument("--keep-tree", action="store_true", help="keep the old commit's worktree (and its plugin build)")
    args = ap.parse_args()
    if args.repeat < 1 or args.ranks < 1 or args.bare_steps < 1:
        ap.error("--repeat, --ranks and --bare-steps must be at least 1")
    cases = [resolve_case(c) for c in args.cases]
    host, load = machine(), " ".join(f"{x:.2f}" for x in os.getloadavg())
    tree, keep = checkout(args.against, args.keep_tree)
    try:
        old, new = Code("old", tree, isolated=True), Code("current", ROOT, isolated=False)
        for code in (old, new):
            found = code.verify()
            print(f"{code.label}: cdem from {Path(found['cdem']).parent}, plugin {found.get('plugin')}", flush=True)
        old_c, new_c = commit_line(tree, False), commit_line(ROOT, True)
        tag = f"{old_c[0]}_vs_{new_c[0].replace('+', '_')}"
        results = [run_case(case, old, new, args.ranks, args.repeat, args.bare_steps, tag) for case in cases]
    finally:
        if not keep:
            remove_tree(tree)
    text = markdown(results, args, old_c, new_c, host, load)
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    write_text(args.out, text)
    print(text)
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except BenchError as e:
        print(f"bench_commits: {e}", file=sys.stderr)
        sys.exit(1)
