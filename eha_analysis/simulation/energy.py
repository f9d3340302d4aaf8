r"""Pump, motor, power and energy of a closed-loop run, with an energy balance that closes.

The paper's plant takes the pump speed w as its input; what drives it (a
servo motor) and what it costs (electrical energy) are not modelled. This
module adds both after the run, from a :class:`~eha_analysis.simulation.results.RunResult`'s
signals (time, w, x1, x2, P1, P2, xc) and its plant parameters
(``run.config.plant``); the plant's motion is not changed by it (the motor is
assumed stiff enough to impose w).

Pump (sign conventions)
-----------------------
w > 0 turns the pump so that it delivers D_p w from chamber 2 into chamber 1
(eq. 3, Q_p = D_p w - L_p); dP = P_1 - P_2. The ideal torque the oil exerts
against the shaft is T_i = D_p dP, the ideal hydraulic power P_h = dP D_p w.

* **Pumping** (quadrants I and III, P_h >= 0: w and dP of the same sign): the
  shaft drives the oil and must supply the friction too,
  ``T = D_p dP / eta_mech``.
* **Generating** (quadrants II and IV, P_h < 0): the load pushes oil back
  through the pump, which runs as a hydraulic motor and drives the shaft;
  friction reduces the torque it gives, ``T = D_p dP eta_mech``.
* At w = 0 the holding torque is taken as ``D_p dP / eta_mech``.

The mechanical loss ``(T - T_i) w >= 0`` in every quadrant; the volumetric
loss is the plant's own pump leakage C_p dP.

Motor (:class:`MotorParams`)
----------------------------
A permanent-magnet servo motor with torque constant k_t, copper loss
``I^2 R`` (R: the equivalent resistance for which ``I^2 R`` is the copper
loss of all phases at current I, i.e. 3 R_phase for a star-connected motor
with k_t per A rms), a viscous loss ``B_v w^2`` that lumps bearing friction
and iron loss, and rotor inertia J (motor rotor plus pump). Electromagnetic
torque ``T_em = T + B_v w + T_J``, ``I = T_em / k_t``, electrical power
``P_e = (T + B_v w) w + T_J w_bar + I^2 R``; with regeneration a negative
P_e returns to the supply, without it a brake resistor burns it and the
supply gives ``max(P_e, 0)``. Drive (inverter) losses are not modelled.

Sampling: the plant holds w_k over each sample [t_k, t_k+1) (zero-order
hold, :mod:`eha_analysis.core.kernels`). So every integrand is evaluated at
both ends of each sample with the *held* speed w_k (at t_k with the inputs'
right limits, at t_k+1 with their left limits, where the load and
Delta d~_2 may jump) and integrated by the trapezoidal rule per sample. The
speed steps at the sample instants: the rotor's kinetic energy changes by
``J (w_k^2 - w_k-1^2)/2`` there; its torque is booked as
``T_J = J (w_k - w_k-1)/dt`` over sample k (the speed change spread over the
sample that follows it, ``w_bar = (w_k-1 + w_k)/2``, which makes the
booked energy exactly the kinetic energy change). Before the run the rotor
is at rest (w_-1 = 0).

Energy balance (:class:`EnergyBalance`; pressures relative to P_s0)
------------------------------------------------------------------
Multiplying the plant's equations (:mod:`eha_analysis.core.model`) by the
matching efforts gives, with x_3 = (P_1 - P_s0)A_1 - (P_2 - P_s0)A_2,

.. math::

   E_{in} &= E_{cu} + E_{B_v} + \Delta E_{rot} + E_{pump,mech} + \int D_p w\,dP\,dt\\
   \int D_p w\,dP\,dt &= \int x_3 x_2\,dt + \int C_p dP^2 + \int C_i dP^2
        + \int Q_r dP + \int C_e\big((P_1-P_{s0})^2 + (P_2-P_{s0})^2\big)\\
     &\quad + \int Q_c^2/G_v + \Delta E_{comp} + \Delta E_{oil} - E_{d2}\\
   \int x_3 x_2\,dt &= \Delta\tfrac12 m_L x_2^2 + \int B_m x_2^2 + \int F x_2
        + \int \tilde d_1 x_2 - \int F_{stop} x_2

* ``oil_compression`` Delta E_oil: the change of sum V_j (P_j - P_s0)^2/(2 beta_e)
  plus ``-int ((P_1-P_s0)^2 A_1 - (P_2-P_s0)^2 A_2) x_2/(2 beta_e)``, the
  work of the moving chamber volumes on compressed oil (second order in
  P/beta_e) that the linear compressibility model of eq. (2) implies;
* ``compensator_storage`` Delta E_comp = Delta U + Delta (V_c (P_c -
  P_s0)^2 / (2 beta_e)) + int (P_c - P_s0)^2 A_e x_c' / (2 beta_e): the spring does
  the work (P_c - P_s0) A_e dx_c on the oil it expels, so with the static relation
  P_c - P_s0 = dp_c0 + spring_sign K_x x_c / A_e its store is
  U = -(dp_c0 A_e x_c + spring_sign K_x x_c^2 / 2); with the paper's relation
  (dp_c0 = 0, spring_sign = +1) U = -K_x x_c^2/2, a negative stiffness
  (see :mod:`eha_analysis.core.model`); ``compensator_valve`` is the
  pressure-operated valve's dissipation Q_c^2 / G_v;
* ``d2_injection`` = -E_d2, with E_d2 = int ((P_1-P_s0) V_1/(2 A_1) - (P_2-P_s0)
  V_2/(2 A_2)) Delta d~_2 / beta_e dt the energy the model-mismatch term
  injects through the pressure rates (a negative sink), ``d1_work`` the work of the mismatch force, ``load_work``
  the work done on the external load (negative when the load drives the
  piston), ``end_stops`` the energy the stops absorb, ``relief_valves`` the
  relief valves' dissipation.

Included: every term of the plant's equations (above) and of the motor
model. Not included: heat (all losses are booked where they arise), drive
and cable losses, the sea's work on the rod (every pressure is relative to
P_s0, so the ambient pressure's work is already in x_3 and cancels). The
residual is the quadrature error of the sampled signals: measured on the
C1-high paper run -1.7e-5 J (hydraulic +6.5e-5 J, mechanical -8.2e-5 J)
against 28.9 J of net and 78.8 J of gross pump work and 160 J of electrical
energy (``tests/test_energy.py`` requires 1 %, and 1e-5 of the gross pump
work).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from eha_analysis.core import generated
from eha_analysis.core import oil as oilmod
from eha_analysis.core.params import (
    _check_fields,
    _document,
    between,
    merge_overrides,
    nonnegative,
    p,
)
from eha_analysis.core.scenario import scenario_vector
from eha_analysis.core.variables import param_vector
from eha_analysis.infra.errors import ParameterError
from eha_analysis.infra.stops import deferred_signals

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


@_document
@dataclass(frozen=True)
class PumpParams:
    """The pump's mechanical efficiency (its displacement D_p and leakage C_p are the plant's)."""

    eta_mech: float = p(0.9, "-", "typical mechanical-hydraulic efficiency of small axial "
                        "piston pumps, 0.85-0.95 (Ivantysyn & Ivantysynova, Hydrostatic Pumps "
                        "and Motors, 2001); assumed", "Mechanical-hydraulic efficiency "
                        "(torque loss), the same in both directions.",
                        between(0.0, 1.0, open_lo=True))

    def __post_init__(self):
        _check_fields(self, "pump")


@_document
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
        _check_fields(self, "motor")
        if self.T_peak < self.T_cont:
            raise ParameterError(f"motor.T_peak = {self.T_peak!r}: must be >= motor.T_cont = "
                                 f"{self.T_cont!r} (N m)")
        if self.w_max < self.w_rated:
            raise ParameterError(f"motor.w_max = {self.w_max!r}: must be >= motor.w_rated = "
                                 f"{self.w_rated!r} (rad/s)")


def motor_from_dict(overrides: dict | None = None) -> MotorParams:
    """:class:`MotorParams` with a ``{key: value}`` table applied (unknown keys rejected)."""
    return merge_overrides(MotorParams(), overrides or {}, "motor")


# --------------------------------------------------------------------------- pump and motor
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


# --------------------------------------------------------------------------- results
@dataclass(frozen=True)
class EnergyBalance:
    """Energy in = sum of the terms (J) + residual, over a run or a window of it.

    Attributes
    ----------
    energy_in_J : float
        Electrical energy from the supply (net with regeneration; drawn without).
    terms : dict
        Name -> energy [J] (sinks positive; stored-energy changes are end minus
        start; ``d2_injection`` is minus what Delta d~_2 injects). The module
        docstring defines each.
    residual_J : float
        energy_in_J - sum(terms).
    relative_residual : float
        residual_J / energy_in_J.
    hydraulic_residual_J, mechanical_residual_J : float
        The residuals of the pump-to-piston and the piston-to-load balances
        (their sum is residual_J; the motor level closes by construction).
    relative_residual_hydraulic : float
        residual_J / the gross hydraulic pump work int |D_p w dP| dt (stricter).
    piston_work_J : float
        int x_3 x_2 dt, the hydraulic work on the piston (split into kinetic,
        viscous_friction, load_work, d1_work, end_stops).
    pump_work_J, pump_work_gross_J : float
        int D_p w dP dt and int |D_p w dP| dt [J].
    included, excluded : tuple of str
        What the balance contains and what it leaves out.
    """

    energy_in_J: float
    terms: dict
    residual_J: float
    relative_residual: float
    hydraulic_residual_J: float
    mechanical_residual_J: float
    relative_residual_hydraulic: float
    piston_work_J: float
    pump_work_J: float
    pump_work_gross_J: float
    included: tuple = ()
    excluded: tuple = ()

    def table(self) -> list[dict]:
        """Rows (term, energy_J, share of energy_in) ending with the residual."""
        e = self.energy_in_J
        rows = [{"term": k, "energy_J": v, "share": v / e if e else math.nan}
                for k, v in self.terms.items()]
        rows.append({"term": "residual", "energy_J": self.residual_J,
                     "share": self.relative_residual})
        return rows


@dataclass(frozen=True)
class RunEnergy:
    """Power and energy of one run (:func:`run_energy`). Energies in J, powers in W.

    Attributes
    ----------
    controller : str
    window_s : tuple of float
        (t0, t1) [s] evaluated.
    regeneration : bool
        Whether generated power returns to the supply.
    energy_in_J : float
        Energy per cycle from the supply (the run's move out and back).
    energy_drawn_J, energy_returned_J : float
        int max(P_e, 0) dt and int max(-P_e, 0) dt (returned to the supply with
        regeneration, burnt in a brake resistor without).
    pump_work_J, pump_work_gross_J : float
        Net and gross ideal hydraulic pump work.
    peak_mechanical_power_W, peak_electrical_power_W : float
        max |T w| at the pump shaft and max |P_e|.
    torque_rms_Nm, torque_peak_Nm : float
        RMS and peak of the electromagnetic torque T_em.
    speed_peak_rad_s, time_above_rated_speed_s : float
    verdict : str
        ``within ratings`` or ``exceeds ratings``.
    reasons : tuple of str
        Each rating checked, with its margin.
    balance : EnergyBalance
    motor, pump : MotorParams, PumpParams
    shaft_torque_rms_Nm, shaft_torque_peak_Nm : float
        RMS and peak of the pump's shaft torque alone (what the oil asks of the motor,
        without its rotor inertia and losses) [N m].
    """

    controller: str
    window_s: tuple
    regeneration: bool
    energy_in_J: float
    energy_drawn_J: float
    energy_returned_J: float
    pump_work_J: float
    pump_work_gross_J: float
    peak_mechanical_power_W: float
    peak_electrical_power_W: float
    torque_rms_Nm: float
    torque_peak_Nm: float
    speed_peak_rad_s: float
    time_above_rated_speed_s: float
    verdict: str
    reasons: tuple
    balance: EnergyBalance
    motor: MotorParams = field(default_factory=MotorParams)
    pump: PumpParams = field(default_factory=PumpParams)
    shaft_torque_rms_Nm: float = math.nan
    shaft_torque_peak_Nm: float = math.nan

    def figures(self) -> dict:
        """The run's key figures as plain values: energy per cycle (net and drawn) [J],
        peak mechanical and electrical power [W], RMS and peak motor torque and pump shaft
        torque [N m], peak speed [rad/s], the verdict against the ratings with its reasons
        and the balance's relative residual."""
        return {"energy_J": self.energy_in_J, "energy_drawn_J": self.energy_drawn_J,
                "peak_mechanical_W": self.peak_mechanical_power_W,
                "peak_electrical_W": self.peak_electrical_power_W,
                "torque_rms_Nm": self.torque_rms_Nm, "torque_peak_Nm": self.torque_peak_Nm,
                "shaft_torque_rms_Nm": self.shaft_torque_rms_Nm,
                "shaft_torque_peak_Nm": self.shaft_torque_peak_Nm,
                "speed_peak_rad_s": self.speed_peak_rad_s, "motor_verdict": self.verdict,
                "motor_reasons": list(self.reasons),
                "balance_relative_residual": self.balance.relative_residual}


