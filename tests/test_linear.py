"""Linear analysis: symbolic linearization vs python-control and simulation, loops, observers."""

import json
import math
import warnings

import control as ct
import numpy as np
import pytest

from eha_analysis.analysis import linear, linear_checks, margins
from eha_analysis.analysis import observer_study as so
from eha_analysis.core.params import Config
from eha_analysis.simulation.observers import ESOGains, discrete_error_matrix

# loaded rest points on which the pressure-operated valve stays on the linearized branch
LOADED = [("extend", 150.0, 0.15), ("retract", -80.0, 0.05), ("extend", 200.0, 0.25)]


def alpha_indep(pp, x1):
    """alpha(x1) written from the plant fields (independent of the sympy model)."""
    return pp.beta_e * (pp.A_1 ** 2 / pp.V1(x1) + pp.A_2 ** 2 / pp.V2(x1))


def beta_indep(pp, x1):
    return pp.beta_e * (pp.A_1 / pp.V1(x1) + pp.A_2 / pp.V2(x1))


# ----------------------------------------------------------------------------- symbolic vs numeric


@pytest.mark.parametrize("direction, force, x1", LOADED)
def test_symbolic_jacobians_match_control_linearize(cfg, direction, force, x1):
    # control.linearize of the plant block with pressures in MPa (its fixed 1e-6 step is
    # then 1 Pa); compared in the same scaled coordinates.
    lm = linear.linearize(cfg, x1, direction, "full", force)
    assert lm.op.valve_rule == "agrees"
    sym = lm.ss(scaled=True)
    num = linear_checks.numeric_linearization(cfg, x1, direction, force)
    rtol = 1e-6
    for name, a, b in (("A", sym.A, num.A), ("B", sym.B, num.B), ("C", sym.C, num.C),
                       ("D", sym.D, num.D)):
        # per row: rtol relative, plus an absolute floor of 1e-9 of the row's largest entry
        atol = 1e-9 * np.max(np.abs(a), axis=1, keepdims=True)
        bad = np.abs(a - b) > rtol * np.abs(a) + atol
        assert not bad.any(), f"{name}: symbolic {a[bad]} vs numeric {b[bad]}"
    # the Jacobian is not trivially small: hydraulic coupling entries of order 1e3 1/s
    assert abs(sym.A[2, 1]) > 1e3 and abs(sym.A[1, 2]) > 1.0


def test_branch_substitution_leaves_no_valve_symbol():
    from eha_analysis.core import model

    for rod in (True, False):
        A, B, C, D = linear.full_jacobians(rod)
        assert not A.has(model.SYM["valve_by_pressure"])
    # the two branches differ (which chamber the compensator shunts)
    a_ext = linear.linearize(Config(), 0.15, "extend", "full").A
    a_ret = linear.linearize(Config(), 0.15, "retract", "full").A
    assert abs(a_ext[3, 3]) > 100 * abs(a_ret[3, 3])  # P2 tied: fast P2 -> compensator pole


@pytest.mark.parametrize("x1", [0.0, 0.05, 0.15, 0.3])
def test_control_model_tf_has_integrator_and_hydraulic_pair(cfg, x1):
    pp = cfg.plant
    sm = linear.linearize(cfg, x1, "extend", "control").summary("w", "x1")
    a = alpha_indep(pp, x1)
    expected = np.roots([pp.m_L, pp.B_m, a])
    poles = np.array(sm.poles)
    assert np.sum(np.abs(poles) < 1e-9) == 1  # exactly one integrator
    hyd = poles[np.abs(poles) > 1e-9]
    assert np.allclose(np.sort_complex(hyd), np.sort_complex(expected), rtol=1e-10)
    assert sm.zeros == []
    # G = beta D_p / (s (m s^2 + B s + alpha)): num/den with den monic
    assert sm.den == pytest.approx([1.0, pp.B_m / pp.m_L, a / pp.m_L, 0.0], rel=1e-10,
                                   abs=1e-12)
    assert sm.num == pytest.approx([beta_indep(pp, x1) * pp.D_p / pp.m_L], rel=1e-10)
    assert sm.natural_frequency_rad_s == pytest.approx(math.sqrt(a / pp.m_L), rel=1e-10)
    assert sm.damping == pytest.approx(pp.B_m / (2 * math.sqrt(a * pp.m_L)), rel=1e-10)
    assert sm.velocity_gain == pytest.approx(beta_indep(pp, x1) * pp.D_p / a, rel=1e-10)


