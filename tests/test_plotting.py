"""Figure rendering: the report's SVG is drawn once and lands where savefig puts it."""

import io
import re

import numpy as np

from eha_analysis.infra import plotting


def _figure():
    plt = plotting.pyplot()
    fig, axs = plt.subplots(2, 2, figsize=(plotting.WIDTH, 4.0), layout="constrained")
    for ax in axs.flat:
        ax.semilogy(np.arange(10.0), np.logspace(-3, 2, 10), label="$|z_{1}|$")
        ax.set_xlabel("time $t$ [s]")
        ax.set_ylabel("$|z_{1}|$ [mm]")
    im = axs[1, 1].pcolormesh(np.arange(25.0).reshape(5, 5))
    fig.colorbar(im, ax=axs[1, 1], label="ratio [-]")
    plotting.legend_above(axs[0, 0])
    return fig


def _positions(fig):
    w, h = fig.get_size_inches() * 72.0
    return np.array([a.get_position().bounds for a in fig.axes]) * [w, h, w, h]


def test_the_svg_is_drawn_once_and_its_axes_sit_where_savefig_puts_them(monkeypatch):
    ref = _figure()
    ref.savefig(io.BytesIO(), format="svg")
    draws = []
    fig = _figure()
    real = type(fig).draw
    monkeypatch.setattr(type(fig), "draw", lambda self, r: (draws.append(1), real(self, r)))
    svg = plotting.figure_bytes(fig, "svg").decode()
    assert len(draws) == 1  # savefig draws a figure with a layout engine twice
    # the constrained layout, run once instead of twice, places every axes the same
    assert np.max(np.abs(_positions(fig) - _positions(ref))) < 0.01  # pt
    assert svg.startswith("<?xml") and svg.rstrip().endswith("</svg>")
    assert re.search(r'width="[\d.]+pt"', svg)
    # the figure keeps its own canvas (pyplot can still close it)
    assert fig.canvas.figure is fig and type(fig.canvas).__name__ != "FigureCanvasSVG"


def test_png_still_goes_through_savefig_at_the_report_dpi():
    png = plotting.figure_bytes(_figure(), "png")
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    w = int.from_bytes(png[16:20], "big")
    assert abs(w - plotting.WIDTH * plotting.PNG_DPI) <= 2


def _svg(fig):
    import matplotlib

    with matplotlib.rc_context({"svg.hashsalt": "eha", "svg.id": "eha"}):
        svg = plotting.figure_bytes(fig, "svg").decode()
    return re.sub(r"<dc:date>.*?</dc:date>", "", svg)


def test_math_text_is_laid_out_once_per_process_with_the_same_glyphs(monkeypatch):
    from matplotlib import mathtext

    plotting.pyplot()  # installs the shared layouts
    assert getattr(mathtext.MathTextParser._parse_cached, "_eha_shared", False)
    cache = plotting._mathtext_layout
    cache.cache_clear()
    svg_a = _svg(_figure())
    first = cache.cache_info()
    assert first.misses >= 4  # the labels and the log ticks, each laid out once
    svg_b = _svg(_figure())
    second = cache.cache_info()
    # the second, identical figure (two new renderers) lays out no expression again
    assert second.misses == first.misses and second.hits > first.hits
    # matplotlib's own per-renderer cache draws the same SVG
    monkeypatch.setattr(mathtext.MathTextParser, "_parse_cached", plotting._MPL_PARSE_CACHED)
    assert _svg(_figure()) == svg_a == svg_b
    assert cache.cache_info().misses == second.misses  # ours was not used


def test_ticks_are_worked_out_once_per_placement_with_the_same_svg(monkeypatch):
    import contextlib

    from matplotlib.axis import Axis

    calls = []
    real = Axis._update_ticks
    monkeypatch.setattr(Axis, "_update_ticks", lambda self: (calls.append(1), real(self))[1])

    def shared():
        fig = _figure()
        for ax in fig.axes[1:4]:
            ax.sharex(fig.axes[0])
        return fig

    once = _svg(shared())
    n_once = len(calls)
    assert Axis._update_ticks.__name__ == "<lambda>"  # the counter is back after the draw
    calls.clear()
    monkeypatch.setattr(plotting, "_ticks_once", contextlib.nullcontext)
    every = _svg(shared())
    assert once == every
    assert n_once < len(calls) / 2  # measured 30 against 134 requests
