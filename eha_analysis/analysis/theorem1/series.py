"""Theorem 1: the observers' estimation-error series on a run (the sampled ESOs of
the paper's controllers), the truth's derivatives and the held-input split.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from eha_analysis.analysis.eso_error import discrete_spectral_radius
from eha_analysis.core import generated, scenario, variables
from eha_analysis.infra.errors import ParameterError
from eha_analysis.infra.stops import deferred_signals
from eha_analysis.simulation.observers import ESOGains
from eha_analysis.simulation.truth import lumped_disturbances


#: Observers: name -> (extended truth, its estimate, measured state, its estimate,
#: unit of x, unit of g).
OBSERVERS = {
    "load": ("x4", "x4h", "y2", "x2h", "N/kg", "N/(kg s)"),
    "comp": ("x5", "x5h", "y3", "x3h", "N/s", "N/s^2"),
}


@dataclass
class ObserverSeries:
    """One ESO's error data on the sample grid (n samples; g_d, rho have n-1).

    ``e_y = y - y_hat``, ``e_x = x - x_hat`` (truth minus estimate),
    ``g_d[k] = (x[k+1] - x[k])/dt``, ``rho[k] = (y[k+1] - y[k])/dt - (R[k] - x[k])``.
    """

    name: str
    time: np.ndarray
    x: np.ndarray
    e_y: np.ndarray
    e_x: np.ndarray
    g_d: np.ndarray
    rho: np.ndarray
    dt: float
    unit_x: str
    unit_g: str


def _dt_of(run) -> float:
    t = np.asarray(run.time, float)
    dt = float(run.config.simulation.dt)
    if t.size < 3 or np.max(np.abs(np.diff(t) - dt)) > 1e-9 * max(1.0, t[-1]):
        raise ParameterError("theorem checks need a run sampled at simulation.dt "
                             f"({dt:g} s) with at least 3 samples")
    return dt


def _known_parts(run) -> dict:
    """R1 [m/s^2] and R2 [N/s] as the ESOs computed them (controller model, measured y)."""

    s, cm = run.signals, run.config.controller_model
    fn, p = generated.compiled(), variables.param_vector(cm)
    y1, y2, y3 = s["y1"], s["y2"], s["y3"]
    # cm_alpha, cm_beta at each sample in one compiled loop (the same numbers); a tuple of
    # arrays: boxed with no handler pending (infra.stops)
    with deferred_signals():
        alpha, beta = fn.controller_model_series(np.ascontiguousarray(y1, float), p)
    return {"load": (y3 - cm.B_m * y2) / cm.m_L, "comp": -alpha * y2 + beta * cm.D_p * s["w"]}


def observer_series(run) -> dict:
    """:class:`ObserverSeries` of both ESOs from a run (needs x4h/x5h, i.e. C1/C2 runs)."""
    s = run.signals
    if "x4h" not in s or "x4" not in s:
        raise ParameterError(f"controller {run.controller}: the run has no extended state "
                             "observers (theorem 1 needs C1-high, C1-low or C2)")
    dt = _dt_of(run)
    R = _known_parts(run)
    out = {}
    for name, (xk, xhk, yk, yhk, ux, ug) in OBSERVERS.items():
        x, y = np.asarray(s[xk], float), np.asarray(s[yk], float)
        rho = np.diff(y) / dt - (R[name][:-1] - x[:-1])
        out[name] = ObserverSeries(name, np.asarray(run.time, float), x, y - s[yhk], x - s[xhk],
                                   np.diff(x) / dt, rho, dt, ux, ug)
    return out


def truth_derivatives(run) -> dict:
    """g1 = dx4/dt [N/(kg s)] and g2 = dx5/dt [N/s^2] at the sample rate (n-1 values).

    Forward differences (x[k+1] - x[k])/dt of :mod:`eha_analysis.simulation.truth`'s
    x4, x5 -- the input of the implemented error system. See the module
    docstring for why the continuous derivative is not used (held-input jumps).
    """
    ser = observer_series(run)
    return {"time": ser["load"].time[:-1], "g1": ser["load"].g_d, "g2": ser["comp"].g_d}


def derivative_bounds(run, t_start=0.0, t_end=math.inf) -> dict:
    """M1 = max|g1|, M2 = max|g2| over the forward differences starting in [t_start, t_end)."""
    d = truth_derivatives(run)
    m = (d["time"] >= t_start) & (d["time"] < t_end)
    if not m.any():
        raise ParameterError(f"window [{t_start:g}, {t_end:g}) s holds no samples")
    return {"M1": float(np.max(np.abs(d["g1"][m]))), "M2": float(np.max(np.abs(d["g2"][m])))}


def held_input_split(run) -> dict:
    """Per observer: x(t_k^+) - x(t_k^-) (the jump at each sample) and the intra-sample slope.

    x(t_k^-) is the truth at sample k evaluated with the previous held pump
    speed w[k-1] (:func:`eha_analysis.simulation.truth.lumped_disturbances`). Returns
    ``{name: {"jump": (n,), "slope": (n-1,)}}`` with slope[k] = (x(t_{k+1}^-) -
    x(t_k^+))/dt, so g_d = slope + jump[k+1]/dt.
    """

    s = run.signals
    dt = _dt_of(run)
    w = np.asarray(s["w"], float)
    wprev = np.r_[w[0], w[:-1]]
    minus = lumped_disturbances(run.config, np.asarray(run.time, float), run.states, wprev)
    out = {}
    for name, key in (("load", "x4"), ("comp", "x5")):
        x = np.asarray(s[key], float)
        jump = x - minus[key]
        jump[0] = 0.0
        out[name] = {"jump": jump, "slope": (minus[key][1:] - x[:-1]) / dt}
    return out


def input_jumps(run) -> list:
    """``[(time [s], what), ...]`` where a plant input jumps in the run (Assumption 1 fails).

    Candidates are :func:`~eha_analysis.core.scenario.input_jump_times`: the onset
    of the load and mismatch terms (``"disturbance onset"``: Delta d~_2 jumps
    there) and the load switch at ``scenario.load.t_switch`` (``"load jump"``);
    a candidate counts if F, Delta d~_1 or Delta d~_2 differs from its left
    limit there.
    """

    t = np.asarray(run.time, float)
    scn = run.config.scenario
    sv = scenario.scenario_vector(scn)
    out = []
    for tj in sorted(set(scenario.input_jump_times(sv))):
        if not (t[0] < tj <= t[-1]):
            continue
        after = (scenario.load_force(tj, sv), scenario.d1(tj, sv), scenario.d2(tj, sv))
        before = (scenario.load_force_before(tj, sv), scenario.d1_before(tj, sv),
                  scenario.d2_before(tj, sv))
        if any(abs(a - b) > 1e-9 * max(1.0, abs(b)) for a, b in zip(after, before)):
            out.append((float(tj), "load jump" if tj == scn.load.t_switch and
                        abs(after[0] - before[0]) > 1e-9 * max(1.0, abs(before[0]))
                        else "disturbance onset"))
    return out


def _zero_input(Ad, e0, n):
    out = np.empty(n)
    a, b, c, d = Ad.ravel()
    v0, v1 = float(e0[0]), float(e0[1])
    for k in range(n):
        out[k] = v1
        v0, v1 = a * v0 + b * v1, c * v0 + d * v1
    return out


def _forced_parts(g: ESOGains, dt, g_d, rho):
    """e_x driven by g_d alone and by rho alone (zero initial state), n = len(g_d) + 1 samples.

    The implemented error system's transfer functions to e_x, in z^-1:
    g: dt (z^-1 - z0 z^-2)/(1 - tr z^-1 + det z^-2) with z0 = tr - 1;
    rho: dt^2 l2 z^-2/(same), tr and det of I + dt A.
    """
    from scipy.signal import lfilter

    tr = 2.0 - dt * g.l1
    det = 1.0 - dt * g.l1 + dt * dt * g.l2
    den = [1.0, -tr, det]
    ug = np.r_[np.asarray(g_d, float), 0.0]
    ur = np.r_[np.asarray(rho, float), 0.0]
    return (lfilter([0.0, dt, -dt * (tr - 1.0)], den, ug),
            lfilter([0.0, 0.0, dt * dt * g.l2], den, ur))


def _abs_fir(h_abs, u_abs, n_out):
    """c[k] = sum_{m>=1} h_abs[m] u_abs[k-m] for k = 0..n_out-1 (h_abs[0] = 0)."""
    full = np.convolve(u_abs, h_abs)
    out = np.zeros(n_out)
    m = min(n_out, full.size)
    out[:m] = full[:m]
    return out


def _fir_length(g, dt, rtol=1e-10):
    rad = discrete_spectral_radius(g, dt)
    if rad >= 1.0:
        return None
    n = int(math.ceil(math.log(rtol) / math.log(rad))) + 8 if rad > 0 else 8
    return max(16, min(n, 200000))


def dt_of_grid(t) -> float:
    """The sample time [s] of a uniform time grid."""
    return float(t[1] - t[0])
