"""The simulation plant as python-control blocks (continuous and sampled-data), and the loop's other blocks.

Both plant blocks evaluate the one right-hand side generated from
:func:`eha_analysis.core.model.plant_equations` (see :mod:`eha_analysis.simulation.plant`
for the signals). The discrete block advances the plant over one sample ``dt`` with
``substeps`` RK4 sub-steps while the pump speed is held (zero-order hold).
"""

from __future__ import annotations

import math

import control as ct
import numpy as np

from eha_analysis.core import generated, variables
from eha_analysis.core.params import Config, PlantParams
from eha_analysis.core.scenario import reference, scenario_vector
from eha_analysis.infra.errors import ParameterError
from eha_analysis.simulation import stiffness, user
from eha_analysis.simulation.controllers import (
    ADRCGains,
    BacksteppingGains,
    PIDGains,
    adrc_b0,
    adrc_output,
    adrc_update,
    backstepping_law,
    limit_torque,
    pid_integrate,
    pid_law,
    saturate,
)
from eha_analysis.simulation.observers import eso_step
from eha_analysis.simulation.plant import OUTPUT_NAMES, PlantModel, kernels, sane
from eha_analysis.simulation.sensors import MEASURED, SensorParams, measure, noise_table


def _signal_docs():
    return {"inputs": list(variables.INPUT_NAMES), "states": list(variables.STATE_NAMES),
            "outputs": list(OUTPUT_NAMES)}


def continuous_block(cfg: Config, plant: PlantParams | None = None, name="plant"):
    """Continuous-time python-control block of the plant (``dt = 0``), the scenario inside.

    Its inputs ``F``, ``d1``, ``d2`` are *added* to the scenario's load and mismatch
    terms, which it generates from ``t`` (with every input zero the piston holds the
    scenario's load); the linear checks use it that way. For a block whose inputs are the
    plant's whole inputs, and python-control ``params`` by field name, see
    :func:`eha_analysis.simulation.pcontrol.plant_system` and
    :func:`~eha_analysis.simulation.pcontrol.scenario_system`.

    Parameters
    ----------
    cfg : Config
        Scenario (load and mismatch terms are generated from ``t`` inside).
    plant : PlantParams, optional
        Plant parameters (default ``cfg.plant``).
    name : str
        System name.

    Returns
    -------
    control.NonlinearIOSystem
        Inputs ``w, F, d1, d2``; states ``x1, x2, P1, P2, xc``; outputs
        ``x1, x2, x3, P1, P2, xc, xc_dot`` (units in the module docstring).
    """
    pm = PlantModel.from_config(cfg, plant)
    rate = kernels()[1]

    def upd(t, x, u, params):
        return rate(float(t), np.asarray(x, float), float(u[0]), np.asarray(u[1:4], float),
                    pm.pvec, pm.svec)

    outputs = kernels()[2]

    def out(t, x, u, params):
        return outputs(np.asarray(x, float), pm.pvec)

    sys = ct.nlsys(upd, out, name=name, dt=0, **_signal_docs())
    sys.plant_model = pm
    sys.direct_feedthrough = False  # outputs are functions of the state
    return sys


def discrete_block(cfg: Config, plant: PlantParams | None = None, name="plant", where="plant",
                   closed_loop=False):
    """Sampled-data python-control block: one RK4-integrated sample per update.

    Sample time and sub-steps come from ``cfg.simulation``, the sub-steps raised
    where the plant's stiffness needs more (:mod:`eha_analysis.simulation.stiffness`;
    the block's ``stiffness`` attribute). The input is held over the sample
    (zero-order hold). The update raises
    :class:`~eha_analysis.infra.errors.SimulationDiverged` (with time, state and
    whether the integrator or the run failed; ``closed_loop``: a controller closes the
    loop) if the state becomes non-finite or absurd.

    Returns
    -------
    control.NonlinearIOSystem
        Same signals as :func:`continuous_block`, ``dt = cfg.simulation.dt``.
    """
    pm = PlantModel.from_config(cfg, plant)
    step = kernels()[0]
    st = stiffness.for_config(cfg, pm)
    dt, nsub, nstiff = cfg.simulation.dt, st.substeps, st.substeps_stiff

    def upd(t, x, u, params):
        xn = step(x, u[0], u[1:4], t, dt, nsub, nstiff, pm.pvec, pm.svec)
        if not sane(xn):
            raise stiffness.diverged(pm, st, t, x, u[0], u[1:4], xn, where, closed_loop)
        return xn

    outputs = kernels()[2]

    def out(t, x, u, params):
        return outputs(x, pm.pvec)

    sys = ct.nlsys(upd, out, name=name, dt=dt, **_signal_docs())
    sys.plant_model = pm
    sys.stiffness = st
    sys.direct_feedthrough = False  # outputs are functions of the state
    return sys


