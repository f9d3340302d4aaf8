"""Small helpers for the notebooks: sliders, tidy tables, figures in the package's style.

The notebooks stay thin: they call the package's functions and use these to
show tables and to put sliders on a plot.

- :func:`sliders` displays the controls and the function's output (figures,
  and its return value, e.g. a :func:`table`) under them; it returns None, so
  a cell ending with it shows no ``<function ...>`` repr. With
  ``interactive=False`` (the value the report and the tests inject) it calls
  the function once with the sliders' initial values and returns its result:
  a headless run produces the same static output and needs no widget front end.
- :func:`table` is a table without the pandas index, every column named
  (distinct names, checked), numbers to a fixed number of significant digits.
- :func:`figure`, :func:`legend_above` and :func:`trace` make a notebook's own
  plots follow the package's one figure style (:mod:`eha_analysis.infra.plotting`):
  labels with units, no offset axes, legends above the data, a quantity that
  does not vary stated instead of drawn.
- :func:`sweep_table` and :func:`sweep_summary` show the sensitivity sweeps.
"""

from __future__ import annotations

import math
import numbers
import re

from eha_analysis.infra import plotting
from eha_analysis.infra.units import fmt, is_plain

#: Attribute set on the figures made by :func:`figure` (the notebooks' own plots).
NOTEBOOK_FIGURE = "_eha_notebook_figure"


# ----------------------------------------------------------------------------- sliders
def _decimals(step) -> int:
    """Decimals that show a multiple of ``step`` exactly (0 for integer steps)."""
    for d in range(9):
        scaled = abs(float(step or 1)) * 10 ** d
        if abs(scaled - round(scaled)) < 1e-6:
            return d
    return 8


def controls(**specs) -> dict:
    """The widgets of :func:`sliders`: ``{name: widget}`` for ``specs`` (see there).

    A slider's readout shows as many decimals as its step needs, so 11000
    reads ``11000`` and 0.0005 ``0.0005``. A range that does not hold the
    initial value (a parameter file's, say) is widened to it.

    Examples
    --------
    >>> from eha_analysis.report.interactive import controls
    >>> c = controls(depth=(0.0, 11000.0, 100.0, 440.0, "depth [m]"))
    >>> c["depth"].max, c["depth"].value, c["depth"].readout_format
    (11000.0, 440.0, '.0f')
    """
    import ipywidgets as w

    style = {"description_width": "initial"}
    out = {}
    for name, spec in specs.items():
        if isinstance(spec, list):
            out[name] = w.Dropdown(options=spec, value=spec[0], description=name, style=style)
            continue
        lo, hi, step, value = spec[:4]
        text = spec[4] if len(spec) > 4 else name
        if not lo <= hi:
            raise ValueError(f"slider {name}: min {lo!r} above max {hi!r}")
        lo, hi = min(lo, value), max(hi, value)  # e.g. a parameter file's value off the range
        ints = all(isinstance(v, int) and not isinstance(v, bool) for v in (lo, hi, step, value))
        cls = w.IntSlider if ints else w.FloatSlider
        kw = {} if ints else {"readout_format": f".{_decimals(step)}f"}
        # max before min: a min above the widget's default max (100) would be refused
        out[name] = cls(max=hi, min=lo, step=step, value=value, description=text,
                        continuous_update=False, style=style,
                        layout=w.Layout(width="32rem"), **kw)
    return out


def _defaults(specs) -> dict:
    return {k: (v[0] if isinstance(v, list) else v[3]) for k, v in specs.items()}


def sliders(fn, interactive: bool = True, **specs):
    """``fn(**values)`` under ipywidgets controls; ``specs[name] = (min, max, step, value)``.

    A spec may carry a fifth element, the slider's label (e.g. ``"depth [m]"``),
    or be a list of choices (a dropdown, the first one the default).
    Interactive, the controls and an output area are displayed; every change
    reruns ``fn`` there and displays its return value (unless None). Returns
    None, so the cell shows no repr. Without ipywidgets, or with
    ``interactive=False``, ``fn`` is called once with the initial values and
    its result returned (the cell displays it).

    Parameters
    ----------
    fn : callable
        Called with the controls' values as keyword arguments.
    interactive : bool
        False: call ``fn`` once with the initial values (default True: the controls).
    **specs
        ``name=(min, max, step, value[, label])`` for a slider, or a list of choices for
        a dropdown.

    Returns
    -------
    object or None
        None when the controls are displayed, else ``fn``'s result.

    Examples
    --------
    >>> import eha_analysis as eha
    >>> eha.sliders(lambda k1: 2 * k1, interactive=False, k1=(0.0, 10.0, 1.0, 3.0))
    6.0
    """
    defaults = _defaults(specs)
    if interactive:
        try:
            import ipywidgets as w
            from IPython.display import display
        except ImportError:  # pragma: no cover - ipywidgets is a dependency
            w = None
        if w is not None:
            ctl = controls(**specs)

            def run(**values):
                result = fn(**values)
                if result is not None:
                    display(result)

            out = w.interactive_output(run, ctl)
            display(w.VBox([*ctl.values(), out]))
            return None
    return fn(**defaults)


