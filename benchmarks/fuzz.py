"""A long fuzz campaign of the command line: tests/test_fuzz.py at N cases, for one seed or more.

    .venv/bin/python benchmarks/fuzz.py [N [SEED ...]]   # default 2000 cases, CI's sequence

Runs the same property test as CI (derandomized, so a given N always draws the same cases;
with SEEDs, seeded random cases instead, one campaign per seed) with EHA_FUZZ_EXAMPLES=N,
every command of the command line drawn (tests/test_fuzz.py COMMANDS), and prints each
campaign's summary line: the cases, how many exited 0, exited 1 where the command
documents it, or were refused in one line, per command; the tracebacks and the hangs
(cases over EHA_FUZZ_CASE_LIMIT_S, 300 s); and the wall time. Exit code: the largest of
pytest's (0: every case of every campaign kept the properties).
"""

import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def campaign(n: int, seed=None) -> int:
    """One campaign of ``n`` cases (``seed``: seeded instead of CI's derandomized cases)."""
    env = {**os.environ, "EHA_FUZZ_EXAMPLES": str(n)}
    if seed is not None:
        env["EHA_FUZZ_SEED"] = str(int(seed))
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "pytest", "-q", "-s", "-p", "no:cacheprovider",
                           "tests/test_fuzz.py", "-k", "test_cli_fuzz and not seed_"], cwd=ROOT,
                          env=env, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    lines = proc.stdout.splitlines()
    summary = [ln for ln in lines if ln.startswith("fuzz: ")]
    label = f"seed {seed}" if seed is not None else "CI's derandomized sequence"
    print(f"{label}: " + (summary[-1] if summary else "fuzz: no summary (the run failed "
                                                         "before the end)"))
    print(lines[-1] if lines else "")
    if proc.returncode:
        print("\n".join(lines[-60:]))
        print(proc.stderr[-3000:], file=sys.stderr)
    print(f"{n} cases requested, wall {wall:.0f} s ({wall / max(n, 1) * 1e3:.0f} ms per case)",
          flush=True)
    return proc.returncode


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    n = int(argv[0]) if argv else 2000
    seeds = [int(s) for s in argv[1:]] or [None]
    return max(campaign(n, s) for s in seeds)


if __name__ == "__main__":
    sys.exit(main())
