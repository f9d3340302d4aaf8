"""Sampled-data closed loop through ``control.interconnect`` (paper section 3).

Blocks (all discrete, dt = 1 ms, or static with dt=None):

``plant``      the RK4-integrated plant (:func:`eha_analysis.plant.discrete_block`)
``sensor``     y1, y2, P1, P2 with optional seeded noise and quantization; y3 from P1, P2
``eso_load``   eq. (8): estimates x2 and x4 = F/m_L (C1 only)
``eso_comp``   eq. (9): estimates x3 and x5 = gamma (C1 only)
``ctrl``       the control law; the reference comes from ``t`` with analytic derivatives

The controller reads the measurements at t_k and its output is held over
[t_k, t_k+1) (zero-order hold); observers advance by forward Euler with the
same held input.
"""

from __future__ import annotations

import math
import time as _time
from dataclasses import dataclass, field

import control as ct
import numpy as np

from . import model
from .controllers import (ADRCGains, BacksteppingGains, PIDGains, backstepping_law, fal, fhan,
                          paper_gains)
from .errors import ParameterError, SimulationDiverged
from .observers import eso_step
from .params import Config
from .plant import discrete_block, initial_state
from .scenario import reference, scenario_vector


@dataclass(frozen=True)
class SensorParams:
    """Sensor model: noise standard deviations and quantization steps (0 = off), seed."""

    noise_x1: float = 0.0  # m
    noise_x2: float = 0.0  # m/s
    noise_P: float = 0.0  # Pa
    quant_x1: float = 0.0  # m
    quant_P: float = 0.0  # Pa
    seed: int = 0


def sensor_block(cfg: Config, sensor: SensorParams, n_steps: int):
    """Static block: plant outputs -> measured y1 [m], y2 [m/s], y3 [N], P1m, P2m [Pa]."""
    rng = np.random.default_rng(sensor.seed)
    noise = rng.standard_normal((n_steps + 2, 4)) * np.array(
        [sensor.noise_x1, sensor.noise_x2, sensor.noise_P, sensor.noise_P])
    dt, pp = cfg.simulation.dt, cfg.plant

    def q(v, step):
        return step * round(v / step) if step > 0 else v

    def out(t, x, u, params):
        k = min(int(round(t / dt)), n_steps + 1)
        y1 = q(u[0] + noise[k, 0], sensor.quant_x1)
        y2 = u[1] + noise[k, 1]
        P1 = q(u[2] + noise[k, 2], sensor.quant_P)
        P2 = q(u[3] + noise[k, 3], sensor.quant_P)
        y3 = (P1 - pp.P_s0) * pp.A_1 - (P2 - pp.P_s0) * pp.A_2
        return np.array([y1, y2, y3, P1, P2])

    return ct.nlsys(None, out, inputs=["x1", "x2", "P1", "P2"],
                    outputs=["y1", "y2", "y3", "P1m", "P2m"], name="sensor", dt=None)


def eso_blocks(cfg: Config, gains):
    """The two LESOs of eqs. (8)-(9) as discrete python-control blocks."""
    cm = cfg.controller_model
    p = model.param_vector(cm)
    fn = model.compiled()
    dt = cfg.simulation.dt
    l1, l2 = gains.l1, gains.l2

    def upd_load(t, x, u, params):
        y2, y3 = u
        R1 = (y3 - cm.B_m * y2) / cm.m_L
        return np.array(eso_step(x[0], x[1], y2, R1, l1, l2, dt))

    def upd_comp(t, x, u, params):
        y1, y2, y3, w = u
        R2 = -fn.cm_alpha(y1, p)[0] * y2 + fn.cm_beta(y1, p)[0] * cm.D_p * w
        return np.array(eso_step(x[0], x[1], y3, R2, l1, l2, dt))

    load = ct.nlsys(upd_load, lambda t, x, u, params: x, inputs=["y2", "y3"],
                    states=["x2h", "x4h"], outputs=["x2h", "x4h"], name="eso_load", dt=dt)
    comp = ct.nlsys(upd_comp, lambda t, x, u, params: x, inputs=["y1", "y2", "y3", "w"],
                    states=["x3h", "x5h"], outputs=["x3h", "x5h"], name="eso_comp", dt=dt)
    return load, comp


