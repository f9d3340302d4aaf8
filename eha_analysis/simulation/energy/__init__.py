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

The package's modules, one job each: ``machines`` (the pump and the motor), ``results``
(:class:`EnergyBalance`, :class:`RunEnergy`) and ``balance`` (:func:`run_energy`).
"""

from eha_analysis.simulation.energy.machines import (  # noqa: F401
    MotorParams,
    PEAK_TORQUE_TOLERANCE,
    PumpParams,
    RPM,
    SERVO,
    hydraulic_power,
    motor_from_dict,
    motor_power,
    pump_torque,
)
from eha_analysis.simulation.energy.results import (  # noqa: F401
    EnergyBalance,
    FIGURE_KEYS,
    RunEnergy,
)
from eha_analysis.simulation.energy.balance import (  # noqa: F401
    EXCLUDED,
    INCLUDED,
    _endpoint_values,
    _powers,
    run_energy,
)
