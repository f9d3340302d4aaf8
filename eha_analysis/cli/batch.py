"""Batch commands: ``montecarlo`` (robustness study on the fast engine)."""

from __future__ import annotations

import sys
from pathlib import Path

from eha_analysis.cli import (
    add_duration_option,
    add_executor_options,
    add_params_option,
    add_step_timeout_option,
    add_substeps_option,
    executor_from,
    print_json,
    with_substeps,
)
from eha_analysis.core.catalog import CONTROLLER_HELP, controller_option
from eha_analysis.core.params import load_config
from eha_analysis.infra.errors import ParameterError


def add_commands(sub):
    p = sub.add_parser(
        "montecarlo", help="Monte Carlo robustness study of one controller",
        description="Run N seeded simulations of the paper scenario on the fast engine with "
                    "uncertain beta_e, B_m, leakage coefficients C_i, C_e, C_p in [0, 2.4e-11], "
                    "load amplitude, sea pressure and sensor noise (defaults in "
                    "eha_analysis.analysis.montecarlo.DEFAULT_DISTRIBUTIONS; override them in a "
                    "[montecarlo] table of --params, e.g. beta_e = {dist = \"uniform\", "
                    "low = 5.6e8, high = 8.4e8}; dists uniform, normal, loguniform, fixed). "
                    "Writes DIR/runs.jsonl (one row per run, as runs finish), DIR/summary.json "
                    "(distribution of ||e||_max, ||e||_1, ||e||_s with 95% confidence "
                    "intervals, worst cases) and figures (SVG and PNG). --resume continues an "
                    "interrupted study with identical results: DIR/study.json is the study's "
                    "identity (seed, controller, distributions, parameters, code version) and "
                    "must match; damaged rows of runs.jsonl are reported by line, set aside in "
                    "DIR/runs.rejected and rerun; DIR/study.lock keeps a second process out. "
                    "Before the runs it prints its plan (runs, workers, measured time per run, "
                    "estimated total, disk, memory) and refuses a study larger than the "
                    "machine unless --yes-large is given.")
    p.add_argument("--controller", type=controller_option, required=True, metavar="NAME",
                   help=CONTROLLER_HELP + "; gains: the defaults, or a [controller] table in "
                                          "--params")
    p.add_argument("--n", type=int, required=True, metavar="N", help="number of runs (>= 1)")
    p.add_argument("--out", required=True, metavar="DIR", help="output directory")
    p.add_argument("--seed", type=int, default=0, metavar="S",
                   help="study seed: run i draws from default_rng([S, i]) (default 0)")
    add_executor_options(p)
    p.add_argument("--resume", action="store_true",
                   help="keep the runs already in DIR and run only the missing ones")
    add_params_option(p)
    add_substeps_option(p)
    add_duration_option(p, "each run")
    p.add_argument("--yes-large", action="store_true",
                   help="run a study whose estimate exceeds the machine (more than "
                        "MAX_STUDY_HOURS = 24 h, the free disk or the available memory)")
    add_step_timeout_option(p)
    p.add_argument("--no-figures", action="store_true", help="skip the figures")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.set_defaults(func=cmd_montecarlo)


def _spec(args):
    from eha_analysis.analysis.montecarlo import StudySpec, parse_distributions
    from eha_analysis.simulation.controllers import controller_gains, controller_name
    from eha_analysis.simulation.sensors import SensorParams

    if args.n <= 0:
        raise ParameterError(f"--n {args.n}: the number of runs must be a whole number >= 1")
    cfg, extra = load_config(args.params, extra_tables=("montecarlo", "controller", "sensor"))
    cfg = with_substeps(cfg, args)
    dists, cm = parse_distributions(extra.get("montecarlo"), cfg)
    gains = controller_gains(args.controller, extra.get("controller") or None)
    sensor = SensorParams.from_table(extra.get("sensor"), seed_allowed=False)
    return StudySpec(controller=controller_name(args.controller), n=args.n, seed=args.seed, base=cfg, gains=gains,
                     dists=dists, controller_model=cm, sensor=sensor, duration=args.duration)


def _check_run_size(args, spec):
    """One run of the study, estimated before the plan measures one (infra/budget.py): the
    memory of a run per worker must fit, and one run must stay inside the time cap. The
    study's total is the plan's (analysis/montecarlo.py), from a measured run."""
    import os

    from eha_analysis.cli.foundation import check_work

    workers = args.workers or os.cpu_count() or 1
    check_work(args, spec.base, f"montecarlo {spec.controller}: each run", args.duration,
               runs=min(workers, spec.n), engine="fast-batch", workers=workers)


def _stderr(line):
    print(line, file=sys.stderr, flush=True)


def cmd_montecarlo(args):
    from eha_analysis.analysis.montecarlo import (
        RUNS_FILE,
        SUMMARY_FILE,
        StudyLock,
        format_summary,
        read_rows,
        run_study,
    )
    from eha_analysis.infra.files import check_output, write_json

    check_output(args.out, "dir", names=(RUNS_FILE, SUMMARY_FILE))  # before any work
    spec = _spec(args)
    _check_run_size(args, spec)
    executor = executor_from(args)
    out = Path(args.out)
    try:  # SIGTERM raises like Ctrl-C (cli.main): rows on disk stay, the workers stop
        with StudyLock(out) as lock:  # held over the figures too; removed on any exit
            # the plan line unless --quiet; the bar on a terminal (or with --progress)
            summary = run_study(spec, out, executor=executor, resume=args.resume,
                                progress=False if args.quiet else None,
                                log=None if args.quiet else _stderr,
                                allow_large=args.yes_large, lock=lock)
            if not args.no_figures:
                # deferred: matplotlib and python-control take seconds to import, and the
                # plan line comes before them
                from eha_analysis.figures.studies import write_montecarlo_figures

                rows = read_rows(out / RUNS_FILE)
                figs = write_montecarlo_figures([rows[i] for i in sorted(rows)], spec, out)
                summary["figures"] = [str(f) for f in figs]
                write_json(out / SUMMARY_FILE, summary)
    finally:
        executor.close()
    if args.json:
        print_json(summary)
    else:
        print(format_summary(summary))
        t = summary["timing"]
        if t["runs_this_call"]:
            print(f"{t['runs_this_call']} runs in {t['wall_s']:.1f} s, of which "
                  f"{t['setup_s']:.1f} s starting the workers ({t['runs_per_s']:.1f} runs/s "
                  f"after that); results in {args.out}")
    return 0