def test_closed_form_sympy_objects_agree_with_numbers(cfg):
    import sympy as sp

    cf = linear.closed_form()
    tex = cf.latex()
    assert "V_{1}" in tex["stiffness"] and "\\beta_{e}" in tex["stiffness"]
    x1 = 0.12
    ev = cf.evaluate(cfg.plant, x1)
    assert ev["stiffness"] == pytest.approx(alpha_indep(cfg.plant, x1), rel=1e-12)
    lm = linear.linearize(cfg, x1, "extend", "control")
    params = linear.model.param_subs(cfg.plant)
    for expr, (i, o) in ((cf.tf_w_x1, ("w", "x1")), (cf.tf_w_x3, ("w", "x3")),
                         (cf.tf_F_x1, ("F", "x1"))):
        val = complex(sp.N(expr.subs(linear.volume_subs(x1)).subs(params).subs(cf.s, 137.0j)))
        assert val == pytest.approx(lm.response(i, o, 137.0)[0], rel=1e-9)
    # gamma's branch coefficients are opposite in sign; the retract one scales with A1/V1
    assert ev["gamma_coefficient_extend"] > 0 > ev["gamma_coefficient_retract"]


def test_full_model_speed_follows_the_untied_chamber(cfg):
    pp = cfg.plant
    ext = linear.linearize(cfg, 0.15, "extend", "full", 150.0).summary()
    ret = linear.linearize(cfg, 0.15, "retract", "full", -80.0).summary()
    # the soft compensator shunts the tied chamber: v = D_p w / A of the other one
    assert ext.velocity_gain == pytest.approx(pp.D_p / pp.A_1, rel=1e-3)
    assert ret.velocity_gain == pytest.approx(pp.D_p / pp.A_2, rel=1e-3)
    # and the hydraulic mode is softer and better damped than eq. (6)'s at mid-stroke
    ctl = linear.linearize(cfg, 0.15, "extend", "control").summary()
    assert ext.natural_frequency_rad_s < 0.85 * ctl.natural_frequency_rad_s
    assert ext.damping > 3 * ctl.damping


def test_tf_object_matches_state_space(cfg):
    lm = linear.linearize(cfg, 0.2, "extend", "full", 150.0)
    G = lm.tf("w", "x1")
    for w in (5.0, 300.0, 2000.0):
        assert complex(G(1j * w)) == pytest.approx(lm.response("w", "x1", w)[0], rel=1e-6)


# ----------------------------------------------------------------------------- vs simulation


@pytest.mark.parametrize("direction, force", [("extend", 150.0), ("retract", -80.0)])
def test_bode_points_match_sine_simulation_of_nonlinear_plant(cfg, direction, force):
    # the 1 kHz RK4 block with held (ZOH) w, against the ZOH discretisation of the linear
    # model; measured: gain within 4e-5, phase within 0.002 deg
    for omega in (30.0, 150.0, 300.0, 600.0, 1200.0):
        r = linear_checks.sine_check(cfg, 0.15, omega, force=force, direction=direction,
                              block="discrete")
        # the valve never switches: the held pressure difference is not used up
        held = abs(force / cfg.plant.A_1 if force > 0 else force / cfg.plant.A_2)
        assert r.max_dP_Pa < 0.5 * held
        assert abs(r.gain_error) < 3e-4, (omega, r)
        assert abs(r.phase_error_deg) < 0.02, (omega, r)


