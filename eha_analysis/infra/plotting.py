"""The one figure style of the report, the notebooks and ``figures --out``, and its checks.

Every figure of the package is made with :func:`figure` and saved with
:func:`save_figure`:

- **Sizes that read at 100 %.** Figures are :data:`WIDTH` inches wide, the
  text width of the PDF (A4, 1.8 cm margins), so the PDF shows them at their
  own size; text is :data:`FONT_PT` pt (ticks and legends one point less),
  never below :data:`MIN_FONT_PT`.
- **No offset or round-off axes.** Tick labels never carry an offset
  (``axes.formatter.useoffset`` off); a quantity that does not vary is
  stated in the panel (:func:`state_constant`), not drawn as a trend.
- **Legends off the data**: :func:`legend_above` places a panel's legend
  above it, or the figure's above all panels.
- **Labels with units** in matplotlib mathtext, e.g. ``$x_1$ [mm]``
  (:mod:`eha_analysis.figures.style` builds them from the signals' units).

:func:`check_figure` lists what breaks these rules; the tests run it on every
figure the report writes. :func:`save_figure` writes SVG (the vector original)
and a PNG copy, each atomically; the report writes SVG only (:func:`figure_formats`),
which both its HTML and its PDF embed.
"""

from __future__ import annotations

import functools
import io
import re
from contextlib import contextmanager
from pathlib import Path

from eha_analysis.infra.files import write_many

#: The formats :func:`save_figure` writes, in order (:func:`figure_formats` changes them).
_FORMATS = ("svg", "png")
#: Resolution of the PNG copies [dots per inch]; SVG is the vector original.
PNG_DPI = 130
#: Figure width [in]: the PDF's text width (A4 less 2 x 1.8 cm), so figures print at 100 %.
WIDTH = 6.8
#: Body text of figures [pt]; ticks and legends are one point smaller.
FONT_PT = 8.5
#: No text of a figure is smaller than this [pt] (checked by :func:`check_figure`).
MIN_FONT_PT = 7.0
#: Height of one row of panels [in].
ROW_HEIGHT = 2.0

STYLE = {
    "figure.dpi": 100, "svg.fonttype": "none", "font.size": FONT_PT,
    "axes.labelsize": FONT_PT, "axes.titlesize": FONT_PT, "axes.titlelocation": "left",
    "xtick.labelsize": FONT_PT - 1, "ytick.labelsize": FONT_PT - 1,
    "legend.fontsize": FONT_PT - 1, "legend.frameon": False, "legend.handlelength": 1.6,
    "legend.columnspacing": 1.2, "figure.titlesize": FONT_PT + 0.5,
    "axes.grid": True, "grid.alpha": 0.3, "grid.linewidth": 0.6, "lines.linewidth": 1.0,
    "axes.formatter.useoffset": False, "axes.formatter.use_mathtext": False,
    "axes.formatter.limits": (-5, 6),
    "figure.constrained_layout.use": True,
    "figure.constrained_layout.h_pad": 0.04, "figure.constrained_layout.w_pad": 0.04,
}

#: Marker put on an axes by :func:`state_constant` (a stated, not drawn, quantity).
_CONSTANT = "_eha_constant"


#: Math expressions (labels, log-axis tick labels) laid out once per process and shared by
#: every renderer (:func:`share_mathtext_layouts`).
MATHTEXT_CACHE = 2048
_MPL_PARSE_CACHED = None  # matplotlib's own per-renderer cached layout (restored by tests)
_mathtext_layout = None  # the per-process cache (functools.lru_cache), once installed


