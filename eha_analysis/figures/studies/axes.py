"""Study figures: what their axes share (error and parameter units, log ticks, legends
off the data).
"""

from __future__ import annotations

import dataclasses
import re

import numpy as np

from eha_analysis.core.params import Config
from eha_analysis.figures.style import number, param_display, param_label, pretty_unit
from eha_analysis.infra import units
from eha_analysis.infra.plotting import legend_above
from eha_analysis.simulation.sensors import SensorParams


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