#: The keys of :meth:`RunEnergy.figures`.
FIGURE_KEYS = ("energy_J", "energy_drawn_J", "peak_mechanical_W", "peak_electrical_W",
               "torque_rms_Nm", "torque_peak_Nm", "shaft_torque_rms_Nm", "shaft_torque_peak_Nm",
               "speed_peak_rad_s", "motor_verdict", "motor_reasons", "balance_relative_residual")


# --------------------------------------------------------------------------- evaluation
def _window(run, window):
    t = np.asarray(run.time, float)
    if len(t) < 2:
        raise ParameterError("run: needs at least two samples for an energy balance")
    dt = float(t[1] - t[0])
    if window is None:
        return 0, len(t) - 1, dt
    t0, t1 = window
    k0, k1 = int(round((t0 - t[0]) / dt)), int(round((t1 - t[0]) / dt))
    if not 0 <= k0 < k1 <= len(t) - 1:
        raise ParameterError(f"window = {window!r}: must satisfy {t[0]:g} <= t0 < t1 <= "
                             f"{t[-1]:g} s (the run's samples)")
    return k0, k1, dt


def _endpoint_values(run, k0, k1):
    """Inputs and the model's auxiliary outputs at both ends of samples k0..k1-1 (w_k held),
    evaluated in one compiled loop (``plant_endpoint_series``)."""
    fn = generated.compiled()
    X = np.ascontiguousarray(run.states, float)
    with deferred_signals():  # a tuple of arrays: boxed with no handler pending (infra.stops)
        ua, aa, ub, ab = fn.plant_endpoint_series(
            np.asarray(run.time, float), X, np.asarray(run.signals["w"], float), k0, k1,
            param_vector(run.config.plant), scenario_vector(run.config.scenario))
    return {"a": (X[:, k0:k1], ua, aa), "b": (X[:, k0 + 1:k1 + 1], ub, ab)}


