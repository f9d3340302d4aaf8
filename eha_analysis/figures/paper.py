r"""Replicas of the paper's Figures 3-8 from closed-loop runs, the scenario's disturbances, and
the pressures against their limits.

Every function takes :class:`~eha_analysis.simulation.results.RunResult` objects (keyed by
controller name where several are shown) and returns a matplotlib Figure in the one figure
style (:mod:`eha_analysis.infra.plotting`); :func:`write_figures` saves them all as SVG and
PNG. Which run each figure shows is :data:`RUNS_SHOWN`.

Figures 6-8 and the pressures show the C1-high run (the paper does not say which; its
text discusses the proposed controller).
:func:`scenario_figure` draws what the scenario adds to Figure 3's trajectory: the load and
the mismatch terms.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from eha_analysis.analysis import events
from eha_analysis.analysis.claims import SHOCK_WINDOW_S, away_from_events
from eha_analysis.core import model, scenario
from eha_analysis.core.oil import OilParams
from eha_analysis.figures.style import (
    TIME_LABEL,
    figure,
    label,
    legend_above,
    plot_signal,
    scaled,
    symbol,
)
from eha_analysis.infra import units
from eha_analysis.infra.plotting import FONT_PT, PNG_DPI, WIDTH, pyplot, save_figures

#: Figure stem -> (number of the paper's figure it replicates, or None; caption). The report
#: leads a replica's caption with "Figure N of the paper, replicated.".
CAPTIONS = {
    "fig3_reference": (3, r"Desired trajectory: position $x_{1d}$ and velocity "
                          r"$\dot{x}_{1d}$ of the point-to-point move (rest, extension, rest, "
                          r"retraction)."),
    "fig4_tracking_error": (4, r"Tracking error $z_1 = x_1 - x_{1d}$, one panel per "
                               r"controller, each on its own scale with its largest $|z_1|$ "
                               r"in the title: (a) C1-high, C1-low, C2; (b) C4 (PID), C5 "
                               r"(ADRC). The paper: errors of about a millimetre, C1's the "
                               r"smallest."),
    "fig5_pump_speed": (5, r"Pump speed $w$ of C1-high and C2 over the run (left; shaded: the "
                           r"zoomed window) and their response to the shock in "
                           r"$\Delta\tilde{d}_2$ (right; shaded: the shock)."),
    "fig6_observers": (6, r"Top: the lumped disturbances of the plant, $x_4$ (external load) "
                          r"and $x_5$ (pressure compensator), with the ESO estimates "
                          r"$\hat{x}_4$, $\hat{x}_5$. Bottom: the estimation errors "
                          r"$e_4 = x_4 - \hat{x}_4$ and $e_5 = x_5 - \hat{x}_5$, scaled to "
                          r"the errors away from the events (load onset, load jump, shock); "
                          r"the peaks at the events are off scale and annotated. Dashed: the "
                          r"paper's magnitudes, $e_4$ about $5 \times 10^{-3}$ N/kg and "
                          r"$e_5$ about 300 N/s (the paper writes N and (N·m)/s; C1-high)."),
    "fig7_diaphragm": (7, r"Rolling-diaphragm position $x_c$ and velocity $\dot{x}_c$ "
                          r"(C1-high)."),
    "fig8_volumes": (8, r"Chamber volumes $V_1$ (head side) and $V_2$ (rod side) over the "
                        r"run (C1-high)."),
    "pressures": (None, r"Pressures against their limits (C1-high, absolute pressures). Top: "
                        r"chamber pressures $P_1$, $P_2$ and compensator pressure "
                        r"$P_c = P_{s0} + K_x x_c / A_e$, and the sea pressure $P_{s0}$ "
                        r"(dotted); the title states the smallest pressure against the sea "
                        r"(a chamber below it reverses the seals' pressure difference, so that "
                        r"sea water would "
                        r"be drawn in: the ingress criterion of the depth study; the model has "
                        r"no seal flow) and its margin above the "
                        r"oil's air-release pressure (stated there; the depth study's lower "
                        r"limit too). The "
                        r"model has no air release or cavitation: a pressure below it would "
                        r"not be caught by the simulation. Bottom: $P_1 - P_2$ on its own scale; "
                        r"the title states its largest value against the cross-port relief "
                        r"setting $\Delta P_{\mathrm{relief}}$ (drawn dashed when it is within "
                        r"three times the signal)."),
}

#: Caption of :func:`scenario_figure` (the model section's figure ``scenario``).
SCENARIO_CAPTION = (r"What the scenario adds to the trajectory of Figure 3: the external "
                    r"load $F(t)$ and the mismatch force $\Delta\tilde{d}_1(t)$ (top), and the "
                    r"mismatch load-force rate $\Delta\tilde{d}_2(t)$ with the shock "
                    r"(bottom; the shock is off scale, its peak annotated).")

#: Figure stem -> which run(s) it shows.
RUNS_SHOWN = {
    "fig3_reference": "the reference, the same in every run",
    "fig4_tracking_error": "all five controllers",
    "fig5_pump_speed": "C1-high and C2",
    "fig6_observers": "C1-high", "fig7_diaphragm": "C1-high", "fig8_volumes": "C1-high",
    "pressures": "C1-high",
}

COLORS = {"C1-high": "C0", "C1-low": "C2", "C2": "C3", "C4": "C1", "C5": "C4"}
#: Fig. 4's panels: (panel letter, controller, long name).
_FIG4 = (("a", "C1-high", "C1-high gain"), ("a", "C1-low", "C1-low gain"),
         ("a", "C2", "C2 (backstepping)"), ("b", "C4", "C4 (PID)"), ("b", "C5", "C5 (ADRC)"))
#: The paper's magnitudes of the ESO errors (section 3.2): "about 5e-3", "approximately 300".
PAPER_E = {"e4": 5e-3, "e5": 300.0}
#: Fig. 6's error panels span this multiple of max(error away from the events, paper's value).
ERROR_SPAN = 1.5

_SUP = str.maketrans("0123456789-", "⁰¹²³⁴⁵⁶⁷⁸⁹⁻")


def number(v: float, digits: int = 2) -> str:
    """``v`` for a figure's text: ``-2.0``, ``0.0065``, ``941``, ``6.7×10⁴``, ``5×10⁻³``
    (``digits`` significant digits, a true minus sign)."""
    if v == 0 or not math.isfinite(v):
        return f"{v:g}"
    e = math.floor(math.log10(abs(v)))
    if -2 <= e < 4:
        s = f"{v:.{max(digits - 1 - e, 0)}f}"
    else:
        m = f"{v / 10 ** e:.{digits - 1}f}".rstrip("0").rstrip(".")
        s = f"{m}×10{str(e).translate(_SUP)}"
    return s.replace("-", "−")


#: Lines are thinned to the extremes of this many bins (:func:`thin`): about two bins per
#: pixel of a PNG, so every peak stays and the SVG stays small.
THIN_BINS = 1500


def thin(t, y, bins: int = THIN_BINS):
    """``(t, y)`` reduced for plotting to the smallest and largest sample of each of ``bins``
    equal bins, in time order (the first and last samples kept): the drawn line is the full
    one's envelope, every peak included. Short series are returned as they are."""
    t, y = np.asarray(t, float), np.asarray(y, float)
    n = t.size
    if n <= 4 * bins:
        return t, y
    per = n // bins
    body = y[:bins * per].reshape(bins, per)
    finite = np.isfinite(body)
    lo = np.argmin(np.where(finite, body, np.inf), axis=1)
    hi = np.argmax(np.where(finite, body, -np.inf), axis=1)
    base = np.arange(bins) * per
    idx = np.concatenate([[0], np.sort(np.stack([base + lo, base + hi], 1), axis=1).ravel(),
                          np.arange(bins * per, n), [n - 1]])
    idx = np.unique(idx)
    return t[idx], y[idx]


