"""The plant's sub-steps from its stiffness (simulation/stiffness.py).

RK4 is stable only while h lambda stays in its stability region; the sub-steps
per sample are chosen per run from the eigenvalues of the plant's Jacobian
(the sympy definition, printed and compiled) over the states a run can reach,
with finer sub-steps where an end stop is in contact or a relief valve is open.
"""

import dataclasses
import math
import time

import numpy as np
import pytest

from eha_analysis.core import generated, variables
from eha_analysis.core.params import Config
from eha_analysis.infra.errors import SimulationDiverged
from eha_analysis.simulation import closedloop, engine, stiffness
from eha_analysis.simulation.controllers import PIDGains
from eha_analysis.simulation.openloop import open_loop
from eha_analysis.simulation.plant import PlantModel

METRICS = ("e_max_m", "e_1_m_s", "e_s_m", "e_F_m")
PILOT = {"plant": {"G_v": 1e-8}}  # a pilot valve: V_2/(beta_e G_v) of 0.013 to 0.09 ms


def test_rk4_stability_limits():
    r = stiffness.rk4_radius(np.array([-1.0, -1j, 1j, 1.0, np.exp(1j * 0.75 * np.pi)]))
    assert r[0] == pytest.approx(stiffness.RK4_REAL_LIMIT, abs=1e-3)
    assert r[1] == r[2] == r[3] == pytest.approx(2 * math.sqrt(2))
    assert 2.5 < r[4] < 3.0
    # inside the limits RK4 does not amplify, just outside it does
    for lam, rad in zip((-1.0, np.exp(1j * 0.75 * np.pi)), (r[0], r[4])):
        assert abs(stiffness.rk4_growth(rad * lam)) <= 1.0
        assert abs(stiffness.rk4_growth(1.01 * rad * lam)) > 1.0


def _fd_jacobian(x, p, rod):
    fn = generated.compiled()
    u = np.zeros(4)
    J = np.empty((5, 5))
    for j in range(5):
        h = 1e-6 * max(abs(x[j]), 1e-3)
        xp, xm = x.copy(), x.copy()
        xp[j] += h
        xm[j] -= h
        J[:, j] = (np.array(fn.plant_rhs_mode(xp, u, p, rod))
                   - np.array(fn.plant_rhs_mode(xm, u, p, rod))) / (2 * h)
    return J


@pytest.mark.parametrize("state", [(0.1, 0.01, 6e6, 4.6e6, 1e-3),        # free motion
                                   (0.3001, 0.0, 2.0e7, 4.5e6, 0.0),     # on the rod-end stop
                                   (0.25, 0.0, 2.6e7, 4.5e6, 0.0),       # relief valve open
                                   (-1e-4, -0.01, 4.5e6, 3e6, 0.0)])     # on the head-end stop
def test_generated_jacobian_is_the_derivative_of_the_plant(state):
    p = variables.param_vector(Config().plant)
    x = np.array(state)
    for rod in (1.0, 0.0):
        J = generated.compiled().plant_jacobians(x[None, :], np.array([rod]), p)[0]
        np.testing.assert_allclose(J, _fd_jacobian(x, p, rod), rtol=1e-5, atol=1e-6)


def test_paper_preset_keeps_its_substeps():
    # the regression values (tests/reference_closedloop.json) stay bitwise: 2 sub-steps in
    # free motion; the valve at the rod end is the fastest mode (-3.9e3 1/s, h lambda = -1.96)
    st = stiffness.for_config(Config())
    assert (st.need, st.substeps) == (2, 2)
    assert st.free.eigenvalue.real == pytest.approx(-3916, rel=1e-3)
    assert st.h_lambda() <= stiffness.SAFETY * stiffness.RK4_REAL_LIMIT
    # the relief valves at the rod end, once open: beta_e G_relief (1/V_1 + 1/V_2)
    assert st.stiff.regime.startswith("relief") or "relief" in st.stiff.regime
    assert abs(st.stiff.eigenvalue) == pytest.approx(1.2485e4, rel=1e-3)
    assert st.substeps_stiff == 6
    # never fewer than configured
    assert stiffness.for_config(Config().with_overrides({"simulation": {"substeps": 9}})) \
        .substeps == 9


