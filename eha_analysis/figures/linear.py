r"""Figures of the linear analysis: Bode families, the hydraulic mode along the stroke, loop gains.

All in the one figure style (:mod:`eha_analysis.infra.plotting`): 6.8 in wide, legends above
the panels, mathtext labels with units; positions in mm.
"""

from __future__ import annotations

import math

import numpy as np

from eha_analysis.analysis.linear import DIRECTIONS, MODELS, StrokeStudy, frequency_response
from eha_analysis.analysis.margins import MARGIN_OMEGA_MIN, LoopStudy
from eha_analysis.figures.style import label
from eha_analysis.infra.plotting import figure, legend_above
from eha_analysis.infra import units

#: Line style per linear model (solid: control model of eq. 6, dashed: full plant).
MODEL_STYLE = {"control": "-", "full": "--"}
#: Legend text per linear model.
MODEL_LABEL = {"control": "control model (eq. 6)", "full": "full plant"}
_OMEGA = r"$\omega$ [rad/s]"


def _proxy(**kw):
    from matplotlib.lines import Line2D

    return Line2D([], [], **kw)


def _log_minor_off(ax, axis="x"):
    from matplotlib.ticker import NullFormatter

    getattr(ax, f"{axis}axis").set_minor_formatter(NullFormatter())


def plot_bode_family(curves, title=r"$w \to x_1$"):
    """Bode magnitude [dB] and phase [°] of several :class:`BodeCurve` (one figure): colour
    per position, line style per model.

    Parameters
    ----------
    curves : sequence of BodeCurve
        The curves (:func:`~eha_analysis.analysis.linear.bode_curve`).
    title : str
        Title of the magnitude panel (default: ``w -> x1`` in mathtext).

    Returns
    -------
    matplotlib.figure.Figure

    Examples
    --------
    >>> import eha_analysis as eha
    >>> fig = eha.plot_bode_family([eha.bode_curve(eha.load(), 0.15)])
    >>> len(fig.axes)
    2
    """
    fig, (a1, a2) = figure(2, 1, sharex=True, height=4.6)
    positions = list(dict.fromkeys(float(c.position) for c in curves))
    models = list(dict.fromkeys(c.model for c in curves))
    for c in curves:
        col = f"C{positions.index(float(c.position)) % 10}"
        ls = MODEL_STYLE.get(c.model, ":")
        a1.semilogx(c.omega, 20 * np.log10(1e3 * c.magnitude), ls, color=col)  # mm s/rad
        a2.semilogx(c.omega, c.phase_deg, ls, color=col)
    a1.set_ylabel(r"$|G|$ [dB re 1 mm s/rad]")
    a2.set_ylabel(r"phase $\angle G$ [°]")
    a2.set_xlabel(_OMEGA)
    a1.set_title(title)
    for ax in (a1, a2):
        ax.grid(True, which="both", alpha=0.3)
        _log_minor_off(ax)
    handles = [_proxy(color=f"C{i % 10}", label=rf"$x_1$ = {1e3 * x:g} mm")
               for i, x in enumerate(positions)]
    if len(models) > 1 or len(positions) == 1:
        handles += [_proxy(color="0.2", ls=MODEL_STYLE.get(m, ":"), label=MODEL_LABEL.get(m, m))
                    for m in models]
    legend_above(fig, handles, [h.get_label() for h in handles], ncol=min(len(handles), 4))
    return fig


def plot_stroke(study: StrokeStudy):
    """Hydraulic natural frequency $\\omega_h$ [rad/s] and damping $\\zeta_h$ [-] versus the
    position $x_1$ [mm] for both models and directions.

    Parameters
    ----------
    study : StrokeStudy
        The result of :func:`~eha_analysis.analysis.linear.stroke_study`.

    Returns
    -------
    matplotlib.figure.Figure

    Examples
    --------
    >>> import eha_analysis as eha
    >>> fig = eha.plot_stroke(eha.stroke_study(eha.load()))
    >>> len(fig.axes) >= 2
    True
    """
    fig, (a1, a2) = figure(2, 1, sharex=True, height=4.4)
    x = 1e3 * np.asarray(study.positions, float)
    for i, m in enumerate(MODELS):
        for d in DIRECTIONS:
            kw = dict(color=f"C{i}", ls=MODEL_STYLE[m])
            if d == "retract":  # markers: the control model's two directions coincide
                kw.update(marker="o", ms=3, markevery=2, mfc="none")
            a1.plot(x, study.series(m, d, "natural_frequency_rad_s"),
                    label=f"{MODEL_LABEL[m]}, {d}", **kw)
            a2.plot(x, study.series(m, d, "damping"), **kw)
    a1.set_ylabel(r"$\omega_h$ [rad/s]")
    a2.set_ylabel(r"$\zeta_h$ [-]")
    a2.set_xlabel(label("x1", what="position"))
    legend_above(fig, ncol=4)
    return fig


