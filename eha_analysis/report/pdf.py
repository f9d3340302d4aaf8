"""PDF renderer through Typst (the ``typst`` package from PyPI, no system TeX).

The document is written as Typst markup (``eha_report.typ``, kept beside the
PDF) and compiled in-process. Headings and equations are numbered by Typst,
figures are the SVG files of ``results/`` (vector), tables are real tables
(their text can be searched and copied), pages carry "n / N" numbers.

Text goes into Typst as string literals (``#"..."``), so no character of a
parameter name or error message can be taken for Typst markup; math goes
through :func:`~.latex.to_typst`. Matplotlib writes SVG text as text
(``svg.fonttype = none``, DejaVu Sans); Typst is given matplotlib's own font
directory so it finds that font.
"""

from __future__ import annotations

import re

from pathlib import Path

from eha_analysis.report.blocks import (
    Equation,
    Figure,
    Items,
    Pre,
    Section,
    Table,
    Text,
    cell_align,
    cell_text,
    column_unit,
    inline_tokens,
    shown,
    svg_size_pt,
)
from eha_analysis.report.latex import to_typst

PREAMBLE = r"""
#set document(title: TITLE)
#set page(paper: "a4", margin: (x: 1.8cm, y: 2cm), numbering: "1 / 1", number-align: center)
#set text(font: ("Libertinus Serif", "New Computer Modern"), size: 10pt, lang: "en")
#set par(justify: true)
#set heading(numbering: "1.1")
// figures, tables and equations numbered by section ("Table 2.1", "(12.3)"), so that none can
// be taken for one of the paper's ("Table 2", "eq. (6)")
#show heading.where(level: 1): it => {
  counter(figure.where(kind: image)).update(0)
  counter(figure.where(kind: table)).update(0)
  counter(math.equation).update(0)
  it
}
#set figure(numbering: n => numbering("1.1", counter(heading).get().first(), n))
#set figure.caption(separator: [. ])
#set math.equation(numbering: n => numbering("(1.1)", counter(heading).get().first(), n))
#show math.equation.where(block: true): set text(size: 9pt)
#show raw: set text(font: "DejaVu Sans Mono", size: 0.85em)
#show figure.where(kind: table): set figure.caption(position: top)
#show figure.where(kind: table): set block(breakable: true)
#show figure: set block(spacing: 1.4em)
// Layout by rule (the report's layout test checks the built PDF):
// - tables are set in the flow, in the order of their numbers: one that fits on a page is
//   never broken (it moves to the next page whole); one taller than a page is set after the
//   pending figures (place.flush) and breaks with its header repeated;
// - figures float to the top of a page (so no page is left mostly blank before a figure that
//   does not fit); those after a table taller than a page, in its section, are set in the
//   flow, so that no figure splits it;
// - every table and figure, every section heading and the end of every section's text leave
//   a marker (metadata labelled <layout>: kind, id, page, y) for that test.
#let layout-mark(kind, id, extra: (:)) = context [#metadata((kind: kind, id: id,
  page: here().page(), y: here().position().y.pt(), ..extra)) <layout>]
#let long-table = state("long-table", false)
#let body-height = 297mm - 4cm
// a table "fits" when it and its caption fit in the text height (layout.FITS_PT)
#let report-table(body, cap, lbl, id) = layout(size => {
  let h = measure(body, width: size.width).height
  let fits = h < body-height - 40pt
  if not fits { long-table.update(true) }
  let inner = [#layout-mark("table-start", id, extra: (height: h.pt()))#body#layout-mark(
    "table-end", id)]
  if not fits { place.flush() }
  block(breakable: not fits, width: 100%)[#figure(inner, caption: cap, kind: table) #label(lbl)]
})
#let report-figure(body, cap, lbl, id) = context {
  let fig = figure([#layout-mark("figure", id)#body], caption: cap,
                   placement: if long-table.get() { none } else { top })
  if long-table.get() {
    block(breakable: false, width: 100%)[#fig #label(lbl)]
  } else [#fig #label(lbl)]
}
#set table(stroke: (x, y) => if y == 0 { (bottom: 0.7pt) } else { (bottom: 0.3pt + luma(200)) },
           inset: (x: 4pt, y: 3pt))
#show table: set text(size: 7.5pt)
#show table: set par(justify: false)
// a row is never split across a page break (a long table breaks between rows)
#set table.cell(breakable: false)
"""


#: The labels the document being rendered defines (links to others are left as text).
_LABELS: set | None = None


def labels(sections) -> set:
    """The anchors a list of sections defines: ``sec-``, ``tab-``, ``fig-`` and ``eq-``."""
    out = set()
    for s in sections:
        out.add(f"sec-{s.id}")
        for b in s.blocks:
            if isinstance(b, Table):
                out.add(f"tab-{b.id}")
            elif isinstance(b, Figure):
                out.add(f"fig-{b.stem}")
            elif isinstance(b, Equation) and b.label:
                out.add(f"eq-{b.label}")
    return out


