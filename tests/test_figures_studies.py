"""The study figures in the one figure style: every figure function of
figures.studies, figures.linear and figures.theorems passes ``check_figure`` on small
studies; round-off is stated, not drawn."""

import math

import numpy as np
import pytest

from eha_analysis.analysis import linear, margins, theorem1, theorem2
from eha_analysis.analysis import montecarlo as mc
from eha_analysis.analysis import observer_study as so
from eha_analysis.analysis import sensitivity as sv
from eha_analysis.analysis.adrc_study import ADRCStudy
from eha_analysis.core.params import Config
from eha_analysis.figures import linear as lf
from eha_analysis.figures import studies as sf
from eha_analysis.figures import style
from eha_analysis.figures import theorems as tf
from eha_analysis.infra.plotting import _CONSTANT, WIDTH, check_figure, pyplot
from eha_analysis.simulation.run import simulator

SHORT = 1.2  # s: the move starts at 1 s


@pytest.fixture(scope="module")
def cfg():
    return Config()


@pytest.fixture(scope="module")
def fast():
    return simulator("fast")


@pytest.fixture(autouse=True)
def _close():
    yield
    pyplot().close("all")


def assert_style(fig):
    assert check_figure(fig) == []
    assert fig.get_size_inches()[0] == pytest.approx(WIDTH)
    assert fig.get_layout_engine() is not None  # constrained layout, no tight_layout
    # every legend lies outside every axes (above the data)
    fig.canvas.draw()
    r = fig.canvas.get_renderer()
    for leg in fig.legends + [ax.get_legend() for ax in fig.axes if ax.get_legend()]:
        lb = leg.get_window_extent(r)
        assert lb.x0 >= fig.bbox.x0 - 1 and lb.x1 <= fig.bbox.x1 + 1  # not cut off
        for ax in fig.axes:
            if ax.get_visible():
                ab = ax.get_window_extent(r)
                assert not (lb.overlaps(ab) and lb.y0 < ab.y1 - 2)


def texts(ax):
    return [t.get_text() for t in ax.texts]


def bars(ax):
    from matplotlib.patches import Rectangle

    return [p for p in ax.patches if isinstance(p, Rectangle)]


# ----------------------------------------------------------------------------- tornado
def _entry(param, unit, lo, hi, rel):
    e = {"param": param, "low": lo, "high": hi, "unit": unit}
    for key in ("e_max_m", "gamma_peak_estimate_N_s", "wn_full_rad_s"):
        lo_r, hi_r = rel[key]
        e.update({f"{key}_nominal": 1.0, f"{key}_low": 1.0 + (lo_r or 0),
                  f"{key}_high": 1.0 + (hi_r or 0), f"{key}_rel_low": lo_r,
                  f"{key}_rel_high": hi_r, f"{key}_elasticity": None})
    return e


def test_tornado_states_round_off_as_no_effect_and_draws_real_effects():
    noise = {"e_max_m": (1e-14, -3e-15), "gamma_peak_estimate_N_s": (2e-15, 0.0),
             "wn_full_rad_s": (0.0, 0.0)}
    real = {"e_max_m": (-0.02, 0.05), "gamma_peak_estimate_N_s": (1e-15, -1e-15),
            "wn_full_rad_s": (3e-6, None)}
    tor = sv.TornadoResult("C1-high", "e_max_m", SHORT, {}, [
        _entry("depth", "m", 0.0, 6000.0, noise), _entry("K_x", "N/m", 1550.0, 6200.0, real)])
    fig = sf.plot_tornado(tor)
    assert_style(fig)
    a_e, a_g, a_w = fig.axes[:3]
    # metric: K_x's two ends are bars (in %), depth's 1e-14 is "no effect", not a bar
    assert len(bars(a_e)) == 2
    assert sorted(round(b.get_width(), 9) for b in bars(a_e)) == [-2.0, 5.0]
    assert "[%]" in a_e.get_xlabel() and "e_max_m" not in a_e.get_xlabel()
    assert texts(a_e) == ["no effect"]
    # gamma: nothing above round-off, no bar at all; every parameter stated
    assert bars(a_g) == [] and texts(a_g) == ["no effect", "no effect"]
    assert "gamma_peak_estimate" not in a_g.get_xlabel() + a_g.get_title()
    # wn: a 3e-6 effect is drawn (in ppm) and its value written beside it; a missing run said
    assert [round(b.get_width(), 6) for b in bars(a_w)] == [3.0]
    assert "[ppm]" in a_w.get_xlabel()
    assert "high: no run" in texts(a_w) and "no effect" in texts(a_w)
    # parameters labelled with their symbols and display units
    labels = [t.get_text() for t in a_e.get_yticklabels()]
    assert labels == ["depth (P_s0 only) 0–6000 m", "$K_{x}$ 1550–6200 N/m"]


