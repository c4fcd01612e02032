"""The ``cdem`` command: validate, run, report, cracks, sphere, vtk, compare, rate-study, sweep, calibrate, recheck, doctor.

Library code raises ``cdem.errors`` exceptions; only ``main`` turns them into messages and exit codes.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from cdem import __version__
from cdem.errors import CaseError, CdemError, RunInterrupted


def _validate(args) -> int:
    from cdem.generator.case import case_hash  # noqa: PLC0415
    from cdem.generator.case_geometry import specimen_volume  # noqa: PLC0415
    from cdem.generator.grading import particle_counts, size_bins  # noqa: PLC0415
    from cdem.labtests import load_case  # noqa: PLC0415

    case = load_case(args.case)
    print(f"{args.case}: valid (case hash {case_hash(case)})")
    from cdem.runner import case_warnings  # noqa: PLC0415

    for warning in case_warnings(args.case, case):
        print(f"  warning: {warning}")
    s = case.specimen
    if s.shape == "cylinder":
        dims = f"diameter {s.diameter * 1e3:.1f} x height {s.height * 1e3:.1f} mm"
    elif s.shape == "prism":
        dims = f"{s.length * 1e3:.1f} x {s.width * 1e3:.1f} x {s.height * 1e3:.1f} mm (x, y, z)"
    else:
        dims = f"length {s.length * 1e3:.1f} mm"
    print(f"  specimen   : {s.shape} {dims}")
    if case.has_concrete:
        g = case.grading
        bins = size_bins(g.sieve_sizes, g.passing, g.d_min)
        counts = particle_counts(bins, specimen_volume(case) * (1.0 - g.porosity))
        print(f"  grading    : {len(bins)} bins, about {sum(counts)} particles, porosity target {g.porosity}")
        for b, n in zip(bins, counts):
            print(f"               d {b.d_lo * 1e3:6.2f}-{b.d_hi * 1e3:6.2f} mm  volume fraction {b.fraction:.3f}  ~{n} particles")
        print(f"  contacts   : E* {case.contact_modulus:.3g} Pa, kn/ks {case.contact_ratio:.3g}, friction {case.contacts.friction}")
        b = case.bonds
        style = {"bpm": "bpm/rotational", "parallel_bond": "parallel bond (bond style cdem)",
                 "hentz": "Hentz cohesive law (bond style cdem)"}[b.model]
        print(f"  bonds      : {style}, gap {b.gap} m, lambda {b.radius_multiplier}, "
              f"E_b {case.bond_modulus:.3g} Pa, kn/ks {case.bond_ratio:.3g}, sigma_t {b.tensile_strength:.3g} Pa, c {b.cohesion:.3g} Pa, "
              f"phi {b.friction_angle} deg")
        if b.model == "parallel_bond":
            print(f"               moment-contribution factor beta {b.beta}")
        if b.model == "hentz":
            print(f"               softening factor {b.softening_factor}, interaction range {b.interaction_range or 'off'}")
        if b.strength_scatter:
            print(f"               strength scatter: coefficient of variation {b.strength_scatter} per bond (seed {case.meta.seed})")
        if case.contacts.rolling_friction:
            print(f"               contact rolling and twisting resistance mu_r {case.contacts.rolling_friction}")
        if b.model == "bpm" and b.friction_angle:
            print(f"               note: bonds.friction_angle = {case.bonds.friction_angle} deg is recorded but bpm/rotational "
                  "has no friction term in its breakage criterion")
    if case.has_steel:
        from cdem.generator.reinforcement import steel_layout  # noqa: PLC0415

        lay = steel_layout(case)
        st = case.steel
        kind = ("elastic-perfectly plastic bond (bond style cdem; shear yield "
                f"{case.steel_shear_yield:.3g} Pa, fracture strain {st.fracture_strain:g})" if case.steel_bond == "cdem"
                else "bpm/spring/plastic")
        print(f"  steel      : {kind}, E {st.young_modulus:.3g} Pa, yield {st.yield_strength:.3g} Pa, "
              f"{lay.n} spheres ({int(lay.is_bar.sum())} in {len(case.reinforcement.bars)} bars, "
              f"{int((~lay.is_bar).sum())} in stirrups)")
    L = case.loading
    print(f"  loading    : {L.test}, {L.velocity} m/s, stop below {L.stop_fraction:.0%} of peak, gravity {'on' if L.gravity else 'off'}")
    for r in case.rollers:
        print(f"               {r.role:7s} roller at x {r.x:+.4f} m, z {r.z:+.4f} m, radius {r.radius} m")
    return 0


def _run(args) -> int:
    from cdem.labtests import lab_test  # noqa: PLC0415
    from cdem.runner import Runner  # noqa: PLC0415

    out = args.out or str(Path("runs") / Path(args.case).stem)
    if args.ranks > 1:
        return _launch_on_ranks(args, out)
    runner = Runner(args.case, out, progress=not args.no_progress)
    result = runner.run(resume=args.resume, force=args.force, specimen_only=args.specimen_only)
    if args.specimen_only:
        if runner.rank == 0:
            rep = result.summary["specimen"]
            print(f"{result.out}: specimen of {rep['n_particles']} particles and {rep['n_bonds']} bonds")
        return 0
    if runner.rank == 0:
        s = result.summary
        print(f"{result.out}: {lab_test(s['test']).headline(s)}; {s['steps']} steps, {s['wall_time_s']:.1f} s on {s['ranks']} rank(s)")
    return 0


def _launch_on_ranks(args, out: str) -> int:
    """`cdem run --ranks N`: each engine under its own MPI. A LIGGGHTS packing runs on N ranks of the
    system OpenMPI (in a child, as always); the LAMMPS stage then runs under the wheel's mpiexec."""
    import os  # noqa: PLC0415
    import subprocess  # noqa: PLC0415

    from cdem.labtests import load_case  # noqa: PLC0415
    from cdem.runner import Runner  # noqa: PLC0415

    if any(k in os.environ for k in ("PMI_RANK", "PMI_SIZE", "OMPI_COMM_WORLD_SIZE")):
        raise CdemError("--ranks starts its own MPI jobs: run `cdem run --ranks N` without mpiexec")
    flags = [f for f, on in (("--resume", args.resume), ("--no-progress", args.no_progress),
                             ("--specimen-only", args.specimen_only)) if on]
    if load_case(args.case).packing.engine == "liggghts":
        Runner(args.case, out, progress=not args.no_progress, liggghts_ranks=args.ranks).run(
            force=args.force, specimen_only=True)
    elif args.force:
        flags.append("--force")
    mpiexec = Path(sys.executable).parent / "mpiexec"
    cmd = [str(mpiexec), "-n", str(args.ranks), sys.executable, "-m", "cdem.cli", "run", args.case, "--out", out, *flags]
    return subprocess.call(cmd)


