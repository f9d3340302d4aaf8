"""Theorem-check commands: ``theorem1`` (observer error bounds), ``theorem2`` (Lyapunov envelope).

Both run the paper scenario through :func:`eha_analysis.simulation.closedloop.simulate`
and call :mod:`eha_analysis.analysis.theorem1` and :mod:`~eha_analysis.analysis.theorem2`;
see those modules for the conventions
(error sign, g as the sample-rate derivative, the load jump as a new initial
condition, the units of V3).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

from eha_analysis.cli import (
    add_duration_option,
    add_engine_option,
    add_out_json_options,
    add_params_option,
    checked_config,
    print_json,
)
from eha_analysis.cli.foundation import add_yes_large_option, check_work
from eha_analysis.core.catalog import ESO_CONTROLLERS
from eha_analysis.infra.files import write_json


def _float_list(text):
    import argparse

    try:
        vals = tuple(float(v) for v in text.split(",") if v.strip())
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: expected comma-separated numbers") from None
    if not vals:
        raise argparse.ArgumentTypeError(f"{text!r}: expected at least one number")
    return vals


def add_commands(sub):
    p = sub.add_parser(
        "theorem1", help="check the observer error bounds of Theorem 1",
        description="Run the paper scenario and check Theorem 1 twice per ESO: as stated (the "
                    "observer in continuous time, on the run's plant re-integrated inside each "
                    "sample) and as implemented (the 1 kHz forward-Euler observer), each "
                    "segment's sup|e| (after the transient) against alpha1*eps1*M/alpha2 with "
                    "that segment's M, plus the rigorous bound of the implemented observer. The "
                    "disturbance onset, the load step and the shock are excluded to --settle "
                    "after their end (the event policy of Figure 6 and Theorem 2 too); each "
                    "segment restarts with the measured error.")
    p.add_argument("--controller", choices=ESO_CONTROLLERS, default="C1-high",
                   help="controller with the ESOs (paper gains; default C1-high)")
    p.add_argument("--alpha1", type=float, default=None, metavar="A1",
                   help="observer gain alpha1 [-] (default: the controller's, 10.8)")
    p.add_argument("--alpha2", type=float, default=None, metavar="A2",
                   help="observer gain alpha2 [-] (default 20.8)")
    p.add_argument("--eps", type=float, default=None, metavar="E",
                   help="observer parameter eps1 [s] (default 0.005)")
    add_params_option(p)
    add_duration_option(p, "the run")
    add_engine_option(p)
    p.add_argument("--settle", type=float, default=0.1, metavar="S",
                   help="exclude each event (disturbance onset, load step, shock) to S seconds "
                        "after its end [s] (default 0.1, the report's event policy)")
    p.add_argument("--study", action="store_true",
                   help="also run the gain study (grid of alpha1, alpha2, eps1; short runs)")
    p.add_argument("--study-duration", type=float, default=3.0, metavar="T",
                   help="length of each gain-study run [s] (default 3)")
    p.add_argument("--study-alpha1", type=_float_list, default=(6.0, 10.8, 16.0), metavar="LIST",
                   help="gain-study alpha1 values, comma-separated (default 6,10.8,16)")
    p.add_argument("--study-alpha2", type=_float_list, default=(10.0, 20.8, 50.0),
                   metavar="LIST", help="gain-study alpha2 values (default 10,20.8,50)")
    p.add_argument("--study-eps", type=_float_list, default=(0.005, 0.01, 0.02), metavar="LIST",
                   help="gain-study eps1 values [s] (default 0.005,0.01,0.02)")
    add_out_json_options(p, "the figures (SVG + PNG) and theorem1.json")
    add_yes_large_option(p)
    p.set_defaults(func=cmd_theorem1)

    p = sub.add_parser(
        "theorem2", help="check V3 against the Lyapunov envelope of Theorem 2",
        description="Run the paper scenario and compare V3 = (z1^2 + z2^2 + z3^2)/2 (SI "
                    "values: z1 in m, z2 in m/s, z3 in N) with exp(-2 lambda t) V3(0) + "
                    "eps/(2 lambda) (1 - exp(-2 lambda t)), lambda = min{k1, B_m/m_L + k2, k3}, "
                    "eps = eps2 + eps3.")
    p.add_argument("--controller", choices=ESO_CONTROLLERS, default="C1-high",
                   help="backstepping controller (paper gains; default C1-high)")
    add_params_option(p)
    add_duration_option(p, "the run")
    add_engine_option(p)
    add_out_json_options(p, "the figure (SVG + PNG) and theorem2.json")
    add_yes_large_option(p)
    p.set_defaults(func=cmd_theorem2)


def _write_json(outdir, name, obj):
    return str(write_json(Path(outdir) / name, obj))


def _check_options(args, cfg, obs):
    """theorem1's options: the observer gains inside the pole study's range, --settle and
    the gain study's values and duration, and the size of the runs."""
    import math

    from eha_analysis.analysis.observer_study import check_gains
    from eha_analysis.infra.errors import ParameterError

    check_gains(obs.alpha1, obs.alpha2, obs.eps1, cfg.simulation.dt)
    if not math.isfinite(args.settle) or args.settle < 0:
        raise ParameterError(f"--settle {args.settle!r}: must be a finite number >= 0 [s]")
    runs = [(1, args.duration)]
    if args.study:
        for a1 in args.study_alpha1:
            for a2 in args.study_alpha2:
                for e in args.study_eps:
                    check_gains(a1, a2, e, None, names=("--study-alpha1", "--study-alpha2",
                                                        "--study-eps", "--dt"))
        cfg.run_duration(args.study_duration, "--study-duration")
        runs.append((len(args.study_alpha1) * len(args.study_alpha2) * len(args.study_eps),
                     args.study_duration))
    check_work(args, cfg, f"theorem1 {args.controller}", args.duration, engine=args.engine,
               extra=[(n, d, args.engine) for n, d in runs[1:]])


