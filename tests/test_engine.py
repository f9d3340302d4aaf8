"""Fast engine: agreement with the python-control path, divergence, batches, numba cache."""

import subprocess
import sys

import numpy as np
import pytest
from conftest import FULL

from eha_analysis.core.params import Config
from eha_analysis.infra import jit as _jit
from eha_analysis.infra.errors import ParameterError, SimulationDiverged
from eha_analysis.simulation import closedloop, engine
from eha_analysis.simulation.controllers import CONTROLLERS, PIDGains
from eha_analysis.simulation.sensors import SensorParams

DURATION = 30.0 if FULL else 2.0
NOISY = SensorParams(noise_x1=1e-6, noise_x2=1e-4, noise_P=500.0, seed=7)


def assert_agree(a, b):
    """The engines agree: max |x1 difference| <= 1e-9 m, every metric <= 1e-6 relative."""
    assert b.engine == "fast" and a.engine == "python-control"
    assert list(b.signals) == list(a.signals)
    np.testing.assert_array_equal(b.time, a.time)
    assert np.max(np.abs(a.signals["x1"] - b.signals["x1"])) <= 1e-9
    for key, va in a.signals.items():  # every signal, relative to its own size
        scale = 1.0 + np.max(np.abs(va))
        assert np.max(np.abs(b.signals[key] - va)) <= 1e-9 * scale, key
    ma, mb = a.metrics(), b.metrics()
    assert set(ma) == set(mb)
    for key in ma:
        assert mb[key] == pytest.approx(ma[key], rel=1e-6, abs=0.0), key


@pytest.mark.parametrize("name", CONTROLLERS)
def test_fast_engine_agrees_with_python_control(name):
    cfg = Config()
    a = closedloop.simulate(cfg, name, duration=DURATION)
    b = engine.simulate(cfg, name, duration=DURATION)
    assert_agree(a, b)


@pytest.mark.parametrize("name", ["C1-high", "C4", "C5"])
def test_fast_engine_agrees_with_sensor_noise(name):
    cfg = Config()
    a = closedloop.simulate(cfg, name, sensor=NOISY, duration=1.0)
    b = engine.simulate(cfg, name, sensor=NOISY, duration=1.0)
    assert_agree(a, b)
    c = engine.simulate(cfg, name, sensor=SensorParams(noise_x1=1e-6, seed=8), duration=1.0)
    assert not np.array_equal(b.signals["x1"], c.signals["x1"])


def test_fast_engine_agrees_with_speed_limit_and_modified_plant():
    cfg = Config().with_overrides({"plant": {"beta_e": 5.0e8, "C_i": 2.0e-11}})
    a = closedloop.simulate(cfg, "C1-low", w_max=150.0, duration=1.5)
    b = engine.simulate(cfg, "C1-low", w_max=150.0, duration=1.5)
    assert np.max(np.abs(b.signals["w"])) <= 150.0
    assert_agree(a, b)


def test_divergence_raises_like_the_plant_block():
    gains = PIDGains(kP=1e12)
    with pytest.raises(SimulationDiverged) as ref:
        closedloop.simulate(Config(), "C4", gains=gains, duration=1.5)  # moves at 1 s
    with pytest.raises(SimulationDiverged) as exc:
        engine.simulate(Config(), "C4", gains=gains, duration=1.5)
    assert str(exc.value).startswith("controller C4 diverged at t =")
    assert exc.value.time == ref.value.time and exc.value.reason == ref.value.reason
    assert exc.value.where == "controller C4"
    np.testing.assert_array_equal(exc.value.state, ref.value.state)


def test_bad_duration_is_a_parameter_error():
    with pytest.raises(ParameterError, match="duration = 40"):
        engine.simulate(Config(), "C4", duration=40)


