"""The python-control blocks: the plant's inputs mean what they say, params override plant
fields (validated), operating points off the valve's switching surface, the closed loop."""

import dataclasses
import warnings

import control as ct
import numpy as np
import pytest

from eha_analysis.analysis.linear import linearize
from eha_analysis.core.params import Config
from eha_analysis.core.scenario import d1, load_force, reference, scenario_vector
from eha_analysis.infra.errors import ParameterError
from eha_analysis.simulation.blocks import continuous_block
from eha_analysis.simulation.pcontrol import (
    PLANT_FIELDS,
    SwitchingSurfaceWarning,
    closed_loop,
    controller_system,
    observer_system,
    operating_point,
    plant_system,
    scenario_system,
)
from eha_analysis.simulation.plant import initial_state
from eha_analysis.simulation.run import simulate


def _rest(cfg, x1=0.05):
    return np.array([x1, 0.0, cfg.plant.P_s0, cfg.plant.P_s0, 0.0])


# ----------------------------------------------------------------------------- plant inputs
def test_plant_adds_nothing_of_the_scenario(cfg):
    """With every input zero the plant stays at rest (x3 = 0 at 2.5 s), where the old block
    adds the scenario's F(2.5 s) = 57.3 N on top of its F input."""
    x0 = _rest(cfg)
    T = np.linspace(0.0, 2.5, 251)
    resp = ct.input_output_response(plant_system(cfg), T, 0, x0, t_eval=T)
    assert np.max(np.abs(resp.outputs[2])) == 0.0  # x3 [N]
    assert np.max(np.abs(resp.states[0] - 0.05)) == 0.0
    f = load_force(2.5, scenario_vector(cfg.scenario))
    assert f == pytest.approx(57.29, abs=0.01)
    old = continuous_block(cfg).dynamics(2.5, x0, [0, 0, 0, 0])[1]
    d = d1(2.5, scenario_vector(cfg.scenario))
    assert old == pytest.approx(-(f + d) / cfg.plant.m_L, rel=1e-12)
    assert plant_system(cfg).dynamics(2.5, x0, [0, 0, 0, 0])[1] == 0.0


def test_plant_fed_by_the_scenario_block_is_the_old_block_bitwise(cfg):
    """plant_system + scenario_system = the block with the scenario inside (same equations)."""
    loop = ct.interconnect([plant_system(cfg), scenario_system(cfg)], inputs=["w"],
                           outputs=["x1", "x2", "x3", "P1", "P2", "xc", "xc_dot"],
                           check_unused=False)
    old = continuous_block(cfg)
    x = np.array([0.12, 0.01, 4.7e6, 4.45e6, 1e-4])
    for t in (0.5, 1.0, 1.7, 2.5, 10.0, 16.3, 22.0):
        a = loop.dynamics(t, x, [30.0])
        b = old.dynamics(t, x, [30.0, 0.0, 0.0, 0.0])
        assert np.array_equal(a, b), t


def test_sampled_plant_holds_its_inputs(cfg):
    """The sampled block integrates the plant with the inputs held: it agrees with the
    continuous block under constant inputs (tight RK45) over 0.2 s, with no scenario added
    (the window contains F(t)'s rise and the onset of the mismatch terms)."""
    dt = cfg.simulation.dt
    u = np.array([20.0, 300.0, -50.0, 1.0e4])  # w, F, d1, d2
    x0 = initial_state(cfg)
    n = 200
    T = 0.9 + np.arange(n + 1) * dt
    disc = ct.input_output_response(plant_system(cfg, dt=dt), T, np.tile(u[:, None], n + 1),
                                    x0, t_eval=T)
    cont = ct.input_output_response(plant_system(cfg), T, np.tile(u[:, None], n + 1), x0,
                                    t_eval=T, solve_ivp_method="DOP853",
                                    solve_ivp_kwargs={"rtol": 1e-11, "atol": 1e-13})
    assert np.max(np.abs(disc.states[0] - cont.states[0])) < 1e-8  # m (measured 1.1e-9)
    assert np.max(np.abs(disc.states[2] - cont.states[2])) < 1e-3 * 1e6  # Pa: < 1 kPa
    assert abs(disc.states[0, -1] - x0[0]) > 1e-4  # it moved (0.31 mm)


