"""Foundation commands: ``params``, ``open-loop`` and ``report``."""

from __future__ import annotations

import dataclasses
import sys
from pathlib import Path

from eha_analysis.cli import add_params_option, add_step_timeout_option, print_json
from eha_analysis.core.catalog import controller_option
from eha_analysis.core.params import load_config
from eha_analysis.infra.errors import ParameterError


def add_commands(sub):
    p = sub.add_parser("params", help="print the resolved parameter set",
                       description="Print the resolved parameter set (paper preset plus the "
                                   "overrides of --params) with units and sources.")
    add_params_option(p)
    p.add_argument("--json", action="store_true", help="print one JSON object (SI values)")
    p.add_argument("--list-presets", action="store_true",
                   help="list the presets shipped with the package (for --params NAME)")
    p.set_defaults(func=cmd_params)

    p = sub.add_parser("open-loop", help="run the plant at a constant pump speed",
                       description="Run the sampled-data plant at a constant pump speed from "
                                   "rest (load balanced) and report the final state; end-stop "
                                   "contact is reported with time and position.")
    add_params_option(p)
    p.add_argument("--speed", type=float, required=True, metavar="W",
                   help="pump speed w [rad/s] (positive extends; within +-1e5)")
    p.add_argument("--duration", type=float, default=5.0, metavar="T",
                   help="run length [s] (default 5)")
    p.add_argument("--no-load", action="store_true",
                   help="switch off the scenario's load, mismatch terms and shock")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    add_yes_large_option(p)
    p.set_defaults(func=cmd_open_loop)

    p = sub.add_parser("report", help="run the analysis and write the HTML and PDF reports",
                       description="Needs the 'report' extra (pip install "
                                   "'eha-analysis[report]'; --notebooks also the 'notebooks' "
                                   "one). Run every study on the parameter set and write "
                                   "eha_report.html (self-contained), eha_report.pdf and "
                                   "results/ (numbers as CSV/JSON, figures as SVG/PNG) under "
                                   "--out. The previous report is replaced only when the new "
                                   "one is complete: a build with failed sections goes to "
                                   "OUT/failed-build/ instead (FAILED.txt names the sections; "
                                   "the failed ones are shown as failed in its report), and "
                                   "exits with code 1; the next complete build removes it. "
                                   "Folders left in OUT by killed builds are removed by the "
                                   "next build.")
    add_params_option(p)
    p.add_argument("--out", default="reports", help="output directory (default reports/)")
    p.add_argument("--quick", action="store_true",
                   help="closed-loop runs of 3 s instead of the whole scenario (for tests)")
    p.add_argument("--notebooks", action="store_true",
                   help="also execute the notebooks headless and export them to "
                        "OUT/notebooks/*.html (needs the 'notebooks' extra)")
    p.add_argument("--notebooks-dir", metavar="DIR", default=None,
                   help="the notebooks to execute with --notebooks (default: the checkout's "
                        "notebooks/, or those a plain install puts under "
                        "<prefix>/share/eha-analysis/notebooks; 'eha-analysis paths' shows "
                        "them)")
    p.add_argument("--controller", action="append", default=[], metavar="SPEC",
                   type=controller_option,
                   help="a user controller (package.module:NAME, file.py:NAME or an entry "
                        "point of eha_analysis.controllers) run on the paper scenario and shown "
                        "beside Table 2 (not in the paper: no verdict); repeatable")
    add_step_timeout_option(p)
    add_yes_large_option(p)
    p.set_defaults(func=cmd_report)


YES_LARGE_HELP = ("run even if the estimated memory or time exceeds this machine (memory "
                  "above what is available now, or more than infra.budget.MAX_HOURS = 24 h); "
                  "without it such work is refused with the estimate before it starts")


def add_yes_large_option(parser):
    """The common ``--yes-large`` option (as montecarlo's): run work beyond the machine."""
    parser.add_argument("--yes-large", action="store_true", help=YES_LARGE_HELP)