# ----------------------------------------------------------------------------- tables
def _is_bool(v) -> bool:
    return isinstance(v, bool) or type(v).__name__ == "bool_"


def number(v, digits: int = 4, trim_zeros: bool = False, sci=None) -> str:
    """``v`` as table text in the report's one number format
    (:func:`eha_analysis.infra.units.fmt`): floats to ``digits`` significant digits, plain
    from 10⁻⁴ to 10⁵ and in engineering notation outside (``sci`` True/False forces one of
    the two); ``trim_zeros`` drops trailing zeros (for inputs such as parameter values).
    Integers as they are, booleans as yes/no, None and nan as "–".

    Examples
    --------
    >>> from eha_analysis.report.interactive import number
    >>> [number(v) for v in (0.5, 6.7211e-4, 297.67, 1.5e-6, 11000.0, 3, True, None)]
    ['0.5000', '0.0006721', '297.7', '1.500×10⁻⁶', '11000', '3', 'yes', '–']
    >>> number(0.5, sci=True), number(7e8, trim_zeros=True)
    ('500.0×10⁻³', '700×10⁶')
    """
    if v is None:
        return "–"
    if _is_bool(v):
        return "yes" if v else "no"
    if isinstance(v, numbers.Integral):
        return str(int(v))
    if isinstance(v, numbers.Real):
        return fmt(float(v), digits, eng=sci, trim=trim_zeros)
    if isinstance(v, numbers.Complex):
        im = v.imag
        if im == 0.0:
            return number(v.real, digits, trim_zeros, sci)
        return f"{number(v.real, digits, trim_zeros, sci)}{'−' if im < 0 else '+'}" \
               f"{number(abs(im), digits, trim_zeros, sci)}j"
    return str(v)


def _column_is_sci(values, digits) -> bool:
    """A column of floats is in engineering notation throughout if any of its values needs it."""
    for v in values:
        if isinstance(v, numbers.Real) and not _is_bool(v) \
                and not isinstance(v, numbers.Integral):
            v = float(v)
            if math.isfinite(v) and v != 0.0 and not is_plain(v, digits):
                return True
    return False


class Table:
    """A table for a notebook: no index, distinct column names, numbers formatted.

    ``data`` is the pandas DataFrame of the values; the HTML (Jupyter) and the
    plain-text representation show the formatted numbers.
    """

    def __init__(self, data, digits=4, trim_zeros=False, notation="column"):
        if notation not in ("column", "value"):
            raise ValueError(f"table: notation {notation!r} (allowed: 'column', 'value')")
        names = [str(c) for c in data.columns]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise ValueError(f"table: column names must be distinct; repeated: {dup}")
        self.data = data
        self.digits = digits
        self.trim_zeros = trim_zeros
        self.notation = notation

    def formatted(self):
        """The DataFrame of the cells' texts: one notation per column (fixed-point, or
        scientific if any value of the column needs it), or per value."""
        df = self.data.copy().astype(object)
        for i in range(df.shape[1]):
            values = list(self.data.iloc[:, i])
            sci = _column_is_sci(values, self.digits) if self.notation == "column" else None
            df.iloc[:, i] = [number(v, self.digits, self.trim_zeros, sci) for v in values]
        return df

    def to_html(self) -> str:
        """The table as HTML (class ``dataframe``, no index, cells right-aligned), scrolling if
        wide."""
        body = self.formatted().to_html(index=False, border=0, escape=True)
        body = body.replace("<td>", '<td style="text-align: right">')  # as JupyterLab shows it
        return f'<div style="overflow-x: auto">{body}</div>'

    def _repr_html_(self):
        return self.to_html()

    def __repr__(self):
        return self.formatted().to_string(index=False)

    def _repr_pretty_(self, p, cycle):
        p.text(repr(self))

    def __len__(self):
        return len(self.data)


