"""Sampled-data closed loop through ``control.interconnect`` (paper section 3).

Blocks (all discrete, dt = 1 ms, or static with dt=None):

``plant``      the RK4-integrated plant (:func:`eha_analysis.simulation.blocks.discrete_block`;
               sub-steps per sample from the plant's stiffness,
               :mod:`eha_analysis.simulation.stiffness`, the same as the fast engine's)
``sensor``     y1, y2, P1, P2 with optional seeded noise and quantization; y3 from P1, P2
``eso_load``   eq. (8): estimates x2 and x4 = F/m_L (C1 only)
``eso_comp``   eq. (9): estimates x3 and x5 = gamma (C1 only)
``ctrl``       the control law; the reference comes from ``t`` with analytic derivatives

The controller reads the measurements at the start of each sample and its output is
held until the next (zero-order hold); the observers advance by forward Euler with the
same held input.
"""

from __future__ import annotations

import dataclasses
import time as _time

import control as ct
import numpy as np

from eha_analysis.core.params import Config
from eha_analysis.core.scenario import reference_array, scenario_vector
from eha_analysis.infra import stops
from eha_analysis.infra.errors import ParameterError
from eha_analysis.simulation import stiffness, user
from eha_analysis.simulation.blocks import (
    controller_block,
    discrete_block,
    eso_blocks,
    motor_block,
    sensor_block,
)
from eha_analysis.simulation.controllers import (
    BacksteppingGains,
    PIDGains,
    paper_gains,
)
from eha_analysis.simulation.initial import check_run, initial_states, state_vector
from eha_analysis.simulation.interconnect import ordered
from eha_analysis.simulation.results import REFERENCE_NAMES, RunResult, assemble
from eha_analysis.simulation.sensors import SensorParams


def build_loop(cfg: Config, gains, sensor: SensorParams = SensorParams(), w_max=None,
               name="C", one_pass=True, torque_limit=None):
    """Interconnect plant, sensor, observers (C1/C2 only) and controller.

    With ``one_pass`` (default) the interconnection resolves its static signals
    in one ordered pass (:mod:`eha_analysis.simulation.interconnect`); the signals are the
    same as with python-control's stock iteration, about 8x faster.
    """
    n_steps = int(round(cfg.simulation.duration / cfg.simulation.dt))
    plant = discrete_block(cfg, where=f"controller {name}", closed_loop=True)
    blocks = [plant, sensor_block(cfg, sensor, n_steps), controller_block(cfg, gains, w_max)]
    conns = [["sensor.x1", "plant.x1"], ["sensor.x2", "plant.x2"], ["sensor.P1", "plant.P1"],
             ["sensor.P2", "plant.P2"], ["plant.w", "ctrl.w"]]
    outputs = ["plant.x1", "plant.x2", "plant.x3", "plant.P1", "plant.P2", "plant.xc",
               "plant.xc_dot", "ctrl.w", "sensor.y1", "sensor.y2", "sensor.y3", "sensor.P1m",
               "sensor.P2m"]
    uc = user.for_gains(gains)
    if uc is not None:  # a user controller: every measurement, the ESOs if it uses them
        conns += [[f"ctrl.{s}", f"sensor.{s}"] for s in user.MEAS_NAMES]
        if uc.uses_observers:
            load, comp = eso_blocks(cfg, uc.observer_gains(gains))
            blocks += [load, comp]
            conns += [["ctrl.x2h", "eso_load.x2h"], ["ctrl.x4h", "eso_load.x4h"],
                      ["ctrl.x3h", "eso_comp.x3h"], ["ctrl.x5h", "eso_comp.x5h"],
                      ["eso_load.y2", "sensor.y2"], ["eso_load.y3", "sensor.y3"],
                      ["eso_comp.y1", "sensor.y1"], ["eso_comp.y2", "sensor.y2"],
                      ["eso_comp.y3", "sensor.y3"], ["eso_comp.w", "ctrl.w"]]
            outputs += ["eso_load.x2h", "eso_load.x4h", "eso_comp.x3h", "eso_comp.x5h"]
    elif isinstance(gains, BacksteppingGains):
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
    if torque_limit is not None:  # the motor between the controller and the plant
        if uc is not None:
            raise ParameterError(f"{name}: a torque limit is available for the paper's "
                                 "controllers only (not for user controllers)")
        blocks.append(motor_block(cfg, torque_limit))
        conns = [c for c in conns if c != ["plant.w", "ctrl.w"]]
        conns += [["plant.w", "motor.w"], ["motor.w_cmd", "ctrl.w"], ["motor.P1", "plant.P1"],
                  ["motor.P2", "plant.P2"]]
        outputs = ["motor.w" if o == "ctrl.w" else o for o in outputs]
    loop = ct.interconnect(blocks, connections=conns,
                           inplist=["plant.F", "plant.d1", "plant.d2"], inputs=["F", "d1", "d2"],
                           outlist=outputs, outputs=[o.split(".")[1] for o in outputs],
                           name=f"loop_{name.replace('-', '_')}", dt=cfg.simulation.dt)
    return ordered(loop) if one_pass else loop


