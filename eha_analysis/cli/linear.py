"""Linear-analysis commands: ``linearize``, ``margins``, ``observer-poles``, ``sensitivity``.

Numeric options are read as text and converted here, so a bad value gives the
one-line ``error: --option 'value': ...`` (exit 2) of every other input error.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

from eha_analysis.cli import (
    add_engine_option,
    add_executor_options,
    add_params_option,
    add_step_timeout_option,
    executor_from,
    print_json,
)
from eha_analysis.cli.foundation import add_yes_large_option, check_work
from eha_analysis.core.params import load_config
from eha_analysis.infra.errors import ParameterError
from eha_analysis.infra.files import check_output, to_jsonable, write_json
from eha_analysis.infra.plotting import save_figure


def _num(text, option, positive=False, allow_none=False):
    if text is None and allow_none:
        return None
    try:
        v = float(text)
    except (TypeError, ValueError):
        raise ParameterError(f"{option} {text!r}: not a number") from None
    if not math.isfinite(v) or (positive and v <= 0):
        what = "a finite number > 0" if positive else "a finite number"
        raise ParameterError(f"{option} {text!r}: must be {what}")
    return v


def _sweep_plan(args, what, unit):
    """The ``plan`` of a sweep (:func:`eha_analysis.infra.budget.plan_sweep`): its estimate
    from a measured item, refused beyond the time cap without --yes-large, printed when long."""
    from eha_analysis.infra import budget

    def say(line):
        if not args.quiet:  # the plan is progress: --quiet leaves it out
            print(line, file=sys.stderr, flush=True)

    def plan(each_s, n):
        budget.plan_sweep(what, n, each_s, unit, getattr(args, "yes_large", False), log=say)

    return plan


def _list(text, option, positive=False):
    from eha_analysis.analysis.sensitivity import parse_values

    vals = parse_values(text, option)
    if positive and any(v <= 0 for v in vals):
        raise ParameterError(f"{option} {text!r}: every value must be > 0")
    return vals


def _names(text, option, allowed):
    names = [n.strip() for n in str(text).split(",") if n.strip()]
    if not names:
        raise ParameterError(f"{option} {text!r}: empty (allowed: {', '.join(allowed)})")
    for n in names:
        if n not in allowed:
            raise ParameterError(f"{option} {n!r}: unknown (allowed: {', '.join(allowed)})")
    return names


def _write_json(out_dir, name, obj):
    return str(write_json(Path(out_dir) / name, obj))


def _c(z):
    z = complex(z)
    if abs(z.imag) < 1e-12 * max(1.0, abs(z)):
        return f"{z.real:.6g}"
    return f"{z.real:.6g}{z.imag:+.6g}j"


def add_commands(sub):
    p = sub.add_parser(
        "linearize", help="transfer function w -> x1 at one operating point",
        description="Symbolic linearization (sympy Jacobians of the model equations) at rest at "
                    "--position, holding --force. 'control' is eq. (6) (gamma an input, leakage "
                    "left out); 'full' is the 5-state simulation plant with the valve branch of "
                    "--direction (extend: rod side tied, retract: head side tied). Prints the "
                    "w -> x1 transfer function (num/den in descending powers of s, den monic), "
                    "poles, zeros, gain, hydraulic natural frequency and damping.")
    add_params_option(p)
    p.add_argument("--position", required=True, metavar="X", help="piston position x1 [m]")
    p.add_argument("--direction", default="extend", metavar="D",
                   help="extend | retract (valve / gamma branch; default extend)")
    p.add_argument("--model", default="control", metavar="M",
                   help="control | full (default control)")
    p.add_argument("--force", default="0", metavar="F",
                   help="load force held at the operating point [N] (default 0)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--out", metavar="DIR", default=None,
                   help="write Bode and stroke-study figures (SVG + PNG), JSON, and the "
                        "state space and transfer functions as linearization.json and "
                        "linearization.mat (MATLAB, scipy.io.savemat) here")
    p.set_defaults(func=cmd_linearize)

    p = sub.add_parser(
        "margins", help="loop gain, S, T and margins of C1/C2/C4",
        description="Linearize the sampled-data loop as implemented (ZOH plant, forward-Euler "
                    "ESOs, control law) at rest at each position holding --force, break it at "
                    "the plant input and report python-control's stability margins, the delay "
                    "margin, Ms, Mt and closed-loop stability.")
    add_params_option(p)
    p.add_argument("--controllers", default="C1-high,C2,C4", metavar="LIST",
                   help="comma-separated: C1-high, C1-low, C2, C4 (default C1-high,C2,C4)")
    p.add_argument("--positions", default="0.05,0.15,0.25", metavar="LIST",
                   help="comma-separated positions [m] (default 0.05,0.15,0.25)")
    p.add_argument("--force", default=None, metavar="F",
                   help="held load [N] (default the scenario's load amplitude, 200 N)")
    p.add_argument("--json", action="store_true", help="print {'rows': [...]} as JSON")
    p.add_argument("--out", metavar="DIR", default=None, help="write |L|, |S|, |T| figures")
    add_yes_large_option(p)
    p.set_defaults(func=cmd_margins)

    p = sub.add_parser(
        "observer-poles", help="ESO error poles, continuous and as implemented at 1 kHz",
        description="Error poles of the LESOs (eq. 10, sign corrected): continuous roots of "
                    "s^2 + (alpha1/eps1) s + alpha2/eps1^2 and the eigenvalues of the "
                    "forward-Euler update I + dt A at the sample time, with bandwidth and "
                    "noise amplification. --out writes pole sweeps, the discrete stability "
                    "region and the bandwidth/noise tradeoff; --tracking adds closed-loop runs "
                    "of C1-high over --eps-values.")
    add_params_option(p)
    p.add_argument("--alpha1", default="10.8", metavar="A1", help="alpha1 [-] (default 10.8)")
    p.add_argument("--alpha2", default="20.8", metavar="A2", help="alpha2 [-] (default 20.8)")
    p.add_argument("--eps", default="0.005", metavar="E", help="eps1 [s] (default 0.005)")
    p.add_argument("--dt", default=None, metavar="DT",
                   help="sample time [s] (default simulation.dt, 1 ms)")
    p.add_argument("--tracking", action="store_true",
                   help="also run C1-high with eps1 from --eps-values")
    p.add_argument("--eps-values", default="0.004,0.005,0.0075,0.01,0.02", metavar="LIST",
                   help="eps1 values for --tracking [s]")
    p.add_argument("--duration", default=None, metavar="T",
                   help="length of the --tracking runs [s] (default the full scenario)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--out", metavar="DIR", default=None, help="write figures and JSON here")
    add_yes_large_option(p)
    p.set_defaults(func=cmd_observer_poles)

    p = sub.add_parser(
        "sensitivity", help="sweep K_x, A_e, V_c0, P_s0/depth (or a tornado summary)",
        description="Sweep one plant parameter (any numeric [plant] key, or 'depth' in m, "
                    "mapped to P_s0) and report gamma's magnitude, the hydraulic natural "
                    "frequency and damping, and the Table 2 metrics of each controller. "
                    "--tornado varies K_x, A_e, V_c0 (x0.5, x2) and depth (0, 6000 m) one at "
                    "a time instead.")
    add_params_option(p)
    p.add_argument("--param", default=None, metavar="NAME", help="parameter to sweep")
    p.add_argument("--values", default=None, metavar="V1,V2,...",
                   help="comma-separated values in the parameter's unit")
    p.add_argument("--controller", default="C1-high", metavar="C",
                   help="controller(s), comma-separated (default C1-high); a user controller "
                        "as package.module:NAME, path/file.py:NAME or an entry point")
    p.add_argument("--duration", default=None, metavar="T",
                   help="shorten each closed-loop run to T seconds")
    p.add_argument("--position", default="0.15", metavar="X",
                   help="position of the gamma coefficients and the linear model [m]")
    p.add_argument("--no-runs", action="store_true",
                   help="skip the closed-loop runs (gamma and linear quantities only)")
    p.add_argument("--tornado", action="store_true", help="one-at-a-time tornado summary")
    p.add_argument("--metric", default="e_max_m", metavar="KEY",
                   help="tornado metric: e_max_m, e_1_m_s, e_1_mm_s, e_s_m, gamma_max_N_s")
    add_engine_option(p)
    add_executor_options(p)
    p.add_argument("--json", action="store_true", help="print the table as JSON")
    p.add_argument("--out", metavar="DIR", default=None, help="write the figure and JSON here")
    add_step_timeout_option(p)
    add_yes_large_option(p)
    p.set_defaults(func=cmd_sensitivity)


# ----------------------------------------------------------------------------- linearize


def cmd_linearize(args):
    if args.out is not None:  # before any work: it must not end in an error
        check_output(args.out, "dir")
    from eha_analysis.analysis import linear

    cfg, _ = load_config(args.params)
    position = linear.check_position(args.position, cfg.plant)
    direction = linear.check_direction(args.direction)
    model_name = linear.check_model(args.model)
    force = linear.check_force(_num(args.force, "--force"), cfg.plant, "--force")
    lm, out = linear.linearization_summary(cfg, position, direction, model_name, force)
    files = []
    if args.out:
        files = _linearize_figures(cfg, lm, args.out, force)
        files += _linearize_data(lm, out, args.out)  # JSON + MATLAB .mat
        out["files"] = files
    if args.json:
        print_json(to_jsonable(out))
        return 0
    print(f"{model_name} model at x1 = {position:g} m, {direction} "
          f"({out['valve_branch']} tied; valve rule: {out['valve_rule']}), load {force:g} N")
    print(f"  w -> x1 [{out['units']}]:  num = {_fmt(out['num'])}")
    print(f"                        den = {_fmt(out['den'])}")
    print(f"  poles [rad/s]: {', '.join(_c(p) for p in out['poles'])}")
    print(f"  zeros [rad/s]: {', '.join(_c(z) for z in out['zeros']) or '-'}")
    print(f"  gain = {out['gain']:.6g}, speed per pump speed = "
          f"{_opt(out['velocity_gain_m_rad'])} m/rad")
    print(f"  hydraulic mode: omega_n = {_opt(out['natural_frequency_rad_s'])} rad/s, "
          f"zeta = {_opt(out['damping'])}")
    cf = out["closed_form"]
    print(f"  eq. (6) closed form: K_h = alpha(x1) = {cf['hydraulic_stiffness_N_m']:.6g} N/m, "
          f"omega_h = {cf['natural_frequency_rad_s']:.6g} rad/s, zeta_h = {cf['damping']:.4g}, "
          f"d gamma/d xc' = {cf['gamma_coefficient_N_m']:.6g} N/m")
    for f in files:
        print(f"  wrote {f}")
    return 0


def _fmt(v):
    return "[" + ", ".join(f"{c:.6g}" for c in v) + "]"


def _opt(v, fmt=".6g"):
    return "-" if v is None else format(v, fmt)


def _state_space(lm) -> dict:
    """The linear model's matrices and signal names (SI units) as plain lists."""
    return {"A": lm.A.tolist(), "B": lm.B.tolist(), "C": lm.C.tolist(), "D": lm.D.tolist(),
            "states": list(lm.states), "inputs": list(lm.inputs), "outputs": list(lm.outputs),
            "state_units": list(lm.state_units), "input_units": list(lm.input_units),
            "output_units": list(lm.output_units)}