def table(rows, columns=None, digits: int = 4, trim_zeros: bool = False,
          notation: str = "column") -> Table:
    """A :class:`Table` of ``rows`` (dicts, or sequences with ``columns`` naming them).

    Floats are shown to ``digits`` significant digits, trailing zeros kept so
    that a column reads alike (``trim_zeros=True`` for inputs such as parameter
    values); a column is plain, or in engineering notation throughout if one of
    its values needs it (``notation="value"``: each number on its own, for a
    column of different quantities), in the report's number format
    (:func:`eha_analysis.infra.units.fmt`). No index column; the column names must be distinct
    (give each its unit, e.g. ``"e_max [m]"``, ``"paper e_max [m]"``, ``"ratio e_max"``).

    Parameters
    ----------
    rows : sequence of dict or sequence of sequence
        The rows (dicts keyed by column name, or sequences in the order of ``columns``).
    columns : sequence of str, optional
        The column names of sequence rows (default: the dicts' keys).
    digits : int
        Significant digits of floats (default 4).
    trim_zeros : bool
        Drop trailing zeros (default False).
    notation : str
        ``"column"`` (default: one notation per column) or ``"value"`` (each number on
        its own).

    Returns
    -------
    Table
        Displays as HTML in a notebook, as text otherwise; ``data`` is its DataFrame.

    Examples
    --------
    >>> import eha_analysis as eha
    >>> t = eha.table([{"e_max [m]": 6.7211e-4, "ratio e_max": 1.0}], digits=3)
    >>> float(t.data["e_max [m]"][0])
    0.00067211
    >>> t
    e_max [m] ratio e_max
     0.000672        1.00
    """
    import pandas as pd

    return Table(pd.DataFrame(list(rows), columns=columns), digits, trim_zeros, notation)


def show(*figs):
    """Display figures inline and close them (all open figures if none are given).

    ``plotting.pyplot()`` selects the Agg backend when it does not recognise the
    notebook's, after which ``plt.show()`` displays nothing; IPython's figure
    formatter, installed by ``%matplotlib inline``, still renders each figure.

    Parameters
    ----------
    *figs : matplotlib.figure.Figure
        The figures to display (none: every open figure).

    Examples
    --------
    >>> import eha_analysis as eha
    >>> fig = eha.plot_stroke(eha.stroke_study(eha.load()))
    >>> eha.show(fig)  # doctest: +SKIP
    """
    import matplotlib.pyplot as plt
    from IPython.display import display

    figs = figs or tuple(plt.figure(n) for n in plt.get_fignums())
    for f in figs:
        display(f)
        plt.close(f)


# ----------------------------------------------------------------------------- figures
def figure(nrows=1, ncols=1, **kw):
    """``(fig, axes)`` in the package's figure style, for a notebook's own plot.

    The style of :func:`eha_analysis.infra.plotting.figure`: the report's width,
    its fonts, constrained layout, no offset on the axes. ``kw``: ``height``
    [in], ``sharex`` and the other arguments of :func:`matplotlib.pyplot.subplots`.
    Label every axis with its unit (``"$x_1$ [mm]"``), put legends above the
    data (:func:`legend_above`) and draw curves with :func:`trace`.

    Parameters
    ----------
    nrows : int
        Rows of panels (default 1).
    ncols : int
        Columns of panels (default 1).
    **kw
        ``height`` [in], ``sharex`` and the other arguments of
        :func:`matplotlib.pyplot.subplots`.

    Returns
    -------
    fig : matplotlib.figure.Figure
        The figure.
    axes : matplotlib.axes.Axes or numpy.ndarray of Axes
        Its panels, as :func:`matplotlib.pyplot.subplots` returns them.

    Examples
    --------
    >>> import eha_analysis as eha
    >>> fig, ax = eha.figure()
    >>> eha.trace(ax, [0.0, 1.0], [0.0, 2.0], "$x_1$ [mm]") is not None
    True
    >>> _ = ax.set_xlabel("time $t$ [s]")
    >>> eha.figure_problems(fig)
    []
    """
    fig, axes = plotting.figure(nrows, ncols, **kw)
    setattr(fig, NOTEBOOK_FIGURE, True)
    return fig, axes


