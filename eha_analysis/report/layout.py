"""The PDF's layout measured and checked: pages filled, tables whole, no table split by a figure.

Measured with Typst itself, the engine that sets the PDF, on the report's own source
(``eha_report.typ`` with its results folder): :func:`measure` renders every page to PNG
(``typst.compile(format="png")``) and takes each page's filled height from the pixels (the
lowest row of the text area that is not white), and queries the markers the preamble of
:mod:`eha_analysis.report.pdf` leaves (``<layout>``: the start and end of every table with its
natural height, every figure, every section heading, each with its page and position). No
PDF library is needed: the same layout engine, and the PNG decoder that matplotlib brings.

The rules (:func:`problems`):

- no page is less than :data:`MIN_FILL` filled, except the last, a page followed by a
  section heading on the next page, and the page where a section's text ends (its figures
  that did not fit there follow on the next page, before the next section: a section keeps
  its figures, so its last page may be short, as a chapter's is);
- a table that fits on a page (its natural height below the text height) is never split;
- no figure lies inside a split table's extent (between its start and its end).
"""

from __future__ import annotations

import io
import json
from dataclasses import dataclass, field
from pathlib import Path

#: A page must be at least this fraction of its text height filled (:func:`problems`).
MIN_FILL = 0.60
#: The page and its text area [pt]: A4 with the preamble's margins (2 cm top and bottom).
PAGE_H, MARGIN_Y = 841.89, 2.0 / 2.54 * 72
TEXT_H = PAGE_H - 2 * MARGIN_Y
#: A table fits on a page when its body is at most this tall [pt] (the text height less room
#: for its caption; the preamble of :mod:`eha_analysis.report.pdf` uses the same rule).
FITS_PT = TEXT_H - 40.0
#: Resolution of the rendered pages [pixels per inch]: a pixel is 1.8 pt, finer than a line.
PPI = 40
#: A pixel darker than this (of 255, the mean of its channels) is ink.
INK = 245


@dataclass
class Layout:
    """What the PDF's pages hold: ``fill`` (page -> filled fraction of the text height) and
    ``marks`` (the preamble's markers: kind, id, page, y [pt from the page's top])."""

    fill: dict = field(default_factory=dict)
    marks: list = field(default_factory=list)

    @property
    def pages(self) -> int:
        return len(self.fill)


def page_fill(png: bytes) -> float:
    """Filled fraction of one rendered page's text height: from the top margin down to the
    lowest ink above the bottom margin (the page number below it is not content)."""
    import numpy as np
    from PIL import Image

    img = np.asarray(Image.open(io.BytesIO(png)).convert("L"), dtype=np.uint8)
    h = img.shape[0]
    k = h / PAGE_H  # pixels per point
    top, bottom = int(MARGIN_Y * k), int((PAGE_H - MARGIN_Y) * k) + 1
    rows = np.nonzero((img[top:bottom] < INK).any(axis=1))[0]
    if rows.size == 0:
        return 0.0
    return min(1.0, (rows[-1] + 1) / (bottom - top))


def measure(typ_path, with_compiler=None) -> Layout:
    """Render the report's Typst source at ``typ_path`` (its results folder beside it) and
    read its pages' fill and its layout markers; ``with_compiler``: the
    :func:`eha_analysis.report.pdf.compiler` that compiled its PDF (its layout is reused)."""
    from eha_analysis.report.pdf import compiler

    c = with_compiler or compiler(Path(typ_path))
    marks = [m["value"] for m in json.loads(c.query("<layout>"))]
    pngs = c.compile(format="png", ppi=PPI)
    pngs = pngs if isinstance(pngs, list) else [pngs]
    return Layout({i: page_fill(b) for i, b in enumerate(pngs, 1)}, marks)


def problems(lay: Layout) -> list[str]:
    """Every breach of the layout rules (module docstring), one line each."""
    out = []
    sections = {m["page"] for m in lay.marks if m["kind"] == "section"}
    ends = {m["page"] for m in lay.marks if m["kind"] == "section-end"}
    for page, fill in sorted(lay.fill.items()):
        if page == lay.pages or (page + 1) in sections or page in ends:
            continue
        if fill < MIN_FILL:
            out.append(f"page {page}: {100 * fill:.0f} % filled (at least "
                       f"{100 * MIN_FILL:.0f} % unless a section heading follows or a "
                       f"section's text ends on it)")
    starts = {m["id"]: m for m in lay.marks if m["kind"] == "table-start"}
    stops = {m["id"]: m for m in lay.marks if m["kind"] == "table-end"}
    figures = [m for m in lay.marks if m["kind"] == "figure"]
    for tid, a in starts.items():
        b = stops.get(tid)
        if b is None or b["page"] == a["page"]:
            continue
        if a.get("height", FITS_PT) < FITS_PT:
            out.append(f"table {tid}: split over pages {a['page']}-{b['page']} although it "
                       f"fits on a page ({a['height']:.0f} of {FITS_PT:.0f} pt)")
        inside = [f["id"] for f in figures
                  if (a["page"], a["y"]) < (f["page"], f["y"]) < (b["page"], b["y"])]
        if inside:
            out.append(f"table {tid} (pages {a['page']}-{b['page']}): split by "
                       f"figure{'s' if len(inside) > 1 else ''} {', '.join(inside)}")
    return out


def summary(lay: Layout) -> str:
    """The pages' fill in one line each ("page 3: 84 %"), then the breaches (if any)."""
    lines = [f"page {p}: {100 * f:.0f} %" for p, f in sorted(lay.fill.items())]
    bad = problems(lay)
    return "\n".join(lines + ([f"{len(bad)} layout problem(s):"] + bad if bad else
                              ["layout: no problem"]))
