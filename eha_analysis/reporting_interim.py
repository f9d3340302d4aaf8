"""Interim report until the report issue lands: parameters, scenario and open loop.

Writes ``<out>/results/params.json``, ``<out>/results/open_loop.json``,
figures as SVG and PNG under ``<out>/results/``, and a self-contained
``<out>/eha_interim.html`` (figures embedded, no external resources).
"""

from __future__ import annotations

import base64
import html
import json
from pathlib import Path

import numpy as np

from . import scenario
from .cli import to_jsonable
from .params import Config
from .plant import PlantModel, open_loop


def _figures(cfg: Config, results: Path, quick: bool):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    sv = PlantModel.from_config(cfg).svec
    T = np.arange(0.0, cfg.simulation.duration + 1e-9, 0.01)
    ref = scenario.reference_array(T, sv)
    dist = scenario.disturbance_arrays(T, sv)
    fig, ax = plt.subplots(2, 2, figsize=(10, 6), sharex=True)
    ax[0, 0].plot(T, ref[0] * 1e3)
    ax[0, 0].set_ylabel("x_1d [mm]")
    ax[0, 1].plot(T, ref[1] * 1e3)
    ax[0, 1].set_ylabel("x_1d' [mm/s]")
    ax[1, 0].plot(T, dist[0], label="F(t)")
    ax[1, 0].plot(T, dist[1], label="Δd̃₁(t)")
    ax[1, 0].set_ylabel("force [N]")
    ax[1, 0].legend()
    ax[1, 1].plot(T, dist[2])
    ax[1, 1].set_ylabel("Δd̃₂(t) + shock [N/s]")
    for a in ax[1]:
        a.set_xlabel("time [s]")
    fig.suptitle("Paper scenario: reference trajectory, load and mismatch terms")
    fig.tight_layout()
    names = {"scenario": fig}

    speeds = [100.0, -100.0] if quick else [100.0, 300.0, -300.0]
    dur = 1.0 if quick else 3.0
    fig2, ax2 = plt.subplots(1, 3, figsize=(12, 3.5))
    runs = {}
    for w in speeds:
        r = open_loop(cfg, w, dur)
        runs[w] = r
        ax2[0].plot(r.time, r.states[0] * 1e3, label=f"w = {w:g} rad/s")
        ax2[1].plot(r.time, (r.states[2] - cfg.plant.P_s0) / 1e3, label=f"P1, w={w:g}")
        ax2[1].plot(r.time, (r.states[3] - cfg.plant.P_s0) / 1e3, "--", label=f"P2, w={w:g}")
        ax2[2].plot(r.time, r.states[4] * 1e3)
    ax2[0].set_ylabel("x_1 [mm]")
    ax2[1].set_ylabel("P - P_s0 [kPa]")
    ax2[2].set_ylabel("x_c [mm]")
    ax2[0].legend(fontsize=7)
    ax2[1].legend(fontsize=6)
    for a in ax2:
        a.set_xlabel("time [s]")
    fig2.suptitle("Open loop at constant pump speed")
    fig2.tight_layout()
    names["open_loop"] = fig2
    for name, f in names.items():
        f.savefig(results / f"{name}.svg")
        f.savefig(results / f"{name}.png", dpi=110)
        plt.close(f)
    return runs


def write_interim_report(cfg: Config, out: Path, quick=False) -> Path:
    out = Path(out)
    results = out / "results"
    results.mkdir(parents=True, exist_ok=True)
    (results / "params.json").write_text(json.dumps(to_jsonable(cfg.to_dict()), indent=2))
    runs = _figures(cfg, results, quick)
    ol = {f"{w:g}": {"final": r.final(), "contact": r.contact} for w, r in runs.items()}
    (results / "open_loop.json").write_text(json.dumps(to_jsonable(ol), indent=2))
    imgs = "".join(
        f'<figure><img alt="{n}" src="data:image/png;base64,'
        f'{base64.b64encode((results / f"{n}.png").read_bytes()).decode()}">'
        f"<figcaption>{n}</figcaption></figure>" for n in ("scenario", "open_loop"))
    rows = "".join(f"<tr><td>{html.escape(k)}</td><td>{v:.6g}</td></tr>"
                   if isinstance(v, float) else
                   f"<tr><td>{html.escape(k)}</td><td>{html.escape(str(v))}</td></tr>"
                   for k, v in cfg.to_dict()["plant"].items())
    page = (f"<!doctype html><html><head><meta charset='utf-8'><title>eha-analysis interim"
            f"</title><style>body{{font-family:sans-serif;max-width:1100px;margin:auto}}"
            f"img{{max-width:100%}}td{{padding:2px 8px}}</style></head><body>"
            f"<h1>eha-analysis: interim report</h1><p>Parameter set {cfg.digest()}.</p>"
            f"<h2>Plant parameters (SI)</h2><table>{rows}</table><h2>Figures</h2>{imgs}"
            f"</body></html>")
    path = out / "eha_interim.html"
    path.write_text(page)
    return path
