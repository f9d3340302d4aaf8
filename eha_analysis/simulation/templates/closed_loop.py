"""Template of the sampled-data closed loop: text that core/generated.py assembles, not a module.

The body below the line :data:`eha_analysis.core.generated.BODY` is the compiled loop of
the fast engine (:mod:`eha_analysis.simulation.engine`), for the paper's controllers and for
users' alike. :func:`eha_analysis.simulation.engine.kernel` and
:func:`~eha_analysis.simulation.engine.user_kernel` assemble it
(:func:`eha_analysis.core.generated.assemble`) after two constants: ``LOOP_OF`` (whose loop
it is) and ``USER_STEP`` (the spec of a user's controller, :func:`eha_analysis.simulation.user.resolve`,
or "" for the paper's controllers, whose step :func:`~eha_analysis.simulation.engine.no_user_step`
is never called). The body binds the plant's compiled kernels as module globals, so numba's
on-disk cache keeps the loop with every callee linked in.
"""
from typing import TYPE_CHECKING

if not TYPE_CHECKING:  # the guard: this file is a template
    raise ImportError("eha_analysis/simulation/templates/closed_loop.py is a template, not a "
                      "module: the fast engine assembles and compiles it (use "
                      "eha_analysis.simulation.engine.kernel or user_kernel)")

if TYPE_CHECKING:  # constants the assembler writes before the body
    LOOP_OF: str
    USER_STEP: str

# ---- template body: assembled by eha_analysis.core.generated ----
import math

import numpy as np

from eha_analysis.core.scenario import reference
from eha_analysis.simulation import engine as _engine
from eha_analysis.simulation import user as _user
from eha_analysis.simulation.controllers import (adrc_output, adrc_update, backstepping_law,
                                                 limit_torque, pid_integrate, pid_law, saturate)
from eha_analysis.infra.jit import as_tuple
from eha_analysis.simulation.engine import (KIND_ADRC, KIND_BACKSTEPPING, KIND_PID,
                                            KIND_USER, N_GAINS, ROW_ADRC, ROW_ESO, ROW_IE,
                                            RUN_BAD_OUTPUT, RUN_BAD_STATE, RUN_COMPLETED,
                                            RUN_DIVERGED, RUN_STOPPED, record_plant)
from eha_analysis.simulation.observers import eso_pair, eso_pair_step
from eha_analysis.simulation.plant import sane
from eha_analysis.simulation.sensors import measure

_MODEL = _engine._bind()
_STEP, _PLANT_OUT = _engine._STEP, _engine._PLANT_OUT
_LANES, _LANE_WIDTH = _MODEL.plant_step_lanes, _MODEL.LANE_WIDTH
_TUPLES, _N_PARAMS = _MODEL.plant_tuples, _MODEL.N_PARAMS
#: The gains' tuple of a user controller's loop (its own parameter vector stays an array).
_NO_GAINS = (0.0,) * N_GAINS
_CM_ALPHA, _CM_BETA = _engine._CM_ALPHA, _engine._CM_BETA
_USER_STEP = _user.resolve(USER_STEP).step if USER_STEP else _engine.no_user_step
NOGIL = ("closed_loop", "closed_loop_lanes")  # run in a helper thread (infra.stops)
INLINE = ("paper_output", "paper_update")


def _row4(noise, k):
    # row k of a noise table, as a tuple; zeros from a table of no rows (an ideal sensor:
    # the measurement adds them as it adds a table's zeros)
    if noise.shape[0] == 0:
        return (0.0, 0.0, 0.0, 0.0)
    return (noise[k, 0], noise[k, 1], noise[k, 2], noise[k, 3])


def _state4(c):
    # a paper controller's state (C1/C2: the ESO states x2h, x4h, x3h, x5h; C4: ie, 0, 0, 0;
    # C5: v1, v2, z1, z2) as a tuple
    return (c[0], c[1], c[2], c[3])


#: The paper controller's state in a user controller's loop (not used there).
_NO_STATE = (0.0, 0.0, 0.0, 0.0)


