"""Theorem 1 (observer error bounds) and Theorem 2 (Lyapunov envelope) checks."""

import json
import math

import control as ct
import numpy as np
import pytest
from conftest import FULL
from scipy.linalg import expm

from eha_analysis.analysis import eso_error, theorem1, theorem2
from eha_analysis.core.params import Config
from eha_analysis.infra.errors import ParameterError
from eha_analysis.simulation.closedloop import simulate
from eha_analysis.simulation.controllers import paper_gains
from eha_analysis.simulation.observers import ESOGains, error_matrix, eso_step

#: gains covering real, (nearly) repeated and complex error poles
GAINS = [ESOGains(), ESOGains(10.8, 20.8, 0.01), ESOGains(5.0, 20.8, 0.005),
         ESOGains(2.0 * math.sqrt(20.8), 20.8, 0.005), ESOGains(1.0, 20.8, 0.005),
         ESOGains(30.0, 5.0, 0.02)]


@pytest.fixture(scope="module")
def paper_run():
    # 2 s of the paper scenario: observer start-up, motion start at 1 s (valve switching)
    return simulate(Config(), "C1-high", duration=2.0)


# ------------------------------------------------------------------ L1 norms
@pytest.mark.parametrize("g", GAINS,
                         ids=lambda g: f"a1={g.alpha1:.4g},a2={g.alpha2:g},e={g.eps1:g}")
@pytest.mark.parametrize("inp", ["g", "rho"])
def test_l1_norm_matches_numerical_integration(g, inp):
    # independent: h from integrating e' = A e, e(0) = b (DOP853, dense output), sign
    # changes located on a fine grid and refined by brentq, |h| integrated piecewise by
    # adaptive quadrature
    from scipy.integrate import solve_ivp
    from scipy.optimize import brentq

    A = error_matrix(g)
    b = eso_error.B_G if inp == "g" else eso_error.B_RHO
    T = 50.0 / abs(np.roots([1, g.l1, g.l2]).real).min()
    sol = solve_ivp(lambda t, e: A @ e, (0.0, T), b, method="DOP853", rtol=1e-13,
                    atol=1e-16 * max(1.0, g.l2), dense_output=True)

    def h(t):
        return float(sol.sol(t)[1])
    grid = np.linspace(0.0, T, 4001)
    hv = sol.sol(grid)[1]
    cuts = [brentq(h, grid[k], grid[k + 1], xtol=1e-15)
            for k in np.flatnonzero(hv[1:-1] * hv[2:] < 0) + 1]
    pts = [0.0] + cuts + [T]
    # between sign changes |integral of h| = integral of |h|; integrate the augmented
    # system (e, q' = e_x) piece by piece so every piece ends on a solver step
    state, num = np.r_[b, 0.0], 0.0
    Aug = np.zeros((3, 3))
    Aug[:2, :2], Aug[2, 1] = A, 1.0
    for a, c in zip(pts, pts[1:]):
        piece = solve_ivp(lambda t, z: Aug @ z, (a, c), np.r_[state[:2], 0.0], method="DOP853",
                          rtol=1e-13, atol=1e-18)
        state = piece.y[:, -1]
        num += abs(state[2])
    num += abs(eso_error._path(g, inp).tail(T))  # the tail beyond T (below 1e-20 here)
    assert eso_error.l1_norm_continuous(g, inp) == pytest.approx(num, rel=1e-9)
    # and a plain expm spot check of the closed-form impulse response
    t = 0.37 / abs(np.roots([1, g.l1, g.l2]).real).min()
    assert eso_error.impulse_response(g, t, inp) == pytest.approx((expm(A * t) @ b)[1], rel=1e-9,
                                                           abs=1e-12 * max(1.0, g.l2 * g.eps1))


@pytest.mark.parametrize("g", GAINS[:3], ids=["paper", "eps0.01", "complex"])
def test_impulse_response_matches_python_control(g):
    sys = eso_error.error_ss(g)
    t = np.linspace(0.0, 0.05, 2001)
    resp = ct.impulse_response(sys, T=t, input=1)  # input g
    ours = eso_error.impulse_response(g, t)
    pc = np.squeeze(np.asarray(resp.outputs))[1]
    np.testing.assert_allclose(ours, pc, rtol=1e-6, atol=1e-9)
    # trapezoid of |h| from python-control's samples agrees with the closed form
    assert np.trapezoid(np.abs(pc), t) == pytest.approx(eso_error.l1_norm_continuous(g), rel=2e-3)


