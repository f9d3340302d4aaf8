"""Whole-process wall time of quick commands (the goals for quick commands), median of several runs.

Each command runs as its own process, as a user types it, after one warm-up run
that fills numba's on-disk cache (so no run compiles). Goals on the 2-core
development machine: ``eha-analysis --help`` and ``params`` at most 0.5 s,
``simulate --engine fast`` (the paper's 30 s scenario, C1-high) at most 1.0 s.
Two floors are measured in the same run, so a noisy machine shows as larger
floors rather than as slower commands: Python's bare start-up (``python -c
pass``) and numba's own cost of running one trivial cached compiled function in
a fresh process (import numba, its first dispatch loads its registries and
scipy.linalg's BLAS): no command that runs compiled code can start faster.

    .venv/bin/python benchmarks/cli_startup.py [--repeat 7]
"""

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

EXE = Path(sys.executable).with_name("eha-analysis")
COMMANDS = [
    ("--help", ["--help"], 0.5),
    ("params", ["params"], 0.5),
    ("simulate --engine fast", ["simulate", "--engine", "fast"], 1.0),
]


NUMBA_FLOOR = """
from numba import njit
@njit(cache=True)
def f(x):
    return x + 1.0
f(1.0)
"""


def wall(argv) -> float:
    t0 = time.perf_counter()
    subprocess.run(argv, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - t0


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=7, help="runs per command (median reported)")
    args = ap.parse_args()
    for _, argv, _ in COMMANDS:  # warm-up: numba's cache filled, files in the page cache
        wall([str(EXE), *argv])
    floor = statistics.median(wall([sys.executable, "-c", "pass"]) for _ in range(args.repeat))
    with tempfile.TemporaryDirectory() as tmp:  # numba caches beside the file
        script = Path(tmp) / "numba_floor.py"
        script.write_text(NUMBA_FLOOR)
        wall([sys.executable, str(script)])  # fills the cache
        nfloor = statistics.median(wall([sys.executable, str(script)])
                                   for _ in range(args.repeat))
    print(f"floors (median of {args.repeat}): python -c pass {floor:.3f} s; numba, one cached "
          f"call {nfloor:.3f} s")
    print(f"{'command':<26} {'median [s]':>10} {'min [s]':>8} {'goal [s]':>8}")
    ok = True
    for label, argv, goal in COMMANDS:
        times = [wall([str(EXE), *argv]) for _ in range(args.repeat)]
        med = statistics.median(times)
        ok &= med <= goal
        extra = f"   (numba floor + {med - nfloor:.3f} s)" if "fast" in label else ""
        print(f"{label:<26} {med:>10.3f} {min(times):>8.3f} {goal:>8.1f}  "
              f"{'ok' if med <= goal else 'over'}{extra}")
    print("all goals met" if ok else "some goals not met")


if __name__ == "__main__":
    main()