def test_batch_metrics_equal_single_runs_and_do_not_depend_on_workers():
    cfg = Config()
    plants = [cfg, cfg.with_overrides({"plant": {"beta_e": 6.0e8, "C_p": 2.4e-11}})]
    cases = [engine.prepare(p, name, sensor=SensorParams(noise_x1=1e-6, seed=s), duration=1.5)
             for p in plants for name in ("C1-high", "C5") for s in (1, 2)]
    cases.append(engine.prepare(cfg, "C4", gains=PIDGains(kP=1e12), duration=1.5))
    one = engine.batch_metrics(cases, workers=1)
    two = engine.batch_metrics(cases, workers=2, chunk=2)
    strip = lambda rs: [{k: v for k, v in r.items() if k != "wall_s"} for r in rs]  # noqa: E731
    assert strip(one) == strip(two)
    assert one[-1]["status"] == "diverged" and "controller C4 diverged" in one[-1]["reason"]
    ref = engine.simulate(plants[1], "C5", sensor=SensorParams(noise_x1=1e-6, seed=2),
                          duration=1.5).metrics()
    assert {k: one[7][k] for k in ref} == ref  # same function on the same z1: equal


@pytest.mark.skipif(not _jit.enabled(), reason="numba compilation is off (EHA_NO_JIT)")
def test_compiled_loop_is_loaded_from_cache_in_a_fresh_process():
    engine.warmup()  # make sure the cache is filled
    code = ("from eha_analysis.simulation import engine; engine.warmup(); k = engine.kernel(); "
            "print(sum(k.stats.cache_hits.values()), sum(k.stats.cache_misses.values()))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.split()
    hits, misses = int(out[0]), int(out[1])
    assert hits >= 1 and misses == 0


def test_an_ideal_sensor_reads_no_table_and_gives_the_zero_tables_run():
    # the loop adds zeros for a noise table of no rows, as it added a table of zeros
    from eha_analysis.infra import stops

    case = engine.prepare(Config(), "C1-high", duration=0.5)
    assert case.noise(loop=True).shape == (0, 4)
    tab = engine.input_table(case)
    z = {}
    for name, noise in (("none", case.noise(loop=True)), ("zeros", np.zeros((case.n + 1, 4)))):
        rec = np.zeros((len(engine.RECORDED), case.n + 1))
        z[name] = np.empty(case.n + 1)
        out = stops.run_stoppable(engine.kernel(), engine._loop_args(
            case, noise, rec, np.empty((0, 0)), z[name], tab))
        z[name + "_rec"], z[name + "_x"] = rec, out[2]
    assert z["none"].tobytes() == z["zeros"].tobytes()
    assert z["none_rec"].tobytes() == z["zeros_rec"].tobytes()
    assert z["none_x"].tobytes() == z["zeros_x"].tobytes()


def test_a_noisy_run_draws_the_first_rows_of_the_long_table():
    from eha_analysis.simulation.sensors import noise_table

    s = SensorParams(noise_x1=1e-6, noise_x2=1e-4, noise_P=500.0, seed=5)
    case = engine.prepare(Config(), "C4", sensor=s, duration=0.3)
    full = case.noise()  # the python-control path's table (the whole scenario's rows)
    assert full.shape[0] > case.n + 1
    assert case.noise(loop=True).tobytes() == full[:case.n + 1].tobytes()
    out = np.full((7, 4), np.nan)
    assert noise_table(s, 7, out=out) is out and out.tobytes() == full[:7].tobytes()


@pytest.mark.skipif(not _jit.enabled(), reason="numba compilation is off (EHA_NO_JIT)")
def test_as_tuple_checks_the_length_in_compiled_code():
    import numba

    @numba.njit
    def first_and_last(a):
        t = _jit.as_tuple(a, 3)
        return t[0] + t[2], _jit.as_tuple(t, 3)[1]

    assert first_and_last(np.array([1.0, 2.0, 4.0])) == (5.0, 2.0)
    with pytest.raises(ValueError, match="wrong length"):
        first_and_last(np.array([1.0, 2.0]))
    assert _jit.as_tuple(np.array([1.0, 2.0]), 2) == (1.0, 2.0)
    with pytest.raises(ValueError, match="an array of 2 numbers, expected 3"):
        _jit.as_tuple(np.array([1.0, 2.0]), 3)