def closed_loop(x0, c0, e0, p, sv, cmp, noise, sens, dt, nsub, nstiff, n, kind, g, eg, eso, wm,
                tl, rec, urec, z1, tab, stop):
    """The closed loop, samples 0..n: the compiled loops of :func:`~eha_analysis.simulation.engine.kernel`
    (the paper's controllers) and :func:`~eha_analysis.simulation.engine.user_kernel` (a
    user's) are this function, assembled by :func:`eha_analysis.core.generated.assemble`
    into a module whose globals are the plant's kernels and the user's step
    ``_USER_STEP`` (:func:`~eha_analysis.simulation.engine.no_user_step` for the paper's),
    so numba caches each loop on disk under a key that covers this file, the engine's, the
    model and the file that defines the step.

    Returns (k, code, state, last): code :data:`RUN_COMPLETED` (k = -1, state the final
    plant state), :data:`RUN_DIVERGED` (the plant's sample k failed: state what it returned,
    last the state before it and w, (6,)), :data:`RUN_BAD_OUTPUT` (the user's step returned
    a non-finite w: last[5]), :data:`RUN_BAD_STATE` (a non-finite user state: in state),
    :data:`RUN_STOPPED` (``stop[0]`` was set, read before each sample:
    infra.stops.run_stoppable).

    The arguments are the fields of :class:`eha_analysis.simulation.loop_args.LoopArgs`, in
    its order (documented there, one by one), then ``stop``. In short: x0 (5,) plant state; c0 the controller state (C1/C2: the ESO states x2h, x4h, x3h,
    x5h; C4: ie; C5: v1, v2, z1, z2; a user controller: its own, (n_u,)); e0 (4,) a user
    controller's ESO states (x2h, x4h, x3h, x5h), advanced if ``eso``, eg = (l1, l2, m_L,
    B_m, D_p) their gains and controller model; p, cmp plant and controller-model
    parameter vectors; sv scenario vector; nsub, nstiff the plant's RK4 sub-steps (free
    motion; end-stop contact or relief); noise (>= n+1, 4), or (0, 4) for an ideal sensor; sens = (q_x1, q_P, P_s0, A_1,
    A_2); kind KIND_*; g the gains (see _gain_vector) or the user's parameter vector; wm
    the speed limit; tl the torque limit (controllers.TorqueLimit.vector or TORQUE_OFF:
    the plant gets the commanded speed, the controllers keep it); rec (len(RECORDED),
    n+1) and urec (n_u, n+1), or with 0 columns to skip recording; z1 (n+1,) receives
    x1 - x1d; tab the scenario's inputs at the plant's stage times (plant_input_table
    of the generated module, n+1 samples).
    """
    x = (x0[0], x0[1], x0[2], x0[3], x0[4])
    c = c0.copy()  # a user controller's state
    cp = _state4(c0) if kind != KIND_USER else _NO_STATE  # a paper controller's
    e = e0.copy()
    # the vectors the loop reads as tuples (values: no reference counting at each call)
    pt, st, extra = _TUPLES(p, sv, (0.0, 0.0, 0.0))
    cmt, tlt, se = as_tuple(cmp, _N_PARAMS), as_tuple(tl, 6), as_tuple(sens, 5)
    gt = as_tuple(g, N_GAINS) if kind != KIND_USER else _NO_GAINS
    record = rec.shape[1] > 0
    nu = c.shape[0]
    wprev = 0.0  # the speed the pump had (the motor starts at rest)
    for k in range(n + 1):
        if stop[0] != 0:  # Ctrl-C, SIGTERM or a time limit (infra.stops)
            return k, RUN_STOPPED, np.array(x), np.zeros(6)
        t = k * dt
        yp = _PLANT_OUT(x, pt)  # a tuple
        y1, y2, y3, P1m, P2m = measure(yp[0], yp[1], yp[3], yp[4], _row4(noise, k), se[0],
                                       se[1], se[2], se[3], se[4])
        ref = reference(t, st)
        if kind != KIND_USER:  # C1/C2, C4, C5
            w = paper_output(kind, cp, y1, y2, y3, ref, gt, cmt, wm)
        else:  # a user controller's step (its arguments copies: it may write to them)
            meas = np.empty(5)
            meas[0], meas[1], meas[2], meas[3], meas[4] = y1, y2, y3, P1m, P2m
            refa = np.empty(4)
            refa[0], refa[1], refa[2], refa[3] = ref[0], ref[1], ref[2], ref[3]
            est = e.copy() if eso else np.zeros(4)
            cn, wu = _USER_STEP(c.copy(), meas, refa, est, g, dt)
            if not math.isfinite(wu):
                return k, RUN_BAD_OUTPUT, np.array(x), np.array((x[0], x[1], x[2], x[3], x[4],
                                                                 wu))
            w = saturate(wu, wm)
        wa = limit_torque(w, wprev, yp[3] - yp[4], tlt, dt)  # w itself without a limit
        z1[k] = x[0] - ref[0]
        if record:
            record_plant(rec, k, yp, wa, y1, y2, y3, P1m, P2m, ref)
            # the controller's rows: the ESO states (C1/C2: in c; a user controller: e),
            # C4's integral, C5's states; a user controller's own states to urec
            if kind == KIND_BACKSTEPPING:
                for i in range(4):
                    rec[ROW_ESO + i, k] = cp[i]
            elif kind == KIND_PID:
                rec[ROW_IE, k] = cp[0]
            elif kind == KIND_ADRC:
                for i in range(4):
                    rec[ROW_ADRC + i, k] = cp[i]
            else:
                for i in range(4):
                    rec[ROW_ESO + i, k] = e[i]
                for i in range(nu):
                    urec[i, k] = c[i]
        if kind == KIND_USER:
            c = cn  # the user's state after the sample (checked after the plant's)
        # ---- updates, all from the signals of sample k
        xn = _STEP(x, wa, extra, t, dt, nsub, nstiff, pt, st, tab, k)
        if not sane(xn):
            return k, RUN_DIVERGED, np.array(xn), np.array((x[0], x[1], x[2], x[3], x[4], wa))
        if kind != KIND_USER:
            cp = paper_update(kind, cp, y1, y2, y3, ref, w, gt, cmt, wm, dt)
        else:
            if eso:
                R2 = -_CM_ALPHA(y1, cmt)[0] * y2 + _CM_BETA(y1, cmt)[0] * eg[4] * w
                eso_pair_step(e, y2, y3, R2, eg[0], eg[1], eg[2], eg[3], dt)
            for i in range(nu):
                if not math.isfinite(c[i]):
                    return k, RUN_BAD_STATE, c.copy(), np.array((x[0], x[1], x[2], x[3], x[4],
                                                                w))
        x = xn
        wprev = wa
    return -1, RUN_COMPLETED, np.array(x), np.zeros(6)


