"""The report's layout: no HTML table wider than its column at 1200 px, every figure in the one
style (inspected on the matplotlib Axes), figures shown at their own size.

The table check runs in chromium where it is installed (Debian's ``chromium``; not on CI). The
equivalent check that runs everywhere computes each table's narrowest possible width from the
CSS rules the report uses: text cells wrap between words, never inside one
(``overflow-wrap: break-word``), so numbers (``td.right``, never wrapped) and the longest word
of each cell bound a column; their width
is estimated at 0.62 em per character (DejaVu Sans' digits are 0.64 em, at 0.82 rem = 13.1 px),
plus the cell padding. The chromium test checks the estimate is not optimistic.
"""

import html as html_mod
import json
import re
import shutil
import subprocess
from pathlib import Path

import pytest

from eha_analysis.report.html import CSS

#: The window width of the check [px], and the column width of the page there: ``main`` is at
#: most 1100 px wide with 2 rem (32 px) padding on each side.
WINDOW_PX = 1200
COLUMN_PX = 1100 - 2 * 32
FONT_PX = 0.82 * 16
CHAR_EM = 0.62
PAD_PX = 2 * 0.4 * 16 + 1


def _css_value(selector, prop):
    m = re.search(re.escape(selector) + r"\s*\{([^}]*)\}", CSS)
    assert m, selector
    v = re.search(prop + r"\s*:\s*([^;]+);", m.group(1))
    return v.group(1).strip() if v else None


def test_css_rules_the_estimate_relies_on():
    # words are not broken inside a cell ("explain ed"): a long word widens its column
    assert _css_value("th, td", "overflow-wrap") == "break-word"
    assert _css_value("td.right", "white-space") == "nowrap"
    assert _css_value("main", "max-width") == "1100px"
    assert ".82rem" in _css_value("table", "font-size")


def _text(cell_html):
    t = re.sub(r"<math.*?</math>", "M", cell_html, flags=re.S)  # a formula: about one glyph
    return html_mod.unescape(re.sub(r"<[^>]+>", "", t)).strip()


def table_min_widths(page: str) -> dict:
    """Narrowest possible width [px] of every table of the page (module docstring)."""
    out = {}
    for m in re.finditer(r'<figure class="table" id="([^"]+)">.*?<table>(.*?)</table>', page,
                         re.S):
        tid, body = m.groups()
        rows = re.findall(r"<tr>(.*?)</tr>", body, re.S)
        ncol = len(re.findall(r"<t[hd]\b", rows[0]))
        width = [0.0] * ncol
        for r in rows:
            cells = re.findall(r'<(t[hd]) class="(\w+)">(.*?)</t[hd]>', r, re.S)
            for j, (tag, cls, content) in enumerate(cells):
                text = _text(content)
                if cls == "right" and tag == "td":
                    need = len(text)
                else:  # the longest word (words are not broken)
                    need = max((len(w) for w in text.split()), default=0)
                width[j] = max(width[j], need * CHAR_EM * FONT_PX + PAD_PX)
        out[tid] = sum(width)
    return out


def test_no_table_is_wider_than_the_column(quick_report):
    page = (quick_report.result.out / "eha_report.html").read_text(encoding="utf-8")
    widths = table_min_widths(page)
    assert len(widths) > 20
    wide = {k: round(v) for k, v in widths.items() if v > COLUMN_PX}
    assert not wide, f"tables wider than the {COLUMN_PX} px column: {wide}"


_PROBE = """<script>
window.addEventListener('load', () => {
  const out = {};
  document.querySelectorAll('figure.table').forEach(f => {
    const t = f.querySelector('table'), wrap = f.querySelector('.tablewrap');
    out[f.id] = [t.getBoundingClientRect().width, wrap.clientWidth];
  });
  const pre = document.createElement('pre'); pre.id = 'probe';
  pre.textContent = JSON.stringify(out); document.body.appendChild(pre);
});
</script>"""


@pytest.mark.skipif(shutil.which("chromium") is None, reason="chromium is not installed")
def test_tables_fit_in_chromium_at_1200px(quick_report, tmp_path):
    page = (quick_report.result.out / "eha_report.html").read_text(encoding="utf-8")
    probe = tmp_path / "probe.html"
    probe.write_text(page.replace("</body>", _PROBE + "</body>"), encoding="utf-8")
    dom = subprocess.run(["chromium", "--headless", "--no-sandbox", "--disable-gpu",
                          f"--window-size={WINDOW_PX},900", "--virtual-time-budget=5000",
                          "--dump-dom", probe.as_uri()], capture_output=True, text=True,
                         timeout=180).stdout
    m = re.search(r'<pre id="probe">(.*?)</pre>', dom, re.S)
    assert m, "chromium did not run the probe"
    measured = json.loads(html_mod.unescape(m.group(1)))
    wide = {k: v for k, v in measured.items() if v[0] > v[1] + 1}
    assert not wide, f"tables wider than their container in chromium: {wide}"
    assert all(abs(v[1] - COLUMN_PX) <= 2 for v in measured.values())


