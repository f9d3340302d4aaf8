"""The ``depth`` command: the actuator from the surface to full ocean depth."""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from eha_analysis.cli import add_executor_options, add_params_option, executor_from, print_json
from eha_analysis.cli.foundation import add_yes_large_option, check_work
from eha_analysis.core.catalog import ALL_CONTROLLERS
from eha_analysis.infra.errors import ParameterError

#: Tables of ``--params`` the command reads besides the plant's.
EXTRA_TABLES = ("environment", "oil", "compensator", "motor", "pump")


def add_commands(sub):
    p = sub.add_parser(
        "depth", help="deep-sea study: oil, compensator, controllers and motor against depth",
        description="Run the paper scenario at each depth with the deep-sea property models "
                    "on. Table 1 is taken to hold at the paper's design point: P_s0 = 4.5 MPa "
                    "absolute is the TEOS-10 sea pressure at about 436 m, where the oil model "
                    "is anchored to Table 1's beta_e = 0.70 GPa (the circuit's wall compliance "
                    "in series with the oil and its 0.1 % free air) and Table 1's friction and "
                    "leakages hold; that depth is added to the study. At each depth: TEOS-10 "
                    "sea pressure, the water temperature of a profile, beta_e per chamber at "
                    "its absolute pressure, the viscous terms scaled with the oil's viscosity, "
                    "the compensator's spring relaxing from the overpressure its oil budget "
                    "leaves after the dive, the motor's speed and torque limits in the loop. "
                    "Two controller policies: 'fixed' (the controllers keep Table 1's model: a "
                    "robustness question, with the beta-ratio range in which each loop works, "
                    "linear and simulated, mapped to depths) and 'scheduled' (the model's "
                    "beta_e and B_m from the oil at the depth, with the paper's 0.95 "
                    "mismatch). Every run is classified stable / limit cycle / saturated / "
                    "diverged; motor "
                    "demand (energy, power, torques against the ratings) is given for stable "
                    "runs only, a limit cycle or saturated run is reported with its evidence "
                    "and the single "
                    "change that makes it stable. Per run: the lowest chamber pressures "
                    "against the sea (ingress) and the oil's air-release pressure. Per depth: "
                    "the compensator's travel and overpressure margins from its own oil fill "
                    "(A_e x travel, not Table 1's V_c0). Fast engine, runs in parallel. "
                    "--params may hold [environment] (latitude, SA, profile), [oil], "
                    "[compensator], [motor] and [pump] tables besides the plant's.",
        epilog="examples:\n"
               "  eha-analysis depth --policy scheduled --json\n"
               "  eha-analysis depth --depths 0,440,1000,3000,6000,11000 "
               "--controllers C1-high,C2 --policy fixed\n"
               "  eha-analysis depth --params deep.toml --out results/depth",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--depths", default="0,1000,3000,6000,11000", metavar="LIST",
                   help="comma-separated depths [m], each in [0, 11000] m "
                        "(default 0,1000,3000,6000,11000)")
    p.add_argument("--controllers", default="C1-high,C2", metavar="LIST",
                   help="comma-separated controllers, of " + ", ".join(ALL_CONTROLLERS)
                        + " or user controllers (package.module:NAME, file.py:NAME; "
                          "default C1-high,C2)")
    p.add_argument("--temperature-profile", default=None, metavar="FILE",
                   help="CSV of depth [m], in-situ water temperature [C] per line (a header "
                        "line and '#' comments allowed), depths strictly increasing and "
                        "covering the study's depths; default: the typical open-ocean "
                        "profile of eha_analysis.core.environment")
    p.add_argument("--air-fraction", type=float, default=None, metavar="X",
                   help="free-air volume fraction of the oil at atmospheric pressure, in "
                        "[0, 0.2] [-] (default 0.001)")
    p.add_argument("--latitude", type=float, default=None, metavar="DEG",
                   help="latitude [deg] for TEOS-10's gravity, in [-90, 90] (default 30)")
    p.add_argument("--duration", type=float, default=None, metavar="T",
                   help="simulate only the first T seconds of each run [s] (default: the "
                        "whole 30 s scenario)")
    p.add_argument("--policy", default="fixed,scheduled", metavar="LIST",
                   help="controller policies, comma-separated: fixed (Table 1's model at every "
                        "depth), scheduled (the model from the oil at the depth); default both")
    p.add_argument("--no-boundary", action="store_true",
                   help="skip the beta-ratio boundary of the fixed policy (some 20 runs and "
                        "linearizations per controller)")
    p.add_argument("--no-variants", action="store_true",
                   help="skip the reruns with one assumption changed (free air instead of the "
                        "walls, 0.5 %% free air, an orifice-type valve; 12 runs per controller "
                        "and policy)")
    p.add_argument("--no-speed-limit", action="store_true",
                   help="do not apply the motor's speed and torque limits in the loop")
    add_params_option(p)
    add_yes_large_option(p)
    add_executor_options(p)
    p.add_argument("--out", metavar="DIR", default=None,
                   help="write depth.json and the figures depth_study and depth_beta_boundary "
                        "(.svg and .png) here")
    p.add_argument("--json", action="store_true", help="print the study as JSON")
    p.set_defaults(func=cmd_depth)


