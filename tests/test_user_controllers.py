"""User controllers: the shipped LQR example on both engines (bitwise), in
table2 as an extra row, through montecarlo with 8 runs; broken controllers (exception,
NaN, wrong signature, wrong return) give one line naming them and exit code 2.

The broken controllers are defined in this file and selected by path
(``tests/test_user_controllers.py:NAME``), as a user would select theirs.
"""

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from conftest import FULL
from test_inputs import one_line_error

from eha_analysis.core.params import Config
from eha_analysis.infra.jit import njit
from eha_analysis.simulation import user
from eha_analysis.simulation.user import UserController, check_gains, gain

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = f"{ROOT / 'examples' / 'lqr_controller.py'}:LQR"
HERE = Path(__file__).resolve()


def spec(name):
    return f"{HERE}:{name}"


# ----------------------------------------------------------------------------- test controllers
@dataclass(frozen=True)
class PGains:
    kp: float = gain(2.0, "1/s", "position error to velocity")
    kx4: float = gain(0.01, "rad kg/(s N)", "x4-hat feedforward", allowed="any")

    def __post_init__(self):
        check_gains(self)


def _p_params(cfg, g):
    cm = cfg.controller_model
    return np.array([g.kp, cm.A_1 / cm.D_p, g.kx4])


@njit
def p_eso_step(state, meas, ref, est, params, dt):
    """Velocity feedforward plus P on the position, plus a term in the load ESO's x4-hat."""
    w = params[1] * (ref[1] + params[0] * (ref[0] - meas[0])) + params[2] * est[1]
    return state, w


@njit
def raise_step(state, meas, ref, est, params, dt):
    if ref[1] > 0.0:  # only once the move has begun: passes the pre-run check
        raise ValueError("deliberate failure in the move")
    return state, 0.0


@njit
def nan_step(state, meas, ref, est, params, dt):
    w = math.nan if ref[1] > 0.0 else 0.0
    return state, w


@njit
def nan_state_step(state, meas, ref, est, params, dt):
    new = state.copy()
    new[0] = math.nan if ref[1] > 0.0 else 0.0
    return new, 0.0


def return_w_only(state, meas, ref, est, params, dt):
    return 0.0


P_ESO = UserController(name="P-ESO", gains=PGains, step=p_eso_step, parameters=_p_params,
                       uses_observers=True)
PD_EP = UserController(name="PD-EP", gains=PGains, step=p_eso_step, parameters=_p_params)
BAD_RAISE = UserController(name="BAD-RAISE", gains=PGains, step=raise_step,
                           parameters=_p_params)
BAD_NAN = UserController(name="BAD-NAN", gains=PGains, step=nan_step, parameters=_p_params)
BAD_STATE = UserController(name="BAD-STATE", gains=PGains, step=nan_state_step,
                           parameters=_p_params, n_states=1)
BAD_RETURN = UserController(name="BAD-RETURN", gains=PGains, step=return_w_only,
                            parameters=_p_params)


def _one_line_error(code, err, *words):
    """Exit 2 with one line "error: ..." holding every word (test_inputs.one_line_error)."""
    return one_line_error((code, "", err), *words)


# ----------------------------------------------------------------------------- the example
def test_example_both_engines_bitwise():
    import eha_analysis as eha

    ctrl = user.resolve(EXAMPLE)
    cfg = Config()
    dur = None if FULL else 16.0  # the move, the onset at 1 s and the load jump at 15 s
    fast = eha.simulate(cfg, ctrl.name, engine="fast", duration=dur)
    ref = eha.simulate(cfg, ctrl.name, engine="python-control", duration=dur)
    assert fast.engine == "fast" and ref.engine == "python-control"
    assert set(fast.signals) == set(ref.signals)
    assert "u_ie" in fast.signals and "x4h" not in fast.signals  # no ESO in this law
    for k in fast.signals:
        assert np.array_equal(fast.signals[k], ref.signals[k]), k
    # the integrator state is the integral of the measured error (forward Euler)
    e1 = fast.signals["y1"] - fast.signals["x1d"]
    assert np.allclose(fast.signals["u_ie"][1:], np.cumsum(1e-3 * e1)[:-1], rtol=1e-12,
                       atol=1e-18)