def test_bode_point_matches_continuous_block_sine(cfg):
    # the continuous python-control block (RK45, w interpolated on a 0.2 ms grid)
    r = linear_checks.sine_check(cfg, 0.15, 150.0, force=150.0, block="continuous")
    assert abs(r.gain_error) < 3e-4 and abs(r.phase_error_deg) < 0.02


@pytest.mark.parametrize("direction, force", [("extend", 150.0), ("retract", -80.0)])
def test_low_frequency_gain_matches_step_simulation(cfg, direction, force):
    r = linear_checks.velocity_step_check(cfg, 0.15, force=force, direction=direction)
    # leakage creep of the loaded rest point removed by a w = 0 twin run
    assert r["speed_sim"] == pytest.approx(r["speed_lin"], rel=2e-4)
    assert r["speed_lin"] == pytest.approx(r["velocity_gain_lin"] * r["dw"], rel=1e-4)


def test_sine_check_refuses_a_point_on_the_valve_switching_surface(cfg):
    from eha_analysis.infra.errors import ParameterError

    with pytest.raises(ParameterError, match="switching surface"):
        linear_checks.sine_check(cfg, 0.15, 100.0, force=0.0)


# ----------------------------------------------------------------------------- loops


@pytest.mark.parametrize("controller, x1", [("C1-high", 0.15), ("C2", 0.05), ("C4", 0.15)])
def test_linear_loop_poles_match_linearized_nonlinear_loop(cfg, controller, x1):
    from eha_analysis.simulation import closedloop
    from eha_analysis.simulation.controllers import paper_gains

    force = 200.0
    res = margins.loop_analysis(cfg, controller, x1, force=force)
    q = linear_checks.quiet_config(cfg).with_overrides(
        {"scenario": {"load": {"amplitude": force, "rate": 1e3, "t_on": -10.0},
                      "trajectory": {"x_start": x1}, "onset": {"time": 0.0}}})
    g = paper_gains(controller)
    loop = closedloop.build_loop(q, g, name=controller)
    X0 = closedloop.initial_loop_state(q, loop, g)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        lin = ct.linearize(loop, X0, np.zeros(loop.ninputs), t=0.0)
    ev = np.linalg.eigvals(lin.A)
    # the nonlinear loop's pressures are in Pa, so its 1e-6 step costs ~1e-3 in the poles
    for z in res.closed_loop_poles:
        assert np.min(np.abs(ev - z)) < 1e-2, (z, np.sort_complex(ev))
    assert res.stable


def test_pid_loop_margins_match_hand_calculation(cfg):
    pp = cfg.plant
    r = margins.loop_analysis(cfg, "C4", 0.15)
    wc = 1e4 * pp.D_p / pp.A_1  # kP * speed gain: L ~ kP (D_p/A_1)/s near crossover
    assert r.gain_crossover_rad_s == pytest.approx(wc, rel=2e-3)
    # 90 deg of the integrator, minus the PI zero at ki/kP, minus half a sample (ZOH)
    pm = 90 - math.degrees(math.atan(100 / 1e4 / wc)) - math.degrees(wc * cfg.simulation.dt / 2)
    assert r.phase_margin_deg == pytest.approx(pm, abs=0.05)
    assert r.delay_margin_s == pytest.approx(
        math.radians(r.phase_margin_deg) / r.gain_crossover_rad_s, rel=1e-9)


def test_sensitivities_add_up_and_c1_loop_is_stable(cfg):
    r = margins.loop_analysis(cfg, "C1-high", 0.15)
    w = np.array([1.0, 100.0, 1000.0, 3000.0])
    S, T = linear.frequency_response(r.S, w), linear.frequency_response(r.T, w)
    assert np.allclose(S + T, 1.0, atol=1e-9)
    assert r.stable and 1.0 < r.Ms < 10.0
    assert 1.0 < r.gain_margin_upper < 3.0  # measured 1.50: the ESO near Nyquist limits it
    d = r.to_dict()
    json.dumps(d)  # plain numbers


