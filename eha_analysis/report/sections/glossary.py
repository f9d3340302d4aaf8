"""Section 'glossary': the units the report writes each kind of quantity in, every symbol with
its meaning and unit, and every acronym and term of art (:mod:`eha_analysis.report.notation`;
the report lint checks that each one the report uses is here)."""

from __future__ import annotations

from eha_analysis.infra.units import RULES
from eha_analysis.report import notation
from eha_analysis.report.blocks import Column, Table, Text
from eha_analysis.report.context import section


@section("glossary", "Notation, units and terms")
def build_glossary(ctx):
    blocks = [Text(f"**Units.** One unit for each kind of quantity in the text, the tables and "
                   f"the figures: {'; '.join(RULES.values())}. The results files beside the "
                   f"report are in SI units.")]
    for i, (group, rows) in enumerate(notation.SYMBOLS.items()):
        blocks.append(Table(f"glossary_symbols_{i + 1}", f"Symbols of {group}: meaning and the "
                            f"unit the report gives them in.",
                            [Column("symbol"), Column("meaning"), Column("unit")],
                            [[f"${sym}$", meaning, unit] for sym, meaning, unit in rows]))
    blocks.append(Table("glossary_terms", "Acronyms, controller names and terms.",
                        [Column("term"), Column("meaning")], [list(t) for t in notation.TERMS]))
    return blocks