def test_example_table2_row_measured():
    """The LQR's Table 2 row on the paper scenario (30 s, fast engine), as measured and
    quoted in examples/lqr_controller.py and the README."""
    import eha_analysis as eha

    ctrl = user.resolve(EXAMPLE)
    m = eha.simulate(Config(), ctrl.name, engine="fast").metrics()
    assert m["e_max_m"] == pytest.approx(4.663e-5, rel=2e-3)
    assert m["e_1_mm_s"] == pytest.approx(0.0446, rel=2e-3)
    assert m["e_s_m"] == pytest.approx(5.061e-7, rel=2e-3)
    # below C1-high's 7.78e-5 m (README, Table 2 on the same scenario)
    assert m["e_max_m"] < 7.78e-5


def test_example_design_from_the_linearization():
    """K from control.lqr on eq. (6) at mid-stroke: the closed loop's poles as documented."""
    import importlib

    ctrl = user.resolve(EXAMPLE)
    mod = importlib.import_module(type(ctrl.default_gains()).__module__)
    K, alpha, bD, poles = mod._design(Config().controller_model, ctrl.default_gains())
    assert np.all(np.real(poles) < 0)
    p = np.sort_complex(poles)
    assert np.real(p[-1]) == pytest.approx(-10.14, abs=0.01)
    assert np.real(p[-2]) == pytest.approx(-59.37, abs=0.01)
    assert abs(p[0]) == pytest.approx(420.4, abs=0.2)
    # the model copy's (beta_e x 0.95) eq. (6) at 0.15 m: the plant's w -> x1 is
    # 11.2 / (s (s^2 + 20 s + 144753)) (README), i.e. beta D_p = 1120 N/rad, alpha = 1.44753e7 N/m
    assert bD == pytest.approx(0.95 * 1120.0, rel=1e-3)
    assert alpha == pytest.approx(0.95 * 1.44753e7, rel=1e-4)
    assert K.shape == (4,) and np.all(K > 0)


def test_simulate_command_and_gain_override(run_cli):
    code, out, err = run_cli("simulate", "--controller", EXAMPLE, "--engine", "fast",
                             "--duration", "2", "--json")
    assert code == 0, err
    doc = json.loads(out)
    assert doc["controller"] == "LQR-I" and doc["e_max_m"] > 0
    code, out, err = run_cli("simulate", "--controller", EXAMPLE, "--engine", "fast",
                             "--duration", "2", "--gain", "e1_max=-1")
    _one_line_error(code, err, "LQR-I", "controller.e1_max = -1.0", "> 0", "(m)")
    code, out, err = run_cli("simulate", "--controller", EXAMPLE, "--duration", "2",
                             "--gain", "k1=20")
    _one_line_error(code, err, "LQR-I", "controller.k1", "unknown key")


def test_eso_controller_both_engines_bitwise():
    """A law that reads the ESO estimates: the ESOs run in both engines, bitwise alike."""
    import eha_analysis as eha

    ctrl = user.resolve(spec("P_ESO"))
    a = eha.simulate(Config(), ctrl.name, engine="fast", duration=3.0)
    b = eha.simulate(Config(), ctrl.name, engine="python-control", duration=3.0)
    assert "x4h" in a.signals and set(a.signals) == set(b.signals)
    for k in a.signals:
        assert np.array_equal(a.signals[k], b.signals[k]), k
    assert np.max(np.abs(a.signals["x4h"])) > 0