def parse_list(text, option, convert=str):
    """Comma-separated values of ``option`` (empty items rejected)."""
    parts = [s.strip() for s in str(text).split(",")]
    if not parts or any(not s for s in parts):
        raise ParameterError(f"{option} {text!r}: expected a comma-separated list with no "
                             f"empty items")
    out = []
    for s in parts:
        try:
            out.append(convert(s))
        except ValueError:
            raise ParameterError(f"{option} {text!r}: {s!r} is not a number (m)") from None
    return out


def read_profile(path):
    """(depths [m], temperatures [C]) from a two-column CSV (module ``--help``)."""
    from eha_analysis.core.params import read_text_file
    from eha_analysis.infra.files import DATA_MAX_BYTES

    text = read_text_file(path, "--temperature-profile", "a profile is a UTF-8 CSV of depth "
                          "[m] and temperature [C]", DATA_MAX_BYTES)
    depths, temps = [], []
    for n, line in enumerate(text.splitlines(), 1):
        line = line.split("#", 1)[0].strip()
        if not line:
            continue
        cells = [c.strip() for c in line.replace(";", ",").split(",")]
        if len(cells) != 2:
            raise ParameterError(f"--temperature-profile {path}: line {n}: expected two "
                                 f"columns, depth [m] and temperature [C], got {line!r}")
        try:
            d, t = float(cells[0]), float(cells[1])
        except ValueError:
            if not depths and not temps:  # a header line
                continue
            raise ParameterError(f"--temperature-profile {path}: line {n}: {line!r} is not "
                                 f"two numbers (depth [m], temperature [C])") from None
        if not (math.isfinite(d) and math.isfinite(t)):
            raise ParameterError(f"--temperature-profile {path}: line {n}: {line!r} is not "
                                 f"finite")
        depths.append(d)
        temps.append(t)
    if not depths:
        raise ParameterError(f"--temperature-profile {path}: no data lines")
    for a, b in zip(depths[:-1], depths[1:]):
        if not b > a:
            raise ParameterError(f"--temperature-profile {path}: depths must be strictly "
                                 f"increasing ({b:g} m follows {a:g} m)")
    return depths, temps


def _inputs(args):
    from eha_analysis.analysis import compensator as compmod
    from eha_analysis.analysis import depth as dmod
    from eha_analysis.simulation.energy import PumpParams, motor_from_dict
    from eha_analysis.core.environment import environment_from_dict
    from eha_analysis.core.oil import oil_from_dict
    from eha_analysis.core.params import load_config, merge_overrides

    depths = dmod.check_depths(parse_list(args.depths, "--depths", float))
    controllers = dmod.check_controllers(parse_list(args.controllers, "--controllers"))
    policies = dmod.check_policies(parse_list(args.policy, "--policy"))
    cfg, extra = load_config(args.params, extra_tables=EXTRA_TABLES)
    env_table = dict(extra.get("environment") or {})
    if args.latitude is not None:
        env_table["latitude"] = args.latitude
    if args.temperature_profile is not None:
        d, t = read_profile(args.temperature_profile)
        env_table["profile"] = {"depths": d, "temperatures": t,
                                "source": f"--temperature-profile {args.temperature_profile}"}
    env_table.setdefault("depth", 0.0)
    env = environment_from_dict(env_table)
    oil_table = dict(extra.get("oil") or {})
    if args.air_fraction is not None:
        oil_table["air_fraction"] = args.air_fraction
    oil = oil_from_dict(oil_table)
    params = compmod.compensator_params_from_dict(extra.get("compensator"))
    motor = motor_from_dict(extra.get("motor"))
    pump = merge_overrides(PumpParams(), extra.get("pump") or {}, "pump")
    duration = cfg.run_duration(args.duration, "--duration")
    compmod.check_params(cfg.plant, params)
    # before any run: one fast-engine run per policy, controller and depth (the design depth
    # included), the boundary's some 40 runs per controller
    boundary = "fixed" in policies and not args.no_boundary and not args.no_speed_limit
    runs = len(policies) * len(controllers) * (len(depths) + 1) \
        + (40 * len(controllers) if boundary else 0) \
        + (0 if args.no_variants else 12 * len(policies) * len(controllers))
    check_work(args, cfg, "depth", duration, runs=runs)
    if args.workers is not None and args.workers < 1:
        raise ParameterError(f"--workers {args.workers}: must be a whole number >= 1")
    return dict(cfg=cfg, depths=depths, controllers=controllers, env=env, oil=oil,
                params=params, motor=motor, pump=pump, duration=duration, policies=policies,
                boundary=boundary, variants=not args.no_variants)


