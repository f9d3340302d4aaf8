"""Study figures: a Monte Carlo study's ECDFs, percentile bands and sensitivity
scatter, written as files.
"""

from __future__ import annotations

import math

import numpy as np

from eha_analysis.analysis.montecarlo import METRICS, MonteCarloStudy
from eha_analysis.figures.studies.axes import (
    QUANTITIES,
    _legend,
    _log_ticks,
    _param_axis,
    _proxy,
    error_scale,
    param_unit,
)
from eha_analysis.figures.style import TIME_LABEL, label, pretty_unit
from eha_analysis.infra.plotting import figure, legend_above, save_figure


def _metric_axis(key, values=()):
    """(label, factor) of a Monte Carlo metric axis for SI ``values`` (:func:`error_scale`)."""
    text, si = QUANTITIES[key]
    u, f = error_scale(si, values)
    return f"{text} [{pretty_unit(u)}]", f


def _ok_values(rows, key):
    return [r[key] for rr in rows for r in rr if r["status"] == "ok"]


def plot_mc_ecdf(rows: dict, metrics=METRICS):
    """Empirical distribution function of each metric per controller over Monte Carlo runs
    (``rows``: controller -> run rows of :func:`eha_analysis.analysis.montecarlo.read_rows`);
    dashed: median, dotted: 95th percentile."""
    fig, axes = figure(1, len(metrics), squeeze=False, height=2.9)
    for ax, key in zip(axes[0], metrics):
        xlab, f = _metric_axis(key, _ok_values(rows.values(), key))
        allx = []
        for j, (c, rr) in enumerate(rows.items()):
            x = np.sort([f * r[key] for r in rr if r["status"] == "ok"])
            x = x[np.isfinite(x) & (x > 0)]
            if not x.size:
                continue
            allx.append(x)
            y = np.arange(1, x.size + 1) / x.size
            ax.step(x, y, where="post", color=f"C{j}", label=c)
            ax.axvline(np.median(x), color=f"C{j}", ls="--", lw=0.8)
            ax.axvline(np.quantile(x, 0.95), color=f"C{j}", ls=":", lw=0.8)
        if allx:
            ax.set_xscale("log")
            _log_ticks(ax, "x", np.concatenate(allx))
        ax.set_xlabel(xlab)
        ax.set_ylabel("fraction of runs [-]")
        ax.set_ylim(0, 1.02)
    handles = [_proxy(color=f"C{j}", label=c) for j, c in enumerate(rows)]
    handles += [_proxy(color="0.3", ls="--", lw=0.8, label="median"),
                _proxy(color="0.3", ls=":", lw=0.8, label="95th percentile")]
    _legend(fig, handles, ncol=min(len(handles), 7))
    return fig


#: The percentiles of :func:`plot_mc_bands` [%]: the outer band, the inner band, the median.
BANDS = (5.0, 25.0, 50.0, 75.0, 95.0)


def plot_mc_bands(bands: dict):
    """Monte Carlo percentile bands of the tracking error and the pump speed over time.

    ``bands``: controller -> :func:`mc_band_percentiles` plus ``"nominal"`` (the nominal
    run's same quantities). One column per controller: the largest |z1| of each 0.05 s on a
    log scale and the pump speed w on a linear one, each scale set by the data it shows; the
    5-95 % band light, the 25-75 % band dark, the median solid, the nominal plant dashed."""
    names = list(bands)
    fig, axes = figure(2, len(names), squeeze=False, height=4.6, sharex=True)
    for j, n in enumerate(names):
        b = bands[n]
        for row, key in enumerate(("z1", "w")):
            ax = axes[row, j]
            t, q = b[f"time_{key}"], np.asarray(b[key], float)
            k = 1e3 if key == "z1" else 1.0
            ax.fill_between(t, k * q[0], k * q[4], color=f"C{j}", alpha=0.25, lw=0,
                            label="5-95 % of the runs")
            ax.fill_between(t, k * q[1], k * q[3], color=f"C{j}", alpha=0.55, lw=0,
                            label="25-75 %")
            ax.plot(t, k * q[2], color=f"C{j}", lw=0.8, label="median")
            ax.plot(t, k * np.asarray(b["nominal"][key]), color="k", ls="--", lw=0.6,
                    label="nominal plant")
            if key == "z1":
                ax.set_yscale("log")
                top = float(np.max(k * q[4]))
                ax.set_ylim(top * 1e-5, top * 2)
                ax.set_title(f"{n}: largest $|z_1|$ of each 0.05 s")
                ax.set_ylabel(r"$|z_1|$ [mm]")  # each panel on its own scale
            else:
                ax.set_title(f"{n}: pump speed $w$")
                ax.set_ylabel(label("w"))
                ax.set_xlabel(TIME_LABEL)
    legend_above(fig, *axes[0, 0].get_legend_handles_labels())
    return fig


#: Window [s] over which :func:`mc_band_percentiles` takes each run's largest |z1|, and the
#: pump speed's sampling [s] in the bands.
BAND_WINDOW_S, BAND_STEP_S = 0.05, 0.01


