"""LTI controllers (ct.StateSpace / ct.TransferFunction) as user controllers on both engines,
and a run as a ct.TimeResponseData."""

import control as ct
import numpy as np
import pytest

from eha_analysis.core.params import Config
from eha_analysis.core.scenario import disturbance_arrays, scenario_vector
from eha_analysis.infra.errors import ParameterError
from eha_analysis.simulation import lti
from eha_analysis.simulation.run import simulate

DT = 0.001
KP, KI = 2000.0, 2.0e4


def _pi(name="PI"):
    return ct.sample_system(ct.tf([KP, KI], [1.0, 0.0]), DT, name=name)


@pytest.fixture(scope="module")
def cfg():
    return Config()


def test_a_discrete_pi_runs_bitwise_the_same_on_both_engines(cfg):
    fast = simulate(cfg, _pi(), duration=1.5)
    ref = simulate(cfg, _pi(), engine="python-control", duration=1.5)
    assert fast.controller == ref.controller == "PI"
    assert set(fast.signals) == set(ref.signals)
    for k in ref.signals:
        assert np.array_equal(fast.signals[k], ref.signals[k]), k
    assert fast.metrics()["e_max_m"] > 1e-6  # a PI on a moving reference lags (5.8 um)


def test_the_compiled_step_is_python_controls_update(cfg):
    """lti_step on a 2-state MIMO system against the StateSpace's own update and output."""
    sys_ = ct.ss([[0.9, 0.05], [-0.02, 0.97]], [[1.0, 0.5], [0.2, -1.0]], [[30.0, -4.0]],
                 [[100.0, 2.0]], DT, inputs=["e", "y2"], outputs=["w"])
    uc = lti.lti_controller(sys_, DT, name="MIMO2")
    p = uc.parameter_vector(cfg, uc.default_gains())
    x = np.array([1e-3, -2e-3])
    meas = np.array([0.06, 0.01, 50.0, 4.6e6, 4.5e6])
    ref = np.array([0.0612, 0.02, 0.0, 0.0])
    new, w = lti.lti_step(x, meas, ref, np.zeros(4), p, DT)
    v = np.array([ref[0] - meas[0], meas[1]])
    assert np.allclose(new, sys_.dynamics(0.0, x, v), rtol=1e-15, atol=0)
    assert w == pytest.approx(sys_.output(0.0, x, v)[0], rel=1e-15)


def test_a_continuous_controller_is_discretised_by_zoh(cfg):
    cont = ct.tf([KP, KI], [1.0, 0.0], name="PIc")
    a = simulate(cfg, cont, duration=1.5)
    b = simulate(cfg, ct.sample_system(ct.ss(cont), DT, method="zoh", name="PIz"),
                 duration=1.5)
    assert np.array_equal(a.signals["w"], b.signals["w"])
    t = simulate(cfg, lti.lti_controller(cont, DT, method="tustin", name="PIt").name,
                 duration=1.5)
    assert 0 < np.max(np.abs(t.signals["w"] - a.signals["w"])) < 1.0  # rad/s


def test_a_run_of_an_lti_controller_reads_like_a_paper_one(cfg):
    run = simulate(cfg, _pi(), duration=0.5)
    assert "u_lti0" in run.signals and run.signals["u_lti0"][0] == 0.0
    # the state is the integrator's: it sums the error
    assert np.all(np.isfinite(run.signals["u_lti0"]))


@pytest.mark.parametrize("sys_, match", [
    (ct.tf([1.0, 0.0, 1.0], [1.0, 1.0]), "not proper"),
    (ct.sample_system(ct.tf([1.0], [1.0, -5.0]), DT), r"unstable, a pole at z = 1\.005"),
    (ct.sample_system(ct.tf([KP, KI], [1.0, 0.0]), 0.002), r"dt = 0\.002 s: must be the loop's 0\.001 s"),
    (ct.ss([], [], [], [[1.0], [2.0]], DT), "2 outputs"),
    (ct.ss([], [], [], [[1.0, 2.0]], DT, inputs=["e", "pressure"]), "input 'pressure': unknown"),
])
def test_bad_lti_controllers_are_one_line(cfg, sys_, match):
    with pytest.raises(ParameterError, match=match) as exc:
        simulate(cfg, sys_, duration=0.01)
    assert "\n" not in str(exc.value)


def test_another_object_is_refused(cfg):
    with pytest.raises(ParameterError, match="controller = dict: expected a controller name"):
        simulate(cfg, {"kp": 1.0}, duration=0.01)


