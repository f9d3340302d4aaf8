r"""Figures of the theorem checks: the ESO errors with their bounds, V3 against the envelope, the gain study.

All in the one figure style (:mod:`eha_analysis.infra.plotting`): 6.8 in wide, legends above
the panels, mathtext labels with units.
"""

from __future__ import annotations

import numpy as np

from eha_analysis.analysis.eso_error import validity_map
from eha_analysis.analysis.theorem1 import GainStudy, Theorem1Result
from eha_analysis.analysis.theorem2 import Theorem2Result
from eha_analysis.figures.style import TIME_LABEL, number, pretty_unit, symbol
from eha_analysis.infra.plotting import figure, legend_above, save_figure
from eha_analysis.simulation.observers import ESOGains
from eha_analysis.infra import units

#: The paper's observer gains (marked in the gain study).
PAPER_GAINS = ESOGains()
#: Verdict colours of the gain study's map (codes of :func:`validity_map`) and their legend.
VERDICT_COLORS = ("#b7e4b0", "#fde49c", "#f4a3a3", "#bbbbbb")
VERDICT_LABELS = ("valid (continuous and discrete)", "valid for the continuous ESO only",
                  "not a bound (complex poles)", "discrete ESO unstable")
_OBSERVER_NAME = {"load": "load ESO", "comp": "compensator ESO"}


def _save(fig, outdir, stem):
    return save_figure(fig, outdir, stem)


def _peaks(t, y, n_bins=3000):
    """Decimate for plotting: the largest |y| in each of ``n_bins`` bins (peaks are kept)."""
    t, y = np.asarray(t, float), np.abs(np.asarray(y, float))
    if t.size <= 2 * n_bins:
        return t, y
    edges = np.linspace(0, t.size, n_bins + 1).astype(int)
    yy = np.where(np.isnan(y), -np.inf, y)
    idx = np.array([a + int(np.argmax(yy[a:b])) for a, b in zip(edges[:-1], edges[1:])])
    return t[idx], y[idx]


def _proxy(**kw):
    from matplotlib.lines import Line2D

    return Line2D([], [], **kw)


def _patch(**kw):
    from matplotlib.patches import Patch

    return Patch(**kw)


def plot_theorem1(res: Theorem1Result, outdir, stem="theorem1_errors") -> list:
    """$|e_4|$, $|e_5|$ over time against the three bounds per segment and the pointwise
    bound; writes ``stem``.svg/.png to ``outdir`` and returns the paths.

    Parameters
    ----------
    res : Theorem1Result
        The result of :func:`~eha_analysis.analysis.theorem1.theorem1_check`.
    outdir : path
        Directory the files are written to.
    stem : str
        File name without suffix (default ``theorem1_errors``).

    Returns
    -------
    list of str
        The paths written (SVG and PNG).

    Examples
    --------
    >>> import tempfile, eha_analysis as eha
    >>> run = eha.simulate(eha.load(), "C1-high", duration=3.0)
    >>> paths = eha.plot_theorem1(eha.theorem1_check(run), tempfile.mkdtemp())
    >>> sorted(p.rsplit(".", 1)[1] for p in paths)
    ['png', 'svg']
    """
    return _save(theorem1_figure(res), outdir, stem)


