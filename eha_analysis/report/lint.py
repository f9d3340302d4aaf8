"""The report lint: what makes a report read like a build log, checked on both outputs.

Run on every build (:func:`lint_report`, after the HTML and the PDF are written; a finding
fails the build) and in the tests. It reads the text a reader sees: the HTML (its prose,
table cells, captions and the figures' SVG text) and the PDF (through
:mod:`eha_analysis.report.pdftext`; figures excluded). Each finding names the output, where
(the section in the HTML, the page in the PDF), the rule and the text.

Rules (code blocks -- the HTML's ``<pre>``, the PDF's monospaced text -- are exempt from the
first three; inline code is prose, so an identifier in backticks is still an identifier):

- **code identifier**: snake_case names, ``.py`` files, dotted module paths, file names
  (``results/x.json``), CONSTANT_NAMES, CamelCase class names, command-line options;
- **build word**: built, ok, unavailable, not requested, not available, docstring,
  worker(s), wall-clock, run time;
- **ASCII maths**: ``||``, ``^``, ``->``, ``+-``, ``>=``, ``<=``, ``_max`` and ``x_1``-like
  subscripts outside math;
- **markup left in the text**: ``*words*`` (the reports convert ``**bold**`` only) and
  `` -- `` for a dash;
- **repeated paragraph**: a paragraph, list item or caption of 12 words or more, or a table
  cell of 25 words or more, that appears twice (HTML; formulas count by their symbols); a
  sentence of 12 words or more that appears twice (PDF);
- **numbering**: the report's figures and tables are numbered by section (``Figure 4.2``,
  ``Table 2.1``) so that they cannot be taken for the paper's (``Figure 3``, ``Table 2``);
  each series unique and in order, every reference to an existing number, and a bare number
  only one the paper has (Figures 1-8, Tables 1-2);
- **unit**: one display unit per quantity kind (:data:`eha_analysis.infra.units.RULES`:
  lengths in mm and depths in m, pressures in kPa below 1 MPa and MPa from 1 MPa, bulk moduli
  in GPa, volumes in L, displacements in cm³/rev, times in ms below 10 ms and s from 10 ms,
  frequencies in Hz, temperatures in °C), in the text, the table headers and the figures;
- **glossary**: every symbol of the report's math and every acronym, controller name and
  term of :data:`TERMS` it uses has an entry in the glossary section (HTML; the glossary's
  own tables are its entries).
"""

from __future__ import annotations

import html as html_mod
import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from html.parser import HTMLParser
from pathlib import Path

from eha_analysis.infra import units

#: The glossary section's id (its tables' "symbol" and "term" columns are its entries).
GLOSSARY = "glossary"
#: The paper's own figure and table numbers (a bare "Figure 3" is the paper's).
PAPER_FIGURES, PAPER_TABLES = 8, 2
#: Paragraphs, captions and sentences of at least this many words must not repeat; table
#: cells (a column may repeat a value) from :data:`REPEAT_CELL_WORDS`.
REPEAT_WORDS, REPEAT_CELL_WORDS = 12, 25
#: Terms of art a reader needs defined when the report uses them (lower case).
TERMS = ("fast engine", "reference engine", "preset", "calibrated preset", "literal reading",
         "limit cycle", "event window", "robust", "partly explained", "inconclusive",
         "explained", "holds", "fails", "open", "row diagnostic", "model copy",
         "feedforward", "zero-order hold", "forward euler", "perturbation", "chatter",
         "scheduled model", "fixed model", "ingress", "tornado", "spread")
#: Words that look like code or acronyms but are names (CamelCase / capitals).
NAMES = {"JupyterLab", "MathML", "NumPy", "SciPy", "SymPy", "PyPI", "GitHub", "TeX", "LaTeX",
         "McKinley", "FMPy", "MacOS", "PostScript", "OpenType", "MINAS", "GN", "MN"}


@dataclass(frozen=True)
class Finding:
    """One lint finding: the output (``html`` or ``pdf``), where in it, the rule, the text."""

    output: str
    where: str
    rule: str
    text: str

    def __str__(self) -> str:
        return f"{self.output}, {self.where}: {self.rule}: {self.text}"


