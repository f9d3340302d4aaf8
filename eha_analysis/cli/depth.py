"""The ``depth`` command: the actuator from the surface to full ocean depth (issue 16)."""

from __future__ import annotations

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
                    "on: TEOS-10 sea pressure (gsw) and the water temperature of a profile; "
                    "the oil's bulk modulus per chamber from its absolute pressure (free air "
                    "squeezed out) and its viscosity at the water temperature scaling B_m's "
                    "viscous part and the laminar leakages; the controllers keep their surface "
                    "model copy. Per controller and depth: ||e||_max, ||e||_1, energy per "
                    "cycle, peak mechanical and electrical power, RMS and peak motor torque "
                    "against the motor's ratings; per depth: the oil's beta_e and viscosity "
                    "ratio, the full plant's hydraulic natural frequency at x1 = 0.15 m, the "
                    "compensator's travel and overpressure margins (dive and mission) and "
                    "where the paper's compensator runs out. Fast engine, runs in parallel. "
                    "--params may hold [environment] (latitude, SA, profile), [oil], "
                    "[compensator], [motor] and [pump] tables besides the plant's.")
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
    p.add_argument("--no-speed-limit", action="store_true",
                   help="do not clip the pump speed to the motor's w_max in the loop")
    add_params_option(p)
    add_yes_large_option(p)
    add_executor_options(p)
    p.add_argument("--out", metavar="DIR", default=None,
                   help="write depth.json and the figure depth_study.svg/.png here")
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
    from eha_analysis.analysis.energy import PumpParams, motor_from_dict
    from eha_analysis.core.environment import environment_from_dict
    from eha_analysis.core.oil import oil_from_dict
    from eha_analysis.core.params import load_config, merge_overrides

    depths = dmod.check_depths(parse_list(args.depths, "--depths", float))
    controllers = dmod.check_controllers(parse_list(args.controllers, "--controllers"))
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
    # before any run: one fast-engine run per controller and depth
    check_work(args, cfg, "depth", duration, runs=len(depths) * len(controllers))
    if args.workers is not None and args.workers < 1:
        raise ParameterError(f"--workers {args.workers}: must be a whole number >= 1")
    return dict(cfg=cfg, depths=depths, controllers=controllers, env=env, oil=oil,
                params=params, motor=motor, pump=pump, duration=duration)


def _text(study, summ):
    print(f"depth study: {', '.join(study.controllers)} at "
          f"{', '.join(f'{d:g}' for d in study.depths_m)} m ({study.duration_s:g} s runs, "
          f"{study.wall_s:.1f} s)")
    print(f"  {'depth m':>8} {'P MPa':>8} {'T C':>6} {'beta GPa':>9} {'mu/mu20':>8} "
          f"{'wn rad/s':>9} {'travel mm':>10} {'dp kPa':>8}  compensator")
    for r in study.depth_rows:
        wn = "-" if r["wn_rad_s"] is None else f"{r['wn_rad_s']:.1f}"
        print(f"  {r['depth_m']:8g} {r['pressure_abs_Pa'] / 1e6:8.3f} "
              f"{r['water_temperature_C']:6.2f} {r['beta_sea_Pa'] / 1e9:9.3f} "
              f"{r['mu_ratio']:8.3g} {wn:>9} {1e3 * r['travel_left_m']:10.2f} "
              f"{r['overpressure_Pa'] / 1e3:8.2f}  {r['verdict']}")
    print(f"  {'controller':>10} {'depth m':>8} {'e_max m':>10} {'e_1 mm s':>9} {'E J':>10} "
          f"{'Pmech W':>9} {'Pel W':>9} {'T_rms Nm':>9} {'T_pk Nm':>9}  motor")
    for r in study.run_rows:
        if r["status"] != "ok":
            print(f"  {r['controller']:>10} {r['depth_m']:8g}  diverged at "
                  f"t = {r['t_diverged_s']:.4g} s")
            continue
        print(f"  {r['controller']:>10} {r['depth_m']:8g} {r['e_max_m']:10.3g} "
              f"{r['e_1_mm_s']:9.3g} {r['energy_J']:10.4g} {r['peak_mechanical_W']:9.4g} "
              f"{r['peak_electrical_W']:9.4g} {r['torque_rms_Nm']:9.3g} "
              f"{r['torque_peak_Nm']:9.3g}  {r['motor_verdict']}")
    print(f"  the paper's compensator holds the mission down to "
          f"{summ['deepest_holding_mission_m']:.0f} m, the dive down to "
          f"{summ['deepest_holding_dive_m']:.0f} m")


def cmd_depth(args):
    from eha_analysis.analysis import depth as dmod
    from eha_analysis.infra.files import check_output, to_jsonable, write_json

    if args.out is not None:  # before any work: it must not end in an error
        check_output(args.out, "dir", names=("depth.json",))
    inp = _inputs(args)
    executor = executor_from(args)
    try:
        study = dmod.depth_study(inp["cfg"], inp["depths"], inp["controllers"], inp["env"],
                                 inp["oil"], inp["params"], inp["motor"], inp["pump"],
                                 inp["duration"], executor=executor,
                                 speed_limit=not args.no_speed_limit)
    finally:
        executor.close()
    summ = dmod.summary(study)
    doc = {"summary": summ, **study.to_dict()}
    if args.out:
        from eha_analysis.figures.depth import plot_depth
        from eha_analysis.infra.plotting import save_figure

        out = Path(args.out)
        doc["files"] = save_figure(plot_depth(study), out, "depth_study")
        write_json(out / "depth.json", to_jsonable(doc))
    if args.json:
        print_json(to_jsonable(doc))
    else:
        _text(study, summ)
    return 0