def _mat_tf(d) -> dict:
    return {"num": np.asarray(d["num"], float), "den": np.asarray(d["den"], float),
            "poles": np.asarray(d["poles"], complex), "zeros": np.asarray(d["zeros"], complex),
            "gain": float(d["gain"]), "units": d["units"]}


def _linearize_data(lm, out, out_dir) -> list:
    """linearization.json and linearization.mat (scipy.io.savemat, MATLAB 5 format) in
    ``out_dir``: the state space (A, B, C, D, signal names and units, SI) and the transfer
    functions w->x1, w->x3, F->x1 (num, den in descending powers of s, poles, zeros, gain),
    the operating point. Both written atomically (temporary file, fsync, rename).

    In MATLAB: ``L = load('linearization.mat'); sys = ss(L.A, L.B, L.C, L.D);
    G = tf(L.tf.w_x1.num, L.tf.w_x1.den)``.
    """
    import io

    import scipy.io

    from eha_analysis.infra.files import write_atomic

    ssd = _state_space(lm)
    doc = {**{k: v for k, v in out.items() if k != "files"}, "state_space": ssd}
    files = [_write_json(out_dir, "linearization.json", to_jsonable(doc))]
    tfs = {"w_x1": _mat_tf(out)}
    for key, d in out["transfer_functions"].items():
        tfs[key.replace("->", "_")] = _mat_tf(d)
    cells = {k: np.array(ssd[k], dtype=object) for k in ("states", "inputs", "outputs",
                                                         "state_units", "input_units",
                                                         "output_units")}
    mat = {"A": lm.A, "B": lm.B, "C": lm.C, "D": lm.D, **cells, "tf": tfs,
           "model": out["model"], "position_m": float(out["position_m"]),
           "direction": out["direction"], "force_N": float(out["force_N"]),
           "valve_branch": out["valve_branch"],
           "description": "eha-analysis linearize: dx/dt = A x + B u, y = C x + D u in SI "
                          "units (signal names and units in the cell arrays); tf.<in>_<out>: "
                          "num/den in descending powers of s"}
    buf = io.BytesIO()
    scipy.io.savemat(buf, mat, oned_as="row", do_compression=True)
    files.append(str(write_atomic(Path(out_dir) / "linearization.mat", buf.getvalue())))
    return files


