"""C4's integrator with anti-windup at the motor speed limit.

Conditional integration (:func:`eha_analysis.simulation.controllers.pid_integrate`): the
integrator holds while the unsaturated PID output lies beyond ``w_max`` and the error
drives it further out; without a limit (the paper's runs) it is ``ie + dt e`` exactly,
so every regression value stays (tests/test_engine.py, tests/test_closedloop.py).
"""

import math

import numpy as np
import pytest

from eha_analysis.core.params import Config
from eha_analysis.infra.errors import ParameterError
from eha_analysis.simulation import closedloop, engine
from eha_analysis.simulation.controllers import PIDGains, pid_integrate

W_MAX = 20.0  # rad/s: C4 saturates for most of the move (measured 76 % of the samples)


def test_pid_integrate_holds_only_when_saturated_and_winding_up():
    dt = 1e-3
    assert pid_integrate(0.5, 0.01, 30.0, 20.0, dt) == 0.5  # beyond +w_max, e pushes out
    assert pid_integrate(0.5, -0.01, -30.0, 20.0, dt) == 0.5  # beyond -w_max
    assert pid_integrate(0.5, -0.01, 30.0, 20.0, dt) == 0.5 + dt * -0.01  # e pulls back in
    assert pid_integrate(0.5, 0.01, 10.0, 20.0, dt) == 0.5 + dt * 0.01  # inside the limit
    for ie, e in ((0.1, 0.3), (-2.0, 1e-9), (0.0, -5.0)):  # no limit: ie + dt e, exactly
        assert pid_integrate(ie, e, 1e12, math.inf, dt) == ie + dt * e


def _check_integrator(run, gains, wm, dt):
    s = run.signals
    e = s["x1d"] - s["y1"]
    wu = gains.kP * e + gains.ki * s["ie"] + gains.kd * (s["v1d"] - s["y2"])
    hold = (np.abs(wu) > wm) & (e * wu > 0.0)
    nxt = np.where(hold, s["ie"], s["ie"] + dt * e)
    np.testing.assert_array_equal(s["ie"][1:], nxt[:-1])
    return hold


def test_c4_with_a_speed_limit_holds_its_integrator_on_both_engines():
    cfg = Config()
    g = PIDGains()
    a = engine.simulate(cfg, "C4", w_max=W_MAX, duration=3.0)
    b = closedloop.simulate(cfg, "C4", w_max=W_MAX, duration=3.0)
    for key in a.signals:  # the python-control path and the compiled loop: bitwise
        np.testing.assert_array_equal(a.signals[key], b.signals[key], err_msg=key)
    assert np.max(np.abs(a.signals["w"])) == pytest.approx(W_MAX, rel=0, abs=1e-12)
    hold = _check_integrator(a, g, W_MAX, cfg.simulation.dt)
    assert hold.sum() > 100  # measured 171 of 3001 samples held in the first 3 s


def test_without_a_limit_the_integrator_is_the_plain_one():
    # the paper's runs (w_max = inf): ie advances by dt e at every sample, never held
    cfg = Config()
    free = engine.simulate(cfg, "C4", duration=12.0)
    hold = _check_integrator(free, PIDGains(), math.inf, cfg.simulation.dt)
    assert not hold.any()


# ----------------------------------------------------------------------------- torque limit
TL = dict(T_peak=1.0, J=2e-2, B_v=5e-5, eta_mech=0.9)  # a slow motor: the limit binds


def test_limit_torque_solves_the_torque_balance():
    from eha_analysis.simulation.controllers import TORQUE_OFF, TorqueLimit, limit_torque

    tl = TorqueLimit(**TL)
    v = tl.vector(1.6e-7)
    dt, w_prev, dP = 1e-3, 10.0, 2e6
    w = limit_torque(1e3, w_prev, dP, v, dt)  # a large step up: clipped at +T_peak
    Tp = 1.6e-7 * dP / 0.9  # pumping (dP w_prev > 0)
    T_em = TL["J"] * (w - w_prev) / dt + TL["B_v"] * w + Tp
    assert T_em == pytest.approx(TL["T_peak"], rel=1e-12)
    w = limit_torque(-1e3, w_prev, dP, v, dt)  # down: clipped at -T_peak
    T_em = TL["J"] * (w - w_prev) / dt + TL["B_v"] * w + Tp
    assert T_em == pytest.approx(-TL["T_peak"], rel=1e-12)
    assert limit_torque(10.01, w_prev, dP, v, dt) == 10.01  # within the limit: as commanded
    assert limit_torque(1e3, w_prev, dP, np.array(TORQUE_OFF), dt) == 1e3  # no limit
    for bad in ({"T_peak": 0.0}, {"J": -1.0}, {"eta_mech": 1.5}, {"B_v": float("nan")}):
        with pytest.raises(ParameterError, match=f"torque_limit.{next(iter(bad))}"):
            TorqueLimit(**{**TL, **bad})


@pytest.mark.parametrize("controller", ["C1-high", "C2", "C5"])
def test_torque_limit_in_the_loop_on_both_engines(controller):
    from eha_analysis.simulation.controllers import TorqueLimit

    cfg = Config()
    tl = TorqueLimit(**TL)
    a = engine.simulate(cfg, controller, duration=3.0, torque_limit=tl)
    b = closedloop.simulate(cfg, controller, duration=3.0, torque_limit=tl)
    for key in a.signals:  # bitwise, as without the limit
        np.testing.assert_array_equal(a.signals[key], b.signals[key], err_msg=key)
    # the motor's torque never exceeds its peak (pump torque from the true pressures)
    s, dt = a.signals, cfg.simulation.dt
    w, dP = s["w"], s["P1"] - s["P2"]
    wp = np.concatenate([[0.0], w[:-1]])
    Tp = np.where(dP * wp >= 0, cfg.plant.D_p * dP / 0.9, cfg.plant.D_p * dP * 0.9)
    T_em = TL["J"] * (w - wp) / dt + TL["B_v"] * w + Tp
    assert np.max(np.abs(T_em)) <= TL["T_peak"] * (1 + 1e-9)
    assert np.max(np.abs(T_em)) >= 0.999 * TL["T_peak"]  # and the limit binds
    assert a.meta["torque_limit"]["T_peak"] == TL["T_peak"]
    free = engine.simulate(cfg, controller, duration=3.0)
    assert a.metrics()["e_max_m"] != free.metrics()["e_max_m"]


def test_cli_torque_max(run_cli):
    import json

    code, out, err = run_cli("simulate", "--controller", "C2", "--engine", "fast", "--duration",
                             "3", "--torque-max", "1.0", "--rotor-inertia", "0.02", "--json")
    assert code == 0, err
    # measured: 1.133e-3 m against 6.72e-4 m without the limit (3 s)
    assert json.loads(out)["e_max_m"] == pytest.approx(1.133208e-3, rel=1e-5)
    for argv, words in ((("--torque-max", "-1"), "--torque-max -1.0: must be a finite number"),
                        (("--torque-max", "1", "--rotor-inertia", "nan"), "--rotor-inertia nan")):
        code, _, err = run_cli("simulate", "--controller", "C2", *argv)
        assert code == 2 and err.count("\n") == 1 and words in err, err
