"""Operating points of the linearization: the piston at rest, the valve branch of a direction.

The names and units of the two linear models' signals and the checks of a linearization's
inputs (position, direction, force, model) are here too; :mod:`eha_analysis.analysis.linear`
explains the models.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from eha_analysis.core import generated, variables
from eha_analysis.core.params import PlantParams
from eha_analysis.core.validate import (  # noqa: F401  (DIRECTIONS, check_*: here as before)
    DIRECTIONS,
    check_direction,
    check_number,
    check_position,
    rebuilt,
    shown,
)
from eha_analysis.infra.errors import ParameterError
from eha_analysis.simulation.plant import equilibrium_state

MODELS = ("control", "full")


#: Signals of the full model's outputs (as the plant block): x1, x2, x3, P1, P2, xc, xc_dot.
FULL_OUTPUTS = ("x1", "x2", "x3", "P1", "P2", "xc", "xc_dot")


FULL_OUTPUT_UNITS = ("m", "m/s", "N", "Pa", "Pa", "m", "m/s")


CONTROL_STATES = ("x1", "x2", "x3")


CONTROL_INPUTS = ("w", "F", "gamma")


CONTROL_UNITS = ("m", "m/s", "N")


#: Poles and zeros below this magnitude [rad/s] (time constants above ~3 h) count as at the
#: origin for DC and velocity gains. With leakage the full plant's pressure-level mode (the
#: compensator fixes the pressure level of the tied chamber) sits there; it is a near-double
#: eigenvalue at zero with the position integrator, so its computed value (1e-7..1e-5 rad/s)
#: is round-off dominated.
SLOW_MODE_RAD_S = 1.0e-4


#: State scaling used for numerics (x_SI = S x_scaled): pressures in MPa.
FULL_SCALE = np.array([1.0, 1.0, 1.0e6, 1.0e6, 1.0])


def check_force(force, plant: PlantParams, option="force") -> float:
    """The load force [N] held at a rest point: a finite number within the force the
    cylinder holds with the relief valves at their setting, +-dP_relief x max(A_1, A_2)
    (50 kN at the paper's values); beyond it there is no rest point (the relief valves
    open), and a force of 1e82 N left the full model's Jacobian non-finite (LinAlgError)."""
    f = check_number(force, option, unit="N")
    hold = plant.dP_relief * max(plant.A_1, plant.A_2)
    if abs(f) > hold:
        raise ParameterError(f"{shown(option, force)}: must be within +-{hold:.4g} N, the force the cylinder "
                             f"holds at rest with the relief valves at plant.dP_relief = "
                             f"{plant.dP_relief:g} Pa (beyond it the valves open: no rest point)")
    return f


def check_model(name, option="--model"):
    """Raise :class:`ParameterError` unless name is 'control' or 'full'."""
    if name not in MODELS:
        raise ParameterError(f"{option} {name!r}: unknown (allowed: {', '.join(MODELS)})")
    return name


def rod_side_of(direction) -> bool:
    """Valve branch of a motion direction: 'extend' -> rod side tied (s = 1), 'retract' -> head."""
    return check_direction(direction, "direction") == "extend"


@dataclass(frozen=True)
class OperatingPoint:
    """Rest operating point of the full plant.

    Attributes
    ----------
    position : float
        Piston position x1 [m].
    direction : str
        'extend' or 'retract': selects the valve branch (and gamma's branch).
    force : float
        Load force held, F + d1 [N].
    state : numpy.ndarray
        (x1 [m], x2 [m/s], P1 [Pa], P2 [Pa], xc [m]).
    inputs : numpy.ndarray
        (w [rad/s], F [N], d1 [N], d2 [N/s]) = (0, force, 0, 0).
    rod_side : bool
        Branch used: compensator tied to the rod side.
    valve_rule : str
        'agrees', 'boundary' (the plant's rule is exactly on its switching
        surface, e.g. P1 = P2) or 'disagrees' with the branch used.
    residual : numpy.ndarray
        d state/dt at the point [SI] (zero without leakage).
    """

    position: float
    direction: str
    force: float
    state: np.ndarray
    inputs: np.ndarray
    rod_side: bool
    valve_rule: str
    residual: np.ndarray


def operating_point(plant: PlantParams, position: float, direction: str = "extend",
                    force: float = 0.0) -> OperatingPoint:
    """Rest state at ``position`` [m] holding ``force`` [N], valve branch of ``direction``."""

    rebuilt(plant)  # every value valid now (core.validate: also one set past the checks)
    x1 = check_position(position, plant)
    force = check_force(force, plant)
    rod = rod_side_of(direction)
    x = np.asarray(equilibrium_state(plant, x1, float(force)), float)
    u = np.array([0.0, float(force), 0.0, 0.0])
    if plant.valve_mode == "pressure":
        d = x[2] - x[3]
    else:
        d = x[1]
    rule = "boundary" if d == 0 else ("agrees" if (d > 0) == rod else "disagrees")
    res = np.array(generated.compiled().plant_rhs(x, u, variables.param_vector(plant)), float)
    return OperatingPoint(x1, direction, float(force), x, u, rod, rule, res)


def numeric_subs(plant):
    return {name: getattr(plant, name) for name in variables.PARAM_NAMES if hasattr(plant, name)}
