"""Wall time of one 30 s paper-scenario run of each controller through python-control.

Goal: at most 6 s per run on the 2-core development machine. Also
prints the speed-up of the one-pass ordered interconnect
(:mod:`eha_analysis.simulation.interconnect`) over python-control's stock fixed-point
iteration, measured in this process on the same short run (a ratio, so it is
meaningful on a noisy machine).

    .venv/bin/python benchmarks/closedloop.py [--duration 30] [--stock-duration 3]
"""

import argparse
import time

from eha_analysis.core.params import Config
from eha_analysis.simulation.closedloop import simulate
from eha_analysis.simulation.controllers import CONTROLLERS

GOAL_S = 6.0


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=30.0, help="simulated time per run [s]")
    ap.add_argument("--stock-duration", type=float, default=3.0,
                    help="simulated time of the one-pass vs stock comparison [s]")
    args = ap.parse_args()
    cfg = Config()
    t0 = time.perf_counter()
    for name in CONTROLLERS:  # compile the kernels, fill numba's cache
        simulate(cfg, name, duration=0.01)
    print(f"warm-up (compilation or cache load): {time.perf_counter() - t0:.2f} s")
    print(f"{'controller':<9} {'wall [s]':>9} {'per step [us]':>14}  goal <= {GOAL_S:g} s")
    worst = 0.0
    for name in CONTROLLERS:
        r = simulate(cfg, name, duration=args.duration)
        worst = max(worst, r.wall_time_s)
        steps = len(r.time)
        print(f"{name:<9} {r.wall_time_s:>9.2f} {1e6 * r.wall_time_s / steps:>14.1f}  "
              f"{'ok' if r.wall_time_s <= GOAL_S else 'OVER'}")
    d = args.stock_duration
    fast = simulate(cfg, "C1-high", duration=d).wall_time_s
    stock = simulate(cfg, "C1-high", duration=d, one_pass=False).wall_time_s
    print(f"slowest run: {worst:.2f} s ({worst / GOAL_S:.2f} of the goal)")
    print(f"one-pass vs stock interconnect (C1-high, {d:g} s): {stock:.2f} s / {fast:.2f} s "
          f"= {stock / fast:.1f}x")


if __name__ == "__main__":
    main()