# ----------------------------------------------------------------------------- studies
def test_table2_extra_row(run_cli):
    import eha_analysis as eha

    code, out, err = run_cli("table2", "--engine", "fast", "--duration", "3", "--controller",
                             EXAMPLE, "--json")
    assert code == 0, err
    doc = json.loads(out)
    assert [r["controller"] for r in doc["rows"]] == ["C1-high", "C1-low", "C2", "C4", "C5"]
    (row,) = doc["extra_rows"]
    assert row["controller"] == "LQR-I" and row["paper"] is None
    m = eha.simulate(Config(), "LQR-I", engine="fast", duration=3.0).metrics()
    for k in ("e_max_m", "e_1_m_s", "e_s_m"):
        assert row[k] == m[k]
    assert row["pre_move"]["z1_max_m"] == 0.0  # rests until the move, like the paper's laws
    assert sum(doc["verdict_counts"].values()) == 15  # the paper's cells only
    code, out, err = run_cli("table2", "--engine", "fast", "--duration", "3", "--controller",
                             EXAMPLE)
    assert code == 0, err
    line = next(ln for ln in out.splitlines() if ln.startswith("LQR-I"))
    assert "(not in the paper)" in line and f"{m['e_max_m']:.3e}" in line


def test_montecarlo_8_runs(run_cli, tmp_path):
    out_dir = tmp_path / "mc"
    code, out, err = run_cli("montecarlo", "--controller", EXAMPLE, "--n", "8", "--out",
                             out_dir, "--duration", "2", "--workers", "2", "--no-figures",
                             "--json")
    assert code == 0, err
    s = json.loads(out)
    assert s["controller"] == "LQR-I" and s["n_ok"] == 8 and s["n_diverged"] == 0
    rows = [json.loads(ln) for ln in (out_dir / "runs.jsonl").read_text().splitlines()]
    assert sorted(r["i"] for r in rows) == list(range(8))
    e = [r["e_max_m"] for r in rows]
    assert all(math.isfinite(v) and v > 0 for v in e)
    assert len(set(e)) == 8  # eight different plants
    study = json.loads((out_dir / "study.json").read_text())
    assert study["identity"]["gains"]["type"] == "LQRGains"


# ----------------------------------------------------------------------------- broken ones
@pytest.mark.parametrize("engine", ["fast", "python-control"])
@pytest.mark.parametrize("name, words", [
    ("BAD_RAISE", ("BAD-RAISE", "ValueError", "deliberate failure in the move")),
    ("BAD_NAN", ("BAD-NAN", "w = nan", "finite")),
    ("BAD_STATE", ("BAD-STATE", "non-finite state")),
    ("BAD_RETURN", ("BAD-RETURN", "expected the pair (new_state, w)")),
])
def test_broken_controller_one_line(run_cli, engine, name, words):
    code, out, err = run_cli("simulate", "--controller", spec(name), "--engine", engine,
                             "--duration", "1.5")
    line = _one_line_error(code, err, *words)
    assert "test_user_controllers.py:" in line  # names where it came from too
    if name in ("BAD_NAN", "BAD_STATE"):
        assert "t = 1.0010 s" in line  # the first sample of the move


def test_wrong_signature_one_line(run_cli, tmp_path):
    f = tmp_path / "wrong.py"
    f.write_text(
        "from dataclasses import dataclass\n"
        "from eha_analysis.simulation.user import UserController, gain\n"
        "@dataclass(frozen=True)\n"
        "class G:\n"
        "    k: float = gain(1.0, '1/s', 'a gain')\n"
        "def step(state, meas):\n"
        "    return state, 0.0\n"
        "WRONG = UserController(name='WRONG', gains=G, step=step,\n"
        "                       parameters=lambda cfg, g: [g.k])\n")
    code, out, err = run_cli("simulate", "--controller", f"{f}:WRONG", "--duration", "1")
    _one_line_error(code, err, "WRONG", "wrong signature",
                    "step(state, meas, ref, est, params, dt)")


