r"""Theorem 1 checked on a run, as stated (continuous time) and as implemented (forward Euler, 1 kHz).

The error system and its norms are in :mod:`eha_analysis.analysis.eso_error`; here the
truth is taken from a run, cut into segments by the event policy
(:mod:`eha_analysis.analysis.events`), and compared, each measurement with the bound of
its own segment.

Two readings, two verdicts per observer
---------------------------------------
* **The theorem as stated** (``verdicts["theorem"]``): the observers of eqs. (8)-(9)
  in continuous time. Their error obeys e' = A e + (0, 1) x' exactly, so it is
  the response of the continuous error system to the true disturbance x(t)
  (:func:`continuous_errors`): each 1 ms sample of the run is re-integrated from
  its recorded plant state with the held pump speed at :data:`FINE_STEPS`
  points, x4, x5 evaluated there, and the error system's exact response to x
  linear between the points is taken (matrix exponential). Halving the fine
  step must change each segment's sup|e| by less than :data:`HALVING_TOL`
  (1 %; ``halving_change``, measured). M is sup|x'| inside the samples. Under
  the zero-order hold x5 also jumps at every sample (the pump speed steps);
  those jumps (``sample_jump_max``) are not in M: the continuous error jumps
  with x there and its measured sup includes their effect.
* **The 1 kHz implementation** (``verdicts["implementation"]``): the
  observer the paper simulated and the loop runs, forward Euler at dt, whose
  error at the samples is the run's. M is the sup of the sample-rate
  derivative g_d (the slope of the linear interpolant of the samples), which
  is exactly the input of the implemented error system. Its formula check is
  Theorem 1's formula applied to it; the rigorous bound of the implemented
  error system (``discrete_bound``) is checked beside it. The formula is a
  bound of the Euler observer only if also dt alpha1/eps1 <= 2
  (:func:`~eha_analysis.analysis.eso_error.formula_validity`); how far eps1 is from the
  Euler observer's stability limit is ``euler`` (:func:`~eha_analysis.analysis.eso_error.euler_limits`).

Modelling choices (also in the functions' docstrings)
-----------------------------------------------------
* **Truth.** x4, x5 are :mod:`eha_analysis.simulation.truth`'s, defined at the samples
  with the pump speed held from the sample on (they contain the load, the
  Delta d~ terms, the 0.95 beta_e / B_m mismatch, the valve switching).
* **The Euler residual rho.** The implemented ESO holds its known part R
  over the sample; the resulting rho is a second input of the exact
  discrete error system. Theorem 1 has no counterpart for it
  (``measured_parts`` splits the measured error into its zero-input,
  g-driven and rho-driven parts).
* **Events (Assumption 1 fails).** The disturbance onset and the load step
  are input jumps, the shock a 50 ms pulse: :mod:`eha_analysis.analysis.events`
  excludes each to 0.1 s after its end (the same windows as Figure 6 and
  Theorem 2). Each segment after a window restarts with the *measured* error
  state there as its initial condition; the excluded windows are reported
  (``excluded``: peak errors, sup|g|). Each segment's window starts when the
  zero-input part of the error system has decayed below ``window_tol`` (1 %)
  of that segment's bound; the check is ``measured <= bound + sup|zero-input|
  in the window``.
* **Bounds.** ``theorem1_bound = alpha1 eps1 M/alpha2``;
  ``rigorous_bound = ||h||_1 M`` (continuous L1 norm, closed form);
  ``discrete_bound = ||h_d,g||_1 M + ||h_d,rho||_1 sup|rho|`` (the implemented
  error system, both inputs).

Engines: every study takes a run (:class:`~eha_analysis.simulation.results.RunResult`)
or a ``runner(cfg, controller, gains=..., duration=...) -> RunResult`` callable
(default :func:`eha_analysis.simulation.closedloop.simulate`), so a faster engine can
be swapped in.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

from eha_analysis.analysis import events
from eha_analysis.analysis.eso_error import (
    discrete_impulse_response,
    discrete_spectral_radius,
    euler_limits,
    formula_validity,
    l1_norm_continuous,
    l1_norm_discrete,
    theorem1_gain,
    transient_time_continuous,
)
from eha_analysis.core import generated, scenario, variables
from eha_analysis.infra.errors import EHAError, ParameterError
from eha_analysis.infra.files import to_jsonable
from eha_analysis.infra.jit import njit
from eha_analysis.infra.parallel import progress_bar
from eha_analysis.simulation import stiffness
from eha_analysis.simulation.closedloop import simulate
from eha_analysis.simulation.controllers import BacksteppingGains, paper_gains
from eha_analysis.simulation.observers import ESOGains, error_matrix
from eha_analysis.simulation.plant import PlantModel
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
    alpha = np.array([fn.cm_alpha(v, p)[0] for v in y1])
    beta = np.array([fn.cm_beta(v, p)[0] for v in y1])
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


# ----------------------------------------------------------------------------- continuous
#: Fine intervals per sample of the continuous-time observer (:func:`continuous_errors`).
FINE_STEPS = 8
#: The continuous observer's error must change by less than this fraction when its step is
#: halved (FINE_STEPS -> 2 FINE_STEPS) for the fine discretisation to stand for continuous time.
HALVING_TOL = 0.01


def fine_truth(run, nfine=FINE_STEPS) -> dict:
    """x4 [N/kg] and x5 [N/s] inside every sample of ``run`` at ``nfine`` + 1 points.

    Each sample k is re-integrated from the recorded plant state with the pump
    speed w_k held (``plant_truth_fine`` of the generated module: one RK4
    sub-step per interval dt/nfine, the stiff regime's count where an end stop or
    a relief valve acts), and the disturbances are evaluated as
    :mod:`eha_analysis.simulation.truth` defines them. Returns ``{"load": (n-1,
    nfine+1), "comp": (n-1, nfine+1), "h": dt/nfine}``; column 0 is the value at the
    sample (w_k), column nfine the left limit at the next sample (w_k still held).
    """
    cfg = run.config
    dt = _dt_of(run)
    pm = PlantModel.from_config(cfg)
    st = stiffness.for_config(cfg, pm)
    cm, pp = cfg.controller_model, cfg.plant
    x4, x5 = generated.compiled().plant_truth_fine(
        np.ascontiguousarray(run.time, float), np.ascontiguousarray(run.states, float),
        np.ascontiguousarray(run.signals["w"], float), int(nfine),
        max(1, math.ceil(st.substeps_stiff / nfine)), pm.pvec,
        scenario.scenario_vector(cfg.scenario), variables.param_vector(cm),
        np.array([cm.m_L, cm.B_m, cm.D_p, pp.A_1, pp.A_2]))
    return {"load": x4, "comp": x5, "h": dt / nfine}


def _hold_coefficients(g: ESOGains, h: float):
    """Exact one-interval update of the continuous observer for a truth linear over ``h``.

    State z = (e_y, q) with q = -x_hat (continuous even where the truth x jumps):
    z' = A z + (-1, 0) x, e_x = q + x. For x linear from a to b over h:
    z(h) = Phi z(0) + G a + S (b - a) (the augmented matrix exponential)."""
    from scipy.linalg import expm

    M = np.zeros((4, 4))
    M[:2, :2] = error_matrix(g)
    M[0, 2] = -1.0
    M[2, 3] = 1.0 / h
    E = expm(M * h)
    return E[:2, :2].copy(), E[:2, 2].copy(), E[:2, 3].copy()


@njit
def _observe(x, ey0, q0, Phi, G, S):
    """The continuous observer's e_x at every point of ``x`` (n, m) and e_y at each row's
    start, from (e_y, q) = (ey0, q0); rows follow each other (z continuous across them)."""
    n, m = x.shape
    ex = np.empty((n, m))
    ey = np.empty(n)
    zy, zq = ey0, q0
    for k in range(n):
        ey[k] = zy
        for j in range(m):
            ex[k, j] = zq + x[k, j]
            if j < m - 1:
                a = x[k, j]
                d = x[k, j + 1] - a
                zy, zq = (Phi[0, 0] * zy + Phi[0, 1] * zq + G[0] * a + S[0] * d,
                          Phi[1, 0] * zy + Phi[1, 1] * zq + G[1] * a + S[1] * d)
    return ex, ey


def continuous_errors(run, g: ESOGains, nfine=FINE_STEPS, truth=None) -> dict:
    """The errors of the observers of eqs. (8)-(9) run in continuous time on the run's plant.

    The observer is linear in its error, e' = A e + (0, 1) x', so its error is the
    exact response of the continuous error system to the true disturbance x(t)
    (:func:`fine_truth`, linear between its points; where x jumps at a sample,
    the held pump speed's step in x5, the estimate stays continuous and the error
    jumps with x). It starts from the implemented observer's state at the run's
    first sample. Returns per observer ``{"ex": (n-1, nfine+1), "ey": (n-1,),
    "x": the truth, "h"}``.
    """
    truth = fine_truth(run, nfine) if truth is None else truth
    h = truth["h"]
    Phi, G, S = _hold_coefficients(g, h)
    ser = observer_series(run)
    out = {}
    for name in OBSERVERS:
        o, x = ser[name], truth[name]
        ex, ey = _observe(x, float(o.e_y[0]), float(o.e_x[0] - o.x[0]), Phi, G, S)
        out[name] = {"ex": ex, "ey": ey, "x": x, "h": h}
    return out


def _zero_input_fine(g, h, e0, rows, m):
    """The zero-input e_x of the continuous error system from e0 = (e_y, e_x) on the fine grid."""
    Phi, G, S = _hold_coefficients(g, h)
    return _observe(np.zeros((rows, m)), float(e0[0]), float(e0[1]), Phi, G, S)[0]


def _continuous_segment(g, dc, c, c2, a, b, t, window_tol) -> dict:
    """The theorem as stated on samples a..b: the continuous observer's sup|e| after its
    transient against alpha1 eps1 M/alpha2, M the sup of |x'| inside the samples."""
    x, ex, h = c["x"][a:b], c["ex"][a:b], c["h"]
    m = x.shape[1]
    slope = np.abs(np.diff(x, axis=1)) / h
    kM = np.unravel_index(int(np.argmax(slope)), slope.shape)
    M = float(slope[kM])
    jumps = np.abs(x[1:, 0] - x[:-1, -1]) if x.shape[0] > 1 else np.zeros(1)
    bound = float(dc * M)
    e0 = (float(c["ey"][a]), float(ex[0, 0]))
    zi = np.abs(_zero_input_fine(g, h, e0, x.shape[0], m))
    tf = t[a:b, None] + h * np.arange(m)[None, :]
    above = np.nonzero((zi > window_tol * bound).ravel())[0]
    nw = int(above[-1] + 1) if above.size else 0
    if nw >= zi.size:
        raise ParameterError(f"segment [{t[a]:g}, {t[b]:g}] s: the continuous observer's "
                             "transient does not decay within it; use a longer run")
    ew = np.abs(ex).ravel()[nw:]
    km = int(np.argmax(ew))
    meas = float(ew[km])
    zmax = float(zi.ravel()[nw:].max())
    half = None
    if c2 is not None:  # the same window on the halved step: how much the error moves
        e2 = np.abs(c2["ex"][a:b]).ravel()
        t2 = (t[a:b, None] + c2["h"] * np.arange(c2["x"].shape[1])[None, :]).ravel()
        meas2 = float(e2[t2 >= tf.ravel()[nw] - 1e-12].max())
        half = abs(meas2 - meas) / meas2 if meas2 > 0 else 0.0
    return {"window_start_s": float(tf.ravel()[nw]), "M": M,
            "M_at_s": float(tf[kM[0], kM[1]] + 0.5 * h), "sample_jump_max": float(jumps.max()),
            "bound": bound, "measured": meas, "measured_at_s": float(tf.ravel()[nw + km]),
            "zero_input_max_in_window": zmax, "holds": bool(meas <= bound + zmax),
            "margin": bound / meas if meas > 0 else math.inf, "fine_steps": m - 1,
            "halving_change": half}


