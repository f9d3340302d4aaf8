"""Pump, motor and the energy balance of a real closed-loop run (C1-high, fast engine)."""

import dataclasses

import numpy as np
import pytest

from eha_analysis.simulation import energy
from eha_analysis.simulation.energy import (
    MotorParams,
    PumpParams,
    motor_from_dict,
    motor_power,
    pump_torque,
    run_energy,
)
from eha_analysis.core import generated
from eha_analysis.core.params import Config
from eha_analysis.core.scenario import scenario_vector
from eha_analysis.core.variables import param_vector
from eha_analysis.infra.errors import ParameterError
from eha_analysis.simulation.run import simulate


@pytest.fixture(scope="module")
def run():
    return simulate(Config(), "C1-high", engine="fast")


@pytest.fixture(scope="module")
def paper(run):
    return run_energy(run)


def test_balance_closes_on_the_paper_run(paper):
    b = paper.balance
    # the requirement: within 1 % of the electrical energy and of the gross pump work
    assert abs(b.relative_residual) < 0.01
    assert abs(b.relative_residual_hydraulic) < 0.01
    # measured 2e-7 of the gross pump work: the quadrature of held-w samples, no missing
    # term (the smallest terms below are 1e-5 .. 1e-3 of it)
    assert abs(b.relative_residual_hydraulic) < 1e-5
    assert abs(b.hydraulic_residual_J) < 1e-3 and abs(b.mechanical_residual_J) < 1e-3
    assert b.residual_J == pytest.approx(b.hydraulic_residual_J + b.mechanical_residual_J,
                                         abs=1e-9)
    assert b.piston_work_J == pytest.approx(sum(b.terms[k] for k in (
        "kinetic", "viscous_friction", "load_work", "d1_work", "end_stops")), abs=1e-3)


@pytest.mark.parametrize("term", ["compensator_valve", "viscous_friction", "pump_mechanical",
                                  "motor_viscous", "motor_copper"])
def test_each_large_term_is_needed(paper, term):
    b = paper.balance
    without = b.residual_J + b.terms[term]
    assert abs(without) / b.pump_work_gross_J > 0.01, term


def test_small_terms_are_resolved(paper):
    # leakage, Delta d~_2, d1 and the load are far above the residual: the balance sees them
    b = paper.balance
    for term in ("pump_leakage", "internal_leakage", "external_leakage", "d2_injection",
                 "d1_work", "load_work"):
        assert abs(b.terms[term]) > 10 * abs(b.residual_J), term
    assert b.terms["relief_valves"] == 0.0 and b.terms["end_stops"] == 0.0  # not reached


def test_power_terms_match_the_model_equations_pointwise(run):
    # every power of the balance against the compiled plant's own rates at the samples
    pp = run.config.plant
    fn = generated.compiled()
    X, t, w = run.states, run.time, run.signals["w"]
    rates = fn.plant_rates_series(t, np.ascontiguousarray(X), w, param_vector(pp),
                                  scenario_vector(run.config.scenario))
    k0, k1 = 0, len(t) - 1
    ends = energy._endpoint_values(run, k0, k1)
    Xa, U, A = ends["a"]
    zeros = np.zeros(k1 - k0)
    pw = energy._powers(pp, Xa, U, A, PumpParams(), MotorParams(), zeros, zeros)
    x1, x2, P1, P2, xc = Xa
    Ps, be = pp.P_s0, pp.beta_e
    V1, V2 = A[5], A[6]
    dP1, dP2 = rates[2, :-1], rates[3, :-1]
    stored_rate = ((P1 - Ps) * V1 * dP1 + (P2 - Ps) * V2 * dP2) / be
    Qc, Pc, xcd = A[2], A[3], A[1]
    comp = Qc * (Pc - Ps)
    rhs = (pw["pump"] - pw["piston"] - pw["pump_leakage"] - pw["internal_leakage"]
           - pw["relief_valves"] - pw["external_leakage"] - pw["compensator_valve"] + comp
           - pw["d2_injection"])
    scale = np.max(np.abs(pw["pump"]))
    assert np.max(np.abs(stored_rate - rhs)) < 1e-9 * scale
    # force balance times x2
    m_rate = pp.m_L * rates[1, :-1] * x2
    rhs_m = pw["piston"] - pw["viscous_friction"] - pw["load_work"] - pw["d1_work"] \
        - pw["end_stops"]
    assert np.max(np.abs(m_rate - rhs_m)) < 1e-9 * scale
    # the compensator: Q_c (P_c - P_s0) = K_x x_c x_c' - (P_c - P_s0) V_c/beta K_x x_c'/A_e
    Vc = pp.V_c0 - pp.A_e * xc
    comp_rhs = pp.K_x * xc * xcd - (Pc - Ps) * Vc / be * pp.K_x * xcd / pp.A_e
    assert np.max(np.abs(comp - comp_rhs)) < 1e-12 * scale


