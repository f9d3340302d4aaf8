"""Section 'assumptions': one table of every place we differ from or add to the paper
(:func:`eha_analysis.report.assumptions.deviations`: each reason read from where the code makes
the choice).
"""

from __future__ import annotations

import dataclasses

from eha_analysis.report import assumptions
from eha_analysis.report.blocks import Column, Table, Text
from eha_analysis.report.context import section

#: How the table names each kind of deviation.
KINDS = {"typo": "typo corrected", "value": "value not given", "model": "plant model",
         "scenario": "scenario", "control": "controllers", "depth": "depth study"}


@section("assumptions", "Deviations from the paper and assumptions")
def build_assumptions(ctx):
    rows = assumptions.deviations(ctx.cfg)
    ctx.save_json("assumptions", [dataclasses.asdict(d) for d in rows])
    counts = {k: sum(d.kind == k for d in rows) for k in KINDS}
    return [
        Text("Every place this report differs from or adds to the paper, in one table: "
             + ", ".join(f"{n} {KINDS[k]}" for k, n in counts.items() if n)
             + ". Each row gives our value or choice, what the paper prints, the reason and "
               "the sections that use it; each is the choice the simulations make. "
               f"\"{assumptions.EVERY_RUN.capitalize()}\" in the last column: every "
               "section that simulates the closed loop ("
             + ", ".join(f"[{assumptions.SECTION_NAMES[s]}](#sec-{s})" for s in assumptions.RUNS)
             + ")."),
        Table("deviations", "Deviations from the paper and assumptions: kind, what, ours, "
              "what the paper prints, why, and where the report uses it.",
              [Column("kind"), Column("what"), Column("ours"), Column("the paper"),
               Column("why"), Column("used in")],
              [[KINDS[d.kind], d.topic, d.ours, d.paper, d.reason,
                assumptions.used_in_text(d.used_in)] for d in rows]),
    ]
