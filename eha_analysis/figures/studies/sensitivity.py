"""Study figures: sensitivity sweeps and the tornado chart."""

from __future__ import annotations

import re

import numpy as np

from eha_analysis.analysis.sensitivity import SweepResult, TornadoResult
from eha_analysis.figures.studies.axes import (
    FLAT_REL,
    NO_EFFECT_REL,
    QUANTITIES,
    _depth_unit,
    _HIGH,
    _legend,
    _log_ticks,
    _LOW,
    _ncol,
    _param_axis,
    _patch,
    _plain,
    _REL_UNITS,
    error_scale,
    quantity_label,
)
from eha_analysis.figures.style import (
    number,
    param_display,
    param_symbol,
    pretty_unit,
    si_prefixed,
)
from eha_analysis.infra.plotting import figure, legend_above, state_constant, varies


def _curves(ax, x, curves, logx, unit=""):
    """Draw ``curves`` (``(y, kwargs)``, kwargs with ``label``) on ``ax``; a curve varying by
    less than :data:`FLAT_REL` is drawn at its value and marked "(constant)"; if no curve
    varies and all share one value (within round-off), the panel states the values instead.
    Returns the values drawn (for the axis scale) or None if stated."""
    drawn, texts = [], []
    for y, kw in curves:
        y = np.asarray(y, float)
        fin = np.isfinite(y)
        if not fin.any():
            continue
        if not varies(y, rel=FLAT_REL):
            v = float(np.mean(y[fin]))
            y = np.where(fin, v, np.nan)
            texts.append(f"{kw['label']}: {number(v, 4)} {pretty_unit(unit)}".rstrip())
            kw = dict(kw, label=f"{kw['label']} (constant)")
        drawn.append((y, kw))
    if not drawn:
        return None
    allv = np.concatenate([y for y, _ in drawn])
    if not varies(allv):
        return "\n".join(texts) + "\n(the same for every swept value)"
    for y, kw in drawn:
        (ax.semilogx if logx else ax.plot)(x, y, **kw)
    return allv


