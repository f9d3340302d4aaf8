"""The report's document model: sections made of a few kinds of blocks.

A section builder (see :mod:`eha_analysis.report.sections`) returns a
:class:`Section`, or just a list of blocks. The renderers
(:mod:`~eha_analysis.report.html`, :mod:`~eha_analysis.report.pdf`) know
exactly these block types, and nothing else.

Inline markup inside :class:`Text`, :class:`Items`, captions and table cells
given as strings: ``$...$`` LaTeX math (the subset of
:mod:`eha_analysis.report.latex`), ```code```, ``**bold**``, ``[text](#anchor)``
(a link inside the report). Everything else is literal text (no HTML, no Typst).

Numbers in tables are formatted by :func:`fmt_number` with the column's
significant digits, identically in HTML and PDF; the unformatted values go to
``results/<table id>.csv``.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field

from eha_analysis.infra import units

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
    trim: bool = False   # drop trailing zeros (depths: 0, 50, 436.4, 11000)
    # each cell in its own display unit by the report's rules (0.819 ms, 2.31 s; values in
    # the SI ``unit``), the header without one: a column whose values span the rule's limit
    per_cell: bool = False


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
    """A figure written as ``results/<stem>.svg`` (vector, used by both outputs).

    Both outputs show it at its own size (the figure style makes it the PDF's text width,
    :data:`eha_analysis.infra.plotting.WIDTH`), at most ``width`` of the text width. The
    report numbers its figures by section ("Figure 5.2"), so that none can be taken for one
    of the paper's ("Figure 3"); a replica of one of the paper's figures gives
    ``replica_of`` (the paper's number), and its caption starts "The paper's Figure N,
    replicated."
    """

    stem: str
    caption: str
    width: float = 1.0  # largest fraction of the text width
    replica_of: int | None = None

    @property
    def full_caption(self) -> str:
        """The caption (inline markup), led by "The paper's Figure N, replicated." for a
        replica."""
        if self.replica_of is not None:
            return f"**The paper's Figure {self.replica_of}, replicated.** {self.caption}"
        return self.caption


def svg_size_pt(svg: str) -> tuple[float, float] | None:
    """(width, height) [pt] of an SVG from its root's width/height attributes (pt or px)."""
    m = re.search(r"<svg\b[^>]*?\swidth=\"([\d.]+)(pt|px)?\"[^>]*?\sheight=\"([\d.]+)(pt|px)?\"",
                  svg)
    if not m:
        return None
    k = 0.75 if m.group(2) == "px" else 1.0
    return float(m.group(1)) * k, float(m.group(3)) * (0.75 if m.group(4) == "px" else 1.0)


@dataclass
class Pre:
    """Preformatted text (logs, tracebacks)."""

    text: str


#: What a section's checks conclude (kept in the build's status file); None: it checks nothing.
VERDICTS = ("holds", "fails", "explained", "open")
#: How each build status is shown on the console (the report shows no build status: it is
#: in the status file beside the report, :data:`eha_analysis.report.builder.STATUS_NAME`).
STATUS_LABELS = {"ok": "built", "failed": "failed", "unavailable": "not requested"}


@dataclass
class Section:
    """One report section. ``error`` holds the error text of a failed section.

    Two separate signals, both kept in the build's status file, not in the report's text:
    ``status`` says whether the section was built (``ok``: built, ``failed``,
    ``unavailable``: not requested, and then not shown), ``verdict`` what its checks
    concluded (:data:`VERDICTS`, or None for a section that checks no claim).
    """

    id: str
    title: str
    blocks: list = field(default_factory=list)
    status: str = "ok"
    error: str = ""
    note: str = ""  # why a section is unavailable
    elapsed_s: float = 0.0
    verdict: str | None = None

    def __post_init__(self):
        if self.status not in STATUSES:
            raise ValueError(f"section {self.id}: status {self.status!r} not in {STATUSES}")
        if self.verdict is not None and self.verdict not in VERDICTS:
            raise ValueError(f"section {self.id}: verdict {self.verdict!r} not in {VERDICTS}")


def shown(sections) -> list[Section]:
    """The sections a report shows: all but those not requested in this build (their status
    is in the build's status file)."""
    return [s for s in sections if s.status != "unavailable"]


# ----------------------------------------------------------------------------- cells
def fmt_number(v, digits: int = 4) -> str:
    """``v`` with ``digits`` significant digits, plain or in engineering notation
    (:func:`eha_analysis.infra.units.fmt`: ``0.00181``, ``700×10⁶``)."""
    return units.fmt(v, digits)


def column_unit(column: Column) -> str:
    """The unit a column is shown in: the display unit of its SI unit (mm for m, MPa for Pa;
    :data:`eha_analysis.infra.units.DISPLAY`), printed with superscripts."""
    return units.display(column.unit)[0] if column.unit and not column.per_cell else ""


def is_number(v) -> bool:
    """Whether a cell value is formatted as a number."""
    import numbers

    return isinstance(v, numbers.Real) and not isinstance(v, bool)


def cell_text(v, column: Column) -> str:
    """The inline-markup text of a cell; numbers in the column's display unit
    (:func:`column_unit`; the CSV keeps SI)."""
    if v is None:
        return "–"
    if isinstance(v, bool):
        return fmt_number(v)
    if is_number(v):
        if isinstance(v, int) and not column.unit:
            return str(v)
        if column.per_cell and column.unit:
            return units.fmt_quantity(float(v), column.unit, column.digits)
        return units.fmt(float(v) * units.display(column.unit)[1] if column.unit else v,
                         column.digits, trim=column.trim)
    return str(v)


def cell_align(v, column: Column) -> str:
    if column.align != "auto":
        return column.align
    return "right" if is_number(v) else "left"


# ----------------------------------------------------------------------------- inline
_PROGRAMMER_NUMBER = re.compile(r"(?<![\w.])(-?)(\d+(?:\.(\d+))?)[eE]([+-]?\d+)(?!\w|\.\w)")
_POWER = re.compile(r"(?<=[A-Za-z)²³])\^(?:\((-?\d+)\)|(-?\d+))")


def _number(m) -> str:
    mant = m.group(2)
    digits = len(mant.replace(".", "").lstrip("0")) or 1
    v = float(m.group(0))
    return units.fmt(v, max(digits, 1))


def normal_text(text: str) -> str:
    """Plain text in the report's one number format: ``7e8`` -> ``700×10⁶``, ``1.23e-05``
    -> ``12.3×10⁻⁶`` (the significant digits as written), ``m^3`` -> ``m³``."""
    text = _PROGRAMMER_NUMBER.sub(_number, text)
    return _POWER.sub(lambda m: (m.group(1) or m.group(2)).translate(_SUP), text)


_SUP = str.maketrans("-0123456789", "⁻⁰¹²³⁴⁵⁶⁷⁸⁹")

_INLINE = re.compile(r"\$([^$]+)\$|`([^`]+)`|\*\*(.+?)\*\*|\[([^\]]+)\]\(#([\w-]+)\)")


def inline_tokens(text: str):
    """Split inline markup into ``(kind, text)`` with kind in text/math/code/bold/link.

    A bold token's text is the raw markup inside ``**...**`` (it may hold math, code
    or links); the renderers split it again.

    A link ``[label](#anchor)`` goes to an anchor of the report (``sec-<id>``,
    ``tab-<id>``, ``fig-<stem>``, ``eq-<label>``); its token is
    ``("link", (label, anchor))``.
    """
    out, pos = [], 0
    for m in _INLINE.finditer(text):
        if m.start() > pos:
            out.append(("text", normal_text(text[pos:m.start()])))
        math_, code, bold, label, anchor = m.groups()
        if math_ is not None:
            out.append(("math", math_))
        elif code is not None:
            out.append(("code", code))
        elif bold is not None:
            out.append(("bold", bold))  # raw: the renderers parse its math and code
        else:
            out.append(("link", (label, anchor)))
        pos = m.end()
    if pos < len(text):
        out.append(("text", normal_text(text[pos:])))
    return out


def slug(text: str) -> str:
    """An anchor-safe id."""
    return re.sub(r"[^A-Za-z0-9_-]+", "-", text).strip("-").lower() or "x"