def _f(v, fmt="{:.3g}", none="-"):
    return none if v is None else fmt.format(v)


def _text(study, summ):
    from eha_analysis.analysis.depth import variant_summary

    d = study.design
    print(f"depth study: {', '.join(study.controllers)} at "
          f"{', '.join(f'{z:g}' for z in study.depths_m)} m, policies "
          f"{', '.join(study.policies)} ({study.duration_s:g} s runs, {study.wall_s:.1f} s)")
    a = d.anchor
    print(f"design point: Table 1's P_s0 = {d.pressure_abs_Pa / 1e6:g} MPa (absolute) is the sea "
          f"at {d.depth_m:.1f} m, {d.temperature_K - 273.15:.2f} C; {a.note}")
    print("conclusions:")
    for pol, per in summ["policies"].items():
        for c, v in per.items():
            bad = {z: k for z, k in v["classes"].items() if k != "stable"}
            line = f"  {pol:9s} {c}: "
            line += "stable at every depth" if not bad else (
                "stable at " + (", ".join(z for z, k in v["classes"].items() if k == "stable")
                                or "no depth") + " m; "
                + "; ".join(f"{k} at {z} m ({study.run(c, float(z), pol).get('cause', '')})"
                            for z, k in bad.items()))
            print(line)
            if "boundary" in v:
                b = v["boundary"]
                bd = v["boundary_depths_m"]

                def rng(lo, hi):
                    lo_s = f"{max(lo):.3g}" if lo else "below the grid"
                    hi_s = f"{min(hi):.3g}" if hi else "beyond the grid"
                    return f"{lo_s} to {hi_s}"
                print(f"      oil models off, its runs work for beta_plant/beta_ctrl from "
                      f"{rng(b['sim_lower'], b['sim_upper'])} (its linearized loop at x1 = "
                      f"0.05/0.15/0.25 m from {rng(b['linear_lower'], b['linear_upper'])});"
                      f" the fixed model sees {bd['ratio_range'][0]:.3g}-"
                      f"{bd['ratio_range'][1]:.3g}"
                      f" over {bd['depths_m_range'][0]:g}-{bd['depths_m_range'][1]:g} m"
                      + ("".join(f"; crosses the simulated {k.split('_')[1]} limit at "
                                 + ", ".join(f"{z:.0f} m" for z in bd[k])
                                 for k in ("sim_lower", "sim_upper") if bd.get(k))))
            r = study.run(c, max(study.depths_m), pol)
            if r["status"] == "stable":
                n = r["run_class"]["reversals"]
                print(f"      at {max(study.depths_m):g} m: {n} speed reversal"
                      f"{'s' if n != 1 else ''} in {study.duration_s:g} s, RMS torque "
                      f"{r['torque_rms_Nm']:.3g} N m (continuous rating {study.motor.T_cont:g} "
                      f"N m), {r['energy_drawn_J']:.4g} J drawn per cycle, {r['motor_verdict']}")
    zmax = max(study.depths_m)
    rmax = study.depth_row(zmax)
    failing = [f"{r['depth_m']:g} m ({r['verdict']})" for r in study.depth_rows
               if r["verdict"] != "holds"]
    comp = "holds at every depth" if not failing else "fails at " + ", ".join(failing)
    print(f"  compensator ({1e3 * study.compensator['V_fill_m3']:.3g} L of oil in "
          f"{1e3 * study.params.travel:g} mm of travel, preload {study.params.dp_fill / 1e3:g} "
          f"kPa): {comp}; at {zmax:g} m the mission moves x_c "
          f"{1e3 * rmax['xc_mission_m']:.3g} mm, {1e3 * rmax['travel_left_m']:.3g} mm left, "
          f"{rmax['overpressure_Pa'] / 1e3:.3g} kPa over the sea (>= "
          f"{study.params.dp_min / 1e3:g} kPa)")
    stable = [r for r in study.run_rows if r["status"] == "stable" and r.get("pressures")]
    if stable:
        worst = max(stable, key=lambda r: r["pressures"]["worst_below_sea_Pa"])
        risk = sorted({r["depth_m"] for r in stable
                       if r["pressures"]["ingress"] == "ingress risk"})
        print(f"  chambers: the lowest falls {worst['pressures']['worst_below_sea_Pa'] / 1e3:.3g} "
              f"kPa below the sea ({worst['controller']} {worst['policy']} at "
              f"{worst['depth_m']:g} m); ingress risk (seal margin "
              f"{study.params.seal_margin / 1e3:g} kPa) at "
              + (", ".join(f"{z:g}" for z in risk) + " m" if risk else "no depth"))
    for v in study.variants:
        print(f"  variant {v['variant']}: {variant_summary(v)}")
    print(f"  {'depth m':>8} {'P MPa':>8} {'T C':>6} {'beta GPa':>9} {'ratio':>6} {'mu/mu*':>7} "
          f"{'wn rad/s':>9} {'x_c mm':>7} {'left mm':>8} {'dp kPa':>7}  compensator")
    for r in study.depth_rows:
        wn = "-" if r["wn_rad_s"] is None else f"{r['wn_rad_s']:.1f}"
        print(f"  {r['depth_m']:8.1f} {r['pressure_abs_Pa'] / 1e6:8.3f} "
              f"{r['water_temperature_C']:6.2f} {r['beta_rest_Pa'] / 1e9:9.3f} "
              f"{r['beta_ratio_fixed']:6.3f} {r['mu_ratio']:7.3g} {wn:>9} "
              f"{1e3 * r['xc_mission_m']:7.2f} {1e3 * r['travel_left_m']:8.2f} "
              f"{r['overpressure_Pa'] / 1e3:7.2f}  {r['verdict']}"
              + ("  (design point)" if r["design_point"] else ""))
    print(f"  {'policy':>9} {'controller':>10} {'depth m':>8} {'class':>12} {'e_max m':>9} "
          f"{'drawn J':>8} {'T_rms Nm':>9} {'T_pk Nm':>8} {'below sea kPa':>13}  motor / cause")
    for r in study.run_rows:
        pr = r.get("pressures") or {}
        tail = r.get("motor_verdict") if r["status"] == "stable" else r.get("cause", "")
        below = pr.get("worst_below_sea_Pa")
        print(f"  {r['policy']:>9} {r['controller']:>10} {r['depth_m']:8.1f} {r['status']:>12} "
              f"{_f(r.get('e_max_m')):>9} {_f(r.get('energy_drawn_J'), '{:.4g}'):>8} "
              f"{_f(r.get('torque_rms_Nm')):>9} {_f(r.get('torque_peak_Nm')):>8} "
              f"{_f(below and below / 1e3, '{:.3g}'):>13}"
              f"  {tail}")


