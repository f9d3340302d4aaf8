"""Section 'robustness': which Table 2 cells and rankings survive the scenario assumptions
(:mod:`eha_analysis.analysis.robustness`; ``ctx.robustness()``, shared with the findings)."""

from __future__ import annotations

from eha_analysis.analysis.table2 import FACTOR, KEYS
from eha_analysis.figures.robustness import plot_tornado
from eha_analysis.infra.units import fmt, fmt_quantity
from eha_analysis.report.blocks import Column, Figure, Table, Text
from eha_analysis.report.context import section
from eha_analysis.report.sections.common import quick_note, svg_stem

_METRIC = {"e_max_m": r"$\|e\|_{\max}$", "e_1_m_s": r"$\|e\|_{1}$", "e_s_m": r"$\|e\|_{s}$",
           "e_F_m": "$e_{F}$"}


def _value(a, v) -> str:
    """One level of an assumption in its display unit (a scale factor as a plain number)."""
    return fmt_quantity(v, a.unit, 3) if a.unit != "-" else fmt(v, 3)


def _levels(a) -> str:
    return ", ".join(_value(a, v) for v in a.levels)


def _label(cid) -> str:
    if cid == "figure5.shock":
        return ("Figure 5: C2's pump speed is still off its unshocked run after the shock "
                "when C1-high's has settled (our test of it: at least 2×)")
    parts = cid.split(".")
    if parts[0] == "table2":
        return f"{parts[1]} {_METRIC[parts[2]]}"
    if parts[1] == "C1_high_best":
        return f"C1-high has the smallest {_METRIC[parts[2]]}"
    return r"C4 has the largest $\|e\|_{\max}$"


@section("robustness", "Which conclusions survive the unknowns: the scenario assumptions")
def build_robustness(ctx):
    st = ctx.robustness()
    ctx.save_json("robustness", st.to_dict())
    n = st.counts()
    blocks = quick_note(ctx, "the conclusions")
    blocks.append(Text(
        f"The paper describes its trajectory without giving it, does not size its shock, does "
        f"not say where its disturbances enter, does not give the pump displacement, and reads "
        f"its load's onset from $(t - 1)$ shifts. Each is an assumption of ours. The study runs "
        f"all five controllers at every level below, one assumption at a time with the others "
        f"at our values ({st.runs} runs"
        + (f", and C1-high and C2 again to the end of the shock's window" if st.figure5 else "")
        + f"), and marks each Table 2 cell (within "
        f"{FACTOR:g}× of the paper's value, below or above it), each ranking claim and Figure "
        f"5's claim (true or false) **robust** if no level changes it, else **depends on** the "
        f"assumptions that do. **{n['robust']} of {n['robust'] + n['depends']} conclusions "
        f"are robust, {n['depends']} depend on an assumption.**"))
    blocks.append(Table(
        "robustness_assumptions", "The assumptions, our value, the levels tried and why that "
        "range.", [Column("assumption"), Column("ours", align="right"),
                   Column("levels tried", align="right"), Column("why this range")],
        [[a.label, _value(a, a.nominal), _levels(a), a.why] for a in st.assumptions]))
    labels = {a.key: a.label for a in st.assumptions}
    by_key = {a.key: a for a in st.assumptions}
    rows = []
    for cid, c in st.conclusions.items():
        nominal = c["nominal"]
        shown = nominal if isinstance(nominal, str) else ("true" if nominal else
                                                          "false" if nominal is False else "–")
        detail = "; ".join(
            f"{labels[k]} at " + ", ".join(_value(by_key[k], v) for v in d["values"])
            + (f" ({', '.join(d['sides'])})" if "sides" in d else "")
            for k, d in c["depends_on"].items())
        rows.append([_label(cid), shown, st.conclusion(cid), detail or "–"])
    blocks.append(Table(
        "robustness_conclusions", f"Each Table 2 cell (where ours lies against the paper's "
        f"value at our assumptions) and each ranking claim (true or false at our assumptions), "
        f"with the assumptions and levels that change it (the sides reached). Robustness "
        f"is of the side (below, within or above {FACTOR:g}× of the paper's value; true or "
        f"false), not of the claim's verdict: a cell can be robust and still inconclusive "
        f"or open.",
        [Column("conclusion"), Column("at our assumptions"), Column("verdict"),
         Column("changed by (levels; sides reached)")], rows))
    blocks.append(Figure(svg_stem(plot_tornado(st, ctx.results)),
                         f"Tornado of Table 2 over the assumptions: per cell, the range of "
                         f"$\\log_{{10}}$(ours / paper) over each assumption's levels (one "
                         f"order for all panels, the widest swing over all cells first), the "
                         f"{FACTOR:g}× band green, ours at our assumptions black. The cells of "
                         f"{', '.join(_METRIC[k] for k in KEYS)} per controller."))
    return blocks
