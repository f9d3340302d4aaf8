"""Actuator presets: every shipped preset loads, validates and simulates finitely;
the smaller actuator's values follow their stated sources and scaling rules; presets are
listed and selected by name on the command line."""

import json
import math

import numpy as np
import pytest

import eha_analysis as eha
from eha_analysis.core.params import PRESET_DIR, Config, load_config, preset_names
from eha_analysis.simulation import engine

PRESETS = preset_names()


def test_presets_are_the_package_files():
    files = sorted(p.stem for p in PRESET_DIR.glob("*.toml"))
    assert PRESETS == ["paper"] + files
    assert {"paper", "paper-calibrated", "small-25mm"} <= set(PRESETS)


@pytest.mark.parametrize("name", PRESETS)
def test_every_preset_loads_validates_and_simulates(name):
    cfg, extra = load_config(name)
    assert isinstance(cfg, Config)
    # validation: re-applying every value through the TOML path gives the same set
    d = cfg.to_dict()
    again = Config().with_overrides({k: v for k, v in d.items() if k != "controller_model"})
    assert again.digest() == cfg.digest()
    tr = cfg.scenario.trajectory
    assert 0 <= tr.x_start <= cfg.plant.stroke and 0 <= tr.x_end <= cfg.plant.stroke
    for ctrl in ("C1-high", "C4"):
        m = engine.run_metrics(engine.prepare(cfg, ctrl))
        assert m["status"] == "ok", (name, ctrl, m)
        for k in ("e_max_m", "e_1_m_s", "e_s_m"):
            assert math.isfinite(m[k]) and m[k] >= 0, (name, ctrl, k, m[k])
        # the controller tracks: the error stays far below the move's length
        assert m["e_max_m"] < 0.5 * abs(tr.x_end - tr.x_start), (name, ctrl, m)


def test_small_actuator_values_follow_their_sources():
    """small-25mm: ISO 3320 25/12 mm cylinder, ISO 4393 100 mm stroke, the 0.13 cm^3/rev
    pump of Altare & Vacca 2015; everything else scaled from the paper as its file says."""
    p = eha.load("small-25mm").plant
    paper = Config().plant
    assert p.A_1 == pytest.approx(math.pi / 4 * 0.025 ** 2, rel=1e-4)
    assert p.A_2 == pytest.approx(math.pi / 4 * (0.025 ** 2 - 0.012 ** 2), rel=1e-4)
    assert p.stroke == 0.1
    assert p.D_p == pytest.approx(0.13e-6 / (2 * math.pi), rel=1e-4)
    r = p.A_1 / paper.A_1
    assert r == pytest.approx(0.20661, rel=1e-4)
    for key in ("m_L", "B_m", "A_e"):
        assert getattr(p, key) == pytest.approx(getattr(paper, key) * r, rel=1e-3), key
    assert p.K_x == pytest.approx(paper.K_x * r ** 2, rel=1e-3)
    swept = (p.A_1 * p.stroke) / (paper.A_1 * paper.stroke)
    assert p.V_c0 == pytest.approx(paper.V_c0 * swept, rel=1e-3)
    assert p.beta_e * p.A_1 / p.V_01 == pytest.approx(14e9, rel=1e-3)
    assert p.beta_e * p.A_2 / p.V_02 == pytest.approx(2e9, rel=1e-3)
    assert (p.beta_e, p.P_s0) == (paper.beta_e, paper.P_s0)  # the same oil and depth
    sc, ps = eha.load("small-25mm").scenario, Config().scenario
    assert sc.load.amplitude == pytest.approx(ps.load.amplitude * r, rel=1e-3)
    assert sc.d2.amplitude == pytest.approx(ps.d2.amplitude * r, rel=1e-3)
    # a different size: a fifth of the paper's piston area and a third of its stroke
    assert p.A_1 < 0.25 * paper.A_1 and p.stroke < 0.5 * paper.stroke


def test_small_actuator_hydraulic_mode():
    """The smaller cylinder's eq. (6) mode at mid-stroke (measured): stiffer per kg than
    the paper's (shorter oil columns), omega_h within a factor 2 of the paper's 380 rad/s."""
    from eha_analysis.analysis.linear import linearize

    small = linearize(eha.load("small-25mm"), 0.05).hydraulic_mode()
    paper = linearize(Config(), 0.15).hydraulic_mode()
    assert paper[0] == pytest.approx(380.46, rel=1e-3)
    assert 0.5 * paper[0] < small[0] < 2 * paper[0]
    assert small[0] != pytest.approx(paper[0], rel=0.05)


def test_presets_on_the_command_line(run_cli):
    code, out, err = run_cli("params", "--list-presets")
    assert code == 0, err
    for name in PRESETS:
        assert name in out
    code, out, err = run_cli("params", "--params", "small-25mm", "--json")
    assert code == 0, err
    d = json.loads(out)
    assert d["plant"]["D_p"] == pytest.approx(2.069e-8, rel=1e-4)
    code, out, err = run_cli("simulate", "--params", "small-25mm", "--controller", "C2",
                             "--engine", "fast", "--duration", "3", "--json")
    assert code == 0, err
    m = json.loads(out)
    assert m["parameter_digest"] == eha.load("small-25mm").digest()
    assert np.isfinite(m["e_max_m"])
    code, out, err = run_cli("simulate", "--params", "no-such-preset", "--duration", "1")
    assert code == 2 and "small-25mm" in err and len(err.strip().splitlines()) == 1


def test_linearize_out_writes_mat_matching_json(run_cli, tmp_path):
    """linearize --out writes linearization.mat (scipy.io.savemat) beside the
    JSON; loaded back with scipy.io.loadmat it holds the same matrices and transfer
    functions. Run on the smaller actuator's preset (any preset works the same)."""
    import scipy.io

    out = tmp_path / "lin"
    code, stdout, err = run_cli("linearize", "--params", "small-25mm", "--position", "0.05",
                                "--out", out, "--json")
    assert code == 0, err
    printed = json.loads(stdout)
    assert str(out / "linearization.mat") in printed["files"]
    doc = json.loads((out / "linearization.json").read_text())
    mat = scipy.io.loadmat(out / "linearization.mat", simplify_cells=True)
    ss = doc["state_space"]
    for k in ("A", "B", "C", "D"):
        assert np.array_equal(np.atleast_2d(mat[k]), np.array(ss[k])), k
    for k in ("states", "inputs", "outputs", "state_units"):
        assert list(mat[k]) == ss[k], k
    assert mat["position_m"] == doc["position_m"] == 0.05
    assert mat["model"] == doc["model"] == "control"
    tf = mat["tf"]
    assert np.array_equal(np.atleast_1d(tf["w_x1"]["num"]), doc["num"])
    assert np.array_equal(np.atleast_1d(tf["w_x1"]["den"]), doc["den"])
    # JSON writes a complex number as [re, im]
    assert np.array_equal(np.atleast_1d(tf["w_x1"]["poles"]),
                          [complex(*p) for p in doc["poles"]])
    for key, d in doc["transfer_functions"].items():
        t = tf[key.replace("->", "_")]
        assert np.array_equal(np.atleast_1d(t["num"]), d["num"]), key
        assert np.array_equal(np.atleast_1d(t["den"]), d["den"]), key
        assert t["gain"] == d["gain"]
    # the matrices are those of eq. (6) at the point: x1' = x2 and the mode from A
    A = np.atleast_2d(mat["A"])
    assert A[0, 1] == 1.0
    assert not list(out.glob(".*.tmp"))  # atomic writes leave no temporary file