def _linearize_figures(cfg, lm, out_dir, force):
    from eha_analysis.analysis import linear
    from eha_analysis.figures import linear as linear_figures

    files = []
    plant = cfg.plant
    curves = [linear.bode_curve(plant, lm.position, m, lm.op.direction, force)
              for m in linear.MODELS]
    files += save_figure(linear_figures.plot_bode_family(
        curves, rf"$w \to x_1$ at $x_1$ = {1e3 * lm.position:g} mm ({lm.op.direction})"),
        out_dir, "bode_w_x1")
    positions = np.linspace(0.0, plant.stroke, 7)
    fam = [linear.bode_curve(plant, float(x), m, lm.op.direction, force)
           for m in linear.MODELS for x in positions[1:-1]]
    files += save_figure(linear_figures.plot_bode_family(fam, r"$w \to x_1$ along the stroke"),
                                out_dir, "bode_w_x1_stroke")
    st = linear.stroke_study(plant, force=force)
    files += save_figure(linear_figures.plot_stroke(st), out_dir, "hydraulic_mode_vs_position")
    cf = linear.closed_form()
    files.append(_write_json(out_dir, "stroke_study.json",
                             {"rows": to_jsonable(st.rows), "closed_form_latex": cf.latex()}))
    return files


# ----------------------------------------------------------------------------- margins