def _report(args) -> int:
    from cdem.labtests import lab_test  # noqa: PLC0415
    from cdem.report import make_report  # noqa: PLC0415

    s = make_report(args.folder)
    print(f"{args.folder}: summary.json, report.md and plots written")
    if not s.get("complete", True):
        print(f"  warning: the run is incomplete (status {s['run_status']}); the report covers the loading so far")
    print(f"  {lab_test(s['test']).headline(s)}")
    ref = s.get("reference")
    if ref and "peak_stress_ratio" in ref:
        print(f"  dissertation: {ref['peak_stress_Pa'] / 1e6:.1f} MPa at {ref['strain_at_peak']}; "
              f"this run reaches {ref['peak_stress_ratio'] * 100:.1f} % of that peak")
    if ref and "peak_force_ratio" in ref:
        print(f"  dissertation: {ref['peak_force_N'] / 1e3:.1f} kN at {ref['displacement_at_peak_m'] * 1e3:.2f} mm; "
              f"this run reaches {ref['peak_force_ratio'] * 100:.1f} % of that peak")
    return 0


def _cracks(args) -> int:
    from cdem.postproc.analysis import crack_analysis  # noqa: PLC0415
    from cdem.postproc.run_folder import RunFolder  # noqa: PLC0415

    if not 0.0 < args.bin <= 90.0 or abs(180.0 / args.bin - round(180.0 / args.bin)) > 1e-9:
        raise CdemError(f"--bin: the rosette bin width must divide 180 and lie in (0, 90] degrees, got {args.bin:g}")
    run = RunFolder(args.folder)
    states = [t.strip() for t in args.at.split(",") if t.strip()]
    if not states:
        raise CdemError("--at: name at least one state (initial, peak, end or a step number)")
    res = crack_analysis(run, states, args.plane, args.bin, args.weighted)
    print(f"{args.folder}: cracks.csv, cracks.parquet, rosette_{args.plane}{'_area' if args.weighted else ''}.png, stereonet.png")
    for st in states:
        print(f"  {st:>8}: {res['n_cracks'][st]} cracks; largest rosette bins ({args.plane}, {args.bin:g} deg): "
              + ", ".join(f"{a:g}" for a in res["rosette_peaks_deg"][st]) + " deg")
    return 0


