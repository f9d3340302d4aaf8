"""CPU of drawing the report's kind of figure as SVG, with the figure shims of infra.plotting
against matplotlib's own path, in one run (the ratio is the result; a noisy machine slows
both sides alike).

The shims (``eha_analysis.infra.plotting``): math text laid out once per process
(``share_mathtext_layouts``) and each axis's ticks worked out once per placement within a
draw (``_ticks_once``). The figure is the report's heaviest kind: ten panels on one shared
logarithmic frequency axis (six decades), titles and labels in math text, as the loop
figures of the linear section. Each side draws the same figures, alternately, ``--repeat``
times; the least CPU of each side is compared, and the two SVGs must be the same to the
byte. Measured on the 2-core development machine (load 4.4, three figures, least of
three): 1.55 s against 2.33 s per figure, ratio 0.67.

    .venv/bin/python benchmarks/figures.py [--repeat 5]
"""

import argparse
import contextlib
import re
import time

import matplotlib
import numpy as np

from eha_analysis.infra import plotting


def loop_figure(k: int):
    """Ten panels sharing one log x axis, math text in titles, labels and legends."""
    fig, axes = plotting.figure(5, 2, height=7.6, sharex=True)
    w = np.logspace(-2, 3.8, 600)
    for i, ax in enumerate(axes.flat):
        g = 1.0 / (1j * w * (1 + 1j * w / (50.0 + 10 * i + k)))
        ax.semilogx(w, 20 * np.log10(np.abs(g)), label=f"$|L(j\\omega)|$, case {i}")
        ax.semilogx(w, np.degrees(np.angle(g)) / 4, "--", label="$\\angle L / 4$")
        ax.set_title(f"C{i % 5 + 1}, $x_1$ = {50 * (i + 1)} mm: GM {1.2 + 0.1 * i:.2f}")
        ax.set_ylabel("$|L|$ [dB]")
    for ax in axes[-1]:
        ax.set_xlabel("frequency $\\omega$ [rad/s]")
    plotting.legend_above(fig)
    return fig


def svg_cpu(make, n: int) -> tuple[float, list[bytes]]:
    """CPU [s] of drawing ``n`` figures from ``make`` as SVG, and the SVGs (fixed ids)."""
    plt = plotting.pyplot()
    figs = [make(k) for k in range(n)]
    t0 = time.process_time()
    with matplotlib.rc_context({"svg.hashsalt": "eha", "svg.id": "eha"}):
        svgs = [plotting.figure_bytes(f, "svg") for f in figs]
    cpu = time.process_time() - t0
    for f in figs:
        plt.close(f)
    return cpu, [re.sub(rb"<dc:date>.*?</dc:date>", b"", s) for s in svgs]


@contextlib.contextmanager
def matplotlibs_own():
    """matplotlib's own math-text cache (per renderer) and tick updates."""
    from matplotlib import mathtext

    shared, ticks = mathtext.MathTextParser._parse_cached, plotting._ticks_once
    mathtext.MathTextParser._parse_cached = plotting._MPL_PARSE_CACHED
    plotting._ticks_once = contextlib.nullcontext
    try:
        yield
    finally:
        mathtext.MathTextParser._parse_cached, plotting._ticks_once = shared, ticks


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5, help="draws of each side (least counted)")
    ap.add_argument("--figures", type=int, default=3, help="figures per draw")
    args = ap.parse_args()
    plotting.pyplot()  # installs the shared math-text layouts
    ours, own = [], []
    svg_ours = svg_own = None
    for _ in range(args.repeat):
        plotting._mathtext_layout.cache_clear()  # each side starts with no layouts
        cpu, svg_ours = svg_cpu(loop_figure, args.figures)
        ours.append(cpu)
        with matplotlibs_own():
            cpu, svg_own = svg_cpu(loop_figure, args.figures)
        own.append(cpu)
    same = svg_ours == svg_own
    n = args.figures
    print(f"SVG of {n} ten-panel loop figures, least CPU of {args.repeat}: with the shims "
          f"{min(ours) / n:.3f} s per figure, matplotlib's own {min(own) / n:.3f} s; "
          f"ratio {min(ours) / min(own):.2f}; the SVGs the same: {same}")
    if not same:
        raise SystemExit("the shims changed the SVG")


if __name__ == "__main__":
    main()
