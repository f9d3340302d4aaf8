"""Template of the plant's sample integrator: text that core/generated.py assembles, not a module.

The body below :data:`eha_analysis.core.generated.BODY` is written into the generated
model module after the functions printed from the sympy equations (``plant_rhs``,
``plant_rhs_mode``, ``valve_switch``, ``plant_out``, ``stiff_regime``, ``cm_alpha``, ...),
which it calls as module globals, and is compiled there with them (numba's on-disk cache
then keeps it across processes; the module's name hashes this file). The method --
RK4 sub-steps, valve switches located on the cubic Hermite interpolant of the switching
function, Filippov sliding, input jumps -- is described in :mod:`eha_analysis.core.kernels`,
which also gives these functions by name, compiled.
"""
from typing import TYPE_CHECKING

if not TYPE_CHECKING:  # the guard: this file is a template
    raise ImportError("eha_analysis/core/templates/integrator.py is a template, not a module: "
                      "its functions run inside the generated model module (use "
                      "eha_analysis.core.kernels or eha_analysis.core.generated)")

if TYPE_CHECKING:  # printed from the sympy equations into the assembled module
    from eha_analysis.core.generated import (
        cm_alpha,
        cm_beta,
        plant_aux,
        plant_jacobian_mode,
        plant_out,
        plant_rhs,
        plant_rhs_mode,
        stiff_regime,
        valve_switch,
    )

# ---- template body: assembled by eha_analysis.core.generated ----
import numpy as _np

from eha_analysis.core.scenario import d1 as _d1
from eha_analysis.core.scenario import d1_before as _d1_before
from eha_analysis.core.scenario import d2 as _d2
from eha_analysis.core.scenario import d2_before as _d2_before
from eha_analysis.core.scenario import input_jump_times as _input_jump_times
from eha_analysis.core.scenario import load_force as _load_force
from eha_analysis.core.scenario import load_force_before as _load_force_before
from eha_analysis.core.scenario import load_shape as _load_shape
from eha_analysis.core.scenario import SCENARIO_FIELDS as _SCENARIO_FIELDS
from eha_analysis.core.variables import PARAM_NAMES as _PARAMS
from eha_analysis.infra.jit import as_tuple as _as_tuple

#: Lengths of the parameter and scenario vectors (their tuples in the hot path).
N_PARAMS, N_SCENARIO = len(_PARAMS), len(_SCENARIO_FIELDS)


def plant_inputs(t, w, extra, sv):
    return (w, _load_force(t, sv) + extra[0], _d1(t, sv) + extra[1], _d2(t, sv) + extra[2])


def plant_tuples(p, sv, extra):
    # the parameter vector, the scenario vector and the inputs' extra terms as tuples (arrays
    # or tuples in): the sample integrator's hot path takes tuples, which are values, where
    # an array passed on to each inlined function costs two atomic reference-count updates
    # (NRT incref, decref: 46 pairs per sample of the closed loop, a quarter of its time)
    return (_as_tuple(p, N_PARAMS), _as_tuple(sv, N_SCENARIO),
            (extra[0], extra[1], extra[2]))


#: Functions numba inlines into their callers (the hot path of a sample: its sub-steps and
#: the paper's right-hand side, one call per sample in all); the rest, the rare valve-switch
#: handling among them, stays out of line to keep the loop small.
INLINE = ("plant_rhs_mode", "_rk4", "_rk4_stage", "_rk4_sum", "_stage_inputs", "_get5",
          "_set5", "_sample")
#: ... and a sub-step and the paper's right-hand side into the loops of samples only (a
#: call elsewhere: their copies in the rare valve-switch and input-jump paths doubled the
#: compilation)
INLINE_INTO = {"_plant_rhs_mode_paper": ("plant_step_tuples", "plant_step_lanes"),
               "_substep": ("plant_step_tuples",)}


def _rk4_stage(y, k, a):
    # the state where an RK4 stage evaluates the rate: y + a k
    return (y[0] + a * k[0], y[1] + a * k[1], y[2] + a * k[2], y[3] + a * k[3],
            y[4] + a * k[4])


def _rk4_sum(y, k1, k2, k3, k4, b):
    # the RK4 step's end: y + b (k1 + 2 k2 + 2 k3 + k4), b = h / 6
    return (y[0] + b * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0]),
            y[1] + b * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1]),
            y[2] + b * (k1[2] + 2.0 * k2[2] + 2.0 * k3[2] + k4[2]),
            y[3] + b * (k1[3] + 2.0 * k2[3] + 2.0 * k3[3] + k4[3]),
            y[4] + b * (k1[4] + 2.0 * k2[4] + 2.0 * k3[4] + k4[4]))