def _time(axes):
    for a in np.atleast_1d(axes).ravel():
        a.set_xlabel(TIME_LABEL)


def _main(runs: dict):
    return runs.get("C1-high") or next(iter(runs.values()))


def fig3_reference(run):
    """Figure 3: reference position x_1d [mm] and velocity [mm/s] over time."""
    fig, ax = figure(2, 1, height=2.6, sharex=True)
    s = run.signals
    plot_signal(ax[0], *thin(run.time, s["x1d"]), "x1d", color="C0")
    plot_signal(ax[1], *thin(run.time, s["v1d"]), "v1d", color="C0")
    _time(ax[1])
    return fig


def fig4_tracking(runs: dict):
    """Figure 4: z1 [mm] per controller, each on its own scale; (a) the backstepping family,
    (b) PID and ADRC. A panel's title gives the controller's largest |z1|."""
    panels = [p for p in _FIG4 if p[1] in runs]
    fig, ax = figure(len(panels), 1, height=0.3 + 1.12 * len(panels), sharex=True, squeeze=False)
    ax = ax[:, 0]
    for a, (letter, nm, long) in zip(ax, panels):
        r = runs[nm]
        z = scaled("z1", r.z1)
        a.plot(*thin(r.time, z), color=COLORS[nm])
        a.set_ylabel(label("z1"))
        a.set_title(f"({letter}) {long}: largest $|z_1|$ = {number(float(np.abs(z).max()))} mm")
    _time(ax[-1])
    return fig


