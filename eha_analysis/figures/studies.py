r"""Figures of the studies: observer poles, sensitivity sweeps and tornado, C5's gain study,
Monte Carlo distributions and scatter, calibration residuals and series.

All in the one figure style (:mod:`eha_analysis.infra.plotting`): 6.8 in wide, legends above
the panels, mathtext labels with units in brackets, display units instead of axis
multipliers. A quantity that does not change is stated, not drawn: a sweep curve that
varies by less than :data:`FLAT_REL` is drawn at its value and marked "(constant)", a
panel whose every curve is constant states the values (:func:`state_constant`), and a
tornado bar whose effect is below :data:`NO_EFFECT_REL` is written "no effect" instead
of drawn.
"""

from __future__ import annotations

import dataclasses
import math
import os
import re
import tempfile
import textwrap
from pathlib import Path

import numpy as np

from eha_analysis.analysis.adrc_study import ADRCStudy
from eha_analysis.analysis.calibration import Calibration
from eha_analysis.analysis.montecarlo import METRICS, StudySpec
from eha_analysis.analysis.observer_study import (
    PAPER_GAINS,
    PoleSweep,
    TrackingTradeoff,
    discrete_stable_region,
    observer_poles,
)
from eha_analysis.analysis.sensitivity import SweepResult, TornadoResult
from eha_analysis.core.params import Config
from eha_analysis.figures.style import (
    TIME_LABEL,
    label,
    number,
    param_display,
    param_label,
    param_symbol,
    pretty_unit,
    scaled,
    si_prefixed,
)
from eha_analysis.infra.plotting import figure, legend_above, save_figure, state_constant, varies
from eha_analysis.simulation.observers import ESOGains
from eha_analysis.simulation.results import SIGNALS
from eha_analysis.simulation.sensors import SensorParams
from eha_analysis.infra import units

#: A tornado bar whose relative effect is below this is "no effect" (round-off), not a bar.
NO_EFFECT_REL = 1e-9
#: A sweep curve whose relative spread is below this (0.01 %) is drawn at its value and
#: marked "(constant)": the figure does not blow up a change nobody could read off it.
FLAT_REL = 1e-4

#: Quantity key -> (label text in mathtext, SI unit).
QUANTITIES = {
    "e_max_m": (r"$\|e\|_{\max}$", "m"), "e_s_m": (r"$\|e\|_{s}$", "m"),
    "e_1_m_s": (r"$\|e\|_{1}$", "m s"), "e_1_mm_s": (r"$\|e\|_{1}$", "mm s"),
    "gamma_peak_estimate_N_s": (r"static $|\gamma|$ estimate", "N/s"),
    "gamma_max_N_s": (r"max $|\gamma(t)|$", "N/s"),
    "gamma_coef_extend_N_m": (r"$\partial\gamma/\partial\dot{x}_c$", "N/m"),
    "wn_full_rad_s": (r"$\omega_h$ (full plant)", "rad/s"),
    "wn_control_rad_s": (r"$\omega_h$ (control model)", "rad/s"),
}
#: Tracking-error unit -> (display unit, factor): errors in mm, as everywhere in the report
#: (:data:`eha_analysis.infra.units.RULES`; :func:`error_scale`).
_ERROR_UNITS = {"m": ("mm", 1e3), "m s": ("mm s", 1e3), "mm s": ("mm s", 1.0)}
#: Relative change -> (unit, factor), the first whose largest bar reads at least 0.1.
_REL_UNITS = (("%", 1e2), ("ppm", 1e6), ("ppb", 1e9))
_LOW, _HIGH = "#4a7fc1", "#c9504d"


# ----------------------------------------------------------------------------- helpers

def _proxy(**kw):
    from matplotlib.lines import Line2D

    return Line2D([], [], **kw)


def _patch(**kw):
    from matplotlib.patches import Patch

    return Patch(**kw)


def _legend(fig, handles, ncol=None, **kw):
    return legend_above(fig, handles, [h.get_label() for h in handles],
                        ncol=ncol or min(len(handles), 4), **kw)


def _plain(v) -> str:
    """A tick value as a plain number (``1550``, ``0.0358``), powers of ten only outside
    10⁻⁴..10⁶."""
    v = float(v)
    if v == 0 or 1e-4 <= abs(v) < 1e6:
        return np.format_float_positional(v, precision=4, unique=True, fractional=False,
                                          trim="-")
    return number(v, 3)


