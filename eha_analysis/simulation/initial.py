"""The closed loop's initial state: the plant at rest at x_1d(0), the controller's states consistent.

Both engines start from :func:`initial_states` (the python-control loop by its
blocks' state labels, the compiled loop by the same labels in its layout):

* the plant at rest at the reference's start, holding F(0) + Delta d~_1(0)
  (:func:`eha_analysis.simulation.plant.initial_state`; with the disturbances
  beginning at the move, P_1 = P_2 = P_s0);
* C1/C2's observers from the measurements: x2-hat = 0, x4-hat = x3/m_L,
  x3-hat = x3, x5-hat = 0;
* C4's integrator at 0; C5's tracking differentiator and ESO at the position
  (v1 = z1 = x1, v2 = z2 = 0).
"""

from __future__ import annotations

import numpy as np

from eha_analysis.core.params import Config
from eha_analysis.core.validate import check_config, check_w_max, rebuilt
from eha_analysis.core.variables import STATE_NAMES, load_force_x3
from eha_analysis.infra.errors import ParameterError
from eha_analysis.simulation import user
from eha_analysis.simulation.controllers import ADRCGains, BacksteppingGains, PIDGains
from eha_analysis.simulation.plant import initial_state

#: State labels of the observer/controller blocks of each controller family, in the order
#: of the compiled loop's controller state.
CONTROLLER_STATES = {
    BacksteppingGains: ("eso_load_x2h", "eso_load_x4h", "eso_comp_x3h", "eso_comp_x5h"),
    PIDGains: ("ctrl_ie",),
    ADRCGains: ("ctrl_v1", "ctrl_v2", "ctrl_z1", "ctrl_z2"),
}
#: State labels of the plant block.
PLANT_STATES = tuple(f"plant_{nm}" for nm in STATE_NAMES)


def check_run(cfg, controller, gains, sensor, w_max, torque_limit=None):
    """The arguments of a run (both engines' ``simulate``), checked by the command line's
    rules: the parameter set's every value (:func:`eha_analysis.core.validate.check_config`),
    gains of ``controller``'s own type, sensor settings and limits of their types and
    ``w_max`` a finite number > 0 or None; a one-line ParameterError naming the argument."""
    from eha_analysis.simulation.controllers import TorqueLimit, check_gains
    from eha_analysis.simulation.sensors import SensorParams

    check_config(cfg)
    check_gains(controller, gains)
    for name, value, cls in (("sensor", sensor, SensorParams),
                             ("torque_limit", torque_limit, TorqueLimit)):
        if value is not None:
            if not isinstance(value, cls):
                raise ParameterError(f"{name} = {type(value).__name__}: expected "
                                     f"{cls.__name__} (or None)")
            rebuilt(value)
    check_w_max(w_max)


def controller_states(gains) -> tuple:
    """The observer/controller state labels of a gains object's controller family.

    A user controller (:mod:`eha_analysis.simulation.user`): the ESOs' labels if it
    uses them, then its own (``ctrl_u_<name>``).
    """
    uc = user.for_gains(gains)
    if uc is not None:
        eso = CONTROLLER_STATES[BacksteppingGains] if uc.uses_observers else ()
        return eso + uc.state_labels()
    for cls, labels in CONTROLLER_STATES.items():
        if isinstance(gains, cls):
            return labels
    raise ParameterError(f"controller gains of type {type(gains).__name__}: not supported")


def initial_states(cfg: Config, gains) -> dict:
    """``{state label: value}`` of the loop at t = 0 (module docstring); SI units."""
    x0 = initial_state(cfg)
    out = dict(zip(PLANT_STATES, map(float, x0)))
    pp = cfg.plant
    y3 = float(load_force_x3(x0[2], x0[3], pp.P_s0, pp.A_1, pp.A_2))
    values = {"eso_load_x2h": 0.0, "eso_load_x4h": y3 / cfg.controller_model.m_L,
              "eso_comp_x3h": y3, "eso_comp_x5h": 0.0, "ctrl_ie": 0.0,
              "ctrl_v1": float(x0[0]), "ctrl_v2": 0.0, "ctrl_z1": float(x0[0]), "ctrl_z2": 0.0}
    uc = user.for_gains(gains)
    if uc is not None:  # its own initial state (user.UserController.initial)
        values.update(zip(uc.state_labels(), map(float, uc.initial(cfg, gains))))
    for label in controller_states(gains):
        out[label] = values[label]
    return out


def state_vector(states: dict, labels) -> np.ndarray:
    """The values of ``states`` in the order of ``labels`` (a loop's state labels)."""
    return np.array([states[lab] for lab in labels], dtype=float)