def _rk4(rate, y, u0, um, u1, h, p, rod):
    # one classic RK4 step of length h of rate (plant_rhs_mode with the valve state rod,
    # 1 or 0, held; or sliding_rate); inputs at the start, middle and end; returns the
    # new state and the rate at the start
    k1 = rate(y, u0, p, rod)
    a = 0.5 * h
    k2 = rate(_rk4_stage(y, k1, a), um, p, rod)
    k3 = rate(_rk4_stage(y, k2, a), um, p, rod)
    k4 = rate(_rk4_stage(y, k3, h), u1, p, rod)
    return _rk4_sum(y, k1, k2, k3, k4, h / 6.0), k1


def _both_states(y, u, p):
    # the rates with the valve tied to the rod side and to the head side, and dg/dt of each
    f1 = plant_rhs_mode(y, u, p, 1.0)
    f0 = plant_rhs_mode(y, u, p, 0.0)
    return f1, f0, valve_switch(f1, p)[0], valve_switch(f0, p)[0]


def sliding_rate(y, u, p, rod):
    # rate while sliding on g = 0 (Filippov; rod is not used): the convex combination of
    # the rates of both valve states with dg/dt = 0, the limit of a valve chattering
    # infinitely fast; a pure state where that one alone keeps g on the surface or leaves it
    f1, f0, a1, a0 = _both_states(y, u, p)
    if a0 <= 0.0:
        lam = 0.0
    elif a1 >= 0.0:
        lam = 1.0
    else:
        lam = a0 / (a0 - a1)
    m = 1.0 - lam
    return (lam * f1[0] + m * f0[0], lam * f1[1] + m * f0[1], lam * f1[2] + m * f0[2],
            lam * f1[3] + m * f0[3], lam * f1[4] + m * f0[4])


def _switch_fraction(g0, g1, d0, d1):
    # zero of the cubic Hermite interpolant of g over the sub-step (values g0, g1,
    # derivatives d0, d1 per unit fraction), bracketed by the sign change: bisection
    lo, hi = 0.0, 1.0
    up = g0 >= 0.0
    for _ in range(48):
        th = 0.5 * (lo + hi)
        t2 = th * th
        t3 = t2 * th
        g = ((2.0 * t3 - 3.0 * t2 + 1.0) * g0 + (t3 - 2.0 * t2 + th) * d0
             + (3.0 * t2 - 2.0 * t3) * g1 + (t3 - t2) * d1)
        if (g >= 0.0) == up:
            lo = th
        else:
            hi = th
    return 0.5 * (lo + hi)


def valve_switch_substep(y, yn, k1, g0, g1, ta, tb, ua, ub, rod, w, extra, p, sv):
    # the valve switched over the sub-step ta..tb (g0, g1 of opposite sign): locate the
    # instant on the cubic Hermite interpolant of g (g is linear in the state, so dg/dt
    # = g(dx/dt)); RK4 up to it with the old state, the rest with the new state, or
    # sliding if both states push g back to 0. Returns the state at tb.
    h = tb - ta
    d0 = h * valve_switch(k1, p)[0]
    d1 = h * valve_switch(plant_rhs_mode(yn, ub, p, rod), p)[0]
    th = _switch_fraction(g0, g1, d0, d1) * h
    ue = plant_inputs(ta + th, w, extra, sv)
    ye, _k = _rk4(plant_rhs_mode, y, ua, plant_inputs(ta + 0.5 * th, w, extra, sv), ue, th,
                  p, rod)
    um = plant_inputs(ta + th + 0.5 * (h - th), w, extra, sv)
    _f1, _f0, a1, a0 = _both_states(ye, ue, p)
    if a0 > 0.0 > a1:  # both states push g back to 0: slide
        return _rk4(sliding_rate, ye, ue, um, ub, h - th, p, rod)[0]
    return _rk4(plant_rhs_mode, ye, ue, um, ub, h - th, p, 1.0 - rod)[0]