def cmd_theorem1(args):
    cfg = checked_config(args)
    from eha_analysis.analysis import eso_error, theorem1
    from eha_analysis.figures import theorems as theorem_figures
    from eha_analysis.simulation.controllers import paper_gains
    from eha_analysis.simulation.observers import ESOGains

    base = paper_gains(args.controller)
    og = base.observer
    # validate the gains before any run (ParameterError -> one line, exit 2)
    obs = ESOGains(og.alpha1 if args.alpha1 is None else args.alpha1,
                   og.alpha2 if args.alpha2 is None else args.alpha2,
                   og.eps1 if args.eps is None else args.eps)
    _check_options(args, cfg, obs)
    gains = dataclasses.replace(base, observer=obs)
    rho = eso_error.discrete_spectral_radius(obs, cfg.simulation.dt)
    if rho >= 1.0:
        return _theorem1_analytic(args, obs, cfg.simulation.dt, rho)
    from eha_analysis.simulation.run import simulator

    simulate = simulator(args.engine)
    run = simulate(cfg, args.controller, gains=gains, duration=args.duration)
    res = theorem1.theorem1_check(run, settle=args.settle)
    out = res.to_dict()
    out["engine"] = run.engine
    out["duration_s"] = float(run.time[-1])
    out["parameter_digest"] = cfg.digest()
    study = None
    if args.study:
        study = theorem1.gain_study(cfg, args.controller, args.study_alpha1, args.study_alpha2,
                                    args.study_eps, duration=args.study_duration,
                                    runner=simulate, settle=args.settle)
        out["gain_study"] = study.to_dict()
    if args.out:
        figs = theorem_figures.plot_theorem1(res, args.out)
        figs += theorem_figures.plot_gain_study(study, args.out, cfg.simulation.dt,
                                         eps1s=args.study_eps)
        out["figures"] = figs
        out["json_file"] = _write_json(args.out, "theorem1.json", out)
    if args.json:
        print_json(out)
        return 0
    g = res.gains
    print(f"Theorem 1, {args.controller}: alpha1 = {g.alpha1:g}, alpha2 = {g.alpha2:g}, "
          f"eps1 = {g.eps1:g} s, dt = {res.dt:g} s")
    v = res.validity
    print(f"  gain alpha1*eps1/alpha2 = {res.gain_theorem1:.6g} s, ||h||_1 = "
          f"{res.gain_rigorous:.6g} s, discrete ||h_d||_1 = {res.gain_discrete:.6g} s "
          f"(rho path {res.gain_discrete_rho:.4g})")
    print(f"  formula valid bound: continuous {v['continuous_valid']} "
          f"({v['condition_continuous']}, zeta = {v['zeta']:.3f}); as implemented "
          f"{v['discrete_valid']} (dt*alpha1/eps1 = {v['dt_alpha1_over_eps1']:.3g})")
    eu = res.euler
    print(f"  eps1 = {eu['eps1_s']:g} s is {eu['stability_margin']:.3g}x the forward-Euler "
          f"observer's stability limit ({eu['eps1_stable_min_s']:.4g} s); the formula bounds "
          f"that observer only above {eu['eps1_sign_min_s']:.4g} s")
    print(f"  events excluded ({res.settle_s:g} s after each): "
          + ", ".join(f"{w} {a:g}-{b:g} s" for a, b, w in res.excluded))
    print(f"  {'observer':<6} {'seg':>3} {'from':>7} {'to':>7} {'reading':<10} {'M':>10} "
          f"{'bound':>10} {'measured':>10} {'at [s]':>9} {'meas/bnd':>8}  verdict")
    for o in res.observers:
        for i, sg in enumerate(o.segments):
            c = sg.continuous
            rows = ([("continuous", c["M"], c["bound"], c["measured"], c["measured_at_s"],
                      c["holds"])] if c else [])
            rows.append((f"{1 / res.dt:g} Hz", sg.M, sg.theorem1_bound, sg.measured,
                         sg.measured_at_s, sg.holds["theorem1"]))
            for label, M, b, m, at, ok in rows:
                print(f"  {o.name:<6} {i + 1:>3} {sg.start_s:>7.4g} {sg.end_s:>7.4g} {label:<10} "
                      f"{M:>10.4g} {b:>10.4g} {m:>10.4g} {at:>9.6g} {m / b:>8.4g}  "
                      f"{'holds' if ok else 'fails'}   [{o.unit_error}]")
        vd = o.verdicts
        th, im = vd.get("theorem"), vd["implementation"]
        if th is not None:
            print(f"  {o.name}: the theorem {'holds' if th['holds'] else 'fails'} (segment "
                  f"{th['segment'] + 1}: {th['measured']:.4g} against {th['bound']:.4g}, "
                  f"margin bound/measured {th['margin']:.6g}; halving the fine step moves "
                  f"sup|e| by {100 * th['halving_change']:.2g} %)")
        print(f"  {o.name}: the {1 / res.dt:g} Hz implementation "
              f"{'holds' if im['holds'] else 'fails'} against the formula (segment "
              f"{im['segment'] + 1}: {im['ratio']:.4g}x); its rigorous bound "
              f"{'holds' if im['holds_rigorous'] else 'fails'}")
        p = o.measured_parts
        print(f"  {'':<6} 1 kHz error = zero-input + g-driven + rho-driven: sup parts "
              f"{p['zero_input']:.3g} / {p['g']:.4g} / {p['rho']:.4g}")
    if args.out:
        print("  figures: " + ", ".join(out["figures"]))
    return 0


