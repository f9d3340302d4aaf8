"""CLI of the closed loop: simulate (gains, --out), table2 and figures on short runs."""

import json

import numpy as np
import pytest

from eha_analysis.simulation.results import RunResult


def test_negative_gain_exits_2_naming_controller_field_and_value(run_cli):
    code, out, err = run_cli("simulate", "--controller", "C1-high", "--gain", "k1=-1")
    assert code == 2 and out == ""
    assert err.strip() == ("error: C1-high: controller.k1 = -1.0: must be a number > 0 "
                           "(a non-positive gain makes the loop unstable)")


def test_diverging_gains_exit_2_with_time_and_state(run_cli):
    code, _, err = run_cli("simulate", "--controller", "C4", "--gain", "kP=1e12",
                           "--duration", "1.5")
    assert code == 2 and "controller C4 diverged at t = " in err and "P1=" in err
    assert "Traceback" not in err


def test_gain_table_in_params_file_and_unknown_key(run_cli, toml_file):
    base = run_cli("simulate", "--controller", "C1-low", "--duration", "1.2", "--json")
    low = json.loads(base[1])
    f = toml_file("[controller]\nk1 = 20.0\n[controller.observer]\nalpha1 = 12.0\n")
    code, out, _ = run_cli("simulate", "--controller", "C1-low", "--duration", "1.2",
                           "--params", f, "--json")
    assert code == 0 and json.loads(out)["e_max_m"] < 0.8 * low["e_max_m"]
    bad = toml_file("[controller]\nkk = 1.0\n", name="bad.toml")
    code, _, err = run_cli("simulate", "--params", bad)
    assert code == 2 and "controller.kk: unknown key" in err


def test_simulate_out_writes_a_loadable_run(run_cli, tmp_path):
    path = tmp_path / "c4.nc"
    code, out, _ = run_cli("simulate", "--controller", "C4", "--duration", "1.0",
                           "--out", path, "--json")
    assert code == 0
    m = json.loads(out)
    r = RunResult.load(path)
    assert r.controller == "C4" and r.metrics()["e_max_m"] == pytest.approx(m["e_max_m"],
                                                                            rel=1e-12)
    code, _, err = run_cli("simulate", "--duration", "0.1", "--out", tmp_path / "x.csv")
    assert code == 2 and ".nc" in err


def test_table2_json_rows_and_ranking(run_cli):
    code, out, err = run_cli("table2", "--duration", "1.5", "--json")
    assert code == 0
    doc = json.loads(out)
    names = [r["controller"] for r in doc["rows"]]
    assert names == ["C1-high", "C1-low", "C2", "C4", "C5"]
    for r in doc["rows"]:
        assert {"e_max_m", "e_1_m_s", "e_s_m", "paper", "ratio"} <= set(r)
        assert r["ratio"]["e_max_m"] == pytest.approx(r["e_max_m"] / r["paper"]["e_max_m"])
    assert doc["rows"][0]["paper"]["e_1_m_s"] == pytest.approx(0.538e-3)
    order = doc["ranking"]["e_max_m"]["order"]
    assert sorted(order) == sorted(names)


def test_figures_writes_the_replicas_and_the_pressures(run_cli, tmp_path):
    code, out, _ = run_cli("figures", "--out", tmp_path, "--duration", "0.6")
    assert code == 0
    svgs = sorted(p.stem for p in tmp_path.glob("*.svg"))
    assert svgs == ["fig3_reference", "fig4_tracking_error", "fig5_pump_speed",
                    "fig6_observers", "fig7_diaphragm", "fig8_volumes", "pressures"]
    assert all((tmp_path / f"{s}.png").stat().st_size > 5000 for s in svgs)


def test_chamber_volumes_follow_the_piston(cfg):
    from eha_analysis.figures.paper import chamber_volumes
    from eha_analysis.simulation.closedloop import simulate

    r = simulate(cfg, "C5", duration=0.2)
    V1, V2 = chamber_volumes(r)
    pp = cfg.plant
    np.testing.assert_allclose(V1, pp.V_01 + pp.A_1 * r.signals["x1"], rtol=1e-14)
    np.testing.assert_allclose(V2, pp.V_02 - pp.A_2 * r.signals["x1"], rtol=1e-14)


def test_engine_option_gives_the_same_metrics(run_cli):
    ref = json.loads(run_cli("simulate", "--controller", "C2", "--duration", "1.0", "--engine",
                             "python-control", "--json")[1])
    code, out, _ = run_cli("simulate", "--controller", "C2", "--duration", "1.0", "--json")
    fast = json.loads(out)  # the default engine
    assert code == 0 and fast["engine"] == "fast" and ref["engine"] == "python-control"
    for k in ("e_max_m", "e_1_m_s", "e_s_m"):
        assert fast[k] == pytest.approx(ref[k], rel=1e-12)


def test_substeps_option_changes_the_integration_and_is_validated(run_cli):
    a = json.loads(run_cli("simulate", "--controller", "C2", "--duration", "3.0", "--engine",
                           "fast", "--json")[1])
    b = json.loads(run_cli("simulate", "--controller", "C2", "--duration", "3.0", "--engine",
                           "fast", "--substeps", "4", "--json")[1])
    assert b["e_max_m"] != a["e_max_m"]
    # over the whole run C1-high has the largest deviation at 2 sub-steps (4.0e-5 of 160,
    # benchmarks/accuracy.py); C2's over its first 3 s is smaller still
    assert b["e_max_m"] == pytest.approx(a["e_max_m"], rel=1e-4)
    code, _, err = run_cli("simulate", "--substeps", "0")
    assert code == 2 and "simulation.substeps" in err


def test_sensor_table_is_validated_and_used(run_cli, toml_file):
    bad = toml_file("[sensor]\nnoise_xl = 1e-6\n", name="bad.toml")
    code, _, err = run_cli("simulate", "--params", bad)
    assert code == 2 and "sensor.noise_xl: unknown key" in err
    neg = toml_file("[sensor]\nnoise_x1 = -1e-6\n", name="neg.toml")
    code, _, err = run_cli("simulate", "--params", neg)
    assert code == 2 and "sensor.noise_x1 = -1e-06: must be a number >= 0" in err
    noisy = toml_file("[sensor]\nnoise_x1 = 1e-6\nseed = 3\n", name="noisy.toml")
    a = json.loads(run_cli("simulate", "--params", noisy, "--duration", "1.5", "--engine",
                           "fast", "--json")[1])
    b = json.loads(run_cli("simulate", "--duration", "1.5", "--engine", "fast", "--json")[1])
    assert a["e_1_m_s"] != b["e_1_m_s"]  # the noise reaches the loop
    assert a["e_1_m_s"] == pytest.approx(b["e_1_m_s"], rel=0.5)  # and stays small (1 um)