def test_scenario_block_outputs(cfg):
    sc = scenario_system(cfg)
    assert list(sc.output_labels) == ["F", "d1", "d2", "x1d", "v1d", "a1d", "j1d"]
    y = sc.output(2.5, [], [])
    assert y[0] == load_force(2.5, scenario_vector(cfg.scenario))
    assert tuple(y[3:]) == reference(2.5, scenario_vector(cfg.scenario))


# ----------------------------------------------------------------------------- params
def test_params_override_plant_fields_by_name(cfg):
    x0 = _rest(cfg)
    T = np.linspace(0.0, 0.05, 6)
    U = np.vstack([np.full(6, 100.0), np.zeros((3, 6))])
    plant = plant_system(cfg)
    base = ct.input_output_response(plant, T, U, x0)
    over = ct.input_output_response(plant, T, U, x0, params={"K_x": 1.0, "B_m": 500.0})
    direct = ct.input_output_response(
        plant_system(cfg, plant=dataclasses.replace(cfg.plant, K_x=1.0, B_m=500.0)), T, U, x0)
    assert np.array_equal(over.states, direct.states)
    assert not np.array_equal(over.states, base.states)
    # the block's own value is back on the next call
    assert np.array_equal(ct.input_output_response(plant, T, U, x0).states, base.states)
    assert set(plant.params) == set(PLANT_FIELDS)


def test_an_unknown_or_invalid_parameter_is_one_line(cfg):
    plant = plant_system(cfg)
    with pytest.raises(ParameterError) as exc:
        ct.input_output_response(plant, [0.0, 0.01], 0, _rest(cfg), params={"K_xx": 1.0})
    msg = str(exc.value)
    assert "\n" not in msg and "'K_xx'" in msg and "allowed: m_L, B_m" in msg
    with pytest.raises(ParameterError, match=r"K_x = -1\.0"):
        plant.dynamics(0.0, _rest(cfg), [0, 0, 0, 0], params={"K_x": -1.0})


def test_params_in_an_interconnection(cfg):
    """Inside ct.interconnect another block's parameter passes; a name no block has fails."""
    gain = ct.nlsys(None, lambda t, x, u, p: np.array([p["kw"] * u[0]]), inputs=["e"],
                    outputs=["w"], params={"kw": 100.0}, name="gain")
    loop = ct.interconnect([plant_system(cfg), gain], inputs=["e"], outputs=["x1"],
                           check_unused=False)
    x0 = _rest(cfg)
    a = loop.dynamics(0.0, x0, [0.01], params={"kw": 50.0, "m_L": 200.0})
    assert a[2] != loop.dynamics(0.0, x0, [0.01])[2]
    with pytest.raises(ParameterError, match="'k_w'"):
        loop.dynamics(0.0, x0, [0.01], params={"k_w": 50.0})


# ----------------------------------------------------------------------------- linearize
@pytest.mark.parametrize("direction", ["extend", "retract"])
def test_linearize_at_the_operating_point_matches_the_symbolic_model(cfg, direction):
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # off the surface: no warning
        op = operating_point(cfg, x1=0.15, direction=direction)
        lin = ct.linearize(plant_system(cfg), *op)
    ref = linearize(cfg, 0.15, direction=direction, model_name="full")
    a, b = np.sort_complex(lin.poles()), np.sort_complex(ref.poles())
    big = np.abs(b) > 1e-4  # the leakage's slow pair is round-off (SLOW_MODE_RAD_S)
    assert big.sum() == 3
    assert np.max(np.abs(a[big] - b[big]) / np.abs(b[big])) < 1e-6
    assert np.max(np.abs(a[~big] - b[~big])) < 1e-5  # rad/s
    assert abs(op.states[2] - op.states[3]) == pytest.approx(1000.0, rel=1e-6)
    assert op.direction == direction and op.inputs[1] == op.force