def plot_sweep(res: SweepResult):
    """Tracking errors, $\\gamma$ and $\\omega_h$ versus the swept value (log axis over a
    decade or more); curves that do not vary are marked "(constant)", panels where
    nothing varies state their values.

    Parameters
    ----------
    res : SweepResult
        The result of :func:`~eha_analysis.analysis.sensitivity.sensitivity_sweep`.

    Returns
    -------
    matplotlib.figure.Figure

    Examples
    --------
    >>> import eha_analysis as eha
    >>> res = eha.sensitivity_sweep(eha.load(), "K_x", [3100.0, 6200.0], duration=1.5,
    ...                             progress=False, simulate=eha.simulate)
    >>> len(eha.plot_sweep(res).axes) > 0
    True
    """
    x_si = np.array(res.values, float)
    xlab, xf = _param_axis(res.param, res.unit, x_si)
    x = x_si * xf
    logx = len(x) > 1 and np.all(x > 0) and x.max() / x.min() >= 10
    fig, axes = figure(2, 2, height=5.4)
    colors = {c: f"C{i % 10}" for i, c in enumerate(res.controllers)}
    panels = []
    curves = []
    errs = [res.series(k, c) for c in res.controllers for k in ("e_max_m", "e_s_m")]
    eu, ef = error_scale("m", np.concatenate(errs) if errs else ())
    for c in res.controllers:
        for key, mk, ls in (("e_max_m", "o", "-"), ("e_s_m", "s", "--")):
            curves.append((ef * res.series(key, c), dict(
                marker=mk, ls=ls, color=colors[c], ms=4,
                label=f"{c} {QUANTITIES[key][0]}")))
    panels.append((axes[0, 0], curves, rf"$\|e\|_{{\max}}$, $\|e\|_{{s}}$ [{eu}]", True))
    errs = [res.series("e_1_mm_s", c) for c in res.controllers]
    eu, ef = error_scale("mm s", np.concatenate(errs) if errs else ())
    curves = [(ef * res.series("e_1_mm_s", c), dict(marker="o", color=colors[c], ms=4,
                                                    label=f"{c} {QUANTITIES['e_1_mm_s'][0]}"))
              for c in res.controllers]
    panels.append((axes[0, 1], curves, quantity_label("e_1_mm_s", eu), True))
    curves = [(1e-3 * np.abs(res.series("gamma_peak_estimate_N_s")),
               dict(marker="^", color="k", ms=4, label="static estimate"))]
    curves += [(1e-3 * res.series("gamma_max_N_s", c),
                dict(marker="o", color=colors[c], ms=4, label=f"max $|\\gamma(t)|$, {c}"))
               for c in res.controllers]
    panels.append((axes[1, 0], curves, r"$|\gamma|$ [kN/s]", False))
    curves = [(res.series("wn_full_rad_s"), dict(marker="o", color="C0", ms=4,
                                                 label="full plant")),
              (res.series("wn_control_rad_s"), dict(marker="s", ls="--", color="C1", ms=4,
                                                    label="control model"))]
    panels.append((axes[1, 1], curves, r"$\omega_h$ [rad/s]", False))
    for ax, cs, ylab, maylog in panels:
        got = _curves(ax, x, cs, logx, re.search(r"\[([^\]]*)\]$", ylab).group(1))
        if logx:
            ax.set_xscale("log")
        if got is None or isinstance(got, str):
            state_constant(ax, got or "no finite values")
            if len(x) > 1 and x.max() > x.min():  # the swept range on the x axis
                pad = (x.max() / x.min()) ** 0.05 if logx else 0.05 * (x.max() - x.min())
                ax.set_xlim(*((x.min() / pad, x.max() * pad) if logx
                              else (x.min() - pad, x.max() + pad)))
        else:
            pos = got[np.isfinite(got)]
            if maylog and pos.size and np.all(pos > 0) and pos.max() / pos.min() > 10:
                ax.set_yscale("log")
                _log_ticks(ax, "y", pos)
            ax.set_ylabel(ylab)
            labels = ax.get_legend_handles_labels()[1]
            legend_above(ax, ncol=_ncol(labels, 3.1, 2))
        ax.set_xlabel(xlab)
        ax.grid(True, which="both", alpha=0.3)
        if logx:
            _log_ticks(ax, "x", x)
    if logx and len(x) <= 8:
        for ax in axes.flat:
            ax.set_xticks(x, [_plain(v) for v in x])
            ax.xaxis.set_minor_formatter(_null())
    run = f"runs of {res.duration:g} s" if res.duration else "30 s runs"
    fig.suptitle(f"sensitivity to {param_symbol(res.param)} ($x_1$ = "
                 f"{1e3 * res.position:g} mm, {run}); (constant): changes by less than "
                 f"{number(100 * FLAT_REL, 2)} %")
    return fig


def _null():
    from matplotlib.ticker import NullFormatter

    return NullFormatter()


def _tornado_unit(vals):
    """(unit, factor) of a tornado panel's relative changes."""
    top = max((abs(v) for v in vals), default=0.0)
    for u, f in _REL_UNITS:
        if top * f >= 0.1:
            return u, f
    return _REL_UNITS[-1]


def _tornado_row_label(e) -> str:
    u, f = param_display(_depth_unit(e["param"], e["unit"]), [e["low"], e["high"]])
    # depth here is the sea pressure alone (the oil's constants held; the depth study has the rest)
    what = "depth (P_s0 only)" if e["param"] == "depth" else param_symbol(e["param"])
    return f"{what} {_plain(e['low'] * f)}–{_plain(e['high'] * f)} {pretty_unit(u)}"


