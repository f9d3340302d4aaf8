r"""Theorem 2 checked on a run: V3 = (z1^2 + z2^2 + z3^2)/2 against the Lyapunov envelope (19).

Modelling choices
-----------------
* **Theorem 2 units.** V3 = (z1^2 + z2^2 + z3^2)/2 is evaluated literally
  with SI values (z1 in m, z2 in m/s, z3 in N), so V3 is dominated by z3^2
  (N^2); lambda = min{k1, B_m/m_L + k2, k3} with k's in 1/s and B_m, m_L of
  the controller's model copy; eps = eps2 + eps3 as given (the paper gives no
  units; V3 mixes m^2, m^2/s^2 and N^2 anyway). z's are computed from the
  true states with the controller's law (:func:`~eha_analysis.simulation.controllers.backstepping_law`)
  and the observers' estimates as the controller used them. Because the
  verdict hinges on this choice, the variant with z3/m_L (m/s^2, the unit in
  which z3 enters z2') is reported beside it, and the numbers outside the
  load jump and the shock (``scenario_events``) are given separately.

Engines: every study takes a run (:class:`~eha_analysis.simulation.results.RunResult`)
or a ``runner(cfg, controller, gains=..., duration=...) -> RunResult`` callable
(default :func:`eha_analysis.simulation.closedloop.simulate`), so a faster engine can
be swapped in.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from eha_analysis.analysis import events
from eha_analysis.analysis.theorem1 import input_jumps
from eha_analysis.core import generated, variables
from eha_analysis.infra.errors import ParameterError
from eha_analysis.infra.files import to_jsonable
from eha_analysis.simulation.controllers import BacksteppingGains, backstepping_law


def lyapunov_terms(run) -> dict:
    """z1 [m], z2 [m/s], z3 [N] along a backstepping run and V3 = (z1^2+z2^2+z3^2)/2 (SI values).

    The z's come from :func:`~eha_analysis.simulation.controllers.backstepping_law`
    evaluated on the true states x1, x2, x3 with the reference and the
    observers' estimates the controller used (zeros for C2).
    """

    gains = run.gains
    if not isinstance(gains, BacksteppingGains):
        raise ParameterError(f"controller {run.controller}: theorem 2 is about the backstepping "
                             "controllers (C1-high, C1-low, C2)")
    s, cm = run.signals, run.config.controller_model
    fn, p = generated.compiled(), variables.param_vector(cm)
    n = len(run.time)
    use = gains.use_observers
    x4h = s["x4h"] if (use and "x4h" in s) else np.zeros(n)
    x5h = s["x5h"] if (use and "x5h" in s) else np.zeros(n)
    Z = np.empty((3, n))
    x1, x2, x3 = s["x1"], s["x2"], s["x3"]
    for k in range(n):
        v = float(x1[k])
        out = backstepping_law(v, float(x2[k]), float(x3[k]), float(x4h[k]), float(x5h[k]),
                               (float(s["x1d"][k]), float(s["v1d"][k]), float(s["a1d"][k]),
                                float(s["j1d"][k])),
                               gains.k1, gains.k2, gains.k3, gains.eps2, gains.eps3, gains.robust,
                               cm.m_L, cm.B_m, fn.cm_alpha(v, p)[0], fn.cm_beta(v, p)[0], cm.D_p)
        Z[:, k] = out[1:]
    return {"z1": Z[0], "z2": Z[1], "z3": Z[2], "V3": 0.5 * np.sum(Z * Z, axis=0)}


def lyapunov_rate(gains, cm) -> tuple:
    """(lambda [1/s], eps) of Theorem 2.

    lambda = min{k1, B_m/m_L + k2, k3} with B_m, m_L of the controller's model
    copy; eps = eps2 + eps3.
    """
    lam = min(gains.k1, cm.B_m / cm.m_L + gains.k2, gains.k3)
    return float(lam), float(gains.eps2 + gains.eps3)


def envelope(t, V0, lam, eps) -> np.ndarray:
    """exp(-2 lam t) V0 + eps/(2 lam) (1 - exp(-2 lam t)), t from the envelope's start [s]."""
    e = np.exp(-2.0 * lam * np.asarray(t, float))
    return e * V0 + eps / (2.0 * lam) * (1.0 - e)


def _intervals(time, mask, top=5, excess=None):
    """Merged intervals where mask is True: [(t_start, t_end, peak excess)], largest first."""
    idx = np.flatnonzero(mask)
    if idx.size == 0:
        return []
    br = np.flatnonzero(np.diff(idx) > 1)
    starts = np.r_[idx[0], idx[br + 1]]
    ends = np.r_[idx[br], idx[-1]]
    out = []
    for a, b in zip(starts, ends):
        pk = float(np.max(excess[a:b + 1])) if excess is not None else float("nan")
        out.append({"start_s": float(time[a]), "end_s": float(time[b]), "peak_violation": pk})
    out.sort(key=lambda d: -d["peak_violation"])
    return out[:top]