def test_regeneration_flag(run, paper):
    off = run_energy(run, regeneration=False)
    assert off.energy_in_J == pytest.approx(paper.energy_drawn_J, rel=1e-12)
    assert off.energy_in_J > paper.energy_in_J > 0
    assert off.energy_in_J - paper.energy_in_J == pytest.approx(paper.energy_returned_J,
                                                                rel=1e-9)
    assert off.balance.terms["brake_resistor"] == pytest.approx(paper.energy_returned_J)
    assert abs(off.balance.relative_residual) < 0.01


def test_ideal_drive_delivers_exactly_the_pump_work(run):
    ideal = run_energy(run, MotorParams(R=0.0, B_v=0.0, J=0.0), PumpParams(eta_mech=1.0))
    assert ideal.energy_in_J == pytest.approx(ideal.pump_work_J, rel=1e-12)
    for k in ("motor_copper", "motor_viscous", "rotor_kinetic", "pump_mechanical"):
        assert ideal.balance.terms[k] == 0.0


def test_ratings_and_peaks(run, paper):
    assert paper.verdict == "within ratings" and len(paper.reasons) == 4
    # the fourth rating: the peak shaft power against peak torque at rated speed (3000 W)
    assert paper.reasons[3].startswith("peak shaft power") and "<= 3000 W" in paper.reasons[3]
    # a motor whose short-time power (T_peak w_rated = 9.55 W) is below the run's 12 W peak
    # fails on that rating alone
    weak = run_energy(run, MotorParams(w_rated=1.0))
    assert weak.verdict == "exceeds ratings"
    assert [r.split()[0:3] for r in weak.reasons if " > " in r] == [["peak", "shaft", "power"]]
    assert paper.speed_peak_rad_s == pytest.approx(np.max(np.abs(run.signals["w"][:-1])))
    assert paper.time_above_rated_speed_s > 0  # 1.6e-7 m^3/rad needs > 3000 r/min
    assert paper.peak_electrical_power_W >= paper.peak_mechanical_power_W
    small = run_energy(run, MotorParams(T_cont=0.01, T_peak=0.02, J=0.0))
    assert small.verdict == "exceeds ratings"
    assert any("RMS torque" in r and ">" in r for r in small.reasons)
    # the rotor inertia: speed steps of the held pump speed cost torque (load jump at 15 s)
    no_J = run_energy(run, MotorParams(J=0.0))
    assert paper.torque_peak_Nm > 10 * no_J.torque_peak_Nm


def test_window_balance(run):
    part = run_energy(run, window=(2.0, 12.0))
    assert part.window_s == (2.0, 12.0)
    assert abs(part.balance.relative_residual_hydraulic) < 0.01
    with pytest.raises(ParameterError, match=r"window = \(5\.0, 2\.0\)"):
        run_energy(run, window=(5.0, 2.0))


def test_pump_torque_quadrants():
    D, eta = 1.6e-7, 0.8
    dP = np.array([1e6, 1e6, -1e6, -1e6])
    w = np.array([100.0, -100.0, 100.0, -100.0])
    T = pump_torque(dP, w, D, eta)
    np.testing.assert_allclose(T, [0.2, 0.128, -0.128, -0.2], rtol=1e-14)
    # the mechanical loss (T - D dP) w is never negative
    grid_dP, grid_w = np.meshgrid(np.linspace(-2e6, 2e6, 21), np.linspace(-600, 600, 21))
    loss = (pump_torque(grid_dP, grid_w, D, eta) - D * grid_dP) * grid_w
    assert np.all(loss >= -1e-15)
    assert pump_torque(1e6, 0.0, D, eta) == pytest.approx(0.2)  # holding
    with pytest.raises(ParameterError, match=r"pump\.eta_mech = 1\.2"):
        pump_torque(1e6, 1.0, D, 1.2)


def test_motor_power_by_hand():
    m = MotorParams(k_t=0.5, R=2.0, B_v=1e-4, J=0.0)
    out = motor_power(1.0, 300.0, m)
    Tem = 1.0 + 1e-4 * 300.0
    assert out["T_em"] == pytest.approx(Tem)
    assert out["current"] == pytest.approx(Tem / 0.5)
    assert out["copper_W"] == pytest.approx((Tem / 0.5) ** 2 * 2.0)
    assert out["electrical_W"] == pytest.approx(Tem * 300.0 + (Tem / 0.5) ** 2 * 2.0)