def test_linearize_on_the_switching_surface_warns_and_names_the_branch(cfg):
    x = [0.15, 0.0, cfg.plant.P_s0, cfg.plant.P_s0, 0.0]
    with pytest.warns(SwitchingSurfaceWarning, match="P1 = P2.*rod-side branch"):
        lin = ct.linearize(plant_system(cfg), x, [0, 0, 0, 0])
    ref = linearize(cfg, 0.15, model_name="full")  # extend: the rod side
    wn = np.abs(lin.poles())
    assert np.max(wn[np.abs(lin.poles().imag) > 1]) == pytest.approx(
        np.max(np.abs(ref.poles()[np.abs(ref.poles().imag) > 1])), rel=1e-9)
    assert np.max(lin.poles().real) < 1e-5  # python-control's own difference: +7.6e-3


def test_operating_point_bad_input_is_one_line(cfg):
    with pytest.raises(ParameterError, match=r"x1 = 0\.5: must be inside the stroke"):
        operating_point(cfg, x1=0.5)
    with pytest.raises(ParameterError, match="direction = 'up': unknown"):
        operating_point(cfg, x1=0.1, direction="up")
    with pytest.raises(ParameterError, match="not on the retract side"):
        operating_point(cfg, x1=0.1, direction="retract", force=100.0)


# ----------------------------------------------------------------------------- the loop
def test_closed_loop_is_the_python_control_run_bitwise(cfg):
    loop = closed_loop(cfg, "C1-high")
    assert list(loop.input_labels) == ["F_extra", "d1_extra", "d2_extra"]
    dt, n = cfg.simulation.dt, 300
    T = np.arange(n + 1) * dt
    resp = ct.input_output_response(loop, T, 0, loop.x0, t_eval=T)
    run = simulate(cfg, "C1-high", engine="python-control", duration=n * dt)
    for k, lab in enumerate(loop.output_labels):
        assert np.array_equal(resp.outputs[k], run.signals[lab]), lab


def test_observer_system_reproduces_the_runs_estimates(cfg):
    run = simulate(cfg, "C1-high", duration=0.4)
    obs = observer_system(cfg)
    assert list(obs.input_labels) == ["y1", "y2", "y3", "w"]
    assert list(obs.output_labels) == ["x2h", "x4h", "x3h", "x5h"]
    U = np.array([run.signals[k] for k in ("y1", "y2", "y3", "w")])
    X0 = [run.signals[k][0] for k in ("x2h", "x4h", "x3h", "x5h")]
    resp = ct.input_output_response(obs, run.time, U, X0, t_eval=run.time)
    for k, lab in enumerate(obs.output_labels):
        assert np.array_equal(resp.outputs[k], run.signals[lab]), lab


def test_controller_system_signals(cfg):
    c1 = controller_system(cfg, "C1-high")
    assert list(c1.input_labels) == ["y1", "y2", "y3", "x4h", "x5h"]
    assert list(c1.output_labels) == ["w"]
    c4 = controller_system(cfg, "C4")
    assert list(c4.input_labels) == ["y1", "y2"]
    # C4 at t = 0 with y1 = x1d + 1 mm: w = -kP * 1e-3
    assert c4.output(0.0, [0.0], [0.05 + 1e-3, 0.0])[0] == pytest.approx(-10.0, rel=1e-12)
    with pytest.raises(ParameterError, match="unknown"):
        controller_system(cfg, "C9")