def cmd_margins(args):
    if args.out is not None:  # before any work: it must not end in an error
        check_output(args.out, "dir")
    from eha_analysis.analysis import linear, margins
    from eha_analysis.figures import linear as linear_figures

    cfg, _ = load_config(args.params)
    ctrls = _names(args.controllers, "--controllers", ("C1-high", "C1-low", "C2", "C4"))
    positions = _list(args.positions, "--positions")
    for x in positions:
        linear.check_position(x, cfg.plant, "--positions")
    force = _num(args.force, "--force", allow_none=True)
    if force is not None:
        linear.check_force(force, cfg.plant, "--force")
    st = margins.loop_study(cfg, ctrls, positions, force,
                            plan=_sweep_plan(args, "margins", "loop"))
    rows = [to_jsonable(r) for r in st.rows]
    files = []
    if args.out:
        files = save_figure(linear_figures.plot_loops(st), args.out, "loop_gain_S_T")
        files.append(_write_json(args.out, "margins.json", {"rows": rows}))
    if args.json:
        print_json({"rows": rows, "files": files, "parameter_digest": cfg.digest()})
        return 0
    print(f"{'controller':<9} {'x1 [m]':>6} {'GM':>7} {'PM [deg]':>9} {'w_c [rad/s]':>11} "
          f"{'delay [ms]':>10} {'Ms':>6} {'Mt':>6} {'stable':>6}")
    for r in rows:
        gm = "inf" if r["gain_margin"] is None else f"{r['gain_margin']:.3g}"
        dm = "inf" if r["delay_margin_s"] is None else f"{1e3 * r['delay_margin_s']:.3g}"
        wc = "-" if r["gain_crossover_rad_s"] is None else f"{r['gain_crossover_rad_s']:.4g}"
        pm = "-" if r["phase_margin_deg"] is None else f"{r['phase_margin_deg']:.1f}"
        print(f"{r['controller']:<9} {r['position_m']:>6.3g} {gm:>7} {pm:>9} {wc:>11} "
              f"{dm:>10} {r['Ms']:>6.3g} {r['Mt']:>6.3g} {str(r['stable']):>6}")
    for f in files:
        print(f"wrote {f}")
    return 0


# ----------------------------------------------------------------------------- observer