@pytest.mark.parametrize("g", GAINS[:3], ids=["paper", "eps0.01", "complex"])
def test_discrete_l1_norm_and_dc_gain(g):
    dt = 1e-3
    sysd = eso_error.error_ss(g, dt)
    # DC gain of both the continuous and the Euler error system is alpha1 eps1/alpha2
    assert ct.dcgain(eso_error.error_ss(g))[1, 1] == pytest.approx(eso_error.theorem1_gain(g), rel=1e-12)
    assert ct.dcgain(sysd)[1, 1] == pytest.approx(eso_error.theorem1_gain(g), rel=1e-10)
    # independent: python-control's discrete impulse response (impulse of area 1 at k=0,
    # i.e. u[0] = 1/dt), summed over a long horizon
    n = 20000
    resp = ct.impulse_response(sysd, T=np.arange(n) * dt, input=1)
    y = np.squeeze(np.asarray(resp.outputs))[1] * dt
    assert np.sum(y) == pytest.approx(eso_error.theorem1_gain(g), rel=1e-8)
    assert eso_error.l1_norm_discrete(g, dt) == pytest.approx(np.sum(np.abs(y)), rel=1e-9)
    h = eso_error.discrete_impulse_response(g, dt, 50)
    np.testing.assert_allclose(h, y[:50], rtol=1e-9, atol=1e-18)


def test_paper_gains_numbers():
    g = ESOGains()
    assert eso_error.theorem1_gain(g) == pytest.approx(10.8 * 0.005 / 20.8)
    assert eso_error.l1_norm_continuous(g) == pytest.approx(eso_error.theorem1_gain(g), rel=1e-12)
    # the 1 kHz Euler observer: L1 2.55 % above the DC gain, rho path 1.625
    assert eso_error.l1_norm_discrete(g, 1e-3) / eso_error.theorem1_gain(g) == pytest.approx(1.0254976, rel=1e-6)
    assert eso_error.l1_norm_discrete(g, 1e-3, "rho") == pytest.approx(1.625, rel=1e-9)


# ------------------------------------------------------------------ validity of the formula
def test_continuous_verdict_flips_at_critical_damping():
    # theory: h > 0 for real poles (alpha1^2 >= 4 alpha2), h oscillates for complex poles
    for a2, eps in ((20.8, 0.005), (3.0, 0.02), (100.0, 0.001)):
        crit = 2.0 * math.sqrt(a2)
        above = eso_error.formula_validity(crit * (1 + 1e-6), a2, eps)
        below = eso_error.formula_validity(crit * (1 - 1e-6), a2, eps)
        assert above["continuous_valid"] and not below["continuous_valid"]
        assert above["l1_over_dc_continuous"] == pytest.approx(1.0, abs=1e-9)
        # just below critical damping the negative lobes are ~exp(-pi zeta/sqrt(1-zeta^2))
        # small (invisible at zeta = 1 - 1e-6); at zeta = 0.9 the excess is ~1e-3
        ratios = [eso_error.formula_validity(crit * z, a2, eps)["l1_over_dc_continuous"]
                  for z in (0.9, 0.7, 0.5, 0.2)]
        assert ratios[0] > 1.0 + 1e-4
        assert all(r2 > r1 for r1, r2 in zip(ratios, ratios[1:]))


def test_discrete_verdict_flips_at_dt_alpha1_over_eps1_equal_2():
    # theory: Euler poles lam = 1 + dt p; sign-preserving iff real and |lam_fast| <= lam_slow,
    # i.e. dt alpha1/eps1 <= 2 (with alpha1^2 >= 4 alpha2)
    dt, eps, a2 = 1e-3, 0.005, 20.8
    crit = 2.0 * eps / dt  # alpha1 = 10
    ok = eso_error.formula_validity(crit * (1 - 1e-4), a2, eps, dt)
    assert ok["discrete_valid"] and ok["continuous_valid"]
    assert ok["l1_over_dc_discrete"] == pytest.approx(1.0, abs=1e-9)
    # just above, the sign changes start late (at m with (|lam_fast|/lam_slow)^m > r2/r1)
    # where the terms are tiny, so the excess grows from 0 quickly with the distance
    excess = []
    for f in (1 + 1e-3, 1.02, 1.05, 1.08):
        bad = eso_error.formula_validity(crit * f, a2, eps, dt)
        assert not bad["discrete_valid"] and bad["continuous_valid"] and bad["discrete_stable"]
        excess.append(bad["l1_over_dc_discrete"] - 1.0)
    assert excess[0] >= -1e-12 and excess[1] > 1e-6 and excess[2] > 1e-3
    assert all(b > a for a, b in zip(excess, excess[1:]))
    paper = eso_error.formula_validity(10.8, 20.8, 0.005, dt)
    assert paper["continuous_valid"] and not paper["discrete_valid"] and paper["discrete_stable"]