def share_mathtext_layouts() -> None:
    """Lay out each math expression once per process, not once per renderer.

    matplotlib keeps the layouts of math text (``$x_1$ [mm]``, ``$\\mathdefault{10^{-3}}$``)
    in a cache of 50 per parser, and every renderer has its own parser; drawing one SVG
    takes two renderers (the constrained layout's and the output's), so every figure
    parsed its labels and log ticks again, 2-3 times each (pyparsing: about a tenth of a
    report build). A layout depends only on the parser's output type and the cache's key
    (expression, dpi, font, antialiasing, hinting), so one cache per process serves every
    renderer and gives the same glyphs (``tests/test_plotting.py``). Installed once by
    :func:`pyplot`; a matplotlib without that cached method keeps its own cache.
    """
    global _MPL_PARSE_CACHED, _mathtext_layout
    from matplotlib import mathtext

    cls = mathtext.MathTextParser
    inner = getattr(cls._parse_cached, "__wrapped__", None)
    if inner is None or getattr(cls._parse_cached, "_eha_shared", False):
        return
    parsers = {}  # the first parser of each output type stands for all (same fonts, parser)

    @functools.lru_cache(MATHTEXT_CACHE)
    def layout(output_type, s, dpi, prop, antialiased, load_glyph_flags):
        return inner(parsers[output_type], s, dpi, prop, antialiased, load_glyph_flags)

    def _parse_cached(self, s, dpi, prop, antialiased, load_glyph_flags):
        parsers.setdefault(self._output_type, self)
        return layout(self._output_type, s, dpi, prop, antialiased, load_glyph_flags)

    _parse_cached._eha_shared = True
    _MPL_PARSE_CACHED, _mathtext_layout = cls._parse_cached, layout
    cls._parse_cached = _parse_cached


def pyplot():
    """``matplotlib.pyplot`` with :data:`STYLE`, on Agg unless a notebook chose its backend;
    math text laid out once per process (:func:`share_mathtext_layouts`)."""
    import matplotlib

    keep = ("agg", "svg", "pdf", "inline", "module://matplotlib_inline.backend_inline",
            "widget", "ipympl", "module://ipympl.backend_nbagg")
    if matplotlib.get_backend().lower() not in keep:  # notebooks keep their backend
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plt.rcParams.update(STYLE)
    share_mathtext_layouts()
    return plt


def figure(nrows=1, ncols=1, *, height=None, width=WIDTH, **kw):
    """``(fig, axes)`` in the package's style: :data:`WIDTH` wide, ``height`` [in]
    (default :data:`ROW_HEIGHT` per row), constrained layout. ``kw`` goes to
    :func:`matplotlib.pyplot.subplots` (``sharex``, ``gridspec_kw``, ...)."""
    plt = pyplot()
    h = ROW_HEIGHT * nrows + 0.3 if height is None else height
    return plt.subplots(nrows, ncols, figsize=(width, h), layout="constrained", **kw)


def legend_above(target, handles=None, labels=None, ncol=None, **kw):
    """A legend above the data: above the panel ``target`` (an Axes) or above all panels of
    the figure ``target`` (a Figure, from its axes' labelled artists). Returns the legend."""
    from matplotlib.figure import Figure

    if isinstance(target, Figure):
        if handles is None:
            seen = {}
            for ax in target.axes:
                for h, lab in zip(*ax.get_legend_handles_labels()):
                    seen.setdefault(lab, h)
            labels, handles = list(seen), list(seen.values())
        n = ncol or min(len(handles), 6)
        return target.legend(handles, labels, loc="outside upper center", ncol=n, **kw)
    if handles is None:
        handles, labels = target.get_legend_handles_labels()
    n = ncol or min(len(handles), 5)
    return target.legend(handles, labels, loc="lower left", bbox_to_anchor=(0.0, 1.0, 1.0, 0.0),
                         ncol=n, borderaxespad=0.2, mode=None, **kw)


def state_constant(ax, text: str):
    """State in ``ax`` that a quantity does not vary (``text``, e.g. ``"$x_c$ = 0 mm
    throughout"``) instead of drawing it; the panel keeps its x axis."""
    ax.text(0.5, 0.5, text, transform=ax.transAxes, ha="center", va="center",
            fontsize=FONT_PT, color="0.25")
    ax.set_yticks([])
    ax.grid(False, axis="y")
    setattr(ax, _CONSTANT, True)
    return ax


def varies(y, rel=1e-9, abs_tol=0.0) -> bool:
    """Whether ``y`` varies by more than round-off (``rel`` of its largest magnitude, and
    more than ``abs_tol``)."""
    import numpy as np

    y = np.asarray(y, float)
    y = y[np.isfinite(y)]
    if y.size < 2:
        return False
    span = float(y.max() - y.min())
    return span > max(rel * float(np.abs(y).max()), abs_tol)


_UNIT = re.compile(r"\[[^\]]+\]|\(-\)|dimensionless|\[-\]")


