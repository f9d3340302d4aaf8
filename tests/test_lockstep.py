"""Lock-step batches (simulation/lockstep.py): each case's metrics equal its single run's,
bitwise, a diverging case masked while the others finish; bad input named in one line."""

import dataclasses

import numpy as np
import pytest

from eha_analysis.core.params import Config
from eha_analysis.infra.errors import ParameterError
from eha_analysis.simulation import engine, lockstep
from eha_analysis.simulation.controllers import TorqueLimit, paper_gains
from eha_analysis.simulation.sensors import SensorParams

DURATION = 2.0  # s: past the onset of the load at 1 s (an input jump inside a sample)


def _noisy(seed):
    return SensorParams(noise_x1=1e-6, noise_x2=1e-4, noise_P=500.0, seed=seed)


def _cases():
    cfg = Config()
    heavy = cfg.with_overrides({"plant": {"m_L": 1.5 * cfg.plant.m_L}})
    relief = cfg.with_overrides({"plant": {"dP_relief": 5e4}})  # the stiff regime: relief
    oil = cfg.with_overrides({"plant": {"oil_model": 1.0}})
    unstable = dataclasses.replace(paper_gains("C4"), kP=1e12)
    tl = TorqueLimit(T_peak=1.0, J=2e-2, B_v=5e-5, eta_mech=0.9)
    spec = [(cfg, "C1-high", {}), (cfg, "C4", {"gains": unstable}),
            (cfg, "C1-low", {"sensor": _noisy(3)}), (heavy, "C2", {"sensor": _noisy(4)}),
            (heavy, "C4", {"w_max": 150.0}), (relief, "C4", {}), (relief, "C2", {}),
            (cfg, "C5", {"sensor": _noisy(5)}), (cfg, "C4", {"torque_limit": tl}),
            (cfg, "C5", {}), (cfg, "C1-high", {"sensor": _noisy(3)}),
            (oil, "C5", {"sensor": _noisy(5)})]  # the oil's model: its own sub-steps
    return [engine.prepare(c, name, duration=DURATION, **kw) for c, name, kw in spec]


def _without_time(r):
    return {k: v for k, v in r.items() if k != "wall_s"}


def test_every_case_equals_its_single_run_bitwise_and_a_diverged_one_is_masked():
    cases = _cases()[:-1]
    assert len({lockstep.shape_key(c) for c in cases}) == 1  # one lock-step loop
    batch = engine.lockstep_metrics(cases)
    single = [engine.run_metrics(c) for c in cases]
    assert [_without_time(b) for b in batch] == [_without_time(s) for s in single]
    assert batch[1]["status"] == "diverged" and 0 < batch[1]["t_diverged_s"] < DURATION
    assert "controller C4 diverged at t = " in batch[1]["reason"]
    ok = [b for j, b in enumerate(batch) if j != 1]
    assert all(b["status"] == "ok" for b in ok)
    assert all(0 < b["e_max_m"] < 0.05 for b in ok)  # m: they finished and tracked
    # seeds matter (the same controller and plant without and with noise)
    assert batch[0]["e_max_m"] != batch[10]["e_max_m"]


def test_batch_metrics_groups_shapes_and_keeps_the_order():
    cases = _cases()[:4] + [engine.prepare(Config(), "C5", duration=0.5)] + _cases()[5:]
    plan = lockstep.plan(cases, workers=2, chunk=3)
    assert sorted(i for task in plan for i in task) == list(range(len(cases)))
    for task in plan:
        assert len(task) <= 3 and len({lockstep.shape_key(cases[i]) for i in task}) == 1
    batch = engine.batch_metrics(cases, workers=1, chunk=3)
    single = [engine.run_metrics(c) for c in cases]
    assert [_without_time(b) for b in batch] == [_without_time(s) for s in single]


def test_chunk_size_from_the_cache_and_the_workers():
    big = lockstep.max_chunk()
    assert big == max(1, min(lockstep.l1d_bytes() // lockstep.CASE_BYTES,
                             lockstep.PREFETCH_STREAMS // 2))
    assert lockstep.chunk_size(1000, 2) == big
    assert lockstep.chunk_size(6, 2) == min(big, 3)  # at least one chunk per worker
    assert lockstep.chunk_size(1, 4) == 1
    long = lockstep.BUFFER_BYTES // (lockstep.SAMPLE_BYTES * 300_001)  # 300 s runs at 1 kHz
    assert lockstep.chunk_size(1000, 2, samples=300_001) == min(big, long) and long >= 1


@pytest.mark.parametrize("field, value, words", [
    ("pvec", "nan", "pvec[0] (m_L) = nan: must be finite"),
    ("x0", np.zeros(3), "x0 has shape (3,), expected (5,)"),
    ("gvec", "inf", "gvec[0] = inf: must be finite"),
    ("w_max", float("nan"), "w_max = nan: must be > 0"),
])
def test_bad_input_is_named_in_one_line(field, value, words):
    case = engine.prepare(Config(), "C4", duration=0.01)
    if isinstance(value, str):
        v = getattr(case, field).copy()
        v[0] = float(value)
        value = v
    bad = dataclasses.replace(case, **{field: value})
    with pytest.raises(ParameterError) as exc:
        engine.batch_metrics([case, bad], workers=1)
    msg = str(exc.value)
    assert words in msg and "case 1 (C4)" in msg and "\n" not in msg