def test_validity_map_agrees_with_pointwise_verdicts():
    a1 = np.array([3.0, 9.0, 10.5, 14.0, 30.0])
    a2 = np.array([5.0, 20.8, 60.0])
    vm = eso_error.validity_map(a1, a2, 0.005, 1e-3)
    for i, b in enumerate(a2):
        for j, a in enumerate(a1):
            v = eso_error.formula_validity(a, b, 0.005, 1e-3)
            code = (3 if not v["discrete_stable"] else 0 if v["discrete_valid"]
                    else 1 if v["continuous_valid"] else 2)
            assert vm["code"][i, j] == code, (a, b)
            if v["discrete_stable"]:
                assert vm["ratio_d"][i, j] == pytest.approx(v["l1_over_dc_discrete"], rel=1e-6)
                # the analytic discrete verdict is what the numbers say
                assert (v["l1_over_dc_discrete"] <= 1 + 1e-9) == v["discrete_valid"]


@pytest.mark.parametrize("bad", [dict(alpha1=0.0), dict(alpha1=-1.0), dict(eps1=0.0),
                                 dict(alpha2=-2.0)])
def test_invalid_gains_raise_parameter_error(bad):
    kw = {"alpha1": 10.8, "alpha2": 20.8, "eps1": 0.005, **bad}
    with pytest.raises(ParameterError, match=next(iter(bad))):
        eso_error.formula_validity(kw["alpha1"], kw["alpha2"], kw["eps1"], 1e-3)


# ------------------------------------------------------------------ constant-derivative disturbance
def _drive_eso(g, dt, n, slope, consistent):
    """ESO kernel on y' = R - x with R = 0, x = 1 + slope t; y exact or Euler-consistent."""
    xh, xe = 0.0, 1.0
    y = 0.0
    for k in range(n):
        t = k * dt
        xh, xe = eso_step(xh, xe, y, 0.0, g.l1, g.l2, dt)
        x = 1.0 + slope * t
        if consistent:
            y = y - dt * x
        else:  # exact integral of -(1 + slope t) over the sample
            y = -(t + dt) - 0.5 * slope * (t + dt) ** 2
    return (1.0 + slope * n * dt) - xe  # e_x = truth - estimate


def test_eso_kernel_ramp_converges_to_theorem1_value():
    g, slope = ESOGains(), 3.0  # g(t) = 3 (units of x per s)
    thm = eso_error.theorem1_gain(g) * slope
    # Euler-consistent measurement (no intra-sample residual): exactly alpha1 eps1 g/alpha2
    assert _drive_eso(g, 1e-3, 400, slope, True) == pytest.approx(thm, rel=1e-9)
    # exact continuous measurement: the Euler residual rho = -g dt/2 shifts it by -g dt/2
    # (19 % at 1 kHz for the paper gains) ...
    assert _drive_eso(g, 1e-3, 400, slope, False) == pytest.approx(thm - slope * 1e-3 / 2,
                                                                   rel=1e-9)
    # ... and at a fine step the theorem's value is reached within dt alpha2/(2 alpha1 eps1)
    dt = 1e-5
    tol = dt * g.alpha2 / (2 * g.alpha1 * g.eps1)  # 0.19 %
    e = _drive_eso(g, dt, 40000, slope, False)
    assert abs(e / thm - 1) <= tol * 1.0001


def ramp_config(rate=100.0, force=150.0):
    """Exact controller model, no leakage, piston held, constant load, d1 a ramp of ``rate`` N/s."""
    amp = 1e6
    return Config().with_overrides({
        "mismatch": {"beta_e_factor": 1.0, "B_m_factor": 1.0},
        "plant": {"C_i": 0.0, "C_e": 0.0, "C_p": 0.0},
        "scenario": {"trajectory": {"x_end": 0.05},
                     "load": {"amplitude": force, "rate": 1e3, "t_on": -10.0},
                     # amp sin(omega t) with omega t <= 6e-5: a ramp to 1e-9 relative
                     "d1": {"amplitude": amp, "omega": rate / amp, "t0": 0.0},
                     "d2": {"offset": 0.0, "amplitude": 0.0},
                     "shock": {"enabled": False}, "onset": {"time": 0.0}}})


