"""How a batch's cost grows: with the number of runs, with the simulated duration, in memory.

Batches of C1-high runs of the paper scenario with sensor noise, each case its own seed (so no
two runs are the same), through :func:`eha_analysis.simulation.engine.batch_metrics` (metrics
only, no time histories kept: lock-step chunks, :mod:`eha_analysis.simulation.lockstep`, whose
size the table states) on all cores, the pool's start included. Two sweeps:

- runs: 10, 100, 1000, 10 000 runs of ``--duration`` s: time per run should be flat (linear
  cost) once the pool's start is spread over enough runs;
- duration: 3, 30, 300 s, each batch ``--sim-seconds`` of simulated time in all (so the
  pool's start weighs alike): time per simulated second flat.

Memory per case: the peak of Python allocations in this process during the batch
(``tracemalloc``: the cases and their metrics) over the number of runs, and the largest
resident size of a worker process so far (``getrusage`` of the ended workers); a study that keeps metrics only should
show both flat. The table ends with the spread of time per run (per simulated second) about
its median over the sweep's points (20 % is the goal).

    .venv/bin/python benchmarks/growth.py [--runs 10,100,1000,10000] [--durations 3,30,300]
"""

from __future__ import annotations

import argparse
import os
import resource
import time
import tracemalloc

import numpy as np

from eha_analysis.core.params import Config
from eha_analysis.infra.parallel import default_workers
from eha_analysis.simulation import engine, lockstep
from eha_analysis.simulation.sensors import SensorParams

NOISE = {"noise_x1": 1e-6, "noise_x2": 1e-4, "noise_P": 1e4}


def batch(n: int, duration: float, workers: int) -> dict:
    """One batch of ``n`` runs: wall, CPU of this process, memory per case, failures."""
    cfg = Config()
    if duration > cfg.simulation.duration:  # a run past the paper's 30 s (the reference holds)
        cfg = cfg.with_overrides({"simulation": {"duration": float(duration)}})
    tracemalloc.start()
    t0, c0 = time.perf_counter(), time.process_time()
    cases = [engine.prepare(cfg, "C1-high", sensor=SensorParams(seed=i, **NOISE),
                            duration=duration) for i in range(n)]
    out = engine.batch_metrics(cases, workers=workers)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    bad = sum(m.get("status") != "ok" for m in out)
    worker_rss = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss * 1024  # bytes
    chunk = lockstep.chunk_size(n, workers, cases[0].n + 1) if cases else 0
    return {"n": n, "duration": duration, "wall": wall, "cpu_here": cpu, "chunk": chunk,
            "per_run": wall / n, "per_sim_s": wall / (n * duration),
            "bytes_per_case": peak / n, "worker_rss": worker_rss, "failed": bad}


def spread(values) -> float:
    """Largest deviation from the median, as a fraction of the median."""
    v = np.asarray(values, float)
    med = float(np.median(v))
    return float(np.max(np.abs(v - med)) / med)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", default="10,100,1000,10000", help="batch sizes (runs)")
    ap.add_argument("--duration", type=float, default=30.0,
                    help="simulated time of each run in the runs sweep [s]")
    ap.add_argument("--durations", default="3,30,300", help="simulated times [s]")
    ap.add_argument("--sim-seconds", type=float, default=12000.0,
                    help="simulated seconds per batch in the duration sweep: each batch "
                         "has this / duration runs (at least 4), so the pool's start "
                         "weighs alike on every point (default 12000: 4000 runs of 3 s, "
                         "400 of 30 s, 40 of 300 s)")
    ap.add_argument("--workers", type=int, default=None, help="processes (default: all cores)")
    args = ap.parse_args()
    workers = args.workers or default_workers()
    engine.warmup()
    print(f"lock-step chunks: at most {lockstep.max_chunk()} cases (L1 data cache "
          f"{lockstep.l1d_bytes() // 1024} KiB / {lockstep.CASE_BYTES} B per case, "
          f"{lockstep.PREFETCH_STREAMS} prefetch streams / 2 per case), buffers within "
          f"{lockstep.BUFFER_BYTES >> 20} MiB, at least one chunk per worker")
    print(f"machine: {os.cpu_count()} cores, {workers} worker processes, load average "
          f"{', '.join(f'{v:.2f}' for v in os.getloadavg())} (shared: times are noisy)")

    head = (f"{'runs':>7s} {'duration [s]':>13s} {'wall [s]':>9s} {'runs/s':>8s} "
            f"{'ms per run':>11s} {'ms per sim. s':>14s} {'kB per case':>12s} "
            f"{'max worker RSS [MB]':>20s} {'failed':>7s} {'lock-step chunk':>16s}")

    def row(r):
        print(f"{r['n']:7d} {r['duration']:13g} {r['wall']:9.2f} {r['n'] / r['wall']:8.1f} "
              f"{1e3 * r['per_run']:11.2f} {1e3 * r['per_sim_s']:14.3f} "
              f"{r['bytes_per_case'] / 1e3:12.1f} {r['worker_rss'] / 1e6:20.0f} "
              f"{r['failed']:7d} {r['chunk']:16d}")

    print("\nruns sweep (pool start included)")
    print(head)
    by_runs = [batch(int(n), args.duration, workers) for n in args.runs.split(",")]
    for r in by_runs:
        row(r)
    print("\nduration sweep")
    print(head)
    by_dur = [batch(max(4, round(args.sim_seconds / float(d))), float(d), workers)
              for d in args.durations.split(",")]
    for r in by_dur:
        row(r)
    big = [r for r in by_runs if r["n"] >= 100] or by_runs
    print(f"\nlinear in runs (batches of 100 or more): time per run within "
          f"{100 * spread([r['per_run'] for r in big]):.0f} % of its median (goal 20 %)")
    print(f"linear in duration: time per simulated second within "
          f"{100 * spread([r['per_sim_s'] for r in by_dur]):.0f} % of its median (goal 20 %)")
    print(f"memory per case in this process: {min(r['bytes_per_case'] for r in big) / 1e3:.1f}"
          f" to {max(r['bytes_per_case'] for r in big) / 1e3:.1f} kB (batches of 100 or more)")


if __name__ == "__main__":
    main()
