r"""Linear analysis of the EHA: symbolic linearization, transfer functions, Bode, loop margins.

Everything here is derived from the one definition of the equations in
:mod:`eha_analysis.core.model` (``plant_equations()`` and
``control_model_equations()``) by ``sympy.Matrix.jacobian``; no equation is
typed a second time.

Two linear models
-----------------
``control``
    Eq. (6) in (x1, x2, x3) with inputs (w, F, gamma), leakage phi left out
    (as :func:`eha_analysis.core.model.control_model_equations` defines it). Its
    transfer functions have the closed form (derived symbolically by
    :func:`closed_form`, not typed)

    .. math::

       \frac{X_1}{W} = \frac{\beta(x_1) D_p}{s\,(m_L s^2 + B_m s + \alpha(x_1))},\qquad
       \omega_h = \sqrt{\alpha/m_L},\quad \zeta_h = \frac{B_m}{2\sqrt{\alpha m_L}},

    with the hydraulic stiffness :math:`K_h = \alpha(x_1)` [N/m]. gamma is an
    *input* of this model, so the motion direction does not change its
    transfer functions; the direction only selects gamma's branch, whose
    coefficient ``d gamma / d x_c'`` [N/m] is reported alongside.
``full``
    The 5-state simulation plant (x1, x2, P1, P2, xc; inputs w, F, d1, d2)
    including the pressure-operated valve, the compensator, the leakage and
    (inactive inside the stroke) the end stops and relief valves.

Operating points and the Piecewise branches
-------------------------------------------
An operating point is the piston **at rest** (x2 = 0, w = 0) at position
``x1`` holding a load force ``force`` [N] (F + d1), with the state of
:func:`eha_analysis.simulation.plant.equilibrium_state`: the chamber tied to the
compensator at the sea pressure (x_c = 0), the other carrying the load.
That is an exact equilibrium without leakage; with the default leakage the
pressures drift on a time scale of hours (the residual rate is reported in
:attr:`OperatingPoint.residual`) and the Jacobian is taken at that point
anyway (a frozen-time linearization).

The ``Piecewise`` expressions are resolved as follows:

* **Valve** (which chamber the compensator is tied to): the plant equations
  are built with the valve state held (``plant_equations(rod=1)``:
  ``direction='extend'``, rod side tied, the paper's eq. (3), s = 1; or
  ``rod=0``: ``'retract'``, head side tied, eq. (4), s = 0) *before*
  differentiating, so the Jacobian is that of one branch. Whether the
  plant's own valve rule picks the same branch at the operating point is
  reported (:attr:`OperatingPoint.valve_rule`: ``agrees``, ``boundary`` or
  ``disagrees``). With the default pressure-operated valve and zero load the
  two pressures are equal, i.e. the operating point lies *on* the switching
  surface: both branches are then one-sided linearizations, and we take the
  one the motion direction selects. A cross-check against simulation needs a
  loaded point (force > 0 for 'extend', < 0 for 'retract').
* **End stops and relief valves** stay symbolic in the Jacobian and are
  resolved by the numeric operating point (inside the stroke [0, stroke] and
  below the cracking pressure they contribute nothing; ``Heaviside`` of the
  relief valves is evaluated with H(0) = 1/2).

Units and scaling
-----------------
Matrices are in SI (states m, m/s, Pa, Pa, m). The A matrix then spans
about 20 decades; :meth:`LinearModel.ss` can return a state-scaled
realization (pressures in MPa) which is used for poles, zeros, frequency
responses and discretization. Transfer functions are built from poles,
zeros and one frequency-response value (``zpk``), not by ``ss2tf`` whose
round-off coefficients DESIGN.md warns about.

Modules
-------
:mod:`~eha_analysis.analysis.linear.jacobians`
    The symbolic Jacobians, eq. (6)'s closed forms derived from them, and their numeric
    versions (one printer, one cache).
:mod:`~eha_analysis.analysis.linear.points`
    Operating points, the signals' names and units, the checks of the inputs.
:mod:`~eha_analysis.analysis.linear.models`
    :func:`linearize`, :class:`LinearModel`, transfer-function summaries.
:mod:`~eha_analysis.analysis.linear.studies`
    Bode data and the stroke study.

Every name is also importable from this package, as before the split.

Limits
------
* At x1 = 0 or x1 = stroke the Jacobian is the one with the end stops
  inactive (a one-sided linearization).
* Modes slower than :data:`SLOW_MODE_RAD_S` (the leakage's pressure-level
  mode) are reported as computed but are round-off dominated; they are
  treated as at the origin for DC/velocity gains and skipped when picking the
  hydraulic mode.
"""

from __future__ import annotations

from __future__ import annotations

from eha_analysis.analysis.linear.jacobians import (
    V1_SYM,
    V2_SYM,
    ClosedForm,
    closed_form,
    closed_form_values,
    control_jacobians,
    control_matrices,
    full_jacobians,
    full_matrices,
    volume_subs,
)
from eha_analysis.analysis.linear.models import (
    LinearModel,
    TFSummary,
    frequency_response,
    linearization_summary,
    linearize,
)
from eha_analysis.analysis.linear.points import (
    CONTROL_INPUTS,
    CONTROL_STATES,
    CONTROL_UNITS,
    DIRECTIONS,
    FULL_OUTPUT_UNITS,
    FULL_OUTPUTS,
    FULL_SCALE,
    MODELS,
    SLOW_MODE_RAD_S,
    OperatingPoint,
    check_direction,
    check_force,
    check_model,
    check_position,
    numeric_subs,
    operating_point,
    rod_side_of,
)
from eha_analysis.analysis.linear.studies import BodeCurve, StrokeStudy, bode_curve, stroke_study
from eha_analysis.core import model  # noqa: F401  (linear.model: the equations linearized)

__all__ = [
    "BodeCurve", "CONTROL_INPUTS", "CONTROL_STATES", "CONTROL_UNITS", "ClosedForm",
    "DIRECTIONS", "FULL_OUTPUTS", "FULL_OUTPUT_UNITS", "FULL_SCALE", "LinearModel", "MODELS",
    "OperatingPoint", "SLOW_MODE_RAD_S", "StrokeStudy", "TFSummary", "V1_SYM", "V2_SYM",
    "bode_curve", "check_direction", "check_force", "check_model", "check_position",
    "closed_form", "closed_form_values", "control_jacobians", "control_matrices", "frequency_response",
    "full_jacobians", "full_matrices", "linearization_summary", "linearize", "numeric_subs",
    "operating_point", "rod_side_of", "stroke_study", "volume_subs",
]