def test_pilot_valve_raises_the_substeps_and_the_estimate_is_cheap():
    cfg = Config().with_overrides({"plant": {"G_v": 1.234e-8}})  # not cached yet
    t0 = time.perf_counter()
    st = stiffness.for_config(cfg)
    first = time.perf_counter() - t0
    t0 = time.perf_counter()
    assert stiffness.for_config(cfg) is st
    again = time.perf_counter() - t0
    pp = cfg.plant
    lam = pp.beta_e * pp.G_v / pp.V2(pp.stroke)  # the valve, tied to the rod side at the end
    assert abs(st.free.eigenvalue) == pytest.approx(lam, rel=0.02)
    assert st.substeps == math.ceil(cfg.simulation.dt * abs(st.free.eigenvalue)
                                    / (stiffness.SAFETY * stiffness.RK4_REAL_LIMIT))
    assert st.h_lambda() <= stiffness.SAFETY * stiffness.RK4_REAL_LIMIT
    assert st.substeps_stiff >= st.substeps
    assert first < 0.05 and again < 0.005  # measured 2 ms and 0.3 ms


def test_end_stop_reaches_the_relief_pressure():
    # the pump pushes the piston onto the rod-end stop until the relief valves open: with a
    # fixed 2 sub-steps the integrator came to rest at 20.54 MPa with the relief valves shut
    # (h lambda = -6.2 for the open relief valves); the stiff regime's sub-steps reach the
    # 21.08 MPa of 8 and 40 fixed sub-steps
    cfg = Config()
    res = open_loop(cfg, 500.0, 10.0)
    assert res.diverged is None and res.contact["stop"].startswith("rod end")
    pm, dt = PlantModel.from_config(cfg), cfg.simulation.dt
    x0 = res.states[:, 0]

    def fixed(n, samples=len(res.time) - 1):
        x = x0
        for k in range(samples):
            x = pm.step(k * dt, x, 500.0, dt, n)
        return x

    final = res.states[:, -1]
    dP = final[2] - final[3]
    for n in (8, 40):
        ref = fixed(n)
        # measured: within 1e-7 Pa of 8 and 40 sub-steps, x2 = 1.8e-7 m/s
        assert dP == pytest.approx(ref[2] - ref[3], abs=1.0)  # Pa
        assert final[1] == pytest.approx(ref[1], abs=1e-9)  # m/s
    assert dP == pytest.approx(21.08e6, abs=0.01e6) and abs(final[1]) < 1e-6
    bad = fixed(2)
    assert bad[2] - bad[3] < 20.6e6 and abs(bad[1]) > 1e-4  # the false rest state


STIFF_SETS = {
    "pilot valve": {"G_v": 1e-8},
    "stiff oil": {"beta_e": 2.0e9},
    "small volumes": {"V_01": 3e-5, "V_02": 5.6e-4},
    "all three": {"beta_e": 1.8e9, "G_v": 5e-9, "V_01": 6e-5},
}


@pytest.mark.parametrize("name", list(STIFF_SETS))
def test_stiff_physical_plants_are_simulated_stably(name):
    # with the configured 2 sub-steps, "pilot valve" and "all three" diverged at 1.002 s
    # for every controller, "stiff oil" for C1-high, C4 and C5 at 12 to 15 s
    cfg = Config().with_overrides({"plant": STIFF_SETS[name]})
    st = stiffness.for_config(cfg)
    assert st.substeps > 2 and st.h_lambda() <= stiffness.SAFETY * stiffness.RK4_REAL_LIMIT
    for c in ("C1-high", "C2", "C4", "C5"):
        m = engine.run_metrics(engine.prepare(cfg, c))
        assert m["status"] == "ok", (c, m.get("reason"))
        assert all(math.isfinite(m[k]) for k in METRICS)


def test_pilot_valve_run_agrees_with_eight_times_the_substeps():
    # the stiff case: C2 with G_v = 1e-8 (36 sub-steps) against 288;
    # measured 5e-13 relative, against the 4.0e-5 benchmarks/accuracy.py states for the default
    cfg = Config().with_overrides(PILOT)
    st = stiffness.for_config(cfg)
    a = engine.run_metrics(engine.prepare(cfg, "C2"))
    fine = cfg.with_overrides({"simulation": {"substeps": 8 * st.substeps}})
    b = engine.run_metrics(engine.prepare(fine, "C2"))
    for k in METRICS:
        assert a[k] == pytest.approx(b[k], rel=4e-5), k