@dataclass
class Theorem2Result:
    """V3 against the envelope of eq. (19); ``to_dict()`` is the CLI's JSON."""

    controller: str
    lam: float
    eps: float
    V3_0: float
    time: np.ndarray = field(repr=False)
    V3: np.ndarray = field(repr=False)
    env: np.ndarray = field(repr=False)
    z: dict = field(repr=False)
    restart: dict = field(default_factory=dict)
    summary: dict = field(default_factory=dict)
    alternative: dict = field(default_factory=dict)
    well_posed: dict = field(default_factory=dict)

    @property
    def violation(self):
        return self.V3 - self.env

    @property
    def max_violation(self) -> float:
        return float(np.max(self.violation))

    @property
    def holds(self) -> bool:
        return bool(np.all(self.V3 <= self.env * (1 + 1e-9) + 1e-300))

    def to_dict(self):
        v = self.violation
        mask = v > self.env * 1e-9
        pos = self.env > 0
        ratio = np.where(pos, self.V3 / np.where(pos, self.env, 1.0), np.inf)
        k = int(np.argmax(v))
        dV = np.diff(self.V3) / np.diff(self.time)
        diss = dV > (-2.0 * self.lam * self.V3[:-1] + self.eps)
        share = {f"z{i}": float(0.5 * self.z[f"z{i}"][k] ** 2 / self.V3[k]) if self.V3[k] > 0
                 else 0.0 for i in (1, 2, 3)}
        return to_jsonable({
            "controller": self.controller, "lambda": self.lam, "eps": self.eps,
            "max_violation": self.max_violation, "holds": self.holds,
            "max_violation_at_s": float(self.time[k]),
            "max_ratio_V3_over_envelope": float(np.max(ratio[1:])) if ratio.size > 1 else 0.0,
            "violated_fraction": float(np.mean(mask)),
            "first_violation_s": float(self.time[np.argmax(mask)]) if mask.any() else None,
            "V3_0": self.V3_0, "max_V3": float(np.max(self.V3)),
            "final_bound_eps_over_2lambda": self.eps / (2 * self.lam),
            "share_of_V3_at_max_violation": share,
            "max_abs": {"z1_m": float(np.max(np.abs(self.z["z1"]))),
                        "z2_m_s": float(np.max(np.abs(self.z["z2"]))),
                        "z3_N": float(np.max(np.abs(self.z["z3"])))},
            "dissipation_inequality_violated_fraction": float(np.mean(diss)),
            "intervals": _intervals(self.time, mask, excess=v),
            "restart_after_jump": self.restart,
            "z3_scale": self.summary.get("z3_scale", 1.0),
            "events": self.summary.get("events", []),
            "max_violation_outside_events": self.summary.get("max_violation_outside_events"),
            "violated_fraction_outside_events":
                self.summary.get("violated_fraction_outside_events"),
            "z3_over_mL": self.alternative,
            "well_posed": self.well_posed,
            "event_policy": events.POLICY,
            "units": "V3 = (z1^2 + z2^2 + z3^2)/2 with SI values: z1 [m], z2 [m/s], z3 [N] "
                     "(dominated by z3^2 in N^2); lambda in 1/s; eps = eps2 + eps3 as given",
        })


def scenario_events(run, settle=events.SETTLE_S) -> list:
    """The event policy's windows inside the run, ``[(t0, t1, what), ...]`` [s]
    (:mod:`eha_analysis.analysis.events`: the disturbance onset, the load step and the shock,
    each to ``settle`` after its end), clipped to the run."""
    t = np.asarray(run.time, float)
    return [(a, min(b, float(t[-1])), w) for a, b, w in events.windows(run.config, settle, t[0])
            if a <= t[-1]]


def _outside(run, settle):
    """True at the samples outside the event windows and the start-up."""
    return ~events.inside(run.config, run.time, settle)