def _floats(text: str, n: int, name: str) -> list[float]:
    import math  # noqa: PLC0415

    try:
        vals = [float(v) for v in text.split(",")]
    except ValueError:
        vals = []
    if len(vals) != n or not all(math.isfinite(v) for v in vals):
        raise CdemError(f"--{name}: expected {n} comma-separated numbers, got {text!r}")
    return vals


def _positive_list(text: str, name: str) -> list[float]:
    """Comma-separated finite numbers > 0 (at most 32 of them)."""
    import math  # noqa: PLC0415

    try:
        vals = [float(v) for v in text.split(",")]
    except ValueError:
        raise CdemError(f"--{name}: expected comma-separated numbers > 0, got {text!r}") from None
    if not vals or len(vals) > 32 or not all(math.isfinite(v) and v > 0 for v in vals):
        raise CdemError(f"--{name}: expected 1 to 32 comma-separated finite numbers > 0, got {text!r}")
    return vals


def _sphere(args) -> int:
    from cdem.postproc.analysis import sphere_analysis  # noqa: PLC0415
    from cdem.postproc.run_folder import RunFolder  # noqa: PLC0415
    from cdem.postproc.spheres import Sphere  # noqa: PLC0415

    centre = _floats(args.center, 3, "center")
    if not 0 < args.radius < 100:
        raise CdemError(f"--radius: must be > 0 and < 100 m, got {args.radius}")
    run = RunFolder(args.folder)
    name = args.name or "cli"
    res = sphere_analysis(run, [Sphere(tuple(centre), args.radius, name)])[name]
    print(f"{args.folder}: sphere_{name}.csv and sphere_{name}.png")
    print(f"  at the peak (step {res['step']}): stress xx {res['stress_xx_Pa'] / 1e6:.3g}, yy {res['stress_yy_Pa'] / 1e6:.3g}, "
          f"zz {res['stress_zz_Pa'] / 1e6:.3g} MPa (compression negative); porosity {res['porosity']:.3f}")
    return 0


def _vtk(args) -> int:
    from cdem.postproc.vtk_export import export_vtk, render_picture  # noqa: PLC0415

    files = export_vtk(args.folder)
    pic = render_picture(args.folder, None, Path(args.folder) / "particles_end.png")
    print(f"{args.folder}: " + ", ".join(str(f.relative_to(args.folder)) for f in files) + f"; picture {pic.name}")
    return 0


def _compare(args) -> int:
    from cdem.report import compare_run  # noqa: PLC0415

    res = compare_run(args.folder, args.experiment)
    name = Path(args.experiment).stem
    print(f"{args.folder}: compare_{name}.png and compare_{name}.json")
    gap = res["rms_gap_relative_to_experiment_peak"]
    print(f"  peak: run {res['run_peak']:.4g}, experiment {res['experiment_peak']:.4g} ({res['units']}); "
          f"ratio {res['peak_ratio']:.3g}; rms gap on the common range "
          + ("n/a" if gap is None else f"{gap:.1%} of the experiment's peak"))
    return 0