def fig5_pump(runs: dict, shock_time=20.0):
    """Figure 5: pump speed w [rad/s] of C1-high and C2, the whole run and the second after
    the shock at ``shock_time`` [s]."""
    fig, ax = figure(1, 2, height=2.7, gridspec_kw={"width_ratios": [2, 1]})
    lo, hi = shock_time - 0.1, shock_time + SHOCK_WINDOW_S
    shown = [nm for nm in ("C2", "C1-high") if nm in runs]
    reaches = any(runs[nm].time[-1] > shock_time for nm in shown)
    for nm in shown:
        r = runs[nm]
        w = r.signals["w"]
        ax[0].plot(*thin(r.time, w), color=COLORS[nm], lw=0.8, label=nm)
        sel = (r.time >= lo) & (r.time <= hi)
        if reaches and sel.any():
            ax[1].plot(r.time[sel], w[sel], color=COLORS[nm], lw=1.0)
    ax[0].set_ylabel(label("w"))
    ax[0].set_title("whole run")
    if reaches:
        ax[0].axvspan(lo, hi, color="0.85", lw=0, zorder=0)
        dur = runs[shown[0]].config.scenario.shock.duration
        ax[1].axvspan(shock_time, shock_time + dur, color="0.85", lw=0, zorder=0)
        ax[1].set_ylabel(label("w"))
        ax[1].set_title(f"after the shock at {shock_time:g} s")
        ax[1].set_xlabel(TIME_LABEL)
    else:
        ax[1].axis("off")
        ax[1].text(0.5, 0.5, f"the run ends at {runs[shown[0]].time[-1]:g} s,\nbefore the "
                             f"shock at {shock_time:g} s", ha="center", va="center",
                   transform=ax[1].transAxes, color="0.25")
    ax[0].set_xlabel(TIME_LABEL)
    legend_above(fig)
    return fig


#: Envelope window of :func:`tracking_comparison` [s]: the largest |z1| of each window is drawn.
ENVELOPE_S = 0.05


