"""Section 'findings': the executive summary, every claim the workbench checks with a verdict
(the paper's claims apart from the checks we add), and what a reader should take away. Shown
first, built last (it reads the other sections' results: Table 2's assessment, the theorem
checks, the loop study, the study of the scenario assumptions; nothing is computed twice)."""

from __future__ import annotations

from eha_analysis.analysis import claims as claims_mod
from eha_analysis.analysis.table2 import FACTOR, KEYS, NOISE_SEEDS
from eha_analysis.infra.units import fmt, fmt_quantity
from eha_analysis.report.blocks import Column, Items, Section, Table, Text
from eha_analysis.report.context import section
from eha_analysis.report.sections.common import quick_note

#: Where each topic's evidence is (the anchor of a section, a table or a figure).
_LABEL = {"tab-table2": "our Table 2", "tab-ranking": "the ranking table",
          "sec-theorems": "the theorems section", "fig-fig5_pump_speed": "the Figure 5 replica",
          "fig-fig6_observers": "the Figure 6 replica",
          "tab-linear_margins": "the loop-margins table"}


def _value(v, unit):
    """A claim's value as text in its display unit (one format: :mod:`eha_analysis.infra.units`)."""
    if isinstance(v, str) or v is None:
        return v if v is not None else "–"
    return fmt_quantity(v, unit)


def all_claims(ctx):
    """Every claim with its verdict and robustness, from the build's shared results."""
    t1, t2 = ctx.theorem_checks()
    return claims_mod.claims(ctx.cfg, ctx.assessment(), ctx.runs(), t1, t2, ctx.loops(),
                             ctx.robustness())


def _table(tid, caption, cl, paper):
    # numbers right-aligned; a text (a ranking) left, so that it wraps
    cols = [Column("claim" + (" (where)" if paper else "")), Column("ours")]
    if paper:
        cols.append(Column("paper prints"))
    # the criterion and its evidence in one wide column: six columns, not seven, so that a
    # row stays a few lines tall
    cols += [Column("verdict"), Column("robustness"),
             Column("how we decided (ours) and the evidence" if paper else
                    "criterion, threshold and why (ours), and the evidence")]
    rows = []
    for c in cl:
        r = [c.claim + (f" ({c.where})" if paper and c.where else ""), _value(c.ours, c.unit)]
        if paper:
            r.append(_value(c.paper, c.unit))
        r += [f"**{c.verdict}**", c.robustness or "–",
              f"{c.criterion}. " + (f"{c.note[:1].upper()}{c.note[1:]}; " if c.note else "")
              + f"[{_LABEL.get(c.evidence, c.evidence)}](#{c.evidence})"]
        rows.append(r)
    return Table(tid, caption, cols, rows)


def _glance(cl, a) -> Table:
    """Table 2's 15 cells as one small table: ratio, verdict and robustness per cell."""
    by = {c.id: c for c in cl}
    rows = []
    for r in a.rows:
        n = r["controller"]
        row = [n]
        for k in KEYS:
            c = by[f"table2.{n}.{k}"]
            row.append(f"{fmt(r['ratio'][k], 3)}× **{c.verdict}**; {c.robustness or '–'}")
        rows.append(row)
    return Table("findings_table2", f"The paper's Table 2 (its printed values), cell by cell: "
                 f"ours / paper, the verdict (within {FACTOR:g}×: holds) and its robustness "
                 f"over our assumptions ([Table 2](#tab-table2) has the values and the "
                 f"evidence).", [Column("controller")] + [Column(_LABELS[k]) for k in KEYS],
                 rows)


_LABELS = {"e_max_m": r"$\|e\|_{\max}$", "e_1_m_s": r"$\|e\|_{1}$", "e_s_m": r"$\|e\|_{s}$"}


@section("findings", "Findings: the paper's claims checked", last=True)
def build_findings(ctx):
    runs = ctx.runs()
    a = ctx.assessment()
    t1, t2 = ctx.theorem_checks()
    loops = ctx.loops()
    study = ctx.robustness()
    cl = all_claims(ctx)
    found = claims_mod.findings(ctx.cfg, a, runs, cl, t1, t2, loops, study)
    summary = claims_mod.summary(ctx.cfg, a, runs, cl, t1, study)
    head = claims_mod.headline(cl)
    ctx.save_json("findings", {"summary": summary, "headline": head,
                               "claims": [vars(c) for c in cl], "findings": found,
                               "counts": claims_mod.counts(cl),
                               "counts_by_kind": {k: claims_mod.counts(cl, k)
                                                  for k in claims_mod.KINDS},
                               "verdict_rules": claims_mod.__doc__})
    blocks = quick_note(ctx, "the verdicts below")
    paper = [c for c in cl if c.kind == "paper" and c.topic != "Table 2"]
    ours = [c for c in cl if c.kind == "ours"]
    blocks += [
        Text(summary),
        Text(f"**{head}** A claim holds when it is true of our model (a Table 2 cell within "
             f"{FACTOR:g}× of the paper's, a ranking at the nominal run and under every "
             f"perturbation (a one-sample time shift of the run either way, sensor noise with "
             f"seeds {NOISE_SEEDS[0]} and {NOISE_SEEDS[1]}, each cell moved by its spread), a "
             f"bound or a "
             f"stability statement that is true, a magnitude stated as \"about X\" within "
             f"{claims_mod.ABOUT:g}× of X). A statement (a ranking, a bound, stability) "
             f"that is false of our model fails. A number the paper prints that we do not "
             f"reproduce (a Table 2 cell off by more than {FACTOR:g}×, a magnitude \"about "
             f"X\" off by more than {claims_mod.ABOUT:g}×) is open, not failed: the data the "
             f"paper leaves out could move it. A claim is inconclusive when a perturbation "
             f"flips it, or when it orders values finer than a position sensor resolves "
             f"(below {fmt_quantity(claims_mod.RESOLUTION_M, 'm')}). A Table 2 cell "
             f"off the paper's is explained when one change of one assumption brings its whole row "
             f"within {FACTOR:g}×, partly explained when such a change fixes the cell but not "
             f"its row, open otherwise (a change fitted to a cell, a lead, never counts for "
             f"that cell). Factors, windows and thresholds are ours and stated "
             f"with each claim; \"paper prints\" holds only numbers the paper prints (each "
             f"checked against its quoted passage); robustness says whether a conclusion "
             f"survives each assumption of ours over its documented range ([the study]"
             f"(#sec-robustness)). Symbols and terms: [the glossary](#sec-glossary)."),
        # the claims table (nearly a page) first, on a page of its own, then the small table
        # of Table 2's cells beside the checks of ours: no page left mostly blank before a
        # table that moves whole to the next
        _table("findings", "The paper's claims beyond Table 2's cells (those are in the next "
               "table): where the paper makes them, our value, the number it prints (– where "
               "none), the verdict, its robustness, and how we decided (our criterion) with "
               "the evidence.", paper, True),
        _glance(cl, a),
        _table("findings_ours", "Checks this workbench adds: our value, the verdict, its "
               "robustness, the criterion with its threshold and why, and the evidence.",
               ours, False),
        Text("**In more detail:**"),
        Items(found),
    ]
    return Section("findings", "Findings: the paper's claims checked", blocks,
                   verdict=claims_mod.verdict_of([c for c in cl if c.kind == "paper"]))
