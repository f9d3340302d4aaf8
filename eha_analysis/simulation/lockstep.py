"""Lock-step batches: many runs of the paper's controllers in one compiled loop.

The cases of one scenario shape (the same sample time, duration, plant sub-steps and input
table: they may differ in the plant's and the controller model's parameters, the load
amplitude, the sensor noise and its seed, the controller and its gains, the speed and
torque limits) advance together on one sample clock in ``closed_loop_lanes`` of the
closed loop's template: their states are arrays over the cases, and the plant's samples of
all cases are integrated stage by stage together (``plant_step_lanes`` of the generated
model), so the processor overlaps the cases' independent arithmetic, where a single run's
RK4 stages wait on each other. Every case does the same operations on the same numbers as
its single run (:func:`eha_analysis.simulation.engine.run_metrics`), so its metrics are
equal bitwise (``tests/test_lockstep.py``). A case whose plant diverges is masked: the
others finish, and its outcome (time, state, message) is that of its single run.

Only metrics come back (:func:`eha_analysis.simulation.engine.lockstep_metrics`, which
calls :func:`run`): the tracking error of each case is kept in a
(cases, n + 1) buffer and reduced by :func:`~eha_analysis.simulation.results.tracking_metrics`,
the single run's function. Time histories come from the single run
(:func:`eha_analysis.simulation.engine.simulate`). User controllers run singly.

Chunks (:func:`chunk_size`): the cases of a task run in one call. Per case the loop keeps
about :data:`CASE_BYTES` of state (plant, controller, parameter vectors, RK4 work) and reads
or writes two arrays sample by sample (its noise table and its tracking error), so a chunk
has at most L1d / CASE_BYTES cases (the first-level data cache of this machine, read from
``/sys``; :data:`L1D_DEFAULT` if unknown) and at most :data:`PREFETCH_STREAMS` / 2 (the
streams a core's hardware prefetcher follows): 8 cases here (32 KiB L1d). Measured on this
machine (2 cores, shared, load average 4 to 6), 48 noisy 30 s runs of the paper controllers:
11.6 ms CPU per run in chunks of 8 against 13.2 ms as single runs (noise drawn, metrics
included; the rates' divisions, 8 per evaluation, bound the interleaved cases' arithmetic).
The cases are split into
at least as many chunks as there are workers. A chunk's buffers (each case's noise table and
tracking error, :data:`SAMPLE_BYTES` per sample) stay within :data:`BUFFER_BYTES` (long runs
take fewer cases per chunk).
"""

from __future__ import annotations

import math
import time as _time
from pathlib import Path

import numpy as np

from eha_analysis.core.scenario import input_key
from eha_analysis.infra import stops
from eha_analysis.infra.errors import ParameterError
from eha_analysis.simulation.controllers import TORQUE_OFF
from eha_analysis.simulation.loop_args import LaneArgs
from eha_analysis.simulation.sensors import ideal, noise_table

#: Bytes of loop state per case (plant, controller, parameter vectors, RK4 work rows, and a
#: cache line each of its noise and tracking-error streams), rounded up.
CASE_BYTES = 1344
#: Memory streams a core's hardware prefetcher follows (two per case: noise, error).
PREFETCH_STREAMS = 16
#: The first-level data cache [bytes] where /sys does not give it.
L1D_DEFAULT = 32 * 1024
#: Bytes per case and sample of a chunk's buffers: the noise table's row (4 doubles) and the
#: tracking error (1 double).
SAMPLE_BYTES = 40
#: A chunk's buffers at most [bytes].
BUFFER_BYTES = 64 * 1024 ** 2


def l1d_bytes() -> int:
    """This machine's first-level data cache per core [bytes] (Linux /sys; else the default)."""
    base = Path("/sys/devices/system/cpu/cpu0/cache")
    try:
        for idx in sorted(base.glob("index*")):
            if ((idx / "level").read_text().strip() == "1"
                    and (idx / "type").read_text().strip() in ("Data", "Unified")):
                text = (idx / "size").read_text().strip().upper()
                mult = {"K": 1024, "M": 1024 ** 2}.get(text[-1:], 1)
                return int(text.rstrip("KM")) * mult
    except (OSError, ValueError):
        pass
    return L1D_DEFAULT


