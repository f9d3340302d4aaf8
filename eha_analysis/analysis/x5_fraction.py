r"""A diagnostic of the open C1 cells: C1 compensating only a fraction of the estimate x5-hat.

The law is C1's, eqs. (12)-(17) as corrected (:func:`~eha_analysis.simulation.controllers.backstepping_law`),
with the compensator-disturbance estimate entering eq. (17) scaled by a fraction f:

.. math::

   w = \frac{1}{\hat\beta D_p}\Big(\hat\alpha x_2 + \dot F_{Ld} + f\,\hat x_5 - k_3 z_3
        - \frac{z_3}{4\varepsilon_3}\Big)

f = 1 is C1 itself (bitwise the same run, tested); f < 1 leaves (1 - f) x5-hat of
the compensator disturbance x5 uncompensated. Nothing in the paper says its C1
did this: the fraction is a measured lead, not a mechanism. It is fitted by
:func:`eha_analysis.analysis.calibration.calibrate` to the paper's C1 rows
(:func:`fit`): one f for both gain sets, to the ||e||_max and ||e||_1 cells of
C1-high and C1-low (the ||e||_s cells are one sample each and hinge on the
instant; they are reported at the fitted f, not fitted).

The controller is a :class:`~eha_analysis.simulation.user.UserController`
(``eha_analysis.analysis.x5_fraction:C1_X5``), so both engines run it; its ESOs are
the paper's, its gains C1-high's unless given.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from eha_analysis.analysis import calibration
from eha_analysis.analysis.printed import paper_row
from eha_analysis.core import generated, variables
from eha_analysis.infra.errors import ParameterError
from eha_analysis.infra.jit import njit
from eha_analysis.simulation import engine, user
from eha_analysis.simulation.controllers import backstepping_law, paper_gains
from eha_analysis.simulation.observers import ESOGains
from eha_analysis.simulation.user import UserController, check_gains, gain

_FN = generated.compiled()
_CM_ALPHA, _CM_BETA = _FN.cm_alpha, _FN.cm_beta
#: Where the controller model's parameter vector starts in the step's ``params``.
_P0 = 9


@dataclass(frozen=True)
class X5FractionGains:
    """C1's gains and the fraction of x5-hat its law uses (the rest stays uncompensated)."""

    k1: float = gain(30.0, "1/s", "position error rate (eq. 12)")
    k2: float = gain(80.0, "1/s", "velocity error rate (eq. 14)")
    k3: float = gain(200.0, "1/s", "load-force error rate (eq. 17)")
    eps2: float = gain(0.001, "N m/s", "robust term of eq. (14): -z2/(4 eps2)")
    eps3: float = gain(0.001, "N^2/s", "robust term of eq. (17): -z3/(4 eps3)")
    x5_fraction: float = gain(1.0, "-", "fraction of x5-hat the law of eq. (17) compensates",
                              allowed=(0.0, 2.0))
    observer: ESOGains = field(default_factory=ESOGains)

    def __post_init__(self):
        check_gains(self)


# not cached on disk: it calls the generated model's functions (_CM_ALPHA, _CM_BETA), and
# numba's cache of a function keys on its own file only, so a cached copy would keep calling
# a generated module of an earlier model (ModuleNotFoundError once that model changed); the
# user loop that calls it has its own key, which covers the model
@njit(cache=False)
def x5_fraction_step(state, meas, ref, est, params, dt):
    """C1's law (:func:`backstepping_law`) with ``params[8]`` x x5-hat in eq. (17)."""
    y1 = meas[0]
    pcm = params[_P0:]
    w = backstepping_law(y1, meas[1], meas[2], est[1], params[8] * est[3],
                         (ref[0], ref[1], ref[2], ref[3]), params[0], params[1], params[2],
                         params[3], params[4], True, params[5], params[6],
                         _CM_ALPHA(y1, pcm)[0], _CM_BETA(y1, pcm)[0], params[7])[0]
    return state, w


def _parameters(cfg, g):
    cm = cfg.controller_model
    return np.concatenate([[g.k1, g.k2, g.k3, g.eps2, g.eps3, cm.m_L, cm.B_m, cm.D_p,
                            g.x5_fraction], variables.param_vector(cm)])


#: The spec both engines resolve the controller by.
SPEC = "eha_analysis.analysis.x5_fraction:C1_X5"
C1_X5 = user.register(UserController(
    name="C1-x5f", gains=X5FractionGains, step=x5_fraction_step, parameters=_parameters,
    uses_observers=True,
    description="C1 (ESO backstepping) compensating a fraction of the estimate x5-hat"),
    spec=SPEC)