def test_exact_model_load_ramp_converges_to_theorem1_value():
    cfg = ramp_config(rate=100.0)
    res = simulate(cfg, "C1-high", duration=0.6)
    g1 = 100.0 / cfg.plant.m_L  # N/(kg s)
    d = theorem1.truth_derivatives(res)
    late = d["time"] > 0.3
    assert np.allclose(d["g1"][late], g1, rtol=1e-6)
    e4 = res.estimation_errors()["e4"]  # truth - estimate, the paper's sign
    expected = eso_error.theorem1_gain(res.gains.observer) * g1
    # stated tolerance: 1e-5 relative after 0.3 s (~150 time constants of the slow pole;
    # what remains is the Euler residual of the piston's tiny motion)
    assert np.all(np.abs(e4[res.time > 0.3] / expected - 1) < 1e-5)
    assert e4[-1] / expected == pytest.approx(1.0, abs=1e-6)
    chk = theorem1.theorem1_check(res)
    load = chk.observers[0]
    assert load.M == pytest.approx(g1, rel=1e-6)
    # the sup over the whole run includes the start of the ramp at t = 0 (a step in g):
    # while the loop reacts, the Euler residual rho of x2 adds ~3 % (the g-driven part
    # stays within ||h_d||_1 M); all within the discrete bound
    assert expected < load.measured < 1.05 * expected
    assert load.measured_parts["g"] <= chk.gain_discrete * load.M
    assert load.holds["discrete"]


# ------------------------------------------------------------------ Theorem 1 on a run
def test_error_decomposition_reproduces_the_run(paper_run):
    ser = theorem1.observer_series(paper_run)
    err = paper_run.estimation_errors()
    np.testing.assert_array_equal(ser["load"].e_x, err["e4"])
    np.testing.assert_array_equal(ser["comp"].e_x, err["e5"])
    chk = theorem1.theorem1_check(paper_run)
    for o in chk.observers:
        for s in o.segments:
            scale = max(s.measured, 1e-300)
            # zero-input + g-driven + rho-driven = measured error, to round-off
            assert s.measured_parts["reconstruction_error"] <= 1e-9 * scale
            # the g-driven part respects the discrete L1 norm times M (rigorous)
            assert s.measured_parts["g"] <= chk.gain_discrete * s.M * (1 + 1e-9)


def test_theorem1_check_on_paper_run(paper_run):
    chk = theorem1.theorem1_check(paper_run)
    d = chk.to_dict()
    assert d["gain_theorem1"] == pytest.approx(10.8 * 0.005 / 20.8)
    assert d["formula_is_valid_bound"] and not d["formula_is_valid_bound_discrete"]
    names = [o["name"] for o in d["observers"]]
    assert names == ["load", "comp"]
    for o in d["observers"]:
        for key in ("M", "theorem1_bound", "rigorous_bound", "discrete_bound", "measured"):
            assert o[key] > 0
        assert o["discrete_bound"] >= o["rigorous_bound"] >= o["theorem1_bound"] * (1 - 1e-12)
        assert o["holds"]["discrete"]  # the rigorous bound of the implemented observer
    json.dumps(d)  # plain JSON


def test_load_jump_is_a_new_initial_condition():
    # load switched at 1 s while at 187 N: x4 drops by about 1.87 N/kg
    cfg = Config().with_overrides({"scenario": {"load": {"t_on": -2.0, "t_switch": 1.0},
                                                "onset": {"time": 0.0}}})
    res = simulate(cfg, "C1-high", duration=1.5)
    assert theorem1.input_jumps(res) == [(1.0, "load jump")]
    chk = theorem1.theorem1_check(res, settle=0.1)
    load = chk.observers[0]
    assert [s.start_s for s in load.segments] == [0.0, pytest.approx(1.1)]
    assert load.segments[0].end_s == pytest.approx(0.999)
    j = load.excluded[0]
    assert j["what"] == "load step" and j["t_jump_s"] == 1.0 and j["end_s"] == pytest.approx(1.1)
    F_before = 200.0 * (1 - math.exp(-0.1 * 3.0 ** 3))
    assert j["jump_in_truth"] == pytest.approx(-F_before / cfg.plant.m_L, rel=0.02)
    # the jump itself is excluded from M (sup|g| there is the jump over one sample)
    assert j["sup_g_excluded"] > 100 * load.M
    # zero-input decay of a ~1.9 N/kg error at the slow pole (~502 rad/s): ~10-20 ms
    assert 0.005 < j["transient_time_s"] < 0.03


