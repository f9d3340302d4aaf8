"""Calibration: the text output (values with the digits their intervals support)."""

from __future__ import annotations

import math

from eha_analysis.analysis.calibration.series import SERIES_SIGNALS


def _g(v, digits=4) -> str:
    return "n/a" if v is None else f"{v:.{digits}g}"


def _digits(value, ci, least=3) -> int:
    """Significant digits that tell the value and the interval's ends apart."""
    if not ci:
        return least
    width = min(abs(value - ci[0]), abs(ci[1] - value))
    if width <= 0 or value == 0:
        return least
    return int(min(12, max(least, math.ceil(math.log10(abs(value) / width)) + 2)))


def format_value(value, ci=None, least=3) -> tuple:
    """(value, "[lo, hi]" or None) with as many digits as the interval needs."""
    d = _digits(value, ci, least)
    return f"{value:.{d}g}", (f"[{ci[0]:.{d}g}, {ci[1]:.{d}g}]" if ci else None)


def format_text(cal) -> str:
    """The CLI's text of ``cal`` (a :class:`~eha_analysis.analysis.calibration.solve.
    Calibration`: not imported here, since solve imports this module's
    :func:`format_value`): verdict, target, parameters with intervals, residuals,
    correlation, cost, evaluations, wall time."""
    d = cal.to_dict()
    lines = [d["verdict"], f"target: {d['target']['description']}"]
    if cal.problem.target.kind == "data":
        t = cal.problem.target
        lines.append("scales: " + ", ".join(
            f"{s} {t.scale[s]:.4g} {SERIES_SIGNALS[s]} ({t.scale_source[s]})" for s in t.signals))
    lines.append(f"parameters ({len(d['parameters'])}; log10 space where both bounds are > 0, "
                 "else linear):")
    w = max(9, *(len(p["name"]) for p in d["parameters"]))
    lines.append(f"  {'name':<{w}} {'unit':<11} {'space':<6} {'bounds':<21} {'start':>11} "
                 f"{'fitted':>11}  95 % interval")
    for p in d["parameters"]:
        v, iv = format_value(p["value"], p["ci95"], least=5)
        b = f"[{p['bounds'][0]:.3g}, {p['bounds'][1]:.3g}]"
        lines.append(f"  {p['name']:<{w}} {p['unit']:<11} {p['space']:<6} {b:<21} "
                     f"{p['start']:>11.4g} {v:>11}  {iv or 'not available'}")
        if p["start_clipped"]:
            lines.append(f"    start clipped into the bounds: the parameter set has "
                         f"{p['initial']:.4g}")
        if p["ci95_note"] and p["ci95_note"] != cal.stats["note"]:
            lines.append(f"    interval: {p['ci95_note']}")
    if cal.stats["note"]:
        lines.append(f"  95 % intervals not available: {cal.stats['note']}")
    lines.append("residuals:" if cal.problem.target.kind == "table2" else
                 "residuals per signal (reference = the scale; start, fitted = RMS of sim - "
                 "meas; residual = fitted / scale):")
    tw = max(6, *(len(r["target"]) for r in d["residuals"]))
    lines.append(f"  {'target':<{tw}} {'unit':<6} {'reference':>11} {'start':>11} "
                 f"{'fitted':>11} {'weight':>8} {'residual':>10}")
    for r in d["residuals"]:
        lines.append(f"  {r['target']:<{tw}} {r['unit']:<6} {r['reference']:>11.4g} "
                     f"{r['start']:>11.4g} {r['fitted']:>11.4g} {r['weight']:>8.3g} "
                     f"{r['residual']:>+10.4f}")
    c = d["correlation"]
    if c["matrix"] is None and len(c["names"]) > 1:
        lines.append("correlation: not available (J^T J is singular, above)")
    elif c["matrix"] is not None and len(c["names"]) > 1:
        lines.append("correlation of the fitted parameters (fitted coordinates):")
        nw = max(len(n) for n in c["names"]) + 5
        lines.append(f"  {'':<{nw}} " + " ".join(f"{f'[{i + 1}]':>7}"
                                                  for i in range(len(c["names"]))))
        for i, (n, row) in enumerate(zip(c["names"], c["matrix"])):
            lines.append(f"  {f'[{i + 1}] {n}':<{nw}} " + " ".join(f"{v:>+7.3f}" for v in row))
    lines.append(f"cost (0.5 sum r^2): {d['cost_start']:.4g} -> {d['cost']:.4g}; m = {d['m']} "
                 f"residuals, n = {d['n']}, s^2 = {_g(d['s2'])}")
    lines.append(f"{d['evaluations']} runs ({d['nfev']} optimizer evaluations, {d['njev']} "
                 f"Jacobians of {d['n']} column(s)), {d['wall_s']:.1f} s wall; optimizer: "
                 f"{d['optimizer_message']}")
    return "\n".join(lines)
