"""Theorem 1: the bound across observer gains (:func:`theorem1_gain_study`)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from eha_analysis.analysis import events
from eha_analysis.analysis.eso_error import formula_validity
from eha_analysis.analysis.theorem1.check import theorem1_check
from eha_analysis.infra.errors import EHAError, ParameterError
from eha_analysis.infra.files import to_jsonable
from eha_analysis.infra.parallel import progress_bar
from eha_analysis.simulation.closedloop import simulate
from eha_analysis.simulation.controllers import BacksteppingGains, paper_gains
from eha_analysis.simulation.observers import ESOGains


def default_runner():
    """The closed-loop runner: :func:`eha_analysis.simulation.closedloop.simulate`."""
    return simulate


@dataclass
class GainStudy:
    """Theorem 1 over a grid of observer gains: analytic verdicts and measured/bound ratios."""

    controller: str
    duration: float
    dt: float
    alpha1s: tuple
    alpha2s: tuple
    eps1s: tuple
    points: list  # one dict per (eps1, alpha2, alpha1)

    def to_dict(self):
        return to_jsonable({"controller": self.controller, "duration_s": self.duration,
                          "dt_s": self.dt, "alpha1": list(self.alpha1s),
                          "alpha2": list(self.alpha2s), "eps1": list(self.eps1s),
                          "points": self.points,
                          "note": "ratio = measured sup|e| / bound over the run's window; "
                                  "null = not finite (unstable Euler observer)"})


#: The largest |z1| [m] of a gain-study run whose closed loop counts as on track (ours: 1 mm,
#: some 13 times C1-high's largest tracking error on the paper scenario).
Z1_LIMIT_M = 1e-3


def theorem1_gain_study(cfg, controller="C1-high", alpha1s=(6.0, 10.8, 16.0),
                        alpha2s=(10.0, 20.8, 50.0), eps1s=(0.005, 0.01, 0.02), duration=3.0,
                        runner=None, progress=None, settle=events.SETTLE_S,
                        z1_limit=Z1_LIMIT_M) -> GainStudy:
    """Run the grid (skipping unstable Euler observers) and compare measured errors to the bounds.

    ``runner(cfg, controller, gains=..., duration=...)`` returns a RunResult
    (default :func:`eha_analysis.simulation.closedloop.simulate`). Each point records the
    analytic verdict (:func:`formula_validity`) and, per observer,
    ``measured / theorem1_bound`` and ``measured / discrete_bound`` of the 1 kHz observer and
    ``ratio_continuous`` of the continuous one (each at its binding segment). Runs that
    diverge are recorded with their error message; a run whose tracking error
    exceeds ``z1_limit`` [m] gets ``loop_ok = False`` (the closed loop is
    unstable or far off: its M is huge and the ratios say little).

    Parameters
    ----------
    cfg : Config
        Parameter set the paper scenario runs on.
    controller : str
        A controller with the ESOs: 'C1-high' (default), 'C1-low' or 'C2'.
    alpha1s : sequence of float
        First observer gains of the grid [-].
    alpha2s : sequence of float
        Second observer gains of the grid [-].
    eps1s : sequence of float
        Small constants of the grid [s].
    duration : float
        Length of each run [s] (default 3 s).
    runner : callable, optional
        ``runner(cfg, controller, gains=..., duration=...)`` -> RunResult (default: the
        python-control reference).
    progress : bool, optional
        tqdm bar on stderr: None (default) on a terminal only, True always, False never.
    settle : float
        The event policy's settle time [s] of each check (:func:`theorem1_check`).
    z1_limit : float
        Tracking error [m] above which a run's loop is not ok (default 1 mm).

    Returns
    -------
    GainStudy
        One point per grid point: the analytic verdict, whether it ran, and the
        measured-to-bound ratios per observer.

    Examples
    --------
    >>> import eha_analysis as eha
    >>> st = eha.theorem1_gain_study(eha.load(), alpha1s=(10.8,), alpha2s=(20.8,),
    ...                              eps1s=(0.005,), duration=2.0, runner=eha.simulate)
    >>> len(st.points)
    1
    """

    base = paper_gains(controller)
    if not isinstance(base, BacksteppingGains):
        raise ParameterError(f"--controller {controller}: has no extended state observers")
    runner = runner or default_runner()
    dt = cfg.simulation.dt
    grid = [(e, b, a) for e in eps1s for b in alpha2s for a in alpha1s]
    pts = []
    for e, b, a in progress_bar(grid, desc="theorem1 gain study", unit="run",
                                progress=progress):
        v = formula_validity(a, b, e, dt)
        pt = {"alpha1": a, "alpha2": b, "eps1": e, **{k: v[k] for k in (
            "continuous_valid", "discrete_valid", "discrete_stable", "l1_over_dc_continuous",
            "l1_over_dc_discrete", "zeta")}, "ran": False}
        if v["discrete_stable"]:
            gains = dataclasses.replace(base, observer=ESOGains(a, b, e))
            try:
                run = runner(cfg, controller, gains=gains, duration=duration)
                res = theorem1_check(run, settle=settle, split_held_input=False,
                                     halving=False)
            except EHAError as exc:
                pt["error"] = str(exc)
            else:
                pt["ran"] = True
                pt["max_abs_z1_m"] = z1 = float(np.max(np.abs(run.z1)))
                pt["max_abs_w_rad_s"] = float(np.max(np.abs(run.signals["w"])))
                pt["loop_ok"] = bool(z1 <= z1_limit)
                for o in res.observers:
                    th = o.verdicts["theorem"]
                    pt[o.name] = {"M": o.M, "measured": o.measured,
                                  "theorem1_bound": o.theorem1_bound,
                                  "discrete_bound": o.discrete_bound,
                                  "ratio_theorem1": o.measured / o.theorem1_bound,
                                  "ratio_discrete": o.measured / o.discrete_bound,
                                  "ratio_continuous": th["ratio"],
                                  "holds": o.holds}
        pts.append(pt)
    return GainStudy(controller, duration, dt, tuple(alpha1s), tuple(alpha2s), tuple(eps1s), pts)


#: The former name of :func:`theorem1_gain_study` (the command line and the report use it).
gain_study = theorem1_gain_study