def _powers(pp, X, U, A, pump: PumpParams, motor: MotorParams, T_J, w_bar):
    """Every power of the balance [W] at one end of each sample (arrays)."""
    x1, x2, P1, P2, xc = X
    w, F, d1, d2 = U
    x3, xcd, Qc, Pc, rod, V1, V2 = A[0], A[1], A[2], A[3], A[4], A[5], A[6]
    Ps, be = pp.P_s0, pp.beta_e
    dP = P1 - P2
    P_tied = np.where(rod > 0.5, P2, P1)  # the chamber the compensator valve connects
    Qr = pp.G_relief * (np.maximum(0.0, dP - pp.dP_relief) - np.maximum(0.0, -dP - pp.dP_relief))
    k, c, L = pp.k_stop, pp.c_stop, pp.stroke
    Fstop = np.where(x1 < 0.0, np.maximum(0.0, -k * x1 - c * x2),
                     np.where(x1 > L, np.minimum(0.0, -k * (x1 - L) - c * x2), 0.0))
    T = pump_torque(dP, w, pp.D_p, pump.eta_mech)
    mot = motor_power(T, w, motor, T_J)
    P_e = (T + motor.B_v * w) * w + T_J * w_bar + mot["copper_W"]
    if pp.oil_model >= 0.5:  # property models on: beta_e(P) per chamber, scaled viscous terms
        return _powers_oil(pp, X, U, A, T, w, T_J, w_bar, mot, P_e, P_tied, Qr, Fstop)
    return {
        "electrical": P_e,
        "motor_copper": mot["copper_W"], "motor_viscous": mot["viscous_W"],
        "pump_mechanical": (T - pp.D_p * dP) * w,
        "pump": pp.D_p * w * dP,
        "pump_leakage": pp.C_p * dP * dP, "internal_leakage": pp.C_i * dP * dP,
        "relief_valves": Qr * dP,
        "external_leakage": pp.C_e * ((P1 - Ps) ** 2 + (P2 - Ps) ** 2),
        "compensator_valve": Qc * (Pc - P_tied),
        "compensator_volume": (Pc - Ps) ** 2 * pp.A_e * xcd / (2.0 * be),
        "oil_volume": -((P1 - Ps) ** 2 * pp.A_1 - (P2 - Ps) ** 2 * pp.A_2) * x2 / (2.0 * be),
        "d2_injection": -((P1 - Ps) * V1 / (2.0 * pp.A_1) - (P2 - Ps) * V2 / (2.0 * pp.A_2))
        * d2 / be,
        "piston": x3 * x2,
        "viscous_friction": pp.B_m * x2 * x2, "load_work": F * x2, "d1_work": d1 * x2,
        "end_stops": -Fstop * x2,
        "T_em": mot["T_em"], "T_shaft_power": T * w, "T_shaft": T,
    }