def test_vectorized_frd_eval_gives_python_controls_values_to_the_bit(cfg):
    # the loop margins evaluate python-control's smoothed FRD with one splev per call
    # (margins._vectorized_frd_eval); its values and the margins are python-control's own
    omega = np.logspace(-2, math.log10(3000.0), 400)
    z = np.exp(1j * omega * 1e-3)
    fr = ct.frd(ct.frd((0.3 * z + 0.1) / (z * z - 1.2 * z + 0.5), omega, dt=1e-3),
                smooth=True)
    probe = np.concatenate([omega[::7], [0.37, 12.5, 999.0], omega[::-5]])
    per_point, original = fr.eval(probe), ct.frdata.FRD.eval
    with margins._vectorized_frd_eval():
        vec = fr.eval(probe)
        scalar = fr(1j * 0.37)
    assert np.array_equal(vec, per_point)
    assert scalar == per_point[len(omega[::7])]
    assert ct.frdata.FRD.eval is original  # restored after the block
    fast = margins.loop_analysis(cfg, "C1-high", 0.15).to_dict()
    with pytest.MonkeyPatch.context() as mp:  # python-control's per-point eval throughout
        import contextlib

        mp.setattr(margins, "_vectorized_frd_eval", contextlib.nullcontext)
        slow = margins.loop_analysis(cfg, "C1-high", 0.15).to_dict()
    assert json.dumps(fast, sort_keys=True, default=str) == \
        json.dumps(slow, sort_keys=True, default=str)


# ----------------------------------------------------------------------------- observers


@pytest.mark.parametrize("a1, a2, eps", [(10.8, 20.8, 0.005), (3.0, 20.0, 0.01),
                                         (10.8, 20.8, 0.004), (1.0, 0.1, 0.02)])
def test_observer_poles_match_closed_form_and_implemented_update(a1, a2, eps):
    dt = 1e-3
    r = so.observer_poles(a1, a2, eps, dt)
    l1, l2 = a1 / eps, a2 / eps ** 2
    disc = complex(l1 ** 2 - 4 * l2) ** 0.5
    roots = sorted([(-l1 + disc) / 2, (-l1 - disc) / 2], key=lambda c: (abs(c), c.imag))
    assert np.allclose(r.poles, roots, rtol=1e-12)
    assert np.allclose(r.closed_form_poles, roots, rtol=1e-12)
    ev = sorted(np.linalg.eigvals(discrete_error_matrix(ESOGains(a1, a2, eps), dt)),
                key=lambda c: (abs(c), c.imag))
    assert np.allclose(r.discrete_poles, ev, rtol=1e-12, atol=1e-15)
    # forward Euler maps s to z = 1 + dt s
    assert np.allclose(sorted(1 + dt * np.array(r.poles), key=abs), r.discrete_poles,
                       rtol=1e-12, atol=1e-15)
    assert r.stable_discrete == (max(abs(z) for z in ev) < 1)
    assert r.stable_discrete == bool(so.discrete_stable_region(l1 * dt, l2 * dt * dt))


def test_paper_gains_poles_and_forward_euler_limit():
    r = so.observer_poles()
    assert [p.real for p in r.poles] == pytest.approx([-501.7267, -1658.2733], abs=1e-3)
    assert [z.real for z in r.discrete_poles] == pytest.approx([0.49827, -0.65827], abs=1e-5)
    assert r.stable_discrete
    # eps1 = 4 ms is still Hurwitz in continuous time but unstable as implemented at 1 kHz
    r4 = so.observer_poles(eps1=0.004)
    assert r4.stable_continuous and not r4.stable_discrete and r4.max_abs_z > 1.05


def test_jury_region_agrees_with_eigenvalues():
    rng = np.random.default_rng(1)
    a = rng.uniform(0, 4.5, 2000)
    b = rng.uniform(0, 2.5, 2000)
    for ai, bi in zip(a, b):
        M = np.eye(2) + np.array([[-ai, -1.0], [bi, 0.0]])  # dt = 1 in scaled units
        inside = max(abs(np.linalg.eigvals(M))) < 1
        assert bool(so.discrete_stable_region(ai, bi)) == inside