# ----------------------------------------------------------------------------- segments
def segments(run, settle=events.SETTLE_S) -> tuple:
    """The run cut by the event policy (:mod:`eha_analysis.analysis.events`).

    Returns ``(segments, excluded)``: ``segments`` the sample index pairs (a, b),
    inclusive, of the stretches outside the start-up and the event windows (at
    least 3 samples), ``excluded`` the windows ``(start, end, what)`` [s] inside the
    run (end clipped to it).
    """
    t = np.asarray(run.time, float)
    cfg = run.config
    out = ~events.inside(cfg, t, settle)
    idx = np.flatnonzero(out)
    segs = []
    if idx.size:
        br = np.flatnonzero(np.diff(idx) > 1)
        for a, b in zip(np.r_[idx[0], idx[br + 1]], np.r_[idx[br], idx[-1]]):
            if b - a >= 2:
                segs.append((int(a), int(b)))
    excl = [(lo, min(hi, float(t[-1])), what) for lo, hi, what in events.windows(cfg, settle, t[0])
            if lo <= t[-1]]
    return segs, excl


@dataclass
class Theorem1Segment:
    """One segment of a run for one observer (see :func:`theorem1_check`).

    The fields without prefix are the observer as implemented (forward Euler at
    1 kHz, measured at the samples, M from the sample-rate derivative g_d);
    ``continuous`` is the theorem as stated (:func:`continuous_errors`): its own
    window, M (sup |x'| inside the samples), bound, measured sup|e| and where.
    """

    start_s: float
    end_s: float
    window_start_s: float
    M: float
    M_at_s: float
    R: float
    theorem1_bound: float
    rigorous_bound: float
    discrete_bound: float
    measured: float
    measured_at_s: float
    zero_input_max_in_window: float
    measured_parts: dict
    transient_time_s: float
    transient_time_discrete_s: float
    holds: dict
    continuous: dict = field(default_factory=dict)

    def to_dict(self):
        return dataclasses.asdict(self)


