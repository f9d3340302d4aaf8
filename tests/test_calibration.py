"""Calibration: recovery from a synthetic measured series, Table 2 fits, the shipped preset,
the TOML writer, bad input, and the parallel Jacobian."""

import json
import math
import tomllib

import numpy as np
import pandas as pd
import pytest

from eha_analysis.analysis import calibration as cal
from eha_analysis.core.params import Config, load_config, preset_path
from eha_analysis.simulation import engine
from eha_analysis.simulation.sensors import SensorParams

#: The synthetic rig: C4 on a plant whose D_p and load differ from the paper preset's
#: (1.6e-7 m^3/rad, 200 N), sensors with noise 1 um and 2 kPa, the first 4 s (the move
#: and the load start at 1 s).
TRUE = {"plant": {"D_p": 3.0e-7}, "scenario": {"load": {"amplitude": 260.0}}}
NOISE = SensorParams(noise_x1=1e-6, noise_P=2e3, seed=1)
SERIES_S = 4.0
SIGMA = ["--sigma", "x1=1e-6", "--sigma", "P1=2e3", "--sigma", "P2=2e3"]
FIT2 = ["--fit", "D_p=1e-8:1e-5", "--fit", "scenario.load.amplitude=0:1000"]


@pytest.fixture(scope="module")
def rig_csv(tmp_path_factory):
    """What a test rig logs: time, x1 (measured y1), P1, P2 (measured), w; every 1 ms."""
    run = engine.simulate(Config().with_overrides(TRUE), "C4", sensor=NOISE, duration=SERIES_S)
    s = run.signals
    path = tmp_path_factory.mktemp("rig") / "rig.csv"
    pd.DataFrame({"time": run.time, "x1": s["y1"], "P1": s["P1m"], "P2": s["P2m"],
                  "w": s["w"]}).to_csv(path, index=False)
    return path


def fit_json(run_cli, *argv):
    code, out, err = run_cli("calibrate", *argv, "--workers", 1, "--json")
    assert code == 0, err
    return json.loads(out)


def by_name(doc):
    return {p["name"]: p for p in doc["parameters"]}


# ----------------------------------------------------------------------------- a series
@pytest.mark.parametrize("mode", [["--controller", "C4", "--signals", "x1,P1,P2"],
                                  ["--input", "w"]], ids=["closed-loop", "open-loop"])
def test_series_fit_recovers_the_true_values_within_its_intervals(run_cli, rig_csv, mode):
    doc = fit_json(run_cli, "--data", rig_csv, *mode, *FIT2, *SIGMA)
    p = by_name(doc)
    for name, true in (("plant.D_p", 3.0e-7), ("scenario.load.amplitude", 260.0)):
        lo, hi = p[name]["ci95"]
        assert lo < true < hi, (name, p[name])
        # not absurdly wide: measured half-widths 2.7e-5 (D_p) and 1.3e-3 (load) relative
        assert (hi - lo) / true < 0.01
        assert p[name]["start"] != true
    assert p["plant.D_p"]["space"] == "log10" and p["scenario.load.amplitude"]["space"] == "linear"
    # with sigma = the sensor noise the residual variance is that of the noise
    # (measured 0.998 closed loop, 0.997 open loop)
    assert 0.9 < doc["s2"] < 1.1
    assert doc["cost"] < 1e-4 * doc["cost_start"]
    assert doc["verdict"].startswith("fitted D_p = ")


def test_default_scale_is_the_rms_about_the_mean_and_says_so(run_cli, rig_csv):
    code, out, err = run_cli("calibrate", "--data", rig_csv, "--controller", "C4",
                             "--fit", "D_p=1e-8:1e-5", "--workers", 1, "--max-evals", 2)
    assert code == 0, err
    x1 = pd.read_csv(rig_csv)["x1"].to_numpy()
    rms = np.sqrt(np.mean((x1 - x1.mean()) ** 2))
    assert f"x1 {rms:.4g} m (RMS of the measured signal about its mean)" in out
    assert "signals x1, P1, P2, w" in out  # all present (closed loop: w is compared too)


# ----------------------------------------------------------------------------- Table 2
def test_table2_fit_of_e_max_alone_lands_where_the_run_gives_the_papers_value(run_cli):
    doc = fit_json(run_cli, "--fit", "D_p=1e-8:1e-5", "--cells", "C4.e_max")
    dp = by_name(doc)["plant.D_p"]["value"]
    m = engine.run_metrics(engine.prepare(Config().with_overrides({"plant": {"D_p": dp}}), "C4"))
    # an independent run at the fitted D_p: within 1e-9 relative (measured 2e-11)
    assert m["e_max_m"] == pytest.approx(7.1e-3, rel=1e-9)
    assert doc["residuals"][0]["fitted"] == m["e_max_m"]
    # one cell, one parameter: exactly determined, so no interval
    assert by_name(doc)["plant.D_p"]["ci95"] is None
    assert "no residual degrees of freedom" in by_name(doc)["plant.D_p"]["ci95_note"]


