"""Calibration target: the paper's Table 2 cells (r_i = w_i ln(ours_i / paper_i))."""

from __future__ import annotations

import dataclasses
import difflib
import math
from dataclasses import dataclass

import numpy as np

from eha_analysis.analysis.printed import paper_row
from eha_analysis.core.params import Config
from eha_analysis.infra import units
from eha_analysis.infra.errors import ParameterError
from eha_analysis.simulation import engine
from eha_analysis.simulation.controllers import CONTROLLERS


#: Table 2 metric names of --cells and their keys in the metrics (SI units).
METRICS = {"e_max": "e_max_m", "e_1": "e_1_m_s", "e_s": "e_s_m"}
METRIC_UNITS = {k: units.METRIC_UNITS[v] for k, v in METRICS.items()}


@dataclass(frozen=True)
class Cell:
    """One Table 2 cell: controller, metric (e_max, e_1, e_s), the paper's value (SI), weight."""

    controller: str
    metric: str
    paper: float
    weight: float = 1.0

    @property
    def name(self) -> str:
        return f"{self.controller}.{self.metric}"

    @property
    def unit(self) -> str:
        return METRIC_UNITS[self.metric]


ALL_CELLS = tuple(f"{c}.{m}" for c in CONTROLLERS for m in METRICS)


def parse_cells(names, weights=None, where="--cells", wwhere="--weight") -> tuple:
    """:class:`Cell` objects for names ``CONTROLLER.METRIC`` (None: all 15) and weights."""
    names = list(ALL_CELLS if names is None else names)
    if not names:
        raise ParameterError(f"{where}: no cells given (e.g. C4.e_max,C4.e_1)")
    cells = []
    for name in names:
        ctrl, sep, metric = name.strip().rpartition(".")
        if not sep:
            raise ParameterError(f"{where} {name!r}: expected CONTROLLER.METRIC, e.g. C4.e_max")
        if ctrl not in CONTROLLERS:
            hint = difflib.get_close_matches(ctrl, CONTROLLERS, n=1, cutoff=0.5)
            tip = f"; did you mean '{hint[0]}'?" if hint else ""
            raise ParameterError(f"{where} {name}: unknown controller {ctrl!r}{tip} (allowed: "
                                 f"{', '.join(CONTROLLERS)})")
        if metric not in METRICS:
            hint = difflib.get_close_matches(metric, METRICS, n=1, cutoff=0.5)
            tip = f"; did you mean '{hint[0]}'?" if hint else ""
            raise ParameterError(f"{where} {name}: unknown metric {metric!r}{tip} (allowed: "
                                 f"{', '.join(METRICS)})")
        if any(c.name == f"{ctrl}.{metric}" for c in cells):
            raise ParameterError(f"{where} {name}: given twice")
        cells.append(Cell(ctrl, metric, float(paper_row(ctrl)[METRICS[metric]])))
    weights = dict(weights or {})
    for name, w in weights.items():
        if not any(c.name == name for c in cells):
            raise ParameterError(f"{wwhere} {name}={w!r}: not among the fitted cells "
                                 f"({', '.join(c.name for c in cells)})")
        if isinstance(w, bool) or not isinstance(w, (int, float)) or not math.isfinite(w) \
                or w <= 0:
            raise ParameterError(f"{wwhere} {name}={w!r}: a weight must be a finite number > 0")
    return tuple(dataclasses.replace(c, weight=float(weights.get(c.name, 1.0))) for c in cells)


def _diverged_error(params, values, reason) -> ParameterError:
    shown = ", ".join(f"{p.path} = {v:.6g}" for p, v in zip(params, values))
    return ParameterError(f"at {shown}: {reason}; narrow the --fit bounds")


@dataclass(frozen=True)
class Table2Target:
    """The paper's Table 2 cells; residual w ln(ours/paper) per cell.

    Only the controllers of the cells are run (paper gains, ideal sensors), for
    ``duration`` seconds (None: the whole scenario).
    """

    cells: tuple
    duration: float | None = None

    kind = "table2"

    @property
    def controllers(self) -> tuple:
        return tuple(c for c in CONTROLLERS if any(x.controller == c for x in self.cells))

    @property
    def names(self) -> list:
        return [c.name for c in self.cells]

    def describe(self) -> str:
        return (f"Table 2 cells {', '.join(self.names)} (residual = weight ln(ours/paper); "
                f"paper ||e||_1 read as mm s)")

    def evaluate(self, cfg: Config, gains, params, values):
        """(residuals, our value per cell) for one parameter set."""

        got = {}  # the controllers' runs in one lock-step batch (each its single run's metrics)
        cases = [engine.prepare(cfg, name, duration=self.duration) for name in self.controllers]
        for name, m in zip(self.controllers, engine.batch_metrics(cases, workers=1)):
            if m["status"] != "ok":
                raise _diverged_error(params, values, m["reason"])
            got[name] = m
        ours = np.array([got[c.controller][METRICS[c.metric]] for c in self.cells])
        if np.any(ours <= 0):
            bad = [c.name for c, v in zip(self.cells, ours) if v <= 0]
            raise ParameterError(f"Table 2 cells {', '.join(bad)}: our value is 0, so "
                                 "ln(ours/paper) is undefined (a run too short?)")
        w = np.array([c.weight for c in self.cells])
        paper = np.array([c.paper for c in self.cells])
        return w * np.log(ours / paper), ours

    def rows(self, start_values, fitted_values, r0, r1) -> list:
        """Residual table: target, unit, reference (paper), start, fitted, weight, residual."""
        return [{"target": c.name, "unit": c.unit, "reference": c.paper,
                 "start": float(a), "fitted": float(b), "weight": c.weight,
                 "residual_start": float(x), "residual": float(y)}
                for c, a, b, x, y in zip(self.cells, start_values, fitted_values, r0, r1)]