@pytest.mark.parametrize("text, words", [
    ("no_such_module_xyz:CTRL", ("no_such_module_xyz", "no module")),
    ("NOT-A-CONTROLLER", ("NOT-A-CONTROLLER", "unknown", "C1-high", "package.module:NAME")),
    (f"{ROOT / 'examples' / 'lqr_controller.py'}:NOPE", ("has no 'NOPE'", "LQR")),
    (f"{ROOT / 'examples' / 'lqr_controller.py'}:LQRGains", ("is not an",)),
])
def test_unknown_controllers_one_line(run_cli, text, words):
    code, out, err = run_cli("simulate", "--controller", text, "--duration", "1")
    _one_line_error(code, err, *words)


def test_entry_point_group(monkeypatch):
    """A controller an installed package registers under eha_analysis.controllers."""
    import importlib.metadata as md

    import eha_analysis as eha

    mod = user._import_file(HERE, "test")
    ep = md.EntryPoint(name="PD-EP", value=f"{mod.__name__}:PD_EP",
                       group=user.ENTRY_POINT_GROUP)
    real = md.entry_points

    def fake(**kw):
        if kw.get("group") == user.ENTRY_POINT_GROUP:
            return md.EntryPoints([ep])
        return real(**kw)

    monkeypatch.setattr(md, "entry_points", fake)
    assert "PD-EP" in user.entry_points()
    assert user.is_spec("PD-EP")
    ctrl = user.resolve("PD-EP")
    assert ctrl.name == "PD-EP" and ctrl.spec == "PD-EP"
    run = eha.simulate(Config(), "PD-EP", engine="fast", duration=1.5)
    assert math.isfinite(run.metrics()["e_max_m"])


def test_gains_validated_like_the_papers():
    with pytest.raises(Exception, match=r"controller.kp = 0.0: must be a number > 0 \(1/s\)"):
        PGains(kp=0.0)
    with pytest.raises(Exception, match="must be a finite number"):
        PGains(kx4=float("nan"))
    assert PGains(kp=3).kp == 3.0 and isinstance(PGains(kp=3).kp, float)
    with pytest.raises(user.ControllerError, match="no unit"):
        @dataclass(frozen=True)
        class NoUnit:
            k: float = 1.0

        UserController(name="X", gains=NoUnit, step=p_eso_step, parameters=_p_params)
    with pytest.raises(user.ControllerError, match="paper controller's name"):
        UserController(name="C2", gains=PGains, step=p_eso_step, parameters=_p_params)


def test_saved_run_loads_back(tmp_path):
    """A user controller's run saved as netCDF reads back (gains by their class) in a
    process where the controller is resolved."""
    import eha_analysis as eha
    from eha_analysis.simulation.results import RunResult

    ctrl = user.resolve(EXAMPLE)
    g = ctrl.make_gains({"e1_max": 2e-4})
    run = eha.simulate(Config(), ctrl.name, gains=g, engine="fast", duration=1.5)
    back = RunResult.load(run.save(tmp_path / "lqr.nc"))
    assert back.controller == "LQR-I" and back.gains == g
    assert np.array_equal(back.signals["u_ie"], run.signals["u_ie"])


def test_sensitivity_runs_a_user_controller(run_cli):
    import eha_analysis as eha

    code, out, err = run_cli("sensitivity", "--param", "K_x", "--values", "1550,31000",
                             "--controller", f"C4,{EXAMPLE}", "--engine", "fast",
                             "--duration", "2", "--workers", "1", "--json")
    assert code == 0, err
    doc = json.loads(out)
    assert doc["controllers"] == ["C4", "LQR-I"]
    cfg = Config().with_overrides({"plant": {"K_x": 1550.0}})
    m = eha.simulate(cfg, "LQR-I", engine="fast", duration=2.0).metrics()
    assert doc["rows"][0]["runs"]["LQR-I"]["e_max_m"] == m["e_max_m"]