def test_start_is_clipped_into_the_bounds_and_said(run_cli):
    code, out, err = run_cli("calibrate", "--fit", "D_p=1e-6:1e-5", "--cells", "C4.e_max",
                             "--duration", 3, "--max-evals", 1, "--workers", 1)
    assert "start clipped into the bounds: the parameter set has 1.6e-07" in out
    # one evaluation leaves it at the bound it started on: not identified (exit code 1)
    assert code == 1 and "not identified: plant.D_p = 1e-06 (its lower bound)" in err, err


def test_singular_jacobian_names_the_combination(run_cli):
    # C_i and C_p are both flows C (P1 - P2) from chamber 1 to 2: identical columns
    doc = fit_json(run_cli, "--fit", "C_i=1e-15:2.4e-11", "--fit", "C_p=1e-15:2.4e-11",
                   "--cells", "C1-high.e_max,C4.e_max,C5.e_max", "--duration", 3,
                   "--max-evals", 1)
    assert all(p["ci95"] is None for p in doc["parameters"])
    note = doc["parameters"][0]["ci95_note"]
    assert "singular" in note and "plant.C_i" in note and "plant.C_p" in note
    assert doc["correlation"]["matrix"] is None


# ----------------------------------------------------------------------------- the preset
def test_shipped_preset_reproduces_its_recorded_fit():
    meta = tomllib.loads(preset_path("paper-calibrated").read_text())["calibration"]
    cfg, _ = load_config("paper-calibrated")
    # the report's schema (report/sections/table2.py, _calibrated_text)
    assert isinstance(meta["targets"], str) and isinstance(meta["note"], str)
    f = meta["fitted"]["plant.D_p"]
    assert f["value"] == cfg.plant.D_p
    assert f["start"] == Config().plant.D_p
    assert f["ci95"][0] < f["value"] < f["ci95"][1]
    assert f["bounds"][0] < f["value"] < f["bounds"][1]
    # the fast engine is deterministic: the recorded values to 1e-12 relative (measured: equal)
    for cell, rec in meta["residuals"].items():
        ctrl, metric = cell.rsplit(".", 1)
        m = engine.run_metrics(engine.prepare(cfg, ctrl, duration=meta["duration_s"]))
        ours = m[cal.METRICS[metric]]
        assert ours == pytest.approx(rec["fitted"], rel=1e-12), cell
        assert rec["residual"] == pytest.approx(rec["weight"] * math.log(ours / rec["reference"]),
                                                rel=1e-9, abs=1e-12)


def test_written_preset_loads_with_params_and_validates(run_cli, tmp_path, rig_csv):
    out = tmp_path / "fit.toml"
    code, text, err = run_cli("calibrate", "--data", rig_csv, "--controller", "C4",
                              "--signals", "x1,P1,P2", *FIT2, *SIGMA, "--workers", 1,
                              "--preset-out", out, "--out", tmp_path / "res", "--note",
                              'a "quoted" note\nwith a line break')
    assert code == 0, err
    doc = tomllib.loads(out.read_text())
    cfg, _ = load_config(out)
    fitted = doc["calibration"]["fitted"]
    assert cfg.plant.D_p == fitted["plant.D_p"]["value"] == doc["plant"]["D_p"]
    assert cfg.scenario.load.amplitude == fitted["scenario.load.amplitude"]["value"]
    assert doc["calibration"]["note"].startswith('a "quoted" note\nwith a line break Measured:')
    code, _, err = run_cli("params", "--params", out)
    assert code == 0, err
    res = json.loads((tmp_path / "res" / "calibration.json").read_text())
    assert res["parameters"][0]["value"] == cfg.plant.D_p
    assert {p.name for p in (tmp_path / "res").iterdir()} == {
        "calibration.json", "calibration_series.svg", "calibration_series.png"}
    assert not list(tmp_path.glob(".*tmp"))  # no temporary file left behind


def test_calibrate_table_of_the_params_file_and_option_override(run_cli, tmp_path, rig_csv):
    (tmp_path / "rig.csv").write_bytes(rig_csv.read_bytes())
    params = tmp_path / "cal.toml"
    params.write_text('[plant]\nD_p = 2e-7\n\n[calibrate]\n'
                      'fit = {D_p = [1e-8, 1e-5]}\ndata = "rig.csv"\ncontroller = "C4"\n'
                      'signals = ["x1"]\nsigma = {x1 = 1e-6}\nmax_evals = 3\n')
    doc = fit_json(run_cli, "--params", params)
    assert doc["target"]["file"] == str(tmp_path / "rig.csv")  # relative to the file
    assert doc["target"]["signals"] == ["x1"] and doc["nfev"] <= 3
    assert by_name(doc)["plant.D_p"]["start"] == 2e-7  # from [plant]
    doc = fit_json(run_cli, "--params", params, "--target", "table2", "--cells", "C4.e_max",
                   "--duration", 3, "--max-evals", 2)
    assert doc["target"]["kind"] == "table2" and doc["m"] == 1


