"""Monte Carlo: the size estimate of a study (memory, disk, wall time) before it runs."""

from __future__ import annotations

import json
import shutil
import sys
from dataclasses import dataclass

from eha_analysis.infra.budget import available_memory, fmt_bytes, fmt_seconds


#: Estimated wall time above which a study needs ``allow_large`` (``--yes-large``).
MAX_STUDY_HOURS = 24.0


def _deep_size(obj) -> int:
    n = sys.getsizeof(obj)
    if isinstance(obj, dict):
        n += sum(_deep_size(k) + _deep_size(v) for k, v in obj.items())
    elif isinstance(obj, (list, tuple)):
        n += sum(_deep_size(v) for v in obj)
    return n


@dataclass(frozen=True)
class Plan:
    """What a (resumed) study is about to do, and its estimated cost."""

    controller: str
    n: int
    done: int
    todo: int
    workers: int
    run_s: float  # measured time of one run
    total_s: float
    disk_bytes: int
    memory_bytes: int
    disk_free: int | None
    memory_available: int | None

    def exceeds(self) -> list:
        """The machine limits this plan exceeds (empty: it fits)."""
        out = []
        if self.total_s > MAX_STUDY_HOURS * 3600:
            out.append(f"time {fmt_seconds(self.total_s)} > {MAX_STUDY_HOURS:g} h")
        if self.disk_free is not None and self.disk_bytes > self.disk_free:
            out.append(f"disk {fmt_bytes(self.disk_bytes)} > {fmt_bytes(self.disk_free)} free")
        if self.memory_available is not None and self.memory_bytes > self.memory_available:
            out.append(f"memory {fmt_bytes(self.memory_bytes)} > "
                       f"{fmt_bytes(self.memory_available)} available")
        return out

    def text(self) -> str:
        w = f"{self.workers} worker{'s' if self.workers != 1 else ''}"
        return (f"montecarlo {self.controller}: plan: {self.n} runs ({self.done} done, "
                f"{self.todo} to run) on {w}; {fmt_seconds(self.run_s)} per run (measured), "
                f"about {fmt_seconds(self.total_s)} in total, {fmt_bytes(self.disk_bytes)} on "
                f"disk, {fmt_bytes(self.memory_bytes)} of memory")


def _plan(spec, n_done, n_todo, workers, run_s, line: bytes, task_bytes, n_tasks, out) -> Plan:
    row_mem = _deep_size(json.loads(line)) + 100  # + its slot in the rows dict
    try:
        free = shutil.disk_usage(out).free
    except OSError:
        free = None
    return Plan(controller=spec.controller, n=spec.n, done=n_done, todo=n_todo,
                workers=workers, run_s=run_s, total_s=run_s * (1 + (n_todo - 1) / workers),
                disk_bytes=n_todo * len(line),
                memory_bytes=spec.n * row_mem + n_tasks * task_bytes,
                disk_free=free, memory_available=available_memory())
