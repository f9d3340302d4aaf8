"""Axis labels from the signals' units, and the display units every figure uses.

One unit per quantity throughout the figures, the report's tables and its text
(:data:`eha_analysis.infra.units.DISPLAY` and its rules): positions in mm,
velocities in mm/s, pressures in MPa, volumes in L, flows in cm³/s, forces in N,
pump speed in rad/s, time in s. :func:`label` builds a
mathtext label (``$x_1$ [mm]``) from a signal name of
:data:`eha_analysis.simulation.results.SIGNALS`, :func:`scaled` converts its
SI samples to the display unit. The figure style itself (sizes, fonts, no
offsets, legends off the data) is :mod:`eha_analysis.infra.plotting`.
"""

from __future__ import annotations

import numpy as np

from eha_analysis.infra import units
from eha_analysis.infra.plotting import figure, legend_above, state_constant, varies
from eha_analysis.simulation.results import SIGNALS

__all__ = ["DISPLAY", "SYMBOLS", "figure", "label", "legend_above", "plot_signal", "pretty_unit",
           "scaled", "state_constant", "symbol", "TIME_LABEL", "varies"]

#: SI unit -> (display unit, factor from SI to it): the one table of the package.
DISPLAY = units.DISPLAY

#: Signal name -> mathtext symbol (the paper's notation).
SYMBOLS = {
    "x1": r"$x_1$", "x2": r"$x_2$", "P1": r"$P_1$", "P2": r"$P_2$", "Pc": r"$P_c$",
    "xc": r"$x_c$", "xc_dot": r"$\dot{x}_c$", "x3": r"$x_3$", "w": r"$w$", "F": r"$F$",
    "x1d": r"$x_{1d}$", "v1d": r"$\dot{x}_{1d}$", "a1d": r"$\ddot{x}_{1d}$", "z1": r"$z_1$",
    "x4": r"$x_4$", "x5": r"$x_5$", "x4h": r"$\hat{x}_4$", "x5h": r"$\hat{x}_5$",
    "x2h": r"$\hat{x}_2$", "x3h": r"$\hat{x}_3$", "e4": r"$e_4$", "e5": r"$e_5$",
    "V1": r"$V_1$", "V2": r"$V_2$", "Qc": r"$Q_c$", "y1": r"$y_1$", "y2": r"$y_2$",
    "d1": r"$\Delta\tilde{d}_1$", "d2": r"$\Delta\tilde{d}_2$", "dP": r"$P_1 - P_2$",
}

_EXTRA_UNITS = {"z1": "m", "e4": "N/kg", "e5": "N/s", "Pc": "Pa", "V1": "m^3", "V2": "m^3",
                "Qc": "m^3/s", "F": "N", "d1": "N", "d2": "N/s", "dP": "Pa"}

#: The time axis' label.
TIME_LABEL = "time $t$ [s]"

_SUPERSCRIPT = {"^2": "²", "^3": "³", "^-1": "⁻¹", "^-2": "⁻²"}


def pretty_unit(unit: str) -> str:
    """A unit as printed text: ``m^3`` -> ``m³``, ``m/s^2`` -> ``m/s²``, ``-`` kept."""
    for k, v in _SUPERSCRIPT.items():
        unit = unit.replace(k, v)
    return unit


def si_unit(name: str) -> str:
    """The SI unit of a signal name."""
    if name in _EXTRA_UNITS:
        return _EXTRA_UNITS[name]
    if name in SIGNALS:
        return SIGNALS[name][0]
    raise KeyError(f"no unit known for signal {name!r}")


def display_unit(name_or_unit: str) -> tuple[str, float]:
    """(display unit, factor from SI) of a signal name or an SI unit."""
    unit = si_unit(name_or_unit) if (name_or_unit in SIGNALS or name_or_unit in _EXTRA_UNITS) \
        else name_or_unit
    return DISPLAY.get(unit, (unit, 1.0))


def symbol(name: str) -> str:
    """The mathtext symbol of a signal (its name if none is defined)."""
    return SYMBOLS.get(name, name)


def label(name: str, unit: str | None = None, what: str = "") -> str:
    """Axis label of a signal in its display unit, e.g. ``label("x1")`` -> ``$x_1$ [mm]``;
    ``unit`` overrides the display unit, ``what`` prefixes words ("pump speed $w$ [rad/s]")."""
    u = unit if unit is not None else display_unit(name)[0]
    sym = symbol(name)
    return f"{what + ' ' if what else ''}{sym} [{pretty_unit(u)}]"


def scaled(name: str, y):
    """Samples ``y`` of a signal (SI) in its display unit."""
    return np.asarray(y, float) * display_unit(name)[1]


