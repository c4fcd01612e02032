"""``cdem`` subcommands that run many cases or big ones: rate-study, sweep, calibrate, recheck, submit.

Each subcommand imports what it runs inside its function (the function-local imports): `cdem --help`
and a mistyped flag load neither the engine nor the plotting libraries.
"""

from __future__ import annotations

from pathlib import Path

from cdem.bounded import read_text
from cdem.cli_args import (
    CASE_HELP,
    MAX_RUNS,
    add_out,
    add_progress,
    add_ranks,
    add_study_flags,
    count,
    fraction,
    positive_list,
    whole_number,
)


def _rate_study(args) -> int:
    from cdem.rate_study import rate_study  # noqa: PLC0415

    factors = positive_list(args.factors, "factors")
    table = rate_study(
        args.case,
        args.out or str(Path("runs") / (Path(args.case).stem + "_rates")),
        factors,
        progress=not args.no_progress,
        jobs=args.jobs,
        ranks=args.ranks,
        scheduler=args.scheduler,
    )
    stress = table["peak_key"] == "peak_stress_Pa"
    unit, scale = ("MPa", 1e6) if stress else ("kN", 1e3)
    print(
        f"{'velocity m/s':>13} {'peak ' + unit:>9} {'vs base':>8} {'at peak':>10} {'KE/work (median)':>17} quasi-static"
    )
    for r in table["runs"]:
        ke = r["kinetic_to_work_median_prepeak"]
        print(
            f"{r['velocity_m_per_s']:13.4g} {r['peak'] / scale:9.3f} {r['peak_relative_to_base']:8.3f} "
            f"{r['strain_at_peak']:10.5g} {ke if ke is not None else float('nan'):17.3g} {r['quasi_static_ok']}"
        )
    print(f"peak spread over the rates: {table['peak_spread_relative']:.1%} of the base peak")
    return 0


def _sweep(args) -> int:
    from cdem.errors import CdemError  # noqa: PLC0415
    from cdem.sweep import sweep  # noqa: PLC0415

    if args.record and not args.seeds:
        raise CdemError("--record writes the scatter of a seed study into a calibration record: give --seeds N too")

    out = args.out or str(Path("runs") / (Path(args.case).stem + "_sweep"))
    rows = sweep(
        args.case,
        args.set,
        out,
        jobs=args.jobs,
        ranks=args.ranks,
        progress=not args.no_progress,
        one_at_a_time=args.one_at_a_time,
        scheduler=args.scheduler,
        seeds=args.seeds,
        max_runs=args.max_runs,
    )
    print(read_text(Path(out) / "sweep.md", "text", out), end="")  # bounded: the sweep's own table
    if args.record:
        from cdem.record_studies import record_scatter  # noqa: PLC0415

        entry = record_scatter(args.record, out)
        print(f"{args.record}: scatter over {len(entry['seeds'])} seeds written into the record (and its .md)")
    failed = [r for r in rows if r["status"] != "complete"]
    print(f"{len(rows)} runs, {len(failed)} failed; table in {out}/sweep.csv")
    return 1 if failed else 0


def _calibrate(args) -> int:
    from cdem.calibrate import Calibration, parse_targets, parse_weights  # noqa: PLC0415

    targets = parse_targets(args.targets)
    weights = parse_weights(args.weights)
    out = Path(args.out or str(Path("runs") / (Path(args.case).stem + "_calibration")))
    record = Path(args.record) if args.record else out / "calibration.json"
    rec = Calibration(
        args.case,
        targets,
        out,
        rve=args.rve,
        fixed=args.set,
        tolerance=args.tolerance,
        max_iterations=args.max_iterations,
        progress=not args.no_progress,
        case_out=args.case_out,
        record_out=str(record),
        ft_test=args.ft_test,
        start_values=args.start,
        strain_rate=args.strain_rate,
        jobs=args.jobs,
        ranks=args.ranks,
        scheduler=args.scheduler,
        weights=weights or None,
    ).run()
    print(read_text(record.with_suffix(".md"), "text", record.parent), end="")  # bounded: the record's own table
    print(f"calibrated case: {rec['calibrated_case']}; record: {record}")
    return 0 if rec["converged"] else 3


