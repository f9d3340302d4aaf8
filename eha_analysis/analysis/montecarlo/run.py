"""Monte Carlo: the run loop (:func:`montecarlo`): the study lock, resume, chunks on an
executor, rows appended as they come.
"""

from __future__ import annotations

import json
import os
import pickle
import sys
import time as _time
from pathlib import Path

from eha_analysis.analysis.montecarlo.identity import (
    CODE_SOURCES,
    LOCK_FILE,
    REJECTED_FILE,
    RUNS_FILE,
    STUDY_FILE,
    STUDY_FORMAT,
    SUMMARY_FILE,
    _check_identity,
    _read_study,
    study_id,
)
from eha_analysis.analysis.montecarlo.plan import _plan
from eha_analysis.analysis.montecarlo.runs import (
    _append,
    _repair_runs,
    _report_damage,
    _row_line,
    read_rows,
    scan_runs,
)
from eha_analysis.analysis.montecarlo.spec import MonteCarloStudy, _run_chunk
from eha_analysis.analysis.montecarlo.statistics import summarize
from eha_analysis.infra.budget import fmt_bytes, fmt_seconds
from eha_analysis.infra.errors import ParameterError
from eha_analysis.infra.files import write_json
from eha_analysis.infra.locks import ProcessLock
from eha_analysis.infra.parallel import LocalExecutor, progress_bar, run_tasks
from eha_analysis.simulation import engine, lockstep


#: Parameter sets checked before any run when at most this many runs are to go
#: (about 0.2 ms each); larger studies check each set as it runs.
VALIDATE_UPFRONT_MAX = 5000
#: Tasks per study at most (bigger chunks beyond), bounding the executor's queue.
MAX_TASKS = 20000


def _stderr(line: str):
    print(line, file=sys.stderr, flush=True)


class StudyLock(ProcessLock):
    """``DIR/study.lock``: one process at a time runs or resumes the study in ``DIR``.

    The package's one process lock (:class:`eha_analysis.infra.locks.ProcessLock`):
    created with ``O_CREAT | O_EXCL`` and holding the PID, host, process start time and a
    random token; removed on exit (also after an error or Ctrl-C). A lock whose PID is
    not running on this host (or is now another process, by its start time) is stale and
    taken over with a warning; a live one, or one from another host, makes :meth:`acquire`
    raise at once a one-line :class:`ParameterError` naming the lock file and the PID.
    Creates ``DIR``; a directory it created is removed again if it is empty at release (a
    refused study leaves nothing behind).
    """

    def __init__(self, out, log=None):
        self.dir = Path(out)
        super().__init__(self.dir / LOCK_FILE, what="the study", wait=0.0,
                         log=log or _stderr)
        self.created_dir = False

    def acquire(self):
        if self.held:
            return self
        try:
            self.created_dir = not self.dir.exists()
            self.dir.mkdir(parents=True, exist_ok=True)
        except FileExistsError:
            raise ParameterError(f"--out {self.dir}: exists and is not a directory") from None
        except OSError as exc:
            raise ParameterError(f"--out {self.dir}: cannot create the directory "
                                 f"({exc.strerror or exc})") from None
        return super().acquire()

    def release(self):
        was_held = self.held
        super().release()
        if was_held and self.created_dir:
            try:
                self.dir.rmdir()  # only if empty
            except OSError:
                pass


def _write_checked(path, doc):
    try:
        write_json(path, doc)
    except OSError as exc:
        raise ParameterError(f"{path}: cannot write ({exc.strerror or exc})") from None