def plot_loops(study: LoopStudy):
    """$|L|$, $|S|$, $|T|$ [dB] of each loop of a :class:`LoopStudy` up to the Nyquist
    frequency (one panel per quantity; colour per controller, line style per position).

    Parameters
    ----------
    study : LoopStudy
        The loops (:func:`~eha_analysis.analysis.margins.loop_analysis` results).

    Returns
    -------
    matplotlib.figure.Figure

    Examples
    --------
    >>> import eha_analysis as eha
    >>> from eha_analysis.analysis.margins import LoopStudy
    >>> fig = eha.plot_loops(LoopStudy([eha.loop_analysis(eha.load(), "C4", 0.15)]))
    >>> len(fig.axes) >= 1
    True
    """
    fig, axes = figure(3, 1, sharex=True, height=5.6)
    ctrls = list(dict.fromkeys(r.controller for r in study.results))
    poss = list(dict.fromkeys(r.position for r in study.results))
    styles = ["-", "--", ":", "-."]
    for r in study.results:
        omega = np.logspace(math.log10(MARGIN_OMEGA_MIN), math.log10(math.pi / r.dt), 600)
        col = f"C{ctrls.index(r.controller) % 10}"
        ls = styles[poss.index(r.position) % len(styles)]
        for ax, sys in zip(axes, (r.L, r.S, r.T)):
            ax.semilogx(omega, 20 * np.log10(np.abs(frequency_response(sys, omega))), ls,
                        color=col)
    for ax, nm in zip(axes, ("L", "S", "T")):
        ax.set_ylabel(f"$|{nm}|$ [dB]")
        ax.grid(True, which="both", alpha=0.3)
        _log_minor_off(ax)
    axes[-1].set_xlabel(r"$\omega$ [rad/s] (up to Nyquist)")
    handles = [_proxy(color=f"C{i % 10}", label=c) for i, c in enumerate(ctrls)]
    if len(poss) > 1:
        handles += [_proxy(color="0.2", ls=styles[i % len(styles)],
                           label=rf"$x_1$ = {1e3 * p:g} mm") for i, p in enumerate(poss)]
    else:
        axes[0].set_title(rf"$x_1$ = {1e3 * poss[0]:g} mm")
    legend_above(fig, handles, [h.get_label() for h in handles], ncol=min(len(handles), 6))
    return fig


def _loop_response(r, n=800):
    """(omega [rad/s], L(e^{j omega dt})) of a :class:`LoopResult` from the margin band's
    lower edge to just below Nyquist."""
    omega = np.logspace(math.log10(MARGIN_OMEGA_MIN), math.log10(0.999 * math.pi / r.dt), n)
    return omega, np.asarray(frequency_response(r.L, omega)).ravel()


def margin_text(r) -> str:
    """A loop's margins in one line: GM (dB), PM at its crossover, delay margin."""
    gm = r.gain_margin_upper
    parts = [f"GM {gm:.3g} ({20 * math.log10(gm):.3g} dB)" if math.isfinite(gm) else "GM ∞"]
    if math.isfinite(r.phase_margin_deg):
        parts.append(f"PM {r.phase_margin_deg:.3g}° at {r.gain_crossover_rad_s:.4g} rad/s")
    if math.isfinite(r.delay_margin_s):
        parts.append(f"delay margin {units.fmt_quantity(r.delay_margin_s, 's')}")
    return ", ".join(parts)


