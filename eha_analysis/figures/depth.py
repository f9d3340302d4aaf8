"""Figures of the depth study (:mod:`eha_analysis.analysis.depth`).

:func:`plot_depth`: eight panels against depth [m], the paper's design depth marked
by a dotted vertical line: the fixed model's beta ratio against each controller's
working range; the circuit's bulk modulus and the hydraulic natural frequency;
||e||_max per controller and policy (a cross or a plus: a run that is not stable,
whose numbers are not demand); the RMS motor torque, the energy drawn per cycle and
how far the lowest chamber falls below the sea, of the stable runs, against the
motor's rating and the seal's margin; the compensator's travel and overpressure after
the dive and after the mission against the seal's minimum.

:func:`plot_beta_boundary`: the linearized loop's gain margin of each controller
against the ratio beta_plant / beta_ctrl (the least stable of three positions; a gap:
the linear loop is unstable), the ratios where the simulated runs stop being stable
(dashed), and the range the fixed model meets between the surface and the deepest
depth (shaded), all with the oil models off."""

from __future__ import annotations

import numpy as np

from eha_analysis.analysis.depth import DepthStudy
from eha_analysis.figures.studies import _log_ticks
from eha_analysis.infra.plotting import figure, legend_above, state_constant

#: Line styles per policy.
POLICY_LINES = {"fixed": "--", "scheduled": "-"}


def _plain(fig):
    """No offset or multiplier text on the figure's linear axes."""
    for a in fig.axes:
        for axis, name in ((a.xaxis, "x"), (a.yaxis, "y")):
            if axis.get_scale() == "linear":
                a.ticklabel_format(axis=name, style="plain", useOffset=False)


def _design(ax, study):
    ax.axvline(study.design.depth_m, color="0.5", ls=":", lw=1.0)


def plot_depth(study: DepthStudy):
    """The depth study's eight panels against depth [m] (module docstring).

    Colours are the controllers, line styles the policies (solid: scheduled, dashed: fixed);
    a run that is not stable is a cross (fixed) or a plus (scheduled) where it has a value,
    and is not joined to its neighbours.

    Parameters
    ----------
    study : DepthStudy
        The result of :func:`~eha_analysis.analysis.depth.depth_study`.

    Returns
    -------
    matplotlib.figure.Figure

    Examples
    --------
    >>> from eha_analysis.analysis.depth import depth_study
    >>> from eha_analysis.figures.depth import plot_depth
    >>> from eha_analysis.infra.plotting import check_figure
    >>> st = depth_study(depths=[0.0, 3000.0], controllers=["C2"], duration=2.0, progress=False,
    ...                  boundary=False, with_variants=False)
    >>> check_figure(plot_depth(st))
    []
    """
    z = np.array(study.depths_m, float)
    fig, axes = figure(4, 2, height=8.4)  # with its legend and caption within a page
    colors = {c: f"C{i % 10}" for i, c in enumerate(study.controllers)}
    cross = {"fixed": "x", "scheduled": "+"}

    # (a) the fixed model's beta ratio against each controller's working range
    ax = axes[0, 0]
    ax.plot(z, study.series("beta_ratio_fixed"), marker="o", color="k",
            label=r"$\beta_{plant}/\beta_{ctrl}$ of the fixed model")
    for c, b in study.boundaries.items():
        for key in ("sim_lower", "sim_upper"):
            if b.get(key):
                ax.axhline(float(np.sqrt(b[key][0] * b[key][1])), color=colors.get(c, "C7"),
                           ls=":", lw=1.4, label=f"{c}: edge of its working range")
    ax.set_yscale("log")
    ax.set_ylabel(r"$\beta_{plant}/\beta_{ctrl}$ [-]")

    # (b) the circuit's modulus and the hydraulic natural frequency
    ax = axes[0, 1]
    ax.plot(z, study.series("beta_rest_Pa") / 1e9, marker="D", color="C5",
            label=r"circuit's $\beta_e$ (left axis)")
    ax.set_ylabel(r"$\beta_e$ at rest [GPa]")
    ax2 = ax.twinx()
    wn = study.series("wn_rad_s")
    if np.isfinite(wn).any():
        ax2.plot(z, wn, marker="^", color="C9", ls="--",
                 label=r"$\omega_h$ at $x_1$ = 150 mm (right axis)")
    ax2.set_ylabel(r"$\omega_h$ [rad/s]")

    def per_run(ax, key, scale, ylabel, log=False, stable_only=False, depth_key=None):
        for pol in study.policies:
            for c in study.controllers:
                rows = [study.run(c, d, pol) for d in study.depths_m]
                y = np.array([scale * r[key] if r.get(key) is not None else np.nan
                              for r in rows], float) if depth_key is None else \
                    np.array([scale * depth_key(r) if depth_key(r) is not None else np.nan
                              for r in rows], float)
                ok = np.array([r["status"] == "stable" for r in rows])
                ax.plot(z, np.where(ok, y, np.nan), marker="o", ms=4, ls=POLICY_LINES[pol],
                        color=colors[c], label=f"{c}, {pol} model")
                bad = ~ok
                if not stable_only and bad.any():
                    # a run that is not stable has no value to plot (its error describes the
                    # chattering): a mark in a strip at the top of the axes, at its depth
                    ax.plot(z[bad], np.full(int(bad.sum()), 0.94), ls="none",
                            marker=cross[pol], ms=9, mew=1.5, color=colors[c],
                            transform=ax.get_xaxis_transform(), clip_on=False)
        if log:
            ax.set_yscale("log")
        ax.set_ylabel(ylabel)

    per_run(axes[1, 0], "e_max_m", 1e3, r"$\|e\|_{\max}$ [mm]", log=True)
    lo, hi = axes[1, 0].get_ylim()
    axes[1, 0].set_ylim(lo, hi * 6)  # room above the data for the strip of runs not stable
    for pol in study.policies:
        axes[1, 0].plot([], [], ls="none", marker=cross[pol], color="0.3", ms=8,
                        label=f"not stable, {pol} model (marked at the top; no value)")
    per_run(axes[1, 1], "torque_rms_Nm", 1.0, "RMS torque [N m]", log=True,
            stable_only=True)
    axes[1, 1].axhline(study.motor.T_cont, color="0.4", ls="-.", lw=1.0,
                       label=f"motor's continuous rating {study.motor.T_cont:g} N m")
    per_run(axes[2, 0], "energy_drawn_J", 1.0, "energy drawn per cycle [J]", stable_only=True)
    per_run(axes[2, 1], None, 1e-3, "chamber below sea [kPa]", stable_only=True,
            depth_key=lambda r: (r.get("pressures") or {}).get("worst_below_sea_Pa"))
    axes[2, 1].axhline(study.params.seal_margin / 1e3, color="0.2", lw=0.8,
                       label="ingress above this line")

    # (g, h) the compensator's travel and overpressure after the dive and the mission
    ax = axes[3, 0]
    ax.plot(z, 1e3 * study.series("travel_left_dive_m"), marker="o", color="C2",
            label="after the dive")
    ax.plot(z, 1e3 * study.series("travel_left_m"), marker="s", color="C2", ls="--",
            label="after the mission")
    ax.set_ylim(0.0, 1e3 * study.params.travel)
    ax.set_ylabel("compensator travel left [mm]")
    ax = axes[3, 1]
    ax.plot(z, 1e-3 * study.series("overpressure_dive_Pa"), marker="o", color="C3")
    ax.plot(z, 1e-3 * study.series("overpressure_Pa"), marker="s", color="C3", ls="--")
    ax.axhline(study.params.dp_min / 1e3, color="C3", ls="-.", lw=1.0,
               label=f"seal's minimum overpressure {study.params.dp_min / 1e3:g} kPa")
    ax.set_ylim(0.0, 1.1e-3 * max(study.params.dp_fill, study.params.dp_min))
    ax.set_ylabel(r"$P_c - P_{sea}$ [kPa]")
    for a in axes.ravel():
        _design(a, study)
        a.set_xlabel("depth [m]")
    axes[0, 0].plot([], [], color="0.5", ls=":", label="the paper's depth (design point)")
    # two columns: the long entries stay within the figure's width
    legend_above(fig, ncol=2)
    _plain(fig)
    return fig


