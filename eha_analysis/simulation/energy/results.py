"""Energy: the results (:class:`EnergyBalance`, :class:`RunEnergy`)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from eha_analysis.simulation.energy.machines import MotorParams, PumpParams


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
        ``within ratings`` (RMS torque at most ``T_cont``, peak torque at most ``T_peak``,
        peak speed at most ``w_max`` and peak shaft power at most ``T_peak w_rated``, the
        short-time power) or ``exceeds ratings``.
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