def closed_loop_lanes(x0, c0, p, sv, cmp, noise, nidx, sens, dt, nsub, nstiff, n, kind, g,
                      wm, tl, z1, tab, k_end, code, state, last, stop):
    """:func:`closed_loop` of many cases of the paper's controllers in lock-step: one sample
    clock (dt, n, the plant's sub-steps nsub, nstiff and input table tab shared), every
    case's sample k, then the next; each case the same operations on the same numbers as
    its own :func:`closed_loop` (no record: the tracking error only), so the same result
    bitwise. The plant's samples of all cases advance together (``plant_step_lanes`` of the
    model: the processor overlaps the cases' independent arithmetic).

    Row i of each argument is case i's argument of :func:`closed_loop` (the fields of
    :class:`eha_analysis.simulation.loop_args.LaneArgs`, documented there): x0 (m, 5), c0
    (m, 4), p, sv, cmp, sens, g, tl (m, ...), kind, wm (m,); noise (tables, n+1, 4) with
    case i's table noise[nidx[i]] (cases without noise share a table of zeros); z1 (m,
    n+1) receives each case's x1 - x1d. A case that ends (the plant diverged) is masked:
    the others go on, and its outcome is written where :func:`closed_loop` returns it,
    k_end[i], code[i], state[i] (5,), last[i] (6,); a stop (``stop[0]``) ends all.
    """
    m = x0.shape[0]
    x = x0.copy()
    xn = np.empty((m, 5))
    w = np.empty(m)
    wa = np.empty(m)
    wprev = np.zeros(m)  # the speed each pump had (the motors start at rest)
    sig = np.empty((m, 7))  # the sample's y1, y2, y3 and reference (x1d and 3 derivatives)
    wk = np.empty((m, _LANE_WIDTH))
    extra = (0.0, 0.0, 0.0)
    # each case's vectors as tuples (values: no reference counting at each call)
    pts = [_TUPLES(p[i], sv[i], extra)[0] for i in range(m)]
    sts = [_TUPLES(p[i], sv[i], extra)[1] for i in range(m)]
    cmts = [as_tuple(cmp[i], _N_PARAMS) for i in range(m)]
    gts = [as_tuple(g[i], N_GAINS) for i in range(m)]
    tlts = [as_tuple(tl[i], 6) for i in range(m)]
    ses = [as_tuple(sens[i], 5) for i in range(m)]
    cs = [_state4(c0[i]) for i in range(m)]  # the controllers' states
    live = np.ones(m, np.bool_)
    nlive = m
    for i in range(m):
        k_end[i], code[i] = -1, RUN_COMPLETED
    for k in range(n + 1):
        if stop[0] != 0:  # Ctrl-C, SIGTERM or a time limit (infra.stops)
            for i in range(m):
                if live[i]:
                    k_end[i], code[i] = k, RUN_STOPPED
                    state[i, :] = x[i]
            return
        t = k * dt
        for i in range(m):
            if live[i]:
                si, j = ses[i], nidx[i]
                y1, y2, y3, _P1m, _P2m = measure(x[i, 0], x[i, 1], x[i, 2], x[i, 3],
                                                 (noise[j, k, 0], noise[j, k, 1],
                                                  noise[j, k, 2], noise[j, k, 3]),
                                                 si[0], si[1], si[2], si[3], si[4])
                ref = reference(t, sts[i])
                w[i] = paper_output(kind[i], cs[i], y1, y2, y3, ref, gts[i], cmts[i], wm[i])
                wa[i] = limit_torque(w[i], wprev[i], x[i, 2] - x[i, 3], tlts[i], dt)
                z1[i, k] = x[i, 0] - ref[0]
                sig[i, 0], sig[i, 1], sig[i, 2] = y1, y2, y3
                sig[i, 3], sig[i, 4], sig[i, 5], sig[i, 6] = ref[0], ref[1], ref[2], ref[3]
        _LANES(x, wa, live, t, dt, nsub, nstiff, pts, sts, tab, k, xn, wk, extra)
        for i in range(m):
            if not live[i]:
                continue
            if not sane((xn[i, 0], xn[i, 1], xn[i, 2], xn[i, 3], xn[i, 4])):
                k_end[i], code[i] = k, RUN_DIVERGED
                state[i, :] = xn[i]
                last[i, :5] = x[i]
                last[i, 5] = wa[i]
                live[i] = False
                nlive -= 1
                continue
            ref = (sig[i, 3], sig[i, 4], sig[i, 5], sig[i, 6])
            cs[i] = paper_update(kind[i], cs[i], sig[i, 0], sig[i, 1], sig[i, 2], ref, w[i],
                                 gts[i], cmts[i], wm[i], dt)
            for r in range(5):
                x[i, r] = xn[i, r]
            wprev[i] = wa[i]
        if nlive == 0:
            break
    for i in range(m):
        if live[i]:
            state[i, :] = x[i]