def theorem1_figure(res: Theorem1Result):
    """The figure of :func:`plot_theorem1` (not saved): per observer, the 1 kHz error at the
    samples and the continuous observer's largest error inside each sample, Theorem 1's
    bound of each segment for each reading, and the excluded event windows."""
    fig, axes = figure(len(res.observers), 1, sharex=True, squeeze=False, height=4.8)
    axes = axes[:, 0]
    excluded = False
    for ax, o in zip(axes, res.observers):
        s = res.series[o.name]
        t = s["time"]
        ax.semilogy(*_peaks(t, s["e_x"]), lw=0.7, color="k", label="1000 Hz observer $|e|$")
        if "e_x_continuous_max" in s:
            ax.semilogy(*_peaks(t, s["e_x_continuous_max"]), lw=0.6, color="tab:purple",
                        alpha=0.85, label="continuous observer $|e|$")
        for i, sg in enumerate(o.segments):
            xs = [sg.window_start_s, sg.end_s]
            lab = i == 0
            ax.plot(xs, [sg.theorem1_bound] * 2, color="tab:blue", lw=1.6,
                    label=r"$\alpha_1 \varepsilon_1 M / \alpha_2$, $M$ at 1000 Hz" if lab else None)
            if sg.continuous:
                ax.plot([sg.continuous["window_start_s"], sg.end_s], [sg.continuous["bound"]] * 2,
                        color="tab:purple", ls="--", lw=1.4,
                        label=r"$\alpha_1 \varepsilon_1 M / \alpha_2$, $M$ continuous"
                        if lab else None)
            ax.plot(xs, [sg.discrete_bound] * 2, color="tab:red", ls=":", lw=1.6,
                    label="rigorous bound at 1000 Hz" if lab else None)
            ax.axvspan(sg.start_s, sg.window_start_s, color="0.85", lw=0)
        for j in o.excluded:
            excluded = True
            ax.axvspan(j["t_jump_s"], j["end_s"], color="tab:red", alpha=0.12, lw=0)
        e = o.estimates[1]
        ax.set_ylabel(f"$|e_{e}|$ [{pretty_unit(o.unit_error)}]")
        top = max(max(sg.discrete_bound for sg in o.segments),
                  np.nanmax(np.abs(s["e_x"])))
        ax.set_ylim(top * 1e-5, top * 3)
        ax.set_title(f"{_OBSERVER_NAME.get(o.name, o.name)} ({symbol(o.estimates)})")
    axes[-1].set_xlabel(TIME_LABEL)
    handles, labels = axes[0].get_legend_handles_labels()
    extra = [_patch(color="0.85", label="observer transient")]
    if excluded:
        extra.append(_patch(color="tab:red", alpha=0.12, label="event window (excluded)"))
    handles += extra
    labels += [h.get_label() for h in extra]
    g = res.gains
    legend_above(fig, handles, labels, ncol=3,
                 title=(f"Theorem 1, {res.controller}: $\\alpha_1$ = {g.alpha1:g}, "
                        f"$\\alpha_2$ = {g.alpha2:g}, $\\varepsilon_1$ = {units.fmt_quantity(g.eps1, 's')}"))
    return fig


def plot_theorem2(res: Theorem2Result, outdir, stem="theorem2_lyapunov") -> list:
    """$V_3$ and its components against the envelope of eq. (19); writes ``stem``.svg/.png
    to ``outdir`` and returns the paths.

    Parameters
    ----------
    res : Theorem2Result
        The result of :func:`~eha_analysis.analysis.theorem2.theorem2_check`.
    outdir : path
        Directory the files are written to.
    stem : str
        File name without suffix (default ``theorem2_lyapunov``).

    Returns
    -------
    list of str
        The paths written (SVG and PNG).

    Examples
    --------
    >>> import tempfile, eha_analysis as eha
    >>> run = eha.simulate(eha.load(), "C1-high", duration=3.0)
    >>> paths = eha.plot_theorem2(eha.theorem2_check(run), tempfile.mkdtemp())
    >>> len(paths)
    2
    """
    return _save(theorem2_figure(res), outdir, stem)


def theorem2_figure(res: Theorem2Result):
    """The figure of :func:`plot_theorem2` (not saved)."""
    fig, ax = figure(height=3.4)
    t = res.time
    floor = 1e-16
    tv, v = _peaks(t, res.V3)
    ax.semilogy(tv, np.maximum(v, floor), color="k", lw=0.8, label="$V_3$ (SI values)")
    for i, c in ((1, "tab:blue"), (2, "tab:orange"), (3, "tab:green")):
        tz, z = _peaks(t, 0.5 * res.z[f"z{i}"] ** 2)
        ax.semilogy(tz, np.maximum(z, floor), lw=0.5, color=c, alpha=0.7,
                    label=f"$z_{i}^2/2$")
    te, e = _peaks(t, res.env)
    ax.semilogy(te, np.maximum(e, floor), color="tab:red", lw=1.5, ls="--",
                label="envelope (19)")
    if res.alternative:
        k = res.alternative["z3_scale"]
        ta, va = _peaks(t, 0.5 * (res.z["z1"] ** 2 + res.z["z2"] ** 2 + (k * res.z["z3"]) ** 2))
        ax.semilogy(ta, np.maximum(va, floor), color="tab:purple", lw=0.7, ls=":",
                    label="$V_3$ with $z_3 / m_L$ (m/s²)")
    events = [(d["start_s"], d["end_s"]) for d in res.summary.get("events", [])]
    for a, b in events:
        ax.axvspan(a, b, color="tab:red", alpha=0.12, lw=0)
    ax.set_ylim(floor * 1e3, max(res.V3.max(), res.env.max()) * 5)
    ax.set_xlabel(TIME_LABEL)
    ax.set_ylabel("$V_3$, $z_i^2/2$ [SI: m², m²/s², N²]")
    ax.set_title(f"Theorem 2, {res.controller}: $\\lambda$ = {res.lam:g} 1/s, "
                 f"$\\varepsilon$ = {number(res.eps, 4)}; max violation {number(res.max_violation)}")
    handles, labels = ax.get_legend_handles_labels()
    if events:
        handles.append(_patch(color="tab:red", alpha=0.12, label="load jump, shock"))
        labels.append("load jump, shock")
    legend_above(fig, handles, labels, ncol=4)
    return fig