# ----------------------------------------------------------------------------- text rules
_CODE = [
    ("snake_case name", re.compile(r"(?<![\w/.\\-])[A-Za-z][A-Za-z0-9]*_[A-Za-z0-9_]*[A-Za-z0-9]"
                                   r"(?![\w(])")),
    ("Python file", re.compile(r"\b[\w/]+\.py\b")),
    ("file name", re.compile(r"(?<![\w.])[\w-]+(?:/[\w.-]+)*\.(?:json|csv|nc|svg|toml|typ|md|mat"
                             r"|txt|html|ipynb)\b")),
    ("dotted name", re.compile(r"(?<![\w.])[a-z][a-z0-9]*(?:_[a-z0-9]+)*(?:\.[a-z_][A-Za-z0-9_]*)+"
                               r"(?![\w.])")),
    ("CONSTANT_NAME", re.compile(r"\b[A-Z][A-Z0-9]*_[A-Z0-9_]+\b")),
    ("CamelCase name", re.compile(r"\b[A-Z][a-z0-9]+(?:[A-Z][a-z0-9]+)+\b")),
    ("command-line option", re.compile(r"(?<![\w-])--[a-z][\w-]*")),
    ("function call", re.compile(r"\b[a-z]\w*\(\)")),
]
#: Dotted words of ordinary English and of the paper's references.
_DOTTED_OK = {"e.g", "i.e", "et.al", "vs", "etc", "cf", "approx"}
_BUILD = re.compile(r"\b(?:built|ok|unavailable|not requested|not available|docstrings?|"
                    r"workers?|wall-clock|run time)\b", re.I)
_MATHS = [
    ("'||'", re.compile(r"\|\|")),
    ("'^'", re.compile(r"\^")),
    ("'->'", re.compile(r"->|<-")),
    ("'+-'", re.compile(r"\+-|-\+")),
    ("'>=' or '<='", re.compile(r">=|<=|!=|~=")),
    ("'_max'", re.compile(r"_(?:max|min|eff|s|1)\b")),
    ("subscript written as x_1", re.compile(r"(?<![\w\\])[A-Za-z]{1,2}_\{?[A-Za-z0-9]{1,4}\}?"
                                            r"(?![\w])")),
    ("'*' as a product", re.compile(r"(?<=\w)\*(?=\w)")),
]
#: Markup the renderers do not convert, left in the text as it was typed.
_MARKUP = [
    ("'*' around words", re.compile(r"(?<![\w*])\*(?=[A-Za-z])[^*\n]{1,80}?(?<=[A-Za-z.])\*"
                                    r"(?![\w*])")),
    ("'--' as a dash", re.compile(r"(?<=\s)--(?=\s)")),
]


def _prose_findings(text: str) -> list[tuple[str, str]]:
    """(rule, matched text) of the code-identifier, build-word and ASCII-maths rules."""
    out = []
    for name, rx in _CODE:
        for m in rx.finditer(text):
            word = m.group(0)
            if name == "dotted name" and (word.lower().strip(".") in _DOTTED_OK
                                          or re.fullmatch(r"[a-z]\.", word)):
                continue
            if name == "CamelCase name" and word in NAMES:
                continue
            if name == "snake_case name" and re.fullmatch(r"[A-Za-z]{1,2}_[A-Za-z0-9]{1,4}",
                                                          word):
                continue  # reported as ASCII maths
            out.append((f"code identifier ({name})", word))
    for m in _BUILD.finditer(text):
        out.append(("build word", m.group(0)))
    for name, rx in _MATHS:
        for m in rx.finditer(text):
            out.append((f"ASCII maths ({name})", m.group(0)))
    for name, rx in _MARKUP:
        for m in rx.finditer(text):
            out.append((f"markup left in the text ({name})", m.group(0)))
    return out


# ----------------------------------------------------------------------------- units
_SUPER = str.maketrans("⁻⁰¹²³⁴⁵⁶⁷⁸⁹", "-0123456789")
_NUM = r"(?<![\w.,×⁰¹²³⁴⁵⁶⁷⁸⁹-])[−-]?\d+(?:[.,]\d+)*(?:×10[⁻⁰¹²³⁴⁵⁶⁷⁸⁹]+)?"
_UNIT_WORDS = "|".join(sorted((re.escape(u) for u in units.RULES_BY_UNIT), key=len,
                              reverse=True))
_QUANTITY = re.compile(rf"({_NUM})\s?({_UNIT_WORDS})(?![\w/²³⁻·])")
_HEADER_UNIT = re.compile(r"\[([^\]\[]{1,24})\]")


