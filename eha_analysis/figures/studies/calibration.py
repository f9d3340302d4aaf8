"""Study figures: a calibration's residuals or its measured and fitted signals."""

from __future__ import annotations

import os
import tempfile
import textwrap
from pathlib import Path

import numpy as np

from eha_analysis.analysis.calibration import Calibration
from eha_analysis.figures.style import TIME_LABEL, label, number, scaled
from eha_analysis.infra.plotting import figure, legend_above, save_figure
from eha_analysis.simulation.results import SIGNALS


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
