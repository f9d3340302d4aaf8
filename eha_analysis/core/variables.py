"""The plant's signals and the layout of its parameter vector, without sympy.

Names, units and meanings of the simulation plant's states, inputs and
auxiliary outputs, the order of the compiled parameter vector, and the load
force x_3 of the pressures, which the equations (:mod:`eha_analysis.core.model`),
the sensors, the truth and the initial state all use.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from eha_analysis.core.params import PlantParams
from eha_analysis.infra.units import SIGNAL_UNITS

STATE_NAMES = ("x1", "x2", "P1", "P2", "xc")
STATE_UNITS = tuple(SIGNAL_UNITS[n] for n in STATE_NAMES)
STATE_DOCS = ("piston position", "piston velocity", "head-side pressure",
              "rod-side pressure", "diaphragm displacement (expelling oil)")
INPUT_NAMES = ("w", "F", "d1", "d2")
INPUT_UNITS = tuple(SIGNAL_UNITS[n] for n in INPUT_NAMES)
INPUT_DOCS = ("pump (motor) speed", "external load force", "mismatch force of eq. (1)",
              "mismatch load-force rate")
AUX_NAMES = ("x3", "xc_dot", "Qc", "Pc", "s", "V1", "V2", "L_ext")
AUX_UNITS = tuple(SIGNAL_UNITS[n] for n in AUX_NAMES)
AUX_DOCS = ("load force (P1-Ps)A1-(P2-Ps)A2", "diaphragm velocity", "compensator flow",
            "compensator pressure", "valve state (1: rod side tied)", "head-side volume",
            "rod-side volume", "external leakage to sea")

#: Numeric plant parameters in the order of the compiled parameter vector (the field order
#: of PlantParams; the generated module's cache key includes it).
PARAM_NAMES = tuple(f.name for f in dataclasses.fields(PlantParams) if f.name != "valve_mode") + (
    "valve_by_pressure",)


def param_vector(pp: PlantParams) -> np.ndarray:
    """Plant parameters as the flat vector the compiled functions take."""
    vals = [float(getattr(pp, n)) for n in PARAM_NAMES[:-1]]
    vals.append(1.0 if pp.valve_mode == "pressure" else 0.0)
    return np.array(vals)


def load_force_x3(P1, P2, P_s0, A_1, A_2):
    """x_3 = (P_1 - P_s0) A_1 - (P_2 - P_s0) A_2 [N] (paper, section 2.1.3).

    Plain arithmetic, so it serves sympy symbols, floats, numpy arrays and,
    compiled, the sensors' numba code.
    """
    return (P1 - P_s0) * A_1 - (P2 - P_s0) * A_2