#: The rows the fraction is fitted to (one fraction for both) and the cells.
ROWS = ("C1-high", "C1-low")
FIT_CELLS = tuple(f"{c}.{m}" for c in ROWS for m in ("e_max", "e_1"))
#: The two sides of f = 1 fitted apart [-] (start: the middle of each): a fraction below 1
#: leaves (1 - f) x5-hat uncompensated, one above over-compensates by (f - 1) x5-hat; the
#: error grows with |1 - f| either way, so each side has its own best f.
SIDES = {"under": (0.8, 1.0), "over": (1.0, 1.2)}


def gains_for(controller: str, fraction: float) -> X5FractionGains:
    """The gains of paper controller ``controller`` (C1-high or C1-low) with ``fraction``."""
    pg = paper_gains(controller)
    return X5FractionGains(k1=pg.k1, k2=pg.k2, k3=pg.k3, eps2=pg.eps2, eps3=pg.eps3,
                           x5_fraction=float(fraction), observer=pg.observer)


@dataclass(frozen=True)
class FractionTarget(calibration.Table2Target):
    """The paper's C1 cells with C1 run at the fitted fraction of x5-hat (the fit's only
    parameter, ``controller.x5_fraction``); residual w ln(ours/paper) as for Table 2."""

    def describe(self) -> str:
        return ("Table 2 cells " + ", ".join(self.names) + " of C1 using a fraction of x5-hat "
                "(residual = weight ln(ours/paper); paper ||e||_1 read as mm s)")

    def evaluate(self, cfg, gains, params, values):
        got = row_metrics(cfg, values[0], self.duration, self.controllers)
        ours = np.array([got[c.controller][calibration.METRICS[c.metric]] for c in self.cells])
        return np.array([c.weight for c in self.cells]) * np.log(
            ours / np.array([c.paper for c in self.cells])), ours


def row_metrics(cfg, fraction, duration=None, rows=ROWS) -> dict:
    """Table 2 metrics of the C1 rows run with ``fraction`` of x5-hat (fast engine)."""
    out = {}  # the rows' runs in one lock-step batch (each its single run's metrics)
    cases = [engine.prepare(cfg, SPEC, gains=gains_for(name, fraction), duration=duration)
             for name in rows]
    for name, m in zip(rows, engine.batch_metrics(cases, workers=1)):
        if m["status"] != "ok":
            raise ParameterError(f"{name} with x5_fraction = {fraction:.6g}: {m['reason']}")
        out[name] = m
    return out


def fit(cfg, bounds, duration=None, max_evals=calibration.DEFAULT_MAX_EVALS):
    """The fraction of x5-hat within ``bounds`` that brings C1's ||e||_max and ||e||_1 cells
    (both gain sets) closest to the paper's: :func:`eha_analysis.analysis.calibration.calibrate`
    (least squares on the log ratios, log10 coordinates, approximate 95 % interval)."""
    lo, hi = bounds
    problem = calibration.Problem(
        cfg, (calibration.FitParam("controller.x5_fraction", lo, hi, 0.5 * (lo + hi), "-"),),
        FractionTarget(calibration.parse_cells(FIT_CELLS), duration))
    return calibration.calibrate(problem, max_evals=max_evals, progress=False,
                                 settings={"fit": {"controller.x5_fraction": [lo, hi]},
                                           "cells": list(FIT_CELLS)})


def diagnostic(cfg, duration=None) -> dict:
    """Both fits (:data:`SIDES`) and both C1 rows at the better one.

    Returns ``fraction`` (the better side's), ``side``, ``ci95``, ``cost``, ``metrics``
    {row: Table 2 metrics at the fraction}, ``ratio`` {row: {metric: ours/paper}},
    ``sides`` {side: fraction, ci95, cost, ratios of the fitted cells} and the better
    fit's ``calibration`` document.
    """
    fits = {side: fit(cfg, b, duration) for side, b in SIDES.items()}
    sides = {side: {"bounds": list(SIDES[side]), "fraction": float(c.fitted[0]),
                    "ci95": c.parameters()[0]["ci95"], "cost": c.cost,
                    "evaluations": c.evaluations,
                    "ratios": {r["target"]: r["fitted"] / r["reference"]
                               for r in c.residual_rows()}} for side, c in fits.items()}
    best = min(sides, key=lambda k: sides[k]["cost"])
    f = sides[best]["fraction"]
    got = row_metrics(cfg, f, duration)
    ratio = {n: {k: got[n][k] / paper_row(n)[k] for k in ("e_max_m", "e_1_m_s", "e_s_m")}
             for n in got}
    return {"fraction": f, "side": best, "ci95": sides[best]["ci95"],
            "cost": sides[best]["cost"], "cells": list(FIT_CELLS), "metrics": got,
            "ratio": ratio, "sides": sides, "calibration": fits[best].to_dict()}
