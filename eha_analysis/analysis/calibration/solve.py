"""Calibration: the solve loop (:func:`scipy.optimize.least_squares`) and its result,
:class:`Calibration`.
"""

from __future__ import annotations

import dataclasses
import time as _time
from dataclasses import dataclass, field

import numpy as np

from eha_analysis.analysis.calibration.problem import (
    AT_BOUND,
    CONFIDENCE,
    FD_STEP,
    Problem,
    confidence,
    jacobian,
)
from eha_analysis.analysis.calibration.text import format_value
from eha_analysis.infra.errors import ParameterError
from eha_analysis.infra.parallel import progress_bar


#: Default limit of model evaluations by the optimizer (each is followed by a Jacobian
#: of n further runs, so at most DEFAULT_MAX_EVALS (n + 1) runs).
DEFAULT_MAX_EVALS = 30


@dataclass
class Calibration:
    """The result of :func:`calibrate` (``to_dict``: the JSON document)."""

    problem: Problem
    u_start: np.ndarray
    u: np.ndarray
    r_start: np.ndarray
    r: np.ndarray
    values_start: object
    values_fit: object
    J: np.ndarray
    stats: dict
    evaluations: int
    nfev: int
    njev: int
    status: int
    message: str
    wall_s: float
    settings: dict = field(default_factory=dict)

    @property
    def cost_start(self) -> float:
        """0.5 sum r^2 at the start (scipy's cost)."""
        return 0.5 * float(self.r_start @ self.r_start)

    @property
    def cost(self) -> float:
        return 0.5 * float(self.r @ self.r)

    @property
    def fitted(self) -> list:
        return self.problem.values(self.u)

    def parameters(self) -> list:
        out = []
        for j, (p, v) in enumerate(zip(self.problem.params, self.fitted)):
            iv = self.stats["intervals"][j]
            out.append({"name": p.path, "unit": p.unit, "space": p.space,
                        "bounds": [p.lo, p.hi], "initial": p.initial, "start": p.start,
                        "start_clipped": p.clipped, "value": v, "ci95": iv["ci95"],
                        "std_fitted_coordinate": iv["std_u"],
                        "ci95_note": iv["note"] or (None if iv["ci95"] else self.stats["note"])})
        return out

    def residual_rows(self) -> list:
        return self.problem.target.rows(self.values_start, self.values_fit, self.r_start, self.r)

    def at_bounds(self) -> list:
        """The fitted parameters that ended at a bound, ``[(name, "lower" or "upper",
        bound)]``: not identified by the targets (the optimum lies beyond the range, or the
        targets do not fix the parameter; data in the wrong units end there too)."""
        lo, hi = self.problem.bounds_u()
        out = []
        for j, p in enumerate(self.problem.params):
            tol = AT_BOUND * (hi[j] - lo[j])
            if self.u[j] - lo[j] <= tol:
                out.append((p.path, "lower", p.lo))
            elif hi[j] - self.u[j] <= tol:
                out.append((p.path, "upper", p.hi))
        return out

    @property
    def identified(self) -> bool:
        """No fitted parameter ended at a bound (:meth:`at_bounds`)."""
        return not self.at_bounds()

    def not_identified_text(self) -> str:
        """One line on the parameters that ended at a bound ('' if none)."""
        shown = ", ".join(f"{n} = {b:.4g} (its {side} bound)" for n, side, b in self.at_bounds())
        return (f"not identified: {shown}: the fit ended at the bound, so the targets do not "
                "determine the value inside the range (widen it, add targets, or check the "
                "data's units)") if shown else ""

    def verdict(self) -> str:
        if not self.identified:
            return f"{self.not_identified_text()}; cost {self.cost_start:.3g} -> {self.cost:.3g}"
        parts = []
        for p in self.parameters():
            v, iv = format_value(p["value"], p["ci95"])
            iv = f" {iv} (95 %)" if iv else " (95 % interval not available)"
            name = p["name"].split(".", 1)[1] if p["name"].startswith("plant.") else p["name"]
            parts.append(f"{name} = {v} {p['unit']}{iv}")
        return f"fitted {', '.join(parts)}, cost {self.cost_start:.3g} -> {self.cost:.3g}"

    def to_dict(self) -> dict:
        names = [p.path for p in self.problem.params]
        t = self.problem.target
        corr = self.stats["correlation"]
        return {
            "verdict": self.verdict(),
            "identified": self.identified,
            "at_bounds": [{"name": n, "bound": side, "value": b} for n, side, b in
                          self.at_bounds()],
            "target": {"kind": t.kind, "description": t.describe(),
                       **({"cells": [dataclasses.asdict(c) for c in t.cells],
                           "duration_s": t.duration} if t.kind == "table2" else
                          {"file": t.path, "controller": t.controller, "input": t.input,
                           "signals": list(t.signals), "scale": t.scale,
                           "scale_source": t.scale_source, "samples": len(t.time)})},
            "parameters": self.parameters(),
            "residuals": self.residual_rows(),
            "correlation": {"names": names, "matrix": corr,
                            "note": None if corr is not None else self.stats["note"]},
            "cost_start": self.cost_start, "cost": self.cost,
            "cost_definition": "0.5 sum r^2 (scipy.optimize.least_squares)",
            "m": int(len(self.r)), "n": self.problem.n, "dof": self.stats["dof"],
            "s2": self.stats["s2"], "t_quantile": self.stats["t_quantile"],
            "singular_values": self.stats["singular_values"],
            "jacobian": {"columns": names, "rows": t.names if len(self.r) <= 100 else None,
                         "matrix": self.J if len(self.r) <= 100 else None,
                         "column_norms": np.linalg.norm(self.J, axis=0),
                         "fd_step": f"{FD_STEP:g} x bound width in the fitted coordinate"},
            "confidence_method": (
                f"cov = s^2 (J^T J)^-1 in the fitted (log10 or linear) coordinates, "
                f"s^2 = SSR/(m - n); interval u +- t_{{{0.5 + CONFIDENCE / 2:g}, m-n}} sd, "
                "transformed back (log10 intervals are asymmetric); approximate: linearized "
                "at the solution"),
            "evaluations": self.evaluations, "nfev": self.nfev, "njev": self.njev,
            "optimizer_status": self.status, "optimizer_message": self.message,
            "wall_s": self.wall_s,
            "parameter_digest_start": self.problem.config(self.u_start).digest(),
            "parameter_digest": self.problem.config(self.u).digest(),
            "settings": self.settings,
        }