def test_observer_bandwidth_and_noise_gain_definitions():
    g = ESOGains()
    dt = 1e-3
    r = so.observer_poles(dt=dt)
    H = g.l2 / ((1j * r.bandwidth_rad_s) ** 2 + g.l1 * 1j * r.bandwidth_rad_s + g.l2)
    assert abs(H) == pytest.approx(1 / math.sqrt(2), rel=1e-9)
    A, B, C = so._discrete_ext_system(g, dt)
    zb = np.exp(1j * r.bandwidth_discrete_rad_s * dt)
    Hd = (C @ np.linalg.solve(zb * np.eye(2) - A, B))[0, 0]
    assert abs(Hd) == pytest.approx(1 / math.sqrt(2), rel=1e-3)
    # noise: simulate the implemented update with unit white measurement noise
    rng = np.random.default_rng(0)
    n = 60_000
    v = rng.standard_normal(n)
    M = discrete_error_matrix(g, dt)
    Bv = np.array([dt * g.l1, -dt * g.l2])
    sysd = ct.ss(M, Bv[:, None], np.eye(2), np.zeros((2, 1)), dt)
    y = np.asarray(ct.forced_response(sysd, np.arange(n) * dt, v).outputs)
    assert np.std(y[1, 1000:]) == pytest.approx(r.noise_gain_ext, rel=0.02)
    assert np.std(y[0, 1000:]) == pytest.approx(r.noise_gain_state, rel=0.02)


def test_observer_rejects_non_positive_gains():
    from eha_analysis.infra.errors import ParameterError

    with pytest.raises(ParameterError, match="--eps"):
        so.observer_poles(eps1=0.0)
    with pytest.raises(ParameterError, match="--alpha2"):
        so.observer_poles(alpha2=-1.0)


# ----------------------------------------------------------------------------- CLI


def test_cli_linearize_json(run_cli, cfg):
    code, out, err = run_cli("linearize", "--position", "0.15", "--json")
    assert code == 0, err
    d = json.loads(out)
    for key in ("num", "den", "poles", "zeros", "gain", "natural_frequency_rad_s", "damping"):
        assert key in d
    a = alpha_indep(cfg.plant, 0.15)
    assert d["den"][0] == 1.0 and d["den"][-1] == 0.0
    assert d["natural_frequency_rad_s"] == pytest.approx(math.sqrt(a / cfg.plant.m_L), rel=1e-9)
    assert [0.0, 0.0] in d["poles"]  # complex numbers as [re, im]
    assert d["gain"] == pytest.approx(d["num"][0])


def test_cli_linearize_full_retract_with_figures(run_cli, tmp_path):
    code, out, err = run_cli("linearize", "--position", "0.1", "--direction", "retract",
                             "--model", "full", "--force", "-80", "--json", "--out", tmp_path)
    assert code == 0, err
    d = json.loads(out)
    assert d["valve_rule"] == "agrees" and d["valve_branch"] == "head side"
    assert len(d["poles"]) == 5 and 150 < d["natural_frequency_rad_s"] < 400
    for stem in ("bode_w_x1", "bode_w_x1_stroke", "hydraulic_mode_vs_position"):
        for ext in ("svg", "png"):
            assert (tmp_path / f"{stem}.{ext}").stat().st_size > 1000
    st = json.loads((tmp_path / "stroke_study.json").read_text())
    assert len(st["rows"]) == 4 * 31 and "stiffness" in st["closed_form_latex"]


def test_cli_observer_poles_json(run_cli):
    code, out, err = run_cli("observer-poles", "--alpha1", "10.8", "--alpha2", "20.8",
                             "--eps", "0.005", "--json")
    assert code == 0, err
    d = json.loads(out)
    assert [p[0] for p in d["poles"]] == pytest.approx([-501.7267, -1658.2733], abs=1e-3)
    assert [p[0] for p in d["discrete_poles"]] == pytest.approx([0.49827, -0.65827], abs=1e-5)
    assert d["dt"] == 0.001