def plot_signal(ax, t, y, name: str, *, ylabel=True, constant_text=None, **kw):
    """Plot a signal in its display unit and label the y axis; a signal that does not vary is
    stated instead (:func:`~eha_analysis.infra.plotting.state_constant`). Returns the line
    or None."""
    ys = scaled(name, y)
    if not varies(ys):
        v = float(ys[np.isfinite(ys)][0]) if np.isfinite(ys).any() else float("nan")
        state_constant(ax, constant_text or f"{symbol(name)} = {v:.4g} "
                                           f"{pretty_unit(display_unit(name)[0])} throughout")
        return None
    line, = ax.plot(t, ys, **kw)
    if ylabel:
        ax.set_ylabel(label(name))
    return line


# ----------------------------------------------------------------- parameters of the studies

_GREEK = {"alpha": r"\alpha", "beta": r"\beta", "gamma": r"\gamma", "delta": r"\delta",
          "eps": r"\varepsilon", "epsilon": r"\varepsilon", "zeta": r"\zeta", "eta": r"\eta",
          "lambda": r"\lambda", "lam": r"\lambda", "omega": r"\omega", "rho": r"\rho",
          "sigma": r"\sigma", "tau": r"\tau", "theta": r"\theta", "mu": r"\mu", "nu": r"\nu"}

#: Parameter name or path -> label text (names without an entry get
#: :func:`param_symbol`'s generic mathtext).
PARAM_SYMBOLS = {
    "depth": "depth", "scenario.load.amplitude": r"load amplitude $F_L$",
    "sensor.noise_x1": r"noise std of $x_1$", "sensor.noise_x2": r"noise std of $x_2$",
    "sensor.noise_P": r"noise std of $P_i$", "sensor.quant_x1": r"quantum of $x_1$",
    "sensor.quant_P": r"quantum of $P_i$",
}



def param_symbol(name: str) -> str:
    """Label text of a parameter name or path: ``alpha1`` -> ``$\\alpha_{1}$``,
    ``plant.V_c0`` -> ``$V_{c0}$``, ``eps1`` -> ``$\\varepsilon_{1}$`` (see
    :data:`PARAM_SYMBOLS` for the named exceptions)."""
    import re

    if name in PARAM_SYMBOLS:
        return PARAM_SYMBOLS[name]
    short = name.rsplit(".", 1)[-1]
    if short in PARAM_SYMBOLS:
        return PARAM_SYMBOLS[short]
    m = re.fullmatch(r"([A-Za-z]+?)(\d*)(?:_(\w+))?", short)
    if not m:
        return short.replace("_", " ")
    base, digits, sub = m.groups()
    base = _GREEK.get(base, base)
    sub = (digits or "") + (sub or "")
    return f"${base}_{{{sub}}}$" if sub else f"${base}$"


def param_display(unit: str, values=()) -> tuple[str, float]:
    """(display unit, factor from SI) for a parameter of SI ``unit`` taking ``values``: the
    display unit of its kind (:func:`eha_analysis.infra.units.quantity_unit`, by the largest
    magnitude: a pressure below 1 MPa in kPa), the same as in the report's text and tables."""
    v = np.asarray(list(values), float)
    v = np.abs(v[np.isfinite(v)])
    top = float(v.max()) if v.size else 0.0
    shown, k = units.quantity_unit(top if top > 0 else None, unit)
    return shown, k


def param_label(name: str, unit: str) -> str:
    """Axis label of a parameter in a display unit, e.g. ``$K_{x}$ [N/m]``; ``unit`` is the
    display unit (``-`` or empty for a pure number)."""
    return f"{param_symbol(name)} [{pretty_unit(unit) if unit not in ('', None) else '-'}]"


def si_prefixed(value: float, unit: str, digits: int = 3) -> str:
    """``value`` (SI ``unit``) as printed text in a display unit chosen for it, e.g.
    ``si_prefixed(2.5e-6, "m")`` -> ``"2.5 µm"`` (:func:`param_display`)."""
    u, f = param_display(unit, [value])
    return f"{number(value * f, digits)} {pretty_unit(u)}"


_SUP = str.maketrans("-0123456789", "⁻⁰¹²³⁴⁵⁶⁷⁸⁹")


def number(value: float, digits: int = 3) -> str:
    """``value`` with ``digits`` significant digits as printed text, powers of ten as
    superscripts instead of ``e`` notation: ``44300`` -> ``"4.43·10⁴"``, ``0.5`` -> ``"0.5"``."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        return str(value)
    if not np.isfinite(v):
        return str(v)
    s = f"{v:.{digits}g}"
    if "e" not in s:
        return s
    mant, exp = s.split("e")
    power = f"10{str(int(exp)).translate(_SUP)}"
    return power if mant == "1" else ("-" + power if mant == "-1" else f"{mant}·{power}")