def check_work(args, cfg, what, duration=None, runs=1, engine="fast", kept=1, workers=1,
               extra=()):
    """Estimate a command's runs (:mod:`eha_analysis.infra.budget`) and refuse them when they
    exceed the machine, unless ``--yes-large``; returns the estimate.

    ``duration``: length of each run [s] (None: simulation.duration), checked to cover at
    least one sample first. ``extra``: further ``(runs, duration, engine)`` groups (e.g.
    table2's diagnostic runs on the fast engine).
    """
    from eha_analysis.infra import budget
    from eha_analysis.simulation import stiffness  # deferred: the compiled model

    dt = cfg.simulation.dt
    dur = cfg.run_duration(duration, "--duration") if engine != "open-loop" else duration
    sub = stiffness.for_config(cfg).substeps
    table = 0.0 if engine == "open-loop" else budget.steps_of(cfg.simulation.duration, dt)
    est = budget.estimate(what, budget.steps_of(dur, dt), sub, engine, runs, kept, workers,
                          table_steps=table)
    mem, secs = est.memory_bytes, est.seconds
    for n, d, eng in extra:
        e = budget.estimate(what, budget.steps_of(cfg.run_duration(d, "--duration"), dt), sub,
                            eng, n, 1, workers, table_steps=table)
        mem, secs = max(mem, e.memory_bytes), secs + e.seconds
    est = budget.Estimate(what, est.steps, est.runs + sum(n for n, _, _ in extra), mem, secs,
                          est.memory_available, est.table_steps)
    return budget.check(est, getattr(args, "yes_large", False))


def _fields_table(obj, prefix):
    rows = []
    for f in dataclasses.fields(obj):
        v = getattr(obj, f.name)
        if dataclasses.is_dataclass(v):
            rows += _fields_table(v, f"{prefix}.{f.name}")
        else:
            md = f.metadata
            rows.append((f"{prefix}.{f.name}", v, md.get("unit", ""), md.get("source", "")))
    return rows


def cmd_params(args):
    if args.list_presets:
        from eha_analysis.core.params import preset_names, preset_path

        names = preset_names()
        if args.json:
            print_json({"presets": [{"name": n, "file": str(preset_path(n) or "")}
                                    for n in names]})
            return 0
        for n in names:
            path = preset_path(n)
            print(f"{n:<20} {path if path else 'Table 1 of the paper plus our documented choices'}")
        return 0
    cfg, _ = load_config(args.params)
    if args.json:
        print_json(cfg.to_dict())
        return 0
    rows = []
    for table in ("plant", "mismatch", "scenario", "simulation"):
        rows += _fields_table(getattr(cfg, table), table)
    w = max(len(r[0]) for r in rows)
    for name, v, unit, src in rows:
        val = f"{v:.6g}" if isinstance(v, float) else str(v)
        print(f"{name:<{w}}  {val:>12}  {unit:<11} {src}")
    cm = cfg.controller_model
    print(f"\ncontroller model: beta_e = {cm.beta_e:.6g} Pa, B_m = {cm.B_m:.6g} N s/m "
          f"({cfg.mismatch.beta_e_factor:g} and {cfg.mismatch.B_m_factor:g} of the plant's)")
    return 0