def test_cli_margins_json(run_cli):
    code, out, err = run_cli("margins", "--controllers", "C4", "--positions", "0.1", "--json")
    assert code == 0, err
    r = json.loads(out)["rows"][0]
    assert r["controller"] == "C4" and r["stable"] and r["phase_margin_deg"] > 80


@pytest.mark.parametrize("argv, option", [
    (("linearize", "--position", "0.5"), "--position"),
    (("linearize", "--position", "-0.01"), "--position"),
    (("linearize", "--position", "abc"), "--position"),
    (("linearize", "--position", "0.1", "--direction", "up"), "--direction"),
    (("linearize", "--position", "0.1", "--model", "exact"), "--model"),
    (("observer-poles", "--eps", "0"), "--eps"),
    (("observer-poles", "--alpha1", "-2"), "--alpha1"),
    (("observer-poles", "--alpha2", "x"), "--alpha2"),
    (("margins", "--positions", "0.1,0.4"), "--positions"),
    (("margins", "--controllers", "C5"), "--controllers"),
])
def test_cli_bad_input_one_line_error(run_cli, argv, option):
    code, out, err = run_cli(*argv)
    assert code == 2 and out == ""
    assert err.startswith("error: ") and err.count("\n") == 1 and option in err


def test_cached_jacobians_compute_bitwise_what_lambdify_gives():
    """The Jacobians come from the generated-module cache (one derivation per cache key);
    they must be sympy's lambdify of the symbolic Jacobians, bitwise, at any point."""
    from eha_analysis.analysis import linear
    from eha_analysis.core import variables

    import sympy as sp

    from eha_analysis.analysis.linear import jacobians
    from eha_analysis.core import model

    mod = jacobians.module()
    assert mod.__name__.startswith("_eha_gen_linear_")
    pv = variables.param_vector(Config().plant)
    full = {rod: sp.lambdify((model.X, model.U, model.P), list(jacobians.full_jacobians(rod)),
                             modules="numpy", cse=True) for rod in (True, False)}
    states, inputs, A, B = jacobians.control_jacobians()
    control = sp.lambdify((states, inputs, model.P), [A, B], modules="numpy", cse=True)
    rng = np.random.default_rng(7)
    for _ in range(5):
        x = np.array([rng.uniform(-0.01, 0.31), rng.normal(0, 0.05), rng.uniform(0, 2e7),
                      rng.uniform(0, 2e7), rng.uniform(-1e-3, 1e-3)])
        u = rng.normal(0, [50.0, 200.0, 20.0, 1.0])
        for rod in (True, False):
            for a, b in zip(full[rod](x, u, pv), jacobians.full_matrices(rod, x, u, pv)):
                assert np.array_equal(np.asarray(a, float), b), rod
        xs, us = x[:3], u[:3]
        for a, b in zip(control(xs, us, pv), jacobians.control_matrices(xs, us, pv)):
            assert np.array_equal(np.asarray(a, float), b)
    # the closed forms of eq. (6) likewise: lambdify's math functions of the expressions
    cf, plant = jacobians.closed_form(), Config().plant
    x1, xc = sp.Symbol("x1", real=True), sp.Symbol("xc", real=True)
    keys = ("stiffness", "natural_frequency", "damping", "gamma_coefficient_extend",
            "gamma_coefficient_retract")
    closed = sp.lambdify((linear.V1_SYM, linear.V2_SYM, x1, xc, model.P),
                         [getattr(cf, k) for k in keys], modules="math")
    for pos, dia in ((0.0, 0.0), (0.15, 1e-4), (0.3, -2e-4)):
        want = closed(plant.V1(pos), plant.V2(pos), pos, dia, pv)
        assert list(cf.evaluate(plant, pos, dia).values()) == [float(v) for v in want]
