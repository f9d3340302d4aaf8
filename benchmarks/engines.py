"""python-control path versus the fast engine: per-run times, ratio, batch throughput.

One run of the paper scenario per controller on both engines, in this one
process, after warm-up (compilation or numba-cache load); the fast engine's single run
also as the best CPU time of a few repetitions (the machine is shared); then a batch of
runs of the fast engine on all cores (:func:`eha_analysis.simulation.engine.batch_metrics`:
lock-step chunks, :mod:`eha_analysis.simulation.lockstep`, in local processes, pool start
included), each case checked bitwise against its single run. Also measures, in fresh
subprocesses, the warm-up of the fast engine with numba's on-disk cache and without it
(empty cache dir).

Goals (2-core machine, per 30 s run): ratio >= 100x; a single fast run <= 15 ms CPU for
every paper controller; the lock-step batch >= 200 runs/s on 2 cores; every batch case
equal to its single run; compilation cached between processes. Printed "ok" or "not met"
with the measured number (never asserted: the machine is noisy).

    .venv/bin/python benchmarks/engines.py [--duration 30] [--batch 48] [--workers K]
"""

import argparse
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

from eha_analysis.core.params import Config
from eha_analysis.infra.parallel import default_workers
from eha_analysis.simulation import closedloop, engine, lockstep
from eha_analysis.simulation.controllers import CONTROLLERS
from eha_analysis.simulation.sensors import SensorParams

GOAL_RATIO, GOAL_RUN_S, GOAL_RATE = 100.0, 0.015, 200.0
#: Repetitions of each single fast run (its best CPU time is compared with the goal).
REPEAT = 15

_FRESH = ("import time; t = time.perf_counter(); from eha_analysis.simulation import engine; "
          "t1 = time.perf_counter(); w = engine.warmup(); "
          "print(f'{t1 - t:.3f} {w:.3f}')")