def _substep(y, g0, ta, tb, ua, um, ub, w, extra, p, sv):
    # RK4 from ta to tb (inputs ua, um, ub at the start, middle, end) with the valve
    # state held, or split at the valve's switch (valve_switch_substep). Returns the
    # state at tb and the switching function g there.
    rod = 1.0 if g0 >= 0.0 else 0.0
    yn, k1 = _rk4(plant_rhs_mode, y, ua, um, ub, tb - ta, p, rod)
    g1 = valve_switch(yn, p)[0]
    if (g1 >= 0.0) == (g0 >= 0.0):
        return yn, g1
    yn = valve_switch_substep(y, yn, k1, g0, g1, ta, tb, ua, ub, rod, w, extra, p, sv)
    return yn, valve_switch(yn, p)[0]


def plant_inputs_before(t, w, extra, sv):
    # the left limits at t (they differ from plant_inputs only at the input jumps)
    return (w, _load_force_before(t, sv) + extra[0], _d1_before(t, sv) + extra[1],
            _d2_before(t, sv) + extra[2])


def _stage_inputs(i, t, h, w, extra, sv, tab, k):
    # inputs at stage i (time t + (i/2) h) of sample k, which starts at t: from the
    # batch engine's table if there is one (plant_input_table: the same numbers)
    if tab.shape[0] > 0:
        return (w, sv[6] * tab[k, i, 0] + extra[0], tab[k, i, 1] + extra[1],
                tab[k, i, 2] + extra[2])
    return plant_inputs(t + (0.5 * i) * h, w, extra, sv)


def plant_input_table(n, dt, nsub, sv):
    # the scenario's inputs at every stage time of samples 0..n-1 (t = k dt, the time
    # of sample k in both engines): load shape (F / amplitude), d1, d2
    h = dt / nsub
    tab = _np.empty((n, 2 * nsub + 1, 3))
    for k in range(n):
        t = k * dt
        for i in range(2 * nsub + 1):
            ts = t + (0.5 * i) * h
            tab[k, i, 0] = _load_shape(ts, sv)
            tab[k, i, 1] = _d1(ts, sv)
            tab[k, i, 2] = _d2(ts, sv)
    return tab


def _jump_substep(y, g, ta, tb, jumps, ua, ub, w, extra, p, sv):
    # a sub-step ta..tb that contains one or both input jumps (times in jumps, sorted):
    # up to each jump with the values before it, then on from it with the values after
    s, us = ta, ua
    for tj in jumps:
        if s < tj <= tb:
            y, g = _substep(y, g, s, tj, us, plant_inputs(s + 0.5 * (tj - s), w, extra, sv),
                            plant_inputs_before(tj, w, extra, sv), w, extra, p, sv)
            s, us = tj, plant_inputs(tj, w, extra, sv)
    if tb > s:
        y, g = _substep(y, g, s, tb, us, plant_inputs(s + 0.5 * (tb - s), w, extra, sv), ub,
                        w, extra, p, sv)
    return y, g


def _sample(x, w, extra, t, dt, nsub, p, sv, tab, k):
    # (x and the result are tuples) nsub RK4 sub-steps over sample k, which starts at
    # t, pump speed held (_substep: valve switching located, sliding on P1 = P2). A
    # sub-step that contains an input jump (the onset, the load switch) ends there
    # (with the values before the jump) and the rest starts after it. Without these,
    # each switch or jump costs an O(h) error. tab: plant_input_table or an empty
    # (0, 1, 3) array (direct inputs). Also returns whether a sub-step ended in the
    # stiff regime (an end stop in contact or a relief valve open: stiff_regime > 0).
    h = dt / nsub
    y = x
    ua = _stage_inputs(0, t, h, w, extra, sv, tab, k)
    g = valve_switch(y, p)[0]
    jumps = _input_jump_times(sv)
    stiff = False
    for j in range(nsub):
        ta = t + j * h
        tb = t + (j + 1) * h
        ub = _stage_inputs(2 * j + 2, t, h, w, extra, sv, tab, k)
        if ta < jumps[0] <= tb or ta < jumps[1] <= tb:
            y, g = _jump_substep(y, g, ta, tb, jumps, ua, ub, w, extra, p, sv)
        else:
            y, g = _substep(y, g, ta, tb, ua, _stage_inputs(2 * j + 1, t, h, w, extra, sv, tab,
                                                            k), ub, w, extra, p, sv)
        if stiff_regime(y, p)[0] > 0.0:
            stiff = True
        ua = ub
    return y, stiff


