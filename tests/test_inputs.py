"""Every defect of the input files, the option values and the size of
the work, replayed through the command line in one process. Each ends in exit code 2 and one
line on stderr naming the item (never a traceback, never a wrong answer with exit 0)."""

import json
import math
import tracemalloc

import pytest

from eha_analysis.analysis import montecarlo, sensitivity
from eha_analysis.core.params import Config, PlantParams, load_config, preset_names
from eha_analysis.infra import budget
from eha_analysis.infra.errors import ParameterError


def one_line_error(result, *words):
    code, out, err = result
    assert code == 2, (code, out, err)
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), err
    assert "Traceback" not in err
    for w in words:
        assert w in lines[0], (w, lines[0])
    return lines[0]


# ----------------------------------------------------------------------------- reading --params
@pytest.mark.parametrize("name, data, words", [
    ("latin1.toml", "[plant]\nK_x = 6200.0  # caf\u00e9\n".encode("latin-1"),
     ["not UTF-8", "byte 0xe9 on line 2", "UTF-8 text in TOML"]),
    ("utf16.toml", "[plant]\nK_x = 6200.0\n".encode("utf-16"), ["UTF-16", "UTF-8 text in TOML"]),
    ("utf16be.toml", "[plant]\nK_x = 6200.0\n".encode("utf-16-be"), ["UTF-16"]),
    ("binary.toml", bytes(range(256)), ["UTF-8 text in TOML"]),
    ("nul.toml", b"[plant]\x00\n", ["NUL bytes", "UTF-8 text in TOML"]),
])
def test_params_file_not_utf8(run_cli, tmp_path, name, data, words):
    path = tmp_path / name
    path.write_bytes(data)
    one_line_error(run_cli("params", "--params", path), "--params", str(path), *words)


def test_params_utf8_with_bom_is_read(run_cli, tmp_path):
    path = tmp_path / "bom.toml"
    path.write_bytes(b"\xef\xbb\xbf[plant]\nK_x = 6200.0\n")
    code, out, err = run_cli("params", "--params", path, "--json")
    assert code == 0 and json.loads(out)["plant"]["K_x"] == 6200.0


def test_params_directory_and_empty_path(run_cli, tmp_path):
    one_line_error(run_cli("params", "--params", tmp_path), "--params", "is a directory")
    one_line_error(run_cli("params", "--params", ""), "--params ''", "empty path")
    one_line_error(run_cli("params", "--params", "   "), "--params", "empty path")


def test_params_unreadable_file(run_cli, toml_file, monkeypatch):
    from eha_analysis.infra import files

    path = toml_file("[plant]\nK_x = 6200.0\n")
    # root reads a chmod-000 file anyway: the denial is raised where the file is opened
    real = files.os.open

    def denied(name, *a, **kw):
        if str(name) == str(path):
            raise PermissionError(13, "Permission denied", str(name))
        return real(name, *a, **kw)

    monkeypatch.setattr(files.os, "open", denied)
    one_line_error(run_cli("params", "--params", path), "--params", "not readable",
                   "permission denied")


@pytest.mark.parametrize("device", ["/dev/zero", "/dev/urandom"])
def test_params_dev_zero_grows_without_end(run_cli, device):
    # read to the end, /dev/zero grew the process to 8.4 GB: a device is never read
    one_line_error(run_cli("params", "--params", device), f"--params '{device}'",
                   "is a character device", "not a file")


def test_params_fifo_blocks_forever(run_cli, tmp_path):
    import os
    import time

    fifo = tmp_path / "params.toml"
    os.mkfifo(fifo)
    t0 = time.perf_counter()
    one_line_error(run_cli("simulate", "--params", fifo), "--params", "named pipe (FIFO)")
    assert time.perf_counter() - t0 < 10.0  # refused before reading, nothing waits for a writer