@pytest.fixture(scope="module")
def fast_run_21s():
    """21 s of the paper scenario on the fast engine: the onset, the load step and the shock."""
    from eha_analysis.simulation.engine import simulate as fast

    return fast(Config(), "C1-high", duration=30.0 if FULL else 21.0)


def test_continuous_observer_of_a_ramp_converges_to_the_theorem1_value():
    """The continuous observer (exact hold-free response) driven by x = g t: e_x -> alpha1
    eps1 g/alpha2 exactly, whatever the fine step (the error system's DC gain)."""
    g = ESOGains()
    h = 1e-3 / theorem1.FINE_STEPS
    rate = 3.0
    t = np.arange(0.0, 0.2, h)
    x = (rate * t).reshape(-1, 1)
    x = np.hstack([x[:-1], x[1:]])  # rows of one interval: start and end values
    Phi, G, S = theorem1._hold_coefficients(g, h)
    ex, _ = theorem1._observe(x, 0.0, 0.0, Phi, G, S)
    assert ex[-1, -1] == pytest.approx(eso_error.theorem1_gain(g) * rate, rel=1e-9)
    # and the zero-input part from e0 decays with the continuous poles (-501.7, -1658.3 1/s)
    zi = theorem1._zero_input_fine(g, h, (0.0, 1.0), 400, 2)
    assert abs(zi[-1, -1]) < 1e-9 and zi[0, 0] == 1.0


def test_fine_truth_at_the_samples_is_the_run_s_truth(paper_run):
    fine = theorem1.fine_truth(paper_run)
    np.testing.assert_allclose(fine["load"][:, 0], paper_run.signals["x4"][:-1], rtol=1e-12,
                               atol=1e-12)
    np.testing.assert_allclose(fine["comp"][:, 0], paper_run.signals["x5"][:-1], rtol=1e-12,
                               atol=1e-9)


def test_halving_the_fine_observer_step_changes_its_error_by_under_1_percent(fast_run_21s):
    """The continuous observer stands for continuous time: in every segment between the event
    windows halving the fine step moves sup|e| by less than HALVING_TOL (1 %; measured
    1.4e-7 for the load observer, 2.3e-3 for the compensator observer)."""
    chk = theorem1.theorem1_check(fast_run_21s, split_held_input=False)
    for o in chk.observers:
        assert len(o.segments) == (3 if fast_run_21s.time[-1] > 20.2 else 2)
        for sg in o.segments:
            c = sg.continuous
            assert c["fine_steps"] == theorem1.FINE_STEPS
            assert 0.0 <= c["halving_change"] < theorem1.HALVING_TOL
        assert o.verdicts["theorem"]["halving_change"] < theorem1.HALVING_TOL


def test_theorem1_pairs_each_measurement_with_its_own_segment(fast_run_21s):
    """One event policy: the shock window is excluded like the jumps; each verdict names the
    segment its measurement and its bound come from; at the paper's gains the continuous
    load observer holds (its bound is reached, not exceeded: margin >= 1)."""
    chk = theorem1.theorem1_check(fast_run_21s, split_held_input=False)
    win = [(a, b, w) for a, b, w in chk.excluded]
    assert [w for *_, w in win] == ["disturbance onset", "load step", "shock"]
    shock = win[2]
    assert shock[0] == 20.0 and shock[1] == pytest.approx(20.0 + 0.05 + 0.1)
    for o in chk.observers:
        for sg in o.segments:  # no segment reaches into a window
            for a, b, _ in win:
                assert sg.end_s < a or sg.start_s >= b - 1e-9
        im = o.verdicts["implementation"]
        s = o.segments[im["segment"]]
        assert (im["measured"], im["bound"], im["measured_at_s"]) == (
            s.measured, s.theorem1_bound, s.measured_at_s)
        assert im["ratio"] == max(x.measured / x.theorem1_bound for x in o.segments)
        th = o.verdicts["theorem"]
        c = o.segments[th["segment"]].continuous
        assert (th["measured"], th["bound"]) == (c["measured"], c["bound"])
        assert s.window_start_s <= s.measured_at_s <= s.end_s
    load = chk.observers[0].verdicts["theorem"]
    assert load["holds"] and load["margin"] >= 1.0
    assert load["ratio"] > 0.99  # tight: x4' stays near its maximum long enough
    # the 1 kHz load observer exceeds the formula (a sampled-data effect) and stays within the
    # rigorous bound of the implemented error system
    assert chk.observers[0].verdicts["implementation"]["holds_rigorous"]


