"""A controller that is any python-control system (``control.NonlinearIOSystem``) with the
documented signal names, run on the python-control path: its loop (:func:`nonlinear_loop`)
and its run (:func:`simulate_nonlinear`, which :func:`eha_analysis.simulation.run.simulate`
calls for such a controller). The blocks it is wired with are those of
:mod:`eha_analysis.simulation.pcontrol`.
"""

from __future__ import annotations

import dataclasses
import math

import control as ct
import numpy as np

from eha_analysis.core.params import Config
from eha_analysis.core.scenario import scenario_vector
from eha_analysis.infra.errors import ParameterError
from eha_analysis.simulation import stiffness
from eha_analysis.simulation.pcontrol import scenario_system

@dataclasses.dataclass(frozen=True)
class SystemGains:
    """The "gains" of a run whose controller is a python-control system: its name (the
    system holds its own numbers)."""

    system: str = ""


def is_nonlinear_controller(obj) -> bool:
    """Whether ``obj`` is a python-control system other than an LTI one."""
    from eha_analysis.simulation import lti

    return isinstance(obj, ct.InputOutputSystem) and not lti.is_lti(obj)


def nonlinear_loop(cfg: Config, controller, sensor=None, w_max=None, n_steps=None):
    """The python-control path's loop around a ``control.NonlinearIOSystem`` controller.

    The controller's inputs are read by label, as an LTI controller's
    (:data:`eha_analysis.simulation.lti.INPUT_SIGNALS`: ``e`` = x1d - y1, the
    measurements, the reference, the ESO estimates, which then run), and its output
    ``w`` [rad/s] drives the plant (clipped to ``w_max`` if given). It must be discrete
    with the loop's sample time or static (``dt=None``); its state starts at zero. The
    other blocks are those of :func:`closed_loop` (the plant with the scenario inside,
    the sensor, the ESOs); the reference comes from :func:`scenario_system`.

    Returns
    -------
    control.InterconnectedSystem
        No inputs; outputs as a run's signals; attribute ``x0``.
    """
    from eha_analysis.simulation import lti, user
    from eha_analysis.simulation.blocks import discrete_block, eso_blocks, sensor_block
    from eha_analysis.simulation.controllers import saturate
    from eha_analysis.simulation.interconnect import ordered
    from eha_analysis.simulation.observers import ESOGains
    from eha_analysis.simulation.sensors import SensorParams

    label = str(controller.name)
    if not is_nonlinear_controller(controller):
        raise ParameterError(f"controller = {type(controller).__name__}: expected a "
                             "control.NonlinearIOSystem")
    if "w" not in controller.output_labels:
        raise ParameterError(f"controller {label!r}: outputs {list(controller.output_labels)}: "
                             "it needs an output named 'w' (the pump speed [rad/s])")
    bad = [s for s in controller.input_labels if s not in lti.INPUT_SIGNALS]
    if bad:
        raise ParameterError(f"controller {label!r}: input {bad[0]!r}: unknown signal (allowed: "
                             f"{', '.join(lti.INPUT_SIGNALS)})")
    dt = cfg.simulation.dt
    cdt = controller.dt
    if cdt is not None and cdt is not True and (cdt == 0 or not math.isclose(cdt, dt,
                                                                              rel_tol=1e-12)):
        raise ParameterError(f"controller {label!r}: dt = {cdt!r}: must be the loop's sample "
                             f"time {dt:g} s (True, or None for a static block)")
    sensor = SensorParams() if sensor is None else sensor
    if n_steps is None:
        n_steps = int(round(cfg.simulation.duration / dt))
    ctrl = controller.copy(name="ctrl")
    plant = discrete_block(cfg, where=f"controller {label}", closed_loop=True)
    blocks = [plant, sensor_block(cfg, sensor, n_steps), scenario_system(cfg, name="reference"),
              ctrl]
    conns = [["sensor.x1", "plant.x1"], ["sensor.x2", "plant.x2"], ["sensor.P1", "plant.P1"],
             ["sensor.P2", "plant.P2"]]
    w_src = "ctrl.w"
    if w_max is not None:
        wm = float(w_max)
        blocks.append(ct.nlsys(None, lambda t, x, u, p: np.array([saturate(u[0], wm)]),
                               inputs=["w_cmd"], outputs=["w"], name="limit", dt=None))
        conns.append(["limit.w_cmd", "ctrl.w"])
        w_src = "limit.w"
    conns.append(["plant.w", w_src])
    outputs = ["plant.x1", "plant.x2", "plant.x3", "plant.P1", "plant.P2", "plant.xc",
               "plant.xc_dot", w_src] + [f"sensor.{s}" for s in user.MEAS_NAMES]
    ins = list(controller.input_labels)
    if "e" in ins:
        blocks.append(ct.summing_junction(inputs=["x1d", "-y1"], output="e", name="error"))
        conns += [["error.x1d", "reference.x1d"], ["error.y1", "sensor.y1"]]
    est = {"x2h": "eso_load", "x4h": "eso_load", "x3h": "eso_comp", "x5h": "eso_comp"}
    if any(s in est for s in ins):
        blocks += list(eso_blocks(cfg, ESOGains()))
        conns += [["eso_load.y2", "sensor.y2"], ["eso_load.y3", "sensor.y3"],
                  ["eso_comp.y1", "sensor.y1"], ["eso_comp.y2", "sensor.y2"],
                  ["eso_comp.y3", "sensor.y3"], ["eso_comp.w", w_src]]
        outputs += [f"{est[s]}.{s}" for s in ("x2h", "x4h", "x3h", "x5h")]
    for s in ins:
        src = ("error" if s == "e" else "sensor" if s in user.MEAS_NAMES
               else est[s] if s in est else "reference")
        conns.append([f"ctrl.{s}", f"{src}.{s}"])
    loop = ct.interconnect(blocks, connections=conns, inplist=[], inputs=[], outlist=outputs,
                           outputs=[o.split(".")[1] for o in outputs], name="loop_system",
                           dt=dt, check_unused=False)
    try:
        loop = ordered(loop)
    except ValueError as exc:
        raise ParameterError(f"controller {label!r}: {exc}") from None
    start = {lab: 0.0 for lab in loop.state_labels}
    start.update(_known_initial(cfg, loop))
    loop.x0 = np.array([start[lab] for lab in loop.state_labels])
    return loop