def plant_step_tuples(x, w, extra, t, dt, nsub, nstiff, p, sv, tab, k):
    # one sample (x and the result are tuples; p, sv, extra too: plant_tuples): nsub RK4
    # sub-steps (_sample) where the plant moves freely, nstiff where an end stop or a relief
    # valve acts (chosen per run from the plant's stiffness, simulation/stiffness.py). A
    # sample that starts in that regime takes nstiff sub-steps; one that enters it (a
    # sub-step ends there) is redone from its start with nstiff. Those use the direct inputs
    # (the table has nsub's stage times): the same numbers as the table, so both engines
    # stay bitwise equal. With nstiff <= nsub: always nsub (a fixed step).
    redo = nstiff > nsub
    ns, tb = nsub, tab
    if redo and stiff_regime(x, p)[0] > 0.0:
        ns, tb, redo = nstiff, _np.empty((0, 1, 3)), False
    while True:  # one call site of _sample (inlined): at most twice
        y, stiff = _sample(x, w, extra, t, dt, ns, p, sv, tb, k)
        if not (redo and stiff):
            return y
        ns, tb, redo = nstiff, _np.empty((0, 1, 3)), False


def plant_step_table(x, w, extra, t, dt, nsub, nstiff, p, sv, tab, k):
    # plant_step_tuples with p, sv, extra as arrays (or tuples)
    pt, st, et = plant_tuples(p, sv, extra)
    return plant_step_tuples(x, w, et, t, dt, nsub, nstiff, pt, st, tab, k)


#: Columns of plant_step_lanes' work array (one row per case): the state, the four RK4
#: rates, the switching function, the valve state held, and whether the case advances with
#: the others (1), ended a sub-step in the stiff regime (2) or took plant_step_table (0).
LANE_Y, LANE_K, LANE_G, LANE_ROD, LANE_FLAG, LANE_WIDTH = 0, 5, 25, 26, 27, 28


def _get5(a, i, j):
    return (a[i, j], a[i, j + 1], a[i, j + 2], a[i, j + 3], a[i, j + 4])


def _set5(a, i, j, y):
    for r in range(5):
        a[i, j + r] = y[r]