def max_chunk() -> int:
    """The most cases per chunk: their loop state fits the first-level data cache, their
    streams the prefetcher (:data:`PREFETCH_STREAMS`)."""
    return max(1, min(l1d_bytes() // CASE_BYTES, PREFETCH_STREAMS // 2))


def chunk_size(n_cases: int, workers: int, samples: int = 0) -> int:
    """Cases per lock-step chunk: at most :func:`max_chunk`, at least ``workers`` chunks, and
    buffers of ``samples`` samples per case within :data:`BUFFER_BYTES`."""
    fit = BUFFER_BYTES // max(1, SAMPLE_BYTES * samples)
    return max(1, min(max_chunk(), fit, math.ceil(n_cases / max(1, workers))))


def shape_key(case):
    """Cases with equal keys run in one lock-step loop (None: a user controller, run singly)."""
    if case.user_spec:  # a user controller
        return None
    return (case.dt, case.n, case.substeps, case.substeps_stiff, input_key(case.svec),
            case.pvec.shape, case.svec.shape, case.cmvec.shape)


def plan(cases, workers, chunk=None) -> list:
    """Lists of indices into ``cases``: the tasks of a batch, each one shape (:func:`shape_key`)
    and at most ``chunk`` cases (default :func:`chunk_size` of its shape's cases)."""
    groups: dict = {}
    single = []
    for j, c in enumerate(cases):
        key = shape_key(c)
        (single.append([j]) if key is None else groups.setdefault(key, []).append(j))
    tasks = []
    for idx in groups.values():
        size = chunk or chunk_size(len(idx), workers, cases[idx[0]].n + 1)
        tasks += [idx[i:i + size] for i in range(0, len(idx), size)]
    return tasks + single


def _finite(j, case, name, value):
    from eha_analysis.core.variables import PARAM_NAMES
    a = np.asarray(value, dtype=float).ravel()
    bad = np.flatnonzero(~np.isfinite(a))
    if bad.size:
        i = int(bad[0])
        what = (f" ({PARAM_NAMES[i]})" if name in ("pvec", "cmvec") and len(a) == len(PARAM_NAMES)
                else "")
        raise ParameterError(f"case {j} ({case.controller}): {name}[{i}]{what} = "
                             f"{float(a[i])!r}: must be finite")


def check(cases) -> None:
    """One-line ParameterError for a case the loop cannot take: a vector of the wrong shape or
    with a non-finite entry (a user controller's own parameter vector is its own to check), a
    NaN or non-positive speed limit, a sample time, length or sub-step count out of range."""
    for j, c in enumerate(cases):
        if not all(hasattr(c, a) for a in ("x0", "c0", "pvec", "svec", "cmvec", "n", "dt")):
            raise ParameterError(f"case {j}: a {type(c).__name__}, not an engine.Case "
                                 "(make cases with engine.prepare)")
        shapes = {"x0": (c.x0, (5,)), "pvec": (c.pvec, None), "svec": (c.svec, None),
                  "cmvec": (c.cmvec, None), "sens": (c.sens, (5,))}
        if not c.user_spec:  # the paper's controllers: states and gains in the loop's layout
            shapes.update(c0=(c.c0, (4,)), gvec=(c.gvec, (12,)))
        if c.tvec is not None:
            shapes["tvec"] = (c.tvec, (6,))
        for name, (v, want) in shapes.items():
            a = np.asarray(v)
            if a.ndim != 1 or (want is not None and a.shape != want):
                raise ParameterError(f"case {j} ({c.controller}): {name} has shape {a.shape}"
                                     f"{'' if want is None else f', expected {want}'}")
            _finite(j, c, name, a)
        if math.isnan(c.w_max) or c.w_max <= 0:
            raise ParameterError(f"case {j} ({c.controller}): w_max = {c.w_max!r}: must be "
                                 "> 0 (inf: no limit)")
        if not (c.dt > 0 and math.isfinite(c.dt)) or c.n < 0 or c.substeps < 1:
            raise ParameterError(f"case {j} ({c.controller}): dt = {c.dt!r}, n = {c.n!r}, "
                                 f"substeps = {c.substeps!r}: need dt > 0, n >= 0, "
                                 "substeps >= 1")


def lane_args(cases, noise, z1, tab) -> LaneArgs:
    """The lock-step loop's arguments for ``cases`` of one shape (noise, nidx: see LaneArgs)."""
    m = len(cases)
    c0 = np.zeros((m, 4))
    for i, c in enumerate(cases):
        c0[i, :len(c.c0)] = c.c0
    first = cases[0]
    tables, nidx = noise
    return LaneArgs(
        x0=np.array([c.x0 for c in cases], dtype=float), c0=c0,
        p=np.array([c.pvec for c in cases], dtype=float),
        sv=np.array([c.svec for c in cases], dtype=float),
        cmp=np.array([c.cmvec for c in cases], dtype=float), noise=tables, nidx=nidx,
        sens=np.array([c.sens for c in cases], dtype=float), dt=first.dt,
        nsub=first.substeps, nstiff=first.substeps_stiff, n=first.n,
        kind=np.array([c.kind for c in cases], dtype=np.int64),
        g=np.array([c.gvec for c in cases], dtype=float),
        wm=np.array([c.w_max for c in cases], dtype=float),
        tl=np.array([TORQUE_OFF if c.tvec is None else c.tvec for c in cases], dtype=float),
        z1=z1, tab=tab, k_end=np.empty(m, np.int64), code=np.empty(m, np.int64),
        state=np.zeros((m, 5)), last=np.zeros((m, 6)))


def noise_tables(cases):
    """(tables, nidx): each case's noise of its single run, rows 0..n (table 0: zeros),
    drawn into one array (no copies)."""
    n1 = cases[0].n + 1
    noisy = [i for i, c in enumerate(cases) if not ideal(c.sensor)]
    tables = np.zeros((1 + len(noisy), n1, 4))
    nidx = np.zeros(len(cases), np.int64)
    for j, i in enumerate(noisy, start=1):
        nidx[i] = j
        noise_table(cases[i].sensor, n1, out=tables[j])
    return tables, nidx


def run(cases, loop, tab):
    """Run ``cases`` (one shape, the paper's controllers; checked: :func:`check`) in the
    lock-step loop ``loop`` (the closed-loop module's ``closed_loop_lanes``) with their input
    table ``tab``; returns (the :class:`LaneArgs` with every case's outcome and tracking
    error filled in, the loop's wall time shared equally among the cases [s])."""
    cases = list(cases)
    if not cases or len({shape_key(c) for c in cases}) != 1 or shape_key(cases[0]) is None:
        raise ParameterError("a lock-step batch takes cases of one scenario shape (dt, "
                             "duration, plant sub-steps, inputs) and the paper's controllers")
    check(cases)
    z1 = np.empty((len(cases), cases[0].n + 1))
    args = lane_args(cases, noise_tables(cases), z1, tab)
    t0 = _time.perf_counter()
    stops.run_stoppable(loop, args)
    return args, (_time.perf_counter() - t0) / len(cases)