def cmd_observer_poles(args):
    if args.out is not None:  # before any work: it must not end in an error
        check_output(args.out, "dir")
    from eha_analysis.analysis import observer_study as so
    from eha_analysis.figures import studies as study_figures
    from eha_analysis.simulation.observers import ESOGains

    cfg, _ = load_config(args.params)
    a1 = _num(args.alpha1, "--alpha1", positive=True)
    a2 = _num(args.alpha2, "--alpha2", positive=True)
    eps = _num(args.eps, "--eps", positive=True)
    dt = cfg.simulation.dt if args.dt is None else _num(args.dt, "--dt", positive=True)
    res = so.observer_poles(a1, a2, eps, dt)
    out = res.to_dict()
    tracking = None
    if args.tracking:
        eps_vals = _list(args.eps_values, "--eps-values", positive=True)
        for e in eps_vals:
            so.check_gains(a1, a2, e, None, names=("--alpha1", "--alpha2", "--eps-values",
                                                   "--dt"))
        duration = _num(args.duration, "--duration", positive=True, allow_none=True)
        tcfg = cfg if args.dt is None else cfg.with_overrides({"simulation": {"dt": dt}})
        check_work(args, tcfg, "observer-poles --tracking", duration, runs=len(eps_vals),
                   engine="python-control")
        tracking = so.tracking_tradeoff(cfg, eps_vals, "C1-high", duration, dt=dt)
        out["tracking"] = to_jsonable(tracking.rows)
    files = []
    if args.out:
        g = ESOGains(a1, a2, eps)
        sweeps = [so.pole_sweep(p, base=g, dt=dt) for p in ("alpha1", "alpha2", "eps1")]
        files += save_figure(study_figures.plot_pole_sweeps(sweeps, g), args.out, "observer_pole_sweeps")
        files += save_figure(study_figures.plot_stability_region(dt, g), args.out,
                             "observer_stability_region")
        files += save_figure(study_figures.plot_tradeoff(sweeps[2], tracking, g), args.out,
                             "observer_bandwidth_noise")
        files.append(_write_json(args.out, "observer_poles.json",
                                 {"gains": out, "eps1_sweep": to_jsonable(sweeps[2].rows)}))
        out["files"] = files
    if args.json:
        print_json(to_jsonable(out))
        return 0
    print(f"ESO alpha1 = {a1:g}, alpha2 = {a2:g}, eps1 = {eps:g} s: l1 = {res.l1:.6g} 1/s, "
          f"l2 = {res.l2:.6g} 1/s^2")
    print(f"  continuous poles [rad/s]: {', '.join(_c(p) for p in res.poles)} "
          f"({'stable' if res.stable_continuous else 'UNSTABLE'})")
    print(f"  discrete poles at dt = {dt:g} s: {', '.join(_c(z) for z in res.discrete_poles)}, "
          f"max |z| = {res.max_abs_z:.4g} ({'stable' if res.stable_discrete else 'UNSTABLE'})")
    if res.stable_discrete:
        print(f"  bandwidth: {res.bandwidth_rad_s:.4g} rad/s continuous, "
              f"{res.bandwidth_discrete_rad_s:.4g} rad/s implemented; noise gain of the "
              f"extended estimate {res.noise_gain_ext:.4g} 1/s")
    else:
        print(f"  bandwidth: {res.bandwidth_rad_s:.4g} rad/s continuous; the implemented "
              "observer is unstable, so it has no bandwidth and its noise grows without bound")
    if tracking:
        for r in tracking.rows:
            m = (f"e_max = {r['e_max_m']:.3e} m, e_1 = {r['e_1_mm_s']:.4g} mm s"
                 if "e_max_m" in r else r["error"])
            print(f"  eps1 = {r['eps1']:g} s (|z|max {r['max_abs_z']:.3f}): {m}")
    for f in files:
        print(f"  wrote {f}")
    return 0


# ----------------------------------------------------------------------------- sensitivity


def cmd_sensitivity(args):
    """The sweep's closed-loop runs go to local processes (or a Dask cluster)."""
    if args.out is not None:  # before any work: it must not end in an error
        check_output(args.out, "dir")
    executor = executor_from(args)
    try:
        return _sensitivity(args, executor)
    finally:
        executor.close()