def _binding(segs, ratio):
    """Index of the segment with the largest ``ratio(segment)`` (measured over its bound)."""
    return max(range(len(segs)), key=lambda i: ratio(segs[i]))


def _ratio(a, b):
    return a / b if b > 0 else math.inf


@dataclass
class Theorem1Observer:
    """Theorem 1 check of one ESO over the segments, each measurement against its own bound.

    ``M``, ``R``, the bounds and ``measured`` are those of the binding segment of
    the 1 kHz implementation (the largest measured / theorem1_bound),
    ``binding_segment`` its index; ``holds`` is over all segments (``theorem``:
    the continuous observer against the formula; ``theorem1``, ``rigorous``,
    ``discrete``: the 1 kHz observer against the formula, the continuous L1 bound
    and the bound of the implemented error system). ``verdicts`` states both
    readings with their binding segment, measurement, bound and margin.
    """

    name: str
    estimates: str
    unit_error: str
    unit_g: str
    M: float
    R: float
    theorem1_bound: float
    rigorous_bound: float
    discrete_bound: float
    measured: float
    holds: dict
    transient_time_s: float
    transient_time_discrete_s: float
    measured_parts: dict
    segments: list
    excluded: list
    binding_segment: int = 0
    verdicts: dict = field(default_factory=dict)
    held_input: dict = field(default_factory=dict)

    def to_dict(self):
        d = dataclasses.asdict(self)
        d["segments"] = [s.to_dict() for s in self.segments]
        for key in ("theorem1", "rigorous", "discrete"):
            d.setdefault("measured_over_bound", {})[key] = _ratio(d["measured"],
                                                                  d[f"{key}_bound"])
        return d


