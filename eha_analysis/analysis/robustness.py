r"""Which conclusions survive the unknowns: every Table 2 cell and ranking over the scenario's assumptions.

The paper describes its trajectory without giving it, does not size its shock,
does not say where the disturbances enter, and does not give the pump
displacement D_p; the load is printed but called uncertain, and its (t - 1)
shifts leave its onset to a reading. Each of these is an assumption of ours
(:data:`ASSUMPTIONS`, with the range we try and why). :func:`study` runs the
five controllers at every level of every assumption, one assumption at a time
with the others at our values (fast engine, in parallel on an executor of
:mod:`eha_analysis.infra.parallel`), and marks each conclusion:

* a Table 2 cell: where ours lies against the paper's value -- within
  :data:`~eha_analysis.analysis.table2.FACTOR` (1.25x), below or above it;
* a ranking claim (:func:`eha_analysis.analysis.table2.ranking`): true or false;
* Figure 5's claim that C2's pump speed "fluctuates wildly" after the shock
  while C1's converges (:func:`eha_analysis.analysis.claims.figure5_ratio`, C2's
  deviation from its run without the shock, after the shock's event window, at least
  :data:`~eha_analysis.analysis.claims.WILD_FACTOR` times C1-high's): true or false
  (C1-high and C2 run again, with and without the shock, to the end of the shock's
  window);

``robust`` if no level of any assumption changes it, else ``depends on X``
naming the assumptions that do (:meth:`Study.conclusion`; the claims' ids of
:mod:`eha_analysis.analysis.claims`). The tornado (:mod:`eha_analysis.figures.robustness`)
shows, per cell, the range of ours/paper over each assumption's levels.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

from eha_analysis.analysis.claims import SHOCK_WINDOW_S, WILD_FACTOR, figure5_ratio
from eha_analysis.analysis.table2 import FACTOR, KEYS, paper_row
from eha_analysis.core.catalog import CONTROLLERS
from eha_analysis.infra.errors import ParameterError
from eha_analysis.infra.files import to_jsonable
from eha_analysis.infra.parallel import default_workers
from eha_analysis.simulation import engine


@dataclass(frozen=True)
class Assumption:
    """One scenario assumption: the values tried besides ours, and why that range."""

    key: str
    label: str
    unit: str
    nominal: float
    levels: tuple
    why: str
    paths: tuple  # dotted parameter paths set to the value (or scaled, see ``scale``)
    scale: bool = False  # the paths are multiplied by the value (a factor) instead of set
    missing: str = ""  # what the paper does not give that this stands for ("": printed)

    def overrides(self, cfg, value) -> dict:
        """The ``{table: {key: value}}`` overrides of this assumption at ``value``."""
        out: dict = {}
        for path in self.paths:
            *tables, last = path.split(".")
            obj = cfg
            for t in tables:
                obj = getattr(obj, t)
            v = getattr(obj, last) * value if self.scale else value
            d = out
            for t in tables:
                d = d.setdefault(t, {})
            d[last] = float(v)
        return out


#: The assumptions and their ranges (module docstring).
ASSUMPTIONS = (
    Assumption("move_duration", "move duration", "s", 12.0, (8.0, 10.0, 13.0, 14.0),
               "Figure 3 is only described; 14 s ends the extension at the load step (15 s) "
               "and the retraction at 30 s",
               ("scenario.trajectory.T_extend", "scenario.trajectory.T_retract"),
               missing="the trajectory"),
    Assumption("stroke", "end position", "m", 0.25, (0.15, 0.2, 0.27, 0.29),
               "the distance is not given: 100 to 240 mm of the 300 mm stroke from 50 mm",
               ("scenario.trajectory.x_end",), missing="the trajectory"),
    Assumption("load", "load amplitude", "N", 200.0, (100.0, 150.0, 300.0, 400.0),
               "printed 200 N, called uncertain: half to twice",
               ("scenario.load.amplitude",)),
    Assumption("onset", "disturbance onset", "s", 1.0, (0.0,),
               "the $(t - 1)$ shifts read with the move (1 s, ours) or literally from $t$ = 0",
               ("scenario.onset.time",), missing="when the load and mismatch terms begin"),
    Assumption("shock", "shock amplitude", "N/s", 2.0e4, (5.0e3, 1.0e4, 4.0e4, 8.0e4),
               "not sized by the paper: a quarter to four times ours (its 0.05 s pulse moves "
               "the load force by 160 to 2500 N)", ("scenario.shock.amplitude",),
               missing="the shock's size"),
    Assumption("d1", "Δd̃1 amplitude", "N", 20.0, (10.0, 15.0, 30.0, 40.0),
               "printed 20 N; where it enters (a force in eq. 1) is ours: half to twice",
               ("scenario.d1.amplitude",), missing="where the disturbances enter"),
    Assumption("d2", "Δd̃2 scale", "-", 1.0, (0.5, 0.75, 1.5, 2.0),
               "printed; where it enters (a load-force rate split between the chambers) is "
               "ours: offset and amplitude half to twice",
               ("scenario.d2.offset", "scenario.d2.amplitude"), scale=True,
               missing="where the disturbances enter"),
    Assumption("D_p", "pump displacement", "m^3/rad", 1.6e-7,
               (1.0e-7, 4.0e-7, 8.0e-7, 1.2e-6),
               "not given: 0.6 to 7.5 cm³/rev, a micro pump to beyond the value that C4's "
               r"printed $\|e\|_{\max}$ implies (Table 2's row diagnostics)", ("plant.D_p",),
               missing="the pump displacement"),
)

#: The ranking claims the study marks: claim id -> (metric, who, best).
RANKINGS = {f"ranking.C1_high_best.{k}": (k, "C1-high", True) for k in KEYS + ("e_F_m",)}
RANKINGS["ranking.C4_worst.e_max_m"] = ("e_max_m", "C4", False)


def _side(ratio) -> str:
    if not math.isfinite(ratio):
        return "diverged"
    if ratio < 1.0 / FACTOR:
        return "below"
    if ratio > FACTOR:
        return "above"
    return "within"


def _ranking_true(metrics, metric, who, best) -> bool | None:
    if any(m["status"] != "ok" for m in metrics.values()) or who not in metrics:
        return None
    v = {c: m[metric] for c, m in metrics.items()}
    others = [x for c, x in v.items() if c != who]
    return v[who] < min(others) if best else v[who] > max(others)


def _ratio(m, name, key) -> float:
    return m[key] / paper_row(name)[key] if m["status"] == "ok" else math.nan


@dataclass
class Study:
    """The runs and conclusions of :func:`study` (``to_dict()``: its JSON)."""

    assumptions: tuple
    controllers: tuple
    nominal: dict  # {controller: metrics}
    levels: dict  # {assumption key: [(value, {controller: metrics}), ...]}
    wall_s: float = 0.0
    workers: int = 1
    conclusions: dict = field(default_factory=dict)
    #: Figure 5's excursion ratio C2 / C1-high: {"nominal": r, assumption key: [(value, r)]}.
    figure5: dict = field(default_factory=dict)

    @property
    def runs(self) -> int:
        return len(self.controllers) * (1 + sum(len(v) for v in self.levels.values()))

    def _all(self, key):
        """(value, metrics) over the nominal and every level of assumption ``key``."""
        a = next(x for x in self.assumptions if x.key == key)
        return [(a.nominal, self.nominal)] + list(self.levels[key])

    def ratios(self, name, metric) -> dict:
        """{assumption: [(value, ours/paper), ...]} of one cell, the nominal first."""
        return {a.key: [(v, _ratio(m[name], name, metric)) for v, m in self._all(a.key)]
                for a in self.assumptions}

    def conclude(self) -> dict:
        """Every cell's and ranking's conclusion (module docstring), keyed by claim id."""
        out = {}
        for name in self.controllers:
            for metric in KEYS:
                base = _side(_ratio(self.nominal[name], name, metric))
                dep = {}
                for key, vals in self.ratios(name, metric).items():
                    moved = [v for v, r in vals if _side(r) != base]
                    if moved:
                        dep[key] = {"values": moved, "sides": sorted({_side(r) for _, r in vals})}
                out[f"table2.{name}.{metric}"] = {"nominal": base, "depends_on": dep}
        for cid, (metric, who, best) in RANKINGS.items():
            base = _ranking_true(self.nominal, metric, who, best)
            dep = {}
            for a in self.assumptions:
                moved = [v for v, m in self._all(a.key)
                         if _ranking_true(m, metric, who, best) != base]
                if moved:
                    dep[a.key] = {"values": moved}
            out[cid] = {"nominal": base, "depends_on": dep}
        if self.figure5:
            base = bool(self.figure5["nominal"] >= WILD_FACTOR)
            dep = {a.key: {"values": [v for v, r in self.figure5[a.key]
                                      if bool(r >= WILD_FACTOR) != base]}
                   for a in self.assumptions}
            out["figure5.shock"] = {"nominal": base, "ratio": self.figure5["nominal"],
                                    "depends_on": {k: d for k, d in dep.items() if d["values"]}}
        self.conclusions = out
        return out

    def conclusion(self, claim_id) -> str | None:
        """``robust`` or ``depends on X, Y`` for a claim id of the study, else None."""
        c = self.conclusions.get(claim_id)
        if c is None:
            return None
        if not c["depends_on"]:
            return "robust"
        labels = {a.key: a.label for a in self.assumptions}
        return "depends on " + ", ".join(labels[k] for k in c["depends_on"])

    def counts(self) -> dict:
        """How many cells and rankings are robust and how many depend on an assumption."""
        n = {"robust": 0, "depends": 0}
        for c in self.conclusions.values():
            n["depends" if c["depends_on"] else "robust"] += 1
        return n

    @classmethod
    def from_dict(cls, d) -> "Study":
        """The study of a :meth:`to_dict` document (the assumptions by key from
        :data:`ASSUMPTIONS`), concluded again from its runs' metrics."""
        by = {a.key: a for a in ASSUMPTIONS}
        fig5 = d.get("figure5") or {}
        st = cls(tuple(by[a["key"]] for a in d["assumptions"]), tuple(d["controllers"]),
                 d["nominal"], {k: [(x["value"], x["metrics"]) for x in v]
                                for k, v in d["levels"].items()},
                 d["wall_s"], d["workers"],
                 figure5={k: (v if k == "nominal" else [tuple(x) for x in v])
                          for k, v in fig5.items()})
        st.conclude()
        return st

    def to_dict(self) -> dict:
        return to_jsonable({
            "assumptions": [{"key": a.key, "label": a.label, "unit": a.unit,
                             "nominal": a.nominal, "levels": list(a.levels), "why": a.why,
                             "parameters": list(a.paths), "scaled": a.scale,
                             "missing_from_the_paper": a.missing or None}
                            for a in self.assumptions],
            "controllers": list(self.controllers), "runs": self.runs, "wall_s": self.wall_s,
            "workers": self.workers, "nominal": self.nominal,
            "levels": {k: [{"value": v, "metrics": m} for v, m in vals]
                       for k, vals in self.levels.items()},
            "conclusions": self.conclusions, "figure5": self.figure5,
            "verdicts": {cid: self.conclusion(cid) for cid in self.conclusions},
            "rule": f"a Table 2 cell's side of the paper's value (within {FACTOR:g}x, below, "
                    f"above) or a ranking's truth at every level of every assumption: robust "
                    f"if none changes it, else depends on the assumptions that do",
        })


