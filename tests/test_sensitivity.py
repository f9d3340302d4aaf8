"""Compensator-stiffness and depth sensitivity: sweeps, tornado, CLI."""

import json
import math

import numpy as np
import pytest
from conftest import FULL

from eha_analysis.analysis import sensitivity as sv
from eha_analysis.infra.errors import ParameterError


def test_depth_pressure_mapping():
    # TEOS-10 (gsw, 30 deg): Table 1's 4.5 MPa is about 436 m; 6000 m is 61.4 MPa, 1.6 %
    # above P_atm + rho g h with rho = 1025 kg/m^3 (sea water compressed at depth)
    import gsw

    assert sv.pressure_to_depth(4.5e6) == pytest.approx(436.4, abs=0.5)
    assert sv.depth_to_pressure(6000.0) == pytest.approx(
        101325.0 + 1e4 * float(gsw.p_from_z(-6000.0, 30.0)), rel=1e-12)
    assert 1.01 < (sv.depth_to_pressure(6000.0) - 101325.0) / (1025 * 9.80665 * 6000) < 1.03
    assert sv.depth_to_pressure(sv.pressure_to_depth(1.23e7)) == pytest.approx(1.23e7)
    assert math.isnan(sv.pressure_to_depth(2.0e8))  # beyond 11,000 m


def test_gamma_quantities_against_hand_formulas(cfg):
    pp = cfg.plant
    x1, v = 0.15, 0.03
    q = sv.gamma_quantities(pp, x1, v)
    V2, V1 = pp.V2(x1), pp.V1(x1)
    c_ext = pp.beta_e * pp.A_2 * pp.A_e / V2 - pp.V_c0 * pp.A_2 * pp.K_x / (V2 * pp.A_e)
    c_ret = -(pp.beta_e * pp.A_1 * pp.A_e / V1 - pp.V_c0 * pp.A_1 * pp.K_x / (V1 * pp.A_e))
    assert q["gamma_coef_extend_N_m"] == pytest.approx(c_ext, rel=1e-12)
    assert q["gamma_coef_retract_N_m"] == pytest.approx(c_ret, rel=1e-12)
    # K_x cancels in the static estimate: gamma = beta_e A_2 Q_c / V_2 with Q_c = (A_1-A_2) v
    assert q["gamma_peak_estimate_N_s"] == pytest.approx(
        pp.beta_e * pp.A_2 * (pp.A_1 - pp.A_2) * v / V2, rel=1e-12)


def test_sweep_without_runs_over_a_decade_of_K_x(cfg):
    res = sv.sensitivity_sweep(cfg, "K_x", [1550.0, 3100.0, 31000.0], run=False, progress=False)
    coef = res.series("gamma_coef_extend_N_m")
    assert np.all(np.diff(coef) < 0)  # the spring term reduces gamma's coefficient
    pp = cfg.plant
    drop = pp.V_c0 * pp.A_2 * (31000.0 - 1550.0) / (pp.V2(0.15) * pp.A_e)
    assert coef[0] - coef[-1] == pytest.approx(drop, rel=1e-9)
    wn = res.series("wn_full_rad_s")
    # the compensator is far softer than the oil column: omega_h moves by < 0.1 %
    assert np.all(np.isfinite(wn)) and np.ptp(wn) / wn[1] < 1e-3
    assert res.series("wn_control_rad_s") == pytest.approx(np.full(3, 380.464), rel=1e-5)
    json.dumps(res.to_dict())


def test_depth_does_not_change_the_dynamics(cfg):
    # every pressure enters as a difference to P_s0: 0 m and 6000 m give the same run
    res = sv.sensitivity_sweep(cfg, "depth", [0.0, 6000.0], ("C1-high",), duration=1.5, progress=False)
    a, b = (r["runs"]["C1-high"] for r in res.rows)
    for key in ("e_max_m", "e_1_m_s", "e_s_m", "gamma_max_N_s"):
        assert a[key] == pytest.approx(b[key], rel=1e-5), key
    assert res.rows[1]["P_s0_Pa"] == pytest.approx(sv.depth_to_pressure(6000.0))


def test_gamma_series_matches_the_model_gamma_along_a_run(cfg):
    from eha_analysis.simulation.closedloop import simulate

    pp = cfg.plant
    res = simulate(cfg, "C1-high", duration=3.0)
    g = sv.gamma_series(pp, res.states)
    assert g.shape == res.time.shape and np.all(np.isfinite(g))
    # independent: eq. (6)'s coefficient of the tied branch times x_c' from the x_c samples
    x1, P1, P2, xc = res.states[0], res.states[2], res.states[3], res.states[4]
    xcd = np.gradient(xc, res.time)
    rod = P1 >= P2
    Vc = pp.V_c0 - pp.A_e * xc
    c_ext = (pp.beta_e * pp.A_2 * pp.A_e - Vc * pp.A_2 * pp.K_x / pp.A_e) / pp.V2(x1)
    c_ret = -(pp.beta_e * pp.A_1 * pp.A_e - Vc * pp.A_1 * pp.K_x / pp.A_e) / pp.V1(x1)
    g_ind = np.where(rod, c_ext, c_ret) * xcd
    k = slice(100, -1)  # skip the first samples and the one-sided end difference
    assert np.max(np.abs(g[k] - g_ind[k])) < 0.02 * np.max(np.abs(g[k]))
    assert np.max(np.abs(g)) > 1e3  # N/s: the extension (from 1 s) makes gamma large