def test_every_report_figure_follows_the_style(quick_report):
    """infra.plotting.check_figure on the Axes of every figure the report saved: axis labels
    with units, no offset text, no round-off axis, legends off the data, readable sizes."""
    problems = quick_report.figure_problems
    assert len(problems) >= 20, sorted(problems)
    results = quick_report.result.out / "results"
    assert {p.stem for p in results.glob("*.svg")} == set(problems)
    bad = {stem: p for stem, p in problems.items() if p}
    assert not bad, "\n".join(f"{s}: {p}" for s, p in bad.items())


def test_figures_are_shown_at_their_own_size(quick_report):
    out = quick_report.result.out
    typ = (out / "eha_report.typ").read_text(encoding="utf-8")
    widths = [float(w) for w in re.findall(r'image\("results/[^"]+\.svg", width: ([\d.]+)pt\)',
                                           typ)]
    assert len(widths) >= 20
    assert max(widths) <= 493.3  # the text width of the PDF [pt]
    page = (out / "eha_report.html").read_text(encoding="utf-8")
    assert len(re.findall(r'<div class="svg" style="width:\d+px;max-width:', page)) >= 20


def test_replicas_carry_the_papers_numbers(quick_report):
    page = (quick_report.result.out / "eha_report.html").read_text(encoding="utf-8")
    for n in range(3, 9):
        assert f"The paper&#x27;s Figure {n}, replicated." in page, n
    # the report's own figures are numbered by section (so that none can be taken for one of
    # the paper's), from 1 in each section without gaps; one series in the whole report
    own = [tuple(int(v) for v in x) for x in re.findall(r"<b>Figure (\d+)\.(\d+)\.</b>", page)]
    assert len(own) >= 20 and len(set(own)) == len(own)
    assert own == sorted(own)
    for sec in {s for s, _ in own}:
        assert [n for s, n in own if s == sec] == list(range(1, 1 + sum(s == sec for s, _ in own)))
    assert not re.findall(r"<b>Figure \d+\.</b>", page)  # no bare, paper-like number


def test_text_has_one_number_format(quick_report):
    """No programmer-form numbers (1.2e-05, 7e8) or ASCII powers (m^3) in the report's text."""
    page = (quick_report.result.out / "eha_report.html").read_text(encoding="utf-8")
    visible = re.sub(r"<(svg|math|code|pre|style)\b.*?</\1>", "", page, flags=re.S)
    visible = html_mod.unescape(re.sub(r"<[^>]+>", " ", visible))
    assert not re.findall(r"(?<![\w.])\d+(?:\.\d+)?e[+-]?\d+\b", visible)
    assert not re.findall(r"[A-Za-z)]\^-?\d", visible)
    assert Path(quick_report.result.out / "eha_report.typ").exists()


def test_math_inside_bold_is_rendered_in_both_formats():
    from eha_analysis.report import html, pdf

    text = r"**C1-high, $\|e\|_{\max}$: open.** Away from 7e8."
    typ = pdf.inline(text)
    assert typ.startswith("#strong[") and "$" in typ.split("]")[0] and "\\|" not in typ
    page = html.inline(text)
    strong = page[page.index("<strong>"):page.index("</strong>")]
    assert "<math" in strong and "$" not in strong
    assert "700×10⁶." in page  # a number that ends a sentence, in the one number format


# ----------------------------------------------------------------------------- the PDF's pages
def test_page_fill_is_measured_from_the_rendered_page(tmp_path):
    """A page with text down to about half its text height measures about half filled."""
    import typst

    from eha_analysis.report import layout

    lines = "\n\n".join(f"Line {i} of the test page." for i in range(18))
    src = tmp_path / "p.typ"
    src.write_text('#set page(paper: "a4", margin: (x: 1.8cm, y: 2cm))\n'
                   '#set text(size: 10pt)\n' + lines + "\n#pagebreak()\nOne line.\n")
    pngs = typst.compile(str(src), format="png", ppi=layout.PPI)
    fills = [layout.page_fill(b) for b in pngs]
    assert len(fills) == 2
    assert 0.35 < fills[0] < 0.65, fills
    assert fills[1] < 0.05, fills