def study(cfg, controllers=CONTROLLERS, assumptions=ASSUMPTIONS, duration=None, workers=None,
          executor=None, progress=False) -> Study:
    """Run the controllers at every level of every assumption (fast engine) and conclude.

    Parameters
    ----------
    cfg : Config
        Our values of the assumptions (the paper preset).
    duration : float, optional
        Run length [s] (default: the whole scenario).
    workers, executor :
        :func:`eha_analysis.simulation.engine.batch_metrics`'s (default: all cores).

    Examples
    --------
    >>> import eha_analysis as eha
    >>> from eha_analysis.analysis import robustness
    >>> st = robustness.study(eha.load(), duration=2.0, workers=1)
    >>> st.conclusion("ranking.C4_worst.e_max_m").split()[0] in ("robust", "depends")
    True
    """
    t0 = time.perf_counter()
    cases, keys = [], []
    for name in controllers:
        cases.append(engine.prepare(cfg, name, duration=duration))
        keys.append((None, None, name))
    for a in assumptions:
        for v in a.levels:
            try:
                c = cfg.with_overrides(a.overrides(cfg, v))
            except ParameterError as exc:
                raise ParameterError(f"assumption {a.key} = {v:g}: {exc}") from None
            for name in controllers:
                cases.append(engine.prepare(c, name, duration=duration))
                keys.append((a.key, v, name))
    got = engine.batch_metrics(cases, workers=workers, executor=executor, progress=progress)
    fig5 = _figure5(cfg, assumptions, controllers, duration)
    nominal, levels = {}, {a.key: {} for a in assumptions}
    for (key, v, name), m in zip(keys, got):
        if key is None:
            nominal[name] = m
        else:
            levels[key].setdefault(v, {})[name] = m
    st = Study(tuple(assumptions), tuple(controllers), nominal,
               {k: sorted(d.items()) for k, d in levels.items()},
               time.perf_counter() - t0,
               executor.workers if executor is not None else
               (default_workers() if workers is None else workers), figure5=fig5)
    st.wall_s = time.perf_counter() - t0
    st.conclude()
    return st


def _figure5(cfg, assumptions, controllers, duration) -> dict:
    """Figure 5's ratio of C2's to C1-high's pump-speed excursion after the shock at our
    assumptions and at every level ({} when the runs do not reach the shock's window)."""
    sh = cfg.scenario.shock
    end = sh.time + SHOCK_WINDOW_S
    if not (sh.enabled and {"C1-high", "C2"} <= set(controllers)
            and (duration is None or duration >= end)):
        return {}

    def ratio(c):
        return figure5_ratio(c, simulate=engine.simulate)[0]

    out = {"nominal": ratio(cfg)}
    for a in assumptions:
        out[a.key] = [(v, ratio(cfg.with_overrides(a.overrides(cfg, v)))) for v in a.levels]
    return out