def controller_block(cfg: Config, gains, w_max=None):
    """The control law as a python-control block with output ``w`` [rad/s]."""
    cm = cfg.controller_model
    p = model.param_vector(cm)
    fn = model.compiled()
    sv = scenario_vector(cfg.scenario)
    dt = cfg.simulation.dt

    def sat(w):
        return w if w_max is None else min(max(w, -w_max), w_max)

    if isinstance(gains, BacksteppingGains):
        g = gains
        use = g.use_observers

        def out(t, x, u, params):
            y1, y2, y3, x4h, x5h = u
            ref = reference(t, sv)
            w = backstepping_law(y1, y2, y3, x4h if use else 0.0, x5h if use else 0.0, ref,
                                 g.k1, g.k2, g.k3, g.eps2, g.eps3, g.robust, cm.m_L, cm.B_m,
                                 fn.cm_alpha(y1, p)[0], fn.cm_beta(y1, p)[0], cm.D_p)[0]
            return np.array([sat(w)])

        return ct.nlsys(None, out, inputs=["y1", "y2", "y3", "x4h", "x5h"], outputs=["w"],
                        name="ctrl", dt=None)

    if isinstance(gains, PIDGains):
        g = gains

        def upd(t, x, u, params):
            e = reference(t, sv)[0] - u[0]
            return np.array([x[0] + dt * e, e])

        def out(t, x, u, params):
            x1d, v1d = reference(t, sv)[:2]
            e = x1d - u[0]
            de = v1d - u[1]  # derivative on the measured velocity (no filter needed)
            return np.array([sat(g.kP * e + g.ki * x[0] + g.kd * de)])

        return ct.nlsys(upd, out, inputs=["y1", "y2"], outputs=["w"], states=["ie", "e"],
                        name="ctrl", dt=dt)

    if isinstance(gains, ADRCGains):
        g = gains
        b0 = cm.D_p / cm.A_1

        def law(t, x, u):
            v1, v2, z1, z2 = x
            u0 = g.kp * fal(v1 - z1, 0.5, g.delta) + v2
            return sat((u0 - z2) / b0)

        def upd(t, x, u, params):
            v1, v2, z1, z2 = x
            w = law(t, x, u)
            r = reference(t, sv)[0]
            fh = fhan(v1 - r, v2, g.r, g.h0)
            e = z1 - u[0]
            return np.array([v1 + dt * v2, v2 + dt * fh,
                             z1 + dt * (z2 - g.beta1 * e + b0 * w),
                             z2 - dt * g.beta2 * fal(e, 0.25, g.delta)])

        def out(t, x, u, params):
            return np.array([law(t, x, u)])

        return ct.nlsys(upd, out, inputs=["y1"], outputs=["w"],
                        states=["v1", "v2", "z1", "z2"], name="ctrl", dt=dt)
    raise ParameterError(f"controller gains of type {type(gains).__name__}: not supported")


@dataclass
class RunResult:
    """One closed-loop run. Arrays are indexed by sample; units in ``units``."""

    controller: str
    time: np.ndarray
    states: np.ndarray  # plant states (x1, x2, P1, P2, xc)
    outputs: dict
    reference: np.ndarray  # (4, n): x1d and derivatives
    config: Config
    gains: object
    seed: int
    wall_time_s: float
    units: dict = field(default_factory=dict)

    @property
    def z1(self):
        """Tracking error x1 - x1d [m]."""
        return self.states[0] - self.reference[0]

    def metrics(self) -> dict:
        """Section 3.2 metrics of z1 (see :func:`tracking_metrics`)."""
        return tracking_metrics(self.time, self.z1)


def tracking_metrics(time, z1) -> dict:
    """||e||_max [m], ||e||_1 = int |z1| dt [m s] (and [mm s]), ||e||_s = |z1(t_f)| [m].

    The paper's ||e||_1 column (0.538 ... 125) is too large to be m*s for
    errors of 1e-5 to 1e-2 m over 30 s; it is most likely mm*s, so both are given.
    """
    a = np.abs(z1)
    e1 = float(np.sum(0.5 * (a[1:] + a[:-1]) * np.diff(time)))
    return {"e_max_m": float(a.max()), "e_1_m_s": e1, "e_1_mm_s": 1e3 * e1,
            "e_s_m": float(a[-1])}