def _rate_study(args) -> int:
    from cdem.rate_study import rate_study  # noqa: PLC0415

    factors = _positive_list(args.factors, "factors")
    table = rate_study(args.case, args.out or str(Path("runs") / (Path(args.case).stem + "_rates")), factors,
                       jobs=args.jobs)
    stress = table["peak_key"] == "peak_stress_Pa"
    unit, scale = ("MPa", 1e6) if stress else ("kN", 1e3)
    print(f"{'velocity m/s':>13} {'peak ' + unit:>9} {'vs base':>8} {'at peak':>10} {'KE/work (median)':>17} quasi-static")
    for r in table["runs"]:
        ke = r["kinetic_to_work_median_prepeak"]
        print(f"{r['velocity_m_per_s']:13.4g} {r['peak'] / scale:9.3f} {r['peak_relative_to_base']:8.3f} "
              f"{r['strain_at_peak']:10.5g} {ke if ke is not None else float('nan'):17.3g} {r['quasi_static_ok']}")
    print(f"peak spread over the rates: {table['peak_spread_relative']:.1%} of the base peak")
    return 0


def _sweep(args) -> int:
    from cdem.sweep import sweep  # noqa: PLC0415

    out = args.out or str(Path("runs") / (Path(args.case).stem + "_sweep"))
    rows = sweep(args.case, args.set, out, jobs=args.jobs, ranks=args.ranks, progress=not args.no_progress,
                 one_at_a_time=args.one_at_a_time)
    print((Path(out) / "sweep.md").read_text(), end="")
    failed = [r for r in rows if r["status"] != "complete"]
    print(f"{len(rows)} runs, {len(failed)} failed; table in {out}/sweep.csv")
    return 1 if failed else 0


def _calibrate(args) -> int:
    from cdem.calibrate import Calibration, parse_targets  # noqa: PLC0415

    targets = parse_targets(args.targets)
    out = Path(args.out or str(Path("runs") / (Path(args.case).stem + "_calibration")))
    record = Path(args.record) if args.record else out / "calibration.json"
    rec = Calibration(args.case, targets, out, rve=args.rve, fixed=args.set, tolerance=args.tolerance,
                      max_iterations=args.max_iterations, progress=not args.no_progress, case_out=args.case_out,
                      record_out=str(record), ft_test=args.ft_test, start_values=args.start,
                      strain_rate=args.strain_rate).run()
    print(record.with_suffix(".md").read_text(), end="")
    print(f"calibrated case: {rec['calibrated_case']}; record: {record}")
    return 0 if rec["converged"] else 3


def _recheck(args) -> int:
    from cdem.calibration_record import recheck  # noqa: PLC0415

    failed = 0
    for i, record in enumerate(args.records):
        out = Path(args.out or "runs/recheck") / Path(record).stem.replace(".calibration", "")
        r = recheck(record, out, ranks=args.ranks, progress=not args.no_progress)
        same = "same" if r["fingerprint_now"] == r["fingerprint_recorded"] else "OTHER"
        print(f"{record}: fc {r['recorded']['fc'] / 1e6:.4g} -> {r['now']['fc'] / 1e6:.4g} MPa "
              f"({r['relative_change']['fc']:+.2%}), E {r['recorded']['E'] / 1e9:.4g} -> {r['now']['E'] / 1e9:.4g} GPa "
              f"({r['relative_change']['E']:+.2%}); specimen {same} ({r['fingerprint_now']}); "
              f"{'holds' if r['holds'] else 'MOVED'} (limit {r['tolerance']:.0%}); {r['wall_time_s']:.0f} s; folder {r['folder']}")
        failed += not r["holds"]
    return 1 if failed else 0


