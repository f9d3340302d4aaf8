"""Calibration command: ``calibrate`` (least-squares fit of unknown parameters)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from eha_analysis.cli import (
    add_executor_options,
    add_params_option,
    add_step_timeout_option,
    executor_from,
    print_json,
)
from eha_analysis.cli.foundation import add_yes_large_option, check_work
from eha_analysis.core.params import load_config
from eha_analysis.infra.errors import ParameterError
from eha_analysis.infra.files import check_output, write_json

DESCRIPTION = """\
Fit unknown parameters to the paper's Table 2 or to a measured series with
scipy.optimize.least_squares (trust-region reflective, bounded) on the fast
engine; the columns of the finite-difference Jacobian run in parallel (local
processes, or a Dask cluster with --dask-scheduler).

Parameters (--fit KEY=LO:HI, repeatable; LO < HI in the parameter's unit):
KEY is a dotted path into the parameter set: plant.D_p [m^3/rad] (a bare
plant field such as D_p means plant.D_p), plant.G_v [m^3/(s Pa)],
scenario.load.amplitude [N], mismatch.beta_e_factor [-], ...; for a measured
series also controller.<gain> of its controller (C4: kP, ki, kd; C5: r, h0,
delta, omega_o, omega_c; C1/C2: k1, k2, k3, eps2, eps3, observer.alpha1, ...).
A parameter whose bounds are both > 0 is fitted in log10 space, otherwise
linearly. The start is the value in --params, clipped into the bounds (the
output says so).

Targets:
  --target table2 (default): the paper's Table 2 cells CONTROLLER.e_max [m],
      .e_1 [m s] (the paper's column read as mm s) and .e_s [m]; residual per
      cell = weight * ln(ours/paper). --cells picks cells (default all 15),
      --weight CELL=W weighs one; only the controllers of the chosen cells
      run, for --duration T seconds (default the whole scenario).
  --data FILE (CSV or netCDF .nc): a column 'time' [s] (strictly increasing,
      within the scenario) and any of x1 [m], x2 [m/s], P1 [Pa], P2 [Pa],
      w [rad/s]. With --controller C the scenario runs closed loop with that
      controller (paper gains) over the data's span; with --input w the plant
      alone is driven by the measured pump speed held over each sample (open
      loop; the series must start at 0 s). Simulated signals are interpolated
      at the measured times; residual = (sim - meas)/scale per signal and
      sample, scale = RMS of the measured signal about its mean unless
      --sigma SIGNAL=S gives it [signal unit]. --signals picks the compared
      signals (default all present except the driving input).

A [calibrate] table in the --params file may hold the same settings (fit =
{D_p = [1e-8, 1e-5]}, target, cells, weights, data (relative to the file),
controller, input, signals, sigma, max_evals, duration, note); an option given
on the command line replaces the table's key.

Output: a verdict line, then each fitted value with an approximate 95 %
confidence interval (cov = s^2 (J^T J)^-1 in the fitted coordinates, s^2 =
SSR/(m - n); a log10 interval is asymmetric; not available if m <= n or J^T J
is singular, and the reason is given), the residual table (target, reference,
start, fitted, residual), the correlation of the fitted parameters, cost (0.5
sum r^2) before and after, the number of runs and the wall time. --json
prints the same as JSON; --out DIR writes calibration.json and a figure (SVG
and PNG); --preset-out FILE.toml writes a parameter file for --params with
the fitted values and a [calibration] table describing the fit.

A fitted value that ends at a bound is not identified: the result is printed,
the exit code is 1 with one line naming the parameter, and no preset is written
(--preset-at-bound writes it anyway). The measured series' columns are checked
against the plant first (x1 inside the stroke in m, pressures in Pa about the
sea pressure and within the relief setting, ...): a column in mm or bar is
refused in one line naming the likely unit.
"""


def add_commands(sub):
    p = sub.add_parser("calibrate", help="fit unknown parameters to Table 2 or a measured "
                                         "series (least squares, confidence intervals)",
                       description=DESCRIPTION,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    add_params_option(p)
    p.add_argument("--fit", action="append", metavar="KEY=LO:HI",
                   help="a parameter to fit and its bounds in its unit, e.g. "
                        "plant.D_p=1e-8:1e-5 (repeatable)")
    p.add_argument("--target", choices=("table2", "data"), default=None,
                   help="table2 (default) or data (implied by --data)")
    p.add_argument("--cells", metavar="CELLS", default=None,
                   help="Table 2 cells, comma-separated CONTROLLER.e_max|e_1|e_s, e.g. "
                        "C4.e_max,C4.e_1 (default: all 15)")
    p.add_argument("--weight", action="append", metavar="CELL=W",
                   help="weight of one cell's residual, e.g. C4.e_s=0.5 (default 1; repeatable)")
    p.add_argument("--data", metavar="FILE", default=None,
                   help="measured series, CSV or netCDF (.nc): time [s] and any of x1 [m], "
                        "x2 [m/s], P1 [Pa], P2 [Pa], w [rad/s] (needs the 'netcdf' extra)")
    p.add_argument("--controller", default=None, metavar="C",
                   help="the controller that ran the measured series (C1-high, C1-low, C2, "
                        "C2-plain, C4, C5; paper gains)")
    p.add_argument("--input", default=None, metavar="w",
                   help="drive the plant open loop with this measured signal instead (only w)")
    p.add_argument("--signals", default=None, metavar="LIST",
                   help="compared signals, e.g. x1,P1 (default: all present except the input)")
    p.add_argument("--sigma", action="append", metavar="SIGNAL=S",
                   help="scale of one signal's residual in its unit, e.g. x1=1e-6 (default: "
                        "RMS of the measured signal about its mean; repeatable)")
    p.add_argument("--max-evals", type=int, default=None, metavar="N",
                   help="optimizer evaluations (least_squares max_nfev; each is followed by a "
                        "Jacobian of one run per parameter; default 30)")
    p.add_argument("--duration", type=float, default=None, metavar="T",
                   help="Table 2 only: simulate the first T seconds [s] (default: the whole "
                        "scenario)")
    add_executor_options(p)
    add_step_timeout_option(p)
    add_yes_large_option(p)
    p.add_argument("--out", metavar="DIR", default=None,
                   help="write DIR/calibration.json and the figure (SVG and PNG)")
    p.add_argument("--preset-out", metavar="FILE.toml", default=None,
                   help="write the fitted parameter set as a TOML file for --params, with a "
                        "[calibration] table (targets, note, fitted values and intervals)")
    p.add_argument("--preset-at-bound", action="store_true",
                   help="write --preset-out even when a fitted value ended at a bound (not "
                        "identified; by default no preset is written and the exit code is 1)")
    p.add_argument("--note", default=None, metavar="TEXT",
                   help="text for the preset's [calibration] note (why these targets); the "
                        "measured numbers are appended")
    p.add_argument("--json", action="store_true", help="print the result as one JSON object")
    p.set_defaults(func=cmd_calibrate)


def _pairs(items, option):
    """``["a=1", "b=2"]`` -> {"a": 1.0, "b": 2.0}; errors name the option."""
    if not items:
        return None
    out = {}
    for text in items:
        key, sep, value = text.partition("=")
        if not sep or not key.strip():
            raise ParameterError(f"{option} {text!r}: expected NAME=VALUE")
        try:
            out[key.strip()] = float(value)
        except ValueError:
            raise ParameterError(f"{option} {text!r}: {value!r} is not a number") from None
    return out


def _split(text):
    """``"a, b"`` -> ("a", "b"); None stays None."""
    return None if text is None else tuple(x.strip() for x in text.split(",") if x.strip())


def _options(args) -> dict:
    """The settings given on the command line (None = not given)."""
    from eha_analysis.analysis.calibration import parse_fit

    return {"fit": tuple(parse_fit(f) for f in args.fit) if args.fit else None,
            "target": args.target, "cells": _split(args.cells),
            "weights": _pairs(args.weight, "--weight"), "data": args.data,
            "controller": args.controller, "input": args.input,
            "signals": _split(args.signals), "sigma": _pairs(args.sigma, "--sigma"),
            "max_evals": args.max_evals, "duration": args.duration, "note": args.note}


def _check_size(args, problem, settings):
    """The fit's work before it starts (:func:`eha_analysis.cli.foundation.check_work`): at
    most ``max_evals`` evaluations, each followed by a Jacobian of one evaluation per fitted
    parameter; an evaluation is a run per Table 2 controller, or one run of the series."""
    from eha_analysis.analysis import calibration as cal

    t = problem.target
    evals = (settings.max_evals or cal.DEFAULT_MAX_EVALS) * (1 + problem.n)
    if t.kind == "table2":
        runs, duration = evals * len(t.controllers), t.duration
    else:
        runs, duration = evals, min(float(t.time[-1] - t.time[0]),
                                    problem.base.simulation.duration)
    check_work(args, problem.base, "calibrate", max(duration or problem.base.simulation.duration,
                                                  problem.base.simulation.dt), runs=runs)


def cmd_calibrate(args):
    from eha_analysis.analysis import calibration as cal
    from eha_analysis.figures import studies as study_figures

    if args.out is not None:  # before any work: a long run should not end in an error
        check_output(args.out, "dir", names=("calibration.json",))
    if args.preset_out is not None:
        cal.check_preset_path(args.preset_out)
    cfg, extra = load_config(args.params, extra_tables=("calibrate",))
    base_dir = Path(args.params).parent if args.params and Path(args.params).exists() else None
    settings = cal.resolve_settings(extra.get("calibrate"), _options(args), base_dir)
    if settings.data is not None:  # a measured series is read with pandas or xarray
        from eha_analysis.cli import extras

        extras.require("netcdf", "calibrate --data")
    problem = cal.build_problem(settings, cfg)
    _check_size(args, problem, settings)
    command = cal.command_line(settings, args.params)
    executor = executor_from(args)
    try:
        if hasattr(executor, "start"):  # workers up (engine loaded) before the bar starts
            executor.start()
        result = cal.calibrate(problem, executor=executor, max_evals=settings.max_evals,
                               settings={**settings.to_dict(), "params": args.params,
                                         "command": command})
    finally:
        executor.close()
    doc = result.to_dict()
    preset = args.preset_out and (result.identified or args.preset_at_bound)
    try:
        if args.out:
            out = Path(args.out)
            doc["files"] = study_figures.write_calibration_figure(result, out) + [str(out / "calibration.json")]
            write_json(out / "calibration.json", doc)
        if preset:
            cal.write_preset(args.preset_out, result, settings.note, command)
            doc.setdefault("files", []).append(args.preset_out)
    except OSError as exc:
        raise ParameterError(f"cannot write {exc.filename or 'the output'}: "
                             f"{exc.strerror or exc}") from None
    if args.json:
        print_json(doc)
    else:
        print(cal.format_text(result))
        for f in doc.get("files", []):
            print(f"wrote {f}")
    if not result.identified:  # the result is shown, but it is no calibration
        kept = (f"; --preset-out {args.preset_out} not written (--preset-at-bound writes it)"
                if args.preset_out and not preset else "")
        print(f"error: calibrate: {result.not_identified_text()}{kept}", file=sys.stderr)
        return 1
    return 0