def build_loop(cfg: Config, gains, sensor: SensorParams = SensorParams(), w_max=None,
               name="C"):
    """Interconnect plant, sensor, observers (C1/C2 only) and controller."""
    n_steps = int(round(cfg.simulation.duration / cfg.simulation.dt))
    plant = discrete_block(cfg, where=f"controller {name}")
    blocks = [plant, sensor_block(cfg, sensor, n_steps), controller_block(cfg, gains, w_max)]
    conns = [["sensor.x1", "plant.x1"], ["sensor.x2", "plant.x2"], ["sensor.P1", "plant.P1"],
             ["sensor.P2", "plant.P2"], ["plant.w", "ctrl.w"]]
    outputs = ["plant.x1", "plant.x2", "plant.x3", "plant.P1", "plant.P2", "plant.xc",
               "plant.xc_dot", "ctrl.w", "sensor.y1", "sensor.y2", "sensor.y3", "sensor.P1m",
               "sensor.P2m"]
    if isinstance(gains, BacksteppingGains):
        load, comp = eso_blocks(cfg, gains.observer)
        blocks += [load, comp]
        conns += [["ctrl.y1", "sensor.y1"], ["ctrl.y2", "sensor.y2"], ["ctrl.y3", "sensor.y3"],
                  ["ctrl.x4h", "eso_load.x4h"], ["ctrl.x5h", "eso_comp.x5h"],
                  ["eso_load.y2", "sensor.y2"], ["eso_load.y3", "sensor.y3"],
                  ["eso_comp.y1", "sensor.y1"], ["eso_comp.y2", "sensor.y2"],
                  ["eso_comp.y3", "sensor.y3"], ["eso_comp.w", "ctrl.w"]]
        outputs += ["eso_load.x2h", "eso_load.x4h", "eso_comp.x3h", "eso_comp.x5h"]
    elif isinstance(gains, PIDGains):
        conns += [["ctrl.y1", "sensor.y1"], ["ctrl.y2", "sensor.y2"]]
    else:
        conns += [["ctrl.y1", "sensor.y1"]]
    loop = ct.interconnect(blocks, connections=conns,
                           inplist=["plant.F", "plant.d1", "plant.d2"], inputs=["F", "d1", "d2"],
                           outlist=outputs, outputs=[o.split(".")[1] for o in outputs],
                           name=f"loop_{name.replace('-', '_')}", dt=cfg.simulation.dt)
    return loop


def initial_loop_state(cfg: Config, loop, gains):
    """Plant at rest at x_1d(0) balancing the load; observers start from the measurements."""
    x0 = initial_state(cfg)
    X = np.zeros(loop.nstates)
    labels = loop.state_labels
    for k, nm in enumerate(model.STATE_NAMES):
        X[labels.index(f"plant_{nm}")] = x0[k]
    pp = cfg.plant
    y3 = (x0[2] - pp.P_s0) * pp.A_1 - (x0[3] - pp.P_s0) * pp.A_2
    for nm, v in (("eso_load_x4h", y3 / cfg.controller_model.m_L), ("eso_comp_x3h", y3)):
        if nm in labels:
            X[labels.index(nm)] = v
    if "ctrl_v1" in labels:
        X[labels.index("ctrl_v1")] = x0[0]
        X[labels.index("ctrl_z1")] = x0[0]
    return X


def simulate(cfg: Config, controller="C1-high", gains=None, sensor=SensorParams(), w_max=None,
             duration=None) -> RunResult:
    """Run one closed-loop simulation through python-control.

    Raises
    ------
    SimulationDiverged
        Naming the controller, the time and the plant state where it happened.
    """
    if gains is None:
        gains = paper_gains(controller)
    if duration is not None and not (0 < duration <= cfg.simulation.duration):
        raise ParameterError(f"duration = {duration!r}: must be in (0, "
                             f"{cfg.simulation.duration:g}] s (simulation.duration)")
    dur = cfg.simulation.duration if duration is None else duration
    dt = cfg.simulation.dt
    n = int(round(dur / dt))
    T = np.arange(n + 1) * dt
    loop = build_loop(cfg, gains, sensor, w_max, controller)
    X0 = initial_loop_state(cfg, loop, gains)
    t0 = _time.perf_counter()
    resp = ct.input_output_response(loop, T, np.zeros((3, n + 1)), X0, t_eval=T)
    wall = _time.perf_counter() - t0
    states = np.asarray(resp.states)
    labels = loop.state_labels
    plant_states = np.array([states[labels.index(f"plant_{nm}")] for nm in model.STATE_NAMES])
    outs = {lab: np.asarray(resp.outputs[k]) for k, lab in enumerate(loop.output_labels)}
    sv = scenario_vector(cfg.scenario)
    ref = np.array([reference(float(t), sv) for t in T]).T
    return RunResult(controller, T, plant_states, outs, ref, cfg, gains, sensor.seed, wall)