def _value(text: str) -> float:
    text = text.replace("−", "-").replace(",", "")
    if "×10" in text:
        mant, exp = text.split("×10")
        return float(mant) * 10.0 ** int(exp.translate(_SUPER))
    return float(text)


def unit_findings(text: str, context: str = "") -> list[tuple[str, str]]:
    """(rule, text) for every quantity in ``text`` shown outside its kind's display unit
    (:func:`eha_analysis.infra.units.unit_problem`; ``context``, e.g. a column header, tells
    a depth from a length)."""
    out = []
    for m in _QUANTITY.finditer(text):
        try:
            v = _value(m.group(1))
        except ValueError:
            continue
        near = context + " " + text[max(0, m.start() - 80):m.end() + 30]
        problem = units.unit_problem(v, m.group(2), near, text[max(0, m.start() - 40):m.start()])
        if problem:
            out.append((f"unit ({problem})", m.group(0)))
    for m in _HEADER_UNIT.finditer(text):
        unit = m.group(1).strip()
        if unit in units.RULES_BY_UNIT:
            problem = units.unit_problem(None, unit, context + " " + text)
            if problem:
                out.append((f"unit ({problem})", m.group(0)))
    return out


# ----------------------------------------------------------------------------- math symbols
_ACCENTS = {"^": "\u0302", "~": "\u0303", "¨": "\u0308", "¯": "\u0304",
            "\u02d9": "\u0307", "\u02c6": "\u0302", "\u02dc": "\u0303", "→": "\u20d7"}


def _flat(node) -> str:
    tag = node.tag
    if tag in ("msub", "msubsup"):
        kids = list(node)
        s = _flat(kids[0]) + "_" + _flat(kids[1])
        return s + ("^" + _flat(kids[2]) if tag == "msubsup" else "")
    if tag == "msup":
        kids = list(node)
        return _flat(kids[0]) + "^" + _flat(kids[1])
    if tag in ("mover", "munder"):
        kids = list(node)
        acc = "".join(kids[1].itertext()).strip() if len(kids) > 1 else ""
        if acc in _ACCENTS:
            return _flat(kids[0]) + _ACCENTS[acc]
    if tag == "mtext":
        return ""
    return "".join(node.text or "" for _ in [0]) + "".join(_flat(k) + (k.tail or "")
                                                       for k in node)


def _is_letter(s: str) -> bool:
    return len(s) == 1 and s.isalpha()


def math_symbols(node) -> list[str]:
    """The symbols of one MathML formula as keys (``x_1``, ``x̂_5``, ``α``, ``‖·‖_max``):
    identifiers with their subscripts and accents; numbers, operators, function names
    (``max``, ``sin``: operators or multi-letter identifiers), text and Euler's e (the base
    of a power) are not symbols."""
    tag = node.tag
    kids = list(node)
    if tag == "mi":
        t = (node.text or "").strip()
        # upright letters are words or operators (\mathrm{Re}, \mathrm{d}t), not symbols
        return [t] if _is_letter(t) and node.get("mathvariant") != "normal" else []
    if tag in ("msub", "msubsup"):
        base = kids[0]
        if base.tag == "mo":
            key = ["‖·‖_" + _flat(kids[1])] if (base.text or "").strip() in ("‖", "|") else []
        elif base.tag == "mi" and not _is_letter((base.text or "").strip()):
            key = []
        else:
            key = [_flat(base) + "_" + _flat(kids[1])]
        return key + (math_symbols(kids[2]) if tag == "msubsup" else [])
    if tag == "msup":
        base = "".join(kids[0].itertext()).strip()
        return ([] if base == "e" else math_symbols(kids[0])) + math_symbols(kids[1])
    if tag in ("mover", "munder") and len(kids) > 1:
        acc = "".join(kids[1].itertext()).strip()
        if acc in _ACCENTS:
            return [_flat(kids[0]) + _ACCENTS[acc]]
    if tag in ("mo", "mn", "mtext", "mspace"):
        return []
    out = []
    for k in kids:
        out += math_symbols(k)
    return out


def _mathml_symbols(mathml: str) -> list[str]:
    try:
        root = ET.fromstring(html_mod.unescape(mathml).replace("&", "&amp;"))
    except ET.ParseError:
        return []
    return math_symbols(root)


