"""The tornado of the study of the scenario assumptions (:mod:`eha_analysis.analysis.robustness`).

One panel per Table 2 cell (rows: controllers, columns: ||e||_max, ||e||_1,
||e||_s): for each assumption a bar from the smallest to the largest ours/paper
over its levels, the assumptions in one order for every panel (the widest swing
over all cells first), the 1.25x band around the paper's value shaded, our
value at the nominal assumptions as a vertical line.
"""

from __future__ import annotations

import math

import numpy as np

from eha_analysis.analysis.robustness import Study
from eha_analysis.analysis.table2 import FACTOR, KEYS
from eha_analysis.infra.plotting import figure, legend_above, save_figure

_COL = {"e_max_m": r"$\|e\|_{\max}$", "e_1_m_s": r"$\|e\|_{1}$", "e_s_m": r"$\|e\|_{s}$"}


def _swing(vals) -> tuple:
    r = [x for _, x in vals if math.isfinite(x) and x > 0]
    return (min(r), max(r)) if r else (math.nan, math.nan)


def order(study: Study) -> list:
    """The assumptions' keys, the largest total swing of log(ours/paper) over all cells first."""
    total = {a.key: 0.0 for a in study.assumptions}
    for name in study.controllers:
        for key in KEYS:
            for ak, vals in study.ratios(name, key).items():
                lo, hi = _swing(vals)
                if math.isfinite(lo):
                    total[ak] += math.log10(hi / lo)
    return sorted(total, key=lambda k: -total[k])


def tornado_figure(study: Study):
    """The tornado (module docstring), not saved."""
    keys = order(study)
    labels = {a.key: a.label for a in study.assumptions}
    n = len(study.controllers)
    fig, axes = figure(n, len(KEYS), height=1.45 * n + 1.3, sharey=True, squeeze=False)
    y = np.arange(len(keys))[::-1]
    for i, name in enumerate(study.controllers):
        for j, key in enumerate(KEYS):
            ax = axes[i, j]
            rat = study.ratios(name, key)
            nominal = rat[keys[0]][0][1]
            spans = [_swing(rat[k]) for k in keys]
            ax.axvspan(-math.log10(FACTOR), math.log10(FACTOR), color="#cfe8c9", lw=0, zorder=0,
                       label=f"within {FACTOR:g}× of the paper's value")
            for yy, (lo, hi) in zip(y, spans):
                if math.isfinite(lo):
                    ax.barh(yy, math.log10(hi / lo) if hi > lo else 0.0, left=math.log10(lo),
                            height=0.6, color="tab:blue", zorder=2,
                            label="range over the assumption's levels")
                    ax.plot([math.log10(lo), math.log10(hi)], [yy, yy], "|", color="tab:blue",
                            ms=6, zorder=3)
            if math.isfinite(nominal) and nominal > 0:
                ax.axvline(math.log10(nominal), color="k", lw=1.0, zorder=4,
                           label="ours at our assumptions")
            ax.axvline(0.0, color="0.4", lw=0.6, ls=":", zorder=1)
            fin = [v for s in spans for v in s if math.isfinite(v) and v > 0] + [1.0]
            lo_all, hi_all = math.log10(min(fin)), math.log10(max(fin))
            pad = 0.15 * max(hi_all - lo_all, 0.5)
            ax.set_xlim(lo_all - pad, hi_all + pad)
            if j == 0:
                ax.set_yticks(y, [labels[k] for k in keys])
                ax.set_ylabel("assumption varied")
            else:
                ax.yaxis.set_visible(False)
            ax.set_title(f"{name}, {_COL[key]}", fontsize=8)
            ax.set_xlabel(r"$\log_{10}$(ours / paper) [-]")
    handles, lab = [], []
    for ax in axes.ravel():
        for h, t in zip(*ax.get_legend_handles_labels()):
            if t not in lab:
                handles.append(h)
                lab.append(t)
    legend_above(fig, handles, lab, ncol=3,
                 title=f"Table 2 over the scenario assumptions ({study.runs} runs, one "
                       f"assumption at a time)")
    return fig


def plot_tornado(study: Study, outdir, stem="robustness_tornado") -> list:
    """Write :func:`tornado_figure` as ``stem``.svg/.png to ``outdir``; return the paths."""
    return save_figure(tornado_figure(study), outdir, stem)
