"""The report lint: a clean document passes; one planted defect of each kind is found, with its
place (section in the HTML, page in the PDF) and its text; the built report has no finding.

The documents are made by the report's own renderers (:mod:`eha_analysis.report.html` and
:mod:`eha_analysis.report.pdf`) from sections of text, so that the lint reads what a build
writes."""

import pytest

from eha_analysis.report import html, lint, pdf, pdftext
from eha_analysis.report.blocks import Column, Section, Table, Text

#: A minimal glossary (the lint requires one): a symbol and two terms.
GLOSSARY = Section("glossary", "Notation, units and terms", [
    Table("glossary_symbols_1", "Symbols.", [Column("symbol"), Column("meaning")],
          [["$x_{1}$", "piston position"]]),
    Table("glossary_terms", "Terms.", [Column("term"), Column("meaning")],
          [["C1-high", "the backstepping controller with high gains"],
           ["preset", "a named set of parameter values"]]),
])
CLEAN = ("The piston position $x_{1}$ of C1-high follows its reference within 0.078 mm "
         "on the paper's preset, at a sea depth of 200 m.")


def _build(tmp_path, *texts):
    """Both outputs of a report of one section holding ``texts`` (and the glossary)."""
    body = Section("checks", "Checks", [Text(t) for t in texts])
    sections = [body, GLOSSARY]
    (tmp_path / "results").mkdir(exist_ok=True)
    page = html.render(sections, tmp_path / "results", "Report", "A test.")
    typ = tmp_path / "r.typ"
    typ.write_text(pdf.source(sections, "Report", "A test.", results_dir=tmp_path / "results"))
    pdf_path = tmp_path / "r.pdf"
    pdf_path.write_bytes(pdf.compile_pdf(typ))
    return lint.lint_html(page), lint.lint_pdf(pdf_path)


def test_a_clean_document_has_no_finding(tmp_path):
    h, p = _build(tmp_path, CLEAN)
    assert h == [] and p == [], lint.summary(h + p)


#: One defect of each kind: (text planted, rule found, the text it names, also in the PDF).
DEFECTS = [
    ("The gains come from use_observers here.", "code identifier (snake_case name)",
     "use_observers", True),
    ("The true states are computed in truth.py for this.", "code identifier (Python file)",
     "truth.py", True),
    ("See eha_analysis.core.params for the values.", "code identifier (dotted name)",
     "eha_analysis.core.params", True),
    ("The limit is SLOW_MODE_RAD_S in this study.", "code identifier (CONSTANT_NAME)",
     "SLOW_MODE_RAD_S", True),
    ("The gains are a BacksteppingGains record.", "code identifier (CamelCase name)",
     "BacksteppingGains", True),
    ("Run it with --quick to see.", "code identifier (command-line option)", "--quick", True),
    ("This section was built from the runs.", "build word", "built", True),
    ("Its docstring says so.", "build word", "docstring", True),
    ("The norm ||e|| is small.", "ASCII maths ('||')", "||", True),
    ("The error falls as t -> 0.", "ASCII maths ('->')", "->", True),
    ("The gain is 3 +- 1.", "ASCII maths ('+-')", "+-", True),
    ("The value e_max is small.", "ASCII maths ('_max')", "_max", True),
    ("*The theorem as stated* holds.", "markup left in the text ('*' around words)",
     "*The theorem as stated*", True),
    ("It is bounded -- not by the gain.", "markup left in the text ('--' as a dash)", "--",
     True),
    ("As Table 7.3 shows, it holds.", "numbering", "Table 7.3, which does not exist", False),
    ("As Figure 12 shows, it holds.", "numbering", "Figure 12: the paper has no such", False),
    ("At a depth of 1000000 mm the circuit is stiffer.", "unit (", "1000000 mm", True),
    ("The tracking error stays under 0.0001 m in every run.", "unit (", "0.0001 m", True),
    ("The pressure difference is 128 kPa or 0.128 MPa.", "unit (", "0.128 MPa", True),
    ("The symbol $\\zeta_{9}$ is new.", "glossary", "symbol ζ_9 has no glossary entry",
     False),
    ("The fast engine runs it.", "glossary", "term 'fast engine' has no glossary entry",
     False),
]