def band_series(run) -> dict:
    """One run's quantities of :func:`plot_mc_bands`: the largest |z1| of each
    :data:`BAND_WINDOW_S` [m] and the pump speed every :data:`BAND_STEP_S` [rad/s]."""
    t = np.asarray(run.time, float)
    dt = float(t[1] - t[0])
    per, step = max(1, round(BAND_WINDOW_S / dt)), max(1, round(BAND_STEP_S / dt))
    n = (t.size // per) * per
    z = np.abs(np.asarray(run.z1, float))[:n].reshape(-1, per)
    return {"time_z1": t[:n].reshape(-1, per).mean(axis=1), "z1": z.max(axis=1),
            "time_w": t[::step], "w": np.asarray(run.signals["w"], float)[::step]}


def mc_band_percentiles(series) -> dict:
    """The :data:`BANDS` percentiles over ``series`` (:func:`band_series` of runs of one
    controller on one time grid), per time point."""
    series = list(series)
    out = {"n": len(series)}
    for key in ("z1", "w"):
        out[f"time_{key}"] = series[0][f"time_{key}"]
        out[key] = np.percentile(np.stack([x[key] for x in series]), BANDS, axis=0)
    return out


def plot_mc_sensitivity(rows: dict, dists, key="e_max_m", ncols=3):
    """A metric (default $\\|e\\|_{\\max}$) of each run against each uncertain parameter,
    every controller of ``rows`` (controller -> run rows) in its colour; ``dists``: the
    study's distributions (the fixed ones are left out)."""
    from matplotlib.ticker import MaxNLocator

    varied = [d.path for d in dists if d.kind != "fixed"]
    ncol = min(ncols, max(1, len(varied)))
    nrow = max(1, math.ceil(len(varied) / ncol))
    fig, axes = figure(nrow, ncol, squeeze=False, height=1.75 * nrow + 0.6)
    ylab, yf = _metric_axis(key, _ok_values(rows.values(), key))
    for ax, p in zip(axes.flat, varied):
        ok_all = [r for rr in rows.values() for r in rr if r["status"] == "ok"]
        xlab, xf = _param_axis(p, param_unit(p), [r["params"][p] for r in ok_all])
        ally = []
        for j, (c, rr) in enumerate(rows.items()):
            ok = [r for r in rr if r["status"] == "ok"]
            y = yf * np.array([r[key] for r in ok], float)
            ally.append(y)
            ax.scatter([xf * r["params"][p] for r in ok], y, s=6, alpha=0.7,
                       color=f"C{j}", label=c, linewidths=0)
        y = np.concatenate(ally) if ally else np.array([])
        y = y[np.isfinite(y) & (y > 0)]
        if y.size:
            ax.set_yscale("log")
            _log_ticks(ax, "y", y)
        ax.xaxis.set_major_locator(MaxNLocator(4))
        ax.set_xlabel(xlab)
        ax.set_ylabel(ylab)
    for ax in list(axes.flat)[len(varied):]:
        ax.set_visible(False)
    handles = [_proxy(color=f"C{j}", marker="o", ls="none", ms=4, label=c)
               for j, c in enumerate(rows)]
    _legend(fig, handles, ncol=min(len(handles), 6))
    return fig


def write_montecarlo_figures(rows, spec: MonteCarloStudy, out) -> list:
    """Histograms of the three metrics and $\\|e\\|_{\\max}$ against each uncertain parameter
    (SVG+PNG)."""
    from matplotlib.ticker import MaxNLocator

    ok = [r for r in rows if r["status"] == "ok"]
    if not ok:
        return []
    paths = []
    fig, axes = figure(1, len(METRICS), squeeze=False, height=2.7)
    for ax, key in zip(axes[0], METRICS):
        xlab, f = _metric_axis(key, _ok_values([ok], key))
        x = f * np.array([r[key] for r in ok], float)
        pos = x[np.isfinite(x) & (x > 0)]
        if len(pos):
            lo, hi = np.log10(pos.min()), np.log10(pos.max())
            bins = np.logspace(lo, hi if hi > lo else lo + 1, 30)
            ax.hist(pos, bins=bins, color="C0", alpha=0.8)
            ax.set_xscale("log")
            _log_ticks(ax, "x", pos)
        ax.axvline(np.median(x), color="k", lw=1, label="median")
        ax.axvline(np.quantile(x, 0.95), color="C3", lw=1, ls="--", label="95th percentile")
        ax.set_xlabel(xlab)
        ax.set_ylabel("runs [-]")
        ax.yaxis.set_major_locator(MaxNLocator(integer=True))
    h, lab = axes[0, 0].get_legend_handles_labels()
    legend_above(fig, h, lab, ncol=2,
                 title=f"{spec.controller}: {len(ok)} Monte Carlo runs (seed {spec.seed})")
    paths += save_figure(fig, out, f"mc_{spec.controller}_metrics")
    if any(d.kind != "fixed" for d in spec.dists):
        fig = plot_mc_sensitivity({spec.controller: rows}, spec.dists)
        paths += save_figure(fig, out, f"mc_{spec.controller}_sensitivity")
    return paths