def test_euler_stability_limit_of_the_paper_gains():
    eu = eso_error.euler_limits(ESOGains(), 1e-3)
    # fast pole -1658.3 rad/s at eps1 = 5 ms: unstable below dt |p| eps1 / 2 = 4.146 ms
    assert eu["eps1_stable_min_s"] == pytest.approx(1e-3 * 1658.3 * 0.005 / 2, rel=1e-4)
    assert eu["stability_margin"] == pytest.approx(1.206, abs=1e-3)
    assert eu["eps1_sign_min_s"] == pytest.approx(1e-3 * 10.8 / 2)
    e = eu["eps1_stable_min_s"]
    assert eso_error.discrete_spectral_radius(ESOGains(10.8, 20.8, e * 1.001), 1e-3) < 1.0
    assert eso_error.discrete_spectral_radius(ESOGains(10.8, 20.8, e * 0.999), 1e-3) > 1.0
    # complex poles: the limit dt |c|^2 / (2 |Re c|) still marks the border
    g = ESOGains(3.0, 20.8, 0.005)
    lim = eso_error.euler_limits(g, 1e-3)["eps1_stable_min_s"]
    assert eso_error.discrete_spectral_radius(ESOGains(3.0, 20.8, lim * 1.001), 1e-3) < 1.0
    assert eso_error.discrete_spectral_radius(ESOGains(3.0, 20.8, lim * 0.999), 1e-3) > 1.0


def test_unstable_euler_observer_is_refused():
    g = ESOGains(10.8, 20.8, 0.001)
    assert eso_error.discrete_spectral_radius(g, 1e-3) > 1
    assert math.isinf(eso_error.l1_norm_discrete(g, 1e-3))


# ------------------------------------------------------------------ Theorem 2
def test_lyapunov_rate_and_envelope():
    g = paper_gains("C1-high")
    cm = Config().controller_model
    lam, eps = theorem2.lyapunov_rate(g, cm)
    assert lam == min(30.0, 1900.0 / 100.0 + 80.0, 200.0) == 30.0
    assert eps == pytest.approx(0.002)
    t = np.array([0.0, 1.0, 1e3])
    e = theorem2.envelope(t, 2.0, lam, eps)
    assert e[0] == 2.0 and e[-1] == pytest.approx(eps / (2 * lam))


def test_theorem2_check_on_paper_run(paper_run):
    terms = theorem2.lyapunov_terms(paper_run)
    assert terms["z1"] == pytest.approx(paper_run.z1, abs=1e-15)
    res = theorem2.theorem2_check(paper_run)
    d = res.to_dict()
    for key in ("lambda", "eps", "max_violation", "holds"):
        assert key in d
    # V3 is dominated by z3 in N; the envelope's floor eps/(2 lambda) is 3.3e-5
    assert not d["holds"] and d["max_violation"] > 0
    assert d["max_violation"] == pytest.approx(np.max(res.V3 - res.env))
    assert 0 < d["violated_fraction"] <= 1
    # the verdict hinges on the units: with z3/m_L (m/s^2) instead of z3 (N) the envelope
    # holds on this stretch outside the onset of the disturbances at 1 s (Delta d~_2 steps
    # to 941 N/s there; no load jump, no shock)
    alt = d["z3_over_mL"]
    assert alt["z3_scale"] == pytest.approx(0.01)
    assert alt["max_violation_outside_events"] <= 0.0 < d["max_violation_outside_events"]
    assert d["events"] == [{"start_s": 1.0, "end_s": pytest.approx(1.1),
                            "what": "disturbance onset"}]
    json.dumps(d, allow_nan=False)


def test_robust_terms_guarantee_eps_delta_squared_not_eps():
    """-z^2/(4 eps) + z D <= eps D^2 for every z, with equality at z = 2 eps D: eq. (18)'s
    bound eps holds only for |D| <= 1."""
    rng = np.random.default_rng(3)
    eps, D = 0.001, rng.normal(0, 200, 200)
    z = rng.normal(0, 1, (200, 50)) * np.abs(D)[:, None]
    lhs = -z ** 2 / (4 * eps) + z * D[:, None]
    assert np.all(lhs <= eps * D[:, None] ** 2 * (1 + 1e-12))
    zs = 2 * eps * D
    assert np.allclose(-zs ** 2 / (4 * eps) + zs * D, eps * D ** 2)
    assert np.any(eps * D ** 2 > eps)  # so (18) as printed fails for |D| > 1