def test_calibrate_with_a_user_controller(run_cli, tmp_path):
    """A series measured with the LQR (simulated at D_p = 2e-7) gives D_p back."""
    import csv

    import eha_analysis as eha

    ctrl = user.resolve(EXAMPLE)
    cfg = Config().with_overrides({"plant": {"D_p": 2.0e-7}})
    r = eha.simulate(cfg, ctrl.name, engine="fast", duration=2.0)
    path = tmp_path / "rig.csv"
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["time", "x1", "P1"])
        for k in range(0, len(r.time), 5):
            w.writerow([repr(float(r.time[k])), repr(float(r.signals["x1"][k])),
                        repr(float(r.signals["P1"][k]))])
    code, out, err = run_cli("calibrate", "--fit", "plant.D_p=1e-8:1e-6", "--data", path,
                             "--controller", EXAMPLE, "--max-evals", "20", "--json")
    assert code == 0, err
    doc = json.loads(out)
    (par,) = doc["parameters"]
    assert par["name"] == "plant.D_p"
    assert par["value"] == pytest.approx(2.0e-7, rel=1e-4)
    assert par["ci95"][0] <= 2.0e-7 * (1 + 1e-4) and par["ci95"][1] >= 2.0e-7 * (1 - 1e-4)


def test_report_shows_a_user_controller_beside_table2(tmp_path):
    # report --controller: the table2 section alone (quick build), the extra table from the runs
    from eha_analysis.analysis import table2 as comparison
    from eha_analysis.report import builder
    from eha_analysis.report.blocks import Table
    from eha_analysis.report.context import SECTIONS, Context

    ctx = Context(Config(), tmp_path, quick=True, progress=False, controllers=(EXAMPLE,))
    sec = builder.build_sections(ctx, [s for s in SECTIONS if s.id == "table2"])[0]
    assert sec.status == "ok", sec.error
    table = next(b for b in sec.blocks if isinstance(b, Table) and b.id == "table2_extra")
    runs = comparison.run_extra(Config(), [EXAMPLE], duration=ctx.duration,
                                run=comparison.fast_run())
    (row,) = table.rows
    assert row[0] == "LQR-I" and row[1] == runs["LQR-I"].metrics()["e_max_m"]
    assert json.loads((tmp_path / "results" / "table2_extra.json").read_text())[0]["e_max_m"] \
        == row[1]


def test_report_refuses_a_broken_user_controller_before_work(run_cli, tmp_path):
    code, _, err = run_cli("report", "--quick", "--out", tmp_path / "r", "--controller",
                           "no_such_module_xyz:Nope")
    assert code == 2 and err.count("\n") == 1 and "no_such_module_xyz" in err
    assert not (tmp_path / "r" / "eha_report.html").exists()


def test_one_compiled_loop_serves_the_papers_and_users_controllers():
    """The paper's controllers and a user's run the same loop (the template
    simulation/templates/closed_loop.py): the same code, compiled with the user's step bound
    in place of the paper's none."""
    from eha_analysis.core import generated
    from eha_analysis.infra import jit
    from eha_analysis.simulation import engine

    if not jit.enabled():
        pytest.skip("numba compilation is off (EHA_NO_JIT)")

    paper, mine = engine.kernel(), engine.user_kernel(user.resolve(EXAMPLE))
    assert paper is not mine
    assert paper.py_func.__code__.co_code == mine.py_func.__code__.co_code
    body = compile(generated.template(engine.LOOP_TEMPLATE), "closed_loop.py", "exec")
    code = next(c for c in body.co_consts if getattr(c, "co_name", "") == "closed_loop")
    assert paper.py_func.__code__.co_code == code.co_code
    assert paper.py_func.__globals__["_USER_STEP"] is engine.no_user_step
    assert mine.py_func.__globals__["_USER_STEP"] is user.resolve(EXAMPLE).step
