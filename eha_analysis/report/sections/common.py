"""Helpers shared by several sections: number formatting for texts and the fast runner.
"""

from __future__ import annotations

import re

from eha_analysis.report.blocks import (
    Text,
    fmt_number,
)
from eha_analysis.simulation.run import simulator

#: eps1 values of the closed-loop tracking tradeoff [s] (as ``observer-poles --tracking``).
EPS_VALUES = (0.004, 0.005, 0.0075, 0.01, 0.02)


def quick_note(ctx, what="these values") -> list:
    """The note of a ``--quick`` build (one Text: its runs are short), none for a full build."""
    if not ctx.quick:
        return []
    return [Text(f"**Quick build:** {ctx.duration:g} s runs, so {what} are not comparable "
                 f"with the paper's 30 s runs.")]


def fast_runner():
    """The compiled engine for the studies' closed-loop runs (same results as the reference)."""

    return simulator("fast")


def complex_text(v, digits=4) -> str:
    """A real or complex number as plain text (ASCII signs, so it may stand in math too)."""
    v = complex(v)
    if abs(v.imag) <= 1e-12 * max(1.0, abs(v)):
        return fmt_number(v.real, digits)
    sign = "+" if v.imag > 0 else "-"
    return f"{fmt_number(v.real, digits)} {sign} {fmt_number(abs(v.imag), digits)}j"


def complex_list(values, digits=4) -> str:
    """Complex values, conjugate pairs written once with ±."""
    out, skip = [], set()
    vals = [complex(v) for v in values]
    for i, v in enumerate(vals):
        if i in skip:
            continue
        if abs(v.imag) > 1e-12 * max(1.0, abs(v)):
            j = next((k for k in range(i + 1, len(vals)) if k not in skip
                      and abs(vals[k] - v.conjugate()) <= 1e-9 * abs(v)), None)
            if j is not None:
                skip.add(j)
                out.append(f"{fmt_number(v.real, digits)} ± "
                           f"{fmt_number(abs(v.imag), digits)}j")
                continue
        out.append(complex_text(v, digits))
    return ", ".join(out) if out else "none"


def number_or_none(v):
    """None for a missing value (shown as '–')."""
    return None if v is None else float(v)


def range_text(values, digits=4) -> str:
    """'a to b' of the values, or 'a' when they are all equal at the shown digits."""
    lo, hi = fmt_number(min(values), digits), fmt_number(max(values), digits)
    return lo if lo == hi else f"{lo} to {hi}"


def number_text(v, digits=4) -> str:
    """A number in text, formatted like the table cells."""
    return fmt_number(v, digits)


def percent_text(frac, digits=3) -> str:
    return fmt_number(100.0 * frac, digits) + " %"


def nan_for_none(v):
    return float("nan") if v is None else v


def svg_stem(paths) -> str:
    """The stem of the SVG among a study plot function's written paths."""
    svg = [p for p in paths if str(p).endswith(".svg")]
    return re.sub(r"\.svg$", "", str(svg[0]).replace("\\", "/").rsplit("/", 1)[-1])