def _oil_factors(pp):
    """(mu/mu_ref, the friction coefficient) as :mod:`eha_analysis.core.model` uses them."""
    vf = 1.0 + pp.oil_model * (pp.mu_ratio - 1.0)
    return vf, pp.B_m * (1.0 + pp.oil_model * pp.f_visc * (pp.mu_ratio - 1.0))


def _powers_oil(pp, X, U, A, T, w, T_J, w_bar, mot, P_e, P_tied, Qr, Fstop):
    """:func:`_powers` with the property models on (``plant.oil_model = 1``).

    The chambers' and the compensator's oil store h(P) = int (p - P_s0)/beta_e(p) dp per
    unit volume (:func:`eha_analysis.core.oil.compression_energy_density`), which replaces
    (P - P_s0)^2/(2 beta_e) in every term; beta_e of the Delta d~_2 injection is each
    chamber's; leakages and friction are the model's scaled coefficients.
    """
    x1, x2, P1, P2, xc = X
    w, F, d1, d2 = U
    x3, xcd, Qc, Pc, V1, V2 = A[0], A[1], A[2], A[3], A[5], A[6]
    Ps = pp.P_s0
    dP = P1 - P2
    vf, Bm = _oil_factors(pp)
    h1, h2, hc = (np.asarray(oilmod.compression_energy_density(pp, P, Ps)) for P in (P1, P2, Pc))
    b1, b2 = oilmod.plant_bulk_modulus(pp, P1), oilmod.plant_bulk_modulus(pp, P2)
    return {
        "electrical": P_e,
        "motor_copper": mot["copper_W"], "motor_viscous": mot["viscous_W"],
        "pump_mechanical": (T - pp.D_p * dP) * w,
        "pump": pp.D_p * w * dP,
        "pump_leakage": pp.C_p / vf * dP * dP, "internal_leakage": pp.C_i / vf * dP * dP,
        "relief_valves": Qr * dP,
        "external_leakage": pp.C_e / vf * ((P1 - Ps) ** 2 + (P2 - Ps) ** 2),
        "compensator_valve": Qc * (Pc - P_tied),
        "compensator_volume": hc * pp.A_e * xcd,
        "oil_volume": -(h1 * pp.A_1 - h2 * pp.A_2) * x2,
        "d2_injection": -((P1 - Ps) * V1 / (2.0 * pp.A_1 * b1)
                          - (P2 - Ps) * V2 / (2.0 * pp.A_2 * b2)) * d2,
        "piston": x3 * x2,
        "viscous_friction": Bm * x2 * x2, "load_work": F * x2, "d1_work": d1 * x2,
        "end_stops": -Fstop * x2,
        "T_em": mot["T_em"], "T_shaft_power": T * w, "T_shaft": T,
    }