def test_a_controller_reading_the_observers_runs_them(cfg):
    sys_ = ct.ss([], [], [], [[3000.0, -0.5]], DT, inputs=["e", "x5h"])
    uc = lti.lti_controller(sys_, DT, name="PwithESO")
    assert uc.uses_observers
    run = simulate(cfg, sys_, duration=0.3)
    assert "x5h" in run.signals


def test_run_to_timeresponse(cfg):
    run = simulate(cfg, "C1-high", duration=0.5)
    data = run.to_timeresponse()
    assert isinstance(data, ct.TimeResponseData)
    assert list(data.state_labels)[:5] == ["x1", "x2", "P1", "P2", "xc"]
    assert {"x2h", "x4h", "x3h", "x5h"} <= set(data.state_labels)
    assert list(data.input_labels) == ["w", "F", "d1", "d2"]
    assert np.array_equal(data.time, run.time)
    k = list(data.output_labels).index("x1")
    assert np.array_equal(data.outputs[k], run.signals["x1"])
    assert np.array_equal(data.outputs[-1], run.z1)
    assert np.array_equal(data.inputs[1:], disturbance_arrays(run.time,
                                                              scenario_vector(cfg.scenario)))
    df = data.to_pandas()
    assert len(df) == run.time.size and "x1" in df.columns
    assert data.sysname == "C1-high"


def test_a_monte_carlo_study_runs_an_lti_controller_by_its_name(cfg, tmp_path):
    from eha_analysis.analysis.montecarlo import StudySpec, run_study

    name = lti.lti_controller(_pi(), cfg.simulation.dt).name
    spec = StudySpec.with_distributions(name, n=2, seed=1, duration=1.5)
    summary = run_study(spec, tmp_path / "mc", workers=1, progress=False)
    assert summary["controller"] == "PI" and summary["n_ok"] == 2


def test_a_saved_lti_run_reads_back(cfg, tmp_path):
    from eha_analysis.simulation.results import RunResult

    run = simulate(cfg, _pi(), duration=0.2)
    back = RunResult.load(run.save(tmp_path / "pi.nc"))
    assert back.controller == "PI" and type(back.gains) is type(run.gains)
    assert np.array_equal(back.signals["w"], run.signals["w"])


def test_table2_rows_for_an_lti_controller(cfg):
    from eha_analysis.analysis.table2 import extra_rows, run_extra

    name = lti.lti_controller(_pi(), cfg.simulation.dt).name
    runs = run_extra(cfg, [name], duration=3.0, run=simulate)
    rows = extra_rows(cfg, runs)
    assert rows[0]["controller"] == "PI" and rows[0]["paper"] is None
    assert rows[0]["e_max_m"] == runs["PI"].metrics()["e_max_m"] > 1e-5


def test_the_example_runs():
    import doctest

    tests = doctest.DocTestFinder(recurse=False).find(lti.lti_controller, "uc", globs={})
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    for t in tests:
        runner.run(t)
    assert tests[0].examples and runner.failures == 0


def test_table2_takes_an_lti_controller_beside_the_paper_rows(cfg):
    import eha_analysis as eha

    a = eha.run_table2(cfg, duration=2.0, controllers=[_pi("PI-t2")])
    assert [r["controller"] for r in a.extra] == ["PI-t2"]
    row = a.extra[0]
    # its row is the single run's metrics, with no paper value or verdict
    assert row["paper"] is None and "verdict" not in row
    single = simulate(cfg, _pi("PI-t2"), duration=2.0).metrics()
    assert row["e_max_m"] == single["e_max_m"] and row["e_1_m_s"] == single["e_1_m_s"]


def test_a_monte_carlo_study_of_an_lti_controller_runs_in_a_fresh_process(cfg):
    """The study's tasks unpickle where the controller was never registered (a Dask worker,
    a spawned process): its gains carry the matrices and register the same controller there,
    whose rows equal this process's bitwise; the study's identity has the matrices' digest."""
    import multiprocessing as mp
    import pickle
    from concurrent.futures import ProcessPoolExecutor

    from eha_analysis.analysis.montecarlo.spec import MonteCarloStudy, _run_chunk

    # the study takes the LTI system itself (registered under its name)
    spec = MonteCarloStudy.with_distributions(_pi("PIspawn"), n=2, seed=3, duration=0.5)
    assert spec.controller == "PIspawn"
    assert spec.definition()["controller_spec"].startswith("lti:")
    assert pickle.loads(pickle.dumps(spec.gains)) == spec.gains
    here = _run_chunk(spec, [0, 1])
    with ProcessPoolExecutor(1, mp_context=mp.get_context("spawn")) as pool:
        there = pool.submit(_run_chunk, spec, [0, 1]).result(timeout=300)
    assert [r["status"] for r in here] == ["ok", "ok"]
    assert there == here