def probe_timesteps(folder: Path, factors: list[float], steps: int = 4000, damped: bool = False) -> dict:
    """`cdem timestep`: probe a run folder's specimen at factors x the undamped bound, beside the step its
    case's loading deck takes (cdem.run.stability.probe_folder)."""
    from cdem.labtests import load_case, plan_loading  # noqa: PLC0415
    from cdem.run.stability import folder_specimen, probe_folder  # noqa: PLC0415

    case = load_case(Path(folder) / "case.toml")
    chosen = plan_loading(case, folder_specimen(Path(folder), case), "case.toml", "-", "specimen/specimen.data").timestep
    return probe_folder(folder, case, chosen, factors, steps, damped)


def _timestep(args) -> int:
    from cdem.run.stability import GROWTH_LIMIT  # noqa: PLC0415

    folder = Path(args.folder)
    if not (folder / "case.toml").is_file() or not (folder / "specimen" / "specimen.json").is_file():
        raise CdemError(f"{folder}: not a run folder with a packed specimen (case.toml and specimen/specimen.json; "
                        f"make one with `cdem run CASE --specimen-only`)")
    factors = _positive_list(args.factors, "factors")
    try:
        steps = int(args.steps)
    except ValueError:
        steps = 0
    if not 100 <= steps <= 1_000_000:
        raise CdemError(f"--steps: expected a whole number from 100 to 1,000,000, got {args.steps!r}")
    r = probe_timesteps(folder, factors, steps, damped=args.damped)
    print(f"undamped stability bound of the free specimen: {r['bound_s']:.4g} s; the case's loading step "
          f"{r['case_timestep_s']:.4g} s = {r['case_factor']:.3f} x bound")
    print(f"undamped limit of the exact highest frequency (timestep_rule \"eigen\"): {r['exact_s']:.4g} s = "
          f"{r['exact_s'] / r['bound_s']:.3f} x bound")
    print(f"{'dashpots kept' if r['damped'] else 'no dashpots'}, unbreakable bonds, {steps} steps per probe; "
          f"stable: kinetic energy growth <= {GROWTH_LIMIT} and no bond lost")
    for p in r["probes"]:
        print(f"  {p['factor']:7.3f} x bound = {p['timestep_s']:.4g} s: growth {p['growth']:.3g} -> "
              f"{'stable' if p['stable'] else 'UNSTABLE'}")
    lo, hi = r["largest_stable_factor"], r["smallest_unstable_factor"]
    print(f"largest stable: {lo} x bound; smallest unstable: {hi} x bound")
    if hi is not None and r["case_factor"] >= hi:
        print("the case's step is at or above a measured unstable step")
        return 1
    return 0


def _doctor(args) -> int:
    from cdem.run.engine import Lammps  # noqa: PLC0415
    from cdem.run.plugin_build import plugin_path  # noqa: PLC0415

    lib = plugin_path()  # compiles the bond plugin if its sources changed
    with Lammps() as lmp:
        need = {"bond": ["bpm/rotational"], "pair": ["granular"], "fix": ["nve/bpm/sphere", "wall/gran/region", "damping/cundall"]}
        missing = [f"{k} {s}" for k, styles in need.items() for s in styles if s not in lmp._lmp.available_styles(k)]
        print(f"LAMMPS {lmp._lmp.version()} loaded, {lmp.nprocs} rank(s)")
        lmp.command(f"plugin load {lib}")
        # has_style, not available_styles: the wheel caches the style lists at their first call
        missing += [f"{k} {s} (plugin)" for k, s in (("bond", "cdem"), ("fix", "cdem/bond/breaks"))
                    if not lmp._lmp.has_style(k, s)]
        print(f"bond plugin {lib.name} built and loaded")
    from cdem.run import liggghts  # noqa: PLC0415

    if liggghts.available():
        print(f"{liggghts.smoke_test()} runs from {liggghts.library_path()} (packing.engine = \"liggghts\")")
    else:
        print(f"optional: {liggghts.INSTALL_HINT}")
    if missing:
        print("missing styles: " + ", ".join(missing))
        return 1
    print("all styles the toolkit needs are present")
    return 0


