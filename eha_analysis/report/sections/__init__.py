"""The report's sections, one module per section, in :data:`ORDER`.

A section module defines ``build(ctx) -> Section | list of blocks`` registered
with :func:`eha_analysis.report.context.section` (id and title); it receives the
:class:`~eha_analysis.report.context.Context` and returns blocks
(:mod:`eha_analysis.report.blocks`). Every table is also written to
``results/<table id>.csv`` by the builder; further numbers go through
``ctx.save_json``. Raising an exception marks the section as failed (the build
goes on and the command exits non-zero); raising
:class:`~eha_analysis.report.context.Unavailable` marks it as not available.
To add a section: write its module here and put its id into :data:`ORDER`.
"""

from eha_analysis.report.context import SECTIONS
from eha_analysis.report.sections import (  # noqa: F401
    adrc,
    assumptions,
    depth,
    figures,
    findings,
    glossary,
    linear,
    model,
    montecarlo,
    notebooks,
    observer_poles,
    provenance,
    robustness,
    sensitivity,
    table2,
    theorems,
)

#: The order of the sections in the report: the findings first, provenance last. Both are
#: built after the others (they read their results and build times; builder.py).
ORDER = ("findings", "table2", "robustness", "theorems", "figures", "adrc", "linear",
         "observer_poles",
         "sensitivity", "depth", "montecarlo", "model", "assumptions", "notebooks", "glossary",
         "provenance")

_by_id = {s.id: s for s in SECTIONS}
if set(_by_id) != set(ORDER):  # pragma: no cover - a module or an id missing
    raise ImportError(f"report sections {sorted(_by_id)} do not match ORDER {sorted(ORDER)}")
SECTIONS[:] = [_by_id[i] for i in ORDER]