def check_figure(fig) -> list[str]:
    """What in ``fig`` breaks the style (empty: nothing).

    Per axes with data: an x and a y label each with a unit in brackets
    (``[mm]``, ``[-]`` for a pure number; none on a categorical axis, whose ticks are all
    names), no offset text, tick labels that
    differ from each other (no round-off axis), a legend outside the axes;
    per figure: no text below :data:`MIN_FONT_PT`, width at most :data:`WIDTH`.
    Axes without data (spacers) and colorbars need only their own label.
    """
    problems = []
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    w, _ = fig.get_size_inches()
    if w > WIDTH + 1e-6:
        problems.append(f"figure {w:.2f} in wide (at most {WIDTH} in)")
    for i, ax in enumerate(fig.axes):
        name = f"axes {i} ({ax.get_title(loc='left') or ax.get_title() or ax.get_label()})"
        if not ax.get_visible() or not ax.axison:
            continue
        has_data = bool(ax.lines or ax.collections or ax.patches or ax.images)
        constant = getattr(ax, _CONSTANT, False)
        is_cbar = hasattr(ax, "_colorbar") or ax.get_label() == "<colorbar>"
        if not has_data and not constant and not is_cbar:
            continue
        axes_to_check = []
        if ax.xaxis.get_visible() and any(t.get_visible() and t.get_text()
                                          for t in ax.get_xticklabels()):
            axes_to_check.append(("x", ax.xaxis, ax.get_xlabel(), ax.get_xticklabels()))
        if not constant and ax.yaxis.get_visible():
            axes_to_check.append(("y", ax.yaxis, ax.get_ylabel(), ax.get_yticklabels()))
        for which, axis, label, ticks in axes_to_check:
            shown = [t.get_text() for t in ticks if t.get_visible() and t.get_text()]
            # a categorical axis (every tick a name, e.g. the assumptions varied) has no unit
            named = bool(shown) and all(not t.startswith("$") and re.search(r"[A-Za-z]{2}", t)
                                        for t in shown)
            if not label.strip():
                problems.append(f"{name}: no {which} label")
            elif not named and not _UNIT.search(label):
                problems.append(f"{name}: {which} label {label!r} has no unit in brackets")
            off = axis.get_offset_text().get_text()
            if off.strip():
                problems.append(f"{name}: {which} axis has offset text {off!r}")
            texts = [t.get_text() for t in ticks if t.get_visible() and t.get_text()]
            if len(texts) >= 2 and len(set(texts)) < len(texts):
                problems.append(f"{name}: repeated {which} tick labels {texts} (round-off axis)")
        leg = ax.get_legend()
        if leg is not None and leg.get_visible():
            lb = leg.get_window_extent(renderer)
            ab = ax.get_window_extent(renderer)
            if lb.overlaps(ab) and lb.y0 < ab.y1 - 2:
                problems.append(f"{name}: legend inside the axes (over the data)")
    small = sorted({(t.get_fontsize(), t.get_text()[:24]) for t in fig.findobj(
        lambda a: hasattr(a, "get_fontsize") and hasattr(a, "get_text"))
        if t.get_visible() and t.get_text().strip() and t.get_fontsize() < MIN_FONT_PT - 1e-6})
    if small:
        problems.append(f"{len(small)} texts below {MIN_FONT_PT:g} pt, e.g. {small[0][1]!r} at "
                        f"{small[0][0]:g} pt")
    return problems