def cmd_depth(args):
    from eha_analysis.analysis import depth as dmod
    from eha_analysis.infra.files import check_output, to_jsonable, write_json

    if args.out is not None:  # before any work: it must not end in an error
        check_output(args.out, "dir", names=("depth.json", "depth_study.svg", "depth_study.png",
                                             "depth_beta_boundary.svg",
                                             "depth_beta_boundary.png"))
    inp = _inputs(args)
    executor = executor_from(args)
    try:
        study = dmod.depth_study(inp["cfg"], inp["depths"], inp["controllers"], inp["env"],
                                 inp["oil"], inp["params"], inp["motor"], inp["pump"],
                                 inp["duration"], executor=executor,
                                 speed_limit=not args.no_speed_limit,
                                 policies=inp["policies"], boundary=inp["boundary"],
                                 with_variants=inp["variants"])
    finally:
        executor.close()
    summ = dmod.summary(study)
    doc = {"summary": summ, **study.to_dict()}
    if args.out:
        from eha_analysis.figures.depth import plot_beta_boundary, plot_depth
        from eha_analysis.infra.plotting import save_figure

        out = Path(args.out)
        doc["files"] = save_figure(plot_depth(study), out, "depth_study")
        if study.boundaries:
            doc["files"] += save_figure(plot_beta_boundary(study), out, "depth_beta_boundary")
        write_json(out / "depth.json", to_jsonable(doc))
    if args.json:
        print_json(to_jsonable(doc))
    else:
        _text(study, summ)
    return 0
