"""Closed-loop commands: ``simulate``, ``table2`` and ``figures``."""

from __future__ import annotations

import math
from pathlib import Path

from eha_analysis.cli import (
    add_duration_option,
    extras,
    add_engine_option,
    add_params_option,
    add_step_timeout_option,
    add_substeps_option,
    print_json,
    with_substeps,
)
from eha_analysis.cli.foundation import add_yes_large_option, check_work
from eha_analysis.core.catalog import CONTROLLER_HELP, controller_option
from eha_analysis.core.params import load_config
from eha_analysis.core.validate import check_w_max
from eha_analysis.infra.errors import ParameterError
from eha_analysis.infra.files import check_output, write_json
from eha_analysis.infra.units import plain_text

GAINS_HELP = ("override one gain of the chosen controller, e.g. --gain k1=20 or "
              "--gain observer.alpha1=12 (repeatable; fields: C1/C2 k1 k2 k3 eps2 eps3 "
              "observer.alpha1 observer.alpha2 observer.eps1 robust use_observers; C4 kP ki kd; "
              "C5 r h0 delta omega_o omega_c). A [controller] table in --params does the same.")


#: Diagnostic runs of table2 on the fast engine, for the size estimate: the literal reading
#: (6), C2-plain, C4 at the implied D_p, C5 at two h0, sensor noise with two seeds (10) and
#: the fit of the x5 fraction (both sides of f = 1, about 10 evaluations of the two C1 rows
#: each, and the rows at the fit: 42), about 62 of 30 s.
TABLE2_DIAGNOSTIC_RUNS = 62


def _parse_gain(text):
    key, sep, value = text.partition("=")
    if not sep or not key:
        raise ParameterError(f"--gain {text!r}: expected NAME=VALUE, e.g. k1=30")
    try:
        v = float(value)
    except ValueError:
        raise ParameterError(f"--gain {text!r}: {value!r} is not a number") from None
    d = out = {}
    *path, last = key.split(".")
    for part in path:
        d = d.setdefault(part, {})
    d[last] = v
    return out


def _merge(a, b):
    for k, v in b.items():
        a[k] = _merge(a.get(k, {}), v) if isinstance(v, dict) else v
    return a


def _setup(args):
    """Config, gains and sensor from --params ([controller], [sensor] tables) and --gain."""
    from eha_analysis.simulation.controllers import controller_gains
    from eha_analysis.simulation.sensors import SensorParams

    cfg, extra = load_config(args.params, extra_tables=("controller", "sensor"))
    cfg = with_substeps(cfg, args)
    overrides = dict(extra.get("controller", {}))
    for g in getattr(args, "gain", None) or ():
        overrides = _merge(overrides, _parse_gain(g))
    gains = controller_gains(args.controller, overrides)
    sensor = SensorParams.from_table(extra.get("sensor"))
    return cfg, gains, sensor