def label_contours(ax, cs, fmt="{:g}", min_gap_pt=24.0, fontsize=7) -> list:
    """One label per contour level, on its longest line and at least ``min_gap_pt`` from
    every other label and from the panel's edge; a level with no such place goes unlabelled
    (``clabel`` labels every segment, and where the contours crowd into a narrow strip
    their labels overlap). Returns the labels drawn (matplotlib ``Text``)."""
    trans = ax.transData
    box = ax.get_window_extent()
    scale = ax.figure.dpi / 72.0
    gap = min_gap_pt * scale
    placed, texts = [], []
    for level, path in zip(cs.levels, cs.get_paths()):
        lines = [np.asarray(v) for v in path.to_polygons(closed_only=False) if len(v) >= 2]
        lines.sort(key=lambda v: -np.sum(np.hypot(*np.diff(trans.transform(v), axis=0).T)))
        where = None
        for v in lines:
            pts = trans.transform(v)
            inside = ((pts[:, 0] > box.x0 + gap / 2) & (pts[:, 0] < box.x1 - gap / 2)
                      & (pts[:, 1] > box.y0 + gap / 2) & (pts[:, 1] < box.y1 - gap / 2))
            # candidates from the middle of the line outwards
            order = np.argsort(np.abs(np.arange(len(pts)) - (len(pts) - 1) / 2))
            for i in order:
                if inside[i] and all(np.hypot(*(pts[i] - q)) >= gap for q in placed):
                    where = (v[i], pts[i])
                    break
            if where is not None:
                break
        if where is None:
            continue
        placed.append(where[1])
        texts.append(ax.text(*where[0], fmt.format(level), fontsize=fontsize, ha="center",
                             va="center", color="0.2", zorder=4,
                             bbox={"boxstyle": "round,pad=0.1", "fc": "white", "ec": "none",
                                   "alpha": 0.85}))
    return texts


def plot_gain_study(study: GainStudy | None, outdir, dt, eps1s=(0.005, 0.01, 0.02),
                    stem="theorem1_gain_study", alpha1_range=(1.0, 25.0),
                    alpha2_range=(1.0, 80.0)) -> list:
    """Verdict maps (analytic) per $\\varepsilon_1$ and, if a study ran, measured/bound ratios
    at its points; writes ``stem``.svg/.png to ``outdir`` and returns the paths."""
    return _save(gain_study_figure(study, dt, eps1s, alpha1_range, alpha2_range), outdir, stem)


