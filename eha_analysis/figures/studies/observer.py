"""Study figures: the observer's poles, its stability region and the noise/tracking
trade-off.
"""

from __future__ import annotations

import numpy as np

from eha_analysis.analysis.observer_study import (
    PAPER_GAINS,
    PoleSweep,
    TrackingTradeoff,
    discrete_stable_region,
    observer_poles,
)
from eha_analysis.figures.studies.axes import (
    _log_ticks,
    _patch,
    _proxy,
    error_scale,
    quantity_label,
)
from eha_analysis.figures.style import param_label, param_symbol
from eha_analysis.infra import units
from eha_analysis.infra.plotting import figure, legend_above
from eha_analysis.simulation.observers import ESOGains


def plot_pole_sweeps(sweeps, mark: ESOGains = PAPER_GAINS):
    """Continuous poles and discrete $|z|$ versus each swept gain (one row per sweep:
    continuous left, implemented right), the paper's value marked.

    Parameters
    ----------
    sweeps : sequence of PoleSweep
        The sweeps (:func:`~eha_analysis.analysis.observer_study.pole_sweep`), one row each.
    mark : ESOGains
        The gains whose values are marked (default: the paper's).

    Returns
    -------
    matplotlib.figure.Figure

    Examples
    --------
    >>> import eha_analysis as eha
    >>> fig = eha.plot_pole_sweeps([eha.pole_sweep("eps1")])
    >>> len(fig.axes)
    2
    """
    n = len(sweeps)
    fig, axes = figure(n, 2, squeeze=False, height=1.75 * n + 0.8)
    for j, sw in enumerate(sweeps):
        P = np.array([r.poles for r in sw.results])
        Z = np.array([r.discrete_poles for r in sw.results])
        a0, a1 = axes[j, 0], axes[j, 1]
        x = np.asarray(sw.values, float)
        for k in range(P.shape[1]):
            im = np.abs(P[:, k].imag)
            a0.loglog(x, np.abs(P[:, k].real), color=f"C{k}",
                      label=rf"$-\mathrm{{Re}}\,s_{k + 1}$")
            if k == 0 and np.any(im > 0):
                a0.loglog(x, np.where(im > 0, im, np.nan), ":", color="C2",
                          label=r"$|\mathrm{Im}\,s|$ (complex pair)")
            a1.semilogx(x, np.abs(Z[:, k]), color=f"C{k}", label=f"$|z_{k + 1}|$")
        a1.axhline(1.0, color="k", lw=0.8, label="$|z|$ = 1 (stability limit)")
        unit = "s" if sw.param == "eps1" else "-"
        for ax in (a0, a1):
            ax.axvline(getattr(mark, sw.param), color="r", ls="--", lw=0.8,
                       label="paper value")
            ax.grid(True, which="both", alpha=0.3)
            ax.set_xlabel(param_label(sw.param, unit))
            _log_ticks(ax, "x", x)
        a0.set_ylabel(r"$-\mathrm{Re}\,s$, $|\mathrm{Im}\,s|$ [rad/s]")
        a1.set_ylabel("$|z|$ [-]")
        if j == 0:
            a0.set_title("continuous error poles $s$")
            a1.set_title(rf"implemented (forward Euler, $\Delta t$ = {units.fmt_quantity(sw.dt, 's')})")
    legend_above(fig, ncol=4)
    return fig