@pytest.mark.parametrize("text, rule, hit, in_pdf", DEFECTS, ids=[d[1] + ": " + d[2]
                                                                  for d in DEFECTS])
def test_each_planted_defect_is_found(tmp_path, text, rule, hit, in_pdf):
    h, p = _build(tmp_path, CLEAN, text)
    found = [f for f in h if f.rule.startswith(rule) and hit in f.text]
    assert found, f"html: {rule} {hit!r} not found in {lint.summary(h)}"
    assert found[0].where == "section 1 Checks" or found[0].where.startswith("section")
    if in_pdf:
        found = [f for f in p if f.rule.startswith(rule) and hit in f.text]
        assert found, f"pdf: {rule} {hit!r} not found in {lint.summary(p)}"
        assert found[0].where == "page 1"


def test_a_repeated_paragraph_is_found_in_both_outputs(tmp_path):
    para = ("The observer's bandwidth sets how fast the estimate of the load follows the "
            "true load of the plant.")
    h, p = _build(tmp_path, CLEAN, para, "Something else in between.", para)
    assert [f.rule for f in h] == ["repeated paragraph"], lint.summary(h)
    assert [f.rule for f in p] == ["repeated paragraph"], lint.summary(p)


def test_numbering_series_unique_and_in_order():
    out = []
    lint._check_series([("Table", "2.1", "a"), ("Table", "2.3", "b"), ("Table", "2.2", "c"),
                        ("Table", "2.3", "d"), ("Figure", "3", "e")], "pdf", out)
    assert [f.text for f in out] == [
        "Table 2.2 after Table 2.3", "Table 2.3 twice (also b)",
        "Figure 3 is not numbered by section (a bare number is the paper's)"]


def test_code_blocks_are_exempt(tmp_path):
    """An identifier in a code block (the command line of the reproducibility block) is not a
    finding; the same in prose is."""
    from eha_analysis.report.blocks import Pre

    sections = [Section("checks", "Checks", [Text(CLEAN), Pre("eha-analysis report --out r "
                                                            "# use_observers")]), GLOSSARY]
    page = html.render(sections, tmp_path, "Report", "A test.")
    assert lint.lint_html(page) == []


def test_pdf_text_reader_agrees_with_pypdf(tmp_path):
    """:mod:`eha_analysis.report.pdftext` gives the words pypdf extracts."""
    import re

    import pypdf

    _build(tmp_path, CLEAN, "A second paragraph with numbers 1.25 and −3.5 and a formula "
           "$x_{1}$ inside.")
    ours = " ".join(r.text for r in pdftext.runs(tmp_path / "r.pdf"))
    theirs = " ".join(p.extract_text() for p in pypdf.PdfReader(tmp_path / "r.pdf").pages)
    words = lambda s: [w for w in re.findall(r"[A-Za-z]{3,}", s)]  # noqa: E731
    assert words(ours) == words(theirs)


def test_the_built_report_has_no_finding(quick_report):
    """The quick build ran the lint (a finding fails the build); its status file beside the
    report records zero findings."""
    import json

    status = json.loads((quick_report.result.out / "eha_report.json").read_text())
    assert status["lint"]["findings"] == [], status["lint"]
    assert status["complete"] is True


def test_a_per_cell_column_shows_each_value_in_its_own_display_unit():
    """A column whose values span the time rule's limit (delay margins of 0.819 ms and
    2.31 s) prints each cell by the rule and its header without a unit; the CSV keeps SI."""
    from eha_analysis.report.blocks import Column, cell_text, column_unit

    col = Column("delay margin", "s", 3, per_cell=True)
    assert column_unit(col) == ""
    assert [cell_text(v, col) for v in (0.000819, 2.31, None)] == ["0.819 ms", "2.31 s", "–"]
    assert column_unit(Column("delay margin", "s", 3)) == "s"
