"""Theorem 1: the continuous-time observer the theorem speaks of, integrated on a fine
grid beside the sampled one (:func:`continuous_errors`).
"""

from __future__ import annotations

import math

import numpy as np

from eha_analysis.analysis.theorem1.series import OBSERVERS, _dt_of, observer_series
from eha_analysis.core import generated, scenario, variables
from eha_analysis.infra.errors import ParameterError
from eha_analysis.infra.jit import njit
from eha_analysis.simulation import stiffness
from eha_analysis.simulation.observers import ESOGains, error_matrix
from eha_analysis.simulation.plant import PlantModel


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