def plant_step_lanes(xs, ws, live, t, dt, nsub, nstiff, pts, sts, tab, k, ys, wk, extra):
    # plant_step_table for every live case i at once (xs[i] -> ys[i]; pump speed ws[i],
    # parameters pts[i], sts[i]; one sample clock t, dt, nsub, nstiff and input table tab for
    # all): the same operations on the same numbers, case by case, so the same result
    # bitwise. The cases advance together stage by stage of each RK4 sub-step (the rate of
    # case i, then of case i + 1, ...): their arithmetic is independent, so the processor
    # overlaps it, where one case's stages wait on each other. A case whose sample starts in
    # the stiff regime or contains an input jump takes plant_step_table itself, one whose
    # sub-step ends in the stiff regime is redone with nstiff sub-steps as there, a valve
    # switch inside a sub-step is located by valve_switch_substep as in _substep. wk: the
    # work array (len(xs), LANE_WIDTH); pts, sts: lists of each case's parameter and scenario
    # tuples, extra the inputs' extra terms (plant_tuples).
    m = xs.shape[0]
    h = dt / nsub
    redo = nstiff > nsub
    for i in range(m):
        wk[i, LANE_FLAG] = 0.0
        if not live[i]:
            continue
        x = _get5(xs, i, 0)
        jumps = _input_jump_times(sts[i])
        single = redo and stiff_regime(x, pts[i])[0] > 0.0
        for j in range(nsub):
            ta = t + j * h
            tb = t + (j + 1) * h
            if ta < jumps[0] <= tb or ta < jumps[1] <= tb:
                single = True
        if single:
            _set5(ys, i, 0, plant_step_tuples(x, ws[i], extra, t, dt, nsub, nstiff, pts[i],
                                              sts[i], tab, k))
        else:
            wk[i, LANE_FLAG] = 1.0
            _set5(wk, i, LANE_Y, x)
            wk[i, LANE_G] = valve_switch(x, pts[i])[0]
    for j in range(nsub):
        ta = t + j * h
        tb = t + (j + 1) * h
        hs = tb - ta
        a = 0.5 * hs
        for i in range(m):  # stage 1 of every case, then stage 2, ...
            if wk[i, LANE_FLAG] > 0.0:
                rod = 1.0 if wk[i, LANE_G] >= 0.0 else 0.0
                wk[i, LANE_ROD] = rod
                ua = _stage_inputs(2 * j, t, h, ws[i], extra, sts[i], tab, k)
                _set5(wk, i, LANE_K, plant_rhs_mode(_get5(wk, i, LANE_Y), ua, pts[i], rod))
        for s in range(1, 4):
            c = 2 * j + 1 if s < 3 else 2 * j + 2  # the middle twice, then the end
            f = a if s < 3 else hs
            for i in range(m):
                if wk[i, LANE_FLAG] > 0.0:
                    y = _rk4_stage(_get5(wk, i, LANE_Y), _get5(wk, i, LANE_K + 5 * (s - 1)), f)
                    u = _stage_inputs(c, t, h, ws[i], extra, sts[i], tab, k)
                    _set5(wk, i, LANE_K + 5 * s, plant_rhs_mode(y, u, pts[i], wk[i, LANE_ROD]))
        for i in range(m):
            if wk[i, LANE_FLAG] > 0.0:
                p = pts[i]
                y = _get5(wk, i, LANE_Y)
                k1 = _get5(wk, i, LANE_K)
                yn = _rk4_sum(y, k1, _get5(wk, i, LANE_K + 5), _get5(wk, i, LANE_K + 10),
                              _get5(wk, i, LANE_K + 15), hs / 6.0)
                g0 = wk[i, LANE_G]
                g1 = valve_switch(yn, p)[0]
                if (g1 >= 0.0) != (g0 >= 0.0):  # _substep's valve switch
                    ua = _stage_inputs(2 * j, t, h, ws[i], extra, sts[i], tab, k)
                    ub = _stage_inputs(2 * j + 2, t, h, ws[i], extra, sts[i], tab, k)
                    yn = valve_switch_substep(y, yn, k1, g0, g1, ta, tb, ua, ub,
                                              wk[i, LANE_ROD], ws[i], extra, p, sts[i])
                    g1 = valve_switch(yn, p)[0]
                _set5(wk, i, LANE_Y, yn)
                wk[i, LANE_G] = g1
                if stiff_regime(yn, p)[0] > 0.0:
                    wk[i, LANE_FLAG] = 2.0
    for i in range(m):
        if wk[i, LANE_FLAG] == 2.0 and redo:  # plant_step_tuples's redo with nstiff
            _set5(ys, i, 0, plant_step_tuples(_get5(xs, i, 0), ws[i], extra, t, dt, nstiff,
                                              nstiff, pts[i], sts[i], _np.empty((0, 1, 3)),
                                              0))
        elif wk[i, LANE_FLAG] > 0.0:
            for r in range(5):
                ys[i, r] = wk[i, LANE_Y + r]


def plant_sample(x, w, extra, t, dt, nsub, nstiff, p, sv):
    # plant_step_table with the direct inputs, on arrays (the python-control block's step)
    return _np.array(plant_step_table((x[0], x[1], x[2], x[3], x[4]), w, extra, t, dt, nsub,
                                      nstiff, p, sv, _np.empty((0, 1, 3)), 0))


def plant_step(x, w, extra, t, dt, nsub, p, sv):
    # one sample with nsub sub-steps throughout (a fixed step)
    return plant_sample(x, w, extra, t, dt, nsub, nsub, p, sv)


def plant_rate(t, x, w, extra, p, sv):
    return _np.array(plant_rhs(x, _np.array(plant_inputs(t, w, extra, sv)), p))


def plant_output_values(x, p):
    x3, xcd = plant_out(x, p)
    return (x[0], x[1], x3, x[2], x[3], x[4], xcd)


def plant_outputs(x, p):
    return _np.array(plant_output_values(x, p))


def plant_rates_series(time, states, w, p, sv):
    # plant_rate at every sample, without its two arrays and a state copy per sample (they
    # were half of the run's true lumped disturbances' cost): the same numbers
    n = time.shape[0]
    out = _np.empty((5, n))
    extra = _np.zeros(3)
    x = _np.empty(5)
    for k in range(n):
        for i in range(5):
            x[i] = states[i, k]
        r = plant_rhs(x, plant_inputs(time[k], w[k], extra, sv), p)
        for i in range(5):
            out[i, k] = r[i]
    return out