def gain_study_figure(study: GainStudy | None, dt, eps1s=(0.005, 0.01, 0.02),
                      alpha1_range=(1.0, 25.0), alpha2_range=(1.0, 80.0)):
    """The figure of :func:`plot_gain_study` (not saved): one row per $\\varepsilon_1$
    (verdict map; with a study also the load and compensator ESO's measured / Theorem 1
    ratios), or without a study one row of verdict maps."""
    from matplotlib.colors import BoundaryNorm, ListedColormap, LogNorm

    if study is not None:
        eps1s = study.eps1s
    eps1s = tuple(eps1s)
    kinds = ("verdict",) if study is None else ("verdict", "load", "comp")
    if study is None:
        nrows, ncols = 1, len(eps1s)
        cell = lambda j, k: (0, j)  # noqa: E731
    else:
        nrows, ncols = len(eps1s), len(kinds)
        cell = lambda j, k: (j, k)  # noqa: E731
    fig, axes = figure(nrows, ncols, squeeze=False, sharex=True, sharey=True,
                       height=2.1 * nrows + 0.9)
    a1 = np.linspace(*alpha1_range, 73)
    a2 = np.linspace(*alpha2_range, 61)
    cmap = ListedColormap(VERDICT_COLORS)
    norm = BoundaryNorm([-0.5, 0.5, 1.5, 2.5, 3.5], 4)
    # the colour scale spans the measured ratios of the runs that stayed on track (log: they
    # span decades); an off-track run's ratio (ringed red, its number printed) lies beyond it
    # and takes the scale's top colour, so it does not stretch the scale for all the others
    def finite(p, k):
        r = p[k]["ratio_theorem1"]
        return np.isfinite(r) and r > 0

    pts = [p for p in (study.points if study else []) if p["ran"]]
    every = [p[k]["ratio_theorem1"] for p in pts for k in kinds
             if k != "verdict" and finite(p, k)]
    ratios = [p[k]["ratio_theorem1"] for p in pts if p.get("loop_ok", True) for k in kinds
              if k != "verdict" and finite(p, k)] or every
    rnorm = LogNorm(min(ratios, default=1e-2), max(ratios, default=2.0))
    beyond = any(r > rnorm.vmax for r in every)
    sc = None
    for j, e in enumerate(eps1s):
        vm = validity_map(a1, a2, e, dt)
        for k, kind in enumerate(kinds):
            ax = axes[cell(j, k)]
            ax.grid(False)
            ax.imshow(vm["code"], cmap=cmap, norm=norm, origin="lower", aspect="auto",
                      extent=(a1[0], a1[-1], a2[0], a2[-1]), interpolation="nearest",
                      alpha=1.0 if kind == "verdict" else 0.35)
            ax.plot(a1, a1 ** 2 / 4.0, color="k", lw=0.8)
            ax.axvline(2.0 * e / dt, color="k", lw=0.8, ls="--")
            if e == PAPER_GAINS.eps1 and kind == "verdict":
                ax.plot(PAPER_GAINS.alpha1, PAPER_GAINS.alpha2, marker="*", color="k", ms=9,
                        mfc="white", zorder=5, ls="none")
            ax.set_xlim(*alpha1_range)
            ax.set_ylim(*alpha2_range)
            if kind == "verdict":
                rd = np.where(np.isfinite(vm["ratio_d"]), vm["ratio_d"], np.nan)
                cs = ax.contour(a1, a2, rd, levels=[1.01, 1.1, 1.5, 2, 4], colors="0.3",
                                linewidths=0.5)
                label_contours(ax, cs)
                ax.set_title(rf"$\varepsilon_1$ = {units.fmt_quantity(e, 's')}: verdict")
            else:
                for p in (p for p in study.points if p["eps1"] == e):
                    if not p["ran"]:
                        ax.plot(p["alpha1"], p["alpha2"], "x", color="k", ms=5)
                        continue
                    r = p[kind]["ratio_theorem1"]
                    ok = p.get("loop_ok", True)
                    sc = ax.scatter([p["alpha1"]], [p["alpha2"]], c=[r], cmap="viridis",
                                    norm=rnorm, s=50, edgecolors="k" if ok else "red",
                                    linewidths=0.5 if ok else 1.5, zorder=6)
                    # centred above its point, clear of the marker (radius 4 pt, 5 with a
                    # red ring): the points are 5 apart in alpha_1, more than a label's
                    # width, and 11 or more in alpha_2, more than its height
                    ax.annotate(f"{r:.3g}" if r < 1e3 else f"{r:.0f}", (p["alpha1"], p["alpha2"]),
                                fontsize=7, ha="center", va="bottom",
                                xytext=(0, 6.5), textcoords="offset points")
                ax.set_title(_OBSERVER_NAME[kind])
    for ax in axes.flat:
        ax.set_xlabel(r"$\alpha_1$ [-]")
        ax.set_ylabel(r"$\alpha_2$ [-]")
        ax.label_outer()
        if not ax.get_subplotspec().is_first_col():
            ax.yaxis.set_visible(False)  # shared with the row's first panel
    if sc is not None:
        cb = fig.colorbar(sc, ax=axes[:, -1].tolist(), shrink=min(1.0, 0.45 * nrows), aspect=25,
                          extend="max" if beyond else "neither")
        cb.set_label("measured / Theorem 1 bound [-]")
    handles = [_patch(color=c, label=lab) for c, lab in zip(VERDICT_COLORS, VERDICT_LABELS)]
    handles += [_proxy(color="k", lw=0.8, label=r"$\alpha_2 = \alpha_1^2 / 4$"),
                _proxy(color="k", lw=0.8, ls="--",
                       label=rf"$\alpha_1 = 2 \varepsilon_1 / \Delta t$ ($\Delta t$ = {units.fmt_quantity(dt, 's')})"),
                _proxy(color="k", marker="*", ms=9, mfc="white", ls="none",
                       label="the paper's gains")]
    if study is not None:
        handles += [_proxy(color="k", marker="x", ls="none",
                           label="not run (discrete ESO unstable)"),
                    _proxy(marker="o", ls="none", mfc="none", mec="red", mew=1.5,
                           label=r"closed loop off track ($|z_1|$ > limit)")]
    legend_above(fig, handles, [h.get_label() for h in handles], ncol=3)
    return fig
