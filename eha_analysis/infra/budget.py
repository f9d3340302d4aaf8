"""The size of the work: memory and time of a run or a study, estimated before it starts.

A run of ``steps`` samples (``duration / simulation.dt``) with ``substeps`` RK4
sub-steps of the plant per sample costs about

    bytes   = steps * (B_STEP + B_SUB * substeps)
    seconds = steps * (S_STEP + S_SUB * substeps)

with the per-engine constants of :data:`COSTS`, measured on the 2-core
development machine with ``tracemalloc`` (peak of the run, numpy's arrays
included) and ``time.perf_counter`` on the paper preset at 2, 20 and 200
sub-steps, and rounded up (``tests/test_inputs.py`` checks that the memory
estimate stays above the measured peak of a short run and within 4x of it).
Measured, per sample: the fast engine keeps about 660 B (30 recorded signals,
the reference, the noise table) plus 48 B per sub-step (the scenario inputs at
each RK4 stage); a batch run without recording (Monte Carlo) 48 B plus the
same 48 B per sub-step; python-control about 1.1 kB (4 kB per sample for runs
under a second, a fixed 2 MB); its open-loop run 1.1 kB. Time: the fast engine
1.5 us + 1.7 us per sub-step, python-control and its open loop about 1 ms and
0.7 ms per sample.

A plan :meth:`Estimate.exceeds` the machine when its memory is above the
memory available now (Linux ``MemAvailable``) or its time above
:data:`MAX_HOURS` (the cap of the Monte Carlo study, ``analysis.montecarlo``
``MAX_STUDY_HOURS``); :func:`check` then refuses it in one line with the
estimate, unless ``allow_large`` (the commands' ``--yes-large``).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path

from eha_analysis.infra.errors import ParameterError

#: Wall-time cap [h] above which work needs ``--yes-large`` (as montecarlo's MAX_STUDY_HOURS).
MAX_HOURS = 24.0

#: Per-sample costs: (bytes, bytes per sub-step, seconds, seconds per sub-step), rounded up
#: from the measurements of the module docstring.
COSTS = {
    "fast": (700.0, 50.0, 2.0e-6, 2.0e-6),
    "fast-batch": (50.0, 50.0, 2.0e-6, 2.0e-6),
    "python-control": (1200.0, 50.0, 1.2e-3, 2.0e-6),
    "open-loop": (1200.0, 50.0, 0.8e-3, 2.0e-6),
}
#: Fixed memory of a run besides its samples [B] (python-control's blocks, the model).
FIXED_BYTES = 4.0e6
#: Per sample of the whole scenario (simulation.duration / dt, whatever the run's length):
#: the sensor noise table, 4 channels drawn and scaled (2 arrays of 32 B) [B], and its
#: drawing [s] (measured: 14 s for 3e8 samples).
TABLE_BYTES, TABLE_SECONDS = 64.0, 5.0e-8


def _meminfo(*keys):
    """The sum of ``keys`` of /proc/meminfo [B] (Linux; the first must be there), else None."""
    try:
        info = {}
        for line in Path("/proc/meminfo").read_text().splitlines():
            key, _, rest = line.partition(":")
            if key in keys:
                info[key] = int(rest.split()[0]) * 1024
        if keys[0] in info:
            return sum(info.values())
    except (OSError, ValueError, IndexError):
        pass
    return None


def _pages(name):
    try:
        return os.sysconf(name) * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        return None


def total_memory():
    """Bytes of memory this machine has at all: RAM plus swap (Linux MemTotal + SwapTotal),
    else None. Work needing more cannot run, whatever ``--yes-large`` says."""
    total = _meminfo("MemTotal", "SwapTotal")
    return total if total is not None else _pages("SC_PHYS_PAGES")


def available_memory():
    """Bytes of memory available to a new allocation (Linux MemAvailable), else None."""
    avail = _meminfo("MemAvailable")
    return avail if avail is not None else _pages("SC_AVPHYS_PAGES")


def fmt_seconds(s: float) -> str:
    """A duration for a message: ms, s, min, h or d (years beyond 1000 d)."""
    if not math.isfinite(s):
        return "forever"
    if s < 1.0:
        return f"{s * 1e3:.1f} ms"
    if s < 120:
        return f"{s:.1f} s"
    if s < 7200:
        return f"{s / 60:.0f} min"
    if s < 172800:
        return f"{s / 3600:.1f} h"
    if s < 8.64e7:
        return f"{s / 86400:.1f} d"
    return f"{s / 3.156e7:.3g} years"


def fmt_bytes(b: float) -> str:
    """A size for a message, in decimal units (kB, MB, GB, TB, PB, then powers of ten)."""
    if not math.isfinite(b):
        return "unbounded"
    for unit in ("B", "kB", "MB", "GB", "TB", "PB"):
        if b < 1000 or unit == "PB":
            if unit == "PB" and b >= 1000:
                return f"{b * 1e15:.3g} B"
            return f"{b:.0f} {unit}" if unit == "B" else f"{b:.1f} {unit}"
        b /= 1000.0
    return ""  # pragma: no cover


def fmt_count(n: float) -> str:
    """A number of samples or runs for a message: whole below 1e7, else 3 digits."""
    if not math.isfinite(n):
        return "unbounded"
    return f"{n:.0f}" if n < 1e7 else f"{n:.3g}"


@dataclass(frozen=True)
class Estimate:
    """Estimated cost of some work: its description, memory [B] and wall time [s]."""

    what: str
    steps: float  # samples of one run
    runs: int
    memory_bytes: float
    seconds: float
    memory_available: float | None
    #: Samples of the tables a run builds for the whole scenario (the sensor noise), if
    #: more than the run's own: named in the text, which they then dominate.
    table_steps: float = 0.0

    def impossible(self) -> list:
        """Why the work cannot run on this machine at all (empty: it could)."""
        total = total_memory()
        out = []
        if not (math.isfinite(self.memory_bytes) and math.isfinite(self.seconds)
                and math.isfinite(self.steps) and math.isfinite(self.table_steps)):
            out.append("its size is beyond any number of samples a computer holds")
        elif total is not None and self.memory_bytes > total:
            out.append(f"memory {fmt_bytes(self.memory_bytes)} > {fmt_bytes(total)}, all the "
                       "memory and swap of this machine")
        return out

    def exceeds(self) -> list:
        """The machine limits the work exceeds (empty: it fits)."""
        out = []
        if self.memory_available is not None and self.memory_bytes > self.memory_available:
            out.append(f"memory {fmt_bytes(self.memory_bytes)} > "
                       f"{fmt_bytes(self.memory_available)} available")
        if self.seconds > MAX_HOURS * 3600:
            out.append(f"time {fmt_seconds(self.seconds)} > {MAX_HOURS:g} h")
        return out

    def text(self) -> str:
        runs = f"{self.runs} run{'s' if self.runs != 1 else ''} of {fmt_count(self.steps)} samples"
        if self.table_steps > self.steps:
            runs += (f" (and for each the sensor-noise table of the whole scenario, "
                     f"simulation.duration: {fmt_count(self.table_steps)} samples, "
                     f"{fmt_bytes(self.table_steps * TABLE_BYTES)})")
        return (f"{self.what}: {runs}, about {fmt_seconds(self.seconds)} and "
                f"{fmt_bytes(self.memory_bytes)} of memory")


def steps_of(duration: float, dt: float) -> float:
    """Samples of a run of ``duration`` [s] at ``dt`` [s] (a float: no overflow)."""
    return float(duration) / float(dt)


def estimate(what, steps, substeps=2, engine="fast", runs=1, kept=1, workers=1,
             extra_seconds=0.0, table_steps=0.0) -> Estimate:
    """The cost of ``runs`` runs of ``steps`` samples each on ``engine`` (:data:`COSTS`).

    ``kept``: how many runs' records are held in memory at once (a study keeps
    its runs until the figures; parallel workers hold one each); ``workers``
    run at the same time (time divided, memory of ``workers`` runs at least).
    ``table_steps``: samples of the tables a run builds for the whole scenario
    (:data:`TABLE_BYTES`).
    """
    b_step, b_sub, s_step, s_sub = COSTS[engine]
    per_run_b = steps * (b_step + b_sub * substeps)
    per_run_s = steps * (s_step + s_sub * substeps) + table_steps * TABLE_SECONDS
    workers = max(1, int(workers))
    running = min(workers, int(runs))
    held = max(int(kept), running)
    # records are kept (``kept``); a run's scenario table only while it runs
    memory = FIXED_BYTES + held * per_run_b + max(1, running) * table_steps * TABLE_BYTES
    seconds = extra_seconds + per_run_s * math.ceil(runs / workers)
    return Estimate(what, float(steps), int(runs), memory, seconds, available_memory(),
                    float(table_steps))


#: A sweep whose estimate reaches this prints its plan line before going on [s].
PLAN_LINE_S = 10.0


def plan_sweep(what, n, each_s, unit="item", allow_large=False, flag="--yes-large",
               log=None) -> float:
    """A sweep of ``n`` items at ``each_s`` seconds each (one measured, after the first that
    warms the caches): its total [s]; refused in one line beyond :data:`MAX_HOURS` unless
    ``allow_large``; the plan line to ``log`` when it takes :data:`PLAN_LINE_S` or more."""
    total = float(each_s) * n
    if total > MAX_HOURS * 3600 and not allow_large:
        raise ParameterError(f"{what}: {n} {unit}s at {fmt_seconds(each_s)} each (measured): "
                             f"about {fmt_seconds(total)}, more than {MAX_HOURS:g} h; pass "
                             f"{flag} to run it anyway, or fewer {unit}s")
    if log is not None and total >= PLAN_LINE_S:
        log(f"{what}: plan: {n} {unit}s, about {fmt_seconds(total)} ({fmt_seconds(each_s)} per "
            f"{unit}, measured)")
    return total


class SweepClock:
    """Times a sweep's items: :meth:`tick` after each; after the second (the first warms the
    caches) ``plan(seconds of that item, n)`` runs once, e.g. :func:`plan_sweep`."""

    def __init__(self, n: int, plan=None):
        import time

        self._now = time.perf_counter
        self.n, self.plan, self.done, self.t = int(n), plan, 0, self._now()

    def tick(self) -> None:
        now = self._now()
        self.done += 1
        if self.plan is not None and self.done == 2 and self.n > 2:
            self.plan(now - self.t, self.n)
        self.t = now


def check(est: Estimate, allow_large=False, flag="--yes-large") -> Estimate:
    """Refuse ``est`` in one line when it exceeds the machine, unless ``allow_large``; and
    always when it cannot run at all (:meth:`Estimate.impossible`: more memory than the
    machine has with its swap, or a size beyond any number: ``--yes-large`` on a duration
    of 1e308 s gave an OverflowError, on 1e6 s a numpy memory error)."""
    never = est.impossible()
    over = est.exceeds()
    if never:
        raise ParameterError(f"{est.text()}: too large for this machine "
                             f"({'; '.join(over or never)}), and it cannot run here even with "
                             f"{flag} ({'; '.join(never)}); shorten it (a larger "
                             "simulation.dt, a shorter simulation.duration or --duration, "
                             "fewer runs)")
    if over and not allow_large:
        raise ParameterError(
            f"{est.text()}: too large for this machine ({'; '.join(over)}); pass {flag} to run "
            "it anyway, or shorten it (a larger simulation.dt, a shorter --duration, fewer runs)")
    return est
