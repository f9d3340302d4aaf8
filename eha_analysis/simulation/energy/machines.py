"""Energy: the pump and the motor (their parameters, the hydraulic power, the pump's
torque and the motor's electrical power).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from eha_analysis.core.fields import (
    between,
    check_fields,
    document,
    merge_overrides,
    nonnegative,
    p,
)
from eha_analysis.infra.errors import ParameterError


RPM = 2.0 * math.pi / 60.0  # rad/s per r/min
#: Tolerance of the peak-torque check when the torque limit acts in the loop [-]: the limit
#: holds at each sample's start with the previous speed's quadrant, while P_1 - P_2 moves
#: over the sample (:class:`~eha_analysis.simulation.controllers.TorqueLimit`; measured
#: overshoot of the torque this module reads: up to 1.3 %). A run without the limit in the
#: loop is checked against T_peak itself.
PEAK_TORQUE_TOLERANCE = 0.02
SERVO = ("typical of the permanent-magnet AC servo motors of 1000 W, 3000 r/min and the "
         "200 V class in manufacturers' catalogues (such as the Panasonic MINAS A6 and "
         "Yaskawa Sigma-7 ranges), rounded; assumed, not one product's datasheet: check "
         "against the chosen motor")


@document
@dataclass(frozen=True)
class PumpParams:
    """The pump's mechanical efficiency (its displacement D_p and leakage C_p are the plant's)."""

    eta_mech: float = p(0.9, "-", "typical mechanical-hydraulic efficiency of small axial "
                        "piston pumps, 0.85-0.95 (Ivantysyn & Ivantysynova, Hydrostatic Pumps "
                        "and Motors, 2001); assumed", "Mechanical-hydraulic efficiency "
                        "(torque loss), the same in both directions.",
                        between(0.0, 1.0, open_lo=True))

    def __post_init__(self):
        check_fields(self, "pump")


@document
@dataclass(frozen=True)
class MotorParams:
    """A servo motor of about 1 kW driving the pump (defaults: typical, not one product).

    Rated point 3.18 N m at 3000 r/min (1.0 kW). Electrical power
    ``P_e = T_em w + I^2 R``, ``I = T_em / k_t`` (module docstring).

    Examples
    --------
    >>> from eha_analysis.simulation.energy import MotorParams
    >>> m = MotorParams()
    >>> round(m.T_cont * m.w_rated)          # rated power [W]
    999
    """

    k_t: float = p(0.6, "N m/A", SERVO, "Torque constant (per A rms phase current).")
    R: float = p(3.0, "Ohm", SERVO + " (1.0 Ohm per phase, three phases)",
                 "Equivalent winding resistance: copper loss = I^2 R.", nonnegative())
    J: float = p(2.0e-4, "kg m^2", SERVO + " (rotor about 1.9e-4, pump 1e-5)",
                 "Rotor inertia of motor and pump (0: not modelled).", nonnegative())
    B_v: float = p(5.0e-5, "N m s/rad", "assumed: 5 W of friction and iron loss at the rated "
                   "3000 r/min (0.5 % of rated power)", "Viscous loss coefficient "
                   "(bearing friction and iron loss lumped).", nonnegative())
    T_cont: float = p(3.18, "N m", SERVO, "Continuous (rated) torque.")
    T_peak: float = p(9.55, "N m", SERVO + " (3 times rated)", "Peak torque.")
    w_rated: float = p(3000.0 * RPM, "rad/s", SERVO + " (3000 r/min)", "Rated speed.")
    w_max: float = p(6000.0 * RPM, "rad/s", SERVO + " (6000 r/min)", "Speed limit.")

    def __post_init__(self):
        check_fields(self, "motor")
        if self.T_peak < self.T_cont:
            raise ParameterError(f"motor.T_peak = {self.T_peak!r}: must be >= motor.T_cont = "
                                 f"{self.T_cont!r} (N m)")
        if self.w_max < self.w_rated:
            raise ParameterError(f"motor.w_max = {self.w_max!r}: must be >= motor.w_rated = "
                                 f"{self.w_rated!r} (rad/s)")


def motor_from_dict(overrides: dict | None = None) -> MotorParams:
    """:class:`MotorParams` with a ``{key: value}`` table applied (unknown keys rejected)."""
    return merge_overrides(MotorParams(), overrides or {}, "motor")


def hydraulic_power(dP, w, D_p):
    """Ideal hydraulic power dP D_p w [W] (positive: the pump drives the oil).

    ``dP`` = P_1 - P_2 [Pa], ``w`` [rad/s], ``D_p`` [m^3/rad].
    """
    return np.asarray(dP, float) * D_p * np.asarray(w, float)


def pump_torque(dP, w, D_p, eta_mech=0.9):
    """Shaft torque of the pump [N m] (module docstring: quadrants and signs).

    ``D_p dP / eta_mech`` when pumping (dP w >= 0), ``D_p dP eta_mech`` when
    generating (dP w < 0).

    Examples
    --------
    >>> from eha_analysis.simulation.energy import pump_torque
    >>> round(pump_torque(1e6, 100.0, 1.6e-7, 0.8), 12)    # pumping: 0.16 / 0.8
    0.2
    >>> round(pump_torque(1e6, -100.0, 1.6e-7, 0.8), 12)   # generating: 0.16 * 0.8
    0.128
    """
    dP = np.asarray(dP, float)
    w = np.asarray(w, float)
    if not 0.0 < eta_mech <= 1.0:
        raise ParameterError(f"pump.eta_mech = {eta_mech!r}: must be a number in (0, 1]")
    Ti = D_p * dP
    out = np.where(dP * w >= 0.0, Ti / eta_mech, Ti * eta_mech)
    return float(out) if out.ndim == 0 else out


def motor_power(T_load, w, motor: MotorParams, T_inertia=0.0) -> dict:
    """Electrical side of the motor at shaft torque ``T_load`` [N m] and speed ``w`` [rad/s].

    Returns a dict of arrays: ``T_em`` [N m] = T_load + B_v w + T_inertia,
    ``current`` [A], ``copper_W``, ``viscous_W``, ``mechanical_W`` (T_load w)
    and ``electrical_W`` = (T_load + B_v w + T_inertia) w + I^2 R [W].
    """
    T = np.asarray(T_load, float)
    w = np.asarray(w, float)
    Tem = T + motor.B_v * w + T_inertia
    I = Tem / motor.k_t  # noqa: E741
    cu = I * I * motor.R
    return {"T_em": Tem, "current": I, "copper_W": cu, "viscous_W": motor.B_v * w * w,
            "mechanical_W": T * w, "electrical_W": Tem * w + cu}
