"""The paper's replica figures, the scenario figure and the pressures figure (figures/paper.py):
the stems, the one figure style, the scaling of Figure 6's error panels, the relief lines."""

import numpy as np
import pytest

import eha_analysis as eha
from eha_analysis.analysis.claims import away_from_events
from eha_analysis.figures import paper
from eha_analysis.infra.plotting import PNG_DPI, check_figure, pyplot

#: Runs through the load jump at 15 s and the shock at 20 s (cheap on the fast engine).
DURATION = 20.6

STEMS = ["fig3_reference", "fig4_tracking_error", "fig5_pump_speed", "fig6_observers",
         "fig7_diaphragm", "fig8_volumes", "pressures"]


@pytest.fixture(scope="module")
def runs():
    cfg = eha.load()
    return {c: eha.simulate(cfg, c, duration=DURATION) for c in eha.CONTROLLERS}


@pytest.fixture(scope="module")
def figs(runs):
    figs = eha.paper_figures(runs)
    yield figs
    plt = pyplot()
    for f in figs.values():
        plt.close(f)


def test_stems_and_captions(figs):
    assert sorted(figs) == STEMS
    assert set(paper.CAPTIONS) == set(STEMS)
    numbers = {stem: paper.CAPTIONS[stem][0] for stem in STEMS}
    assert numbers == {"fig3_reference": 3, "fig4_tracking_error": 4, "fig5_pump_speed": 5,
                       "fig6_observers": 6, "fig7_diaphragm": 7, "fig8_volumes": 8,
                       "pressures": None}
    assert set(paper.RUNS_SHOWN) == set(STEMS)
    for _, caption in paper.CAPTIONS.values():
        # math in $...$, no ASCII math (the "Delta d~_2", "x4h", "m^3")
        for bad in ("Delta d~", "x4h", "x5h", "m^3", "(replica)"):
            assert bad not in caption


def test_captions_are_in_the_report_math_subset():
    import re

    from eha_analysis.report.latex import to_typst

    for _, caption in [*paper.CAPTIONS.values(), (None, paper.SCENARIO_CAPTION)]:
        for formula in re.findall(r"\$([^$]+)\$", caption):
            to_typst(formula)  # raises LatexError outside the subset


def test_every_figure_keeps_the_style(figs, runs):
    for stem, fig in figs.items():
        assert check_figure(fig) == [], stem
    sc = paper.scenario_figure(runs["C1-high"].config)
    assert check_figure(sc) == []
    pyplot().close(sc)


def test_fig4_has_a_readable_panel_per_controller(figs, runs):
    fig = figs["fig4_tracking_error"]
    axes = [a for a in fig.axes if a.lines]
    assert len(axes) == 5
    for ax, (_, name, _) in zip(axes, paper._FIG4):
        z = np.abs(runs[name].z1) * 1e3
        lo, hi = ax.get_ylim()
        # each panel is on the scale of its own controller: C1-high's 0.08 mm fills its panel
        assert hi - lo < 3 * (z.max() + 1e-12), name
        assert name in ax.get_title(loc="left")
        assert paper.number(float(z.max())) in ax.get_title(loc="left")


def test_fig5_zoom_on_the_shock_has_a_labelled_y_axis(figs, runs):
    whole, zoom = figs["fig5_pump_speed"].axes[:2]
    shock = runs["C1-high"].config.scenario.shock.time
    assert zoom.get_ylabel() == "$w$ [rad/s]"
    lo, hi = zoom.get_xlim()
    assert lo < shock < hi and hi - lo < 2.0
    assert len(zoom.lines) == 2 and len(whole.lines) == 2


def test_fig6_error_panels_are_scaled_to_the_errors_away_from_the_events(figs, runs):
    run = runs["C1-high"]
    e = run.estimation_errors()
    fig = figs["fig6_observers"]
    panels = {ax.get_ylabel(): ax for ax in fig.axes}
    for key, unit in (("e4", "N/kg"), ("e5", "N/s")):
        ax = panels[f"$e_{key[1]}$ [{unit}]"]
        away = away_from_events(run.config, run, e[key])
        spike = float(np.max(np.abs(e[key])))
        lo, hi = ax.get_ylim()
        assert lo == pytest.approx(-hi)
        # within a small multiple of the larger of the error away from the events and the
        # paper's magnitude, far below the spike at the load jump
        assert max(away, paper.PAPER_E[key]) < hi <= 2 * max(away, paper.PAPER_E[key])
        assert spike > 10 * hi, key
        # the paper's magnitude is drawn dashed at +- its value
        refs = sorted(ln.get_ydata()[0] for ln in ax.lines if ln.get_linestyle() == "--")
        assert refs == pytest.approx([-paper.PAPER_E[key], paper.PAPER_E[key]])
        # the off-scale peak at 15 s is annotated with its value, in the paper's sign x - x_hat
        notes = [t.get_text() for t in ax.texts]
        k = int(np.argmax(np.abs(e[key])))
        assert any(f"at {run.time[k]:.1f} s" in n and paper.number(e[key][k]) in n
                   for n in notes), notes
        # e = x - x_hat (truth minus estimate)
        np.testing.assert_allclose(e[key], run.signals["x" + key[1]] - run.signals[
            "x" + key[1] + "h"])
        # the drawn line is the error's envelope (thinned), its extremes included
        np.testing.assert_allclose(ax.lines[0].get_ydata(), paper.thin(run.time, e[key])[1])
        assert ax.lines[0].get_ydata().max() == e[key].max()


