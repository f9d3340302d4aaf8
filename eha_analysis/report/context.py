"""The build context handed to every section builder, and the section registry.

A section is a function ``build(ctx) -> Section | list of blocks`` registered
with :func:`section`; :mod:`eha_analysis.report.sections` puts them in order.
Shared, expensive work (the five closed-loop runs) goes through
:meth:`Context.cached`, so two sections that need it run it once. A builder
whose part was not requested raises :class:`Unavailable`; that is shown as
"unavailable", not as a failure.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path
from typing import Callable

import numpy as np

from eha_analysis.analysis import margins, robustness, theorem1, theorem2
from eha_analysis.analysis.table2 import assess, run_all
from eha_analysis.infra.files import csv_text, write_json, write_text
from eha_analysis.infra.plotting import save_figure
from eha_analysis.simulation.run import simulator

#: Length of the closed-loop runs in ``--quick`` mode [s].
QUICK_DURATION = 3.0
#: Controllers and positions [m] of the loop-margin study (C5's fal/fhan linearized too, but
#: not part of the paper's stability claim).
LOOP_CONTROLLERS = ("C1-high", "C1-low", "C2", "C4")
LOOP_POSITIONS = (0.05, 0.15, 0.25)


class Unavailable(Exception):
    """A section that was not requested in this build (e.g. the notebooks): shown, not failed."""


@dataclass
class SectionSpec:
    """A registered section: id (anchor, file names), title, builder."""

    id: str
    title: str
    build: Callable
    last: bool = False  # built after all others (provenance reports their times)


#: The report's sections, in order. Extend with :func:`section`.
SECTIONS: list[SectionSpec] = []


def section(id: str, title: str, *, last: bool = False):
    """Decorator registering ``build(ctx)`` as a report section (replacing one with the same id)."""
    def register(fn):
        spec = SectionSpec(id, title, fn, last)
        for i, s in enumerate(SECTIONS):
            if s.id == id:
                SECTIONS[i] = spec
                break
        else:
            SECTIONS.append(spec)
        return fn
    return register


class _Failed:
    def __init__(self, exc):
        self.exc = exc


class Context:
    """Everything a section builder may use.

    Attributes
    ----------
    cfg : Config
        The parameter set of the report.
    out : Path
        The (temporary) build directory; ``results`` is ``out / "results"``.
    quick : bool
        Short closed-loop runs (:data:`QUICK_DURATION`) for tests.
    duration : float or None
        Closed-loop run length [s] (None: ``cfg.simulation.duration``).
    notebooks : bool
        Whether the notebooks are executed and exported.
    controllers : tuple of str
        User controllers (``module:NAME``, ``file.py:NAME``) run beside Table 2's.
    sections : list of Section
        The sections built so far.
    """

    def __init__(self, cfg, out, *, quick=False, params_path=None, notebooks=False,
                 progress=True, controllers=(), notebooks_dir=None):
        self.cfg = cfg
        #: The folder of the notebooks the notebooks section executes (None: the package's).
        self.notebooks_dir = None if notebooks_dir is None else Path(notebooks_dir)
        #: User controllers (specs, :mod:`eha_analysis.simulation.user`) shown beside Table 2.
        self.controllers = tuple(controllers)
        self.out = Path(out)
        self.results = self.out / "results"
        self.results.mkdir(parents=True, exist_ok=True)
        self.quick = quick
        self.duration = QUICK_DURATION if quick else None
        self.params_path = params_path
        self.notebooks = notebooks
        self.progress = progress
        self.started = time.perf_counter()
        self.started_utc = datetime.now(timezone.utc)
        self.sections = []
        self.verdict = None  # of the section being built (:meth:`conclude`)
        self._cache = {}

    def conclude(self, verdict):
        """Set the verdict of the section being built (``holds`` / ``fails`` / ``explained``
        / ``open``, from :func:`eha_analysis.analysis.claims.verdict_of`); shown beside its
        build status."""
        self.verdict = verdict

    def elapsed(self) -> float:
        """Seconds since the build started."""
        return time.perf_counter() - self.started

    def cached(self, key, compute):
        """``compute()`` once per build; a failure is remembered and raised again."""
        if key not in self._cache:
            try:
                self._cache[key] = compute()
            except Exception as exc:  # noqa: BLE001 - re-raised for every user of the key
                self._cache[key] = _Failed(exc)
        value = self._cache[key]
        if isinstance(value, _Failed):
            exc = value.exc
            text = " ".join(str(exc).split()) or "no message"
            raise RuntimeError(f"shared computation {key!r} failed: {type(exc).__name__}: "
                               f"{text}") from exc
        return value

    # ------------------------------------------------------------- studies
    def bars(self):
        """The studies' ``progress`` argument: None (a bar on a terminal) or False (none)."""
        return None if self.progress else False

    def runs(self) -> dict:
        """The five controllers on the paper scenario, ``{name: RunResult}`` (run once).

        On the fast engine, which is bitwise the python-control path (tested; the
        report shows one python-control run beside it, :meth:`cross_check`).
        """
        return self.cached("runs", lambda: run_all(self.cfg, duration=self.duration,
                                                   progress=self.bars(),
                                                   run=simulator("fast")))

    def cross_check(self, controller="C1-high") -> dict:
        """One Table 2 run on the python-control reference beside the fast engine's:
        the largest |difference| of every signal and metric (0: bitwise equal)."""
        def compute():
            fast = self.runs()[controller]
            ref = simulator("python-control")(self.cfg, controller, duration=self.duration)
            sig = {k: float(np.max(np.abs(ref.signals[k] - fast.signals[k])))
                   for k in fast.signals}
            met = {k: abs(ref.metrics()[k] - fast.metrics()[k]) for k in fast.metrics()}
            return {"controller": controller, "max_signal_difference": max(sig.values()),
                    "signals": sig, "metrics": met, "wall_time_python_control_s":
                        ref.wall_time_s, "wall_time_fast_s": fast.wall_time_s}
        return self.cached("cross_check", compute)

    def assessment(self):
        """Table 2's verdicts on :meth:`runs` (:func:`eha_analysis.analysis.table2.assess`)."""
        return self.cached("assessment", lambda: assess(self.cfg, self.runs(),
                                                        progress=self.bars()))

    def theorem_checks(self):
        """(Theorem 1, Theorem 2) checked on the Table 2 run of C1-high."""
        def compute():
            run = self.runs()["C1-high"]
            return theorem1.theorem1_check(run), theorem2.theorem2_check(run)
        return self.cached("theorem_checks", compute)

    def robustness(self):
        """Every Table 2 cell and ranking over the scenario assumptions
        (:func:`eha_analysis.analysis.robustness.study`, fast engine, one worker: the
        builder gives its section the second process). Built in another process of the
        same build, it is read back from its ``results/robustness.json``."""
        def compute():
            done = self.results / "robustness.json"
            if done.exists():
                return robustness.Study.from_dict(json.loads(done.read_text(encoding="utf-8")))
            return robustness.study(self.cfg, duration=self.duration, workers=1,
                                    progress=self.bars())
        return self.cached("robustness", compute)

    def loops(self):
        """The linearized sampled-data loops of C1-high, C1-low, C2 and C4 (margins)."""
        positions = (0.15,) if self.quick else LOOP_POSITIONS
        return self.cached("loops", lambda: margins.loop_study(
            self.cfg, LOOP_CONTROLLERS, positions, progress=self.bars()))

    # ------------------------------------------------------------- outputs
    def save_json(self, name: str, obj) -> Path:
        """Write ``results/<name>.json`` (strict JSON: numpy converted, nan/inf as null)."""
        return write_json(self.results / f"{name}.json", obj)

    def save_csv(self, name: str, header, rows) -> Path:
        """Write ``results/<name>.csv`` (atomically, like every file of the report)."""
        return write_text(self.results / f"{name}.csv", csv_text(header, rows))

    def save_figure(self, fig, stem: str) -> str:
        """Write ``results/<stem>.svg`` (the report writes no PNG copies, see
        :func:`eha_analysis.infra.plotting.figure_formats`); return the stem for a Figure block."""
        save_figure(fig, self.results, stem)
        return stem
