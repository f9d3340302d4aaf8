"""Calibration problem: parameters and target, the residual, its forward-difference
Jacobian and the confidence intervals from the linearization.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from eha_analysis.analysis.calibration.paths import apply_values
from eha_analysis.core.params import Config
from eha_analysis.infra.parallel import run_tasks


#: Forward-difference step of the Jacobian, as a fraction of each parameter's bound width
#: in the fitted coordinate (log10 or linear).
FD_STEP = 1e-6
#: Confidence level of the intervals.
CONFIDENCE = 0.95


#: Singular values of J below this fraction of the largest count as zero (J^T J singular).
RCOND = 1e-10
#: A fitted value within this fraction of its bounds' width (fitted coordinate) of a bound
#: ended at it: not identified (:meth:`Calibration.at_bounds`).
AT_BOUND = 1e-6


@dataclass(frozen=True)
class Problem:
    """What is fitted (parameters), to what (target), starting from which parameter set."""

    base: Config
    params: tuple
    target: object  # Table2Target | SeriesTarget
    controller: str | None = None  # the series' controller (gains fitted); None for Table 2

    @property
    def n(self) -> int:
        return len(self.params)

    def bounds_u(self):
        lo = np.array([p.to_u(p.lo) for p in self.params], float)
        hi = np.array([p.to_u(p.hi) for p in self.params], float)
        return lo, hi

    def start_u(self) -> np.ndarray:
        return np.array([p.to_u(p.start) for p in self.params], float)

    def values(self, u) -> list:
        return [float(p.from_u(x)) for p, x in zip(self.params, u)]

    def evaluate(self, u):
        """(residual vector, model values) at fitted coordinates ``u``."""
        values = self.values(u)
        cfg, gains = apply_values(self.base, self.controller, self.params, values)
        return self.target.evaluate(cfg, gains, self.params, values)

    def config(self, u) -> Config:
        """The parameter set at ``u`` (fitted controller gains are not part of it)."""
        return apply_values(self.base, self.controller, self.params, self.values(u))[0]


def residual_task(problem: Problem, u) -> np.ndarray:
    """Worker task: the residual vector at ``u`` (a Jacobian column's run)."""
    return problem.evaluate(np.asarray(u, float))[0]


def fd_steps(problem: Problem, u) -> np.ndarray:
    """Forward-difference steps: FD_STEP x bound width, backward where u + h passes the bound."""
    lo, hi = problem.bounds_u()
    h = FD_STEP * (hi - lo)
    return np.where(u + h > hi, -h, h)


def jacobian(problem: Problem, u, f0, executor=None, tick=None) -> np.ndarray:
    """Forward-difference Jacobian d r / d u (m x n), one column per task on ``executor``.

    Without an executor the columns run in this process, in order. ``tick`` is
    called once per finished column (the progress bar).
    """
    u = np.asarray(u, float)
    h = fd_steps(problem, u)
    tasks = {}
    for j in range(problem.n):
        uj = u.copy()
        uj[j] += h[j]
        tasks[j] = (problem, uj)
    J = np.empty((len(f0), problem.n))
    with run_tasks(residual_task, tasks, executor) as results:
        for j, fj in results:
            J[:, j] = (fj - f0) / h[j]
            if tick is not None:
                tick()
    return J


def confidence(problem: Problem, u, r, J) -> dict:
    """Approximate 95 % intervals, covariance and correlation at the solution.

    Returns ``{"intervals": [per parameter: ci95 (or None), std_u, note],
    "correlation": matrix or None, "s2", "dof", "singular_values", "note"}``
    (see the module docstring for what the interval means and when it is not valid).
    """
    from scipy.stats import t as student_t

    m, n = J.shape
    dof = m - n
    names = [p.path for p in problem.params]
    _, sv, Vt = np.linalg.svd(J, full_matrices=False)
    small = [k for k in range(n) if k >= len(sv) or sv[k] <= RCOND * (sv[0] if len(sv) else 0)]
    note = None
    cov_unit = corr = None
    if small:
        zero = [nm for j, nm in enumerate(names) if not np.any(J[:, j])]
        if m < n:
            note = (f"{m} residual(s) for {n} parameters: J^T J is singular, the targets "
                    "cannot determine all parameters")
        elif zero:
            note = (f"J^T J is singular: {', '.join(zero)} does not change the residuals "
                    "(not identifiable from these targets)")
        else:
            v = Vt[small[-1]]
            combo = " ".join(f"{c:+.2f} {nm}" for c, nm in zip(v, names) if abs(c) >= 0.05)
            note = (f"J^T J is singular (singular values of J below {RCOND:g} x the largest): "
                    f"the combination {combo} (fitted coordinates) does not change the "
                    "residuals, so these parameters are not separately identifiable from "
                    "these targets")
    else:
        cov_unit = (Vt.T / sv ** 2) @ Vt  # (J^T J)^-1
        d = np.sqrt(np.diag(cov_unit))
        corr = cov_unit / np.outer(d, d)
    ssr = float(r @ r)
    s2 = ssr / dof if dof > 0 else None
    if dof <= 0 and note is None:
        note = (f"{m} residual(s) for {n} parameter(s): no residual degrees of freedom, so "
                "s^2 = SSR/(m - n) and the interval are undefined (an exactly determined fit)")
    tq = float(student_t.ppf(0.5 + CONFIDENCE / 2, dof)) if dof > 0 else None
    lo_u, hi_u = problem.bounds_u()
    intervals = []
    for j, p in enumerate(problem.params):
        item = {"ci95": None, "std_u": None, "note": None}
        if cov_unit is not None and s2 is not None:
            sd = math.sqrt(s2 * cov_unit[j, j])
            with np.errstate(over="ignore"):
                a, b = float(p.from_u(u[j] - tq * sd)), float(p.from_u(u[j] + tq * sd))
            if not (math.isfinite(a) and math.isfinite(b)):
                item.update(std_u=sd, note="the interval exceeds the floating-point range "
                                           "(the parameter is not identified)")
                intervals.append(item)
                continue
            item.update(ci95=[a, b], std_u=sd, note=None)
            at = abs(u[j] - lo_u[j]) <= AT_BOUND * (hi_u[j] - lo_u[j]) or \
                abs(u[j] - hi_u[j]) <= AT_BOUND * (hi_u[j] - lo_u[j])
            if at:
                item["note"] = "at a bound: the interval assumes an interior optimum"
        intervals.append(item)
    return {"intervals": intervals, "correlation": corr, "s2": s2, "dof": dof,
            "t_quantile": tq, "singular_values": sv, "note": note}