def test_a_loop_of_the_public_blocks_runs_the_paper_scenario():
    """The loop a python-control user wires: plant, scenario and a discrete PI."""
    cfg = Config()
    dt = cfg.simulation.dt
    pi = ct.sample_system(ct.tf([2000.0, 2.0e4], [1.0, 0.0], inputs="e", outputs="w"), dt,
                          name="PI")
    err = ct.summing_junction(inputs=["x1d", "-x1"], output="e")
    loop = ct.interconnect([plant_system(cfg, dt=dt), scenario_system(cfg), pi, err],
                           inputs=[], outputs=["x1", "w"], dt=dt, check_unused=False)
    n = 2000
    T = np.arange(n + 1) * dt
    resp = ct.input_output_response(loop, T, 0, np.r_[initial_state(cfg), 0.0], t_eval=T)
    run = simulate(cfg, pi, duration=n * dt)
    assert run.controller == "PI"
    # the loop holds F, d1, d2 over each sample; simulate evaluates them inside it
    assert np.max(np.abs(resp.outputs[0] - run.signals["x1"])) < 2e-6  # m (measured 9e-7
    assert np.max(np.abs(resp.outputs[1] - run.signals["w"])) < 1e-2  # rad/s over 30 s)
    assert np.max(np.abs(resp.outputs[0] - run.signals["x1"])) > 0.0


@pytest.mark.parametrize("name", ["plant_system", "scenario_system", "observer_system",
                                  "controller_system", "closed_loop", "operating_point"])
def test_the_examples_run(name):
    import doctest

    from eha_analysis.simulation import pcontrol

    tests = doctest.DocTestFinder(recurse=False).find(getattr(pcontrol, name), name, globs={})
    assert tests and tests[0].examples, name
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    for t in tests:
        runner.run(t)
    assert runner.failures == 0, name


# ----------------------------------------------------------------------------- nlsys controllers
def _pi_nlsys(dt=0.001, name="PInl", inputs=("e",), outputs=("w",)):
    kp, ki = 2000.0, 2.0e4
    return ct.nlsys(lambda t, x, u, p: x + dt * u[:1], lambda t, x, u, p: kp * u[:1] + ki * x,
                    inputs=list(inputs), outputs=list(outputs), states=["ie"], dt=dt, name=name)


def test_a_nonlinear_system_controller_on_the_python_control_path(cfg):
    """A PI written as ct.nlsys gives the run of the same PI as a StateSpace (fast engine)."""
    a = simulate(cfg, _pi_nlsys(), engine="python-control", duration=2.0)
    dt = cfg.simulation.dt
    b = simulate(cfg, ct.ss([[1.0]], [[dt]], [[2.0e4]], [[2000.0]], dt, name="PIss"),
                 duration=2.0)
    assert a.controller == "PInl" and a.engine == "python-control"
    assert np.array_equal(a.signals["u_ie"], b.signals["u_lti0"])
    for k in ("x1", "x2", "P1", "P2", "w", "y3"):
        assert np.array_equal(a.signals[k], b.signals[k]), k
    assert np.max(np.abs(a.signals["w"])) > 1.0  # rad/s (1.30)
    limited = simulate(cfg, _pi_nlsys(), engine="python-control", duration=2.0, w_max=1.0)
    assert np.max(np.abs(limited.signals["w"])) == 1.0


def test_a_nonlinear_controller_reading_an_estimate_runs_the_observers(cfg):
    ctrl = ct.nlsys(None, lambda t, x, u, p: np.array([3000.0 * u[0] - 1e-3 * u[1]]),
                    inputs=["e", "x5h"], outputs=["w"], dt=None, name="PD5")
    run = simulate(cfg, ctrl, engine="python-control", duration=0.3)
    ref = simulate(cfg, "C1-high", engine="python-control", duration=0.3)
    assert {"x2h", "x4h", "x3h", "x5h"} <= set(run.signals)
    assert run.signals["x5h"][0] == ref.signals["x5h"][0]


@pytest.mark.parametrize("kw, match", [
    ({"dt": 0.002}, r"dt = 0\.002: must be the loop's sample time 0\.001 s"),
    ({"inputs": ("pos",)}, "input 'pos': unknown signal"),
    ({"outputs": ("speed",)}, "needs an output named 'w'"),
])
def test_bad_nonlinear_controllers_are_one_line(cfg, kw, match):
    with pytest.raises(ParameterError, match=match) as exc:
        simulate(cfg, _pi_nlsys(**kw), engine="python-control", duration=0.01)
    assert "\n" not in str(exc.value)
    with pytest.raises(ParameterError, match="engine='python-control' only"):
        simulate(cfg, _pi_nlsys(), duration=0.01)
