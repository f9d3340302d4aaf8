r"""The true lumped disturbances the two ESOs estimate, computed from the plant.

The observers of eqs. (8)-(9) model the measured states with the controller's
model copy (0.95 beta_e, 0.95 B_m, paper's mismatch):

.. math::

   \dot x_2 = \frac{x_3 - \hat B_m x_2}{m_L} - x_4, \qquad
   \dot x_3 = -\hat\alpha(x_1) x_2 + \hat\beta(x_1) D_p w - x_5

so the quantities they estimate are, exactly,

.. math::

   x_4 = \frac{x_3 - \hat B_m x_2}{m_L} - \dot x_2, \qquad
   x_5 = -\hat\alpha(x_1) x_2 + \hat\beta(x_1) D_p w - \dot x_3

with :math:`\dot x_2` and :math:`\dot x_3 = A_1\dot P_1 - A_2\dot P_2` the
simulation plant's true derivatives at the sample (time t_k, state x_k, the
pump speed w_k held over the sample). x4 thus contains F/m_L, the mismatch
force Delta d~_1/m_L, the B_m mismatch and end-stop forces; x5 contains gamma,
leakage (-phi), the beta_e mismatch and -Delta d~_2. Units: x4 in N/kg
(= m/s^2), x5 in N/s.
"""

from __future__ import annotations

import numpy as np

from eha_analysis.core import generated, variables
from eha_analysis.core.params import Config
from eha_analysis.core.scenario import scenario_vector
from eha_analysis.infra.stops import deferred_signals
from eha_analysis.simulation.plant import PlantModel


def plant_rates(cfg: Config, time, states, w) -> np.ndarray:
    """True state derivatives (5, n) of the plant at each sample (t_k, x_k, w_k)."""
    pm = PlantModel.from_config(cfg)
    return generated.compiled().plant_rates_series(np.ascontiguousarray(time, float), np.ascontiguousarray(states, float),
                       np.ascontiguousarray(w, float), pm.pvec, scenario_vector(cfg.scenario))


def lumped_disturbances(cfg: Config, time, states, w) -> dict:
    """x4 [N/kg] and x5 [N/s] as the observers' models define them (module docstring).

    Parameters
    ----------
    cfg : Config
        Plant, scenario and the controller's model copy.
    time : (n,) array [s]
    states : (5, n) array
        Plant states x1 [m], x2 [m/s], P1, P2 [Pa], xc [m] at the samples.
    w : (n,) array
        Pump speed [rad/s] applied from each sample on.

    Returns
    -------
    dict with ``x4``, ``x5``, ``x2_dot`` [m/s^2] and ``x3_dot`` [N/s], each (n,).
    """
    cm, pp = cfg.controller_model, cfg.plant
    d = plant_rates(cfg, time, states, w)
    x1, x2, P1, P2 = states[0], states[1], states[2], states[3]
    x3 = variables.load_force_x3(P1, P2, pp.P_s0, pp.A_1, pp.A_2)
    x3_dot = pp.A_1 * d[2] - pp.A_2 * d[3]
    with deferred_signals():  # a tuple of arrays: boxed with no handler pending (infra.stops)
        alpha, beta = generated.compiled().controller_model_series(
            np.ascontiguousarray(x1, float), variables.param_vector(cm))
    x4 = (x3 - cm.B_m * x2) / cm.m_L - d[1]
    x5 = -alpha * x2 + beta * cm.D_p * np.asarray(w) - x3_dot
    return {"x4": x4, "x5": x5, "x2_dot": d[1], "x3_dot": x3_dot}