def _known_initial(cfg, loop):
    """The plant's and the ESOs' states at t = 0 (:func:`eha_analysis.simulation.initial.initial_states`)."""
    from eha_analysis.simulation.controllers import BacksteppingGains
    from eha_analysis.simulation.initial import initial_states

    return {k: v for k, v in initial_states(cfg, BacksteppingGains()).items()
            if k in loop.state_labels}


def simulate_nonlinear(cfg: Config, controller, engine="python-control", sensor=None,
                       w_max=None, duration=None):
    """One run of the paper scenario with a ``control.NonlinearIOSystem`` controller on the
    python-control path (:func:`nonlinear_loop`); a RunResult as ``simulate``'s, the
    controller's states recorded as ``u_<label>``."""
    import re
    import time as _time

    from eha_analysis.core.scenario import reference_array
    from eha_analysis.core.validate import check_config, check_w_max
    from eha_analysis.simulation.results import REFERENCE_NAMES, assemble
    from eha_analysis.simulation.sensors import SensorParams

    if engine != "python-control":
        raise ParameterError(f"engine = {engine!r}: a control.NonlinearIOSystem controller runs "
                             "on engine='python-control' only (the fast engine compiles LTI "
                             "systems and user controllers, eha_analysis.simulation.user)")
    check_config(cfg)
    check_w_max(w_max)
    sensor = SensorParams() if sensor is None else sensor
    if not isinstance(sensor, SensorParams):
        raise ParameterError(f"sensor = {type(sensor).__name__}: expected SensorParams (or None)")
    dur = cfg.run_duration(duration)
    dt = cfg.simulation.dt
    n = int(round(dur / dt))
    T = np.arange(n + 1) * dt
    loop = nonlinear_loop(cfg, controller, sensor, w_max, n)
    t0 = _time.perf_counter()
    resp = ct.input_output_response(loop, T, np.zeros((0, n + 1)), loop.x0, t_eval=T)
    wall = _time.perf_counter() - t0
    signals = {lab: np.asarray(resp.outputs[k]) for k, lab in enumerate(loop.output_labels)}
    states = np.asarray(resp.states)
    for k, lab in enumerate(loop.state_labels):
        if lab.startswith("ctrl_"):
            signals["u_" + re.sub(r"\W+", "_", lab[len("ctrl_"):]).strip("_")] = states[k]
    signals.update(zip(REFERENCE_NAMES, reference_array(T, scenario_vector(cfg.scenario))))
    label = str(controller.name)
    run = assemble(cfg, label, SystemGains(label), sensor, w_max, T, signals, wall,
                   "python-control")
    run.meta["plant_substeps"] = stiffness.for_config(cfg).as_dict()
    return run