def sensor_block(cfg: Config, sensor: SensorParams, n_steps: int):
    """Static block: plant outputs -> measured y1 [m], y2 [m/s], y3 [N], P1m, P2m [Pa].

    See :mod:`eha_analysis.simulation.sensors`; sample k uses row k of the seeded noise table.
    """
    noise = noise_table(sensor, n_steps + 2)
    dt, pp = cfg.simulation.dt, cfg.plant
    qx, qP, Ps, A1, A2 = sensor.quant_x1, sensor.quant_P, pp.P_s0, pp.A_1, pp.A_2

    def out(t, x, u, params):
        k = min(int(round(t / dt)), n_steps + 1)
        return np.array(measure(u[0], u[1], u[2], u[3], noise[k], qx, qP, Ps, A1, A2))

    return ct.nlsys(None, out, inputs=["x1", "x2", "P1", "P2"], outputs=list(MEASURED),
                    name="sensor", dt=None)


def eso_blocks(cfg: Config, gains):
    """The two LESOs of eqs. (8)-(9) as discrete python-control blocks (outputs = states)."""
    cm = cfg.controller_model
    p = variables.param_vector(cm)
    fn = generated.compiled()
    dt = cfg.simulation.dt
    l1, l2 = gains.l1, gains.l2
    m, Bm, Dp = cm.m_L, cm.B_m, cm.D_p

    def upd_load(t, x, u, params):
        y2, y3 = u
        return np.array(eso_step(x[0], x[1], y2, (y3 - Bm * y2) / m, l1, l2, dt))

    def upd_comp(t, x, u, params):
        y1, y2, y3, w = u
        R2 = -fn.cm_alpha(y1, p)[0] * y2 + fn.cm_beta(y1, p)[0] * Dp * w
        return np.array(eso_step(x[0], x[1], y3, R2, l1, l2, dt))

    load = ct.nlsys(upd_load, None, inputs=["y2", "y3"],
                    states=["x2h", "x4h"], outputs=["x2h", "x4h"], name="eso_load", dt=dt)
    comp = ct.nlsys(upd_comp, None, inputs=["y1", "y2", "y3", "w"],
                    states=["x3h", "x5h"], outputs=["x3h", "x5h"], name="eso_comp", dt=dt)
    load.direct_feedthrough = comp.direct_feedthrough = False
    return load, comp


def controller_block(cfg: Config, gains, w_max=None):
    """The control law as a python-control block with output ``w`` [rad/s].

    Backstepping (C1/C2) is static (it reads the ESO states through the
    interconnection), PID keeps its integrator as a state, ADRC keeps the TD and
    ESO states (v1, v2, z1, z2). ``w_max`` [rad/s] saturates the output.
    """
    cm = cfg.controller_model
    p = variables.param_vector(cm)
    fn = generated.compiled()
    sv = scenario_vector(cfg.scenario)
    dt = cfg.simulation.dt
    wm = math.inf if w_max is None else float(w_max)
    m, Bm, Dp = cm.m_L, cm.B_m, cm.D_p

    uc = user.for_gains(gains)
    if uc is not None:
        return user_controller_block(cfg, uc, gains, wm)

    if isinstance(gains, BacksteppingGains):
        g = gains
        use = g.use_observers

        def out(t, x, u, params):
            y1, y2, y3, x4h, x5h = u
            w = backstepping_law(y1, y2, y3, x4h if use else 0.0, x5h if use else 0.0,
                                 reference(t, sv), g.k1, g.k2, g.k3, g.eps2, g.eps3, g.robust,
                                 m, Bm, fn.cm_alpha(y1, p)[0], fn.cm_beta(y1, p)[0], Dp)[0]
            return np.array([saturate(w, wm)])

        return ct.nlsys(None, out, inputs=["y1", "y2", "y3", "x4h", "x5h"], outputs=["w"],
                        name="ctrl", dt=None)

    if isinstance(gains, PIDGains):
        g = gains

        def upd(t, x, u, params):
            wu, e = pid_law(u[0], u[1], x[0], reference(t, sv), g.kP, g.ki, g.kd)
            return np.array([pid_integrate(x[0], e, wu, wm, dt)])  # anti-windup at w_max

        def out(t, x, u, params):
            w = pid_law(u[0], u[1], x[0], reference(t, sv), g.kP, g.ki, g.kd)[0]
            return np.array([saturate(w, wm)])

        return ct.nlsys(upd, out, inputs=["y1", "y2"], outputs=["w"], states=["ie"],
                        name="ctrl", dt=dt)

    if isinstance(gains, ADRCGains):
        g = gains
        b0 = adrc_b0(cm)

        def upd(t, x, u, params):
            w = saturate(adrc_output(x, b0, g.kp, g.delta), wm)
            return np.array(adrc_update(x, u[0], reference(t, sv)[0], w, b0, g.r, g.h0,
                                        g.delta, g.beta1, g.beta2, dt))

        def out(t, x, u, params):
            return np.array([saturate(adrc_output(x, b0, g.kp, g.delta), wm)])

        sys = ct.nlsys(upd, out, inputs=["y1"], outputs=["w"],
                       states=["v1", "v2", "z1", "z2"], name="ctrl", dt=dt)
        sys.direct_feedthrough = False  # w is a function of the ADRC state
        return sys
    raise ParameterError(f"controller gains of type {type(gains).__name__}: not supported")


