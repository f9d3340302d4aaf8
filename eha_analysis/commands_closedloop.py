"""Closed-loop commands: ``simulate`` and ``table2``."""

from __future__ import annotations

import sys

from .cli import add_params_option, print_json
from .closedloop import simulate
from .controllers import CONTROLLERS, PAPER_TABLE2
from .params import load_config

KEYS = ("e_max_m", "e_1_m_s", "e_s_m")


def add_commands(sub):
    p = sub.add_parser("simulate", help="run one closed-loop simulation",
                       description="Run the paper scenario (30 s, 1 kHz sampled data) with one "
                                   "controller through python-control and print the section "
                                   "3.2 metrics of the tracking error z1 = x1 - x1d.")
    p.add_argument("--controller", choices=CONTROLLERS, default="C1-high",
                   help="controller (paper gains; default C1-high)")
    add_params_option(p)
    p.add_argument("--duration", type=float, default=None, metavar="T",
                   help="simulate only the first T seconds [s]")
    p.add_argument("--json", action="store_true", help="print the metrics as JSON")
    p.set_defaults(func=cmd_simulate)

    p = sub.add_parser("table2", help="all five controllers beside the paper's Table 2",
                       description="Run C1-high, C1-low, C2, C4 and C5 on the paper scenario "
                                   "and print our metrics beside Table 2 with the ratio "
                                   "ours/paper. The paper's ||e||_1 column is read as mm*s.")
    add_params_option(p)
    p.add_argument("--json", action="store_true", help="print {'rows': [...]} as JSON")
    p.set_defaults(func=cmd_table2)


def _row(name, m):
    pe = PAPER_TABLE2[name]
    paper = {"e_max_m": pe[0], "e_1_m_s": pe[1] * 1e-3, "e_s_m": pe[2]}
    row = {"controller": name, **{k: m[k] for k in KEYS}, "e_1_mm_s": m["e_1_mm_s"],
           "paper": {**paper, "e_1_as_printed": pe[1]},
           "ratio": {k: m[k] / paper[k] for k in KEYS}}
    return row


def cmd_simulate(args):
    cfg, _ = load_config(args.params)
    res = simulate(cfg, args.controller, duration=args.duration)
    m = res.metrics()
    out = {"controller": args.controller, **{k: m[k] for k in KEYS}, "e_1_mm_s": m["e_1_mm_s"],
           "wall_time_s": res.wall_time_s, "parameter_digest": cfg.digest()}
    if args.json:
        print_json(out)
    else:
        print(f"{args.controller}: ||e||_max = {m['e_max_m']:.3e} m, ||e||_1 = "
              f"{m['e_1_m_s']:.3e} m*s ({m['e_1_mm_s']:.4g} mm*s), ||e||_s = {m['e_s_m']:.3e} m"
              f"  [{res.wall_time_s:.1f} s wall]")
    return 0


def cmd_table2(args):
    from tqdm import tqdm

    cfg, _ = load_config(args.params)
    rows = []
    for name in tqdm(CONTROLLERS, desc="table2", unit="run", file=sys.stderr,
                     disable=None):
        rows.append(_row(name, simulate(cfg, name).metrics()))
    if args.json:
        print_json({"rows": rows, "parameter_digest": cfg.digest(),
                    "note": "paper e_1 read as mm*s; e_1_m_s = printed value * 1e-3"})
        return 0
    print(f"{'controller':<9} {'e_max [m]':>10} {'paper':>9} {'ratio':>6}   "
          f"{'e_1 [mm s]':>10} {'paper':>8} {'ratio':>6}   {'e_s [m]':>9} {'paper':>9} "
          f"{'ratio':>7}")
    for r in rows:
        p = r["paper"]
        print(f"{r['controller']:<9} {r['e_max_m']:>10.2e} {p['e_max_m']:>9.1e} "
              f"{r['ratio']['e_max_m']:>6.2f}   {r['e_1_mm_s']:>10.3f} {p['e_1_as_printed']:>8.3f} "
              f"{r['ratio']['e_1_m_s']:>6.2f}   {r['e_s_m']:>9.2e} {p['e_s_m']:>9.1e} "
              f"{r['ratio']['e_s_m']:>7.2f}")
    return 0
