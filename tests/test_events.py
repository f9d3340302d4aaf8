"""The event policy: one set of windows for Figure 6, Theorem 1 and Theorem 2."""

import numpy as np
import pytest

from eha_analysis.analysis import events
from eha_analysis.core.params import Config


def test_the_paper_scenario_s_windows():
    cfg = Config()
    assert [e.what for e in events.scenario_events(cfg)] == ["disturbance onset", "load step",
                                                             "shock"]
    w = events.windows(cfg)
    assert w == [(1.0, pytest.approx(1.1), "disturbance onset"),
                 (15.0, pytest.approx(15.1), "load step"),
                 (20.0, pytest.approx(20.15), "shock")]
    assert events.startup_end(cfg) == 1.0
    t = np.array([0.5, 1.05, 1.2, 15.05, 19.9, 20.1, 20.2])
    assert events.inside(cfg, t).tolist() == [True, True, False, True, False, True, False]
    # the tracking-error diagnostics look at the same events with 1 s windows
    assert events.inside(cfg, t, events.TRACKING_SETTLE_S).tolist() == [True, True, True, True,
                                                                        False, True, True]


def test_an_event_at_the_run_s_start_is_none_and_the_shock_can_be_off():
    cfg = Config().with_overrides({"scenario": {"onset": {"time": 0.0},
                                                "shock": {"enabled": False}}})
    assert [w for *_, w in events.windows(cfg, t0=0.0)] == ["load step"]
    assert events.startup_end(cfg) == 0.0
    v, at = events.largest_outside(cfg, np.array([0.0, 0.5, 15.05]), np.array([3.0, -2.0, 9.0]))
    assert (v, at) == (3.0, 0.0)
    assert np.isnan(events.largest_outside(Config(), np.array([0.5]), np.array([1.0]))[0])
