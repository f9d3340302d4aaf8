"""Figures of the depth study (:mod:`eha_analysis.analysis.depth`).

:func:`plot_depth`: six panels against depth [m], the paper's design depth marked
by a dotted vertical line: the circuit's bulk modulus and the fixed model's beta
ratio with each controller's working range; the oil's viscosity ratio and the
hydraulic natural frequency; ||e||_max per controller and policy (a filled
marker: a stable run; a cross: a limit cycle, whose numbers are not demand;
runs that diverged are listed in the panel); the RMS motor torque of the stable
runs against the continuous rating; the lowest chamber pressure against the sea
(above the line: below the sea, an ingress risk); the compensator's travel
left and overpressure after the mission against the seal's minimum.

:func:`plot_beta_boundary`: the linearized loop's gain margin of each controller
against the ratio beta_plant / beta_ctrl (a gap: the linear loop is unstable), the
ratios where the simulated runs stop being stable (dashed), and the range the fixed
model meets between the surface and the deepest depth (shaded).
"""

from __future__ import annotations

import numpy as np

from eha_analysis.analysis.depth import DepthStudy
from eha_analysis.infra.plotting import figure, legend_above, state_constant

#: Markers per policy.
POLICY_MARKERS = {"fixed": "s", "scheduled": "o"}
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
    """The depth study's six panels against depth [m] (module docstring).

    Examples
    --------
    >>> from eha_analysis.analysis.depth import depth_study
    >>> from eha_analysis.figures.depth import plot_depth
    >>> from eha_analysis.infra.plotting import check_figure
    >>> st = depth_study(depths=[0.0, 3000.0], controllers=["C2"], duration=2.0, progress=False,
    ...                  boundary=False)
    >>> check_figure(plot_depth(st))
    []
    """
    z = np.array(study.depths_m, float)
    fig, axes = figure(3, 2, height=8.2)
    colors = {c: f"C{i % 10}" for i, c in enumerate(study.controllers)}
    xlab = "depth [m]"

    # (a) the circuit's modulus and the fixed model's ratio with the working ranges
    ax = axes[0, 0]
    ax.plot(z, study.series("beta_ratio_fixed"), marker="o", color="k")
    for c, b in study.boundaries.items():
        for key in ("sim_lower", "sim_upper"):
            if b.get(key):
                r = float(np.sqrt(b[key][0] * b[key][1]))
                ax.axhline(r, color=colors.get(c, "C7"), ls=":", lw=1.2,
                           label=f"{c}: where its runs stop being stable")
    ax.set_yscale("log")
    ax.set_ylabel(r"$\beta_{plant}/\beta_{ctrl}$, fixed model [-]")
    _design(ax, study)

    # (b) viscosity ratio and hydraulic natural frequency
    ax = axes[0, 1]
    ax.plot(z, study.series("mu_ratio"), marker="s", color="C3")
    ax.set_yscale("log")
    ax.set_ylabel(r"viscosity $\mu/\mu^*$ (squares) [-]", color="C3")
    ax2 = ax.twinx()
    wn = study.series("wn_rad_s")
    if np.isfinite(wn).any():
        ax2.plot(z, wn, marker="o", color="C9", ls="--")
    ax2.set_ylabel(r"$\omega_h$ at $x_1$ = 0.15 m (dots) [rad/s]", color="C9")
    _design(ax, study)

    def per_run(ax, key, scale, ylabel, log=False, stable_only=False, show_cycles=True):
        failed = []
        for pol in study.policies:
            for c in study.controllers:
                rows = [study.run(c, d, pol) for d in study.depths_m]
                y = np.array([scale * r[key] if r.get(key) is not None else np.nan
                              for r in rows], float)
                ok = np.array([r["status"] == "stable" for r in rows])
                ys = np.where(ok, y, np.nan)
                ax.plot(z, ys, marker=POLICY_MARKERS[pol], ls=POLICY_LINES[pol],
                        color=colors[c], label=f"{c}, {pol}")
                cyc = ~ok & np.isfinite(y)
                if show_cycles and not stable_only and cyc.any():
                    ax.plot(z[cyc], y[cyc], ls="none", marker="x", ms=8, color=colors[c])
                failed += [f"{c} {pol} {d:g} m" for d, r in zip(study.depths_m, rows)
                           if r["status"] == "diverged"]
        if log:
            ax.set_yscale("log")
        ax.set_ylabel(ylabel)
        if failed:
            ax.text(0.02, 0.02, "diverged: " + ", ".join(failed), transform=ax.transAxes,
                    fontsize=7, color="0.3")
        _design(ax, study)

    ax = axes[1, 0]
    per_run(ax, "e_max_m", 1e3, r"$\|e\|_{\max}$ [mm]", log=True)
    ax.plot([], [], ls="none", marker="x", color="0.3", label="limit cycle (not a result)")

    ax = axes[1, 1]
    per_run(ax, "torque_rms_Nm", 1.0, "RMS motor torque [N m]", log=True, stable_only=True)
    ax.axhline(study.motor.T_cont, color="0.4", ls="-.", lw=1.0,
               label=f"motor's continuous rating {study.motor.T_cont:g} N m")

    ax = axes[2, 0]
    for pol in study.policies:
        for c in study.controllers:
            rows = [study.run(c, d, pol) for d in study.depths_m]
            y = np.array([r["pressures"]["worst_below_sea_Pa"] / 1e3
                          if r["status"] == "stable" and r.get("pressures") else np.nan
                          for r in rows])
            ax.plot(z, y, marker=POLICY_MARKERS[pol], ls=POLICY_LINES[pol], color=colors[c],
                    label=f"{c}, {pol}")
    ax.axhline(study.params.seal_margin / 1e3, color="0.2", ls="-", lw=0.8)
    ax.set_ylabel(r"lowest chamber, below the sea [kPa]")
    _design(ax, study)

    ax = axes[2, 1]
    ax.plot(z, 1e3 * study.series("travel_left_m"), marker="o", color="C2")
    ax.set_ylabel("travel left after the mission (dots) [mm]", color="C2")
    ax.set_ylim(0.0, 1e3 * study.params.travel)
    ax2 = ax.twinx()
    ax2.plot(z, 1e-3 * study.series("overpressure_Pa"), marker="v", ls="--", color="C3")
    ax2.axhline(study.params.dp_min / 1e3, color="C3", ls="-.", lw=1.0,
                label=f"seal's minimum overpressure {study.params.dp_min / 1e3:g} kPa")
    ax2.set_ylim(0.0, 1.1e-3 * max(study.params.dp_fill, study.params.dp_min))
    ax2.set_ylabel(r"$P_c - P_{sea}$ after the mission (triangles) [kPa]", color="C3")
    _design(ax, study)
    axes[0, 0].plot([], [], color="0.5", ls=":", label="the paper's depth")
    for a in axes.ravel():
        a.set_xlabel(xlab)
    legend_above(fig, ncol=3)
    _plain(fig)
    return fig


def plot_beta_boundary(study: DepthStudy):
    """Gain margin and the simulated limits against the beta ratio, per controller (module
    docstring).

    Examples
    --------
    >>> from eha_analysis.analysis.depth import depth_study
    >>> from eha_analysis.figures.depth import plot_beta_boundary
    >>> from eha_analysis.infra.plotting import check_figure
    >>> st = depth_study(depths=[0.0], controllers=["C2"], duration=2.0, progress=False,
    ...                  policies=["fixed"])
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
    ax.axhline(1.0, color="0.4", lw=0.8)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel(r"$\beta_{plant}/\beta_{ctrl}$ [-]")
    ax.set_ylabel("gain margin at $x_1$ = 0.15 m [-]")
    legend_above(ax, ncol=3)
    return fig
