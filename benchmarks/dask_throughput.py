"""A Monte Carlo study on a local Dask cluster against the same study on local processes.

The same study (C1-high, the default uncertain parameters and sensor noise, ``--n`` runs of
30 s) three ways, in one process, each into a fresh folder:

- **local**: :class:`eha_analysis.infra.parallel.LocalExecutor` with 2 worker processes (the
  default of ``eha-analysis montecarlo`` on this machine), the pool's start included;
- **dask**: a ``distributed.LocalCluster`` of 2 worker processes of 1 thread each, started
  before the clock (a user connects to a running cluster) and warmed by one task per worker
  that loads the compiled loop, then the study through
  :class:`eha_analysis.infra.parallel.DaskExecutor`;
- **serial**: 1 process, in this one (the cost of the runs themselves).

It prints runs per second of each, the ratio dask / local (the goal: at least 0.8, i.e.
within 20 %) and the overhead per task, (wall x workers - the runs' own CPU time) / tasks,
where a task is one lock-step chunk of runs (``eha_analysis.simulation.lockstep``). Both
studies' rows must be equal (the same study): the script says so or fails.

    .venv/bin/python benchmarks/dask_throughput.py [--n 960]
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time
from pathlib import Path

GOAL = 0.8  # dask runs/s over local runs/s, at least


def rows(path: Path) -> list:
    """The study's rows without the timing fields (the same study gives the same rows)."""
    out = []
    for line in (path / "runs.jsonl").read_text().splitlines():
        r = json.loads(line)
        out.append({k: v for k, v in r.items() if k not in ("wall_s", "cpu_s")})
    return sorted(out, key=lambda r: r["i"])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n", type=int, default=960, help="runs per study (default 960)")
    args = ap.parse_args(argv)

    import distributed

    from eha_analysis.analysis import montecarlo as mc
    from eha_analysis.infra.parallel import DaskExecutor
    from eha_analysis.simulation import engine, lockstep

    engine.warmup()
    spec = mc.StudySpec.with_distributions("C1-high", n=args.n, seed=7)
    tmp = Path(tempfile.mkdtemp(prefix="eha-dask-bench-"))
    res = {}

    t0, c0 = time.perf_counter(), time.process_time()
    local = mc.montecarlo(spec, tmp / "local", workers=2, progress=False)
    res["local"] = (time.perf_counter() - t0, time.process_time() - c0, local)

    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=":0") as cluster:
        with DaskExecutor(cluster.scheduler_address) as ex:
            # one task per worker loads the compiled loop there (from numba's cache)
            ex.client.run(engine.warmup)
            t0, c0 = time.perf_counter(), time.process_time()
            dask = mc.montecarlo(spec, tmp / "dask", executor=ex, progress=False)
            res["dask"] = (time.perf_counter() - t0, time.process_time() - c0, dask)

    small = mc.StudySpec.with_distributions("C1-high", n=min(args.n, 96), seed=7)
    t0, c0 = time.perf_counter(), time.process_time()
    mc.montecarlo(small, tmp / "serial", workers=1, progress=False)
    wall1, cpu1 = time.perf_counter() - t0, time.process_time() - c0
    per_run_cpu = cpu1 / small.n

    same = rows(tmp / "local") == rows(tmp / "dask")
    print(f"Monte Carlo of {args.n} runs of 30 s (C1-high, default distributions), "
          f"2 workers, load average {os.getloadavg()[0]:.2f}:")
    print(f"{'executor':<8} {'wall [s]':>9} {'runs/s':>8} {'tasks':>6} {'overhead/task [ms]':>19}")
    rate = {}
    for name in ("local", "dask"):
        wall = res[name][0]
        # the tasks the study made (montecarlo's rule: lock-step chunks of the runs after
        # the first, which runs here to time the plan)
        n1 = round(spec.base.run_duration(spec.duration) / spec.base.simulation.dt) + 1
        chunk = lockstep.chunk_size(args.n - 1, 2, n1)
        n_tasks = -(-(args.n - 1) // chunk)
        rate[name] = args.n / wall
        over = (wall * 2 - args.n * per_run_cpu) / max(1, n_tasks)
        print(f"{name:<8} {wall:9.2f} {rate[name]:8.1f} {n_tasks:6d} {1e3 * over:19.1f}")
    print(f"serial   {wall1:9.2f} {small.n / wall1:8.1f}      (in this process: "
          f"{1e3 * per_run_cpu:.1f} ms CPU per run)")
    ratio = rate["dask"] / rate["local"]
    print(f"dask / local runs per second: {ratio:.2f} (goal >= {GOAL:g}: "
          f"{'met' if ratio >= GOAL else 'not met'}); rows equal: {same}")
    return 0 if same else 1


if __name__ == "__main__":
    raise SystemExit(main())