def motor_block(cfg: Config, torque_limit, dt=None):
    """The motor's torque limit between the controller and the plant (python-control block).

    Inputs: the commanded speed ``w_cmd`` [rad/s] and the plant's chamber pressures ``P1``,
    ``P2`` [Pa]; state: the speed the pump had, ``w_prev`` (0 at t = 0: the motor at rest);
    output: the speed the pump gets, ``w``
    (:func:`~eha_analysis.simulation.controllers.limit_torque`, as the compiled loop).
    """
    dt = cfg.simulation.dt if dt is None else dt
    tl = torque_limit.vector(cfg.plant.D_p)

    def applied(t, x, u, params):  # the output, and the next state (the speed reached)
        return np.array([limit_torque(u[0], x[0], u[1] - u[2], tl, dt)])

    return ct.nlsys(applied, applied, inputs=["w_cmd", "P1", "P2"], outputs=["w"],
                    states=["w_prev"], name="motor", dt=dt)


def user_controller_block(cfg: Config, uc, gains, wm=math.inf):
    """A user controller (:mod:`eha_analysis.simulation.user`) as a python-control block.

    Inputs: the measurements y1, y2, y3, P1m, P2m and, if it uses them, the ESO
    states x2h, x4h, x3h, x5h; states ``u_<name>``; output ``w`` [rad/s]. The output
    and the update both call the user's compiled ``step`` on the sample's
    signals (the same function and the same doubles as the fast engine's loop),
    the output keeping w (clipped to ``wm``), the update the new state.
    """
    p = uc.parameter_vector(cfg, gains)
    user.check(uc, cfg, gains, p)
    sv = scenario_vector(cfg.scenario)
    dt = cfg.simulation.dt
    eso = uc.uses_observers
    zeros = np.zeros(4)
    # the GIL released (closedloop runs it in a helper thread), compiled now for the
    # block's argument types (the compilation is not part of the run's time limit)
    step = user.nogil_step(uc, (uc.initial(cfg, gains), np.zeros(5), np.zeros(4), zeros, p,
                                float(dt)))

    def call(t, x, u):
        meas = np.array(u[:5], dtype=float)
        est = np.array(u[5:9], dtype=float) if eso else zeros.copy()
        ref = np.array(reference(t, sv), dtype=float)
        return user.call_step(uc, step, np.array(x, dtype=float), meas, ref, est, p, dt, t)

    def upd(t, x, u, params):
        return call(t, x, u)[0]

    def out(t, x, u, params):
        return np.array([saturate(call(t, x, u)[1], wm)])

    inputs = list(user.MEAS_NAMES) + (list(user.EST_NAMES) if eso else [])
    states = [f"u_{n}" for n in uc.state_names]
    return ct.nlsys(upd, out, inputs=inputs, outputs=["w"], states=states, name="ctrl", dt=dt)
