"""Monte Carlo study: distributions, reproducibility, resume, Dask, CLI errors."""

import json

import numpy as np
import pytest
from conftest import FULL

from eha_analysis.analysis import montecarlo as mc
from eha_analysis.core.params import Config
from eha_analysis.infra.errors import ParameterError
from eha_analysis.infra.parallel import DaskExecutor

N = 40 if FULL else 6
DURATION = 30.0 if FULL else 1.5  # s: the move starts at 1 s


def spec(controller="C1-high", n=N, seed=3, table=None):
    dists, cm = mc.parse_distributions(table)
    return mc.MonteCarloStudy(controller, n, seed=seed, dists=dists, controller_model=cm,
                        duration=DURATION)


def rows(out):
    return [r for _, r in sorted(mc.read_rows(out / mc.RUNS_FILE).items())]


def stats(summary):
    return {k: v for k, v in summary.items() if k not in ("timing", "figures")}


# ----------------------------------------------------------------------------- distributions
@pytest.mark.parametrize("table, match", [
    ({"beta_e": {"dist": "gauss", "mean": 7e8, "std": 1e7}}, r"montecarlo.plant.beta_e: dist = 'gauss'"),
    ({"beta_e": {"dist": "uniform", "low": 7e8}}, r"montecarlo.plant.beta_e: .*'high' is missing"),
    ({"B_m": {"dist": "uniform", "low": 3.0, "high": 1.0}}, r"montecarlo.plant.B_m: low = 3.0 > high"),
    ({"C_i": {"dist": "normal", "mean": 1e-11, "std": -1.0}}, r"montecarlo.plant.C_i: std"),
    ({"C_i": {"dist": "uniform", "low": 0, "high": "big"}}, r"montecarlo.plant.C_i: high = 'big'"),
    ({"C_i": {"dist": "uniform", "low": 0, "high": 1, "mode": 2}}, r"unknown key 'mode'"),
    ({"plant": {"beta": {"dist": "fixed", "value": 1.0}}}, r"montecarlo.plant.beta: .*did you mean 'beta_e'"),
    ({"sensor": {"seed": 3}}, r"montecarlo.sensor.seed: unknown sensor field"),
    ({"simulation": {"dt": 1e-3}}, r"simulation settings cannot be uncertain"),
    ({"controller_model": "exact"}, r"controller_model = 'exact'"),
])
def test_malformed_distribution_specs_name_the_field(table, match):
    with pytest.raises(ParameterError, match=match):
        mc.parse_distributions(table)


def test_out_of_range_sample_names_run_and_field():
    s = spec(table={"beta_e": {"dist": "normal", "mean": 1e8, "std": 5e8}}, n=50)
    with pytest.raises(ParameterError, match=r"montecarlo run \d+: plant.beta_e = -"):
        for i in range(s.n):
            s.build(i)


def test_samples_follow_the_table_and_hold_the_controller_model():
    table = {"defaults": False, "beta_e": {"dist": "uniform", "low": 6e8, "high": 8e8},
             "scenario": {"load": {"amplitude": 250.0}}, "noise_x1": {"dist": "fixed", "value": 2e-6}}
    s = spec(table=table, n=20)
    assert [d.path for d in s.dists] == ["plant.beta_e", "scenario.load.amplitude",
                                         "sensor.noise_x1"]
    nominal = Config().controller_model
    for i in range(s.n):
        cfg, sensor, params, seed = s.build(i)
        assert 6e8 <= cfg.plant.beta_e <= 8e8 and cfg.scenario.load.amplitude == 250.0
        assert sensor.noise_x1 == 2e-6 and sensor.seed == seed
        assert cfg.controller_model.beta_e == pytest.approx(nominal.beta_e, rel=1e-15)
    assert s.sample(4) == s.sample(4) and s.sample(4) != s.sample(5)
    scaled = spec(table={**table, "controller_model": "scaled"}, n=2)
    cfg = scaled.build(0)[0]
    assert cfg.controller_model.beta_e == pytest.approx(0.95 * cfg.plant.beta_e)


def test_order_statistics_interval_covers_the_quantile():
    x = np.sort(np.random.default_rng(1).uniform(size=200))
    lo, hi, cov = mc.quantile_ci(x, 0.5)
    assert lo < 0.5 < hi and cov >= 0.95
    lo, hi, cov = mc.quantile_ci(x[:10], 0.95)
    assert hi is None  # ten runs cannot bound the 95th percentile from above


# ----------------------------------------------------------------------------- studies
def test_same_seed_same_study_and_paired_plants(tmp_path):
    a = mc.montecarlo(spec(), tmp_path / "a", workers=1, progress=False)
    b = mc.montecarlo(spec(), tmp_path / "b", workers=1, progress=False)
    assert rows(tmp_path / "a") == rows(tmp_path / "b") and stats(a) == stats(b)
    assert a["n_ok"] == N and set(a["metrics"]) == set(mc.METRICS)
    mc.montecarlo(spec("C5"), tmp_path / "c", workers=1, progress=False)
    # same seed: every controller sees the same plants and noise seeds
    assert [r["params"] for r in rows(tmp_path / "c")] == [r["params"] for r in rows(tmp_path / "a")]
    d = mc.montecarlo(spec(seed=4), tmp_path / "d", workers=1, progress=False)
    assert d["metrics"]["e_max_m"] != a["metrics"]["e_max_m"]