def test_params_larger_than_the_limit(run_cli, tmp_path):
    from eha_analysis.infra.files import PARAMS_MAX_BYTES

    path = tmp_path / "big.toml"
    path.write_bytes(b"# padding\n" * (PARAMS_MAX_BYTES // 10 + 1))
    one_line_error(run_cli("params", "--params", path), "larger than the 1 MB read at most")


@pytest.mark.parametrize("text", ["a = " + "[" * 5000 + "]" * 5000 + "\n",
                                  "a = " + "{b = " * 3000 + "1" + "}" * 3000 + "\n",
                                  "[plant]\nK_x = " + "[" * 9 + "1" + "]" * 9 + "\n"])
def test_deeply_nested_toml_recursion_error(run_cli, toml_file, text):
    path = toml_file(text)
    one_line_error(run_cli("params", "--params", path), "--params", "nested")
    with pytest.raises(ParameterError, match="nested"):  # eha.load too
        load_config(path)


@pytest.mark.parametrize("text, words", [
    ("controller = 3\n", ["controller = 3", "expected a table [controller]"]),
    ("sensor = \"noisy\"\n", ["sensor = 'noisy'", "expected a table [sensor]"]),
    ("[controller]\nuse_observers = \"no\"\n", ["controller.use_observers = 'no'", "true or false"]),
    ("[controller]\nuse_observers = 0\n", ["controller.use_observers = 0", "true or false"]),
    ("[controller]\nrobust = \"true\"\n", ["controller.robust", "true or false"]),
    ("[controller]\nk1 = \"30\"\n", ["controller.k1 = '30'", "expected a number"]),
    ("[controller]\nk1 = true\n", ["controller.k1 = True", "expected a number"]),
    ("[controller.observer]\nalpha1 = [1, 2]\n", ["controller.observer.alpha1", "a number"]),
    ("[sensor]\nnoise_x1 = {a = 1}\n", ["sensor.noise_x1", "expected a number"]),
    ("[plant]\nK_x = true\n", ["plant.K_x = True", "expected a number"]),
    ("[plant]\nvalve_mode = 1\n", ["plant.valve_mode = 1", "expected a string"]),
    ("[scenario.shock]\nenabled = \"yes\"\n", ["scenario.shock.enabled = 'yes'", "true or false"]),
    ("[scenario]\ntrajectory = 3\n", ["scenario.trajectory = 3", "expected a table"]),
])
def test_wrong_toml_types(run_cli, toml_file, text, words):
    path = toml_file(text)
    one_line_error(run_cli("simulate", "--params", path, "--duration", "0.01", "--engine",
                           "fast"), *words)


# ----------------------------------------------------------------------------- plant ranges
@pytest.mark.parametrize("key, value", [
    ("D_p", 1e-300), ("D_p", 1.0), ("m_L", 1e-300), ("m_L", 1e300), ("beta_e", 1e3),
    ("beta_e", 1e12), ("A_1", 1e-12), ("A_e", 1e3), ("V_c0", 1e-300), ("K_x", 1e300),
    ("V_01", 1e-300), ("stroke", 1e3), ("G_v", 1.0), ("G_v", 1e-300), ("P_s0", 1e12),
    ("dP_relief", 1.0), ("k_stop", 1e300), ("B_m", 1e300), ("c_stop", -1.0),
])
def test_implausible_plant_values_refused(run_cli, toml_file, key, value):
    path = toml_file(f"[plant]\n{key} = {value!r}\n")
    line = one_line_error(run_cli("params", "--params", path), f"plant.{key} = ")
    assert "must be a number" in line and ("[" in line or "<=" in line)  # range and source
    assert line.count("(") >= 2  # where the bounds come from, and the unit


def test_d_p_1e_300_no_longer_tracks_perfectly(run_cli, toml_file):
    # the defect: D_p = 1e-300 reported perfect tracking at a pump speed of 1.5e295 rad/s
    path = toml_file("[plant]\nD_p = 1e-300\n")
    one_line_error(run_cli("simulate", "--params", path, "--engine", "fast", "--duration", "3",
                           "--json"), "plant.D_p = 1e-300", "[1e-09, 0.0001]")


@pytest.mark.parametrize("cmd", [
    ["linearize", "--position", "0.15", "--model", "full", "--json"],
    ["margins", "--json"],
])
@pytest.mark.parametrize("m_L", ["1e-300", "1e300"])
def test_linear_models_with_absurd_mass(run_cli, toml_file, cmd, m_L):
    path = toml_file(f"[plant]\nm_L = {m_L}\n")
    one_line_error(run_cli(*cmd, "--params", path), "plant.m_L", "[0.1, 100000]")


def test_ranges_accept_every_shipped_and_study_value():
    for name in preset_names():
        load_config(name)
    base = Config()
    # the Monte Carlo defaults at both ends of each distribution
    for path, d in montecarlo.DEFAULT_DISTRIBUTIONS.items():
        table, key = path.split(".", 1)
        if table == "sensor":
            continue
        for v in (d["low"], d["high"]):
            nested = {table: {key: v}} if "." not in key else \
                {table: {key.split(".")[0]: {key.split(".")[1]: v}}}
            base.with_overrides(nested)
    # the tornado's ends, the depths 0 .. MAX_DEPTH, calibrate's D_p bounds, the tests' values
    for key, (lo, hi) in sensitivity.TORNADO_RANGES.items():
        if key == "depth":
            for depth in (lo, hi, sensitivity.MAX_DEPTH):
                sensitivity.apply_value(base, "depth", depth)
        else:
            for f in (lo, hi):
                sensitivity.apply_value(base, key, getattr(base.plant, key) * f)
    for key, v in (("D_p", 1e-8), ("D_p", 1e-5), ("G_v", 1e-12), ("G_v", 1e-5), ("G_v", 1e-8),
                   ("dP_relief", 5e4), ("beta_e", 2e9), ("V_01", 3e-5), ("K_x", 1550.0),
                   ("K_x", 31000.0), ("K_x", 500.0), ("K_x", 20000.0)):
        base.with_overrides({"plant": {key: v}})


def test_model_copy_of_a_plant_at_the_bottom_of_a_range():
    # beta_e at its lower bound: the controller's copy (0.95 of it) is derived, not checked
    cfg = Config(plant=PlantParams(beta_e=1e7))
    assert cfg.controller_model.beta_e == pytest.approx(0.95e7, rel=1e-15)
    assert cfg.controller_model.B_m == 0.95 * 2000.0


def test_range_text_is_in_the_generated_docs():
    assert "Allowed: a number > 0 in [1e-09, 0.0001] (0.006 to 630 cm^3/rev" in \
        PlantParams.__doc__


# ----------------------------------------------------------------------------- option values
@pytest.mark.parametrize("value", ["-5", "0", "nan", "inf", "-inf"])
def test_w_max_must_be_positive_and_finite(run_cli, value):
    one_line_error(run_cli("simulate", "--engine", "fast", "--duration", "0.05",
                           f"--w-max={value}"), "--w-max", "finite number > 0")


def test_w_max_positive_is_applied(run_cli):
    code, out, _ = run_cli("simulate", "--engine", "fast", "--duration", "1.5", "--w-max",
                           "50", "--json")
    assert code == 0 and json.loads(out)["e_max_m"] > 0


@pytest.mark.parametrize("cmd", [
    ["simulate", "--engine", "fast"], ["table2"], ["theorem2"], ["theorem1"],
    ["montecarlo", "--controller", "C4", "--n", "2", "--out", "OUT"],
    ["sensitivity", "--param", "K_x", "--values", "3100"],
])
def test_duration_below_one_sample(run_cli, tmp_path, cmd):
    cmd = [str(tmp_path / "mc") if c == "OUT" else c for c in cmd]
    one_line_error(run_cli(*cmd, "--duration", "0.0005"), "--duration 0.0005",
                   "at least one sample")


def test_open_loop_duration_below_one_sample(run_cli):
    one_line_error(run_cli("open-loop", "--speed", "10", "--duration", "0.0005"),
                   "--duration 0.0005", "at least one sample")


@pytest.mark.parametrize("argv, words", [
    (["observer-poles", "--eps", "1e-300"], ["--eps 1e-300", "l1 = alpha1/eps1"]),
    (["observer-poles", "--alpha1", "1e200"], ["--alpha1 1e+200", "outside [1e-09, 1e+12]"]),
    (["observer-poles", "--alpha2", "1e300"], ["l2 = alpha2/eps1^2"]),
    (["observer-poles", "--eps", "1e300"], ["--eps 1e+300", "l1 = alpha1/eps1"]),
    (["observer-poles", "--dt", "1e-300"], ["--dt 1e-300", "sample time"]),
    (["observer-poles", "--dt", "1e300"], ["--dt 1e+300", "sample time"]),
    (["observer-poles", "--tracking", "--eps-values", "0.005,1e-300"], ["--eps-values 1e-300"]),
    (["theorem1", "--alpha1", "1e200"], ["observer.alpha1 = 1e+200", "l1"]),
    (["theorem1", "--eps", "1e-300"], ["observer.eps1 = 1e-300", "l1"]),
    (["theorem1", "--settle", "nan"], ["--settle nan"]),
    (["theorem1", "--study", "--study-eps", "1e-300"], ["--study-eps 1e-300"]),
])
def test_observer_gains_that_overflow(run_cli, argv, words):
    one_line_error(run_cli(*argv), *words)


def test_unstable_implemented_observer_prints_no_nan(run_cli):
    code, out, err = run_cli("observer-poles", "--dt", "0.5")
    assert code == 0 and "UNSTABLE" in out
    assert "nan" not in out.lower().replace("unstable", "")


# ----------------------------------------------------------------------------- size of the work
@pytest.fixture
def small_machine(monkeypatch):
    """A machine with 16 GB available (the estimates do not depend on the test machine)."""
    monkeypatch.setattr(budget, "available_memory", lambda: 16e9)


def test_dt_1e_7_refused_with_the_estimate(run_cli, toml_file, small_machine):
    path = toml_file("[simulation]\ndt = 1e-7\n")
    line = one_line_error(run_cli("simulate", "--params", path, "--engine", "fast"),
                          "simulate C1-high", "3e+08 samples", "GB of memory",
                          "too large for this machine", "--yes-large")
    assert "16.0 GB available" in line
    # a short run still draws the sensor noise of the whole scenario (3e8 samples, 19 GB)
    one_line_error(run_cli("simulate", "--params", path, "--engine", "fast", "--duration",
                           "0.002"), "20000 samples (and for each the sensor-noise table of "
                   "the whole scenario, simulation.duration: 3e+08 samples", "GB of memory",
                   "too large")


@pytest.mark.parametrize("duration, words", [
    ("1e308", ["unbounded", "beyond any number of samples"]),
    ("1e6", ["1e+09 samples", "all the memory and swap of this machine"]),
])
@pytest.mark.parametrize("cmd", [["simulate", "--engine", "fast"], ["table2", "--engine", "fast"],
                                 ["montecarlo", "--controller", "C4", "--n", "2", "--out", "OUT"]])
def test_yes_large_on_impossible_work_overflowerror_or_memory_error(run_cli, toml_file, tmp_path,
                                                                    duration, words, cmd):
    # --yes-large on a duration of 1e308: OverflowError; on 1e6 s: numpy's memory error
    path = toml_file(f"[simulation]\nduration = {duration}\n")
    cmd = [str(tmp_path / "out") if c == "OUT" else c for c in cmd]
    one_line_error(run_cli(*cmd, "--params", path, "--yes-large"),
                   "cannot run here even with --yes-large", *words)
    code, out, err = run_cli("open-loop", "--speed", "10", "--duration", duration, "--yes-large")
    one_line_error((code, out, err), "cannot run here even with --yes-large")


def test_report_size_refusal_reads_3_runs_of_3e3_samples_1_9_tb(run_cli, toml_file, tmp_path,
                                                                small_machine):
    # "3 runs of 3e+03 samples ... 1.9 TB": the noise tables of the whole scenario (1e6 s)
    # were counted once per kept run, and the message did not say what the memory was for
    path = toml_file("[simulation]\nduration = 1e6\n")
    line = one_line_error(run_cli("report", "--quick", "--params", path, "--out",
                                  tmp_path / "r"), "report: 3 runs of 3000 samples (and for "
                          "each the sensor-noise table of the whole scenario, simulation."
                          "duration: 1e+09 samples, 64.0 GB)")
    assert "TB" not in line and "64.1 GB of memory" in line


def test_open_loop_duration_1e9_refused(run_cli, small_machine):
    one_line_error(run_cli("open-loop", "--speed", "10", "--duration", "1e9"),
                   "open-loop --duration 1e+09", "1e+12 samples", "PB of memory",
                   "time", "> 24 h")


@pytest.mark.parametrize("cmd", [
    ["table2"], ["figures", "--out", "OUT"], ["theorem2"], ["theorem1"],
    ["sensitivity", "--param", "K_x", "--values", "3100"], ["observer-poles", "--tracking"],
    ["montecarlo", "--controller", "C4", "--n", "2", "--out", "OUT"],
    ["report", "--out", "OUT"],
])
def test_every_running_command_estimates_first(run_cli, toml_file, tmp_path, small_machine,
                                               cmd):
    path = toml_file("[simulation]\ndt = 1e-7\n")
    cmd = [str(tmp_path / "out") if c == "OUT" else c for c in cmd]
    one_line_error(run_cli(*cmd, "--params", path), "too large for this machine",
                   "of memory", "--yes-large")
    assert not (tmp_path / "out").exists() or not any((tmp_path / "out").iterdir())


def test_yes_large_runs_what_would_be_refused(run_cli, monkeypatch):
    monkeypatch.setattr(budget, "available_memory", lambda: 1000.0)  # 1 kB left
    one_line_error(run_cli("simulate", "--engine", "fast", "--duration", "0.01"),
                   "memory", "1.0 kB available")
    code, out, err = run_cli("simulate", "--engine", "fast", "--duration", "0.01", "--yes-large",
                             "--json")
    assert code == 0, err


def test_montecarlo_of_1e8_runs_refused_at_once(run_cli, tmp_path, small_machine):
    line = one_line_error(run_cli("montecarlo", "--controller", "C4", "--n", "100000000",
                                  "--out", tmp_path / "mc", "--workers", "1"),
                          "--n 100000000", "too large for this machine", "--yes-large")
    assert "per run (measured)" in line


def test_memory_estimate_bounds_the_measured_peak():
    # budget.COSTS: above tracemalloc's peak of a fast run, and within 4x of it
    from eha_analysis.simulation import engine, stiffness

    cfg = Config()
    engine.simulate(cfg, "C1-high", duration=0.05)  # compiled and cached before measuring
    tracemalloc.start()
    try:
        engine.simulate(cfg, "C1-high", duration=5.0)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    est = budget.estimate("x", budget.steps_of(5.0, cfg.simulation.dt),
                          stiffness.for_config(cfg).substeps, "fast",
                          table_steps=budget.steps_of(cfg.simulation.duration, cfg.simulation.dt))
    run_bytes = est.memory_bytes - budget.FIXED_BYTES
    assert peak <= est.memory_bytes and run_bytes <= 4 * peak, (peak, est.memory_bytes)


def test_estimate_messages_are_finite_for_absurd_sizes():
    est = budget.estimate("x", 1e300, 10000, "python-control", runs=10 ** 9, kept=10 ** 9)
    with pytest.raises(ParameterError, match="too large for this machine"):
        budget.check(est)
    assert budget.fmt_seconds(math.inf) == "forever" and budget.fmt_bytes(1e30) == "1e+30 B"


def _unchecked(cfg, **plant):
    """``cfg`` with plant values set past the validation (as a parameter set at the edge of
    double precision would reach the analyses if a range let it through)."""
    import copy

    pl = copy.copy(cfg.plant)
    for k, v in plant.items():
        object.__setattr__(pl, k, v)
    out = copy.copy(cfg)
    object.__setattr__(out, "plant", pl)
    return out


@pytest.mark.filterwarnings("ignore::RuntimeWarning")
def test_linear_analyses_refuse_non_finite_numbers_themselves(monkeypatch):
    from eha_analysis.analysis import linear, margins
    from eha_analysis.analysis.linear import points

    # the entry check (core.validate.rebuilt) refuses such a set first (see the API tests
    # below); switched off here, the analyses' own guards must still hold
    monkeypatch.setattr(points, "rebuilt", lambda obj: obj)
    tiny, huge = _unchecked(Config(), m_L=1e-300), _unchecked(Config(), m_L=1e300)
    with pytest.raises(ParameterError, match="linearize --model full at x1 = 0.15 m: the "
                                             "linear model has non-finite coefficients"):
        linear.linearization_summary(tiny, 0.15, "extend", "full")
    for cfg, why in ((tiny, "ValueError"), (huge, "LinAlgError")):
        with pytest.raises(ParameterError, match=f"margins C1-high at x1 = 0.15 m: the loop "
                                                 f"cannot be analysed numerically \\({why}"):
            margins.loop_study(cfg, ["C1-high"], [0.15], None, progress=False)


def test_table2_of_one_sample_runs_with_finite_numbers(run_cli):
    # a run shorter than the oscillation index's 25 ms smoothing window (np.convolve raised)
    code, out, err = run_cli("table2", "--engine", "fast", "--duration", "0.001", "--json")
    assert code == 0, err
    data = json.loads(out)
    assert len(data["rows"]) == 5
    for row in data["rows"]:
        assert math.isfinite(row["e_max_m"]) and row["e_max_m"] >= 0.0


@pytest.mark.parametrize("argv, words", [
    (("simulate", "--duration", "abc"), ("eha-analysis simulate:", "--duration", "'abc'")),
    (("montecarlo", "--n", "ten"), ("eha-analysis montecarlo:", "--n", "'ten'")),
    (("bogus",), ("eha-analysis:", "invalid choice: 'bogus'")),
])
def test_option_type_errors_are_one_line(capsys, argv, words):
    # argparse's own errors (a value of the wrong type, an unknown command): one line, exit 2
    from eha_analysis.cli import main

    with pytest.raises(SystemExit) as info:
        main(list(argv))
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("error: ") and "--help" in err
    for w in words:
        assert w in err


def test_calibrate_estimates_its_work_before_the_fit(run_cli, tmp_path):
    # 30 evaluations x (1 + 1 parameter) x 5 controllers = 300 runs of 3e8 samples at
    # dt = 0.1 us: beyond the 24 h cap and any memory
    path = tmp_path / "fine.toml"
    path.write_text("[simulation]\ndt = 1e-7\n", encoding="utf-8")
    code, out, err = run_cli("calibrate", "--fit", "D_p=1e-8:1e-5", "--params", path)
    assert code == 2 and out == "" and err.count("\n") == 1, err
    assert err.startswith("error: calibrate: 300 runs of 3e+08 samples") and "--yes-large" in err


@pytest.mark.parametrize("argv", [("calibrate", "--fit", "D_p=1e-8:1e-5", "--controller", "C4",
                                   "--data"), ("depth", "--temperature-profile")])
def test_data_files_fifo_and_device_are_never_read(run_cli, tmp_path, argv):
    import os

    fifo = tmp_path / "rig.csv"
    os.mkfifo(fifo)
    one_line_error(run_cli(*argv, fifo), "named pipe (FIFO)")
    one_line_error(run_cli(*argv[:-1], argv[-1], "/dev/zero"),
                   "/dev/zero" if argv[0] == "depth" else "unknown file type")


# ----------------------------------------------------------------------------- --workers
def test_workers_has_no_cap_montecarlo_spawned_thousands(run_cli, tmp_path):
    # montecarlo --n 100 --workers 100000 had 2531 worker processes after 70 s
    import time

    t0 = time.perf_counter()
    line = one_line_error(run_cli("montecarlo", "--controller", "C4", "--n", "100",
                                  "--workers", "100000", "--out", tmp_path / "mc"),
                          "--workers 100000", "cores", "--yes-large")
    assert time.perf_counter() - t0 < 10.0 and "never more than the tasks" in line
    assert not (tmp_path / "mc").exists()
    for cmd in (["sensitivity", "--param", "K_x", "--values", "3100,6200"],
                ["calibrate", "--fit", "D_p=1e-8:1e-5", "--cells", "C4.e_max"]):
        one_line_error(run_cli(*cmd, "--workers", "100000"), "--workers 100000", "cores")


def test_workers_with_yes_large_capped_at_the_tasks():
    from eha_analysis.infra.parallel import LocalExecutor, run_tasks

    with pytest.raises(ParameterError, match="--workers 100000: more worker processes"):
        LocalExecutor(100000)
    ex = LocalExecutor(100000, allow_large=True)
    with run_tasks(pow, {k: (k, 2) for k in range(3)}, ex) as results:
        assert sorted(results) == [(0, 0), (1, 1), (2, 4)]
        assert ex.workers == 3 and len(ex._pool._pool) == 3  # three processes, not 100000
    ex.close()


def test_montecarlo_plan_names_the_capped_workers(run_cli, tmp_path):
    code, out, err = run_cli("montecarlo", "--controller", "C4", "--n", "3", "--workers",
                             "100000", "--yes-large", "--duration", "1.0", "--out",
                             tmp_path / "mc", "--no-figures", "--json")
    assert code == 0, err
    assert "3 to run) on 2 workers" in err, err  # the first here, the other 2 in 2 processes


# ----------------------------------------------------------------------------- the API
def test_linearize_full_with_a_huge_force_linalgerror(run_cli):
    # two fuzz seeds hit a numpy LinAlgError traceback at --force 1e82 to 1e300
    for force in ("1e82", "1e300", "-1e300"):
        one_line_error(run_cli("linearize", "--position", "0.15", "--model", "full",
                               f"--force={force}", "--json"), "--force", "within +-4.989e+04 N",
                       "dP_relief")
    code, out, err = run_cli("linearize", "--position", "0.15", "--model", "full", "--force",
                             "4e4", "--json")
    assert code == 0 and json.loads(out)["force_N"] == 4e4, err  # inside the relief limit


def test_api_simulate_with_gains_of_another_controller_runs_it_under_the_wrong_name():
    # eha.simulate(cfg, "C1-high", gains=eha.controller_gains("C4")) ran C4 and labelled it C1-high
    import eha_analysis as eha

    for engine in ("fast", "python-control"):
        with pytest.raises(ParameterError, match=r"gains = PIDGains\(\.\.\.\): the gains of C4, "
                                                 r"not of C1-high \(which takes Backstepping"):
            eha.simulate(Config(), "C1-high", gains=eha.controller_gains("C4"), engine=engine,
                         duration=0.1)
    with pytest.raises(ParameterError, match="the gains of C1-high / C1-low / C2 / C2-plain, "
                                             "not of C5"):
        eha.MonteCarloStudy("C5", n=2, gains=eha.controller_gains("C2"))
    run = eha.simulate(Config(), "C1-high", gains=eha.controller_gains("C1-low"), duration=0.1)
    assert run.controller == "C1-high"  # the same type: C1-high run with other gains


def test_api_open_loop_of_zero_duration_indexerror():
    import eha_analysis as eha

    with pytest.raises(ParameterError, match=r"duration = 0.0: must be a finite number > 0"):
        eha.open_loop(Config(), 10, 0.0)
    with pytest.raises(ParameterError, match=r"duration = 0.0005: must be at least one sample"):
        eha.open_loop(Config(), 10, 0.0005)
    with pytest.raises(ParameterError, match=r"speed = nan"):
        eha.open_loop(Config(), math.nan, 1.0)


def test_api_linearize_force_nan_returns_a_model_whose_summary_raises():
    import eha_analysis as eha

    for model_name in ("full", "control"):
        with pytest.raises(ParameterError, match=r"force = nan: must be a finite number \[N\]"):
            eha.linearize(Config(), 0.15, force=math.nan, model_name=model_name)


@pytest.mark.parametrize("engine", ["fast", "python-control"])
def test_api_w_max_nan_means_no_limit(engine):
    # the command line refused --w-max nan; the API ran without a limit
    import eha_analysis as eha

    for w_max in (math.nan, math.inf, -5.0, 0.0):
        with pytest.raises(ParameterError, match=rf"w_max = {w_max!r}: the motor speed limit "
                                                 "must be a finite number > 0"):
            eha.simulate(Config(), "C4", w_max=w_max, engine=engine, duration=0.1)


def test_api_run_with_a_negative_mass_bypassing_validation_returns_results():
    import copy

    import eha_analysis as eha

    cfg = copy.deepcopy(Config())
    object.__setattr__(cfg.plant, "m_L", -100.0)  # past PlantParams' own check
    for call in (lambda: eha.simulate(cfg, "C1-high", duration=0.1),
                 lambda: eha.simulate(cfg, "C1-high", duration=0.1, engine="python-control"),
                 lambda: eha.open_loop(cfg, 10.0, 0.1),
                 lambda: eha.linearize(cfg, 0.15),
                 lambda: eha.MonteCarloStudy("C4", n=2, base=cfg)):
        with pytest.raises(ParameterError, match=r"plant.m_L = -100.0: must be a number > 0"):
            call()
    with pytest.raises(ParameterError, match="cfg = dict: expected a Config"):
        eha.simulate({"plant": {}}, "C4", duration=0.1)


@pytest.mark.parametrize("argv, words", [
    (["sensitivity", "--no-runs", "--param", "K_x", "--values",
      ",".join(str(3000 + i) for i in range(15000))],
     ["sensitivity --param K_x: gamma and linear quantities: 15000 values at"]),
    (["margins", "--positions", ",".join(f"{0.01 + i * 2.8e-5:.6f}" for i in range(10000))],
     ["margins: 30000 loops at"]),
])
def test_sweeps_of_15000_values_and_10000_positions_start_without_an_estimate(
        run_cli, monkeypatch, argv, words):
    # both started without an estimate or a progress bar (hours of work): now each measures
    # one item, prints its plan or, beyond the cap, refuses in one line (cap lowered here)
    monkeypatch.setattr(budget, "MAX_HOURS", 0.01)
    one_line_error(run_cli(*argv), *words, "(measured)", "more than 0.01 h", "--yes-large")


def test_sweep_plan_line_and_yes_large(monkeypatch, capsys):
    plans = []
    budget.plan_sweep("margins", 30000, 0.6, "loop", log=plans.append)
    assert plans == ["margins: plan: 30000 loops, about 5.0 h (600.0 ms per loop, measured)"]
    monkeypatch.setattr(budget, "MAX_HOURS", 1.0)
    with pytest.raises(ParameterError, match="about 5.0 h, more than 1 h; pass --yes-large"):
        budget.plan_sweep("margins", 30000, 0.6, "loop")
    assert budget.plan_sweep("margins", 30000, 0.6, "loop", allow_large=True) == 18000.0


# ----------------------------------------------------------------------------- found by the campaign
def test_trajectory_move_of_1e_300_s_zerodivisionerror(run_cli, toml_file):
    # benchmarks/fuzz.py, seed 4242: T_extend = 1e-300 passed "> 0"; the reference's jerk
    # d/T^3 divided by zero inside the compiled loop (a traceback)
    for key in ("T_extend", "T_retract"):
        path = toml_file(f"[scenario.trajectory]\n{key} = 1e-300\n")
        one_line_error(run_cli("simulate", "--engine", "fast", "--params", path),
                       f"scenario.trajectory.{key} = 1e-300", "[0.001, 1e+06]", "1 ms sample")


def test_sensor_noise_of_1e300_overflows_with_a_warning(run_cli, toml_file):
    # noise_x1 = 1e300: a RuntimeWarning (overflow in the noise table), then a run that
    # "diverged" with the closed loop blamed
    path = toml_file("[sensor]\nnoise_x1 = 1e300\n")
    one_line_error(run_cli("simulate", "--engine", "fast", "--params", path),
                   "sensor.noise_x1 = 1e+300", "<= 10 (m;")


def test_observer_eps1_of_1e154_overflowerror(run_cli):
    # benchmarks/fuzz.py, seed 4242: --gain observer.eps1=1.34e154 passed "> 0" and
    # l2 = alpha2/eps1^2 overflowed (OverflowError traceback)
    one_line_error(run_cli("simulate", "--engine", "fast", "--duration", "0.001", "--gain",
                           "observer.eps1=1.3407807929942597e+154"),
                   "observer.eps1 = 1.3407807929942597e+154", "l1 = alpha1/eps1",
                   "outside [1e-09, 1e+12]")
    one_line_error(run_cli("simulate", "--engine", "fast", "--duration", "0.001", "--gain",
                           "observer.eps1=1e-300"), "l1 = alpha1/eps1 = 1.08e+301")