def envelope(t, y, window: float = ENVELOPE_S):
    """(window midpoints, largest |y| in each window of ``window`` seconds): a log-scale line
    that keeps every peak and none of the zero crossings' dips."""
    t, y = np.asarray(t, float), np.abs(np.asarray(y, float))
    dt = float(t[1] - t[0]) if t.size > 1 else window
    per = max(1, int(round(window / dt)))
    n = (t.size // per) * per
    if n == 0:
        return t, y
    return (t[:n].reshape(-1, per).mean(axis=1), y[:n].reshape(-1, per).max(axis=1))


#: The metrics of :func:`tracking_comparison`'s lower panels: key, label, display factor, unit.
_METRICS = (("e_max_m", r"$\|e\|_{\max}$", 1e3, "mm"), ("e_1_m_s", r"$\|e\|_1$", 1e3, "mm s"),
            ("e_s_m", r"$\|e\|_s$", 1e3, "mm"))


def tracking_comparison(runs: dict, rows: list, factor: float = 1.25):
    """Every controller's tracking error on one log axis against the paper's Table 2.

    Top: the envelope of |z1| (:func:`envelope`) of each run from the move's start, the
    paper's ||e||_max of each controller dashed in its colour, and its ||e||_s a marker at
    the run's end. Bottom: ours against the paper's for each metric (log-log), the
    line of equality and the band of ``factor`` (Table 2's verdict "matches") shaded."""
    fig = pyplot().figure(figsize=(WIDTH, 5.2), layout="constrained")
    gs = fig.add_gridspec(2, 3, height_ratios=[1.5, 1])
    top = fig.add_subplot(gs[0, :])
    names = [r["controller"] for r in rows if r["controller"] in runs]
    t0 = min(float(runs[n].config.scenario.trajectory.t_extend) for n in names)
    floor = None
    for r in rows:
        n = r["controller"]
        if n not in runs:
            continue
        run = runs[n]
        m = run.time >= t0
        te, ye = envelope(run.time[m], run.z1[m])
        ye = ye * 1e3
        pos = ye[ye > 0]
        floor = min(floor or np.inf, float(pos.min()) if pos.size else np.inf)
        top.plot(te, np.where(ye > 0, ye, np.nan), color=COLORS.get(n, "k"), lw=0.9, label=n)
        top.axhline(1e3 * r["paper"]["e_max_m"], color=COLORS.get(n, "k"), ls="--", lw=0.8)
        top.plot([float(run.time[-1])], [1e3 * r["paper"]["e_s_m"]], ls="none", marker="o",
                 mfc="white", color=COLORS.get(n, "k"), ms=5, clip_on=False)
    top.set_yscale("log")
    top.set_ylabel(r"$|z_1|$, largest in each 0.05 s [mm]")
    top.set_xlabel(TIME_LABEL)
    top.set_title("ours (solid); the paper's $\\|e\\|_{\\max}$ (dashed) and $\\|e\\|_s$ "
                  "(circle at the end)")
    legend_above(fig, *top.get_legend_handles_labels())
    for j, (key, lab, k, unit) in enumerate(_METRICS):
        ax = fig.add_subplot(gs[1, j])
        ours = np.array([k * r[key] for r in rows])
        paper = np.array([k * r["paper"][key] for r in rows])
        both = np.concatenate([ours, paper])
        both = both[both > 0]
        lo, hi = float(both.min()) / 3, float(both.max()) * 3
        xs = np.array([lo, hi])
        ax.fill_between(xs, xs / factor, xs * factor, color="0.88", lw=0)
        ax.plot(xs, xs, color="0.5", lw=0.8)
        for r, o, pp in zip(rows, ours, paper):
            ax.plot([pp], [o], ls="none", marker="o", ms=4.5, color=COLORS.get(r["controller"],
                                                                              "k"))
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlim(lo, hi)
        ax.set_ylim(lo, hi)
        ax.set_xlabel(f"paper's {lab} [{unit}]")
        ax.set_ylabel(f"ours [{unit}]")
        ax.set_title(lab)
    return fig


def _peak_windows(cfg):
    """Where Fig. 6's errors are not scaled to: the start-up and the event windows [s] of the
    event policy (:mod:`eha_analysis.analysis.events`)."""
    return [(-math.inf, events.startup_end(cfg))] + [(a, b) for a, b, _ in events.windows(cfg)]


def annotate_offscale(ax, t, y, lim, windows, unit, color="C3", what="peak"):
    """Mark the largest |y| in each window that lies beyond the panel's y range (``lim``:
    ``±lim`` or ``(low, high)``): a triangle on the panel's edge and "peak v unit at t s".
    Call :func:`settle_annotations` on the figure when it is complete. Returns the peaks
    [(t, v)]."""
    low, high = (-lim, lim) if np.isscalar(lim) else lim
    t, y = np.asarray(t, float), np.asarray(y, float)
    peaks = []
    for lo, hi in windows:
        m = (t >= lo) & (t < hi) & np.isfinite(y)
        if not m.any():
            continue
        k = int(np.argmax(np.abs(y[m])))
        if not low <= y[m][k] <= high:
            peaks.append((float(t[m][k]), float(y[m][k])))
    placed = getattr(ax, _OFFSCALE, [])
    for tp, v in peaks:
        top = v > high
        edge = high if top else low
        ax.plot([tp], [edge], ls="none", marker="^" if top else "v", ms=5, color=color,
                clip_on=False)
        ann = ax.annotate(f"{what} {number(v)} {unit} at {tp:.1f} s", xy=(tp, edge),
                          xytext=(5, -3 if top else 3), textcoords="offset points", ha="left",
                          va="top" if top else "bottom", fontsize=FONT_PT - 1, color=color,
                          bbox={"boxstyle": "square,pad=0.1", "fc": "white", "ec": "none",
                                "alpha": 0.85})
        ann.set_in_layout(False)  # inside the panel: the layout does not depend on it
        placed.append((ann, top))
    setattr(ax, _OFFSCALE, placed)
    return peaks


_OFFSCALE = "_eha_offscale"


def settle_annotations(fig):
    """Keep the annotations of :func:`annotate_offscale` inside their panels and off each
    other: one that would leave its panel on the right goes left of its peak (and is shifted
    back into the panel if need be), one that would cover an earlier one moves a line away
    from the edge. Measured at the PNG's resolution (:data:`PNG_DPI`; text extents differ a
    little between resolutions, and the SVG's text is set by the viewer's font)."""
    anns = [(ax, getattr(ax, _OFFSCALE)) for ax in fig.axes if getattr(ax, _OFFSCALE, None)]
    if not anns:
        return fig
    dpi0 = fig.dpi
    try:
        fig.set_dpi(PNG_DPI)
        fig.canvas.draw()
        r = fig.canvas.get_renderer()
        pt = 72.0 / fig.dpi  # points per pixel
        for ax, items in anns:
            box = ax.get_window_extent(r)
            done = []
            for ann, top in items:
                if ann.get_window_extent(r).x1 > box.x1 - 4:  # left of its peak
                    ann.set_horizontalalignment("right")
                    ann.xyann = (-5, ann.xyann[1])
                bb = ann.get_window_extent(r)
                dx = min(0.0, box.x1 - 4 - bb.x1) or max(0.0, box.x0 + 4 - bb.x0)
                ann.xyann = (ann.xyann[0] + dx * pt, ann.xyann[1])
                for _ in range(len(done)):
                    if not any(ann.get_window_extent(r).overlaps(b) for b in done):
                        break
                    ann.xyann = (ann.xyann[0], ann.xyann[1] + (-10 if top else 10))
                done.append(ann.get_window_extent(r))
    finally:
        fig.set_dpi(dpi0)
    return fig


def error_limit(cfg, run, key: str) -> float:
    """Half the y range of Fig. 6's panel of ``key`` (e4, e5): :data:`ERROR_SPAN` times the
    larger of the error away from the events and the paper's magnitude."""
    away = away_from_events(cfg, run, run.estimation_errors()[key])
    return ERROR_SPAN * max(away if math.isfinite(away) else 0.0, PAPER_E[key])


def fig6_observers(run):
    """Figure 6: x4, x5 with their ESO estimates (top row) and the errors e = x - x_hat (one
    full-width panel each), scaled to the errors away from the events; the events' peaks
    are annotated, the paper's magnitudes dashed."""
    cfg = run.config
    s = run.signals
    e = run.estimation_errors()
    fig, grid = figure(3, 2, height=5.9, gridspec_kw={"height_ratios": [1.25, 1, 1]})
    gs = grid[1, 0].get_gridspec()
    for a in grid[1:].ravel():
        a.remove()
    tops = grid[0]
    bots = [fig.add_subplot(gs[1, :], sharex=tops[0]), fig.add_subplot(gs[2, :], sharex=tops[0])]
    tops[1].sharex(tops[0])
    units = {"e4": "N/kg", "e5": "N/s"}
    for top, bot, (x, xh, ek) in zip(tops, bots, (("x4", "x4h", "e4"), ("x5", "x5h", "e5"))):
        top.plot(*thin(run.time, s[x]), color="C0", label="plant")
        top.plot(*thin(run.time, s[xh]), "--", color="C1", label="ESO estimate")
        top.set_ylabel(f"{symbol(x)}, {label(xh)}")
        away = away_from_events(cfg, run, e[ek])
        bot.plot(*thin(run.time, e[ek]), color="C3", lw=0.8,
                 label=f"{symbol(ek)} = {symbol(x)} − {symbol(xh)}; largest away from the "
                       f"events {number(away)} {units[ek]}")
        ref = PAPER_E[ek]
        for sign in (1, -1):
            bot.axhline(sign * ref, ls="--", color="0.35", lw=0.9,
                        label=f"paper: about {number(ref, 1)} {units[ek]}" if sign > 0 else None)
        lim = error_limit(cfg, run, ek)
        bot.set_ylim(-lim, lim)
        bot.set_ylabel(label(ek))
        annotate_offscale(bot, run.time, e[ek], lim, _peak_windows(cfg), units[ek])
        legend_above(bot)
    for a in (*tops, bots[0]):
        a.tick_params(labelbottom=False)
    bots[1].set_xlabel(TIME_LABEL)
    legend_above(fig, *tops[0].get_legend_handles_labels())
    return settle_annotations(fig)


def fig7_diaphragm(run):
    """Figure 7: diaphragm position [mm] and velocity [mm/s]."""
    fig, ax = figure(2, 1, height=3.4, sharex=True)
    plot_signal(ax[0], *thin(run.time, run.signals["xc"]), "xc", color="C0")
    plot_signal(ax[1], *thin(run.time, run.signals["xc_dot"]), "xc_dot", color="C0", lw=0.8)
    _time(ax[1])
    return fig


def chamber_volumes(run):
    """V1, V2 [m^3] of a run, from the one definition :func:`eha_analysis.core.model.volumes`."""
    return model.volumes(run.signals["x1"], dataclasses.asdict(run.config.plant))


def fig8_volumes(run):
    """Figure 8: chamber volumes V1, V2 [cm³]."""
    V1, V2 = chamber_volumes(run)
    fig, ax = figure(1, 1, height=2.5)
    ax.plot(*thin(run.time, scaled("V1", V1)), color="C0", label=r"$V_1$ (head side)")
    ax.plot(*thin(run.time, scaled("V2", V2)), color="C1", label=r"$V_2$ (rod side)")
    ax.set_ylabel(label("V1").replace("$V_1$", "$V_1$, $V_2$"))
    _time(ax)
    legend_above(ax)
    return fig


def pressure_limits(run) -> dict:
    """The pressures of a run against their limits [Pa]: the smallest absolute pressure of
    P1, P2, P_c (which, when) and its margin above the oil's air-release pressure
    (:attr:`~eha_analysis.core.oil.OilParams.P_air_release`, the limit the depth study uses;
    the model has no air release), the largest |P1 - P2| and the relief setting
    dP_relief."""
    air = OilParams().P_air_release
    pp = dataclasses.asdict(run.config.plant)
    s = run.signals
    Pc = model.compensator_pressure(np.asarray(s["xc"], float), pp)
    series = {"P1": np.asarray(s["P1"], float), "P2": np.asarray(s["P2"], float), "Pc": Pc}
    which = min(series, key=lambda k: float(np.min(series[k])))
    k = int(np.argmin(series[which]))
    dP = series["P1"] - series["P2"]
    return {"Pc": Pc, "min_Pa": float(series[which][k]), "min_of": which,
            "min_at_s": float(run.time[k]), "air_release_Pa": air,
            "air_release_margin_Pa": float(series[which][k]) - air,
            # the sea around the actuator: a chamber below it reverses the seals' pressure
            # difference (sea water in; the depth study's ingress criterion)
            "sea_Pa": float(pp["P_s0"]), "sea_margin_Pa": float(series[which][k]) - pp["P_s0"],
            "dP_max_Pa": float(np.max(np.abs(dP))), "dP_relief_Pa": float(pp["dP_relief"])}


#: The relief setting is drawn on the P1 - P2 panel when the largest |P1 - P2| is at least
#: 1/RELIEF_SHOWN of it (a line farther out would squash the signal into a flat line).
RELIEF_SHOWN = 3.0


def fig_pressures(run):
    """P1, P2 and the compensator pressure P_c [MPa] (top) and P1 - P2 on its own scale
    (bottom), the cross-port relief setting ±dP_relief drawn when it is near the signal and
    stated in the title."""
    lim = pressure_limits(run)
    s = run.signals
    fig, ax = figure(2, 1, height=4.4, sharex=True)
    for nm, y, c in (("P1", s["P1"], "C0"), ("P2", s["P2"], "C1"), ("Pc", lim["Pc"], "C2")):
        ax[0].plot(*thin(run.time, scaled("P1", y)), color=c, label=label(nm).split(" [")[0])
    ax[0].axhline(scaled("P1", lim["sea_Pa"]), ls=":", color="0.3", lw=1.0,
                  label=r"sea $P_{s0}$")
    ax[0].set_ylabel(label("P1").replace("$P_1$", "$P_1$, $P_2$, $P_c$"))
    sym = label(lim["min_of"]).split(" [")[0]
    sea = lim["sea_margin_Pa"]
    ax[0].set_title(f"smallest {number(lim['min_Pa'] * 1e-6, 4)} MPa ({sym} at "
                    f"{lim['min_at_s']:.1f} s): {units.fmt_quantity(abs(sea), 'Pa')} "
                    f"{'below' if sea < 0 else 'above'} the sea, "
                    f"{number(lim['air_release_margin_Pa'] * 1e-6, 4)} MPa above air release "
                    f"({number(lim['air_release_Pa'] * 1e-3, 4)} kPa absolute)", fontsize=8)
    # the signal's own unit (kPa below 1 MPa, by the report's rule) and scale
    unit, k = units.quantity_unit(lim["dP_max_Pa"], "Pa")
    relief = lim["dP_relief_Pa"] * k
    dP = (np.asarray(s["P1"], float) - np.asarray(s["P2"], float)) * k
    ax[1].plot(*thin(run.time, dP), color="k", label=r"$P_1 - P_2$")
    # the signal sets the scale; the relief setting is drawn only where it is near enough to
    # be read on that scale (else the title states the margin)
    if lim["dP_max_Pa"] * RELIEF_SHOWN >= lim["dP_relief_Pa"]:
        ax[1].axhline(relief, ls="--", color="C3", lw=1.0,
                      label=r"relief $\pm\Delta P_{\mathrm{relief}}$")
        ax[1].axhline(-relief, ls="--", color="C3", lw=1.0)
    ax[1].set_ylabel(label("dP", unit=unit))
    share = 100 * lim["dP_max_Pa"] / lim["dP_relief_Pa"]
    ax[1].set_title(f"largest $|P_1 - P_2|$ = {units.fmt_quantity(lim['dP_max_Pa'], 'Pa')}, "
                    f"{number(share, 2)} % of the relief setting "
                    f"{units.fmt_quantity(lim['dP_relief_Pa'], 'Pa', 2)}")
    _time(ax[1])
    legend_above(fig)
    return fig


def scenario_figure(cfg):
    """The scenario's inputs beside the trajectory (Figure 3): F(t) and Δd̃1(t) [N] (top),
    Δd̃2(t) with the shock [N/s] (bottom, scaled without the shock, whose peak is annotated)."""
    sv = scenario.scenario_vector(cfg.scenario)
    sh = cfg.scenario.shock
    T = np.arange(0.0, cfg.simulation.duration + 1e-9, 0.01)
    if sh.enabled:  # resolve the short pulse
        T = np.union1d(T, np.linspace(sh.time, sh.time + sh.duration, 41))
    F, d1, d2 = scenario.disturbance_arrays(T, sv)
    fig, ax = figure(2, 1, height=3.8, sharex=True)
    ax[0].plot(T, F, color="C0", label=r"$F$")
    ax[0].plot(T, d1, color="C1", label=label("d1").split(" [")[0])
    ax[0].set_ylabel(r"$F$, " + label("d1"))
    ax[1].plot(T, d2, color="C2", label=label("d2").split(" [")[0] + " (with the shock)")
    ax[1].set_ylabel(label("d2"))
    if sh.enabled:
        calm = (T < sh.time) | (T > sh.time + sh.duration)
        lo, hi = float(np.min(d2[calm])), float(np.max(d2[calm]))
        pad = 0.08 * (hi - lo)
        if float(np.max(d2)) > hi + pad or float(np.min(d2)) < lo - pad:
            ax[1].set_ylim(lo - pad, hi + pad)
            annotate_offscale(ax[1], T, d2, (lo - pad, hi + pad),
                              [(sh.time, sh.time + sh.duration + 1e-9)], "N/s", color="C2",
                              what=f"shock ({sh.duration:g} s), peak")
    _time(ax[1])
    legend_above(fig)
    return settle_annotations(fig)


def _makers(runs: dict) -> dict:
    main = _main(runs)
    shock = main.config.scenario.shock
    figs = {"fig3_reference": lambda: fig3_reference(main),
            "fig4_tracking_error": lambda: fig4_tracking(runs),
            "fig5_pump_speed": lambda: fig5_pump(runs, shock.time),
            "fig7_diaphragm": lambda: fig7_diaphragm(main),
            "fig8_volumes": lambda: fig8_volumes(main),
            "pressures": lambda: fig_pressures(main)}
    if "x4h" in main.signals:
        figs["fig6_observers"] = lambda: fig6_observers(main)
    return dict(sorted(figs.items()))


def paper_figures(runs: dict) -> dict:
    """The paper's Figures 3-8 replicated from the Table 2 runs, and the pressures against
    their limits: ``{stem: matplotlib Figure}`` (stems of :data:`CAPTIONS`).

    Parameters
    ----------
    runs : dict
        ``{controller: RunResult}``: the Table 2 runs (those available are drawn).

    Returns
    -------
    dict
        ``{stem: matplotlib.figure.Figure}``.

    Examples
    --------
    >>> import eha_analysis as eha
    >>> cfg = eha.load()
    >>> runs = {c: eha.simulate(cfg, c, duration=2.0) for c in eha.CONTROLLERS}
    >>> sorted(eha.paper_figures(runs))[:2]
    ['fig3_reference', 'fig4_tracking_error']
    """
    return {stem: make() for stem, make in _makers(runs).items()}


def write_figures(runs: dict, outdir) -> dict:
    """Write Figures 3-8 and the pressures (SVG and PNG) for the runs available, as one set
    (:func:`eha_analysis.infra.plotting.save_figures`: a full disk leaves the previous
    figures, never a mix of new and old); return stem -> paths."""
    return save_figures(_makers(runs), outdir)
