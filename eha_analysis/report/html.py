"""HTML renderer: one self-contained file.

Self-contained means: the figures are the SVG files themselves, inlined
(ids prefixed per figure so they cannot clash, the XML prolog, metadata and
namespace declarations removed: an HTML5 parser puts ``<svg>`` and
``<math>`` into their namespaces by itself); equations are MathML from
:func:`~.latex.to_mathml`, rendered by the browser without JavaScript; the
style sheet is inline and uses the reader's local fonts. The file contains no
``http://`` or ``https://`` string at all (:func:`render` checks it), so it
cannot reference any remote resource.
"""

from __future__ import annotations

import html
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
from eha_analysis.report.latex import to_mathml

CSS = """
:root { --fg: #1d232a; --muted: #5b6570; --line: #d5dae0; --accent: #1f5f9f; }
* { box-sizing: border-box; }
body { font-family: system-ui, -apple-system, "Segoe UI", Roboto, "DejaVu Sans", sans-serif;
  color: var(--fg); line-height: 1.5; margin: 0; background: #fff; }
main { max-width: 1100px; margin: 0 auto; padding: 1.5rem 2rem 4rem; }
h1 { font-size: 1.7rem; margin: .5rem 0 .2rem; }
h2 { font-size: 1.35rem; margin-top: 2.5rem; border-bottom: 2px solid var(--line);
  padding-bottom: .2rem; }
.subtitle { color: var(--muted); margin: 0 0 1rem; }
nav.toc { background: #f5f7f9; border: 1px solid var(--line); border-radius: 6px;
  padding: .6rem 1.2rem; }
nav.toc ol { margin: .3rem 0; padding-left: 1.4rem; }
nav.toc a { color: var(--accent); text-decoration: none; }
.failed-box { border: 1px solid #e8a6a1; background: #fff4f3; padding: .6rem 1rem;
  border-radius: 6px; }
pre { background: #f5f7f9; border: 1px solid var(--line); padding: .6rem; overflow-x: auto;
  font-size: .85rem; }
code { font-family: ui-monospace, "DejaVu Sans Mono", Menlo, Consolas, monospace;
  font-size: .88em; background: #f1f3f5; padding: 0 .2em; border-radius: 3px; }
.eq { display: flex; align-items: center; gap: 1rem; margin: .7rem 0; }
.eq .math { flex: 1 1 auto; min-width: 0; overflow-x: auto; overflow-y: hidden;
         padding: .15rem 0; text-align: center; }
.eq .eqno { flex: 0 0 3rem; text-align: right; }
.eq .note { flex: 0 0 9rem; color: var(--muted); font-size: .75rem; }
math { font-size: 1.08em; }
figure { margin: 1.2rem 0; }
figcaption { color: var(--muted); font-size: .9rem; margin: .3rem 0; }
figcaption b { color: var(--fg); }
.svg svg { width: 100%; height: auto; display: block; }
.tablewrap { overflow-x: auto; }
table { border-collapse: collapse; font-size: .82rem; margin: .3rem 0; max-width: 100%; }
th, td { border-bottom: 1px solid var(--line); padding: .22rem .4rem; vertical-align: top;
  overflow-wrap: break-word; hyphens: auto; }
th { background: #eef2f6; text-align: left; position: sticky; top: 0; font-weight: 600;
  overflow-wrap: normal; }
td.right, th.right { text-align: right; font-variant-numeric: tabular-nums; }
td.right { white-space: nowrap; }
tbody tr:nth-child(even) { background: #fafbfc; }
.unit { font-weight: normal; color: var(--muted); }
"""


# ----------------------------------------------------------------------------- inline
def esc(text: str) -> str:
    """HTML-escaped text; a URL in text is shown, but as ``&#58;//`` (never a reference)."""
    return html.escape(str(text)).replace("://", "&#58;//")


def inline(text: str) -> str:
    """The report's inline markup as HTML."""
    out = []
    for kind, val in inline_tokens(str(text)):
        if kind == "text":
            out.append(esc(val))
        elif kind == "math":
            out.append(to_mathml(val))
        elif kind == "code":
            out.append(f"<code>{esc(val)}</code>")
        elif kind == "link":
            label, anchor = val
            out.append(f'<a href="#{esc(anchor)}">{esc(label)}</a>')
        else:
            out.append(f"<strong>{inline(val)}</strong>")
    return "".join(out)


# ----------------------------------------------------------------------------- SVG
def inline_svg(svg: str, prefix: str) -> str:
    """An SVG file's text made fit to inline in HTML (see the module docstring)."""
    svg = re.sub(r"<\?xml.*?\?>", "", svg, flags=re.S)
    svg = re.sub(r"<!DOCTYPE.*?>", "", svg, flags=re.S)
    svg = re.sub(r"<metadata>.*?</metadata>", "", svg, flags=re.S)
    svg = re.sub(r'\s+xmlns(:\w+)?="[^"]*"', "", svg)
    svg = svg.replace("xlink:href=", "href=")
    ids = set(re.findall(r'\bid="([^"]+)"', svg))
    if ids:
        # every id, and every reference "#id" that ends at a quote or parenthesis, prefixed
        # (one pass each with a set lookup: an alternation of matplotlib's thousands of ids
        # took 75 ms per figure)
        svg = re.sub(r'\bid="([^"]+)"', lambda m: f'id="{prefix}-{m.group(1)}"', svg)
        svg = re.sub(r"#([^\s\"'()#]+)(?=[\"')])", lambda m: f"#{prefix}-{m.group(1)}"
                     if m.group(1) in ids and re.match(r".*\w$", m.group(1)) else m.group(0),
                     svg)
    # size comes from the viewBox and the page's CSS
    svg = re.sub(r'(<svg\b[^>]*?)\s+width="[^"]*"\s+height="[^"]*"', r"\1", svg, count=1)
    return svg.strip()