def residuals(run, terms=None) -> dict:
    """What enters z1', z2', z3' besides the designed terms, measured along the run.

    With the law of eqs. (12)-(17) (corrected) the error dynamics are
    z1' = z2 - k1 z1 + D1, z2' = z3/m_L - (k2 + r2/m_L) z2 + D2,
    z3' = -(k3 + r3) z3 + D3, with the robust gains r2 = 1/(4 eps2), r3 =
    1/(4 eps3) (0 without robust terms). D2 [m/s^2] is the load channel's residual
    (-e4 in continuous time), D3 [N/s] the load-force channel's (-e5 and the
    terms the law's estimate of F_Ld' misses), D1 the sampling's. Each is
    measured at the sample midpoints from the z's (:func:`lyapunov_terms`):
    (z[k+1] - z[k])/dt plus the designed terms at the midpoint (second order
    in dt). Returns ``D1``, ``D2``, ``D3`` (n-1) and ``time`` (the midpoints).
    """
    terms = lyapunov_terms(run) if terms is None else terms
    gains, m = run.gains, run.config.controller_model.m_L
    t = np.asarray(run.time, float)
    dt = np.diff(t)
    r2 = 1.0 / (4.0 * gains.eps2) if gains.robust else 0.0
    r3 = 1.0 / (4.0 * gains.eps3) if gains.robust else 0.0
    z = {k: np.asarray(terms[k], float) for k in ("z1", "z2", "z3")}
    mid = {k: 0.5 * (v[1:] + v[:-1]) for k, v in z.items()}
    rate = {k: np.diff(v) / dt for k, v in z.items()}
    return {"time": 0.5 * (t[1:] + t[:-1]),
            "D1": rate["z1"] - mid["z2"] + gains.k1 * mid["z1"],
            "D2": rate["z2"] - mid["z3"] / m + (gains.k2 + r2 / m) * mid["z2"],
            "D3": rate["z3"] + (gains.k3 + r3) * mid["z3"]}


def robust_guarantee(run, residual, z3_scale=1.0, settle=events.SETTLE_S) -> dict:
    """What the robust terms guarantee, and the envelope they give (Theorem 2 well posed).

    Completing the square, -z^2/(4 eps) + z D <= eps D^2 for every z (equality at
    z = 2 eps D): the robust term of eq. (14) bounds its channel's contribution
    to V3' by eps2 m_L D2^2, that of eq. (17) by eps3 D3^2 (times z3_scale^2 when
    V3 takes z3 z3_scale), not by eps2 and eps3 as eq. (18) states; (18) holds
    only where |D| <= 1 in each channel's unit. Dropping the cross terms z1 z2 +
    z2 z3/m_L and D1 z1 as the paper's proof does, V3' <= -2 lambda V3 + eps_eff
    with eps_eff = eps2 m_L sup D2^2 + z3_scale^2 eps3 sup D3^2, the sups taken
    outside the event windows. Returns eps_eff, its two parts, the sups and where
    they are reached, and ``eps_eff_over_eps`` (how far eq. (19)'s eps is from it).
    """
    gains, m = run.gains, run.config.controller_model.m_L
    inner = ~events.inside(run.config, residual["time"], settle)
    if not inner.any():
        raise ParameterError("the run has no sample outside the event windows")
    out = {}
    for key in ("D2", "D3"):
        a = np.abs(residual[key])
        k = int(np.argmax(np.where(inner, a, -1.0)))
        out[f"sup_{key}"], out[f"sup_{key}_at_s"] = float(a[k]), float(residual["time"][k])
    p2 = gains.eps2 * m * out["sup_D2"] ** 2
    p3 = z3_scale ** 2 * gains.eps3 * out["sup_D3"] ** 2
    eps = gains.eps2 + gains.eps3
    return {**out, "z3_scale": z3_scale, "eps_eff": p2 + p3, "eps_eff_load_channel": p2,
            "eps_eff_force_channel": p3, "eps": eps, "eps_eff_over_eps": (p2 + p3) / eps,
            "units": {"D2": "m/s^2", "D3": "N/s", "eps2": "s/kg (z2/(4 eps2) is a force)",
                      "eps3": "s (z3/(4 eps3) is a force rate)"}}


def well_posed_check(run, res, z3_scale=1.0, settle=events.SETTLE_S, residual=None) -> dict:
    """V3 (z3 scaled by ``z3_scale``) against the envelope with eps_eff
    (:func:`robust_guarantee`), restarted after every event window with V3 there.

    Returns the guarantee, whether V3 stays below the envelope at every sample
    outside the windows (``holds``), the fraction of those samples above it and
    the largest ratio V3 / envelope there (and where).
    """
    residual = residuals(run, res.z) if residual is None else residual
    rg = robust_guarantee(run, residual, z3_scale, settle)
    t = np.asarray(run.time, float)
    V3 = 0.5 * (res.z["z1"] ** 2 + res.z["z2"] ** 2 + (z3_scale * res.z["z3"]) ** 2)
    out = _outside(run, settle)
    env = np.full(t.size, np.nan)
    idx = np.flatnonzero(out)
    if idx.size:
        br = np.flatnonzero(np.diff(idx) > 1)
        for a, b in zip(np.r_[idx[0], idx[br + 1]], np.r_[idx[br], idx[-1]]):
            env[a:b + 1] = envelope(t[a:b + 1] - t[a], V3[a], res.lam, rg["eps_eff"])
    ratio = np.where(out & (env > 0), V3 / np.where(env > 0, env, 1.0), 0.0)
    viol = out & (V3 > env * (1 + 1e-9))
    k = int(np.argmax(ratio))
    return {**rg, "holds": bool(not viol.any()),
            "violated_fraction_outside_events": float(viol.sum() / max(out.sum(), 1)),
            "max_ratio_V3_over_envelope": float(ratio[k]), "max_ratio_at_s": float(t[k]),
            "restarts": "after each event window, with V3 there as V3(0)"}