def _count(text: str) -> int:
    """argparse type: a whole number from 1 to 1024 (ranks, jobs, iterations)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number from 1 to 1024, got {text!r}") from None
    if not 1 <= value <= 1024:
        raise argparse.ArgumentTypeError(f"expected a whole number from 1 to 1024, got {value}")
    return value


def _fraction(text: str) -> float:
    """argparse type: a number in (0, 1)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number in (0, 1), got {text!r}") from None
    if not 0.0 < value < 1.0:
        raise argparse.ArgumentTypeError(f"expected a number in (0, 1), got {value}")
    return value


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="cdem", description="Concrete discrete-element laboratory")
    p.add_argument("--version", action="version", version=f"concrete-dem {__version__}")
    sub = p.add_subparsers(dest="command", required=True)
    v = sub.add_parser("validate", help="check a case file and print what it will build")
    v.add_argument("case")
    v.set_defaults(func=_validate)
    r = sub.add_parser("run", help="generate the specimen and run the test")
    r.add_argument("case")
    r.add_argument("--out", help="run folder (default runs/<case name>)")
    r.add_argument("--resume", action="store_true", help="continue from the folder's last checkpoint")
    r.add_argument("--force", action="store_true", help="discard what the folder holds and rerun")
    r.add_argument("--no-progress", action="store_true", help="no progress bar")
    r.add_argument("--specimen-only", action="store_true", help="pack (or reuse) the specimen and stop")
    r.add_argument("--ranks", type=_count, default=1,
                   help="MPI ranks; cdem starts the jobs itself (LIGGGHTS under the system mpirun, LAMMPS under the "
                        "wheel's mpiexec); without it, run `mpiexec -n N cdem run` for a LAMMPS-packed case")
    r.set_defaults(func=_run)
    rp = sub.add_parser("report", help="summary.json, stress_strain.png and report.md of a run folder")
    rp.add_argument("folder")
    rp.set_defaults(func=_report)
    c = sub.add_parser("cracks", help="crack catalogue, rosettes and stereonet of a run folder at chosen load states")
    c.add_argument("folder")
    c.add_argument("--plane", default="xz", choices=["xz", "xy", "yz"], help="rosette plane (default xz)")
    c.add_argument("--at", default="peak,end", help="states: initial, peak, end or step numbers (default peak,end)")
    c.add_argument("--bin", type=float, default=10.0, help="rosette bin width in degrees (default 10)")
    c.add_argument("--weighted", action="store_true", help="weight the rosette by crack area")
    c.set_defaults(func=_cracks)
    sp = sub.add_parser("sphere", help="stress/strain history of a measurement sphere")
    sp.add_argument("folder")
    sp.add_argument("--center", required=True, help="x,y,z in m")
    sp.add_argument("--radius", type=float, required=True, help="m")
    sp.add_argument("--name", default="", help="name in the output files (default 'cli')")
    sp.set_defaults(func=_sphere)
    vt = sub.add_parser("vtk", help="VTK series (.vtp + .pvd) of a run folder for ParaView, and a picture")
    vt.add_argument("folder")
    vt.set_defaults(func=_vtk)
    cp = sub.add_parser("compare", help="plot a run against a laboratory curve (CSV)")
    cp.add_argument("folder")
    cp.add_argument("--experiment", required=True,
                    help="CSV: strain,stress_MPa (uniaxial) or displacement_mm,force_kN (bending)")
    cp.set_defaults(func=_compare)
    rs = sub.add_parser("rate-study", help="run a case at several loading rates and compare the peaks")
    rs.add_argument("case")
    rs.add_argument("--factors", default="0.5,1,2", help="velocity multipliers (default 0.5,1,2)")
    rs.add_argument("--out", help="parent folder of the runs")
    rs.set_defaults(func=_rate_study)
    rs.add_argument("--jobs", type=_count, help="runs at once (default: the machine's cores)")
    sw = sub.add_parser("sweep", help="run a grid of case variants in parallel and tabulate the summaries")
    sw.add_argument("case")
    sw.add_argument("--set", action="append", required=True, metavar="KEY=V1,V2",
                    help="a dotted case key and its values, e.g. bonds.tensile_strength=2e6,4e6 (repeat for a grid)")
    sw.add_argument("--out", help="parent folder of the runs (default runs/<case>_sweep)")
    sw.add_argument("--jobs", type=_count, help="runs at once (default: cores / ranks)")
    sw.add_argument("--ranks", type=_count, default=1, help="MPI ranks per run (default 1)")
    sw.add_argument("--one-at-a-time", action="store_true",
                    help="the case itself, then each key's values alone (a sensitivity study) instead of the full grid")
    sw.add_argument("--no-progress", action="store_true", help="no progress bar")
    sw.set_defaults(func=_sweep)
    ca = sub.add_parser("calibrate", help="fit the bond and contact micro parameters to macro targets")
    ca.add_argument("case")
    ca.add_argument("--targets", required=True, help="e.g. E=30e9,nu=0.2,fc=30e6,ft=3e6 (Pa)")
    ca.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="a case key fixed for the calibration, e.g. bonds.moment_factor=0 (repeatable)")
    ca.add_argument("--start", action="append", default=[], metavar="KEY=VALUE",
                    help="where a fitted parameter starts, e.g. bonds.cohesion=23e6 (repeatable; default the case's value)")
    ca.add_argument("--strain-rate", type=float, help="1/s: 2 x platen velocity / height of the compression test "
                                                      "(default the case's platen velocity, 0.02 m/s for other tests)")
    ca.add_argument("--rve", default="auto", help="calibration cylinder: auto (10 median diameters), case, or D,H in m")
    ca.add_argument("--ft-test", default="direct", choices=["direct", "brazilian", "both"],
                    help="the test whose strength is ft: direct tension (default), Brazilian splitting, or both (fit the direct one)")
    ca.add_argument("--tolerance", type=_fraction, default=0.05, help="relative error at which to stop (default 0.05)")
    ca.add_argument("--max-iterations", type=_count, default=8)
    ca.add_argument("--out", help="calibration folder (default runs/<case>_calibration)")
    ca.add_argument("--case-out", help="where to write the calibrated case (default in the calibration folder)")
    ca.add_argument("--record", help="where to write the record (default calibration.json in --out); its report beside it (.md)")
    ca.add_argument("--no-progress", action="store_true", help="no progress bar")
    ca.set_defaults(func=_calibrate)
    rc = sub.add_parser("recheck", help="rerun the final compression test of calibration records; exit 1 when fc or E "
                                        "moved by more than 2 %%")
    rc.add_argument("records", nargs="+", help="calibration records (JSON written by cdem calibrate)")
    rc.add_argument("--out", help="folder for the reruns (default runs/recheck)")
    rc.add_argument("--ranks", type=_count, default=1, help="MPI ranks per run (default 1, as the calibration ran)")
    rc.add_argument("--no-progress", action="store_true", help="no progress bar")
    rc.set_defaults(func=_recheck)
    ts = sub.add_parser("timestep", help="measure the largest stable time step of a run folder's specimen "
                                         "against the time step rule's bound")
    ts.add_argument("folder", help="a run folder holding case.toml and specimen/ (e.g. from `cdem run --specimen-only`)")
    ts.add_argument("--factors", default="0.5,1,1.25,1.5,2,3",
                    help="multiples of the undamped stability bound to run (comma-separated, default %(default)s)")
    ts.add_argument("--steps", default="4000", help="steps per probe (default %(default)s)")
    ts.add_argument("--damped", action="store_true", help="keep the case's dashpots (default: none)")
    ts.set_defaults(func=_timestep)
    d = sub.add_parser("doctor", help="check that the engines load")
    d.set_defaults(func=_doctor)
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except CaseError as exc:
        print(f"error: invalid case file\n{exc}", file=sys.stderr)
        return 2
    except RunInterrupted as exc:
        print(str(exc), file=sys.stderr)
        return 130
    except CdemError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
