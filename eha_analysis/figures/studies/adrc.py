"""Study figures: the C5 (ADRC) gain study."""

from __future__ import annotations

import numpy as np

from eha_analysis.analysis.adrc_study import ADRCStudy
from eha_analysis.figures.studies.axes import _log_ticks, _proxy
from eha_analysis.infra.plotting import figure, legend_above


def _nan_for_none(v):
    return np.nan if v is None else float(v)


def plot_adrc_study(study: ADRCStudy):
    """Oscillation index and linear gain margin over the grid, the chosen point marked.

    Parameters
    ----------
    study : ADRCStudy
        The result of :func:`~eha_analysis.analysis.adrc_study.adrc_study`.

    Returns
    -------
    matplotlib.figure.Figure

    Examples
    --------
    >>> import eha_analysis as eha
    >>> st = eha.adrc_study(eha.load(), omega_o=(50.0,), omega_c=(12.5,))
    >>> len(eha.plot_adrc_study(st).axes)
    2
    """
    wo, wc = np.array(study.omega_o), np.array(study.omega_c)
    osc = np.array([[study.point(a, b)["oscillation_rad_s"] for a in wo] for b in wc], float)
    gm = np.array([[_nan_for_none(study.point(a, b)["gain_margin"]) for a in wo] for b in wc])
    fig, ax = figure(1, 2, height=2.9)
    any_bad = False
    for i, (b, row) in enumerate(zip(wc, osc)):
        ax[0].plot(wo, np.where(np.isfinite(row) & (row > 0), row, np.nan), marker="o", ms=3,
                   color=f"C{i}", label=rf"$\omega_c$ = {b:g} rad/s")
    for i, (b, row) in enumerate(zip(wc, gm)):
        ax[1].plot(wo, row, marker="o", ms=3, color=f"C{i}")
        bad = np.isnan(row)
        any_bad |= bool(bad.any())
        ax[1].plot(wo[bad], np.zeros(bad.sum()), marker="x", ls="none", color=f"C{i}")
    pos = osc[np.isfinite(osc) & (osc > 0)]
    if pos.size and pos.max() / pos.min() > 10:
        ax[0].set_yscale("log")
        _log_ticks(ax[0], "y", pos)
    ax[0].axhline(study.chosen.get("threshold_rad_s", np.nan), color="k", lw=0.8, ls="--",
                  label="limit-cycle threshold")
    ax[0].set_ylabel("oscillation index [rad/s]")
    ax[0].set_title("pump speed in the retraction")
    ax[1].axhline(1.0, color="k", lw=0.8, ls="-.", label="gain margin 1")
    ax[1].set_ylabel("gain margin [-]")
    ax[1].set_title("linear loop at $x_L$ = 0, retracting")
    ch = study.chosen
    for a, key in ((ax[0], "oscillation_rad_s"), (ax[1], "gain_margin")):
        a.plot([ch["omega_o_rad_s"]], [ch[key]], marker="*", ms=11, color="k", ls="none",
               label="chosen point" if a is ax[0] else None)
        a.set_xlabel(r"observer bandwidth $\omega_o$ [rad/s]")
    top = float(np.nanmax(gm)) if np.isfinite(gm).any() else 1.0
    ax[1].set_ylim(-0.2, 1.1 * max(top, 1.0))
    handles, labels = ax[0].get_legend_handles_labels()
    h1, l1 = ax[1].get_legend_handles_labels()
    handles, labels = handles + h1, labels + l1
    if any_bad:
        handles.append(_proxy(marker="x", ls="none", color="0.3"))
        labels.append("at 0: linear loop unstable")
    legend_above(fig, handles, labels, ncol=min(len(handles), 4))
    return fig
