"""The run classifier: stable, limit cycle, diverged, on runs known to be each."""

import math

import numpy as np
import pytest

import eha_analysis as eha
from eha_analysis.analysis.beta_ratio import ratio_config
from eha_analysis.simulation import classify as cl
from eha_analysis.simulation import engine
from eha_analysis.simulation.controllers import TorqueLimit, limit_torque
from eha_analysis.simulation.energy import MotorParams

MOTOR = MotorParams()
TL = TorqueLimit(T_peak=MOTOR.T_peak, J=MOTOR.J, B_v=MOTOR.B_v, eta_mech=0.9)


def limited(cfg, controller, duration=None):
    return engine.simulate(cfg, controller, duration=duration, w_max=MOTOR.w_max,
                           torque_limit=TL)


def test_a_known_stable_run():
    # the paper preset's C1-high with the motor's limits in the loop (measured: 3 reversals
    # in 30 s, never at a limit, 0.88 rad/s of ripple)
    rc = limited(eha.load(), "C1-high").run_class()
    assert rc.kind == "stable" and rc.stable and rc.reasons == ()
    assert rc.reversal_rate_hz < 0.2 * cl.MAX_REVERSAL_RATE_HZ
    assert rc.torque_limit_share == 0.0 and rc.speed_limit_share == 0.0
    assert rc.hf_rms_rad_s < 0.25 * cl.MAX_HF_RMS_RAD_S
    assert math.isnan(rc.limit_window_s[0])


@pytest.mark.parametrize("ratio", [0.14, 2.0])
def test_a_known_chattering_run(ratio):
    # C1-high with the plant's beta_e 0.14 or 2 times the controller's model: its loop is
    # outside the working range (0.42 to 1.53) and chatters at the torque limit
    rc = limited(ratio_config(eha.load(), ratio), "C1-high").run_class()
    assert rc.kind == "limit cycle" and not rc.stable
    assert rc.reversal_rate_hz > 10 * cl.MAX_REVERSAL_RATE_HZ      # 80-83 per second
    assert rc.torque_limit_share > 10 * cl.MAX_LIMIT_SHARE         # 21-81 % of the samples
    assert rc.hf_rms_rad_s > cl.MAX_HF_RMS_RAD_S                   # 18-40 rad/s
    assert len(rc.reasons) == 3 and "speed reversals per second" in rc.reasons[0]
    assert rc.peak_hz > 100.0


def test_short_runs_are_measured_like_long_ones():
    # the ripple leaves the run's edges out: 2 and 3 s runs are as quiet as the 30 s one
    for T in (2.0, 3.0):
        for c in ("C1-high", "C2", "C5"):
            rc = limited(eha.load(), c, T).run_class()
            assert rc.kind == "stable" and rc.hf_rms_rad_s < 0.1, (c, T)


def test_features_by_hand():
    t = np.arange(0, 2.0, 1e-3)
    # a square wave of +-10 rad/s at 100 Hz: 400 reversals in 2 s, 7.1 rad/s ... 10 rad/s
    w = 10.0 * np.sign(np.sin(2 * np.pi * 100.0 * t + 0.1))
    f = cl.speed_features(t, w)
    assert f["reversals"] == 399
    assert f["reversal_rate_hz"] == pytest.approx(399 / t[-1], rel=1e-12)
    assert f["hf_rms_rad_s"] == pytest.approx(10.0, rel=0.01)  # all of it above 8.9 Hz
    assert f["peak_hz"] == pytest.approx(100.0, abs=1.0)
    # a slow speed crossing zero inside the band does not count
    slow = 1.5 * np.sin(2 * np.pi * 5.0 * t)
    assert cl.speed_features(t, slow)["reversals"] == 0
    # at the speed limit
    capped = np.clip(2000.0 * np.sin(2 * np.pi * t), -MOTOR.w_max, MOTOR.w_max)
    share = cl.speed_features(t, capped, w_max=MOTOR.w_max)["speed_limit_share"]
    assert share == pytest.approx(np.mean(np.abs(capped) >= MOTOR.w_max), abs=1e-12)


def test_torque_limit_share_matches_the_loops_clipping():
    # a commanded step far beyond what the motor can reach in one sample is clipped to the
    # torque limit's interval; the classifier finds those samples and no others
    dt, D_p = 1e-3, 1.6e-7
    tl = TL.vector(D_p)
    cmd = np.concatenate((np.zeros(5), np.full(20, 600.0), np.full(20, 600.0)))
    dP = np.full(len(cmd), 2e6)
    w, prev = np.empty(len(cmd)), 0.0
    for k, c in enumerate(cmd):
        w[k] = prev = limit_torque(c, prev, dP[k], tl, dt)
    on = cl._at_torque_limit(w, dP, tl, dt)
    reached = int(np.argmax(w >= 600.0))
    assert on[5:reached].all() and not on[:5].any() and not on[reached + 1:].any()


def test_diverged_class_carries_the_time():
    from eha_analysis.infra.errors import SimulationDiverged

    exc = SimulationDiverged(4.1, np.zeros(5), ("x1", "x2", "P1", "P2", "xc"), "pressure beyond",
                             "controller C1-high")
    rc = cl.diverged(exc)
    assert rc.kind == "diverged" and rc.t_diverged_s == pytest.approx(4.1)
    assert rc.to_dict()["class"] == "diverged"