def _stored(pp, x, motor: MotorParams, w_prev):
    """Stored energies [J] at one state (relative to P_s0, rest, x_c = 0)."""
    x1, x2, P1, P2, xc = x
    Ps, be = pp.P_s0, pp.beta_e
    V1, V2 = pp.V1(x1), pp.V2(x1)
    Pc = Ps + pp.dp_c0 + pp.spring_sign * pp.K_x * xc / pp.A_e  # model.compensator_pressure
    Vc = pp.V_c0 - pp.A_e * xc
    # the spring's store: it does the work (P_c - P_s0) A_e dx_c on the oil it expels
    spring = -(pp.dp_c0 * pp.A_e * xc + 0.5 * pp.spring_sign * pp.K_x * xc * xc)
    if pp.oil_model >= 0.5:  # h(P) of the oil model (see _powers_oil)
        h = lambda P: float(oilmod.compression_energy_density(pp, P, Ps))  # noqa: E731
        return {"kinetic": 0.5 * pp.m_L * x2 * x2, "oil": V1 * h(P1) + V2 * h(P2),
                "spring": spring, "compensator_oil": Vc * h(Pc),
                "rotor": 0.5 * motor.J * w_prev * w_prev}
    return {"kinetic": 0.5 * pp.m_L * x2 * x2,
            "oil": (V1 * (P1 - Ps) ** 2 + V2 * (P2 - Ps) ** 2) / (2.0 * be),
            "spring": spring,
            "compensator_oil": Vc * (Pc - Ps) ** 2 / (2.0 * be),
            "rotor": 0.5 * motor.J * w_prev * w_prev}


