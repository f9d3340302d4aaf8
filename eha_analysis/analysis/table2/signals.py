"""Table 2: what the verdicts read in a run's signals (event windows, the error by window,
the pre-move state, the retraction's oscillation).
"""

from __future__ import annotations

import numpy as np

from eha_analysis.analysis import events
from eha_analysis.core.params import Config
from eha_analysis.core.scenario import reference_array, scenario_vector


#: Oscillation index [rad/s] above which the retraction's pump speed counts as a limit
#: cycle, as a fraction of the feedforward pump speed at the reference's peak speed.
LIMIT_CYCLE_FRACTION = 0.02


def event_windows(cfg: Config, width=events.TRACKING_SETTLE_S):
    """Time windows [s] of the tracking-error diagnostics: the scenario's events
    (:func:`eha_analysis.analysis.events.scenario_events`: the disturbance onset with the move,
    the load step, the shock pulse), each to ``width`` after its end."""
    return [(a, b) for a, b, _ in events.windows(cfg, width)]


def event_mask(cfg: Config, t) -> np.ndarray:
    """True at the samples ``t`` [s] inside an event window (:func:`event_windows`) or in
    the start-up."""
    return events.inside(cfg, t, events.TRACKING_SETTLE_S)


def error_by_window(cfg: Config, run_result) -> dict:
    """max |z1| [m] within the event windows and away from them (the "smooth" parts)."""
    a = np.abs(run_result.z1)
    inside = event_mask(cfg, run_result.time)
    return {"events_m": float(a[inside].max()) if inside.any() else 0.0,
            "smooth_m": float(a[~inside].max()) if (~inside).any() else 0.0}


def pre_move(run, t_move: float) -> dict:
    """Before the trajectory starts (t < ``t_move`` [s]): max |z1| [m] and the pump speed's
    range and swing [rad/s]; ``z1_max_at_s`` is where the maximum is."""
    t = np.asarray(run.time, float)
    m = t < t_move
    if not m.any():
        return {"z1_max_m": 0.0, "z1_max_at_s": None, "w_min_rad_s": 0.0, "w_max_rad_s": 0.0,
                "w_swing_rad_s": 0.0}
    z = np.abs(np.asarray(run.z1, float)[m])
    w = np.asarray(run.signals["w"], float)[m]
    k = int(np.argmax(z))
    return {"z1_max_m": float(z[k]), "z1_max_at_s": float(t[m][k]) if z[k] > 0 else None,
            "w_min_rad_s": float(w.min()), "w_max_rad_s": float(w.max()),
            "w_swing_rad_s": float(w.max() - w.min())}


def feedforward_speed(cfg: Config) -> float:
    """Pump speed [rad/s] that moves the piston at the reference's peak speed: A_1 max|x1d'|/D_p."""

    T = np.arange(0.0, cfg.simulation.duration, 0.01)
    v = reference_array(T, scenario_vector(cfg.scenario))[1]
    return float(cfg.plant.A_1 * np.max(np.abs(v)) / cfg.plant.D_p)


def oscillation(run, cfg: Config, window=0.5, smooth=0.025) -> dict:
    """Whether the pump speed oscillates during the retraction (a limit cycle).

    The index is the largest RMS [rad/s], over windows of ``window`` s in the
    retraction, of the pump speed minus its moving average over ``smooth`` s
    (what is left is the oscillation faster than about 1/smooth). It counts
    as a limit cycle above :data:`LIMIT_CYCLE_FRACTION` of
    :func:`feedforward_speed`. ``valve_switches`` counts the sign changes of
    P_1 - P_2 at the samples in the retraction.
    """
    t = np.asarray(run.time, float)
    w = np.asarray(run.signals["w"], float)
    dt = float(t[1] - t[0]) if t.size > 1 else cfg.simulation.dt
    # the smoothing window, at most the run (np.convolve's "same" keeps the longer length)
    n = max(1, min(int(round(smooth / dt)), w.size))
    hf = w - np.convolve(w, np.ones(n) / n, mode="same")
    tr = cfg.scenario.trajectory
    t0, t1 = tr.t_retract, min(tr.t_retract + tr.T_retract, float(t[-1]))
    best, at = 0.0, None
    for a in np.arange(t0, t1, window):
        m = (t >= a) & (t < a + window)
        if m.sum() > 2 * n:
            v = float(np.sqrt(np.mean(hf[m] ** 2)))
            if v > best:
                best, at = v, float(a)
    m = (t >= t0) & (t <= t1)
    g = np.asarray(run.signals["P1"], float)[m] - np.asarray(run.signals["P2"], float)[m]
    switches = int(np.count_nonzero(np.diff(g >= 0.0)))
    limit = LIMIT_CYCLE_FRACTION * feedforward_speed(cfg)
    return {"index_rad_s": best, "window_start_s": at, "threshold_rad_s": limit,
            "limit_cycle": bool(best > limit), "valve_switches": switches,
            "retraction_s": [t0, t1]}