def plot_beta_boundary(study: DepthStudy):
    """Gain margin and the simulated limits against the beta ratio, per controller (module
    docstring).

    Parameters
    ----------
    study : DepthStudy
        The result of :func:`~eha_analysis.analysis.depth.depth_study` (with ``boundary``:
        the beta-ratio boundary of each controller).

    Returns
    -------
    matplotlib.figure.Figure

    Examples
    --------
    >>> from eha_analysis.analysis.depth import depth_study
    >>> from eha_analysis.figures.depth import plot_beta_boundary
    >>> from eha_analysis.infra.plotting import check_figure
    >>> st = depth_study(depths=[0.0], controllers=["C2"], duration=2.0, progress=False,
    ...                  policies=["fixed"], with_variants=False)
    >>> check_figure(plot_beta_boundary(st))
    []
    """
    fig, ax = figure(1, 1, height=3.4)
    colors = {c: f"C{i % 10}" for i, c in enumerate(study.controllers)}
    if not study.boundaries:
        state_constant(ax, "no boundary computed (the fixed policy was not run)")
    lo_r, hi_r = np.inf, 0.0
    for c, b in study.boundaries.items():
        lo_r = min(lo_r, b["depths"]["ratio_range"][0])
        hi_r = max(hi_r, b["depths"]["ratio_range"][1])
        if b["curve"]:
            r = np.array([p["ratio"] for p in b["curve"]])
            gm = np.array([p["gain_margin"] if p["gain_margin"] is not None and p["stable"]
                           else np.nan for p in b["curve"]], float)
            ax.plot(r, gm, marker="o", color=colors[c], label=f"{c}: linear gain margin")
        first = True
        for key in ("sim_lower", "sim_upper"):
            if b.get(key):
                ax.axvline(float(np.sqrt(b[key][0] * b[key][1])), color=colors[c], ls="--",
                           lw=1.0, label=f"{c}: runs stop being stable" if first else None)
                first = False
    if hi_r > 0:
        ax.axvspan(lo_r, hi_r, color="0.85", label="fixed model, surface to deepest")
    ax.axhline(1.0, color="0.4", lw=0.8, label="gain margin 1: the stability limit")
    nominal = next((b["nominal_ratio"] for b in study.boundaries.values()
                    if b.get("nominal_ratio")), None)
    if nominal:
        ax.axvline(nominal, color="k", ls=":", lw=1.0,
                   label=f"Table 1's plant against its model ({nominal:.3g})")
    ax.set_xscale("log")
    ax.set_yscale("log")
    _log_ticks(ax, "x")  # 0.2, 0.5, 1, 2 as plain numbers, not 2x10^0
    _log_ticks(ax, "y")
    ax.set_xlabel(r"$\beta_{plant}/\beta_{ctrl}$ [-]")
    ax.set_ylabel("gain margin, least stable position [-]")
    legend_above(ax, ncol=3)
    return fig