INCLUDED = ("electrical energy in (net with regeneration, drawn without)",
            "motor copper loss I^2 R and viscous/iron loss B_v w^2",
            "rotor kinetic energy J w^2/2 (speed steps at the samples)",
            "pump mechanical loss (eta_mech) and leakage C_p dP^2",
            "internal leakage C_i dP^2, external leakage C_e (P_j - P_s0)^2, relief valves",
            "compensator valve Q_c^2/G_v and compensator storage (spring, its oil)",
            "oil compression in the chambers", "Delta d~_2 injection, Delta d~_1 work",
            "piston kinetic energy, viscous friction B_m x_2^2, load work F x_2, end stops",
            "brake resistor (without regeneration)")
EXCLUDED = ("heat flow to the sea (losses are booked where they arise)",
            "drive (inverter) and cable losses", "iron loss beyond the lumped B_v w^2",
            "the sea's work on rod and diaphragm (pressures are relative to P_s0)")


def run_energy(run, motor: MotorParams | None = None, pump: PumpParams | None = None,
               regeneration=True, window=None) -> RunEnergy:
    """Power, energy, torque ratings and the energy balance of a run.

    Parameters
    ----------
    run : RunResult
        A closed-loop run (either engine); its plant is ``run.config.plant``.
    motor : MotorParams, optional
        Default: a typical 1 kW servo motor.
    pump : PumpParams, optional
        Default: eta_mech = 0.9.
    regeneration : bool
        True: generated power returns to the supply (energy in = net); False:
        a brake resistor burns it (energy in = drawn; the balance gains a
        ``brake_resistor`` term).
    window : (float, float), optional
        Evaluate over [t0, t1] [s] only (snapped to the samples); default the run.

    Returns
    -------
    RunEnergy

    Examples
    --------
    >>> import eha_analysis as eha
    >>> from eha_analysis.simulation.energy import run_energy
    >>> en = run_energy(eha.simulate(eha.load(), "C1-high", duration=3.0))
    >>> abs(en.balance.relative_residual) < 0.01
    True
    """
    motor = MotorParams() if motor is None else motor
    pump = PumpParams() if pump is None else pump
    pp = run.config.plant
    k0, k1, dt = _window(run, window)
    w = np.asarray(run.signals["w"], float)
    w_prev = np.concatenate(([0.0], w[:-1]))  # the rotor rests before the run
    wk, wp = w[k0:k1], w_prev[k0:k1]
    T_J = motor.J * (wk - wp) / dt
    w_bar = 0.5 * (wk + wp)
    ends = _endpoint_values(run, k0, k1)
    pa = _powers(pp, *ends["a"], pump, motor, T_J, w_bar)
    pb = _powers(pp, *ends["b"], pump, motor, T_J, w_bar)

    def integral(key, f=None):
        a, b = pa[key], pb[key]
        if f is not None:
            a, b = f(a), f(b)
        return float(np.sum(0.5 * dt * (a + b)))

    X = run.states
    s0 = _stored(pp, X[:, k0], motor, w_prev[k0])
    s1 = _stored(pp, X[:, k1], motor, w[k1 - 1])
    dS = {k: s1[k] - s0[k] for k in s0}
    net = integral("electrical")
    drawn = integral("electrical", lambda v: np.maximum(v, 0.0))
    returned = integral("electrical", lambda v: np.maximum(-v, 0.0))
    terms = {
        "motor_copper": integral("motor_copper"),
        "motor_viscous": integral("motor_viscous"),
        "rotor_kinetic": dS["rotor"],  # = sum of T_J w_bar dt over the samples (exactly)
        "pump_mechanical": integral("pump_mechanical"),
        "pump_leakage": integral("pump_leakage"),
        "internal_leakage": integral("internal_leakage"),
        "external_leakage": integral("external_leakage"),
        "relief_valves": integral("relief_valves"),
        "compensator_valve": integral("compensator_valve"),
        "compensator_storage": dS["spring"] + dS["compensator_oil"]
        + integral("compensator_volume"),
        "oil_compression": dS["oil"] + integral("oil_volume"),
        "d2_injection": integral("d2_injection"),
        "kinetic": dS["kinetic"],
        "viscous_friction": integral("viscous_friction"),
        "load_work": integral("load_work"),
        "d1_work": integral("d1_work"),
        "end_stops": integral("end_stops"),
    }
    terms = {k: float(v) for k, v in terms.items()}
    e_in = net
    if not regeneration:
        terms["brake_resistor"] = returned
        e_in = drawn
    piston = integral("piston")
    pump_work = integral("pump")
    gross = integral("pump", np.abs)
    hyd_terms = ("pump_leakage", "internal_leakage", "external_leakage", "relief_valves",
                 "compensator_valve", "compensator_storage", "oil_compression", "d2_injection")
    mech_terms = ("kinetic", "viscous_friction", "load_work", "d1_work", "end_stops")
    hyd_res = float(pump_work - piston - sum(terms[k] for k in hyd_terms))
    mech_res = float(piston - sum(terms[k] for k in mech_terms))
    residual = float(e_in - sum(terms.values()))
    balance = EnergyBalance(
        energy_in_J=e_in, terms=terms, residual_J=residual,
        relative_residual=residual / e_in if e_in else math.nan,
        hydraulic_residual_J=hyd_res, mechanical_residual_J=mech_res,
        relative_residual_hydraulic=residual / gross if gross else math.nan,
        piston_work_J=piston, pump_work_J=pump_work, pump_work_gross_J=gross,
        included=INCLUDED, excluded=EXCLUDED)

    Tem = np.concatenate((pa["T_em"], pb["T_em"]))
    duration = (k1 - k0) * dt
    t_rms = math.sqrt(integral("T_em", np.square) / duration)
    t_peak = float(np.max(np.abs(Tem)))
    w_run = w[k0:k1]
    w_peak = float(np.max(np.abs(w_run)))
    above = float(np.sum(np.abs(w_run) > motor.w_rated) * dt)
    reasons, ok = [], True
    tol = PEAK_TORQUE_TOLERANCE if run.meta.get("torque_limit") else 0.0
    for what, value, limit, slack, unit in (
            ("RMS torque", t_rms, motor.T_cont, 0.0, "N m"),
            ("peak torque", t_peak, motor.T_peak, tol, "N m"),
            ("peak speed", w_peak, motor.w_max, 0.0, "rad/s")):
        good = value <= limit * (1.0 + slack)
        ok &= good
        within = f"{limit:.4g} {unit}" + (f" + {100 * slack:g} % (the torque limit is "
                                          f"sampled)" if slack and value > limit else "")
        reasons.append(f"{what} {value:.4g} {unit} {'<=' if good else '>'} {within} "
                       f"({100 * value / limit:.3g} % of the rating)")
    return RunEnergy(
        controller=run.controller, window_s=(float(run.time[k0]), float(run.time[k1])),
        regeneration=bool(regeneration), energy_in_J=e_in, energy_drawn_J=drawn,
        energy_returned_J=returned, pump_work_J=pump_work, pump_work_gross_J=gross,
        peak_mechanical_power_W=float(max(np.max(np.abs(pa["T_shaft_power"])),
                                          np.max(np.abs(pb["T_shaft_power"])))),
        peak_electrical_power_W=float(max(np.max(np.abs(pa["electrical"])),
                                          np.max(np.abs(pb["electrical"])))),
        torque_rms_Nm=t_rms, torque_peak_Nm=t_peak, speed_peak_rad_s=w_peak,
        time_above_rated_speed_s=above,
        verdict="within ratings" if ok else "exceeds ratings", reasons=tuple(reasons),
        balance=balance, motor=motor, pump=pump,
        shaft_torque_rms_Nm=math.sqrt(integral("T_shaft", np.square) / duration),
        shaft_torque_peak_Nm=float(max(np.max(np.abs(pa["T_shaft"])),
                                       np.max(np.abs(pb["T_shaft"])))))