def add_commands(sub):
    p = sub.add_parser("simulate", help="run one closed-loop simulation",
                       description="Run the paper scenario (30 s, 1 kHz sampled data) with one "
                                   "controller through python-control and print the section "
                                   "3.2 metrics of the tracking error z1 = x1 - x1d: ||e||_max "
                                   "[m], ||e||_1 [m s] (and mm s), ||e||_s = |z1(t_f)| [m], and "
                                   "e_F = max |z1| over the last 2 s [m].")
    p.add_argument("--controller", type=controller_option, default="C1-high",
                   metavar="NAME", help=CONTROLLER_HELP + "; default C1-high; C2-plain is C2 "
                                        "without its robust terms")
    add_params_option(p)
    p.add_argument("--gain", action="append", metavar="NAME=VALUE", help=GAINS_HELP)
    add_substeps_option(p)
    p.add_argument("--w-max", type=float, default=None, metavar="W",
                   help="motor speed limit [rad/s], a finite number > 0 (default: none, as in "
                        "the paper)")
    p.add_argument("--torque-max", type=float, default=None, metavar="T",
                   help="motor peak torque [N m] enforced in the loop: the pump reaches only "
                        "the speed this torque can accelerate against the rotor inertia, the "
                        "viscous loss 5e-5 N m s/rad and the pump's torque (eta_mech 0.9; "
                        "default: none, as in the paper)")
    p.add_argument("--rotor-inertia", type=float, default=2.0e-4, metavar="J",
                   help="rotor inertia of motor and pump [kg m^2] for --torque-max (default "
                        "2e-4, a 1 kW servo motor)")
    add_duration_option(p, "each run")
    p.add_argument("--out", metavar="FILE.nc", default=None,
                   help="save the run (all signals, truth, estimates, metadata) as netCDF-4 "
                        "(needs the 'netcdf' extra)")
    add_engine_option(p)
    p.add_argument("--json", action="store_true", help="print the metrics as JSON")
    add_step_timeout_option(p)
    add_yes_large_option(p)
    p.set_defaults(func=cmd_simulate)

    p = sub.add_parser("table2", help="all five controllers beside the paper's Table 2, "
                                      "with a verdict per cell",
                       description="Run C1-high, C1-low, C2, C4 and C5 on the paper scenario "
                                   "and print our metrics beside Table 2 with the ratio "
                                   "ours/paper and a verdict per cell: matches (within 1.25x; "
                                   "||e||_s over its whole spread under the perturbations), "
                                   "explained (one named change of one assumption brings every "
                                   "cell of the row within 1.25x together), partly explained "
                                   "(a change not fitted to this cell brings it within 1.25x "
                                   "but leaves another outside; a change fitted to a cell is "
                                   "a lead for it, not evidence), inconclusive (||e||_s only: its spread straddles "
                                   "1.25x) or open. The paper's ||e||_1 column is read as mm*s. "
                                   "The rankings the paper claims hold only under every "
                                   "perturbation (a one-sample time shift either way, sensor "
                                   "noise with two seeds). Also printed: max |z1| and the "
                                   "pump-speed range before the move (on our reading of the "
                                   "scenario and on the literal one, disturbances from t = 0) "
                                   "and the pump speed's oscillation in the retraction. The "
                                   f"diagnostic runs (about {TABLE2_DIAGNOSTIC_RUNS} of 30 s) "
                                   "use the fast engine. --explain prints the evidence of every "
                                   "cell and C2 with and without its robust terms (C2-plain).")
    add_params_option(p)
    add_duration_option(p, "each run")
    p.add_argument("--explain", action="store_true",
                   help="print the evidence behind every cell's verdict and the C2 variants")
    p.add_argument("--controller", type=controller_option, action="append", metavar="SPEC",
                   help="also run a user controller (package.module:NAME, path/file.py:NAME "
                        "or an entry point of eha_analysis.controllers; default gains) and "
                        "print its row below the paper's, without paper value or verdict "
                        "(repeatable)")
    p.add_argument("--out", metavar="DIR", default=None,
                   help="also write table2.json and each run as DIR/run_<controller>.nc "
                        "(needs the 'netcdf' extra)")
    add_engine_option(p)
    p.add_argument("--json", action="store_true",
                   help="print {'rows': [...], 'cells': [...], ...} as JSON")
    add_step_timeout_option(p)
    add_yes_large_option(p)
    p.set_defaults(func=cmd_table2)

    p = sub.add_parser("figures", help="replicas of the paper's Figures 3-8",
                       description="Run the five controllers on the paper scenario and write "
                                   "Figures 3-8 (reference; tracking errors; pump speeds with "
                                   "the shock at 20 s; x4, x5 and their estimation errors; "
                                   "diaphragm position and velocity; V1 and V2) as SVG and PNG.")
    add_params_option(p)
    p.add_argument("--out", metavar="DIR", required=True, help="output directory")
    add_duration_option(p, "each run")
    add_engine_option(p)
    add_yes_large_option(p)
    p.set_defaults(func=cmd_figures)


def _metrics_out(name, m, extra=()):
    """The metrics of :func:`eha_analysis.simulation.results.tracking_metrics` and ``extra``."""
    return {"controller": name, **m, **dict(extra)}


