"""Building the report's sections: one at a time, or in two processes that share the work.

:func:`build_section` runs one section's builder and turns its exception into a failed
section; :func:`build_sections` builds them all, on a multi-core machine in two processes
(the build's own and a second one forked from it, spawned where there is no fork) that take
the sections from one shared counter.
"""

from __future__ import annotations

import os
import sys
import time
import traceback

from eha_analysis.infra.errors import EHAError
from eha_analysis.infra.parallel import stop_pool, worker_init
from eha_analysis.infra.plotting import figure_formats
from eha_analysis.report.blocks import STATUS_LABELS, Section
from eha_analysis.report.context import SECTIONS, Context, Unavailable


def _error_text(exc: BaseException) -> str:
    """A failed section's error: one headline, then the last frames of the traceback.

    The workbench's own errors (:class:`~eha_analysis.infra.errors.EHAError`) are their
    message; any other exception is a defect of the code, not of the input, and its
    headline says so and where it was raised, e.g. ``internal error (TypeError at
    report/sections/x.py:12 in build): unsupported operand type(s) for /: 'float' and
    'NoneType'``.
    """
    root = exc  # a shared computation's failure (Context.cached) carries the original
    while root.__cause__ is not None and root.__cause__ is not root:
        root = root.__cause__
    tb = traceback.format_exception(type(root), root, root.__traceback__, chain=False)
    # the last frames and the message are what a reader needs
    lines = "".join(tb).rstrip().splitlines()
    message = " ".join(str(exc).split()) or type(exc).__name__
    if isinstance(root, EHAError):
        head = message
    else:
        frames = traceback.extract_tb(root.__traceback__)
        where = ""
        if frames:
            f = frames[-1]
            name = f.filename.replace(os.sep, "/")
            name = name.split("/eha_analysis/", 1)[-1]
            where = f" at {name}:{f.lineno} in {f.name}"
        head = (f"internal error ({type(root).__name__}{where}): {message} -- a defect of "
                "the workbench, not of the input")
    return head + "\n\n" + "\n".join(lines[-14:])


def build_section(spec, ctx: Context) -> Section:
    """Run one builder; exceptions become a failed section (KeyboardInterrupt propagates)."""
    t0 = time.perf_counter()
    ctx.verdict = None
    try:
        with figure_formats("svg"):  # both outputs embed the SVG; no PNG copies
            out = spec.build(ctx)
        sec = out if isinstance(out, Section) else Section(spec.id, spec.title, list(out or []),
                                                          verdict=ctx.verdict)
    except Unavailable as exc:
        sec = Section(spec.id, spec.title, status="unavailable", note=str(exc))
    except Exception as exc:  # noqa: BLE001 - shown in the report, build goes on
        sec = Section(spec.id, spec.title, status="failed", error=_error_text(exc))
    sec.elapsed_s = time.perf_counter() - t0
    return sec


#: Sections that stay in the build's own process: they share the Table 2 runs and the loop
#: analyses (:meth:`Context.runs`, :meth:`Context.loops`, ...) with each other and with the
#: findings, which are built last, here, from the same cache.
HERE = ("table2", "theorems", "figures", "linear")

#: Seconds each section took in a full build on the 2-core machine (the order in which the
#: two processes take the other sections: longest first, so the last one taken is short and
#: the processes finish together). Only the order depends on them; a section not listed
#: comes last.
COST_S = {"depth": 19.6, "montecarlo": 13.7, "robustness": 7.3, "adrc": 5.2,
          "sensitivity": 2.5, "observer_poles": 2.4, "model": 0.9}


def _shared_order(specs) -> list:
    """The sections the two processes share, longest first (:data:`COST_S`)."""
    rest = [s for s in specs if not s.last and s.id not in HERE]
    return sorted(rest, key=lambda s: -COST_S.get(s.id, 0.0))


def _claim(counter, n: int):
    """The next index of the shared list (a ``multiprocessing.Value`` both processes count
    up), or None when every section is taken."""
    with counter.get_lock():
        i = counter.value
        if i >= n:
            return None
        counter.value = i + 1
        return i


_COUNTER = None  # the shared counter in the second process (set by its initializer)
#: The sections of the build being made, by id, for a forked second process (it inherits
#: them, so that it builds the very specs it was given; a spawned one finds them by id in
#: :data:`SECTIONS`).
_FORKED_SPECS: dict = {}


def _second_init(counter, parent) -> None:
    global _COUNTER
    _COUNTER = counter
    worker_init(None, parent)


def _settings(ctx: Context) -> dict:
    """What a second process needs to make the same :class:`Context` (besides cfg, out)."""
    return {"quick": ctx.quick, "params_path": ctx.params_path, "notebooks": ctx.notebooks,
            "notebooks_dir": ctx.notebooks_dir, "controllers": ctx.controllers}