def test_tornado_of_a_real_study_with_depth(cfg, fast):
    tor = sv.tornado(cfg, {"K_x": (0.5, 2.0), "depth": (0.0, 6000.0)}, duration=SHORT,
                     progress=False, simulate=fast)
    fig = sf.plot_tornado(tor)
    assert_style(fig)
    by = {e["param"]: e for e in tor.entries}
    gam = fig.axes[1]
    # depth does not change the static gamma estimate: stated, never a bar
    assert abs(by["depth"]["gamma_peak_estimate_N_s_rel_high"]) < sf.NO_EFFECT_REL
    n_bars = sum(1 for e in tor.entries for end in ("low", "high")
                 if abs(e[f"gamma_peak_estimate_N_s_rel_{end}"]) >= sf.NO_EFFECT_REL)
    assert len(bars(gam)) == n_bars
    assert "no effect" in texts(gam)


# ----------------------------------------------------------------------------- sweeps
def test_sweep_without_runs_states_what_does_not_vary(cfg):
    res = sv.sensitivity_sweep(cfg, "K_x", [1550.0, 3100.0, 31000.0], run=False, progress=False)
    fig = sf.plot_sweep(res)
    assert_style(fig)
    a_err, a_e1, a_gam, a_wn = fig.axes
    for ax in (a_err, a_e1):  # no runs: stated, not drawn
        assert getattr(ax, _CONSTANT, False) and len(ax.lines) == 0
    # the static gamma estimate does not depend on K_x (the only curve without runs):
    # stated with its value, no round-off axis drawn
    assert getattr(a_gam, _CONSTANT, False) and len(a_gam.lines) == 0
    est = abs(res.rows[0]["gamma_peak_estimate_N_s"])
    assert texts(a_gam)[0].startswith(f"static estimate: {style.number(est / 1e3, 4)} kN/s")
    # omega_h of the two models: different constants (within 0.01 %) drawn flat, marked
    assert [ln.get_label() for ln in a_wn.lines] == ["full plant (constant)",
                                                     "control model (constant)"]
    assert "wn_full" not in a_wn.get_ylabel() and a_wn.get_ylabel() == r"$\omega_h$ [rad/s]"
    # K_x on a log axis, ticks at the swept values as plain numbers
    assert a_wn.get_xscale() == "log" and a_wn.get_xlabel() == "$K_{x}$ [N/m]"
    assert [t.get_text() for t in a_wn.get_xticklabels()] == ["1550", "3100", "31000"]


def test_sweep_with_runs(cfg, fast):
    res = sv.sensitivity_sweep(cfg, "V_c0", [0.0358, 0.143], ("C1-high",), SHORT, progress=False,
                   simulate=fast)
    fig = sf.plot_sweep(res)
    assert_style(fig)
    assert "[L]" in fig.axes[0].get_xlabel()  # 0.0358 m^3 -> 35.8 L, no axis multiplier


def test_sweep_panel_of_equal_constants_is_stated():
    rows = [{"value": v, "gamma_coef_extend_N_m": 1.0, "gamma_peak_estimate_N_s": 2.21088e-2,
             "wn_full_rad_s": 300.0 + 1e-12 * v, "zeta_full": 0.1, "wn_control_rad_s": 300.0,
             "runs": {"C1-high": {"e_max_m": 2.21088e-2 * (1 + 1e-14 * v), "e_s_m": 1e-3,
                                  "e_1_mm_s": 5.0, "gamma_max_N_s": 2.21088e-2}}}
            for v in (0.0, 3000.0, 6000.0)]
    res = sv.SweepResult("depth", [0.0, 3000.0, 6000.0], ("C1-high",), SHORT, 0.15, rows, "m")
    fig = sf.plot_sweep(res)
    assert_style(fig)
    a_err, a_e1, a_gam, a_wn = fig.axes
    assert getattr(a_wn, _CONSTANT, False)  # both omega_h equal: one statement
    assert "300 rad/s" in texts(a_wn)[0]
    assert getattr(a_e1, _CONSTANT, False) and "5 mm s" in texts(a_e1)[0]
    # two different constants are drawn flat, labelled, on a readable axis
    assert all(ln.get_label().endswith("(constant)") for ln in a_err.lines)
    assert all(np.ptp(ln.get_ydata()) == 0 for ln in a_err.lines)