# ----------------------------------------------------------------------------- blocks
class _Numbers:
    """Equations, tables and figures are numbered by section ("Table 2.1", "(12.3)")."""

    def __init__(self):
        self.sec = self.eq = self.tab = self.fig = self.svg = 0

    def section(self):
        self.sec += 1
        self.eq = self.tab = self.fig = 0

    def label(self, n: int) -> str:
        return f"{self.sec}.{n}"


def _table(t: Table, n: str) -> str:
    head = []
    first = t.rows[0] if t.rows else [None] * len(t.columns)
    for c, v in zip(t.columns, first):
        unit = f' <span class="unit">[{html.escape(column_unit(c))}]</span>' if column_unit(c) else ""
        head.append(f'<th class="{cell_align(v, c)}">{inline(c.name)}{unit}</th>')
    body = []
    for r in t.rows:
        cells = "".join(f'<td class="{cell_align(v, c)}">{inline(cell_text(v, c))}</td>'
                        for c, v in zip(t.columns, r))
        body.append(f"<tr>{cells}</tr>")
    note = f"<p>{inline(t.note)}</p>" if t.note else ""
    return (f'<figure class="table" id="tab-{t.id}"><figcaption><b>Table {n}.</b> '
            f'{inline(t.caption)}</figcaption><div class="tablewrap"><table><thead><tr>'
            f'{"".join(head)}</tr></thead><tbody>{"".join(body)}</tbody></table></div>'
            f"{note}</figure>")


def _block(b, num: _Numbers, results: Path) -> str:
    if isinstance(b, Text):
        return f"<p>{inline(b.text)}</p>"
    if isinstance(b, Items):
        return "<ul>" + "".join(f"<li>{inline(i)}</li>" for i in b.items) + "</ul>"
    if isinstance(b, Equation):
        num.eq += 1
        anchor = f' id="eq-{b.label}"' if b.label else ""
        note = f'<div class="note">{inline(b.note)}</div>' if b.note else '<div class="note"></div>'
        return (f'<div class="eq"{anchor}><div class="math">{to_mathml(b.latex, display=True)}'
                f'</div><div class="eqno">({num.label(num.eq)})</div>{note}</div>')
    if isinstance(b, Table):
        num.tab += 1
        return _table(b, num.label(num.tab))
    if isinstance(b, Figure):
        num.fig += 1
        num.svg += 1
        raw = (results / f"{b.stem}.svg").read_text()
        size = svg_size_pt(raw)
        # its own size (1 pt = 4/3 CSS px), at most the fraction ``width`` of the column
        natural = f"width:{size[0] * 4 / 3:.0f}px;" if size else ""
        svg = inline_svg(raw, f"f{num.svg}")
        return (f'<figure id="fig-{b.stem}"><div class="svg" style="{natural}max-width:'
                f'{100 * b.width:g}%">{svg}</div><figcaption><b>Figure {num.label(num.fig)}.</b>'
                f" {inline(b.full_caption)}</figcaption></figure>")
    if isinstance(b, Pre):
        return f"<pre>{esc(b.text)}</pre>"
    raise TypeError(f"unknown block {type(b).__name__}")


def _section(s: Section, num: _Numbers, results: Path) -> str:
    num.section()
    parts = [f'<section id="sec-{s.id}"><h2>{num.sec} {html.escape(s.title)}</h2>']
    if s.status == "failed":
        parts.append(f'<div class="failed-box"><strong>This section failed.</strong> The '
                     f"error:<pre>{esc(s.error)}</pre></div>")
    parts += [_block(b, num, results) for b in s.blocks]
    parts.append("</section>")
    return "\n".join(parts)


def render(sections: list[Section], results: Path, title: str, subtitle: str) -> str:
    """The whole HTML document as a string."""
    num = _Numbers()
    sections = shown(sections)
    toc = "".join(f'<li><a href="#sec-{s.id}">{html.escape(s.title)}</a></li>'
                  for s in sections)
    body = "\n".join(_section(s, num, results) for s in sections)
    doc = (f'<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
           f'<meta name="viewport" content="width=device-width, initial-scale=1">'
           f"<title>{html.escape(title)}</title><style>{CSS}</style></head><body><main>"
           f"<h1>{html.escape(title)}</h1><p class=\"subtitle\">{inline(subtitle)}</p>"
           f'<nav class="toc"><strong>Contents</strong><ol>{toc}</ol></nav>\n{body}\n'
           f"</main></body></html>\n")
    found = re.search(r"https?://\S{0,60}", doc)
    if found:
        raise ValueError(f"the HTML report would reference {found.group(0)!r}; reports must "
                         f"be self-contained (write the text without the URL)")
    return doc