def cmd_simulate(args):
    from eha_analysis.simulation.controllers import controller_name
    from eha_analysis.simulation.run import simulator

    if args.out is not None:  # before the run: it must not end in an error
        extras.require("netcdf", "simulate --out")
        check_output(args.out, "file")

    simulate = simulator(args.engine)
    cfg, gains, sensor = _setup(args)
    if args.out and not args.out.endswith(".nc"):
        raise ParameterError(f"--out {args.out}: the run file must end in .nc (netCDF-4)")
    check_w_max(args.w_max, "--w-max")  # the API's rule (core.validate)
    torque = None
    if args.torque_max is not None:
        from eha_analysis.simulation.controllers import TorqueLimit

        for opt, v in (("--torque-max", args.torque_max),
                       ("--rotor-inertia", args.rotor_inertia)):
            if not math.isfinite(v) or v <= 0:
                raise ParameterError(f"{opt} {v!r}: must be a finite number > 0")
        torque = TorqueLimit(T_peak=args.torque_max, J=args.rotor_inertia, B_v=5.0e-5)
    check_work(args, cfg, f"simulate {args.controller}", args.duration, engine=args.engine)
    name = controller_name(args.controller)  # a user controller's own name
    res = simulate(cfg, name, gains=gains, sensor=sensor, w_max=args.w_max,
                   duration=args.duration, torque_limit=torque)
    m = res.metrics()
    if args.out:
        res.save(args.out)
    motor = res.motor_summary()
    from eha_analysis.analysis.ingress import chamber_pressures

    press = chamber_pressures(res).to_dict()
    out = _metrics_out(name, m, {"engine": res.engine,
                                 "wall_time_s": res.wall_time_s,
                                 "parameter_digest": cfg.digest(),
                                 "out": args.out, "run_class": res.run_class().to_dict(),
                                 "motor": motor, "pressures": press})
    if args.json:
        print_json(out)
    else:
        print(f"{name}: ||e||_max = {m['e_max_m']:.3e} m, ||e||_1 = "
              f"{m['e_1_m_s']:.3e} m*s ({m['e_1_mm_s']:.4g} mm*s), ||e||_s = {m['e_s_m']:.3e} m, "
              f"e_F = {m['e_F_m']:.3e} m  [{res.wall_time_s:.3g} s wall, {res.engine}]"
              + (f"; saved {args.out}" if args.out else ""))
        if motor["class"] == "stable":
            print(f"  {motor['class']}: energy {motor['energy_J']:.4g} J per cycle, peak power "
                  f"{motor['peak_mechanical_W']:.3g} W mechanical, "
                  f"{motor['peak_electrical_W']:.3g} W electrical, torque "
                  f"{motor['torque_rms_Nm']:.3g} N m RMS, {motor['torque_peak_Nm']:.3g} N m "
                  f"peak ({motor['motor_verdict']} of the default 1 kW servo motor)")
        else:
            print(f"  {motor['class']}: {'; '.join(motor['class_reasons'])} (no motor figures: "
                  f"{motor['note']})")
        worst = press["worst_below_sea_Pa"]
        print(f"  chambers: lowest {press['lowest_Pa'] / 1e6:.4g} MPa absolute, "
              + (f"{worst / 1e3:.3g} kPa below" if worst > 0 else f"{-worst / 1e3:.3g} kPa above")
              + f" the sea ({press['ingress']}); {press['air']}")
    return 0


def cmd_table2(args):
    from eha_analysis.analysis import table2 as comparison
    from eha_analysis.simulation.run import simulator

    if args.out is not None:  # before the runs: they must not end in an error
        extras.require("netcdf", "table2 --out")
        check_output(args.out, "dir", names=["table2.json"] + [f"run_{n}.nc" for n in
                                                               comparison.CONTROLLERS])
    cfg, _ = load_config(args.params)
    check_work(args, cfg, "table2", args.duration, runs=5, engine=args.engine, kept=5,
               extra=[(TABLE2_DIAGNOSTIC_RUNS, args.duration, "fast")])
    run = simulator(args.engine)
    runs = comparison.run_all(cfg, duration=args.duration, run=run)
    a = comparison.assess(cfg, runs)
    extra = comparison.run_extra(cfg, args.controller or (), duration=args.duration, run=run)
    a.extra = comparison.extra_rows(cfg, extra)
    doc = {**a.to_dict(), "parameter_digest": cfg.digest(), "engine": args.engine,
           "note": "paper e_1 read as mm*s; e_1_m_s = printed value * 1e-3"}
    if args.out:
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        for name, r in {**runs, **extra}.items():
            r.save(out / f"run_{name}.nc")
        write_json(out / "table2.json", doc)
    if args.json:
        print_json(doc)
        return 0
    print(comparison.format_table(a))
    print()
    print(comparison.format_ranking(a.ranking))
    if args.explain:
        print()
        print(comparison.format_variants(a))
        print("\nEvidence per cell:")
        for c in a.cells:
            print(f"- [{c.verdict}] {plain_text(c.text)}")
    return 0


def cmd_figures(args):
    from eha_analysis.analysis import table2 as comparison
    from eha_analysis.figures.paper import write_figures
    from eha_analysis.simulation.run import simulator

    check_output(args.out, "dir")  # before the runs: they must not end in an error
    cfg, _ = load_config(args.params)
    check_work(args, cfg, "figures", args.duration, runs=5, engine=args.engine, kept=5)
    runs = comparison.run_all(cfg, duration=args.duration, run=simulator(args.engine))
    paths = write_figures(runs, args.out)
    if args.json:
        print_json({"figures": {stem: [str(p) for p in ps] for stem, ps in paths.items()},
                    "engine": args.engine, "parameter_digest": cfg.digest()})
        return 0
    for stem, ps in paths.items():
        print(f"{stem}: {', '.join(str(p) for p in ps)}")
    return 0
