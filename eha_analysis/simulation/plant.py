"""The simulation plant as python-control blocks (continuous and sampled-data).

Both blocks evaluate the one right-hand side generated from
:func:`eha_analysis.core.model.plant_equations`. The discrete block advances the
plant over one sample ``dt`` with RK4 sub-steps while the pump speed is held
(zero-order hold; at least ``[simulation] substeps``, more where the plant's
stiffness asks for them: :mod:`eha_analysis.simulation.stiffness`); the
scenario's load and mismatch terms are evaluated at the sub-step times, not held. Valve switches (with sliding on
P1 = P2) and the load jump are located inside the sub-steps
(:mod:`eha_analysis.core.kernels`).

Signals (``ct.nlsys`` names)
----------------------------
========  ==========  ====================================================
name      unit        meaning
========  ==========  ====================================================
inputs
w         rad/s       pump (motor) speed
F         N           external load added to the scenario's F(t)
d1        N           force disturbance added to the scenario's Delta d~_1
d2        N/s         load-force-rate disturbance added to Delta d~_2
states
x1        m           piston position x_L (0 = fully retracted)
x2        m/s         piston velocity
P1, P2    Pa          chamber pressures (absolute)
xc        m           diaphragm displacement (positive expels oil)
outputs
x1, x2    m, m/s      as the states
x3        N           load force (P1-Ps)A1 - (P2-Ps)A2
P1, P2    Pa          chamber pressures
xc        m           diaphragm displacement
xc_dot    m/s         diaphragm velocity
========  ==========  ====================================================
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from eha_analysis.core import generated, variables
from eha_analysis.core.params import Config, PlantParams
from eha_analysis.core.scenario import d1 as d1_fn
from eha_analysis.core.scenario import load_force, reference, scenario_vector
from eha_analysis.infra.errors import SimulationDiverged
from eha_analysis.infra.jit import njit

OUTPUT_NAMES = ("x1", "x2", "x3", "P1", "P2", "xc", "xc_dot")

#: Limits beyond which a state is called diverged (not physics, just sanity).
MAX_PRESSURE = 1.0e9  # Pa
MAX_SPEED = 100.0  # m/s


@njit
def sane(x):
    """True if the plant state is finite and within :data:`MAX_PRESSURE`, :data:`MAX_SPEED`."""
    for v in x:
        if not math.isfinite(v):
            return False
    return abs(x[2]) < MAX_PRESSURE and abs(x[3]) < MAX_PRESSURE and abs(x[1]) < MAX_SPEED


def kernels():
    """(step, rate, outputs): the compiled plant kernels of the generated model module.

    ``step(x, w, extra, t, dt, nsub, nstiff, p, sv)`` advances one sample with
    ``nsub`` RK4 sub-steps (``nstiff`` where an end stop or a relief valve acts;
    :mod:`eha_analysis.simulation.stiffness` chooses both) and the pump speed held;
    ``rate(t, x, w, extra, p, sv)`` is dx/dt; ``outputs(x, p)`` the block outputs
    (functions of the state only). See :mod:`eha_analysis.core.kernels`.
    """
    fn = generated.compiled()
    return fn.plant_sample, fn.plant_rate, fn.plant_outputs


@dataclass(frozen=True)
class PlantModel:
    """Numeric view of one plant parameter set and scenario (compiled vectors + helpers)."""

    plant: PlantParams
    pvec: np.ndarray
    svec: np.ndarray

    @classmethod
    def from_config(cls, cfg: Config, plant: PlantParams | None = None):
        """Plant of ``cfg`` (or the given ``plant`` parameters) with the scenario of ``cfg``."""
        pp = cfg.plant if plant is None else plant
        return cls(pp, variables.param_vector(pp), scenario_vector(cfg.scenario))

    def rate(self, t, x, w, extra=(0.0, 0.0, 0.0)):
        """dx/dt of the plant at time t [s], state x, pump speed w [rad/s]."""
        return kernels()[1](float(t), np.asarray(x, float), float(w),
                            np.asarray(extra, float), self.pvec, self.svec)

    def step(self, t, x, w, dt, substeps, extra=(0.0, 0.0, 0.0), substeps_stiff=None):
        """State after one sample of length dt with the pump speed held.

        ``substeps`` RK4 sub-steps; ``substeps_stiff`` (default: the same) where an
        end stop is in contact or a relief valve is open (:mod:`eha_analysis.core.kernels`).
        """
        nstiff = substeps if substeps_stiff is None else substeps_stiff
        return kernels()[0](np.asarray(x, float), float(w), np.asarray(extra, float), float(t),
                            float(dt), int(substeps), int(nstiff), self.pvec, self.svec)

    def aux(self, t, x, w, extra=(0.0, 0.0, 0.0)):
        """Auxiliary outputs (:data:`eha_analysis.core.variables.AUX_NAMES`) at one instant."""
        fn = generated.compiled()
        u = np.array(fn.plant_inputs(float(t), float(w), np.asarray(extra, float), self.svec))
        return np.array(fn.plant_aux(np.asarray(x, float), u, self.pvec))

    def outputs(self, x):
        """Block outputs :data:`OUTPUT_NAMES` of state ``x`` (they depend on the state only)."""
        return kernels()[2](np.asarray(x, float), self.pvec)

    def check(self, t, x, where="plant"):
        """Raise :class:`SimulationDiverged` if the state is non-finite or absurd."""
        x = np.asarray(x)
        reason = None
        if not np.all(np.isfinite(x)):
            reason = "non-finite state"
        elif abs(x[2]) > MAX_PRESSURE or abs(x[3]) > MAX_PRESSURE:
            reason = f"pressure beyond {MAX_PRESSURE:.0e} Pa"
        elif abs(x[1]) > MAX_SPEED:
            reason = f"piston speed beyond {MAX_SPEED:g} m/s"
        if reason:
            raise SimulationDiverged(t, x, variables.STATE_NAMES, reason, where)


def equilibrium_state(plant: PlantParams, x1: float, force: float) -> np.ndarray:
    """Rest state at position x1 [m] holding the force ``force`` [N] (load plus d1).

    The chamber tied to the compensator sits at its pressure P_c = P_s0 + dp_c0
    (x_c = 0); the other chamber carries the load. The pressure-operated valve ties
    the lower one: the rod side while the force is at least what the overpressure
    exerts on the rod's area, dp_c0 (A_1 - A_2) (zero in the paper preset). Exact
    equilibrium when leakage is zero.
    """
    Ps, dp = plant.P_s0, plant.dp_c0
    if force >= dp * (plant.A_1 - plant.A_2):
        P1, P2 = Ps + (force + dp * plant.A_2) / plant.A_1, Ps + dp
    else:
        P1, P2 = Ps + dp, Ps + (dp * plant.A_1 - force) / plant.A_2
    return np.array([x1, 0.0, P1, P2, 0.0])


def initial_state(cfg: Config) -> np.ndarray:
    """Scenario start: at rest at x_1d(0), balancing F(0) + Delta d~_1(0)."""
    pm = PlantModel.from_config(cfg)
    t0 = 0.0
    x0 = reference(t0, pm.svec)[0]
    return equilibrium_state(cfg.plant, x0, load_force(t0, pm.svec) + d1_fn(t0, pm.svec))


# ----------------------------------------------------------------------------- blocks


# ----------------------------------------------------------------------------- open loop