def _recheck(args) -> int:
    from cdem.record_studies import recheck, recheck_plan  # noqa: PLC0415

    for record in args.records:  # every record and its case checked before any engine starts
        recheck_plan(record)
    failed = 0
    for record in args.records:
        out = Path(args.out or "runs/recheck") / Path(record).stem.replace(".calibration", "")
        r = recheck(record, out, ranks=args.ranks, progress=not args.no_progress)
        same = "same" if r["fingerprint_now"] == r["fingerprint_recorded"] else "OTHER"
        print(
            f"{record}: fc {r['recorded']['fc'] / 1e6:.4g} -> {r['now']['fc'] / 1e6:.4g} MPa "
            f"({r['relative_change']['fc']:+.2%}), E {r['recorded']['E'] / 1e9:.4g} -> {r['now']['E'] / 1e9:.4g} GPa "
            f"({r['relative_change']['E']:+.2%}); specimen {same} ({r['fingerprint_now']}); "
            f"{'holds' if r['holds'] else 'MOVED'} (limit {r['tolerance']:.0%}); {r['wall_time_s']:.0f} s; folder "
            f"{r['folder']}"
        )
        failed += not r["holds"]
    return 1 if failed else 0


def _submit(args) -> int:
    from cdem.submit import BatchJob, parse_time, record_job, sbatch, write_script  # noqa: PLC0415

    out = Path(args.out or str(Path("runs") / Path(args.case).stem)).resolve()
    job = BatchJob(
        Path(args.case).resolve(),
        out,
        args.nodes,
        args.tasks_per_node,
        parse_time(args.time),
        args.partition,
        args.account,
    )
    path = write_script(job, Path(args.script) if args.script else None)
    print(
        f"{path}: Slurm batch script, {job.ranks} MPI ranks ({job.nodes} node(s) x {job.tasks_per_node}); "
        f"run folder {out}"
    )
    if args.now:
        job_id = sbatch(path)
        record_job(out, job_id)
        print(f"submitted: job {job_id} (output in {out}/slurm-{job_id}.out)")
    else:
        print(f"submit it with: sbatch {path}")
    return 0