def legend_above(target, **kw):
    """A legend above the data: above the panel ``target`` (an Axes) or above all panels of
    the figure ``target`` (a Figure). ``kw``: ``handles``, ``labels``, ``ncol`` and the
    arguments of :meth:`matplotlib.axes.Axes.legend`.

    Parameters
    ----------
    target : matplotlib.axes.Axes or matplotlib.figure.Figure
        The panel, or the figure whose panels the legend goes above.
    **kw
        ``handles``, ``labels``, ``ncol`` and the arguments of
        :meth:`matplotlib.axes.Axes.legend`.

    Returns
    -------
    matplotlib.legend.Legend

    Examples
    --------
    >>> import eha_analysis as eha
    >>> fig, ax = eha.figure()
    >>> _ = ax.plot([0, 1], [0, 1], label="$P_1$"); _ = ax.plot([0, 1], [1, 0], label="$P_2$")
    >>> _ = ax.set_xlabel("time $t$ [s]"), ax.set_ylabel("pressure [MPa]")
    >>> [t.get_text() for t in eha.legend_above(ax).get_texts()]
    ['$P_1$', '$P_2$']
    >>> eha.figure_problems(fig)
    []
    """
    return plotting.legend_above(target, **kw)


def trace(ax, x, y, ylabel, constant="{name} = {value} {unit} throughout", rel=1e-9, **kw):
    """Plot ``y`` against ``x`` on ``ax`` and label the y axis ``ylabel`` (``"name [unit]"``);
    if ``y`` does not vary by more than round-off (``rel`` of its magnitude), state its value
    in the panel instead (``constant``, formatted with ``name``, ``value`` and ``unit``), so
    round-off is never drawn as a trend. Returns the line, or None when stated.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        The panel.
    x : array_like
        Abscissae.
    y : array_like
        Ordinates.
    ylabel : str
        The y axis label, ``"name [unit]"``.
    constant : str
        Text stated instead of a flat curve, formatted with ``name``, ``value``, ``unit``.
    rel : float
        Variation below which ``y`` counts as constant, relative to its magnitude
        (default 1e-9).
    **kw
        Arguments of :meth:`matplotlib.axes.Axes.plot`.

    Returns
    -------
    matplotlib.lines.Line2D or None
        The line, or None when the value is stated instead.

    Examples
    --------
    >>> import eha_analysis as eha
    >>> fig, ax = eha.figure(1, 2)
    >>> eha.trace(ax[0], [0.0, 1.0], [0.0, 2.0], "$x_1$ [mm]") is not None
    True
    >>> eha.trace(ax[1], [0.0, 11000.0], [0.0221088, 0.0221088 * (1 + 1e-13)],
    ...           "$e_{max}$ [mm]", constant="{name} = {value} {unit} at every depth")
    >>> ax[1].texts[0].get_text()
    '$e_{max}$ = 0.02211 mm at every depth'
    """
    import numpy as np

    y = np.asarray(y, float)
    if plotting.varies(y, rel=rel):
        line, = ax.plot(x, y, **kw)
        ax.set_ylabel(ylabel)
        return line
    m = re.match(r"^(.*?)\s*\[([^\]]*)\]\s*$", ylabel)
    name, unit = (m.group(1), m.group(2)) if m else (ylabel, "")
    finite = y[np.isfinite(y)]
    value = number(float(finite[0])) if finite.size else "–"
    text = constant.format(name=name, value=value, unit="" if unit == "-" else unit)
    plotting.state_constant(ax, re.sub(r"[ \t]+", " ", text).strip())
    xs = np.asarray(x, float)
    if xs.size and np.nanmax(xs) > np.nanmin(xs):
        ax.set_xlim(np.nanmin(xs), np.nanmax(xs))
    return None


def figure_problems(fig) -> list:
    """What in ``fig`` breaks the package's figure style (empty: nothing): axis labels
    without units, offset or round-off axes, legends over the data, small text
    (:func:`eha_analysis.infra.plotting.check_figure`).

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure checked.

    Returns
    -------
    list of str
        One line per problem.

    Examples
    --------
    >>> import eha_analysis as eha
    >>> fig, ax = eha.figure()
    >>> _ = ax.plot([0.0, 1.0], [0.0221088, 0.0221088])
    >>> eha.figure_problems(fig)[0]
    'axes 0 (): no x label'
    """
    return plotting.check_figure(fig)