# ----------------------------------------------------------------------------- bad input
BAD_CSV = {
    "no_time.csv": "t,x1\n0,0.05\n0.001,0.05\n",
    "not_increasing.csv": "time,x1\n0,0.05\n0.002,0.05\n0.002,0.05\n",
    "nan.csv": "time,x1\n0,0.05\n0.001,nan\n",
    "inf.csv": "time,x1\n0,0.05\n0.001,inf\n",
    "unknown.csv": "time,x1,torque\n0,0.05,1\n0.001,0.05,1\n",
    "text.csv": "time,x1\n0,0.05\n0.001,abc\n",
    "long.csv": "time,x1\n0,0.05\n31,0.05\n",
    "no_w.csv": "time,x1\n0,0.05\n0.001,0.05\n",
    "notes.txt": "time,x1\n0,0.05\n",
}


@pytest.mark.parametrize("argv, item", [
    (["--data", "no_time.csv", "--controller", "C4"], "no 'time' column"),
    (["--data", "not_increasing.csv", "--controller", "C4"], "not strictly increasing at row 3"),
    (["--data", "nan.csv", "--controller", "C4"], "column 'x1', row 2: nan"),
    (["--data", "inf.csv", "--controller", "C4"], "column 'x1', row 2: inf"),
    (["--data", "unknown.csv", "--controller", "C4"], "unknown column 'torque' (allowed: time"),
    (["--data", "text.csv", "--controller", "C4"], "'abc' is not a number"),
    (["--data", "long.csv", "--controller", "C4"], "ends at 31 s, after the scenario"),
    (["--data", "no_w.csv", "--input", "w"], "--input w: the series"),
    (["--data", "notes.txt", "--controller", "C4"], "unknown file type '.txt'"),
    (["--data", "missing.csv", "--controller", "C4"], "missing.csv: file not found"),
    (["--data", "no_w.csv"], "give --controller C"),
    (["--data", "no_w.csv", "--controller", "C4", "--signals", "x9"], "--signals 'x9'"),
    (["--data", "no_w.csv", "--controller", "C4", "--cells", "C4.e_max"], "--cells: only for"),
    (["--cells", "C7.e_max"], "unknown controller 'C7'"),
    (["--cells", "C4.e_mean"], "unknown metric 'e_mean'"),
    (["--cells", "C4.e_max", "--weight", "C2.e_1=2"], "--weight C2.e_1=2.0: not among"),
    (["--fit", "controller.kP=1:1e5"], "--fit controller.kP: controller gains"),
    (["--cells", "C4.e_max", "--out", "/proc/eha/out"], "--out /proc/eha/out"),
    (["--cells", "C4.e_max", "--preset-out", "fit.txt"], "must end in .toml"),
    (["--cells", "C4.e_max", "--max-evals", "0"], "--max-evals 0: must be a whole number"),
    (["--cells", "C4.e_max", "--duration", "31"], "--duration 31.0: must be in [0.001, 30] s"),
])
def test_bad_input_is_one_line_naming_the_item(run_cli, tmp_path, monkeypatch, argv, item):
    for name, text in BAD_CSV.items():
        (tmp_path / name).write_text(text)
    monkeypatch.chdir(tmp_path)
    fit = [] if any(a.startswith("--fit") for a in argv) else ["--fit", "D_p=1e-8:1e-5"]
    code, out, err = run_cli("calibrate", *fit, *argv, "--workers", 1)
    assert code == 2 and out == ""
    assert err.startswith("error: ") and err.count("\n") == 1 and "Traceback" not in err
    assert item in err, err


@pytest.mark.parametrize("fit, item", [
    ("D_p=1e-5:1e-8", "--fit plant.D_p: the lower bound 1e-05 must be below the upper bound 1e-08"),
    ("D_p=2e-7:2e-7", "the lower bound 2e-07 must be below the upper bound 2e-07"),
    ("D_q=1e-8:1e-5", "--fit D_q: unknown parameter; did you mean 'D_p'?"),
    ("scenario.load.amplitud=0:300", "did you mean 'scenario.load.amplitude'?"),
    ("plant.valve_mode=0:1", "is not a numeric parameter"),
    ("simulation.dt=1e-4:1e-3", "simulation settings"),
    ("D_p=-1e-8:1e-5", "the lower bound is outside the parameter's range: plant.D_p = -1e-08"),
    ("D_p=1e-8", "expected KEY=LO:HI"),
    ("D_p=a:b", "LO and HI must be numbers"),
])
def test_bad_fit_option_is_one_line_naming_the_parameter(run_cli, fit, item):
    code, out, err = run_cli("calibrate", "--fit", fit, "--cells", "C4.e_max")
    assert code == 2 and err.count("\n") == 1 and err.startswith("error: ")
    assert item in err, err