def test_theorem2_residuals_and_well_posed_envelope(paper_run):
    """The load channel's measured residual is -e4 (to the sampling), and the envelope with
    the eps the robust terms guarantee holds outside the event windows in both units."""
    res = theorem2.theorem2_check(paper_run)
    r = theorem2.residuals(paper_run, res.z)
    e4 = paper_run.estimation_errors()["e4"]
    e4m = 0.5 * (e4[1:] + e4[:-1])
    from eha_analysis.analysis import events

    out = ~events.inside(paper_run.config, r["time"])
    assert np.corrcoef(r["D2"][out], -e4m[out])[0, 1] > 0.98
    assert np.max(np.abs(r["D2"][out] + e4m[out])) < 0.1 * np.max(np.abs(e4m[out]))
    wp = res.well_posed
    g = paper_run.gains
    for key, scale in (("as_printed", 1.0), ("z3_over_mL", 0.01)):
        w = wp[key]
        assert w["eps_eff"] == pytest.approx(g.eps2 * 100.0 * w["sup_D2"] ** 2
                                             + scale ** 2 * g.eps3 * w["sup_D3"] ** 2)
        assert w["holds"] and w["violated_fraction_outside_events"] == 0.0
    assert wp["as_printed"]["eps_eff_over_eps"] > 100 * wp["z3_over_mL"]["eps_eff_over_eps"]


def test_theorem2_events_and_restart():
    cfg = Config().with_overrides({"scenario": {"load": {"t_on": -2.0, "t_switch": 1.0},
                                                "shock": {"time": 1.3}, "onset": {"time": 0.0}}})
    res = simulate(cfg, "C1-high", duration=1.6)
    d = theorem2.theorem2_check(res, settle=0.1).to_dict()
    assert [e["what"] for e in d["events"]] == ["load step", "shock"]
    assert d["events"][1]["end_s"] == pytest.approx(1.3 + 0.05 + 0.1)
    assert d["restart_after_jump"]["t_s"] == pytest.approx(1.1)
    assert d["max_violation_outside_events"] <= d["max_violation"]


# ------------------------------------------------------------------ CLI
@pytest.fixture
def cli_run(capsys, monkeypatch):
    """The CLI's main() with only this module's commands (independent of other modules)."""
    from eha_analysis import cli

    monkeypatch.setattr(cli, "COMMAND_MODULES", ["eha_analysis.cli.theorems"])

    def run(*argv):
        try:
            code = cli.main([str(a) for a in argv])
        except SystemExit as exc:  # argparse errors
            code = exc.code
        out, err = capsys.readouterr()
        return code, out, err

    return run


def test_commands_are_registered():
    from eha_analysis import cli

    assert "eha_analysis.cli.theorems" in cli.COMMAND_MODULES


def test_theorem1_json_keys_and_figures(cli_run, tmp_path):
    code, out, err = cli_run("theorem1", "--duration", "1.2", "--json", "--out", tmp_path)
    assert code == 0, err
    d = json.loads(out)
    assert d["gain_theorem1"] == pytest.approx(10.8 * 0.005 / 20.8)
    assert d["gain_rigorous"] == pytest.approx(d["gain_theorem1"])
    assert d["formula_is_valid_bound"] is True
    for o in d["observers"]:
        assert {"name", "M", "theorem1_bound", "rigorous_bound", "discrete_bound", "measured",
                "holds", "verdicts", "segments", "excluded"} <= set(o)
        assert {"theorem", "implementation"} <= set(o["verdicts"])
        for sg in o["segments"]:
            # per segment: both measurements, where each maximum is, and the segment's bound
            assert {"measured", "measured_at_s", "theorem1_bound", "M"} <= set(sg)
            assert {"measured", "measured_at_s", "bound", "M", "holds",
                    "halving_change"} <= set(sg["continuous"])
            assert sg["start_s"] <= sg["measured_at_s"] <= sg["end_s"]
    assert d["euler_limits"]["stability_margin"] == pytest.approx(1.206, abs=1e-3)
    assert "event_policy" in d
    for stem in ("theorem1_errors", "theorem1_gain_study"):
        for ext in ("svg", "png"):
            assert (tmp_path / f"{stem}.{ext}").stat().st_size > 1000
    assert json.loads((tmp_path / "theorem1.json").read_text())["gain_theorem1"] == \
        d["gain_theorem1"]