def _theorem1_analytic(args, obs, dt, rho):
    """Theorem 1's continuous-time answers when the 1 kHz observer cannot run (unstable)."""
    from eha_analysis.analysis import eso_error
    from eha_analysis.simulation.observers import error_poles

    v = eso_error.formula_validity(obs.alpha1, obs.alpha2, obs.eps1, dt)
    why = (f"the forward-Euler observer at dt = {dt:g} s is unstable (spectral radius of "
           f"I + dt A = {rho:.4g} >= 1; dt alpha1/eps1 = {v['dt_alpha1_over_eps1']:.3g})")
    out = {"controller": args.controller, "status": "analytic only",
           "gains": {"alpha1": obs.alpha1, "alpha2": obs.alpha2, "eps1": obs.eps1}, "dt_s": dt,
           "gain_theorem1": eso_error.theorem1_gain(obs),
           "gain_rigorous": eso_error.l1_norm_continuous(obs),
           "formula_is_valid_bound": bool(v["continuous_valid"]),
           "poles_continuous": [float(p.real) if abs(p.imag) < 1e-12 else p
                                for p in error_poles(obs)],
           "validity": v, "discrete_spectral_radius": rho,
           "skipped": {"run": why, "discrete_bound": why}}
    if args.json:
        print_json(out)
        return 0
    print(f"Theorem 1, {args.controller}: alpha1 = {obs.alpha1:g}, alpha2 = {obs.alpha2:g}, "
          f"eps1 = {obs.eps1:g} s (continuous-time answers only)")
    print(f"  gain alpha1*eps1/alpha2 = {out['gain_theorem1']:.6g} s, ||h||_1 of the continuous "
          f"error system = {out['gain_rigorous']:.6g} s (ratio "
          f"{v['l1_over_dc_continuous']:.4g})")
    print(f"  formula valid bound (continuous): {v['continuous_valid']} "
          f"({v['condition_continuous']}, zeta = {v['zeta']:.3f})")
    print(f"  skipped: the run and the discrete bound, because {why}")
    return 0