def plot_tornado(res: TornadoResult):
    """Horizontal bars of the relative change $(m - m_0)/m_0$ at the low and high end of each
    parameter, one panel per quantity; an effect below :data:`NO_EFFECT_REL` (round-off) is
    written "no effect", not drawn.

    Parameters
    ----------
    res : TornadoResult
        The result of :func:`~eha_analysis.analysis.sensitivity.tornado`.

    Returns
    -------
    matplotlib.figure.Figure

    Examples
    --------
    >>> import eha_analysis as eha
    >>> tor = eha.tornado(eha.load(), {"K_x": (0.5, 2.0)}, duration=1.5, progress=False,
    ...                  simulate=eha.simulate)
    >>> len(eha.plot_tornado(tor).axes)
    3
    """
    from matplotlib.transforms import blended_transform_factory

    keys = (res.metric, "gamma_peak_estimate_N_s", "wn_full_rad_s")

    def rel(e, key, end):
        v = e.get(f"{key}_rel_{end}")
        return None if v is None else float(v)

    def size(e, key):
        return max(abs(rel(e, key, "low") or 0.0), abs(rel(e, key, "high") or 0.0))

    ent = sorted(res.entries, key=lambda e: size(e, res.metric))  # largest at the top
    n = max(1, len(ent))
    fig, axes = figure(len(keys), 1, squeeze=False, height=len(keys) * (0.32 * n + 0.75) + 0.4)
    ys = np.arange(len(ent))
    h = 0.36
    for ax, key in zip(axes[:, 0], keys):
        vals = [v for e in ent for v in (rel(e, key, "low"), rel(e, key, "high"))
                if v is not None and abs(v) >= NO_EFFECT_REL]
        unit, f = _tornado_unit(vals)
        ax.axvline(0, color="k", lw=0.8)
        top = max((abs(v) * f for v in vals), default=1.0)
        ax.set_xlim(-1.25 * top, 1.25 * top)
        tr = blended_transform_factory(ax.transData, ax.transData)
        for y, e in zip(ys, ent):
            lo_hi = [rel(e, key, end) for end in ("low", "high")]
            if all(v is not None and abs(v) < NO_EFFECT_REL for v in lo_hi):
                ax.text(0.5, y, "no effect", transform=blended_transform_factory(
                    ax.transAxes, ax.transData), ha="center", va="center", fontsize=7.5,
                    color="0.3", bbox=dict(boxstyle="square,pad=0.15", fc="white", ec="none"))
                continue
            for end, dy, col in (("low", -h / 2, _LOW), ("high", h / 2, _HIGH)):
                v = rel(e, key, end)
                if v is not None and abs(v) >= NO_EFFECT_REL:
                    ax.barh(y + dy, v * f, h, color=col, label=f"{end} end")
                    if abs(v) * f < 0.03 * top:  # too short to see: its value written
                        ax.text(0.03 * top if v > 0 else -0.03 * top, y + dy,
                                f"{end}: {number(v * f, 2)} {unit}", transform=tr,
                                ha="left" if v > 0 else "right", va="center", fontsize=7.5,
                                color="0.3")
                    continue
                other = rel(e, key, "high" if end == "low" else "low")
                right = other is None or other <= 0 or abs(other) < NO_EFFECT_REL
                txt = "no run" if v is None else "no effect"
                ax.text(0.03 * top if right else -0.03 * top, y + dy, f"{end}: {txt}",
                        transform=tr, ha="left" if right else "right", va="center",
                        fontsize=7.5, color="0.3")
        ax.set_yticks(ys, [_tornado_row_label(e) for e in ent])
        ax.set_ylim(-0.7, len(ent) - 0.3)
        ax.grid(False, axis="y")
        text, si = QUANTITIES.get(key, (key, ""))
        m0 = ent[0].get(f"{key}_nominal") if ent else None
        nominal = si_prefixed(m0, si) if m0 is not None else "–"
        ax.set_xlabel(f"change of {text} [{unit}]")
        ax.set_ylabel("parameter, low–high [as listed]")
        ax.set_title(f"{text}, nominal {nominal}" + (f" ({res.controller})"
                                                   if key == res.metric else ""))
    handles = [_patch(color=_LOW, label="low end"), _patch(color=_HIGH, label="high end")]
    _legend(fig, handles, ncol=2, title=f"no effect: relative change below "
                                        f"{number(NO_EFFECT_REL, 1)} (round-off)")
    return fig
