"""Theorem 1: the segments between input jumps, the bounds on each and the verdicts
(:func:`theorem1_check`, a :class:`Theorem1Result`).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

from eha_analysis.analysis import events
from eha_analysis.analysis.eso_error import (
    discrete_impulse_response,
    euler_limits,
    formula_validity,
    l1_norm_continuous,
    l1_norm_discrete,
    theorem1_gain,
    transient_time_continuous,
)
from eha_analysis.analysis.theorem1.continuous import (
    FINE_STEPS,
    HALVING_TOL,
    _continuous_segment,
    continuous_errors,
)
from eha_analysis.analysis.theorem1.series import (
    OBSERVERS,
    _abs_fir,
    _dt_of,
    _fir_length,
    _forced_parts,
    _zero_input,
    dt_of_grid,
    held_input_split,
    observer_series,
)
from eha_analysis.infra.errors import ParameterError
from eha_analysis.infra.files import to_jsonable
from eha_analysis.simulation.observers import ESOGains, error_matrix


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
    >>> [o.name for o in eha.theorem1_check(run).observers]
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