def add_commands(sub) -> None:
    """The study subcommands on ``sub`` (argparse subparsers)."""
    rs = sub.add_parser(
        "rate-study",
        help="run a case at several loading rates and compare the peaks",
        description="Run the case at multiples of its loading speed and tabulate the peaks and the "
        "quasi-static check: a rate-independent peak shows the loading is slow enough.",
    )
    rs.add_argument("case", help=CASE_HELP)
    rs.add_argument("--factors", default="0.5,1,2", help="velocity multipliers (default 0.5,1,2)")
    add_out(rs, "parent folder of the runs", "runs/<case>_rates")
    add_study_flags(rs)
    rs.set_defaults(func=_rate_study)
    sw = sub.add_parser(
        "sweep",
        help="run a grid of case variants, or one case on N seeds, and tabulate the summaries",
        description="Run every combination of the --set values (or each alone) and tabulate the "
        "summaries in sweep.csv and sweep.md; with --seeds N each on N specimens, with "
        "the scatter (mean, std, CV) of the headline figures in scatter.csv/.md/.png.",
    )
    sw.add_argument("case", help=CASE_HELP)
    sw.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=V1,V2",
        help="a dotted case key and its values, e.g. bonds.tensile_strength=2e6,4e6 (repeat for a grid)",
    )
    sw.add_argument(
        "--seeds",
        type=count,
        metavar="N",
        help="run on N specimens (meta.seed = the case's seed + 0..N-1) and tabulate their scatter",
    )
    sw.add_argument(
        "--record",
        metavar="RECORD",
        help="with --seeds: write the scatter into this calibration record (the case must be one of its "
        "virtual tests: the same specimen on the record's seed)",
    )
    sw.add_argument(
        "--one-at-a-time",
        action="store_true",
        help="the case itself, then each key's values alone (a sensitivity study) instead of the full grid",
    )
    sw.add_argument(
        "--max-runs",
        type=whole_number,
        default=MAX_RUNS,
        metavar="N",
        help=f"refuse a sweep of more than N runs before building it (default {MAX_RUNS})",
    )
    add_out(sw, "parent folder of the runs", "runs/<case>_sweep")
    add_study_flags(sw)
    sw.set_defaults(func=_sweep)
    ca = sub.add_parser(
        "calibrate",
        help="fit the bond and contact micro parameters to macro targets",
        description="Fit the bond and contact micro parameters to E, nu, fc, ft (and G_F, the compression curve's "
        "strains) with virtual tests on "
        "a calibration cylinder; writes the calibrated case and its record.",
    )
    ca.add_argument("case", help=CASE_HELP)
    ca.add_argument(
        "--targets",
        required=True,
        help="e.g. E=30e9,nu=0.2,fc=30e6,ft=3e6 (Pa); GF=135 (J/m^2, cohesive bonds: direct tension's "
        "fracture energy, fitted through bonds.fracture_energy); eps_c1, eps_c80, eps_c90 (the "
        "compression gauge strains at the peak and at 0.8 and 0.9 fc, e.g. eps_c1=2.0e-3: weighed "
        "against E and fc, see --weights)",
    )
    ca.add_argument(
        "--weights",
        metavar="NAME=W,...",
        help="weights of the targets' residuals (default 1 for E, nu, fc, ft and GF, 0.25 for eps_c1, 0.15 for "
        "eps_c80 and eps_c90); a target is met when its error times its weight is within --tolerance",
    )
    ca.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="a case key fixed for the calibration, e.g. bonds.moment_factor=0 (repeatable; one value each)",
    )
    ca.add_argument(
        "--start",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="where a fitted parameter starts, e.g. bonds.cohesion=23e6 (repeatable; default the case's value)",
    )
    ca.add_argument(
        "--strain-rate",
        type=float,
        help="1/s: 2 x platen velocity / height of the compression test "
        "(default the case's platen velocity, 0.02 m/s for other tests)",
    )
    ca.add_argument("--rve", default="auto", help="calibration cylinder: auto (10 median diameters), case, or D,H in m")
    ca.add_argument(
        "--ft-test",
        default="direct",
        choices=["direct", "brazilian", "both"],
        help="the test whose strength is ft: direct tension (default), Brazilian splitting, or both (fit the direct "
        "one)",
    )
    ca.add_argument("--tolerance", type=fraction, default=0.05, help="relative error at which to stop (default 0.05)")
    ca.add_argument("--max-iterations", type=count, default=8, help="iterations at most (default 8)")
    add_out(ca, "calibration folder", "runs/<case>_calibration")
    ca.add_argument("--case-out", help="where to write the calibrated case (default in the calibration folder)")
    ca.add_argument(
        "--record", help="where to write the record (default calibration.json in --out); its report beside it (.md)"
    )
    add_study_flags(ca, "one per virtual test", "per virtual test")
    ca.set_defaults(func=_calibrate)
    rc = sub.add_parser(
        "recheck",
        help="rerun the final compression test of calibration records; exit 1 when fc or E moved by more than 2 %%",
        description="Rerun each record's final compression test and compare fc, E and the specimen's "
        "fingerprint with the record.",
    )
    rc.add_argument("records", nargs="+", help="calibration records (JSON written by cdem calibrate)")
    add_out(rc, "parent folder of the reruns", "runs/recheck")
    add_ranks(rc, "per run (the calibration ran on 1)")
    add_progress(rc)
    rc.set_defaults(func=_recheck)
    sb = sub.add_parser(
        "submit",
        help="write (and with --now submit) a Slurm batch script of one big run",
        description="Write a Slurm batch script that runs the case on --nodes x --tasks-per-node MPI "
        "ranks, checkpoints, stops at a checkpoint before the time limit and requeues "
        "itself to resume (`cdem run --resume`).",
    )
    sb.add_argument("case", help=CASE_HELP)
    sb.add_argument("--nodes", type=count, required=True, help="nodes (1 to 4096)")
    sb.add_argument("--tasks-per-node", type=count, required=True, help="MPI ranks per node, one core each (1 to 1024)")
    sb.add_argument(
        "--time",
        required=True,
        metavar="HH:MM",
        help="wall-time limit of one job: MM, HH:MM (hours:minutes), HH:MM:SS, D-HH, D-HH:MM or D-HH:MM:SS",
    )
    sb.add_argument("--partition", help="Slurm partition (default the cluster's)")
    sb.add_argument("--account", help="Slurm account to charge (default the user's)")
    add_out(sb, "run folder", "runs/<case file's name>")
    sb.add_argument(
        "--script",
        help="where to write the script (default RUN/submit.slurm; an existing file only if cdem submit wrote it)",
    )
    sb.add_argument("--now", action="store_true", help="submit it with sbatch as well")
    sb.set_defaults(func=_submit)