def _build_elsewhere(cfg, out, settings, ids) -> list:
    """Build, in a fresh process into the same build directory, the sections of ``ids``
    (the shared list) that this process takes from the shared counter before the other."""
    ctx = Context(cfg, out, progress=False, **settings)
    by_id = {s.id: s for s in SECTIONS}
    by_id.update(_FORKED_SPECS)
    built = []
    while (i := _claim(_COUNTER, len(ids))) is not None:
        built.append(build_section(by_id[ids[i]], ctx))
    return built


def _workers() -> int:
    """Processes for the build: 2 on a multi-core machine, 1 if EHA_REPORT_SERIAL is set."""
    if os.environ.get("EHA_REPORT_SERIAL", "") not in ("", "0"):
        return 1
    return 2 if (os.cpu_count() or 1) >= 2 else 1


def build_sections(ctx: Context, specs=None, workers=None) -> list[Section]:
    """All sections, in report order (those marked ``last`` are built after the others).

    With ``workers`` = 2 (the default on a multi-core machine, :func:`_workers`) a second
    process builds sections while this one does (forked where the platform can, so it starts
    with this one's modules and compiled model instead of importing and loading them again,
    some 3 s of a core; it builds with a :class:`Context` of its own, so it shares no
    results, and forked before any section ran, it inherits none): this one
    builds :data:`HERE` first, the second starts on the others at once, longest first
    (:data:`COST_S`), and from then on each process takes the next section of that list when
    it is done with one, so neither waits while the other has work left. Each writes its own
    files into the build directory. A second process that dies takes its sections down as
    failed, not the build (those it took; this one takes the rest).
    """
    specs = list(SECTIONS if specs is None else specs)
    workers = _workers() if workers is None else workers
    here_first = [s for s in specs if not s.last and s.id in HERE]
    shared = _shared_order(specs)
    last = [s for s in specs if s.last]
    built = {}
    pool = future = counter = None
    if workers > 1 and len(shared) > 0 and len(here_first) + len(shared) > 1:
        import concurrent.futures as cf
        import multiprocessing as mp

        from eha_analysis.simulation import engine

        method = "fork" if "fork" in mp.get_all_start_methods() else "spawn"
        _FORKED_SPECS.clear()
        if method == "fork":
            engine.warmup()  # the compiled loops loaded once, for both processes
            _FORKED_SPECS.update({s.id: s for s in shared})
        start = mp.get_context(method)
        counter = start.Value("i", 0)
        # its process ignores Ctrl-C and ends with this one, kill -9 included (parallel)
        pool = cf.ProcessPoolExecutor(max_workers=1, mp_context=start,
                                      initializer=_second_init,
                                      initargs=(counter, os.getpid()))
        future = pool.submit(_build_elsewhere, ctx.cfg, ctx.out, _settings(ctx),
                             tuple(s.id for s in shared))
        if ctx.progress:
            print("building sections in two processes", file=sys.stderr, flush=True)
    done, i = False, 0

    def build_here(spec):
        nonlocal i
        i += 1
        if ctx.progress:
            print(f"[{i}] {spec.id} ...", file=sys.stderr, flush=True)
        sec = build_section(spec, ctx)
        built[spec.id] = sec
        ctx.sections.append(sec)
        if ctx.progress:
            print(f"[{i}] {spec.id}: {STATUS_LABELS[sec.status]} ({sec.elapsed_s:.1f} s)",
                  file=sys.stderr, flush=True)

    try:
        for spec in here_first:
            build_here(spec)
        if counter is None:
            for spec in shared:
                build_here(spec)
        else:
            while (k := _claim(counter, len(shared))) is not None:
                build_here(shared[k])
            _collect(future, shared, built, ctx)
            future = None
        for spec in last:  # the last ones read the others' results
            build_here(spec)
        done = True
    finally:
        if pool is not None:
            if done:
                pool.shutdown(wait=True, cancel_futures=True)
            else:  # an error, Ctrl-C or SIGTERM: end the second process now
                stop_pool(pool)
    return [built[s.id] for s in specs]


def _collect(future, shared, built, ctx) -> None:
    """The second process's sections (or, if it died, the shared sections this process did
    not build, each as failed)."""
    t0 = time.perf_counter()
    try:
        secs = future.result()
    except Exception as exc:  # noqa: BLE001 - the process died: its sections failed
        secs = [Section(s.id, s.title, status="failed",
                        error=f"the second build process failed:\n{_error_text(exc)}")
                for s in shared if s.id not in built]
    for sec in secs:
        built[sec.id] = sec
        ctx.sections.append(sec)
        if ctx.progress:
            print(f"[second process] {sec.id}: {STATUS_LABELS[sec.status]} "
                  f"({sec.elapsed_s:.1f} s)", file=sys.stderr, flush=True)
    if ctx.progress:
        print(f"waited {time.perf_counter() - t0:.1f} s for the second process",
              file=sys.stderr, flush=True)