def plot_stability_region(dt=1.0e-3, mark: ESOGains = PAPER_GAINS, extra=()):
    """Stable region of the implemented ESO in $(l_1, l_2) = (\\alpha_1/\\varepsilon_1,
    \\alpha_2/\\varepsilon_1^2)$, in 1/ms and 1/ms²; the paper's gains marked.

    Parameters
    ----------
    dt : float
        Sample time of the forward-Euler observer [s] (default 1 ms).
    mark : ESOGains
        The gains marked, and whose eps1 is varied along the dotted line (default: the
        paper's).
    extra : sequence of (ESOGains, str)
        Further gains to mark, each with its legend label.

    Returns
    -------
    matplotlib.figure.Figure

    Examples
    --------
    >>> import eha_analysis as eha
    >>> fig = eha.plot_stability_region(1e-3)
    >>> len(fig.axes)
    1
    """
    fig, ax = figure(height=3.6)
    l1 = np.linspace(1.0, 4.5 / dt, 400)
    l2 = np.linspace(1.0, 2.2 / dt ** 2, 400)
    L1, L2 = np.meshgrid(l1, l2)
    ok = discrete_stable_region(L1 * dt, L2 * dt * dt).astype(float)
    k1, k2 = 1e-3, 1e-6  # 1/s -> 1/ms, 1/s^2 -> 1/ms^2
    ax.contourf(L1 * k1, L2 * k2, ok, levels=[0.5, 1.5], colors=["#cde"], alpha=0.8)
    ax.contour(L1 * k1, L2 * k2, ok, levels=[0.5], colors="b", linewidths=1)
    eps = np.logspace(-3.5, -1.5, 200)
    ax.plot(mark.alpha1 / eps * k1, mark.alpha2 / eps ** 2 * k2, "k:", lw=1,
            label=rf"$\alpha_1$ = {mark.alpha1:g}, $\alpha_2$ = {mark.alpha2:g}, "
                  r"$\varepsilon_1$ varied")
    ax.plot([mark.l1 * k1], [mark.l2 * k2], "r*", ms=11, ls="none",
            label=rf"paper: $l_1$ = {mark.l1 * k1:.3g}/ms, $l_2$ = {mark.l2 * k2:.3g}/ms²")
    for g, lab in extra:
        ax.plot([g.l1 * k1], [g.l2 * k2], "o", ls="none", label=lab)
    ax.set_xlim(0, l1[-1] * k1)
    ax.set_ylim(0, l2[-1] * k2)
    ax.set_xlabel(r"$l_1 = \alpha_1 / \varepsilon_1$ [1/ms]")
    ax.set_ylabel(r"$l_2 = \alpha_2 / \varepsilon_1^2$ [1/ms²]")
    handles = [_patch(color="#cde", label=rf"stable at $\Delta t$ = {units.fmt_quantity(dt, 's')} (forward Euler)"),
               _proxy(color="b", lw=1, label="stability boundary")]
    h, lab = ax.get_legend_handles_labels()
    legend_above(fig, handles + h, [x.get_label() for x in handles] + lab, ncol=2,
                 title=r"continuous ESO: stable for all $l_1, l_2 > 0$")
    return fig


def plot_tradeoff(sweep: PoleSweep, tracking: TrackingTradeoff | None = None,
                  mark: ESOGains = PAPER_GAINS):
    """Noise gain versus the implemented bandwidth along the sweep and (if given) the
    tracking error versus $\\varepsilon_1$."""
    n = 2 if tracking else 1
    fig, axes = figure(1, n, squeeze=False, height=3.0)
    ax = axes[0, 0]
    bw = np.array([r.bandwidth_discrete_rad_s for r in sweep.results])
    ng = np.array([r.noise_gain_ext for r in sweep.results])
    ok = np.isfinite(bw) & np.isfinite(ng)
    ax.loglog(bw[ok], ng[ok], "-", label=f"implemented ESO, {param_symbol(sweep.param)} swept")
    pm = observer_poles(mark.alpha1, mark.alpha2, mark.eps1, sweep.dt)
    ax.loglog([pm.bandwidth_discrete_rad_s], [pm.noise_gain_ext], "r*", ms=11, ls="none",
              label="paper gains")
    ax.set_xlabel("estimation bandwidth [rad/s]")
    ax.set_ylabel(r"std($\hat{x}_e$) / std(noise) [1/s]")
    ax.grid(True, which="both", alpha=0.3)
    _log_ticks(ax, "x", bw[ok])
    _log_ticks(ax, "y", ng[ok])
    ax.set_title("noise amplification")
    if tracking:
        ax = axes[0, 1]
        rows = [r for r in tracking.rows if "e_max_m" in r]
        eps = [r["eps1"] for r in rows]
        eu, ef = error_scale("m", [r["e_max_m"] for r in rows])
        if rows:
            ax.loglog(eps, [ef * r["e_max_m"] for r in rows], "o-", color="C1", ms=4,
                      label=r"$\|e\|_{\max}$")
            _log_ticks(ax, "y", [ef * r["e_max_m"] for r in rows])
        for i, e in enumerate(r["eps1"] for r in tracking.rows if "error" in r):
            ax.axvline(e, color="k", ls=":", lw=0.8, label="diverged run" if i == 0 else None)
        ax.axvline(mark.eps1, color="r", ls="--", lw=0.8, label=r"paper $\varepsilon_1$")
        ax.set_xlabel(param_label("eps1", "s"))
        ax.set_ylabel(quantity_label("e_max_m", eu))
        ax.grid(True, which="both", alpha=0.3)
        _log_ticks(ax, "x", [r["eps1"] for r in tracking.rows])
        ax.set_title(f"tracking error of {tracking.controller}")
    legend_above(fig, ncol=3)
    return fig