# ----------------------------------------------------------------------------- HTML
@dataclass
class Block:
    """A block of the HTML a reader sees: section (number and title), kind (p, li, caption,
    cell, heading, pre, figure), its text (formulas as ``⟨m⟩``), its formulas' symbols."""

    section: str
    sid: str
    kind: str
    text: str
    symbols: list
    table: str = ""
    header: str = ""


_MATH = re.compile(r"<math\b.*?</math>", re.S)
_SVG = re.compile(r"<svg\b.*?</svg>", re.S)
_SVG_TEXT = re.compile(r"<text\b[^>]*>(.*?)</text>", re.S)
_SVG_COMMENT = re.compile(r"<g id=\"[^\"]*text_\d+\">\s*<!-- (.*?) -->", re.S)


class _Parser(HTMLParser):
    BLOCKS = {"p": "p", "li": "li", "figcaption": "caption", "td": "cell", "th": "cell",
              "h1": "heading", "h2": "heading", "pre": "pre"}

    def __init__(self, maths):
        super().__init__(convert_charrefs=True)
        self.maths = maths
        self.blocks, self.stack = [], []
        self.section, self.sid, self.table = "front matter", "", ""
        self.headers, self.col = [], 0
        self.in_head = False

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "section":
            self.sid = a.get("id", "")[4:]
        if tag == "figure" and a.get("class") == "table":
            self.table, self.headers = a.get("id", "")[4:], []
        if tag == "thead":
            self.in_head = True
        if tag == "tr":
            self.col = 0
        if tag in self.BLOCKS and not (tag == "li" and self.stack):
            self.stack.append([tag, [], []])
        if tag == "m" and self.stack:  # a formula placeholder
            i = int(a["i"])
            self.stack[-1][1].append("⟨m⟩")
            self.stack[-1][2] += self.maths[i]

    def handle_endtag(self, tag):
        if tag == "thead":
            self.in_head = False
        if tag == "figure":
            self.table = ""
        if self.stack and self.stack[-1][0] == tag:
            t, parts, syms = self.stack.pop()
            text = re.sub(r"\s+", " ", "".join(parts)).strip()
            kind = self.BLOCKS[t]
            if kind == "heading" and t == "h2":
                self.section = text
            header = ""
            if kind == "cell":
                if self.in_head:
                    self.headers.append(text)
                elif self.col < len(self.headers):
                    header = self.headers[self.col]
                self.col += 1
            self.blocks.append(Block(self.section, self.sid, kind, text, syms,
                                     self.table if kind in ("cell", "caption") else "",
                                     header))

    def handle_data(self, data):
        if self.stack:
            self.stack[-1][1].append(data)


def html_blocks(page: str) -> tuple[list[Block], list[tuple[str, str, str]]]:
    """The HTML's blocks and its figures' texts ``(section title, figure id, text)``."""
    figures = []
    sec = "front matter"
    for m in re.finditer(r"<h2>(.*?)</h2>|<figure id=\"fig-([^\"]+)\">(.*?)</figure>", page,
                         re.S):
        if m.group(1) is not None:
            sec = html_mod.unescape(re.sub(r"<[^>]+>", "", m.group(1))).strip()
            continue
        # text elements, and the comment matplotlib writes before a text it draws as paths
        # (mathtext)
        texts = [html_mod.unescape(re.sub(r"<[^>]+>", "", t)) for t in
                 _SVG_TEXT.findall(m.group(3)) + _SVG_COMMENT.findall(m.group(3))]
        figures.append((sec, m.group(2), " | ".join(t.strip() for t in texts if t.strip())))
    page = _SVG.sub("", re.sub(r"<style>.*?</style>", "", page, flags=re.S))
    maths = []

    def keep(m):
        maths.append(_mathml_symbols(m.group(0)))
        return f'<m i="{len(maths) - 1}"></m>'

    page = _MATH.sub(keep, page)
    parser = _Parser(maths)
    parser.feed(page)
    return parser.blocks, figures