def _sensitivity(args, executor):
    from eha_analysis.analysis import sensitivity as sv
    from eha_analysis.analysis.linear import check_position
    from eha_analysis.figures import studies as study_figures
    from eha_analysis.simulation import user
    from eha_analysis.simulation.controllers import CONTROLLERS, controller_name
    from eha_analysis.simulation.run import simulator

    cfg, _ = load_config(args.params)
    # user controllers (module:NAME, file.py:NAME, entry points) run under their own name
    given = [n.strip() for n in str(args.controller).split(",") if n.strip()]
    users = tuple(controller_name(n) for n in given if user.is_spec(n))
    ctrls = _names(",".join(controller_name(n) for n in given) or args.controller,
                   "--controller", CONTROLLERS + users)
    duration = _num(args.duration, "--duration", positive=True, allow_none=True)
    duration = None if duration is None else cfg.run_duration(duration, "--duration")
    position = check_position(args.position, cfg.plant)
    if args.tornado:
        if args.metric not in ("e_max_m", "e_1_m_s", "e_1_mm_s", "e_s_m", "gamma_max_N_s"):
            raise ParameterError(f"--metric {args.metric!r}: unknown (allowed: e_max_m, "
                                 f"e_1_m_s, e_1_mm_s, e_s_m, gamma_max_N_s)")
        if not args.no_runs:
            check_work(args, cfg, "sensitivity --tornado", duration,
                       runs=2 * len(sv.TORNADO_RANGES) + 1, engine=args.engine,
                       workers=executor.workers)
        res = sv.tornado(cfg, None, ctrls[0], args.metric, duration, position,
                         simulate=simulator(args.engine), executor=executor)
        d = to_jsonable(res.to_dict())
        files = []
        if args.out:
            files = save_figure(study_figures.plot_tornado(res), args.out, "tornado")
            files.append(_write_json(args.out, "tornado.json", d))
        if args.json:
            print_json({**d, "files": files})
            return 0
        k = res.metric
        print(f"tornado for {res.controller} ({k}; relative change at low / high end)")
        for e in d["entries"]:
            print(f"  {e['param']:<6} [{e['low']:.4g}, {e['high']:.4g}] {e['unit']:<4} "
                  f"{k}: {_pct(e[f'{k}_rel_low'])} / {_pct(e[f'{k}_rel_high'])}   "
                  f"gamma est.: {_pct(e['gamma_peak_estimate_N_s_rel_low'])} / "
                  f"{_pct(e['gamma_peak_estimate_N_s_rel_high'])}   omega_h: "
                  f"{_pct(e['wn_full_rad_s_rel_low'])} / {_pct(e['wn_full_rad_s_rel_high'])}")
        for f in files:
            print(f"wrote {f}")
        return 0
    if args.param is None:
        raise ParameterError("--param: required (a [plant] key or 'depth'), or use --tornado")
    sv.check_param(args.param)
    values = sv.parse_values(args.values, "--values")
    if not args.no_runs:
        check_work(args, cfg, f"sensitivity --param {args.param}", duration,
                   runs=len(values) * len(ctrls), engine=args.engine, workers=executor.workers)
    res = sv.sweep(cfg, args.param, values, ctrls, duration, position, run=not args.no_runs,
                   simulate=simulator(args.engine), executor=executor,
                   plan=_sweep_plan(args, f"sensitivity --param {args.param}: gamma and "
                                          "linear quantities", "value"))
    d = to_jsonable(res.to_dict())
    files = []
    if args.out:
        files = save_figure(study_figures.plot_sweep(res), args.out, f"sensitivity_{res.param}")
        files.append(_write_json(args.out, f"sensitivity_{res.param}.json", d))
    if args.json:
        print_json({**d, "files": files, "parameter_digest": cfg.digest()})
        return 0
    print(f"sweep of {res.param} [{res.unit}] at x1 = {position:g} m"
          + (f", runs of {duration:g} s" if duration else ""))
    head = f"{'value':>10} {'gamma coef':>11} {'gamma est':>10} {'omega_h':>8} {'zeta':>6}"
    for c in res.controllers:
        head += f" | {c + ' e_max':>14} {'e_1 [mm s]':>10} {'e_s':>9} {'max|gamma|':>10}"
    print(head)
    for r in d["rows"]:
        line = (f"{r['value']:>10.4g} {r['gamma_coef_extend_N_m']:>11.4g} "
                f"{r['gamma_peak_estimate_N_s']:>10.4g} {_opt(r['wn_full_rad_s'], '.4g'):>8} "
                f"{_opt(r['zeta_full'], '.3f'):>6}")
        for c in res.controllers:
            m = r["runs"].get(c, {})
            if "error" in m:
                line += f" | {'diverged':>14} {'':>10} {'':>9} {'':>10}"
            elif m:
                line += (f" | {m['e_max_m']:>14.4e} {m['e_1_mm_s']:>10.4g} {m['e_s_m']:>9.3e} "
                         f"{m['gamma_max_N_s']:>10.4g}")
        print(line)
    for f in files:
        print(f"wrote {f}")
    return 0


def _pct(v):
    return "   -   " if v is None else f"{100 * v:+7.2f}%"