def figure_bytes(fig, fmt: str) -> bytes:
    """``fig`` rendered as ``fmt`` (``svg``, ``png``).

    The SVG is drawn once, with one renderer. ``savefig`` draws a figure with a layout
    engine twice (a draw without output to run the layout, then the output's draw, which
    runs it again), and the draws are most of a report build's figure time (text layout,
    mathtext); the SVG canvas's own print draws once, and the constrained layout, which
    iterates internally, places the axes the same to within a hundredth of a point
    (``tests/test_plotting.py``). The layout asks the figure for a renderer, and the SVG
    canvas has none of its own: matplotlib then makes a second one by starting another
    print, whose text measurements the output's renderer measured again; here the layout
    gets the renderer that draws, so each text is measured once (the same SVG). Within the
    draw, an axis's ticks are worked out once per placement (:func:`_ticks_once`).
    """
    buf = io.BytesIO()
    if fmt == "svg":
        from matplotlib.backends.backend_svg import FigureCanvasSVG
        from matplotlib.figure import Figure

        before = fig.canvas
        drawing = []  # the renderer of the draw under way

        def draw(renderer):
            drawing.append(renderer)
            return Figure.draw(fig, renderer)

        fig.draw = draw  # the print calls figure.draw(renderer): keep that renderer
        fig._get_renderer = lambda: drawing[-1] if drawing else Figure._get_renderer(fig)
        try:
            with _ticks_once():
                FigureCanvasSVG(fig).print_svg(buf)
        finally:
            del fig.draw, fig._get_renderer
            fig.set_canvas(before)
        return buf.getvalue()
    fig.savefig(buf, format=fmt, dpi=PNG_DPI)
    return buf.getvalue()


@contextmanager
def _ticks_once():
    """Within the block, an axis works out its ticks (locations, labels, the tick artists)
    once per placement, not at every request.

    One draw with the constrained layout asks each axis for its ticks a dozen times (two
    layout passes measure every axes; each x label's position gathers the tick boxes of
    every axes sharing that x axis; the draw itself), and they depend only on the axes'
    place, the axis's view interval and its locators and formatters, which the layout
    passes do not change except the place: 3112 requests for the report's 26 figures,
    585 of them new. An answer is reused while that key is the same (the SVG is the same to
    the byte, ``tests/test_plotting.py``); outside the block matplotlib works as usual.
    """
    from matplotlib.axis import Axis

    update, seen = Axis._update_ticks, {}

    def _update_ticks(axis):
        key = (tuple(axis.axes.bbox.bounds), tuple(axis.get_view_interval()),
               id(axis.major.locator), id(axis.major.formatter), id(axis.minor.locator),
               id(axis.minor.formatter))
        hit = seen.get(axis)
        if hit is None or hit[0] != key:
            hit = seen[axis] = (key, update(axis))
        return list(hit[1])

    Axis._update_ticks = _update_ticks
    try:
        yield
    finally:
        Axis._update_ticks = update


@contextmanager
def figure_formats(*formats: str):
    """Within the block, :func:`save_figure` writes only ``formats`` (of ``svg``, ``png``).

    The report uses ``figure_formats("svg")``: both its outputs embed the SVG, and the PNG
    copy would double the figures' share of the build (half of it is drawing). The
    commands' ``--out`` keep both formats.
    """
    global _FORMATS
    bad = [f for f in formats if f not in ("svg", "png")]
    if bad or not formats:
        raise ValueError(f"figure formats {formats!r}: allowed are 'svg' and 'png'")
    before, _FORMATS = _FORMATS, tuple(formats)
    try:
        yield
    finally:
        _FORMATS = before


def figure_files(fig, outdir, stem: str) -> dict:
    """``{outdir/stem.svg: bytes, outdir/stem.png: bytes}`` of ``fig`` (the formats of an
    enclosing :func:`figure_formats`), rendered in memory; closes the figure."""
    plt = pyplot()
    try:
        return {Path(outdir) / f"{stem}.{fmt}": figure_bytes(fig, fmt) for fmt in _FORMATS}
    finally:
        plt.close(fig)


def save_figure(fig, outdir, stem: str) -> list[str]:
    """Write ``fig`` as ``outdir/stem.svg`` and ``outdir/stem.png`` (atomically, as a pair:
    :func:`eha_analysis.infra.files.write_many`; only the formats of an enclosing
    :func:`figure_formats`); close it; return the paths."""
    return [str(p) for p in write_many(figure_files(fig, outdir, stem))]


def save_figures(figures: dict, outdir) -> dict:
    """Several figures ``{stem: figure or a function making it}`` written as one set: all
    rendered first, then all files replaced together (:func:`~eha_analysis.infra.files.
    write_many`: a full disk leaves every previous figure, not a mix); ``{stem: paths}``."""
    files, stems = {}, {}
    for stem, fig in figures.items():
        made = figure_files(fig() if callable(fig) else fig, outdir, stem)
        files.update(made)
        stems[stem] = [str(p) for p in made]
    write_many(files)
    return stems