def paper_output(kind, c, y1, y2, y3, ref, g, cmp, wm):
    """The pump-speed command of a paper controller (kind KIND_BACKSTEPPING, KIND_PID or
    KIND_ADRC, gains g, state c) at a sample, within the speed limit wm: C1/C2 the static
    law on the measurements and the ESO states, C4 and C5 from their state."""
    if kind == KIND_BACKSTEPPING:
        use = g[6] > 0.5
        w = backstepping_law(y1, y2, y3, c[1] if use else 0.0, c[3] if use else 0.0,
                             ref, g[0], g[1], g[2], g[3], g[4], g[5] > 0.5,
                             g[9], g[10], _CM_ALPHA(y1, cmp)[0], _CM_BETA(y1, cmp)[0],
                             g[11])[0]
        return saturate(w, wm)
    if kind == KIND_PID:
        return saturate(pid_law(y1, y2, c[0], ref, g[0], g[1], g[2])[0], wm)
    return saturate(adrc_output(c, g[0], g[1], g[2]), wm)


def paper_update(kind, c, y1, y2, y3, ref, w, g, cmp, wm, dt):
    """A paper controller's state after the sample (a tuple, from the state c), from the
    sample's signals and its command w (:func:`paper_output`): C1/C2 both ESOs, C4 its
    integral, C5 its tracking differentiator and ESO."""
    if kind == KIND_BACKSTEPPING:
        R2 = -_CM_ALPHA(y1, cmp)[0] * y2 + _CM_BETA(y1, cmp)[0] * g[11] * w
        return eso_pair(c, y2, y3, R2, g[7], g[8], g[9], g[10], dt)
    if kind == KIND_PID:
        wu, ep = pid_law(y1, y2, c[0], ref, g[0], g[1], g[2])
        return (pid_integrate(c[0], ep, wu, wm, dt), c[1], c[2], c[3])
    return adrc_update(c, y1, ref[0], w, g[0], g[3], g[4], g[2], g[5], g[6], dt)