def test_offscale_annotations_stay_inside_their_panels(figs, runs):
    for fig in (figs["fig6_observers"], paper.scenario_figure(runs["C1-high"].config)):
        for dpi in (PNG_DPI,):
            fig.set_dpi(dpi)
            fig.canvas.draw()
            r = fig.canvas.get_renderer()
            for ax in fig.axes:
                box = ax.get_window_extent(r)
                bbs = [t.get_window_extent(r) for t in ax.texts]
                for i, bb in enumerate(bbs):
                    assert box.x0 - 1 <= bb.x0 and bb.x1 <= box.x1 + 1, ax.texts[i].get_text()
                    assert not any(bb.overlaps(o) for o in bbs[:i])
        fig.set_dpi(100)


def test_pressures_figure_shows_the_relief_limit(figs, runs):
    run = runs["C1-high"]
    fig = figs["pressures"]
    top, bottom = [a for a in fig.axes if a.lines]
    relief_mpa = run.config.plant.dP_relief * 1e-6
    dashed = sorted(ln.get_ydata()[0] for ln in bottom.lines if ln.get_linestyle() == "--")
    # below 1 MPa, in kPa (the report's rule for pressures)
    assert bottom.get_ylabel() == "$P_1 - P_2$ [kPa]"
    dP = (run.signals["P1"] - run.signals["P2"]) * 1e-3
    np.testing.assert_allclose(bottom.lines[0].get_ydata(), paper.thin(run.time, dP)[1])
    dP = dP * 1e-3  # MPa
    # the signal sets its own scale: C1-high's |P1 - P2| stays near 0.13 MPa, far below the
    # 20 MPa relief setting, so the relief is stated in the title, not drawn (drawn, it would
    # make the signal a flat line)
    assert np.abs(dP).max() * paper.RELIEF_SHOWN < relief_mpa
    assert dashed == []
    lo, hi = bottom.get_ylim()
    assert hi - lo < 3 * 1e3 * (dP.max() - dP.min())  # kPa
    assert "of the relief setting 21 MPa" in bottom.get_title(loc="left")
    assert "= 128 kPa" in bottom.get_title(loc="left")
    # P_c = P_s0 + K_x x_c / A_e, drawn in MPa beside P1 and P2
    pp = run.config.plant
    Pc = (pp.P_s0 + pp.K_x * run.signals["xc"] / pp.A_e) * 1e-6
    np.testing.assert_allclose(top.lines[2].get_ydata(), paper.thin(run.time, Pc)[1])
    lim = paper.pressure_limits(run)
    smallest = min(run.signals["P1"].min(), run.signals["P2"].min(), Pc.min() * 1e6)
    assert lim["min_Pa"] == pytest.approx(smallest)
    assert paper.number(smallest * 1e-6, 4) in top.get_title(loc="left")
    assert lim["dP_max_Pa"] == pytest.approx(np.abs(dP).max() * 1e6)


def test_scenario_figure_shows_load_and_mismatch_not_the_trajectory(runs):
    cfg = runs["C1-high"].config
    fig = paper.scenario_figure(cfg)
    labels = " ".join(a.get_ylabel() for a in fig.axes)
    assert "x_{1d}" not in labels  # the trajectory is Figure 3's
    assert r"\Delta\tilde{d}_1" in labels and r"\Delta\tilde{d}_2" in labels
    d2_ax = fig.axes[1]
    sh = cfg.scenario.shock
    # the shock is annotated (off scale), the rest of d2 fills the panel
    assert any("shock" in t.get_text() for t in d2_ax.texts)
    assert d2_ax.get_ylim()[1] < sh.amplitude
    pyplot().close(fig)


def test_thin_keeps_every_peak_and_the_time_order():
    t = np.linspace(0.0, 30.0, 30001)
    y = np.sin(t)
    y[15000] = 7.0  # a one-sample spike
    y[20011] = -5.0
    tt, yy = paper.thin(t, y, bins=500)
    assert tt.size <= 2 * 500 + 3
    assert np.all(np.diff(tt) > 0) and tt[0] == t[0] and tt[-1] == t[-1]
    assert yy.max() == 7.0 and yy.min() == -5.0
    assert tt[np.argmax(yy)] == t[15000]
    short = np.arange(10.0)
    assert paper.thin(short, short)[0] is not None and paper.thin(short, short)[0].size == 10


def test_number_formatting():
    assert paper.number(-1.99993) == "−2.0"
    assert paper.number(66631.0) == "6.7×10⁴"
    assert paper.number(5e-3, 1) == "5×10⁻³"
    assert paper.number(2.8e-4) == "2.8×10⁻⁴"
    assert paper.number(300.0) == "300"