def _verdicts(segs, cont) -> dict:
    """Both readings of Theorem 1 for one observer, each at its binding segment."""
    out = {}
    i = _binding(segs, lambda s: _ratio(s.measured, s.theorem1_bound))
    s = segs[i]
    out["implementation"] = {
        "what": "the 1 kHz forward-Euler observer against alpha1 eps1 M/alpha2 (M: sup|g_d| "
                "at the sample rate)",
        "holds": all(x.holds["theorem1"] for x in segs), "segment": i,
        "measured": s.measured, "measured_at_s": s.measured_at_s, "M": s.M,
        "bound": s.theorem1_bound, "ratio": _ratio(s.measured, s.theorem1_bound),
        "rigorous_bound": s.discrete_bound,
        "holds_rigorous": all(x.holds["discrete"] for x in segs)}
    if cont:
        j = _binding(segs, lambda s: _ratio(s.continuous["measured"], s.continuous["bound"]))
        c = segs[j].continuous
        out["theorem"] = {
            "what": "the observer in continuous time (fine discretisation) against alpha1 "
                    "eps1 M/alpha2 (M: sup|x'| inside the samples)",
            "holds": all(x.continuous["holds"] for x in segs), "segment": j,
            "measured": c["measured"], "measured_at_s": c["measured_at_s"], "M": c["M"],
            "bound": c["bound"], "ratio": _ratio(c["measured"], c["bound"]),
            "margin": c["margin"], "fine_steps": c["fine_steps"],
            "halving_change": max(x.continuous["halving_change"] or 0.0 for x in segs)}
    return out