def initial_loop_state(cfg: Config, loop, gains):
    """The loop's state vector at t = 0 (:func:`eha_analysis.simulation.initial.initial_states`;
    the motor block's ``w_prev``, if there is one, 0: the motor at rest)."""
    return state_vector({**initial_states(cfg, gains), "motor_w_prev": 0.0}, loop.state_labels)


def simulate(cfg: Config, controller="C1-high", gains=None, sensor=SensorParams(), w_max=None,
             duration=None, one_pass=True, torque_limit=None, step_timeout=None) -> RunResult:
    """Run one closed-loop simulation of the paper scenario through python-control.

    Parameters
    ----------
    cfg : Config
        Plant, controller model copy, scenario and sample time / sub-steps.
    controller : str
        Name in :data:`~eha_analysis.simulation.controllers.CONTROLLERS`; also labels errors.
    gains : BacksteppingGains | PIDGains | ADRCGains, optional
        Default: the paper's gains for ``controller``.
    sensor : SensorParams
        Noise, quantization and seed (default: ideal sensors).
    w_max : float, optional
        Motor speed limit [rad/s] (default: none, as in the paper).
    torque_limit : TorqueLimit, optional
        The motor's peak torque and inertia
        (:class:`~eha_analysis.simulation.controllers.TorqueLimit`; default: none).
    duration : float, optional
        Simulate only the first ``duration`` seconds (default: ``cfg.simulation.duration``).
    step_timeout : float, optional
        A user controller's run is abandoned after this many seconds
        (:func:`eha_analysis.simulation.user.time_limit`; default: 60 s plus 20 times the
        run's estimated time); not used for the paper's controllers.

    Returns
    -------
    RunResult
        Every loop signal, the reference, the true x4/x5 (:mod:`eha_analysis.simulation.truth`)
        and the metadata.

    Raises
    ------
    SimulationDiverged
        Naming the controller, the time and the plant state where it happened, and
        whether the closed loop or the plant's integrator failed
        (:func:`eha_analysis.simulation.stiffness.diverged`).
    """
    check_run(cfg, controller, gains, sensor, w_max, torque_limit)
    if gains is None:
        gains = paper_gains(controller)
    dur = cfg.run_duration(duration)
    dt = cfg.simulation.dt
    n = int(round(dur / dt))
    T = np.arange(n + 1) * dt
    loop = build_loop(cfg, gains, sensor, w_max, controller, one_pass=one_pass,
                      torque_limit=torque_limit)
    X0 = initial_loop_state(cfg, loop, gains)
    t0 = _time.perf_counter()
    uc = user.for_gains(gains)
    if uc is None:
        resp = ct.input_output_response(loop, T, np.zeros((3, n + 1)), X0, t_eval=T)
    else:  # the user's step under its time limit, in a helper thread (infra.stops)
        limit = user.time_limit(n, stiffness.for_config(cfg).substeps, "python-control",
                                step_timeout)
        try:
            resp = stops.run_stoppable(lambda stop: ct.input_output_response(
                loop, T, np.zeros((3, n + 1)), X0, t_eval=T), (), timeout=limit,
                what=f"controller {uc.label}: the run of {n * dt:g} s", python=True)
        except stops.TimeLimitExceeded as exc:
            raise user.ControllerError(user.time_limit_message(exc)) from None
    wall = _time.perf_counter() - t0
    run = _result(cfg, controller, gains, sensor, w_max, T, loop, resp, wall)
    if torque_limit is not None:
        run.meta["torque_limit"] = dataclasses.asdict(torque_limit)
    return run


def _result(cfg, controller, gains, sensor, w_max, T, loop, resp, wall):
    states = np.asarray(resp.states)
    signals = {lab: np.asarray(resp.outputs[k]) for k, lab in enumerate(loop.output_labels)}
    for k, lab in enumerate(loop.state_labels):
        if lab.startswith("ctrl_"):
            nm = lab[len("ctrl_"):]
            signals[nm if nm == "ie" or nm.startswith("u_") else f"adrc_{nm}"] = states[k]
    sv = scenario_vector(cfg.scenario)
    ref = reference_array(T, sv)
    signals.update(zip(REFERENCE_NAMES, ref))
    run = assemble(cfg, controller, gains, sensor, w_max, T, signals, wall, "python-control")
    run.meta["plant_substeps"] = stiffness.for_config(cfg).as_dict()
    return run