@pytest.mark.parametrize("param, values, match", [
    ("K_y", [1.0], "--param 'K_y': unknown parameter; did you mean 'K_x'"),
    ("K_x", [-1.0], "plant.K_x"),
    ("depth", [12000.0], "depth"),
    ("K_x", [], "empty"),
])
def test_sweep_rejects_bad_input(cfg, param, values, match):
    with pytest.raises(ParameterError, match=match):
        sv.sensitivity_sweep(cfg, param, values, run=False, progress=False)


def test_parse_values():
    assert sv.parse_values("1550, 3100,3.1e4") == [1550.0, 3100.0, 31000.0]
    for bad in ("", "1,a", "1,,2", "nan"):
        with pytest.raises(ParameterError, match="--values"):
            sv.parse_values(bad)


def test_tornado_reduced(cfg):
    # reduced: K_x and depth only, 1.2 s runs; the full tornado runs with EHA_FULL
    res = sv.tornado(cfg, {"K_x": (0.5, 2.0), "depth": (0.0, 6000.0)}, duration=1.2,
                     progress=False)
    by = {e["param"]: e for e in res.entries}
    assert by["K_x"]["low"] == pytest.approx(1550.0) and by["K_x"]["high"] == 6200.0
    # depth: no effect on the metric; K_x: gamma's static estimate does not depend on it
    assert abs(by["depth"]["e_max_m_rel_high"]) < 1e-5
    assert abs(by["K_x"]["gamma_peak_estimate_N_s_rel_high"]) < 1e-12
    json.dumps(res.to_dict())


def test_sweep_and_tornado_on_processes_and_dask_equal_serial(cfg):
    distributed = pytest.importorskip("distributed")
    from eha_analysis.infra.parallel import DaskExecutor, LocalExecutor
    from eha_analysis.simulation import engine

    args = (cfg, "K_x", (1550.0, 31000.0), ("C1-high", "C4"), 1.5)  # the move starts at 1 s
    kw = dict(progress=False, simulate=engine.simulate)
    serial = sv.sensitivity_sweep(*args, **kw).rows
    with LocalExecutor(2) as ex:
        local = sv.sensitivity_sweep(*args, executor=ex, **kw).rows
        tor_local = sv.tornado(cfg, {"K_x": (0.5, 2.0)}, duration=1.5, executor=ex, **kw)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False,
                                  dashboard_address=":0") as cluster:
        with DaskExecutor(cluster.scheduler_address) as ex:
            dask = sv.sensitivity_sweep(*args, executor=ex, **kw).rows
    assert local == serial and dask == serial
    assert serial[0]["runs"]["C4"]["e_max_m"] > 0
    tor = sv.tornado(cfg, {"K_x": (0.5, 2.0)}, duration=1.5, **kw)
    assert tor_local.to_dict() == tor.to_dict()


@pytest.mark.skipif(not FULL, reason="full tornado (9 runs of 30 s); set EHA_FULL=1")
def test_tornado_full(cfg):
    res = sv.tornado(cfg, progress=False)
    assert {e["param"] for e in res.entries} == {"K_x", "A_e", "V_c0", "depth"}
    for e in res.entries:
        assert e["e_max_m_low"] is not None and e["e_max_m_high"] is not None


def test_cli_sensitivity_sweep_of_K_x_over_a_decade(run_cli, tmp_path, cfg):
    code, out, err = run_cli("sensitivity", "--param", "K_x", "--values", "1550,3100,31000",
                             "--controller", "C1-high", "--duration", "2", "--json",
                             "--out", tmp_path)
    assert code == 0, err
    d = json.loads(out)
    assert d["param"] == "K_x" and d["values"] == [1550.0, 3100.0, 31000.0]
    assert len(d["rows"]) == 3
    for r in d["rows"]:
        m = r["runs"]["C1-high"]
        assert 0 < m["e_max_m"] < 1e-3 and m["e_1_mm_s"] > 0 and m["gamma_max_N_s"] > 0
        assert r["wn_full_rad_s"] == pytest.approx(297.7, rel=2e-3)
    assert (tmp_path / "sensitivity_K_x.png").stat().st_size > 1000
    assert (tmp_path / "sensitivity_K_x.svg").stat().st_size > 1000
    table = json.loads((tmp_path / "sensitivity_K_x.json").read_text())
    assert table["rows"][2]["value"] == 31000.0


@pytest.mark.parametrize("argv, option", [
    (("sensitivity", "--param", "K_y", "--values", "1,2"), "--param"),
    (("sensitivity", "--param", "K_x", "--values", ""), "--values"),
    (("sensitivity", "--param", "K_x", "--values", "1550,abc"), "--values"),
    (("sensitivity", "--param", "K_x", "--values", "-5"), "--values"),
    (("sensitivity", "--param", "K_x", "--values", "1", "--controller", "C9"), "--controller"),
    (("sensitivity", "--param", "K_x", "--values", "1", "--duration", "0"), "--duration"),
    (("sensitivity", "--param", "K_x", "--values", "1", "--position", "0.31"), "--position"),
    (("sensitivity", "--values", "1"), "--param"),
    (("sensitivity", "--param", "K_x", "--values", "1", "--workers", "0"), "--workers"),
    (("sensitivity", "--param", "K_x", "--values", "1", "--dask-scheduler",
      "tcp://127.0.0.1:9"), "--dask-scheduler"),
])
def test_cli_sensitivity_bad_input(run_cli, argv, option):
    code, out, err = run_cli(*argv)
    assert code == 2 and out == ""
    assert err.startswith("error: ") and err.count("\n") == 1 and option in err