@dataclass
class Theorem1Result:
    """Everything :func:`theorem1_check` found; ``to_dict()`` is the CLI's JSON."""

    controller: str
    gains: ESOGains
    dt: float
    gain_theorem1: float
    gain_rigorous: float
    gain_discrete: float
    gain_discrete_rho: float
    gain_rigorous_rho: float
    validity: dict
    observers: list
    settle_s: float
    window_tol: float
    euler: dict = field(default_factory=dict)
    excluded: list = field(default_factory=list)
    series: dict = field(default_factory=dict, repr=False)  # name -> dict of arrays (figures)

    @property
    def formula_is_valid_bound(self) -> bool:
        return bool(self.validity["continuous_valid"])

    def to_dict(self):
        g = self.gains
        A = error_matrix(g)
        return to_jsonable({
            "controller": self.controller,
            "gains": {"alpha1": g.alpha1, "alpha2": g.alpha2, "eps1": g.eps1},
            "dt_s": self.dt,
            "gain_theorem1": self.gain_theorem1,
            "gain_rigorous": self.gain_rigorous,
            "gain_discrete": self.gain_discrete,
            "gain_discrete_rho": self.gain_discrete_rho,
            "formula_is_valid_bound": self.formula_is_valid_bound,
            "formula_is_valid_bound_discrete": bool(self.validity.get("discrete_valid", False)),
            "validity": self.validity,
            "euler_limits": self.euler,
            "poles_continuous": sorted(np.linalg.eigvals(A).tolist(), key=lambda z: z.real),
            "eigenvalues_discrete": sorted(np.linalg.eigvals(np.eye(2) + self.dt * A).tolist(),
                                           key=lambda z: z.real),
            "settle_s": self.settle_s,
            "window_tol": self.window_tol,
            "event_policy": events.POLICY,
            "excluded_windows": [{"start_s": a, "end_s": b, "what": w}
                                 for a, b, w in self.excluded],
            "window": [[s.window_start_s, s.end_s] for s in self.observers[0].segments],
            "observers": [o.to_dict() for o in self.observers],
            "conventions": {
                "error": "e = truth - estimate (paper eq. 10), as RunResult.estimation_errors "
                         "returns it",
                "g": "forward difference (x[k+1]-x[k])/dt of truth.py's x4/x5 (sample-rate "
                     "derivative; held-input jumps included)",
                "continuous": f"the observer of eqs. (8)-(9) in continuous time: the exact "
                              f"response of its error system to the true x4, x5 re-integrated "
                              f"at {FINE_STEPS} points per sample (linear between them); its "
                              f"M is sup|x'| inside the samples; 'halving_change' is how much "
                              f"its sup|e| moves with {2 * FINE_STEPS} points (must be < "
                              f"{100 * HALVING_TOL:g} %)",
                "events": events.POLICY,
                "holds": "measured <= bound + sup|zero-input part| in the window, per segment; "
                         "each measurement against its own segment's bound",
                "transient_time_s": "time for the zero-input part (from the error at a segment "
                                    "start or at an excluded event) to stay below the "
                                    "asymptotic bound; the largest over segments and events",
                "measured_parts": "exact split of the measured error: zero-input, g-driven and "
                                  "rho-driven (Euler residual) parts, sup over the window",
            },
        })