def _ncol(labels, width_in, most=4) -> int:
    """Legend columns that fit ``width_in`` inches (estimated from the labels' text)."""

    def chars(s):  # a mathtext command counts as one character, its markup as none
        return len(re.sub(r"[${}_^]", "", re.sub(r"\\[a-zA-Z]+", "x", s)))

    per = max((chars(s) for s in labels), default=1) * 0.058 + 0.45  # 7.5 pt text
    return int(max(1, min(most, len(labels), width_in // per)))


def _log_ticks(ax, axis="x", values=None):
    """Readable log-axis ticks: decades as powers of ten over a wide range, 1-2-5 steps
    (as plain numbers) over less than two decades, no minor labels."""
    from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

    ax_ = getattr(ax, f"{axis}axis")
    lo, hi = (ax.get_xlim() if axis == "x" else ax.get_ylim())
    if values is not None:
        v = np.asarray(values, float)
        v = v[np.isfinite(v) & (v > 0)]
        if v.size:
            lo, hi = float(v.min()), float(v.max())
    ax_.set_minor_formatter(NullFormatter())
    if lo > 0 and hi / lo < 100:
        subs = np.arange(1.0, 10.0) if hi / lo < 4 else (1.0, 2.0, 5.0)
        ax_.set_major_locator(LogLocator(base=10, subs=subs))
        ax_.set_major_formatter(FuncFormatter(lambda x, _: _plain(x)))


def error_scale(unit: str, values=()) -> tuple[str, float]:
    """(display unit, factor) of tracking errors in ``unit`` (``m``, ``m s``, ``mm s``): mm
    (mm s) whatever the ``values``: one unit for the errors throughout."""
    return _ERROR_UNITS.get(unit, (unit, 1.0))


def quantity_label(key: str, unit: str | None = None) -> str:
    """Axis label of a study quantity (``e_max_m`` -> ``$\\|e\\|_{\\max}$ [mm]``)."""
    text, si = QUANTITIES.get(key, (key.replace("_", " "), ""))
    u = unit if unit is not None else _ERROR_UNITS.get(si, (si, 1.0))[0]
    return f"{text} [{pretty_unit(u) or '-'}]"


def param_unit(path: str) -> str:
    """SI unit of a parameter path (``plant.beta_e`` -> ``Pa``; ``sensor.*``, ``depth``)."""
    if path == "depth":
        return "m (depth)"
    head, _, rest = path.partition(".")
    if head == "sensor":
        units = {f.name: f.metadata.get("unit", "") for f in dataclasses.fields(SensorParams)}
        return units.get(rest, "")
    obj = Config()
    parts = path.split(".") if head in ("plant", "mismatch", "scenario", "simulation") \
        else ["plant", path]
    for name in parts[:-1]:
        obj = getattr(obj, name, None)
        if obj is None or not dataclasses.is_dataclass(obj):
            return ""
    f = {f.name: f for f in dataclasses.fields(obj)}.get(parts[-1])
    return f.metadata.get("unit", "") if f is not None else ""


def _depth_unit(name: str, unit: str) -> str:
    """A depth's unit: metres below the sea surface are shown in m, not as a length in mm."""
    return "m (depth)" if name == "depth" and unit == "m" else unit


def _param_axis(name: str, unit: str, values):
    """(label, factor from SI) of a parameter axis in a display unit for ``values``."""
    u, f = param_display(_depth_unit(name, unit), values)
    return param_label(name, "-" if u in ("", "-") else u), f


# ----------------------------------------------------------------------------- observer

def plot_pole_sweeps(sweeps, mark: ESOGains = PAPER_GAINS):
    """Continuous poles and discrete $|z|$ versus each swept gain (one row per sweep:
    continuous left, implemented right), the paper's value marked.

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


# ----------------------------------------------------------------------------- sensitivity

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


# ----------------------------------------------------------------------------- C5 (ADRC)

def _nan_for_none(v):
    return np.nan if v is None else float(v)


def plot_adrc_study(study: ADRCStudy):
    """Oscillation index and linear gain margin over the grid, the chosen point marked.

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


# ----------------------------------------------------------------------------- Monte Carlo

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


def write_montecarlo_figures(rows, spec: StudySpec, out) -> list:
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


# ----------------------------------------------------------------------------- calibration

def write_calibration_figure(cal: Calibration, outdir) -> list:
    """Residuals before/after (Table 2) or measured vs start and fitted signals (series);
    SVG and PNG through :func:`eha_analysis.infra.plotting.save_figure`, each file moved into
    ``outdir`` atomically."""
    t = cal.problem.target
    verdict = textwrap.fill(cal.verdict(), 105)
    if t.kind == "table2":
        fig, ax = figure(height=3.4)
        x = np.arange(len(t.cells))
        ax.bar(x - 0.2, cal.r_start, 0.4, label=f"start (cost {number(cal.cost_start)})")
        ax.bar(x + 0.2, cal.r, 0.4, label=f"fitted (cost {number(cal.cost)})")
        ax.axhline(0.0, color="k", lw=0.8)
        ax.set_xticks(x, t.names, rotation=45, ha="right")
        ax.set_xlabel("Table 2 cell [-]")
        ax.set_ylabel(r"residual $w \ln$(ours / paper) [-]")
        legend_above(fig, ncol=2, title=verdict)
        stem = "calibration_residuals"
    else:
        n = len(t.signals)
        fig, axes = figure(n, 1, sharex=True, squeeze=False, height=1.7 * n + 1.0)
        for ax, s in zip(axes[:, 0], t.signals):
            sc = (lambda y, s=s: scaled(s, y)) if s in SIGNALS else (lambda y: np.asarray(y))
            ax.plot(t.time, sc(t.measured[s]), ".", ms=1.5, color="0.5", label="measured")
            ax.plot(t.time, sc(cal.values_start[s]), lw=1, label="start")
            ax.plot(t.time, sc(cal.values_fit[s]), lw=1, label="fitted")
            ax.set_ylabel(label(s) if s in SIGNALS else f"{s} [-]")
        axes[-1, 0].set_xlabel(TIME_LABEL)
        h, lab = axes[0, 0].get_legend_handles_labels()
        legend_above(fig, h, lab, ncol=3, title=verdict)
        stem = "calibration_series"
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    paths = []
    with tempfile.TemporaryDirectory(dir=outdir, prefix=".figure.") as tmp:
        for p in save_figure(fig, tmp, stem):
            with open(p, "rb") as fh:
                os.fsync(fh.fileno())
            dest = outdir / Path(p).name
            os.replace(p, dest)
            paths.append(str(dest))
    return paths