def test_invalid_motor_and_pump_are_named():
    with pytest.raises(ParameterError, match=r"motor\.T_peak = 1\.0: must be >= motor\.T_cont"):
        MotorParams(T_peak=1.0)
    with pytest.raises(ParameterError, match=r"motor\.k_t = 0\.0"):
        MotorParams(k_t=0.0)
    with pytest.raises(ParameterError, match=r"motor\.kt: unknown key; did you mean 'k_t'\?"):
        motor_from_dict({"kt": 0.5})
    with pytest.raises(ParameterError, match=r"pump\.eta_mech = 0\.0"):
        PumpParams(eta_mech=0.0)
    for cls in (MotorParams, PumpParams):
        for f in dataclasses.fields(cls):
            assert f.metadata["unit"] and f.metadata["source"] and f"{f.name} :" in cls.__doc__


def _open_loop_into_the_stop(substeps=8, n=1500, speed=500.0):
    """The plant alone, pushed against the rod-end stop until the relief valves open.

    Integrated with the plant's own sample kernel (generated ``plant_step``); 8 sub-steps
    per sample: with the default 2 the kernel comes to rest in a spurious state on the stop
    (P1 - P2 = 20.54 MPa with the relief valves closed, x2 = 7.8e-4 m/s while x1 stands
    still; 8 or more sub-steps give the true 21.08 MPa).
    """
    from eha_analysis.simulation.results import RunResult

    cfg = Config()
    fn = generated.compiled()
    p, sv = param_vector(cfg.plant), scenario_vector(cfg.scenario)
    dt = cfg.simulation.dt
    w = speed * np.minimum(1.0, np.arange(n + 1) / 50.0)  # a 50 ms ramp, then held
    X = np.empty((5, n + 1))
    X[:, 0] = (0.28, 0.0, cfg.plant.P_s0, cfg.plant.P_s0, 0.0)
    extra = np.zeros(3)
    for k in range(n):
        X[:, k + 1] = fn.plant_step(X[:, k].copy(), w[k], extra, k * dt, dt, substeps, p, sv)
    signals = {nm: X[i] for i, nm in enumerate(("x1", "x2", "P1", "P2", "xc"))}
    signals["w"] = w
    return RunResult("open-loop", np.arange(n + 1) * dt, signals, cfg, None)


def test_balance_closes_with_end_stop_and_relief_valves():
    run = _open_loop_into_the_stop()
    assert run.signals["x1"].max() > run.config.plant.stroke  # on the stop
    b = run_energy(run).balance
    assert b.terms["relief_valves"] > 0.5 * b.pump_work_J  # most of the pump work goes there
    assert b.terms["end_stops"] > 0.0
    # measured 1.0e-5 (with the default 2 sub-steps: 0.68, the kernel rests in a spurious state)
    assert abs(b.relative_residual_hydraulic) < 0.01


def test_peak_torque_allows_for_the_sampled_limit():
    # with the torque limit in the loop the torque read at the samples' ends exceeds T_peak
    # a little (the limit holds at each sample's start); within 2 % it is no exceedance,
    # while the same torque from a run without the limit in the loop is one
    import eha_analysis as eha
    from eha_analysis.simulation import engine
    from eha_analysis.simulation.controllers import TorqueLimit
    from eha_analysis.simulation.energy import PEAK_TORQUE_TOLERANCE

    m = MotorParams()
    tl = TorqueLimit(T_peak=m.T_peak, J=m.J, B_v=m.B_v, eta_mech=0.9)
    from eha_analysis.analysis.depth import config_at_depth

    # C1-high at 1000 m: the motor reaches its peak torque at the load jump (measured 9.55 N m)
    run = engine.simulate(config_at_depth(eha.load(), 1000.0), "C1-high", w_max=m.w_max,
                          torque_limit=tl)
    en = run_energy(run, m)
    assert m.T_peak < en.torque_peak_Nm <= m.T_peak * (1 + PEAK_TORQUE_TOLERANCE)
    assert en.verdict == "within ratings" and "the torque limit is sampled" in en.reasons[1]
    bare = dataclasses.replace(run, meta={k: v for k, v in run.meta.items()
                                          if k != "torque_limit"})
    assert run_energy(bare, m).verdict == "exceeds ratings"
    assert run.motor_summary(m)["torque_peak_Nm"] == en.torque_peak_Nm
