"""Energy: the balance of a run (:func:`run_energy`), its powers integrated over the
recorded samples.
"""

from __future__ import annotations

import math

import numpy as np

from eha_analysis.core import generated, oil as oilmod
from eha_analysis.core.scenario import scenario_vector
from eha_analysis.core.variables import param_vector
from eha_analysis.infra.errors import ParameterError
from eha_analysis.infra.stops import deferred_signals
from eha_analysis.simulation.energy.machines import (
    MotorParams,
    PEAK_TORQUE_TOLERANCE,
    PumpParams,
    motor_power,
    pump_torque,
)
from eha_analysis.simulation.energy.results import EnergyBalance, RunEnergy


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


def _powers(pp, X, U, A, pump: PumpParams, motor: MotorParams, T_J, w_bar, oil=None):
    """Every power of the balance [W] at one end of each sample (arrays); ``oil``: that end's
    oil stores and moduli (:func:`_oil_terms`), with the property models on."""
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
        return _powers_oil(pp, X, U, A, T, w, T_J, w_bar, mot, P_e, P_tied, Qr, Fstop, oil)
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


def _shifted(f, a, b):
    """``(f(a), f(b))`` of an elementwise ``f`` where ``b`` is most often ``a`` one sample on
    (the ends of the samples: ``b[:-1] == a[1:]``): then ``f`` is evaluated once on their
    union and sliced, the same numbers at half the cost; else on each."""
    if a.shape == b.shape and a.size and np.array_equal(a[1:], b[:-1]):
        u = np.asarray(f(np.concatenate((a, b[-1:]))))
        return u[:-1], u[1:]
    return np.asarray(f(a)), np.asarray(f(b))


def _oil_terms(pp, ends) -> dict:
    """The oil stores h(P) (:func:`eha_analysis.core.oil.compression_energy_density`) of the
    chambers and the compensator and the chambers' beta_e(P) at both ends of the samples
    (``{"a": {...}, "b": {...}}``), each evaluated once where the ends share the samples
    (:func:`_shifted`): the oil model is most of an energy balance's time."""
    (Xa, _, Aa), (Xb, _, Ab) = ends["a"], ends["b"]
    h = lambda P: oilmod.compression_energy_density(pp, P, pp.P_s0)  # noqa: E731
    beta = lambda P: oilmod.plant_bulk_modulus(pp, P)  # noqa: E731
    out = {"a": {}, "b": {}}
    for name, f, pa, pb in (("h1", h, Xa[2], Xb[2]), ("h2", h, Xa[3], Xb[3]),
                            ("hc", h, Aa[3], Ab[3]), ("b1", beta, Xa[2], Xb[2]),
                            ("b2", beta, Xa[3], Xb[3])):
        out["a"][name], out["b"][name] = _shifted(f, np.asarray(pa, float),
                                                  np.asarray(pb, float))
    return out


def _powers_oil(pp, X, U, A, T, w, T_J, w_bar, mot, P_e, P_tied, Qr, Fstop, oil=None):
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
    if oil is None:
        h1, h2, hc = (np.asarray(oilmod.compression_energy_density(pp, P, Ps))
                      for P in (P1, P2, Pc))
        b1, b2 = oilmod.plant_bulk_modulus(pp, P1), oilmod.plant_bulk_modulus(pp, P2)
    else:
        h1, h2, hc, b1, b2 = (oil[k] for k in ("h1", "h2", "hc", "b1", "b2"))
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
    oil = _oil_terms(pp, ends) if pp.oil_model >= 0.5 else {"a": None, "b": None}
    pa = _powers(pp, *ends["a"], pump, motor, T_J, w_bar, oil["a"])
    pb = _powers(pp, *ends["b"], pump, motor, T_J, w_bar, oil["b"])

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
    p_mech = float(max(np.max(np.abs(pa["T_shaft_power"])), np.max(np.abs(pb["T_shaft_power"]))))
    # the motor's own mechanical power T_em w (the electrical power less the copper loss:
    # the pump's, the rotor's acceleration and the viscous loss), against its short-time
    # limit: peak torque up to the rated speed; above it a servo's torque falls as its
    # voltage limits it, so |T_em w| <= T_peak w_rated (ours: the constant-power line of a
    # servo's intermittent region)
    p_em = float(max(np.max(np.abs(pa["electrical"] - pa["motor_copper"])),
                     np.max(np.abs(pb["electrical"] - pb["motor_copper"]))))
    for what, value, limit, slack, unit in (
            ("RMS torque", t_rms, motor.T_cont, 0.0, "N m"),
            ("peak torque", t_peak, motor.T_peak, tol, "N m"),
            ("peak speed", w_peak, motor.w_max, 0.0, "rad/s"),
            ("peak motor power", p_em, motor.T_peak * motor.w_rated, 0.0, "W")):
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
        peak_mechanical_power_W=p_mech,
        peak_electrical_power_W=float(max(np.max(np.abs(pa["electrical"])),
                                          np.max(np.abs(pb["electrical"])))),
        torque_rms_Nm=t_rms, torque_peak_Nm=t_peak, speed_peak_rad_s=w_peak,
        time_above_rated_speed_s=above,
        verdict="within ratings" if ok else "exceeds ratings", reasons=tuple(reasons),
        balance=balance, motor=motor, pump=pump,
        shaft_torque_rms_Nm=math.sqrt(integral("T_shaft", np.square) / duration),
        shaft_torque_peak_Nm=float(max(np.max(np.abs(pa["T_shaft"])),
                                       np.max(np.abs(pb["T_shaft"])))))