def fresh_process(cache_dir=None):
    """(import s, warm-up s) of the fast engine in a new interpreter."""
    env = dict(os.environ)
    if cache_dir:
        env["NUMBA_CACHE_DIR"] = cache_dir
    out = subprocess.run([sys.executable, "-c", _FRESH], env=env, capture_output=True,
                         text=True, check=True).stdout.split()
    return float(out[0]), float(out[1])


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=30.0, help="simulated time per run [s]")
    ap.add_argument("--batch", type=int, default=None,
                    help="runs in the throughput batch (default 24 per worker: 48 on 2 cores, "
                         "the report's Monte Carlo size per controller)")
    ap.add_argument("--workers", type=int, default=None, help="processes (default: all cores)")
    ap.add_argument("--repeat", type=int, default=REPEAT,
                    help="repetitions of each single fast run (best CPU time taken)")
    args = ap.parse_args()
    cfg = Config()
    workers = args.workers or default_workers()
    print(f"machine: {os.cpu_count()} cores, load average "
          f"{', '.join(f'{v:.2f}' for v in os.getloadavg())} (shared: times are noisy)")

    _, first = fresh_process()  # fills numba's cache if the code changed since the last run
    imp, warm = fresh_process()
    with tempfile.TemporaryDirectory() as tmp:
        imp2, cold = fresh_process(tmp)
    print(f"fast engine in a fresh process: import {imp:.2f} s; warm-up with numba cache "
          f"{warm:.2f} s (the first process: {first:.2f} s), without cache (compilation) "
          f"{cold:.2f} s")

    t0 = time.perf_counter()
    for name in CONTROLLERS:  # python-control path: compile its kernels
        closedloop.simulate(cfg, name, duration=0.01)
    w_pc = time.perf_counter() - t0
    print(f"warm-up in this process: python-control path {w_pc:.2f} s, fast engine "
          f"{engine.warmup():.2f} s")
    t0 = time.perf_counter()
    engine.input_table(engine.prepare(cfg, "C1-high", duration=args.duration))
    print(f"scenario input table (built once per scenario, shared by every run of it): "
          f"{1e3 * (time.perf_counter() - t0):.1f} ms")

    print(f"\none {args.duration:g} s run per controller (wall time of the simulation loop)")
    print("(CPU columns: process CPU time of the same loop, less affected by other users)")
    print(f"{'controller':<9} {'python-control [s]':>18} {'fast [s]':>9} {'ratio':>7}   "
          f"{'CPU p-c [s]':>11} {'CPU fast [s]':>12} {'ratio':>7}   {'max|dx1| [m]':>13} "
          f"{'max metric rel':>15}")
    ratios, fast_times, cpu_fast = [], [], []
    for name in CONTROLLERS:
        c0 = time.process_time()
        a = closedloop.simulate(cfg, name, duration=args.duration)
        c1 = time.process_time()
        b = engine.simulate(cfg, name, duration=args.duration)
        case = engine.prepare(cfg, name, duration=args.duration)
        cpu = []
        for _ in range(max(1, args.repeat)):
            c2 = time.process_time()
            engine.run_metrics(case)
            cpu.append(time.process_time() - c2)
        dx1 = float(np.max(np.abs(a.signals["x1"] - b.signals["x1"])))
        ma, mb = a.metrics(), b.metrics()
        rel = max(abs(mb[k] - ma[k]) / abs(ma[k]) if ma[k] else abs(mb[k]) for k in ma)
        ratio = a.wall_time_s / b.wall_time_s
        ratios.append(ratio)
        fast_times.append(b.wall_time_s)
        cpu_fast.append(min(cpu))
        print(f"{name:<9} {a.wall_time_s:>18.3f} {b.wall_time_s:>9.4f} {ratio:>6.1f}x   "
              f"{c1 - c0:>11.3f} {min(cpu):>12.4f} {(c1 - c0) / min(cpu):>6.1f}x   "
              f"{dx1:>13.2e} {rel:>15.2e}")

    n = args.batch or 24 * workers
    cases = [engine.prepare(cfg, CONTROLLERS[k % len(CONTROLLERS)],
                            sensor=SensorParams(noise_x1=1e-6, noise_x2=1e-4, noise_P=500.0,
                                                seed=k), duration=args.duration)
             for k in range(n)]
    chunk = lockstep.chunk_size(n, workers)
    print(f"\nlock-step chunks: {chunk} cases (at most {lockstep.max_chunk()}: L1 data cache "
          f"{lockstep.l1d_bytes() // 1024} KiB / {lockstep.CASE_BYTES} B of loop state per case, "
          f"{lockstep.PREFETCH_STREAMS} prefetch streams / 2 per case; at least one chunk per "
          f"worker)")
    c0 = time.process_time()
    single = [engine.run_metrics(c) for c in cases]
    cpu_single = (time.process_time() - c0) / n
    c0 = time.process_time()
    serial = engine.batch_metrics(cases, workers=1)
    cpu_serial = (time.process_time() - c0) / n
    t0, r0 = time.perf_counter(), os.times()
    res = engine.batch_metrics(cases, workers=workers)
    wall, r1 = time.perf_counter() - t0, os.times()
    # the workers' CPU (they have ended): the rate the cores would give if they were ours
    cpu_workers = (r1.children_user + r1.children_system
                   - r0.children_user - r0.children_system)
    strip = lambda rs: [{k: v for k, v in r.items() if k != "wall_s"} for r in rs]  # noqa: E731
    same = sum(a == b for a, b in zip(strip(res), strip(single)))
    same_serial = strip(serial) == strip(single)
    rate = n / wall
    print(f"batch: {n} runs of {args.duration:g} s (the paper controllers in turn, noise seeds "
          f"0..{n - 1}) on {workers} processes in {wall:.2f} s = {rate:.2f} runs/s, pool "
          f"start included; in this process: lock-step {1e3 * cpu_serial:.1f} ms CPU per run, "
          f"single runs {1e3 * cpu_single:.1f} ms CPU per run "
          f"({cpu_single / cpu_serial:.2f}x); the workers' CPU {cpu_workers:.2f} s = "
          f"{n * workers / cpu_workers if cpu_workers else float('nan'):.1f} runs/s on "
          f"{workers} cores of our own (load average now {os.getloadavg()[0]:.2f})")

    per30 = 30.0 / args.duration  # goals are per 30 s run
    print("\ngoals (per 30 s run):" if per30 == 1 else
          f"\ngoals (scaled from {args.duration:g} s to 30 s runs):")
    print(f"  ratio >= {GOAL_RATIO:g}x: min {min(ratios):.1f}x, median {np.median(ratios):.1f}x"
          f"  {'ok' if min(ratios) >= GOAL_RATIO else 'not met'}")
    for name, c in zip(CONTROLLERS, cpu_fast):
        print(f"  single run {name} <= {1e3 * GOAL_RUN_S:g} ms CPU (best of {args.repeat}): "
              f"{1e3 * c * per30:.1f} ms  {'ok' if c * per30 <= GOAL_RUN_S else 'not met'}")
    print(f"  lock-step batch >= {GOAL_RATE:g} runs/s on {workers} cores (pool start "
          f"included): {rate / per30:.1f} runs/s  {'ok' if rate / per30 >= GOAL_RATE else 'not met'}")
    print(f"  every batch case equals its single run bitwise (metrics): {same}/{n} "
          f"(and {'all' if same_serial else 'NOT all'} of the serial lock-step)  "
          f"{'ok' if same == n and same_serial else 'not met'}")
    print(f"  compilation cached between processes: fresh-process warm-up {warm:.2f} s vs "
          f"{cold:.2f} s compiling  {'ok' if warm < 0.5 * cold else 'not met'}")


if __name__ == "__main__":
    main()