def test_layout_rules_find_each_breach():
    from eha_analysis.report.layout import Layout, problems

    marks = [
        {"kind": "section", "id": "a", "page": 1, "y": 60},
        {"kind": "table-start", "id": "small", "page": 2, "y": 700, "height": 200.0},
        {"kind": "table-end", "id": "small", "page": 3, "y": 120},
        {"kind": "table-start", "id": "long", "page": 3, "y": 200, "height": 2000.0},
        {"kind": "figure", "id": "inside", "page": 4, "y": 100},
        {"kind": "table-end", "id": "long", "page": 5, "y": 300},
        {"kind": "section-end", "id": "a", "page": 6, "y": 200},
        {"kind": "section", "id": "b", "page": 8, "y": 60},
        {"kind": "section-end", "id": "b", "page": 9, "y": 300},
    ]
    fill = {1: 0.9, 2: 0.5, 3: 1.0, 4: 1.0, 5: 0.9, 6: 0.3, 7: 0.2, 8: 0.7, 9: 0.2}
    out = problems(Layout(fill, marks))
    assert out == [
        "page 2: 50 % filled (at least 60 % unless a section heading follows or a section's "
        "text ends on it)",
        "table small: split over pages 2-3 although it fits on a page (200 of 689 pt)",
        "table long (pages 3-5): split by figure inside",
    ], out  # section a's text ends on page 6, page 7 precedes a heading, page 9 is the last


def test_built_pdf_pages_filled_and_tables_whole(quick_report):
    """The built PDF, rendered page by page: every page at least 60 % filled except before a
    section heading (and the last); no table that fits on a page split; no table split by a
    figure."""
    from eha_analysis.report import layout

    lay = layout.measure(quick_report.result.out / "eha_report.typ")
    assert lay.pages > 20
    assert sum(m["kind"] == "table-start" for m in lay.marks) > 20
    assert sum(m["kind"] == "figure" for m in lay.marks) > 10
    bad = layout.problems(lay)
    assert not bad, layout.summary(lay)


def test_a_column_of_paragraphs_gets_the_width_the_short_ones_leave():
    """In a table with a column of sentences (the deviations table's 'why'), the short columns
    take what their cells need and the text column the rest; a table of short cells stays
    content-sized."""
    from eha_analysis.report import pdf
    from eha_analysis.report.blocks import Column, Table

    why = "because the paper prints it without the factor and the text says otherwise " * 3
    t = Table("t", "A table.", [Column("kind"), Column("ours"), Column("why")],
              [["typo corrected", "0.665 GPa", why], ["value not given", "1.6 cm³/rev", why]])
    spec = pdf._column_widths(t)
    kind, ours, rest = spec.strip("()").split(", ")
    assert rest.endswith("fr") and kind.endswith("pt") and ours.endswith("pt")
    # "value not given" (15 characters) and "1.6 cm³/rev" (11) each on one line
    assert float(kind[:-2]) == pytest.approx(15 * pdf.CHAR_PT + pdf.CELL_PAD_PT)
    assert float(ours[:-2]) == pytest.approx(11 * pdf.CHAR_PT + pdf.CELL_PAD_PT)
    # a longer short cell wraps at SHORT_CHARS characters (its longest word permitting)
    t.rows[0][1] = "a value of thirty-two characters"
    assert pdf._column_widths(t).split(", ")[1] == \
        f"{pdf.SHORT_CHARS * pdf.CHAR_PT + pdf.CELL_PAD_PT:.1f}pt"
    short = Table("s", "A table.", [Column("a"), Column("b")], [["x", "y" * 30]])
    assert pdf._column_widths(short) == "2"


def test_a_deviation_every_run_uses_says_so_in_two_words_not_eight_links():
    from eha_analysis.report import assumptions as a

    assert a.used_in_text(a.RUNS) == "every run"
    assert a.used_in_text(a.RUNS + ("linear",)) == "every run, [linear analysis](#sec-linear)"
    assert a.used_in_text(("depth", "table2")) == "[depth](#sec-depth), [Table 2](#sec-table2)"
    from eha_analysis.core.params import Config

    rows = a.deviations(Config())
    every = [d for d in rows if set(a.RUNS) <= set(d.used_in)]
    assert every, "the plant's and the scenario's choices reach every run"