def lint_html(page: str) -> list[Finding]:
    """Every finding of the HTML report ``page`` (its text)."""
    blocks, figures = html_blocks(page)
    out = []

    def add(b, rule, text):
        out.append(Finding("html", _where(b.section), rule, _clip(text)))

    seen = {}
    for b in blocks:
        if b.kind == "pre":
            continue
        for rule, text in _prose_findings(b.text):
            add(b, rule, _around(b.text, text))
        for rule, text in unit_findings(b.text, b.header):
            add(b, rule, _around(b.text, text))
        words = re.findall(r"\w+", b.text)
        least = REPEAT_CELL_WORDS if b.kind == "cell" else REPEAT_WORDS
        if b.kind in ("p", "li", "caption", "cell") and len(words) >= least:
            key = " ".join(words).lower() + " " + " ".join(b.symbols)
            if key in seen:
                add(b, "repeated paragraph", f"{b.text[:90]}... (also in {seen[key]})")
            else:
                seen[key] = _where(b.section)
    for sec, fid, text in figures:
        for rule, t in unit_findings(text):
            out.append(Finding("html", f"{_where(sec)}, figure {fid}", rule, t))
    out += _numbering_html(blocks)
    out += _glossary(blocks)
    return out


def _where(section: str) -> str:
    return f"section {section}" if section else "front matter"


def _clip(text: str, n: int = 160) -> str:
    text = re.sub(r"\s+", " ", text).strip()
    return text if len(text) <= n else text[:n - 3] + "..."


def _around(text: str, part: str, width: int = 50) -> str:
    i = text.find(part)
    if i < 0:
        return part
    a, b = max(0, i - width), min(len(text), i + len(part) + width)
    return ("..." if a else "") + f"{text[a:i]}«{part}»{text[i + len(part):b]}" + (
        "..." if b < len(text) else "")


_CAPTION = re.compile(r"^(Figure|Table) (\d+(?:\.\d+)?)[.:]")
_REF = re.compile(r"\b(Figures?|Tables?) ((?:\d+(?:\.\d+)?)(?:(?:, | and | to |-)\d+(?:\.\d+)?)*)")


def _check_series(caps, output, out):
    """Captions ``[(kind, number, where)]`` in reading order: section-numbered, unique, in
    order."""
    last = {}
    seen = {}
    for kind, num, where in caps:
        if "." not in num:
            out.append(Finding(output, where, "numbering", f"{kind} {num} is not numbered by "
                               f"section (a bare number is the paper's)"))
            continue
        key = tuple(int(x) for x in num.split("."))
        if (kind, key) in seen:
            out.append(Finding(output, where, "numbering", f"{kind} {num} twice (also "
                               f"{seen[(kind, key)]})"))
        elif kind in last and key <= last[kind]:
            out.append(Finding(output, where, "numbering", f"{kind} {num} after {kind} "
                               f"{'.'.join(map(str, last[kind]))}"))
        seen[(kind, key)] = where
        last[kind] = max(key, last.get(kind, key))


def _numbering_html(blocks) -> list[Finding]:
    out, caps = [], []
    for b in blocks:
        if b.kind == "caption":
            m = _CAPTION.match(b.text)
            if m:
                caps.append((m.group(1), m.group(2), _where(b.section)))
    _check_series(caps, "html", out)
    have = {(k, n) for k, n, _ in caps}
    for b in blocks:
        text = _CAPTION.sub("", b.text) if b.kind == "caption" else b.text
        for m in _REF.finditer(text):
            kind = "Figure" if m.group(1).startswith("Figure") else "Table"
            for num in re.findall(r"\d+(?:\.\d+)?", m.group(2)):
                if "." in num:
                    if (kind, num) not in have:
                        out.append(Finding("html", _where(b.section), "numbering",
                                           f"reference to {kind} {num}, which does not exist"))
                elif int(num) > (PAPER_FIGURES if kind == "Figure" else PAPER_TABLES):
                    out.append(Finding("html", _where(b.section), "numbering",
                                       f"{kind} {num}: the paper has no such {kind.lower()} "
                                       f"and the report's are numbered by section"))
    return out


def glossary_entries(blocks) -> tuple[set, set]:
    """(symbol keys, lower-case terms) defined by the glossary section's tables."""
    syms, terms = set(), set()
    for b in blocks:
        if b.sid == GLOSSARY and b.kind == "cell" and b.header in ("symbol", "term"):
            if b.header == "symbol":
                syms.update(b.symbols)
            else:
                for t in re.split(r",\s*|\s+/\s+|\s+or\s+", re.sub(r"\(.*?\)", "", b.text)):
                    if t.strip():
                        terms.add(t.strip().lower())
    return syms, terms


_ACRONYM = re.compile(r"\b(?:[A-Z][A-Z0-9]*[A-Z][A-Z0-9]*)(?:-\d+)?\b")
_CONTROLLER = re.compile(r"\bC\d(?:-(?:high|low|plain))?\b")