def cmd_open_loop(args):
    from eha_analysis.simulation.openloop import check_arguments, open_loop

    cfg, _ = load_config(args.params)
    check_arguments(cfg, args.speed, args.duration, ("--speed", "--duration"))  # the API's
    check_work(args, cfg, f"open-loop --duration {args.duration:g}", args.duration,
               engine="open-loop")
    res = open_loop(cfg, args.speed, args.duration, with_scenario=not args.no_load)
    out = {"speed_rad_s": args.speed, "final": res.final(), "contact": res.contact,
           "diverged": None if res.diverged is None else str(res.diverged)}
    if args.json:
        print_json(out)
    else:
        f = out["final"]
        print(f"open loop at w = {args.speed:g} rad/s for {f['time_s']:g} s")
        print(f"  position x1 = {f['x1_m']:.6g} m, velocity x2 = {f['x2_m_s']:.6g} m/s")
        print(f"  pressures P1 = {f['P1_Pa']:.6g} Pa, P2 = {f['P2_Pa']:.6g} Pa "
              f"(load force x3 = {f['x3_N']:.6g} N)")
        print(f"  compensator x_c = {f['xc_m']:.6g} m, x_c' = {f['xc_dot_m_s']:.6g} m/s")
        if res.contact:
            c = res.contact
            print(f"  end-stop contact at t = {c['time_s']:.4f} s, x1 = {c['x1_m']:.6g} m "
                  f"({c['stop']})")
        if res.diverged:
            print(f"  {res.diverged}")
    return 1 if res.diverged else 0


#: The report's work in python-control runs of the whole scenario, for its size estimate: the
#: paper preset's build took 90 s (README), about 3 such runs at infra.budget's costs; and
#: the runs whose records it holds at once (Table 2's five, its diagnostics, the studies').
REPORT_RUNS, REPORT_KEPT = 3, 30


def cmd_report(args):
    """Build the report (:func:`eha_analysis.report.build_report`); 1 if a section failed."""
    from eha_analysis.cli import extras
    from eha_analysis.infra.files import check_output

    extras.require("report", "report")  # before any work
    notebooks_dir = None
    if args.notebooks:
        from eha_analysis.cli.paths import notebooks_dir as find_notebooks

        extras.require("notebooks", "report --notebooks")
        notebooks_dir = find_notebooks(args.notebooks_dir)
    elif args.notebooks_dir is not None:
        raise ParameterError("--notebooks-dir: only with --notebooks (it names the notebooks "
                             "that --notebooks executes)")
    from eha_analysis.report import build_report
    from eha_analysis.report.blocks import STATUS_LABELS
    from eha_analysis.simulation import user

    check_output(args.out, "dir")  # before any work
    cfg, _ = load_config(args.params)
    check_work(args, cfg, "report", min(3.0, cfg.simulation.duration) if args.quick else None,
               runs=REPORT_RUNS, engine="python-control", kept=REPORT_KEPT)
    for spec in args.controller:  # a broken one: one line before any work
        user.resolve(spec)
    res = build_report(cfg, Path(args.out), params_path=args.params, quick=args.quick,
                       notebooks=args.notebooks, progress=not args.quiet,
                       controllers=args.controller, notebooks_dir=notebooks_dir)
    if args.json:
        print_json({"ok": res.ok, "out": str(res.out),
                    "elapsed_s": res.elapsed_s, "parameter_digest": cfg.digest(),
                    "files": {k: str(v) for k, v in res.files.items()},
                    "sections": [{"id": s.id, "status": s.status, "elapsed_s": s.elapsed_s,
                                  "verdict": s.verdict or None,
                                  "error": (s.error.splitlines()[0]
                                            if s.status == "failed" and s.error else None)}
                                 for s in res.sections]})
    else:
        for s in res.sections:
            extra = f": {s.error.splitlines()[0]}" if s.status == "failed" and s.error else ""
            verdict = f"  verdict: {s.verdict}" if s.verdict and s.status == "ok" else ""
            print(f"  {STATUS_LABELS[s.status]:<13} {s.id:<15} ({s.elapsed_s:.1f} s)"
                  f"{verdict}{extra}")
        for key in ("html", "pdf"):
            print(f"wrote {res.files[key]}")
        print(f"wrote {res.files['results']}/ ; total {res.elapsed_s:.1f} s")
    if not res.ok:
        print(f"error: {len(res.failed)} section(s) failed: "
              f"{', '.join(s.id for s in res.failed)}; the build is in {res.out}/, the "
              f"previous report in {res.target}/ is unchanged", file=sys.stderr)
        return 1
    return 0