def plot_loop_margins(results):
    """Bode diagram of the loop gain L of each loop (one row per :class:`LoopResult`:
    magnitude [dB] and phase [°]) with its margins annotated: 0 dB and −180° dashed, each
    gain crossover dotted with its phase margin drawn as a bar from −180°, each phase
    crossover with its gain margin as a bar from 0 dB; the title states GM, PM and the
    delay margin (the smallest extra input delay that destabilizes the loop)."""
    n = len(results)
    fig, axes = figure(n, 2, squeeze=False, height=0.4 + 1.45 * n, sharex=True)
    for i, r in enumerate(results):
        omega, Lw = _loop_response(r)
        mag = 20 * np.log10(np.abs(Lw))
        phase = np.degrees(np.unwrap(np.angle(Lw)))
        # the phase shown within one turn of -180° at the first crossover (the unwrapped
        # phase of a sampled loop runs off by whole turns)
        ref = phase[int(np.argmin(np.abs(mag)))] if mag.size else -180.0
        phase -= 360.0 * np.round((ref + 180.0) / 360.0)
        am, ap = axes[i]
        col = f"C{i % 10}"
        am.semilogx(omega, mag, color=col)
        ap.semilogx(omega, phase, color=col)
        am.axhline(0.0, color="0.4", ls="--", lw=0.7)
        ap.axhline(-180.0, color="0.4", ls="--", lw=0.7)
        for w, pm in r.crossovers:
            am.axvline(w, color=col, ls=":", lw=0.7)
            ap.axvline(w, color=col, ls=":", lw=0.7)
            p_at = float(np.interp(math.log(w), np.log(omega), phase))
            ap.plot([w, w], [-180.0, p_at], color="k", lw=1.6, solid_capstyle="butt")
        for w, gm in r.phase_crossovers:
            if gm > 0 and math.isfinite(gm):
                am.plot([w, w], [0.0, -20 * math.log10(gm)], color="k", lw=1.6,
                        solid_capstyle="butt")
        am.set_ylabel(r"$|L|$ [dB]")
        ap.set_ylabel(r"$\angle L$ [°]")
        am.set_title(f"{r.controller}, $x_1$ = {1e3 * r.position:g} mm: {margin_text(r)}",
                     loc="left")
        for ax in (am, ap):
            ax.grid(True, which="both", alpha=0.3)
            _log_minor_off(ax)
    for ax in axes[-1]:
        ax.set_xlabel(r"$\omega$ [rad/s] (up to Nyquist)")
    handles = [_proxy(color="0.4", ls="--", lw=0.7, label="0 dB, −180°"),
               _proxy(color="0.4", ls=":", lw=0.7, label="gain crossover"),
               _proxy(color="k", lw=1.6, label="margin (PM at a crossover, GM at −180°)")]
    legend_above(fig, handles, [h.get_label() for h in handles], ncol=3)
    return fig


def plot_nyquist(r):
    """Nyquist diagram of one loop (:class:`LoopResult`): L on the unit circle of z from the
    margin band's lower edge to Nyquist and its mirror image, the critical point −1 and the
    unit circle; right: the neighbourhood of −1, where the margins are read."""
    omega, Lw = _loop_response(r, 3000)
    fig, (a1, a2) = figure(1, 2, height=3.2)
    t = np.linspace(0, 2 * math.pi, 200)
    for ax in (a1, a2):
        ax.plot(Lw.real, Lw.imag, color="C0", lw=0.9, label=r"$L$, $\omega > 0$")
        ax.plot(Lw.real, -Lw.imag, color="C0", lw=0.6, ls="--", label=r"$\omega < 0$")
        ax.plot(np.cos(t), np.sin(t), color="0.6", lw=0.6, label="unit circle")
        ax.plot([-1], [0], marker="+", color="C3", ms=9, mew=1.5, ls="none",
                label="critical point −1")
        ax.set_xlabel(r"Re $L$ [-]")
        ax.set_ylabel(r"Im $L$ [-]")
    a1.set_title("whole band")
    span = 2.5
    a2.set_xlim(-1 - span, -1 + span)
    a2.set_ylim(-span, span)
    a2.set_aspect("equal")
    a2.set_title("near the critical point")
    big = float(np.max(np.abs(Lw)))
    lim = min(big, 50.0)
    a1.set_xlim(-lim, lim)
    a1.set_ylim(-lim, lim)
    fig.suptitle(f"{r.controller}, $x_1$ = {1e3 * r.position:g} mm: {margin_text(r)}",
                 x=0.01, ha="left")
    # the legend below the panels: the title (the margins) has the top to itself
    h, lab = a1.get_legend_handles_labels()
    fig.legend(h, lab, loc="outside lower center", ncol=len(h))
    return fig