def theorem1_check(run, settle=events.SETTLE_S, window_tol=0.01, split_held_input=True,
                   continuous=True, halving=True) -> Theorem1Result:
    """Check Theorem 1 on a run with ESOs (C1-high, C1-low, C2): as stated (the observer in
    continuous time) and as implemented (forward Euler at the sample rate).

    Parameters
    ----------
    run : RunResult
        A run sampled at ``simulation.dt`` with x4/x5 truth and the estimates.
    settle : float
        The event policy's settle time [s] (:mod:`eha_analysis.analysis.events`): the
        disturbance onset, the load step and the shock are excluded to ``settle``
        after their end, each segment between them restarts with the measured error.
    window_tol : float
        A segment's window starts when the zero-input part of the error system has
        fallen (for good) below ``window_tol`` times the segment's bound.
    split_held_input : bool
        Also report the held-input jump / intra-sample slope split of g
        (:func:`held_input_split`; one more pass over the plant rates).
    continuous : bool
        Also run the observers in continuous time (:func:`continuous_errors`).
    halving : bool
        And once more at half the fine step (``halving_change``: the convergence check).

    Returns
    -------
    Theorem1Result

    Examples
    --------
    >>> import eha_analysis as eha
    >>> run = eha.simulate(eha.load(), "C1-high", duration=3.0)
    >>> [o.name for o in eha.theorem1(run).observers]
    ['load', 'comp']
    """
    if not (settle >= 0 and math.isfinite(settle)):
        raise ParameterError(f"settle = {settle!r}: must be a number >= 0 [s]")
    if not (0 < window_tol <= 1):
        raise ParameterError(f"window_tol = {window_tol!r}: must be in (0, 1]")
    g = run.gains.observer
    dt = _dt_of(run)
    ser = observer_series(run)
    t = ser["load"].time
    n = t.size
    Ad = np.eye(2) + dt * error_matrix(g)
    dc = theorem1_gain(g)
    L1c, L1c_rho = l1_norm_continuous(g), l1_norm_continuous(g, "rho")
    L1d, L1d_rho = float(l1_norm_discrete(g, dt)), float(l1_norm_discrete(g, dt, "rho"))
    validity = formula_validity(g.alpha1, g.alpha2, g.eps1, dt)
    if not math.isfinite(L1d):
        raise ParameterError(f"observer gains {g}: the forward-Euler observer at dt = {dt:g} s "
                             "is unstable (spectral radius >= 1); no bound exists")
    bounds_idx, excluded = segments(run, settle)
    if not bounds_idx:
        raise ParameterError("the run is too short for a theorem 1 window")
    cont = cont2 = {}
    if continuous:
        cont = continuous_errors(run, g, FINE_STEPS)
        cont2 = continuous_errors(run, g, 2 * FINE_STEPS) if halving else {}
    held = held_input_split(run) if split_held_input else {}
    fir = _fir_length(g, dt)
    hg_abs = np.abs(discrete_impulse_response(g, dt, fir, "g"))
    hr_abs = np.abs(discrete_impulse_response(g, dt, fir, "rho"))
    observers, series = [], {}
    for name, o in ser.items():
        segs, pw_bound = [], np.full(n, np.nan)
        zi_full = np.full(n, np.nan)
        for (a, b) in bounds_idx:
            gs, rs = o.g_d[a:b], o.rho[a:b]
            kM = int(np.argmax(np.abs(gs)))
            M, R = float(abs(gs[kM])), float(np.max(np.abs(rs)))
            b_thm, b_rig = float(dc * M), float(L1c * M)
            b_dis = float(L1d * M + L1d_rho * R)
            e0 = (o.e_y[a], o.e_x[a])
            if M == 0.0 and R == 0.0 and e0 == (0.0, 0.0):
                continue  # at rest: the error is zero, nothing to bound
            zi = _zero_input(Ad, e0, b - a + 1)
            zi_full[a:b + 1] = zi
            above = np.nonzero(np.abs(zi) > window_tol * b_dis)[0]
            nw = int(above[-1] + 1) if above.size else 0
            above1 = np.nonzero(np.abs(zi) > b_dis)[0]
            ntr = int(above1[-1] + 1) if above1.size else 0
            if nw > b - a:
                raise ParameterError(f"segment [{t[a]:g}, {t[b]:g}] s: the observer transient "
                                     "does not decay within it; use a longer run")
            win = slice(a + nw, b + 1)
            ew = np.abs(o.e_x[win])
            km = int(np.argmax(ew))
            zmax = float(np.max(np.abs(zi[nw:])))
            part_g, part_r = _forced_parts(g, dt, gs, rs)
            parts = {"g": float(np.max(np.abs(part_g[nw:]))),
                     "rho": float(np.max(np.abs(part_r[nw:]))), "zero_input": zmax,
                     "reconstruction_error": float(np.max(np.abs(zi + part_g + part_r
                                                                 - o.e_x[a:b + 1])))}
            meas = float(ew[km])
            holds = {"theorem1": bool(meas <= b_thm + zmax), "rigorous": bool(meas <= b_rig + zmax),
                     "discrete": bool(meas <= b_dis + zmax)}
            # pointwise (time-varying) discrete bound, for the figures
            pw = np.abs(zi) + _abs_fir(hg_abs, np.abs(gs), b - a + 1) \
                + _abs_fir(hr_abs, np.abs(rs), b - a + 1)
            pw_bound[a:b + 1] = pw
            cseg = (_continuous_segment(g, dc, cont[name], cont2.get(name), a, b, t, window_tol)
                    if continuous else {})
            if cseg:
                holds["theorem"] = cseg["holds"]
            segs.append(Theorem1Segment(
                start_s=float(t[a]), end_s=float(t[b]), window_start_s=float(t[a + nw]),
                M=M, M_at_s=float(t[a + kM]), R=R, theorem1_bound=b_thm, rigorous_bound=b_rig,
                discrete_bound=b_dis, measured=meas, measured_at_s=float(t[a + nw + km]),
                zero_input_max_in_window=zmax, measured_parts=parts,
                transient_time_s=transient_time_continuous(g, e0, b_rig),
                transient_time_discrete_s=ntr * dt, holds=holds, continuous=cseg))
        if not segs:
            raise ParameterError("the run is at rest in every theorem 1 window (nothing to "
                                 "bound); use a run that includes the move")
        jinfo = [_excluded_info(g, Ad, o, cont.get(name), t, lo, hi, what, segs, settle)
                 for lo, hi, what in excluded]
        hi = {}
        if held:
            hdat = held[name]
            mask = np.zeros(n - 1, bool)
            for (a, b) in bounds_idx:
                mask[a:b] = True
            jmp = np.abs(hdat["jump"][1:])[mask]
            slope = np.abs(hdat["slope"])[mask]
            hi = {"sample_jump_max": float(jmp.max()), "M_intra_sample": float(slope.max()),
                  "M_jumps_only": float(jmp.max() / dt),
                  "note": "g_d = intra-sample slope + jump/dt; the continuous sup|dx/dt| is "
                          "infinite when sample_jump_max > 0 (zero-order hold)"}
        ib = _binding(segs, lambda s: _ratio(s.measured, s.theorem1_bound))
        sb = segs[ib]
        keys = ("theorem1", "rigorous", "discrete") + (("theorem",) if continuous else ())
        observers.append(Theorem1Observer(
            name=name, estimates=OBSERVERS[name][0], unit_error=o.unit_x, unit_g=o.unit_g,
            M=sb.M, R=sb.R, theorem1_bound=sb.theorem1_bound, rigorous_bound=sb.rigorous_bound,
            discrete_bound=sb.discrete_bound, measured=sb.measured,
            holds={k: all(s.holds[k] for s in segs) for k in keys},
            transient_time_s=max([sg.transient_time_s for sg in segs]
                                 + [j["transient_time_s"] for j in jinfo]),
            transient_time_discrete_s=max([sg.transient_time_discrete_s for sg in segs]
                                          + [j["transient_time_discrete_s"] for j in jinfo]),
            measured_parts=dict(sb.measured_parts),
            segments=segs, excluded=jinfo, binding_segment=ib,
            verdicts=_verdicts(segs, continuous), held_input=hi))
        series[name] = {"time": t, "e_x": o.e_x, "pointwise_bound": pw_bound, "zero_input": zi_full}
        if continuous:
            c = cont[name]
            # the continuous error at the samples and its largest value inside each sample
            series[name]["e_x_continuous_max"] = np.r_[np.max(np.abs(c["ex"]), axis=1), np.nan]
    return Theorem1Result(run.controller, g, dt, dc, L1c, L1d, L1d_rho, L1c_rho, validity,
                          observers, settle, window_tol, euler_limits(g, dt), excluded, series)


