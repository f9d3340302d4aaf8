"""The report's document model: sections made of a few kinds of blocks.

A section builder (see :mod:`eha_analysis.report.sections`) returns a
:class:`Section`, or just a list of blocks. The renderers
(:mod:`~eha_analysis.report.html`, :mod:`~eha_analysis.report.pdf`) know
exactly these block types, and nothing else.

Inline markup inside :class:`Text`, :class:`Items`, captions and table cells
given as strings: ``$...$`` LaTeX math (the subset of
:mod:`eha_analysis.report.latex`), ```code```, ``**bold**``. Everything else
is literal text (no HTML, no Typst).

Numbers in tables are formatted by :func:`fmt_number` with the column's
significant digits, identically in HTML and PDF; the unformatted values go to
``results/<table id>.csv``.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field

#: Section states. "unavailable" (a study whose module does not exist yet, or
#: one not requested) is not a failure; "failed" makes the command exit non-zero.
STATUSES = ("ok", "failed", "unavailable")


@dataclass
class Text:
    """A paragraph with inline markup."""

    text: str


@dataclass
class Items:
    """A bulleted list; each item has inline markup."""

    items: list


@dataclass
class Equation:
    """A numbered display formula in LaTeX; ``label`` makes it referable as ``eq-<label>``."""

    latex: str
    label: str = ""
    note: str = ""  # shown beside the formula, e.g. "paper eq. (6)"


@dataclass
class Column:
    """A table column: header (inline markup), unit, significant digits of numbers."""

    name: str
    unit: str = ""
    digits: int = 4
    align: str = "auto"  # "left", "right" or "auto" (right for numbers)


@dataclass
class Table:
    """A captioned table; ``id`` names ``results/<id>.csv`` and the anchor ``tab-<id>``."""

    id: str
    caption: str
    columns: list
    rows: list
    note: str = ""

    def __post_init__(self):
        self.columns = [c if isinstance(c, Column) else Column(str(c)) for c in self.columns]
        for r in self.rows:
            if len(r) != len(self.columns):
                raise ValueError(f"table {self.id}: row {r!r} has {len(r)} cells, "
                                 f"{len(self.columns)} columns")


@dataclass
class Figure:
    """A figure written as ``results/<stem>.svg`` (vector, used by both outputs) and ``.png``."""

    stem: str
    caption: str
    width: float = 1.0  # fraction of the text width


@dataclass
class Pre:
    """Preformatted text (logs, tracebacks)."""

    text: str


@dataclass
class Section:
    """One report section. ``error`` holds the error text of a failed section."""

    id: str
    title: str
    blocks: list = field(default_factory=list)
    status: str = "ok"
    error: str = ""
    note: str = ""  # why a section is unavailable
    elapsed_s: float = 0.0

    def __post_init__(self):
        if self.status not in STATUSES:
            raise ValueError(f"section {self.id}: status {self.status!r} not in {STATUSES}")


# ----------------------------------------------------------------------------- cells
def fmt_number(v, digits: int = 4) -> str:
    """``v`` with ``digits`` significant digits; exponents as ``1.23e-5`` (no padding, no +)."""
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, int):
        return str(v)
    v = float(v)
    if math.isnan(v):
        return "–"
    if math.isinf(v):
        return "∞" if v > 0 else "−∞"
    s = f"{v:.{digits}g}"
    if "e" in s:
        mant, exp = s.split("e")
        s = f"{mant}e{int(exp)}"
    return s


def is_number(v) -> bool:
    """Whether a cell value is formatted as a number."""
    import numbers

    return isinstance(v, numbers.Real) and not isinstance(v, bool)


def cell_text(v, column: Column) -> str:
    """The inline-markup text of a cell."""
    if v is None:
        return "–"
    if is_number(v) or isinstance(v, bool):
        return fmt_number(v, column.digits)
    return str(v)


def cell_align(v, column: Column) -> str:
    if column.align != "auto":
        return column.align
    return "right" if is_number(v) else "left"


# ----------------------------------------------------------------------------- inline
_INLINE = re.compile(r"\$([^$]+)\$|`([^`]+)`|\*\*(.+?)\*\*")


def inline_tokens(text: str):
    """Split inline markup into ``(kind, text)`` with kind in text/math/code/bold."""
    out, pos = [], 0
    for m in _INLINE.finditer(text):
        if m.start() > pos:
            out.append(("text", text[pos:m.start()]))
        math_, code, bold = m.groups()
        if math_ is not None:
            out.append(("math", math_))
        elif code is not None:
            out.append(("code", code))
        else:
            out.append(("bold", bold))
        pos = m.end()
    if pos < len(text):
        out.append(("text", text[pos:]))
    return out


def slug(text: str) -> str:
    """An anchor-safe id."""
    return re.sub(r"[^A-Za-z0-9_-]+", "-", text).strip("-").lower() or "x"