def montecarlo(spec: MonteCarloStudy, out, executor=None, workers=None, resume=False,
               progress=True, chunk=None, on_chunk=None, allow_large=False, lock=None,
               log=None) -> dict:
    """Run (or continue) a study into directory ``out``; return the summary dict.

    Parameters
    ----------
    spec : MonteCarloStudy
        The study: controller, N, seed, base parameters, gains and distributions.
    out : path
        Output directory (created). Holds study.json (the study's identity: its
        definition, the seed and :func:`code_version`; n), runs.jsonl (one row per run,
        tagged with :func:`study_id`), summary.json and, while it runs, study.lock (the
        figures: :func:`eha_analysis.figures.studies.write_montecarlo_figures`).
    executor : LocalExecutor | DaskExecutor, optional
        Default: ``LocalExecutor(workers)``; closed at the end if created here.
    workers : int, optional
        Local worker processes of the default executor (default: all cores; 1: this
        process); unused with ``executor``.
    resume : bool
        Keep the rows already in ``out`` and run the rest. The study's identity must
        equal study.json's (else a one-line error names the differing fields and both
        values); n may grow. Damaged rows of runs.jsonl are reported by line number,
        moved to runs.rejected and only their runs rerun.
    progress : bool
        The plan line (runs, workers, measured time per run, estimated total, disk and
        memory) before the runs, and a tqdm progress bar, on stderr.
    chunk : int, optional
        Runs per task (default: about four tasks per worker, at most 8 unless the study
        has more than :data:`MAX_TASKS` tasks).
    on_chunk : callable, optional
        Called with the number of rows on disk after each task is written (tests use it
        to interrupt a study).
    allow_large : bool
        Run a study whose estimate exceeds the machine (time > :data:`MAX_STUDY_HOURS`,
        disk beyond the free space, memory beyond the available); without it such a
        study is refused with the estimate (CLI: ``--yes-large``).
    lock : StudyLock, optional
        A lock of ``out`` the caller holds (the CLI holds it over the figures too);
        default: taken here for the call.
    log : callable, optional
        Receives the plan and warning lines (default: stderr; the plan only with
        ``progress``).

    Examples
    --------
    >>> import tempfile, eha_analysis as eha
    >>> spec = eha.MonteCarloStudy.with_distributions("C4", n=4, seed=1, duration=2.0)
    >>> summary = eha.montecarlo(spec, tempfile.mkdtemp(), workers=1, progress=False)
    >>> summary["n_ok"]
    4
    """
    out = Path(out)
    if lock is None:
        with StudyLock(out, log=log) as own:
            return _run_locked(spec, out, executor, workers, resume, progress, chunk, on_chunk,
                               allow_large, own, log)
    if not lock.held or lock.dir.resolve() != out.resolve():
        raise ParameterError(f"montecarlo: the lock given is not a held lock of {out}")
    return _run_locked(spec, out, executor, workers, resume, progress, chunk, on_chunk,
                       allow_large, lock, log)