def _v3_check(t, V3, lam, eps, out):
    env = envelope(t - t[0], V3[0], lam, eps)
    v = V3 - env
    viol = v > env * 1e-9
    return env, {
        "max_violation": float(np.max(v)), "holds": bool(not viol.any()),
        "violated_fraction": float(np.mean(viol)),
        "max_violation_outside_events": float(np.max(v[out])) if out.any() else None,
        "violated_fraction_outside_events": float(np.mean(viol[out])) if out.any() else None,
    }


def theorem2_check(run, restart_at_jump=True, settle=events.SETTLE_S,
                   z3_scale=1.0) -> Theorem2Result:
    """Check V3(t) <= exp(-2 lam t) V3(0) + eps/(2 lam)(1 - exp(-2 lam t)) along a run.

    The envelope starts at the run's first sample (the paper's claim). ``well_posed``
    holds the envelope with the eps the robust terms guarantee
    (:func:`well_posed_check`), for z3 in N and for z3/m_L.

    Parameters
    ----------
    run : RunResult
        A backstepping run (C1-high, C1-low, C2).
    restart_at_jump : bool
        Repeat the check from ``t_switch + settle`` with V3 there as the new
        V3(0) (reported under ``restart_after_jump``).
    settle : float
        The event policy's settle time [s] (:mod:`eha_analysis.analysis.events`): the
        ``*_outside_events`` numbers and the well-posed check leave out the disturbance
        onset, the load step and the shock to ``settle`` after their end.
    z3_scale : float
        V3 uses (z3 * z3_scale)^2. Default 1: the paper's V3 with SI values
        (z3 in N). ``to_dict`` also reports the variant z3/m_L (N/kg, the
        unit z3 has in z2' = z3/m_L + ..., m/s^2) under ``z3_over_mL``.

    Returns
    -------
    Theorem2Result
        lambda, eps, V3 and its envelope along the run, the summary and ``well_posed``.

    Examples
    --------
    >>> import eha_analysis as eha
    >>> run = eha.simulate(eha.load(), "C1-high", duration=3.0)
    >>> eha.theorem2_check(run).lam
    30.0
    """
    terms = lyapunov_terms(run)
    lam, eps = lyapunov_rate(run.gains, run.config.controller_model)
    t = np.asarray(run.time, float)
    windows = scenario_events(run, settle)
    out = _outside(run, settle)

    def v3(scale):
        return 0.5 * (terms["z1"] ** 2 + terms["z2"] ** 2 + (scale * terms["z3"]) ** 2)

    V3 = v3(z3_scale)
    env, summary = _v3_check(t, V3, lam, eps, out)
    res = Theorem2Result(run.controller, lam, eps, float(V3[0]), t, V3, env,
                         {k: terms[k] for k in ("z1", "z2", "z3")})
    res.summary = {**summary, "z3_scale": z3_scale,
                   "events": [{"start_s": a, "end_s": b, "what": w} for a, b, w in windows]}
    mL = run.config.controller_model.m_L
    _, alt = _v3_check(t, v3(1.0 / mL), lam, eps, out)
    res.alternative = {"z3_scale": 1.0 / mL, **alt,
                       "meaning": "V3 with z3/m_L [m/s^2] instead of z3 [N] (z3 enters "
                                  "z2' as z3/m_L)"}
    resid = residuals(run, terms)
    res.well_posed = {"as_printed": well_posed_check(run, res, z3_scale, settle, resid),
                      "z3_over_mL": well_posed_check(run, res, 1.0 / mL, settle, resid)}
    if restart_at_jump:
        for tj in [tj for tj, what in input_jumps(run) if what == "load jump"]:
            kj = int(np.searchsorted(t, tj + settle - 1e-12))
            if kj >= t.size - 1:
                continue
            e2 = envelope(t[kj:] - t[kj], V3[kj], lam, eps)
            v = V3[kj:] - e2
            res.restart = {"t_s": float(t[kj]), "V3_at_restart": float(V3[kj]),
                           "max_violation": float(np.max(v)),
                           "holds": bool(np.all(v <= e2 * 1e-9)),
                           "violated_fraction": float(np.mean(v > e2 * 1e-9))}
    return res