def test_settings_errors_name_their_source(run_cli, toml_file):
    path = toml_file('[calibrate]\nfitt = {D_p = [1e-8, 1e-5]}\n')
    code, _, err = run_cli("calibrate", "--params", path)
    assert code == 2 and "[calibrate] fitt: unknown key; did you mean 'fit'?" in err
    path = toml_file('[calibrate]\nfit = {D_p = [1e-8]}\n')
    code, _, err = run_cli("calibrate", "--params", path)
    assert code == 2 and "[calibrate] fit.D_p = [1e-08]: expected [LO, HI]" in err
    code, _, err = run_cli("calibrate")
    assert code == 2 and "nothing to fit" in err


# ----------------------------------------------------------------------------- parallel
def test_jacobian_on_two_worker_processes_equals_this_process_bitwise():
    from eha_analysis.infra.parallel import LocalExecutor

    cfg = Config()
    params = cal.fit_params([("plant.D_p", 1e-8, 1e-5), ("plant.G_v", 1e-12, 1e-9)], cfg)
    target = cal.Table2Target(cal.parse_cells(["C4.e_max", "C4.e_1", "C1-high.e_max"]),
                              duration=3.0)
    problem = cal.Problem(cfg, params, target)
    u = problem.start_u()
    f0 = problem.evaluate(u)[0]
    here = cal.jacobian(problem, u, f0)
    with LocalExecutor(2) as ex:
        there = cal.jacobian(problem, u, f0, ex)
    assert np.array_equal(here, there)
    assert np.all(np.isfinite(here)) and np.any(here[:, 0] != 0) and np.any(here[:, 1] != 0)


# ----------------------------------------------------------------------------- units and bounds
@pytest.mark.parametrize("column, factor, words", [
    ("x1", 1e3, ["column 'x1' [m]", "inside the stroke [0, 0.3] m", "look like millimetres"]),
    ("P1", 1e-5, ["column 'P1' [Pa]", "sea pressure plant.P_s0 = 4.5e+06 Pa", "look like bar"]),
    ("P2", 1e-6, ["column 'P2' [Pa]", "look like MPa"]),
])
def test_calibrate_data_with_x1_in_mm_or_p1_in_bar_pins_the_fit_at_a_bound(run_cli, tmp_path,
                                                                          rig_csv, column,
                                                                          factor, words):
    # exited 0 with the fitted value pinned at its bound, and wrote it into a preset
    df = pd.read_csv(rig_csv)
    df[column] = df[column] * factor
    path = tmp_path / "rig_units.csv"
    df.to_csv(path, index=False)
    preset = tmp_path / "fitted.toml"
    code, out, err = run_cli("calibrate", "--fit", "D_p=1e-8:1e-5", "--data", path,
                             "--controller", "C4", "--workers", 1, "--preset-out", preset)
    line = err.strip()
    assert code == 2 and len(line.splitlines()) == 1 and line.startswith("error: --data"), err
    for w in words:
        assert w in line, (w, line)
    assert not preset.exists()


def test_fit_ending_at_a_bound_is_reported_and_writes_no_preset(run_cli, tmp_path):
    # C4's e_max over 3 s lies outside D_p in [1e-8, 5e-8]: the fit ends at a bound
    preset = tmp_path / "fitted.toml"
    argv = ["calibrate", "--fit", "D_p=1e-8:5e-8", "--cells", "C4.e_max", "--duration", 3,
            "--max-evals", 5, "--workers", 1, "--preset-out", preset, "--json"]
    code, out, err = run_cli(*argv)
    doc = json.loads(out)
    assert code == 1 and doc["identified"] is False
    (hit,) = doc["at_bounds"]
    assert hit["name"] == "plant.D_p" and hit["value"] == {"lower": 1e-8, "upper": 5e-8}[
        hit["bound"]]
    assert doc["verdict"].startswith(f"not identified: plant.D_p = {hit['value']:.4g} (its "
                                     f"{hit['bound']} bound)")
    assert err.startswith("error: calibrate: not identified") and len(err.splitlines()) == 1
    assert "not written (--preset-at-bound writes it)" in err and not preset.exists()
    code, out, err = run_cli(*argv, "--preset-at-bound")
    assert code == 1 and preset.is_file()  # asked for: written, still not identified