def string(text: str) -> str:
    """A Typst string literal."""
    text = str(text).replace("\\", "\\\\").replace('"', '\\"')
    text = text.replace("\n", "\\n").replace("\r", "").replace("\t", " ")
    return f'"{text}"'


def inline(text: str) -> str:
    """The report's inline markup as Typst markup."""
    out = []
    for kind, val in inline_tokens(str(text)):
        if kind == "text":
            out.append("#" + string(val))
        elif kind == "math":
            out.append(f"${to_typst(val)}$")
        elif kind == "code":
            out.append(f"#raw({string(val)})")
        elif kind == "link":
            label, anchor = val
            if _LABELS is None or anchor in _LABELS:
                out.append(f"#link(<{anchor}>)[#{string(label)}]")
            else:  # a section not in this document: the words without the link
                out.append(f"#{string(label)}")
        else:
            out.append(f"#strong[{inline(val)}]")
    return "".join(out)


def _content(text):
    return "[" + inline(text) + "]"


def _table(t: Table) -> str:
    first = t.rows[0] if t.rows else [None] * len(t.columns)
    aligns = ", ".join(cell_align(v, c) for c, v in zip(t.columns, first))
    head = []
    for c in t.columns:
        unit = f" #linebreak() #{string('[' + column_unit(c) + ']')}" if column_unit(c) else ""
        head.append(f"[#strong[{inline(c.name)}]{unit}]")
    cells = []
    for r in t.rows:
        cells += [_content(cell_text(v, c)) for c, v in zip(t.columns, r)]
    body = ",\n    ".join(cells)
    widths = _column_widths(t)
    note = (f"\n  #block(width: 100%, above: 0.6em)[#set align(left)\n#set text(size: 8pt)\n"
            f"{inline(t.note)}]" if t.note else "")
    return (f"#report-table([\n  #table(columns: {widths}, align: ({aligns},),\n    table.header("
            f"{', '.join(head)}),\n    {body}\n  ){note}\n], {_content(t.caption)}, "
            f"\"tab-{t.id}\", {string(t.id)})\n")


#: A column whose longest cell has more characters than this is text: it shares the width
#: left by the others in proportion to its cells' mean length (:func:`_column_widths`).
TEXT_COLUMN_CHARS = 40
#: Width of a character of the tables' 7.5 pt text [pt] (a bold or digit-heavy cell's, a
#: little more than the mean), and a cell's horizontal padding [pt].
CHAR_PT, CELL_PAD_PT = 3.6, 8.0
#: The widths are shared only in a table with a column of paragraphs (cells of this many
#: characters on average); others are content-sized.
PROSE_MEAN_CHARS = 150
#: A short column of a table with text columns wraps at this many characters (or its longest
#: word).
SHORT_CHARS = 18