def _excluded_info(g, Ad, o, c, t, lo, hi, what, segs, settle) -> dict:
    """What happens in one excluded window: the truth's jump, sup|g|, the peak errors (1 kHz
    and continuous) and how fast the error from its start decays below the next bound."""
    n = t.size
    kj = int(np.searchsorted(t, lo - 1e-9))
    kr = min(int(np.searchsorted(t, hi - 1e-9)), n - 1)
    seg_after = next((s for s in segs if s.start_s >= lo), None)
    wend = int(np.searchsorted(t, seg_after.window_start_s)) if seg_after else kr
    ref_b = seg_after if seg_after else segs[-1]
    e0j = (o.e_y[kj], o.e_x[kj])
    zij = np.abs(_zero_input(Ad, e0j, n - kj))
    abv = np.nonzero(zij > ref_b.discrete_bound)[0]
    out = {"what": what, "t_jump_s": float(lo), "end_s": float(hi),
           "excluded_until_s": float(t[min(wend, n - 1)]),
           "jump_in_truth": float(o.x[kj] - o.x[kj - 1]) if kj > 0 else 0.0,
           "sup_g_excluded": float(np.max(np.abs(o.g_d[max(kj - 1, 0):max(kr, kj + 1)]))),
           "peak_error_excluded": float(np.max(np.abs(o.e_x[kj:max(wend, kj + 1)]))),
           "peak_error_excluded_at_s": float(t[kj + int(np.argmax(np.abs(
               o.e_x[kj:max(wend, kj + 1)])))]),
           "restart_s": float(t[kr]), "settle_s": settle, "error_at_jump": float(o.e_x[kj]),
           "transient_time_s": transient_time_continuous(g, e0j, ref_b.rigorous_bound),
           "transient_time_discrete_s": float((abv[-1] + 1) * dt_of_grid(t)) if abv.size
           else 0.0}
    if c is not None:
        out["peak_error_excluded_continuous"] = float(np.max(np.abs(
            c["ex"][max(kj - 1, 0):max(wend, kj + 1)])))
    return out


def dt_of_grid(t) -> float:
    """The sample time [s] of a uniform time grid."""
    return float(t[1] - t[0])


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


def gain_study(cfg, controller="C1-high", alpha1s=(6.0, 10.8, 16.0), alpha2s=(10.0, 20.8, 50.0),
               eps1s=(0.005, 0.01, 0.02), duration=3.0, runner=None, progress=None,
               settle=events.SETTLE_S, z1_limit=1e-3) -> GainStudy:
    """Run the grid (skipping unstable Euler observers) and compare measured errors to the bounds.

    ``runner(cfg, controller, gains=..., duration=...)`` returns a RunResult
    (default :func:`eha_analysis.simulation.closedloop.simulate`). Each point records the
    analytic verdict (:func:`formula_validity`) and, per observer,
    ``measured / theorem1_bound`` and ``measured / discrete_bound`` of the 1 kHz observer and
    ``ratio_continuous`` of the continuous one (each at its binding segment). Runs that
    diverge are recorded with their error message; a run whose tracking error
    exceeds ``z1_limit`` [m] gets ``loop_ok = False`` (the closed loop is
    unstable or far off: its M is huge and the ratios say little).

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