def test_engines_stay_bitwise_equal_with_automatic_substeps():
    # a stiff valve (36 sub-steps), and relief valves set so low that the loop opens them
    # (the samples in the stiff regime take 6 sub-steps, from direct inputs in both engines)
    for over, name in ((PILOT, "C2"), ({"plant": {"dP_relief": 5e4}}, "C4")):
        cfg = Config().with_overrides(over)
        a = closedloop.simulate(cfg, name, duration=3.0)
        b = engine.simulate(cfg, name, duration=3.0)
        for key in a.signals:
            np.testing.assert_array_equal(a.signals[key], b.signals[key], err_msg=key)
        assert a.meta["plant_substeps"] == b.meta["plant_substeps"]
    dP = b.signals["P1"] - b.signals["P2"]
    assert np.sum(np.abs(dP) > 5e4) > 50  # measured 136 samples with a relief valve open
    assert b.meta["plant_substeps"]["substeps_stiff"] == 6


def test_unstable_loop_is_told_apart_from_the_integrator():
    with pytest.raises(SimulationDiverged) as exc:
        engine.simulate(Config(), "C4", gains=PIDGains(kP=1e12), duration=1.5)
    msg = str(exc.value)
    assert msg.startswith("controller C4 diverged at t =")
    assert "the closed loop is unstable, not the integrator" in msg
    assert "2 RK4 sub-steps of 0.0005 s" in msg and "in sample 100" in msg


def test_too_stiff_plant_blames_the_integrator():
    # G_v = 1e-5: the valve needs 35707 sub-steps per sample, more than MAX_SUBSTEPS
    cfg = Config().with_overrides({"plant": {"G_v": 1e-5}})
    res = open_loop(cfg, 100.0, 1.0)
    msg = str(res.diverged)
    assert msg.startswith("open-loop run: the plant integrator diverged at t =")
    assert "more than the 10000 allowed" in msg and "G_v^+1.00" in msg


def _blind_estimate(pvec):
    # an estimate that sees no stiff mode at all (h_max = 1 s)
    m = stiffness.Mode(-1.0 + 0j, 1.0, "free motion", 0.0, 0.0, 0.0, True)
    return m, m


@pytest.mark.parametrize("patch, advice", [
    # SAFETY 20x RK4's limit keeps the configured 2 sub-steps: beyond the limit
    (("SAFETY", 20.0), "exceeds RK4's stability limit 3.5e-05 s"),
    # an estimate blind to the valve: the re-run of the failing sample with enough sub-steps
    # for the modes at its start (22) stays finite
    (("_modes", _blind_estimate), "with 22 sub-steps the same sample stays finite"),
])
def test_integrator_failure_is_named_alike_in_both_engines(monkeypatch, patch, advice):
    # the pilot valve with 2 sub-steps blows up at 1.002 s
    monkeypatch.setattr(stiffness, *patch)
    monkeypatch.setattr(stiffness, "_CACHE", {})
    cfg = Config().with_overrides(PILOT)
    errs = []
    for sim in (closedloop.simulate, engine.simulate):
        with pytest.raises(SimulationDiverged) as exc:
            sim(cfg, "C2", duration=1.5)
        errs.append(exc.value)
    a, b = errs
    assert (a.time, a.reason, a.where, a.state) == (b.time, b.reason, b.where, b.state)
    assert a.time == pytest.approx(1.002)
    assert str(a).startswith("controller C2: the plant integrator diverged at t = 1.0020 s")
    assert "the integrator failed, not the controller" in a.reason
    assert advice in a.reason and "--substeps" in a.reason


def test_case_carries_both_substep_counts():
    case = engine.prepare(Config().with_overrides(PILOT), "C2", duration=0.01)
    assert (case.substeps, case.substeps_stiff, case.substeps_configured) == (36, 40, 2)
    assert dataclasses.replace(case).substeps == 36


def test_a_non_finite_state_is_named_in_words():
    # the state where a run stopped may be non-finite: the message (printed by every command
    # and kept in study rows) says so in words, never 'nan' or 'inf' as if it were a number
    exc = SimulationDiverged(1.5, [0.1, float("nan"), float("inf"), -float("inf"), 2.0],
                             ("x1", "x2", "P1", "P2", "xc"), "non-finite state", "controller C2")
    text = str(exc)
    assert "x2=not a number" in text and "P1=+infinite" in text and "P2=-infinite" in text
    assert "x1=0.1" in text and "nan" not in text.lower().replace("not a number", "")
    assert math.isnan(exc.state[1])  # the numbers themselves stay as they were