def _run_locked(spec, out, executor, workers, resume, progress, chunk, on_chunk, allow_large,
                lock, log):
    say = log or _stderr
    plan_say = say if (log is not None or progress) else (lambda line: None)
    study_path, runs_path = out / STUDY_FILE, out / RUNS_FILE
    identity = spec.identity()
    sid = study_id(identity)
    paths = [d.path for d in spec.dists]
    has_rows = runs_path.exists() and runs_path.stat().st_size > 0
    scan = None
    if study_path.exists() or has_rows:
        if not resume:
            raise ParameterError(f"--out {out}: already holds a study "
                                 f"({len(read_rows(runs_path))} runs); pass --resume to "
                                 "continue it or choose another directory")
        if not study_path.exists():
            raise ParameterError(f"--resume: {runs_path} holds {len(read_rows(runs_path))} "
                                 f"rows but {study_path} is missing, so the study they belong "
                                 "to (seed, distributions, code) is unknown; remove "
                                 f"{runs_path} to start again, or choose another --out")
        doc = _read_study(study_path)
        _check_identity(doc, identity, spec.n, study_path)
        scan = scan_runs(runs_path, spec.n, sid, paths, draw=spec.sample)
    rows = dict(scan.rows) if scan else {}
    n_todo = spec.n - len(rows)
    own = executor is None
    if own and n_todo:
        executor = LocalExecutor(workers, warmup=engine.warmup, allow_large=allow_large)
    t0 = _time.perf_counter()
    setup = 0.0
    try:
        first_line = None
        if n_todo:
            todo = range(spec.n) if not rows else [i for i in range(spec.n) if i not in rows]
            # the plan: one run (kept) measures the time per run
            engine.warmup()
            t_run = _time.perf_counter()
            first = spec.run(todo[0])
            t_run = _time.perf_counter() - t_run
            first_line = _row_line(first, sid, spec.n, paths)
            rest = todo[1:]
            if hasattr(executor, "limit"):  # no more processes than runs
                executor.limit(max(1, len(rest)))
            if chunk is None:
                n1 = round(spec.base.run_duration(spec.duration) / spec.base.simulation.dt) + 1
                chunk = max(lockstep.chunk_size(len(rest), executor.workers, n1),  # lock-step
                            -(-len(rest) // MAX_TASKS))
            n_tasks = -(-len(rest) // chunk)
            task_bytes = len(pickle.dumps((spec, rest[:chunk]))) if n_tasks else 0
            plan = _plan(spec, len(rows), n_todo, executor.workers, t_run, first_line,
                         task_bytes, n_tasks, out)
            over = plan.exceeds()
            if over and not allow_large:
                raise ParameterError(
                    f"montecarlo {spec.controller} --n {spec.n}: too large for this machine "
                    f"({'; '.join(over)}): estimated {fmt_seconds(plan.total_s)} for "
                    f"{n_todo} runs on {plan.workers} workers at {fmt_seconds(t_run)} per run "
                    f"(measured), {fmt_bytes(plan.disk_bytes)} on disk, "
                    f"{fmt_bytes(plan.memory_bytes)} of memory; pass --yes-large "
                    "(allow_large=True) to run it anyway, or a smaller --n")
        if scan is not None and scan.damaged:
            _report_damage(runs_path, scan, say)
        if n_todo:
            plan_say(plan.text())
            if len(rest) <= VALIDATE_UPFRONT_MAX:
                for i in rest:  # every parameter set is valid before the runs
                    spec.build(i)
        else:
            plan_say(f"montecarlo {spec.controller}: plan: all {spec.n} runs done; "
                     "summarising")
        _write_checked(study_path, {
            "format": STUDY_FORMAT, "study_id": sid, "n": spec.n, "identity": identity,
            "code_version": {"what": "identity.code: the package version, a SHA-256 over the "
                                     "sources below (path order) and the numpy and numba "
                                     "versions", "sources": list(CODE_SOURCES)},
            "files": {"runs": RUNS_FILE, "summary": SUMMARY_FILE, "rejected": REJECTED_FILE,
                      "lock": LOCK_FILE}})
        if scan is not None and scan.damaged:
            try:
                _repair_runs(runs_path, scan)
            except OSError as exc:
                raise ParameterError(f"{runs_path}: cannot set the damaged lines aside "
                                     f"({exc.strerror or exc})") from None
        if n_todo:
            fd = os.open(runs_path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
            try:
                _append(fd, runs_path, first_line)
                rows[first["i"]] = json.loads(first_line)
                if on_chunk is not None:
                    on_chunk(len(rows))
                if rest:
                    if hasattr(executor, "start"):  # processes, imports and compiled code
                        t1 = _time.perf_counter()
                        executor.start()
                        setup = _time.perf_counter() - t1
                    tasks = {j: (spec, rest[j:j + chunk]) for j in range(0, len(rest), chunk)}
                    bar = progress_bar(total=spec.n, initial=len(rows), unit="run",
                                       desc=f"montecarlo {spec.controller}", progress=progress)
                    with bar, run_tasks(_run_chunk, tasks, executor) as results:
                        for _, new in results:
                            data = [_row_line(r, sid, spec.n, paths) for r in new]
                            _append(fd, runs_path, b"".join(data))
                            for line in data:
                                row = json.loads(line)
                                rows[row["i"]] = row
                            bar.update(len(new))
                            if on_chunk is not None:
                                on_chunk(len(rows))
            finally:
                os.close(fd)
    finally:
        if own and executor is not None:
            executor.close()
    wall = _time.perf_counter() - t0
    ordered = [rows[i] for i in range(spec.n) if i in rows]
    summary = summarize(ordered, spec)
    summary["study_id"] = sid
    runs_wall = wall - setup
    summary["timing"] = {"runs_this_call": n_todo, "wall_s": wall, "setup_s": setup,
                         "runs_per_s": n_todo / runs_wall if n_todo and runs_wall > 0 else None}
    _write_checked(out / SUMMARY_FILE, summary)
    return summary


#: The former name of :func:`montecarlo` (the command line and the report use it).
run_study = montecarlo
