"""Section 'figures': the paper's Figures 3-8, replicated from the Table 2 runs, and the
pressures against their limits.
"""

from __future__ import annotations

from eha_analysis.figures.paper import CAPTIONS, RUNS_SHOWN, write_figures
from eha_analysis.report.blocks import (
    Figure,
    Text,
)
from eha_analysis.report.context import section


def _order(stem):
    number, _ = CAPTIONS[stem]
    return (number is None, number or 0, stem)  # the replicas by the paper's number, then ours


def runs_text(stems, duration_s) -> str:
    """The paragraph saying which run each figure shows."""
    parts = []
    for stem in stems:
        number, _ = CAPTIONS[stem]
        name = f"Figure {number}" if number is not None else f"the {stem} figure"
        parts.append(f"{name}: {RUNS_SHOWN[stem]}")
    return ("The paper's Figures 3-8 replicated from the runs of Table 2 (the paper "
            f"scenario, {duration_s:g} s), and the pressures against their limits. Which run "
            "each figure shows: " + "; ".join(parts) + ". The paper does not say which run "
            "its Figures 6-8 show; its text discusses the proposed controller, so they show "
            "C1-high. The scenario's load and mismatch terms are drawn in the model section.")


@section("figures", "Figures 3-8 of the paper, replicated")
def build_figures(ctx):
    runs = ctx.runs()
    stems = sorted(write_figures(runs, ctx.results), key=_order)
    main = runs.get("C1-high") or next(iter(runs.values()))
    blocks = [Text(runs_text(stems, float(main.time[-1])))]
    for stem in stems:
        number, caption = CAPTIONS[stem]
        blocks.append(Figure(stem, caption, replica_of=number))
    return blocks
