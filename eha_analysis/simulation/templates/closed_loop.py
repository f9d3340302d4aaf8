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
from eha_analysis.simulation.engine import (KIND_ADRC, KIND_BACKSTEPPING, KIND_PID,
                                            KIND_USER, ROW_ADRC, ROW_ESO, ROW_IE,
                                            RUN_BAD_OUTPUT, RUN_BAD_STATE, RUN_COMPLETED,
                                            RUN_DIVERGED, RUN_STOPPED, record_plant)
from eha_analysis.simulation.observers import eso_pair_step
from eha_analysis.simulation.plant import sane
from eha_analysis.simulation.sensors import measure

_engine._bind()
_STEP, _PLANT_OUT = _engine._STEP, _engine._PLANT_OUT
_CM_ALPHA, _CM_BETA = _engine._CM_ALPHA, _engine._CM_BETA
_USER_STEP = _user.resolve(USER_STEP).step if USER_STEP else _engine.no_user_step
NOGIL = ("closed_loop",)  # run in a helper thread (infra.stops.run_stoppable)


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
    motion; end-stop contact or relief); noise (>= n+1, 4); sens = (q_x1, q_P, P_s0, A_1,
    A_2); kind KIND_*; g the gains (see _gain_vector) or the user's parameter vector; wm
    the speed limit; tl the torque limit (controllers.TorqueLimit.vector or TORQUE_OFF:
    the plant gets the commanded speed, the controllers keep it); rec (len(RECORDED),
    n+1) and urec (n_u, n+1), or with 0 columns to skip recording; z1 (n+1,) receives
    x1 - x1d; tab the scenario's inputs at the plant's stage times (plant_input_table
    of the generated module, n+1 samples).
    """
    x = (x0[0], x0[1], x0[2], x0[3], x0[4])
    c = c0.copy()
    e = e0.copy()
    extra = np.zeros(3)
    record = rec.shape[1] > 0
    nu = c.shape[0]
    use = kind == KIND_BACKSTEPPING and g[6] > 0.5
    robust = kind == KIND_BACKSTEPPING and g[5] > 0.5
    wprev = 0.0  # the speed the pump had (the motor starts at rest)
    for k in range(n + 1):
        if stop[0] != 0:  # Ctrl-C, SIGTERM or a time limit (infra.stops)
            return k, RUN_STOPPED, np.array(x), np.zeros(6)
        t = k * dt
        yp = _PLANT_OUT(x, p)  # a tuple
        y1, y2, y3, P1m, P2m = measure(yp[0], yp[1], yp[3], yp[4], noise[k], sens[0],
                                       sens[1], sens[2], sens[3], sens[4])
        ref = reference(t, sv)
        if kind == KIND_BACKSTEPPING:  # C1/C2: static law on measurements and ESO states
            w = backstepping_law(y1, y2, y3, c[1] if use else 0.0, c[3] if use else 0.0,
                                 ref, g[0], g[1], g[2], g[3], g[4], robust,
                                 g[9], g[10], _CM_ALPHA(y1, cmp)[0], _CM_BETA(y1, cmp)[0],
                                 g[11])[0]
            w = saturate(w, wm)
        elif kind == KIND_PID:  # C4
            w = saturate(pid_law(y1, y2, c[0], ref, g[0], g[1], g[2])[0], wm)
        elif kind == KIND_ADRC:  # C5
            w = saturate(adrc_output(c, g[0], g[1], g[2]), wm)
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
        wa = limit_torque(w, wprev, yp[3] - yp[4], tl, dt)  # w itself without a limit
        z1[k] = x[0] - ref[0]
        if record:
            record_plant(rec, k, yp, wa, y1, y2, y3, P1m, P2m, ref)
            # the controller's rows: the ESO states (C1/C2: in c; a user controller: e),
            # C4's integral, C5's states; a user controller's own states to urec
            if kind == KIND_BACKSTEPPING:
                for i in range(4):
                    rec[ROW_ESO + i, k] = c[i]
            elif kind == KIND_PID:
                rec[ROW_IE, k] = c[0]
            elif kind == KIND_ADRC:
                for i in range(4):
                    rec[ROW_ADRC + i, k] = c[i]
            else:
                for i in range(4):
                    rec[ROW_ESO + i, k] = e[i]
                for i in range(nu):
                    urec[i, k] = c[i]
        if kind == KIND_USER:
            c = cn  # the user's state after the sample (checked after the plant's)
        # ---- updates, all from the signals of sample k
        xn = _STEP(x, wa, extra, t, dt, nsub, nstiff, p, sv, tab, k)
        if not sane(xn):
            return k, RUN_DIVERGED, np.array(xn), np.array((x[0], x[1], x[2], x[3], x[4], wa))
        if kind == KIND_BACKSTEPPING:
            R2 = -_CM_ALPHA(y1, cmp)[0] * y2 + _CM_BETA(y1, cmp)[0] * g[11] * w
            eso_pair_step(c, y2, y3, R2, g[7], g[8], g[9], g[10], dt)
        elif kind == KIND_PID:
            wu, ep = pid_law(y1, y2, c[0], ref, g[0], g[1], g[2])
            c[0] = pid_integrate(c[0], ep, wu, wm, dt)
        elif kind == KIND_ADRC:
            c[0], c[1], c[2], c[3] = adrc_update(c, y1, ref[0], w, g[0], g[3], g[4], g[2],
                                                 g[5], g[6], dt)
        else:
            if eso:
                R2 = -_CM_ALPHA(y1, cmp)[0] * y2 + _CM_BETA(y1, cmp)[0] * eg[4] * w
                eso_pair_step(e, y2, y3, R2, eg[0], eg[1], eg[2], eg[3], dt)
            for i in range(nu):
                if not math.isfinite(c[i]):
                    return k, RUN_BAD_STATE, c.copy(), np.array((x[0], x[1], x[2], x[3], x[4],
                                                                w))
        x = xn
        wprev = wa
    return -1, RUN_COMPLETED, np.array(x), np.zeros(6)