# ----------------------------------------------------------------------------- observer
def test_observer_figures(cfg, fast):
    g = so.PAPER_GAINS
    sweeps = [so.pole_sweep(p, base=g, dt=1e-3) for p in ("alpha1", "alpha2", "eps1")]
    fig = sf.plot_pole_sweeps(sweeps, g)
    assert_style(fig)
    assert fig.axes[0].get_xlabel() == r"$\alpha_{1}$ [-]"
    assert fig.axes[-1].get_xlabel() == r"$\varepsilon_{1}$ [s]"
    assert_style(sf.plot_stability_region(1e-3, g))
    tr = so.tracking_tradeoff(cfg, (0.005, 0.01), "C1-high", SHORT, progress=False,
                              simulate=fast)
    for fig in (sf.plot_tradeoff(sweeps[2], tr, g), sf.plot_tradeoff(sweeps[2], None, g)):
        assert_style(fig)


# ----------------------------------------------------------------------------- ADRC
def test_adrc_study_figure():
    pts = [{"omega_o_rad_s": wo, "omega_c_rad_s": wc, "oscillation_rad_s": osc,
            "gain_margin": gm, "threshold_rad_s": 10.0}
           for wo, wc, osc, gm in ((50.0, 12.5, 0.3, 3.1), (150.0, 12.5, 3000.0, None),
                                   (50.0, 25.0, 0.5, 2.0), (150.0, 25.0, 2000.0, 0.9))]
    chosen = {**pts[0], "limit_cycle": False}
    st = ADRCStudy((50.0, 150.0), (12.5, 25.0), pts, chosen, 200.0, 30.0)
    fig = sf.plot_adrc_study(st)
    assert_style(fig)
    labels = fig.legends[0].get_texts()
    assert "at 0: linear loop unstable" in [t.get_text() for t in labels]


# ----------------------------------------------------------------------------- Monte Carlo
@pytest.fixture(scope="module")
def mc_rows(tmp_path_factory, fast):
    dists, cm = mc.parse_distributions(None)
    rows = {}
    for c in ("C1-high", "C4"):
        spec = mc.MonteCarloStudy(c, 3, seed=1, dists=dists, controller_model=cm, duration=SHORT)
        out = tmp_path_factory.mktemp(c)
        mc.montecarlo(spec, out, workers=1, progress=False)
        rows[c] = [r for _, r in sorted(mc.read_rows(out / mc.RUNS_FILE).items())]
    return rows, dists, spec


def test_montecarlo_figures(mc_rows, tmp_path):
    rows, dists, spec = mc_rows
    fig = sf.plot_mc_ecdf(rows)
    assert_style(fig)
    assert [ax.get_ylabel() for ax in fig.axes] == ["fraction of runs [-]"] * 3
    fig = sf.plot_mc_sensitivity(rows, dists)
    assert_style(fig)
    varied = [d for d in dists if d.kind != "fixed"]
    shown = [ax for ax in fig.axes if ax.get_visible()]
    assert len(shown) == len(varied)
    xl = {ax.get_xlabel() for ax in shown}
    assert r"$\beta_{e}$ [MPa]" in xl and r"$C_{i}$ [cm³/(s MPa)]" in xl
    assert not any("plant." in x or "sensor." in x for x in xl)
    assert all(min(ax.get_xlim()) > -1e4 for ax in shown)  # display units, no multiplier
    paths = sf.write_montecarlo_figures(rows["C4"], spec, tmp_path)
    assert sorted(p.rsplit("/", 1)[1] for p in paths) == [
        "mc_C4_metrics.png", "mc_C4_metrics.svg", "mc_C4_sensitivity.png",
        "mc_C4_sensitivity.svg"]


# ----------------------------------------------------------------------------- theorems
@pytest.fixture(scope="module")
def run(cfg, fast):
    return fast(cfg, "C1-high", duration=1.5)