def _glossary(blocks) -> list[Finding]:
    # a report without a glossary has its every symbol and term reported (one that uses
    # none needs none)
    syms, terms = glossary_entries(blocks)
    out, reported = [], set()
    for b in blocks:
        if b.sid == GLOSSARY or b.kind == "pre":
            continue
        for s in b.symbols:
            if s not in syms and ("sym", s) not in reported:
                reported.add(("sym", s))
                out.append(Finding("html", _where(b.section), "glossary",
                                   f"symbol {s} has no glossary entry"))
        text = re.sub(r"⟨m⟩", " ", b.text)
        used = set(_ACRONYM.findall(text)) | set(_CONTROLLER.findall(text))
        used = {u for u in used if u not in NAMES and u not in units.RULES_BY_UNIT
                and not re.fullmatch(r"[A-Z]\d*", u)}
        low = " " + text.lower() + " "
        used |= {t for t in TERMS if re.search(r"(?<![\w-])" + re.escape(t) + r"(?![\w-])", low)}
        for u in sorted(used):
            if u.lower() not in terms and ("term", u.lower()) not in reported:
                reported.add(("term", u.lower()))
                out.append(Finding("html", _where(b.section), "glossary",
                                   f"term {u!r} has no glossary entry"))
    return out


# ----------------------------------------------------------------------------- PDF
def lint_pdf(path) -> list[Finding]:
    """Every finding of the PDF report at ``path`` (its text; figures excluded)."""
    from eha_analysis.report import pdftext

    out = []
    pages = pdftext.lines(pdftext.runs(path))
    sentences: dict[str, str] = {}
    caps = []
    body = []  # (page, text of a body line)
    for page in sorted(pages):
        where = f"page {page}"
        previous = ""
        for line in pages[page]:
            prose, parts = [], []
            for r in line:
                if r.kind == "prose":
                    prose.append(r.text)
                    parts.append(r.text)
                elif r.kind == "math" and (not parts or parts[-1] != "⟨m⟩"):
                    parts.append("⟨m⟩")
            text = re.sub(r"\s+", " ", " ".join(parts)).strip()
            if not text:
                continue
            for rule, hit in _prose_findings(re.sub(r"⟨m⟩", " ", text)):
                out.append(Finding("pdf", where, rule, _clip(_around(text, hit))))
            # a table's header puts the units under the names: the line above is the context
            # of a table's line (set smaller than the body text), not of a line of prose
            small = max(r.size for r in line) < 9.5
            for rule, hit in unit_findings(text, previous if small else ""):
                out.append(Finding("pdf", where, rule, _clip(_around(text, hit))))
            previous = text
            m = _CAPTION.match(text)
            # the report's captions are numbered by section; a line that begins "Figure 5."
            # is a sentence about the paper's figure
            if m and line[0].kind == "prose" and "." in m.group(2):
                caps.append((m.group(1), m.group(2), where))
            # body text is 10 pt; a heading, caption or table line ends a paragraph
            body.append((page, text if 9.5 <= max(r.size for r in line) <= 10.5 else "¶"))
    _check_series(caps, "pdf", out)
    # sentences of the body text (10 pt lines joined page by page, hyphenation undone)
    joined = {}
    for page, text in body:
        joined.setdefault(page, []).append(text)
    for page, texts in joined.items():
        flow = re.sub(r"\u00ad\s*|(?<=[a-z])- (?=[a-z])", "", " ".join(texts))
        for s in re.split(r"\s*¶\s*|(?<=[.:;])\s+(?=[A-Z•])", flow):
            words = re.findall(r"\w+", s)
            if len(words) >= REPEAT_WORDS:
                key = " ".join(words).lower()
                if key in sentences:
                    out.append(Finding("pdf", f"page {page}", "repeated paragraph",
                                       _clip(s, 100) + f" (also on {sentences[key]})"))
                sentences.setdefault(key, f"page {page}")
    return out


def lint_report(html_path, pdf_path) -> list[Finding]:
    """The findings of both outputs of a built report (empty: a clean report)."""
    page = Path(html_path).read_text(encoding="utf-8")
    return lint_html(page) + lint_pdf(pdf_path)


def summary(findings) -> str:
    """The findings as text, one a line, headed by their count."""
    if not findings:
        return "report lint: 0 findings"
    return (f"report lint: {len(findings)} finding(s)\n"
            + "\n".join(f"  {f}" for f in findings))
