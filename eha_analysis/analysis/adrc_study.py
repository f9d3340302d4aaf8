r"""Gain study of C5 (ADRC): where the retraction's limit cycle starts, and why the chosen point is safe.

C5's gains follow Gao's bandwidth parameterization
(:class:`~eha_analysis.simulation.controllers.ADRCGains`): observer bandwidth
:math:`\omega_o` (both ESO poles at :math:`-\omega_o`) and controller bandwidth
:math:`\omega_c`. This study runs the paper scenario on a grid of
:math:`(\omega_o, \omega_c)` with the fast engine and measures, per point:

* the oscillation index of the pump speed in the retraction
  (:func:`eha_analysis.analysis.table2.oscillation`: RMS of w minus its 25 ms
  moving average, largest 0.5 s window) and whether it is a limit cycle;
* the Table 2 metrics;
* the gain margin and sensitivity peak of the linearized sampled-data loop
  (:func:`eha_analysis.analysis.margins.loop_analysis`, the ESO and the feedback in
  fal's linear zone, the TD outside the loop) at the operating point where
  the plant's hydraulic mode is lowest: retracting at :data:`CRITICAL_POSITION`
  (x_L = 0, 191.5 rad/s for the paper preset), holding the load amplitude.

The first-order model x1' = b0 w + f leaves the hydraulic mode out; the ESO
lumps it into f. As omega_o approaches the mode, the loop's gain margin at
the mode falls to 1, and the nonlinear plant (the valve switching between
the chambers in the retraction) oscillates: the grid shows the two edges
together.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from eha_analysis.analysis import linear, margins
from eha_analysis.analysis import table2 as comparison
from eha_analysis.core.params import Config
from eha_analysis.infra.errors import SimulationDiverged
from eha_analysis.infra.files import to_jsonable
from eha_analysis.infra.parallel import progress_bar, run_tasks
from eha_analysis.simulation.controllers import paper_gains
from eha_analysis.simulation.engine import simulate

#: Default grid [rad/s]: observer bandwidths and controller bandwidths.
OMEGA_O = (25.0, 50.0, 75.0, 100.0, 125.0, 150.0, 200.0)
OMEGA_C = (5.0, 12.5, 25.0, 45.0)
#: Where the full plant's hydraulic natural frequency is lowest (retracting, x_L = 0 m).
CRITICAL_POSITION = 0.0
CRITICAL_DIRECTION = "retract"


def _point(cfg: Config, omega_o: float, omega_c: float, duration=None) -> dict:
    """One grid point: the run's oscillation and metrics, and the linear loop's margins."""

    g = dataclasses.replace(paper_gains("C5"), omega_o=float(omega_o), omega_c=float(omega_c))
    out = {"omega_o_rad_s": float(omega_o), "omega_c_rad_s": float(omega_c)}
    try:
        run = simulate(cfg, "C5", gains=g, duration=duration)
        osc = comparison.oscillation(run, cfg)
        m = run.metrics()
        out.update({"status": "ok", "oscillation_rad_s": osc["index_rad_s"],
                    "limit_cycle": osc["limit_cycle"], "valve_switches": osc["valve_switches"],
                    "e_max_m": m["e_max_m"], "e_1_mm_s": m["e_1_mm_s"], "e_F_m": m["e_F_m"],
                    "threshold_rad_s": osc["threshold_rad_s"]})
    except SimulationDiverged as exc:
        out.update({"status": "diverged", "reason": str(exc), "limit_cycle": True,
                    "oscillation_rad_s": math.inf})
    lp = margins.loop_analysis(cfg, "C5", CRITICAL_POSITION, direction=CRITICAL_DIRECTION,
                              gains=g)
    # an unstable loop has no gain margin (python-control reports inf): None
    out.update({"gain_margin": lp.gain_margin_upper if lp.stable else None,
                "Ms": lp.Ms if lp.stable else None,
                "delay_margin_s": lp.delay_margin_s if lp.stable else None,
                "linear_stable": bool(lp.stable)})
    return out


def _chunk(cfg, points, duration):
    return [_point(cfg, wo, wc, duration) for wo, wc in points]


@dataclass
class ADRCStudy:
    """The grid and its measurements (``points``: one dict per (omega_o, omega_c))."""

    omega_o: tuple
    omega_c: tuple
    points: list
    chosen: dict
    omega_h_min_rad_s: float
    duration_s: float

    def point(self, omega_o, omega_c) -> dict:
        return next(p for p in self.points if p["omega_o_rad_s"] == omega_o
                    and p["omega_c_rad_s"] == omega_c)

    def onset(self) -> dict:
        """Per omega_c: the smallest omega_o with a limit cycle (None if none on the grid)."""
        out = {}
        for wc in self.omega_c:
            cyc = [wo for wo in self.omega_o if self.point(wo, wc)["limit_cycle"]]
            out[wc] = min(cyc) if cyc else None
        return out

    def to_dict(self) -> dict:
        return to_jsonable({"omega_o_rad_s": list(self.omega_o),
                          "omega_c_rad_s": list(self.omega_c), "points": self.points,
                          "chosen": self.chosen, "omega_h_min_rad_s": self.omega_h_min_rad_s,
                          "duration_s": self.duration_s,
                          "cycle_onset_omega_o_rad_s": {str(k): v for k, v in
                                                        self.onset().items()}})


def lowest_hydraulic_frequency(cfg: Config) -> float:
    """Lowest natural frequency [rad/s] of the full plant's w -> x1 along the stroke (both
    valve branches, at rest without load)."""

    st = linear.stroke_study(cfg, models=("full",))
    return float(np.nanmin([st.series("full", d, "natural_frequency_rad_s")
                            for d in linear.DIRECTIONS]))


def adrc_study(cfg: Config, omega_o=OMEGA_O, omega_c=OMEGA_C, duration=None, executor=None,
               progress=None) -> ADRCStudy:
    """Run the grid (fast engine; ``executor`` as in :mod:`eha_analysis.infra.parallel`).

    The chosen point (the defaults of :class:`~eha_analysis.simulation.controllers.ADRCGains`)
    is added to the grid if it is not on it.

    Parameters
    ----------
    cfg : Config
        Parameter set the paper scenario runs on.
    omega_o : sequence of float
        Observer bandwidths of the grid [rad/s] (default :data:`OMEGA_O`).
    omega_c : sequence of float
        Controller bandwidths of the grid [rad/s] (default :data:`OMEGA_C`).
    duration : float, optional
        Run length [s] (default: the whole scenario).
    executor : LocalExecutor or DaskExecutor, optional
        Runs the grid's chunks in parallel (default: in this process).
    progress : bool, optional
        tqdm bar on stderr: None (default) on a terminal only, True always, False never.

    Returns
    -------
    ADRCStudy
        The grid's points (oscillation index, limit cycle, Table 2 metrics, loop margins)
        and the chosen point (``chosen``).

    Examples
    --------
    >>> import eha_analysis as eha
    >>> st = eha.adrc_study(eha.load(), omega_o=(50.0,), omega_c=(12.5,))
    >>> st.chosen["limit_cycle"]
    False
    """

    g = paper_gains("C5")
    wos = tuple(sorted(set(map(float, omega_o)) | {g.omega_o}))
    wcs = tuple(sorted(set(map(float, omega_c)) | {g.omega_c}))
    grid = [(wo, wc) for wo in wos for wc in wcs]
    chunk = max(1, len(grid) // 8)
    tasks = {k: (cfg, grid[k:k + chunk], duration) for k in range(0, len(grid), chunk)}
    pts = []
    with progress_bar(total=len(grid), desc="C5 gain study", unit="run",
                      progress=progress) as bar, run_tasks(_chunk, tasks, executor) as results:
        for _, res in results:
            pts += res
            bar.update(len(res))
    pts.sort(key=lambda p: (p["omega_o_rad_s"], p["omega_c_rad_s"]))
    T = cfg.simulation.duration if duration is None else duration
    study = ADRCStudy(wos, wcs, pts, {}, lowest_hydraulic_frequency(cfg), float(T))
    study.chosen = study.point(g.omega_o, g.omega_c)
    return study