def test_theorem1_gain_override_changes_verdict(cli_run):
    code, out, err = cli_run("theorem1", "--alpha1", "5", "--duration", "1.2", "--json")
    assert code == 0, err
    d = json.loads(out)
    assert d["gains"]["alpha1"] == 5.0 and d["formula_is_valid_bound"] is False
    assert d["gain_rigorous"] > d["gain_theorem1"]


def test_theorem2_json_keys(cli_run, tmp_path):
    code, out, err = cli_run("theorem2", "--duration", "1.2", "--json", "--out", tmp_path)
    assert code == 0, err
    d = json.loads(out)
    assert d["lambda"] == 30.0 and d["eps"] == pytest.approx(0.002)
    assert isinstance(d["holds"], bool) and d["max_violation"] > 0
    assert (tmp_path / "theorem2_lyapunov.svg").exists()


@pytest.mark.parametrize("args, field", [
    (("--alpha1", "0"), "observer.alpha1"),
    (("--alpha1", "-1"), "observer.alpha1"),
    (("--eps", "0"), "observer.eps1"),
    (("--eps", "-0.005"), "observer.eps1"),
])
def test_theorem1_bad_gains_exit_2_with_one_line(cli_run, args, field):
    code, out, err = cli_run("theorem1", *args, "--duration", "0.5")
    assert code == 2 and out == ""
    assert err.startswith("error: ") and err.count("\n") == 1 and field in err


def test_theorem1_analytic_verdict_without_a_run(cli_run):
    # the 1 kHz forward-Euler observer is unstable at these gains (spectral radius 1.11), but
    # the continuous-time answers are well defined: printed, the run and discrete bound skipped
    code, out, err = cli_run("theorem1", "--alpha1", "3", "--alpha2", "20.8", "--eps", "0.005",
                             "--json")
    assert code == 0 and err == ""
    d = json.loads(out)
    g = ESOGains(3.0, 20.8, 0.005)
    assert d["status"] == "analytic only"
    assert d["gain_theorem1"] == pytest.approx(3 * 0.005 / 20.8, rel=1e-12)
    assert d["gain_rigorous"] == pytest.approx(eso_error.l1_norm_continuous(g), rel=1e-12)
    assert d["formula_is_valid_bound"] is False  # alpha1^2 = 9 < 4 alpha2 = 83.2
    assert d["discrete_spectral_radius"] == pytest.approx(eso_error.discrete_spectral_radius(g, 1e-3))
    assert "unstable" in d["skipped"]["run"] and "unstable" in d["skipped"]["discrete_bound"]
    code, out, _ = cli_run("theorem1", "--alpha1", "3", "--alpha2", "20.8", "--eps", "0.005")
    assert code == 0 and "skipped: the run and the discrete bound" in out


def test_theorem_commands_reject_controllers_without_eso(cli_run):
    code, _, err = cli_run("theorem2", "--controller", "C4")
    assert code == 2 and "invalid choice" in err


def test_gain_study_colour_scale_spans_the_ratios():
    """The measured / Theorem 1 ratios span decades: the log colour scale covers them all, so
    that 4.2 and 5177 do not share the saturated end of the scale."""
    import types

    from matplotlib.collections import PathCollection

    from eha_analysis.figures.theorems import gain_study_figure
    from eha_analysis.infra.plotting import check_figure

    pts = [{"eps1": 0.005, "alpha1": 10.8, "alpha2": 20.8, "ran": True, "loop_ok": True,
            "load": {"ratio_theorem1": 0.05}, "comp": {"ratio_theorem1": 5177.0}},
           {"eps1": 0.005, "alpha1": 15.0, "alpha2": 30.0, "ran": True, "loop_ok": True,
            "load": {"ratio_theorem1": 4.2}, "comp": {"ratio_theorem1": 1.02}}]
    fig = gain_study_figure(types.SimpleNamespace(eps1s=(0.005,), points=pts), 1e-3)
    assert check_figure(fig) == []
    norms = {(c.norm.vmin, c.norm.vmax) for ax in fig.axes for c in ax.collections
             if isinstance(c, PathCollection)}
    assert norms == {(0.05, 5177.0)}
    norm = next(c.norm for ax in fig.axes for c in ax.collections
                if isinstance(c, PathCollection))
    assert norm(4.2) < 0.6 < norm(1000.0)  # distinct colours