def plant_jacobians(xs, rods, p):
    # d rhs/dx (plant_jacobian_mode, inputs zero) at each state xs[i] with the valve state
    # rods[i] held: the stiffness estimate's samples (simulation/stiffness.py) in one loop
    n = xs.shape[0]
    out = _np.empty((n, 5, 5))
    u = _np.zeros(4)
    for i in range(n):
        jac = plant_jacobian_mode(xs[i], u, p, rods[i])
        for r in range(5):
            for c in range(5):
                out[i, r, c] = jac[5 * r + c]
    return out


def controller_model_series(x1, p):
    # alpha(x1) and beta(x1) of eq. (6) at each position of x1 (parameters p): the truth
    # x4, x5 at every sample of a run (simulation/truth.py), in one compiled loop
    n = x1.shape[0]
    alpha = _np.empty(n)
    beta = _np.empty(n)
    for k in range(n):
        alpha[k] = cm_alpha(x1[k], p)[0]
        beta[k] = cm_beta(x1[k], p)[0]
    return alpha, beta


def plant_endpoint_series(time, states, w, k0, k1, p, sv):
    # the energy balance's integrands (simulation/energy.py) in one loop: the inputs (4) and
    # the auxiliary outputs (8) at both ends of each sample k0..k1-1 with w_k held; "a" at
    # t_k (plant_inputs), "b" at t_k+1 before any jump there (plant_inputs_before)
    n = k1 - k0
    ua = _np.empty((4, n))
    aa = _np.empty((8, n))
    ub = _np.empty((4, n))
    ab = _np.empty((8, n))
    extra = _np.zeros(3)
    for j in range(n):
        k = k0 + j
        u = _np.array(plant_inputs(time[k], w[k], extra, sv))
        a = plant_aux(states[:, k].copy(), u, p)
        v = _np.array(plant_inputs_before(time[k + 1], w[k], extra, sv))
        b = plant_aux(states[:, k + 1].copy(), v, p)
        ua[:, j] = u
        ub[:, j] = v
        _put_aux(aa, j, a)
        _put_aux(ab, j, b)
    return ua, aa, ub, ab


def _put_aux(out, j, a):
    # plant_aux's tuple mixes floats and an int (the valve state): element by element
    out[0, j] = a[0]
    out[1, j] = a[1]
    out[2, j] = a[2]
    out[3, j] = a[3]
    out[4, j] = a[4]
    out[5, j] = a[5]
    out[6, j] = a[6]
    out[7, j] = a[7]


def plant_truth_fine(time, states, w, nfine, nstiff, p, sv, pcm, c):
    # the disturbances the ESOs estimate (simulation/truth.py: x4 [N/kg], x5 [N/s]) inside
    # every sample k = 0..n-2, at t_k + j dt/nfine for j = 0..nfine (j = nfine is the left
    # limit at t_k+1, w_k still held): the plant re-integrated from the recorded state x_k
    # with w_k held, one RK4 sub-step per interval (nstiff in the stiff regime). j = 0 is
    # truth.py's value at the sample. pcm: the controller model's parameter vector; c =
    # (m_L, B_m, D_p of the controller model, A_1, A_2 of the plant). The input of the
    # continuous-time observer of Theorem 1 (analysis/theorem1.py).
    n = time.shape[0] - 1
    x4 = _np.empty((n, nfine + 1))
    x5 = _np.empty((n, nfine + 1))
    extra = _np.zeros(3)
    tab = _np.empty((0, 1, 3))
    pt, st, et = plant_tuples(p, sv, extra)
    for k in range(n):
        h = (time[k + 1] - time[k]) / nfine
        y = (states[0, k], states[1, k], states[2, k], states[3, k], states[4, k])
        for j in range(nfine + 1):
            t = time[k] + j * h
            if j < nfine:
                u = plant_inputs(t, w[k], extra, sv)
            else:
                u = plant_inputs_before(time[k + 1], w[k], extra, sv)
            r = plant_rhs(y, _np.array(u), p)
            x3 = plant_out(y, p)[0]
            x4[k, j] = (x3 - c[1] * y[1]) / c[0] - r[1]
            x5[k, j] = (-cm_alpha(y[0], pcm)[0] * y[1] + cm_beta(y[0], pcm)[0] * c[2] * w[k]
                        - (c[3] * r[2] - c[4] * r[3]))
            if j < nfine:
                y = plant_step_tuples(y, w[k], et, t, h, 1, nstiff, pt, st, tab, 0)
    return x4, x5