def cmd_theorem2(args):
    cfg = checked_config(args)
    from eha_analysis.analysis import theorem2
    from eha_analysis.figures import theorems as theorem_figures

    check_work(args, cfg, f"theorem2 {args.controller}", args.duration, engine=args.engine)
    from eha_analysis.simulation.run import simulator

    run = simulator(args.engine)(cfg, args.controller, duration=args.duration)
    res = theorem2.theorem2_check(run)
    out = res.to_dict()
    out["engine"] = run.engine
    out["duration_s"] = float(run.time[-1])
    out["parameter_digest"] = cfg.digest()
    if args.out:
        out["figures"] = theorem_figures.plot_theorem2(res, args.out)
        out["json_file"] = _write_json(args.out, "theorem2.json", out)
    if args.json:
        print_json(out)
        return 0
    print(f"Theorem 2, {args.controller}: lambda = {res.lam:g} 1/s, eps = {res.eps:g}, "
          f"V3(0) = {res.V3_0:.3g}, eps/(2 lambda) = {res.eps / (2 * res.lam):.3g}")
    print(f"  holds: {res.holds}; max violation V3 - envelope = {out['max_violation']:.4g} at "
          f"{out['max_violation_at_s']:g} s; violated {100 * out['violated_fraction']:.1f} % "
          f"of the time (first at {out['first_violation_s']})")
    alt = out["z3_over_mL"]
    print(f"  outside the load jump/shock: max violation {out['max_violation_outside_events']:.4g}"
          f", violated {100 * out['violated_fraction_outside_events']:.1f} %; with z3/m_L "
          f"instead of z3: holds {alt['holds']}, violated {100 * alt['violated_fraction']:.2f} %"
          f" (outside events {100 * alt['violated_fraction_outside_events']:.2f} %)")
    print(f"  max |z1| = {out['max_abs']['z1_m']:.3g} m, |z2| = {out['max_abs']['z2_m_s']:.3g} "
          f"m/s, |z3| = {out['max_abs']['z3_N']:.3g} N ({out['units']})")
    if args.out:
        print("  figures: " + ", ".join(out["figures"]))
    return 0