def check_max_evals(n, label="--max-evals"):
    """Raise :class:`ParameterError` unless ``n`` is a whole number >= 1."""
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise ParameterError(f"{label} {n!r}: must be a whole number >= 1")


class _Evaluator:
    """Residuals and Jacobians for least_squares, remembered per point, with a run counter."""

    def __init__(self, problem, executor, bar):
        self.problem, self.executor, self.bar = problem, executor, bar
        self.memo, self.jmemo = {}, {}
        self.evaluations = 0

    def tick(self):
        self.evaluations += 1
        if self.bar is not None:
            self.bar.update(1)

    def point(self, u):
        key = np.asarray(u, float).tobytes()
        if key not in self.memo:
            if len(self.memo) > 8:
                self.memo.pop(next(iter(self.memo)))
            self.memo[key] = self.problem.evaluate(np.asarray(u, float))
            self.tick()
        return self.memo[key]

    def fun(self, u):
        return self.point(u)[0]

    def jac(self, u):
        key = np.asarray(u, float).tobytes()
        if key not in self.jmemo:
            self.jmemo = {key: jacobian(self.problem, u, self.fun(u), self.executor, self.tick)}
        return self.jmemo[key]


def calibrate(problem: Problem, executor=None, max_evals=DEFAULT_MAX_EVALS, progress=None,
              settings=None) -> Calibration:
    """Fit ``problem`` with ``scipy.optimize.least_squares`` (TRF, bounds).

    Parameters
    ----------
    problem : Problem
    executor : optional
        Executor of :mod:`eha_analysis.analysis.montecarlo` for the Jacobian's columns
        (default: this process).
    max_evals : int
        ``max_nfev`` of least_squares: model evaluations by the optimizer, each
        followed by a Jacobian of n runs.
    progress : bool or None
        tqdm bar on stderr, one tick per run (None: on a terminal only).
    settings : dict, optional
        Recorded in the result (what was asked for).
    """
    from scipy.optimize import least_squares


    check_max_evals(max_evals)
    t0 = _time.perf_counter()
    bar = progress_bar(desc="calibrate", unit="run", progress=progress)
    ev = _Evaluator(problem, executor, bar)
    try:
        u0 = problem.start_u()
        r0, v0 = ev.point(u0)
        lo, hi = problem.bounds_u()
        res = least_squares(ev.fun, u0, jac=ev.jac, bounds=(lo, hi), method="trf",
                            x_scale=hi - lo, max_nfev=int(max_evals))
        u = np.asarray(res.x, float)
        r, v = ev.point(u)
        J = ev.jac(u)
    finally:
        bar.close()
    stats = confidence(problem, u, r, J)
    return Calibration(problem, u0, u, r0, r, v0, v, J, stats, ev.evaluations, int(res.nfev),
                       int(res.njev or 0), int(res.status), str(res.message),
                       _time.perf_counter() - t0, dict(settings or {}))