def test_theorem_figures(cfg, fast, run):
    assert_style(tf.theorem1_figure(theorem1.theorem1_check(run)))
    assert_style(tf.theorem2_figure(theorem2.theorem2_check(run)))
    study = theorem1.theorem1_gain_study(cfg, "C1-high", (6.0, 10.8, 16.0), (20.8,), (0.005, 0.01),
                                duration=SHORT, runner=fast, progress=False)
    fig = tf.gain_study_figure(study, 1e-3)
    assert_style(fig)
    maps = [ax for ax in fig.axes if ax.images]
    assert len(maps) == 2 * 3
    assert all(ax.get_xlabel() in ("", r"$\alpha_1$ [-]") for ax in maps)
    assert_style(tf.gain_study_figure(None, 1e-3))


def test_theorem_figure_files(run, tmp_path):
    paths = tf.plot_theorem1(theorem1.theorem1_check(run), tmp_path)
    assert sorted(p.rsplit(".", 1)[1] for p in paths) == ["png", "svg"]


# ----------------------------------------------------------------------------- linear
def test_linear_figures(cfg):
    plant = cfg.plant
    curves = [linear.bode_curve(plant, x, m) for m in linear.MODELS for x in (0.05, 0.15)]
    fig = lf.plot_bode_family(curves)
    assert_style(fig)
    assert fig.axes[1].get_xlabel() == r"$\omega$ [rad/s]"
    fig = lf.plot_stroke(linear.stroke_study(plant, np.linspace(0.0, plant.stroke, 7)))
    assert_style(fig)
    assert fig.axes[1].get_xlabel() == "position $x_1$ [mm]"
    ls = margins.LoopStudy([margins.loop_analysis(cfg, c, 0.15) for c in ("C1-high", "C4")])
    assert_style(lf.plot_loops(ls))
    fig = lf.plot_loop_margins(ls.results)
    assert_style(fig)
    # delay margins by the report's rule for times, as in the margins table's cells (C1-high's
    # below 10 ms in ms, C4's above 1 s in s)
    for r, ax in zip(ls.results, fig.axes[::2]):
        title = ax.get_title(loc="left")
        value, unit = title.split("delay margin ")[1].split()[:2]
        scale = {"ms": 1e-3, "s": 1.0}[unit]
        assert (unit == "ms") == (r.delay_margin_s < 0.01), title
        assert float(value) * scale == pytest.approx(r.delay_margin_s, rel=5e-3), title


# ----------------------------------------------------------------------------- style helpers
def test_style_helpers_for_parameters():
    assert style.param_symbol("alpha2") == r"$\alpha_{2}$"
    assert style.param_symbol("plant.V_c0") == "$V_{c0}$"
    assert style.param_symbol("eps1") == r"$\varepsilon_{1}$"
    assert style.param_label("omega_o", "rad/s") == r"$\omega_{o}$ [rad/s]"
    # one display unit per kind, whatever the values (a length of 1 µm in mm), two by the
    # report's rules where the kind spans decades (pressures, times)
    assert style.param_display("m", [1e-6]) == ("mm", 1e3)
    assert style.param_display("Pa", [4.5e6]) == ("MPa", 1e-6)
    assert style.param_display("Pa", [500.0]) == ("kPa", 1e-3)
    assert style.param_display("s", [0.005]) == ("ms", 1e3)
    u, f = style.param_display("m^3/(s Pa)", [2.4e-11])
    assert u == "cm³/(s MPa)" and math.isclose(2.4e-11 * f, 24.0)
    assert style.number(44300) == "4.43·10⁴" and style.number(0.5) == "0.5"
    assert style.number(1e-9, 1) == "10⁻⁹"


def test_a_categorical_axis_needs_no_unit_a_numeric_one_does():
    """Ticks that are all names (the assumptions varied) need a label but no unit; numeric
    ticks, plain or as log-axis mathtext, still need a unit in brackets."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(3.0, 2.0))
    ax.plot([1.0, 2.0], [0, 1])
    ax.set_yticks([0, 1], ["move duration", "load amplitude"])
    ax.set_ylabel("assumption varied")
    ax.set_xlabel("ratio [-]")
    assert check_figure(fig) == []
    ax.set_yticks([0, 1], ["0", "1"])
    assert any("y label 'assumption varied' has no unit" in p for p in check_figure(fig))
    ax.set_yscale("log")
    ax.set_ylim(1e-3, 1e1)
    ax.set_yticks([1e-3, 1e-1, 1e1])
    assert any("has no unit" in p for p in check_figure(fig))