def test_interrupted_study_resumed_equals_uninterrupted(tmp_path):
    full = mc.montecarlo(spec(), tmp_path / "full", workers=2, progress=False)

    def stop(n_done):
        if n_done >= 2:
            raise KeyboardInterrupt

    part = tmp_path / "part"
    with pytest.raises(KeyboardInterrupt):
        mc.montecarlo(spec(), part, workers=1, chunk=1, progress=False, on_chunk=stop)
    assert len(rows(part)) == 2  # nothing computed was lost
    with open(part / mc.RUNS_FILE, "a") as fh:  # a write torn by the interruption
        fh.write('{"i": 5, "params": {"plant.B')
    with pytest.raises(ParameterError, match="--resume"):
        mc.montecarlo(spec(), part, workers=1, progress=False)
    with pytest.raises(ParameterError, match=r"different study: seed \(study.json: 3, this run: 9\)"):
        mc.montecarlo(spec(seed=9), part, workers=1, progress=False, resume=True)
    resumed = mc.montecarlo(spec(), part, workers=1, progress=False, resume=True)
    assert resumed["timing"]["runs_this_call"] == N - 2
    assert rows(part) == rows(tmp_path / "full") and stats(resumed) == stats(full)


def test_damaged_middle_row_rerun_equals_uninterrupted(tmp_path):
    """One corrupt line in the middle of runs.jsonl: only its run is rerun (it used to drop
    every row after it); the resumed study equals the uninterrupted one."""
    full = mc.montecarlo(spec(), tmp_path / "full", workers=1, progress=False)
    part = tmp_path / "part"
    part.mkdir()
    for name in (mc.STUDY_FILE, mc.RUNS_FILE):
        (part / name).write_bytes((tmp_path / "full" / name).read_bytes())
    lines = (part / mc.RUNS_FILE).read_bytes().splitlines(keepends=True)
    lines[2] = lines[2][:60] + b"\n"  # a torn write in the middle (e.g. two writers)
    (part / mc.RUNS_FILE).write_bytes(b"".join(lines))
    log = []
    resumed = mc.montecarlo(spec(), part, workers=1, progress=False, resume=True, log=log.append)
    assert resumed["timing"]["runs_this_call"] == 1
    assert log[0].startswith(f"warning: {part / mc.RUNS_FILE} line 3: invalid JSON")
    assert rows(part) == rows(tmp_path / "full") and stats(resumed) == stats(full)


def test_dask_local_cluster_equals_local_processes(tmp_path):
    distributed = pytest.importorskip("distributed")
    local = mc.montecarlo(spec("C4"), tmp_path / "local", workers=2, progress=False)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False,
                                  dashboard_address=":0") as cluster:
        with DaskExecutor(cluster.scheduler_address) as ex:
            assert ex.workers == 2
            dask = mc.montecarlo(spec("C4"), tmp_path / "dask", executor=ex, progress=False)
    assert rows(tmp_path / "dask") == rows(tmp_path / "local") and stats(dask) == stats(local)


def test_dask_worker_processes_equal_local(tmp_path):
    distributed = pytest.importorskip("distributed")

    local = mc.montecarlo(spec("C5"), tmp_path / "local", workers=1, progress=False)
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                                  dashboard_address=":0") as cluster:
        with DaskExecutor(cluster.scheduler_address) as ex:
            dask = mc.montecarlo(spec("C5"), tmp_path / "dask", executor=ex, progress=False)
    assert rows(tmp_path / "dask") == rows(tmp_path / "local") and stats(dask) == stats(local)


# ----------------------------------------------------------------------------- CLI
def test_cli_runs_a_study_and_writes_files(run_cli, tmp_path, toml_file):
    params = toml_file('[montecarlo]\nbeta_e = {dist = "uniform", low = 6e8, high = 8e8}\n'
                       'C_i = {dist = "loguniform", low = 1e-14, high = 2.4e-11}\n')
    out = tmp_path / "mc"
    code, stdout, err = run_cli("montecarlo", "--controller", "C1-low", "--n", 4, "--out", out,
                                "--duration", DURATION, "--workers", 1, "--params", params,
                                "--json")
    assert code == 0, err
    s = json.loads(stdout)
    assert s["n_ok"] == 4 and s["worst"]["e_max_m"]["params"]["plant.C_i"] > 0
    assert "quantiles" in s["ci_method"] and "bootstrap" in s["ci_method"]["mean"]
    assert len((out / mc.RUNS_FILE).read_text().splitlines()) == 4
    for suffix in ("svg", "png"):
        assert (out / f"mc_C1-low_metrics.{suffix}").exists()
        assert (out / f"mc_C1-low_sensitivity.{suffix}").exists()
    code, stdout, _ = run_cli("montecarlo", "--controller", "C1-low", "--n", 5, "--out", out,
                              "--duration", DURATION, "--workers", 1, "--params", params,
                              "--resume", "--no-figures")
    assert code == 0 and "5/5 runs" in stdout and "1 runs in" in stdout


@pytest.mark.parametrize("argv, text", [
    (["--n", "0"], "--n 0"),
    (["--n", "-3"], "--n -3"),
    (["--n", "2", "--workers", "0"], "--workers 0"),
    (["--n", "2", "--dask-scheduler", "tcp://127.0.0.1:9"], "--dask-scheduler tcp://127.0.0.1:9"),
    (["--n", "2", "--duration", "99"], "--duration 99"),
])
def test_cli_bad_inputs_exit_2_with_one_line(run_cli, tmp_path, argv, text):
    code, out, err = run_cli("montecarlo", "--controller", "C4", "--out", tmp_path / "x", *argv)
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and err.startswith("error: ") and text in err


def test_cli_malformed_distribution_file_exits_2(run_cli, tmp_path, toml_file):
    params = toml_file('[montecarlo]\nP_s0 = {dist = "uniform", low = 1e6}\n')
    code, out, err = run_cli("montecarlo", "--controller", "C4", "--n", 3, "--out",
                             tmp_path / "x", "--params", params)
    assert code == 2 and out == "" and err.count("\n") == 1
    assert "montecarlo.plant.P_s0" in err and "'high' is missing" in err