# ----------------------------------------------------------------------------- sweeps
#: Quantities of a sensitivity sweep row: (key, column name with unit, factor from the
#: row's unit, whether it comes from a closed-loop run).
SWEEP_QUANTITIES = (
    ("P_s0_Pa", "P_s0 [MPa]", 1e-6, False),
    ("gamma_peak_estimate_N_s", "γ estimate at v_pk [N/s]", 1.0, False),
    ("wn_full_rad_s", "ω_h full plant [rad/s]", 1.0, False),
    ("zeta_full", "ζ full plant [-]", 1.0, False),
    ("wn_control_rad_s", "ω_h eq. (6) [rad/s]", 1.0, False),
    ("e_max_m", "e_max [m]", 1.0, True),
    ("e_1_mm_s", "e_1 [mm s]", 1.0, True),
    ("e_s_m", "e_s [m]", 1.0, True),
    ("gamma_max_N_s", "max |γ(t)| [N/s]", 1.0, True),
)


def _sweep_columns(row) -> dict:
    out = {}
    for key, name, factor, from_run in SWEEP_QUANTITIES:
        if not from_run:
            v = row.get(key)
            out[name] = None if v is None else float(v) * factor
            continue
        for c, m in row.get("runs", {}).items():
            v = m.get(key)
            out[f"{c} {name}"] = None if v is None else float(v) * factor
    return out


def sweep_table(result, extra=None, digits: int = 4) -> Table:
    """The quantities of a sensitivity sweep, one row per swept value, as a :class:`Table`.

    ``result`` is a :func:`~eha_analysis.sensitivity_sweep` result or one row as
    :func:`~eha_analysis.sensitivity_at` returns it; ``extra`` are columns put first
    (e.g. the slider values). Columns: :data:`SWEEP_QUANTITIES`, the closed-loop
    ones per controller; a run that diverged shows "–".

    Parameters
    ----------
    result : SweepResult or dict
        A sweep, or one row of one.
    extra : dict, optional
        ``{column: value}`` put first.
    digits : int
        Significant digits (default 4).

    Returns
    -------
    Table

    Examples
    --------
    >>> import eha_analysis as eha
    >>> row = eha.sensitivity_at(eha.load(), {"K_x": 6200.0}, duration=2.0)
    >>> t = eha.sweep_table(row, extra={"K_x [N/m]": 6200.0})
    >>> list(t.data.columns)[:3]
    ['K_x [N/m]', 'P_s0 [MPa]', 'γ estimate at v_pk [N/s]']
    """
    extra = dict(extra or {})
    if hasattr(result, "rows"):
        lead = f"{result.param} [{result.unit or '-'}]"
        rows = [{**extra, lead: v, **_sweep_columns(r)} for v, r in zip(result.values,
                                                                        result.rows)]
    else:
        rows = [{**extra, **_sweep_columns(result)}]
    return table(rows, digits=digits)


def sweep_summary(result, rel: float = 1e-9, digits: int = 4) -> Table:
    """Which quantities of a sweep vary with the swept parameter, as a :class:`Table`.

    One row per quantity of :data:`SWEEP_QUANTITIES`: smallest and largest
    value over the sweep, the relative span (max - min)/max|value|, and whether
    it varies by more than round-off (``rel``).

    Parameters
    ----------
    result : SweepResult
        A :func:`~eha_analysis.sensitivity_sweep` result.
    rel : float
        Relative span below which a quantity counts as not varying (default 1e-9).
    digits : int
        Significant digits (default 4).

    Returns
    -------
    Table

    Examples
    --------
    >>> import eha_analysis as eha
    >>> res = eha.sensitivity_sweep(eha.load(), "depth", [0.0, 11000.0], duration=1.5,
    ...                             progress=False, simulate=eha.simulate)
    >>> s = eha.sweep_summary(res)
    >>> bool(s.data.set_index("quantity").loc["ω_h full plant [rad/s]", "varies with depth"])
    False
    """
    import numpy as np

    cols = [_sweep_columns(r) for r in result.rows]
    names = list(dict.fromkeys(n for c in cols for n in c))
    rows = []
    for n in names:
        y = np.array([np.nan if c.get(n) is None else c[n] for c in cols], float)
        f = y[np.isfinite(y)]
        span = float(f.max() - f.min()) if f.size else float("nan")
        scale = float(np.abs(f).max()) if f.size else float("nan")
        rows.append({"quantity": n, "smallest": float(f.min()) if f.size else None,
                     "largest": float(f.max()) if f.size else None,
                     "relative span [-]": span / scale if scale else 0.0,
                     f"varies with {result.param}": bool(plotting.varies(y, rel=rel))})
    return table(rows, digits=digits, notation="value")