def _plain(text: str) -> str:
    """A cell's markup as about the characters it shows (a formula by half its source)."""
    text = re.sub(r"\$([^$]*)\$", lambda m: "x" * (len(m.group(1)) // 2), text)
    return re.sub(r"\*\*|\[([^\]]*)\]\([^)]*\)", lambda m: m.group(1) or "", text)


def _column_widths(t: Table) -> str:
    """Typst column widths. A table of short cells: every column sized by its content. One
    with text columns (a cell longer than :data:`TEXT_COLUMN_CHARS`): each short column as wide
    as its longest cell, the text columns sharing the rest by their cells' mean length (each
    at least as wide as its longest word), so that a column of sentences is not squeezed into
    a narrow strip beside short ones; if the short ones leave too little, content-sized."""
    ncol = len(t.columns)
    cells = [[_plain(cell_text(r[j], c)) for r in t.rows] for j, c in enumerate(t.columns)]
    longest = [max((len(x) for x in col), default=0) for col in cells]
    if not t.rows or max(longest) <= TEXT_COLUMN_CHARS:
        return str(ncol)
    word = [max([len(w) for x in col + [_plain(c.name)] for w in x.split()] or [1])
            for col, c in zip(cells, t.columns)]
    text = [j for j in range(ncol) if longest[j] > TEXT_COLUMN_CHARS]
    if max(sum(len(x) for x in cells[j]) / len(cells[j]) for j in text) < PROSE_MEAN_CHARS:
        return str(ncol)  # no column of paragraphs: content-sized
    # a short column wraps to a few lines of at least SHORT_CHARS characters
    short = {j: max(min(longest[j], SHORT_CHARS), word[j]) * CHAR_PT + CELL_PAD_PT
             for j in range(ncol) if j not in text}
    # a text column's share of what the short ones leave, by its mean length; one whose share
    # is below its longest word gets that width and the others share the rest again
    least = {j: word[j] * CHAR_PT + CELL_PAD_PT for j in text}
    mean = {j: max(sum(len(x) for x in cells[j]) / len(cells[j]), 1.0) for j in text}
    fixed = dict(short)
    while True:
        free = [j for j in text if j not in fixed]
        rest = TEXT_WIDTH_PT - sum(fixed.values())
        if not free or rest <= 0:
            return str(ncol)
        share = {j: rest * mean[j] / sum(mean[k] for k in free) for j in free}
        low = [j for j in free if share[j] < least[j]]
        if not low:
            break
        fixed.update({j: least[j] for j in low})
    return "(" + ", ".join(f"{fixed[j]:.1f}pt" if j in fixed else f"{mean[j]:.0f}fr"
                           for j in range(ncol)) + ")"


#: The PDF's text width [pt]: A4 (595.3 pt) less two 1.8 cm margins.
TEXT_WIDTH_PT = 595.28 - 2 * 1.8 / 2.54 * 72


def _block(b, results_rel: str, results_dir=None) -> str:
    if isinstance(b, Text):
        return inline(b.text) + "\n"
    if isinstance(b, Items):
        return "".join(f"- {inline(i)}\n" for i in b.items)
    if isinstance(b, Equation):
        label = f" <eq-{b.label}>" if b.label else ""
        eq = f"$ {to_typst(b.latex)} ${label}\n"
        if not b.note:
            return eq
        return (f"#block(breakable: false, width: 100%)[\n{eq}#v(-0.8em)\n"
                f"#align(right, text(size: 7pt, fill: luma(100))[{inline(b.note)}])\n]\n")
    if isinstance(b, Table):
        return _table(b)
    if isinstance(b, Figure):
        path = f"{results_rel}/{b.stem}.svg"
        svg = Path(results_dir) / f"{b.stem}.svg" if results_dir else None
        size = svg_size_pt(svg.read_text()) if svg is not None and svg.exists() else None
        # its own size (the figure style makes it the text width), at most ``width`` of it
        width = (f"{min(size[0], b.width * TEXT_WIDTH_PT):.1f}pt" if size
                 else f"{100 * b.width:g}%")
        # floating (the layout rules of the preamble's report-figure)
        return (f"#report-figure(image({string(path)}, width: {width}), "
                f"{_content(b.full_caption)}, \"fig-{b.stem}\", {string(b.stem)})\n")
    if isinstance(b, Pre):
        return f"#block(fill: luma(245), inset: 6pt, width: 100%)[#raw({string(b.text)})]\n"
    raise TypeError(f"unknown block {type(b).__name__}")


def _section(s: Section, results_rel: str, results_dir=None) -> str:
    # floating figures of the previous section are placed before this heading
    parts = ["#place.flush()\n#long-table.update(false)\n",
             f"#layout-mark(\"section\", {string(s.id)})\n= {inline(s.title)} <sec-{s.id}>\n"]
    if s.status == "failed":
        parts.append(f"#block(fill: rgb(\"#fff1f0\"), stroke: rgb(\"#e8a6a1\"), inset: 8pt, "
                     f"width: 100%)[#strong[This section failed.] The error:\n\n"
                     f"#raw({string(s.error)}, block: true)]\n")
    parts += [_block(b, results_rel, results_dir) for b in s.blocks]
    # where the section's text ends (its floating figures may follow on the next pages)
    # (in a block of its own: a bare marker would be placed with the content after it)
    parts.append(f"#block(above: 0pt, below: 0pt)[#layout-mark(\"section-end\", "
                 f"{string(s.id)})]\n")
    return "\n".join(parts)


def source(sections: list[Section], title: str, subtitle: str, results_rel="results",
           results_dir=None) -> str:
    """The Typst document; ``results_dir`` (the figures' folder) sizes the figures."""
    global _LABELS
    sections = shown(sections)
    _LABELS = labels(sections)
    try:
        return _source(sections, title, subtitle, results_rel, results_dir)
    finally:
        _LABELS = None


def _source(sections, title, subtitle, results_rel, results_dir) -> str:
    head = PREAMBLE.replace("TITLE", string(title))
    front = (f"#align(center)[#text(size: 17pt, weight: \"bold\")[#{string(title)}]\n\n"
             f"#text(size: 10pt)[{inline(subtitle)}]]\n\n"
             f"#block[#set text(size: 8pt)\n#outline(depth: 1)]\n\n")
    return head + front + "\n".join(_section(s, results_rel, results_dir)
                                          for s in sections)


def compiler(typ_path: Path):
    """A ``typst.Compiler`` of the Typst file (fonts: Typst's own plus matplotlib's DejaVu):
    the PDF and the layout check (:func:`eha_analysis.report.layout.measure`) compile with
    one, so the second reuses the first's memoized layout (the pages as PNG: 0.4 s instead
    of 1.2 s after the PDF)."""
    import matplotlib
    import typst

    fonts = Path(matplotlib.get_data_path()) / "fonts" / "ttf"
    return typst.Compiler(str(typ_path), root=str(Path(typ_path).parent),
                          font_paths=[str(fonts)])


def compile_pdf(typ_path: Path, with_compiler=None) -> bytes:
    """Compile a Typst file to PDF bytes (:func:`compiler`, or ``with_compiler``)."""
    return (with_compiler or compiler(typ_path)).compile(format="pdf")