"""The text of the report's PDF, run by run, with its page, position, font and size.

A small reader of the content streams Typst writes (``q ... cm BT /f Tf ... Tm [...] TJ ET
Q``; fonts are Type0 / Identity-H with a ``ToUnicode`` map): :mod:`pypdf` opens the file and
decompresses the streams, and one regular expression walks each page's operators. It is about
four times faster than :meth:`pypdf.PageObject.extract_text` on the report (1.4 s against
5.4 s for 51 pages here), which matters because the report lint reads the PDF on every build;
``tests/test_report_lint.py`` checks that it gives pypdf's text.

Figures (SVG drawn by Typst, mostly as form XObjects) are not read: their text is the
figures', which the lint reads from the HTML's SVG instead (:attr:`Run.kind` marks the
figure text Typst puts on the page itself).
"""

from __future__ import annotations

import re
import sys
from array import array
from dataclasses import dataclass

#: A string operand, or one of the operators the reader follows (the text matrices, the
#: graphics state, the font, the text-showing operators), each operator preceded by a
#: delimiter or the stream's start and followed by one. Every alternative starts with a
#: character of its own (an operator's preceding one is looked behind from its second), so
#: the regular expression skips the figures' path data by the first characters alone.
_OP_END = rb"(?![^\s\[(/<])"
_TOKEN = re.compile(rb"\((?:[^()\\]|\\.)*\)|<[0-9A-Fa-f]+>"
                    rb"|c(?<![^\s\]>)]c)m" + _OP_END + rb"|T(?<![^\s\]>)]T)[mfJj]" + _OP_END
                    + rb"|q(?<![^\s\]>)]q)" + _OP_END + rb"|Q(?<![^\s\]>)]Q)" + _OP_END, re.S)
_OPERAND = re.compile(rb"/[^\s/\[\]()<>]+|[-+]?(?:\d+\.?\d*|\.\d+)")


@dataclass(frozen=True)
class Run:
    """One text-showing operation: page (from 1), baseline position [pt from the page's
    lower left], font (its PostScript name without the subset prefix), size [pt], text."""

    page: int
    x: float
    y: float
    font: str
    size: float
    text: str

    @property
    def kind(self) -> str:
        """``code`` (a monospaced font), ``math`` (a math font), ``figure`` (DejaVu Sans, the
        figures' font: Typst draws some SVG text on the page itself) or ``prose``."""
        if "Mono" in self.font:
            return "code"
        if "Math" in self.font:
            return "math"
        if self.font.startswith("DejaVuSans"):
            return "figure"
        return "prose"


def _to_unicode(font) -> dict:
    """glyph code -> text of a font's ``ToUnicode`` CMap (bfchar and bfrange entries)."""
    stream = font.get("/ToUnicode")
    out = {}
    if stream is None:
        return out
    data = stream.get_object().get_data().decode("latin-1")
    for block in re.findall(r"beginbfchar(.*?)endbfchar", data, re.S):
        for code, text in re.findall(r"<([0-9A-Fa-f]+)>\s*<([0-9A-Fa-f]*)>", block):
            out[int(code, 16)] = bytes.fromhex(text).decode("utf-16-be", "replace")
    for block in re.findall(r"beginbfrange(.*?)endbfrange", data, re.S):
        for lo, hi, base in re.findall(r"<([0-9A-Fa-f]+)>\s*<([0-9A-Fa-f]+)>\s*<([0-9A-Fa-f]+)>",
                                       block):
            lo, hi, base = int(lo, 16), int(hi, 16), int(base, 16)
            out.update({k: chr(base + k - lo) for k in range(lo, hi + 1)})
    return out


#: A literal string's escapes (PDF 1.7, 7.3.4.2): a named one, an octal code, or a line break.
_ESCAPE = re.compile(rb"\\(?:([nrtbf()\\])|([0-7]{1,3})|(\r\n|\r|\n))")
_NAMED = {b"n": b"\n", b"r": b"\r", b"t": b"\t", b"b": b"\b", b"f": b"\f", b"(": b"(", b")": b")",
          b"\\": b"\\"}


def _unescape(m) -> bytes:
    if m.group(1):
        return _NAMED[m.group(1)]
    if m.group(2):
        return bytes([int(m.group(2), 8) & 0xFF])
    return b""


def _decode(operand: bytes, cmap: dict) -> str:
    if operand[:1] == b"(":
        raw = _ESCAPE.sub(_unescape, operand[1:-1])
    else:
        raw = bytes.fromhex(operand[1:-1].decode("ascii"))
    codes = array("H", raw[:len(raw) - len(raw) % 2])
    if sys.byteorder == "little":
        codes.byteswap()
    return "".join([cmap.get(c, "") for c in codes])


def runs(path) -> list[Run]:
    """Every text run of the PDF at ``path``, page by page, in content-stream order."""
    import pypdf

    out = []
    # the text of a string operand in a font, for the whole file: tick labels and words
    # repeat page by page; each font's map read once (``cmaps`` keeps them, and so their
    # ids, alive while ``decoded`` is keyed by them)
    decoded, cmaps = {}, {}
    for number, page in enumerate(pypdf.PdfReader(str(path)).pages, 1):
        fonts = {}
        for name, ref in (page["/Resources"].get("/Font") or {}).items():
            font = ref.get_object()
            key = (ref.idnum, ref.generation) if hasattr(ref, "idnum") else ("page", number, name)
            if key not in cmaps:
                cmaps[key] = _to_unicode(font)
            fonts[name.encode()] = (str(font.get("/BaseFont", "")).split("+")[-1], cmaps[key])
        data = page.get_contents().get_data()
        ctm, stack, font, size = (1.0, 0.0, 0.0, 1.0, 0.0, 0.0), [], ("?", {}), 0.0
        tm, strings, prev = (1.0, 0.0, 0.0, 1.0, 0.0, 0.0), [], 0
        for m in _TOKEN.finditer(data):
            op = m.group(0)
            if op[0] in b"(<":  # a string operand
                strings.append(op)
                continue
            if op == b"q":
                stack.append(ctm)
            elif op == b"Q":
                ctm = stack.pop() if stack else ctm
            elif op in (b"cm", b"Tm"):
                a, b, c, d, e, f = (float(v) for v in _OPERAND.findall(data, prev, m.start())[-6:])
                if op == b"Tm":
                    tm = (a, b, c, d, e, f)
                else:
                    A, B, C, D, E, F = ctm
                    ctm = (a * A + b * C, a * B + b * D, c * A + d * C, c * B + d * D,
                           e * A + f * C + E, e * B + f * D + F)
            elif op == b"Tf":
                name, sz = _OPERAND.findall(data, prev, m.start())[-2:]
                font, size = fonts.get(name, ("?", {})), float(sz)
            else:  # TJ, Tj
                cmap = font[1]
                parts = []
                for s in strings:
                    key = (s, id(cmap))
                    if (t := decoded.get(key)) is None:
                        t = decoded[key] = _decode(s, cmap)
                    parts.append(t)
                text = "".join(parts)
                x = tm[4] * ctm[0] + tm[5] * ctm[2] + ctm[4]
                y = tm[4] * ctm[1] + tm[5] * ctm[3] + ctm[5]
                out.append(Run(number, round(x, 2), round(y, 2), font[0],
                               round(size * abs(ctm[3] * tm[3]), 2), text))
            strings, prev = [], m.end()
    return out


def lines(all_runs) -> dict[int, list[list[Run]]]:
    """The runs grouped into lines per page, top to bottom, each line left to right: runs
    whose baselines follow each other within 2.5 pt are one line (sub- and superscripts join
    their line; lines of text are 9 pt or more apart)."""
    pages: dict[int, list[Run]] = {}
    for r in all_runs:
        pages.setdefault(r.page, []).append(r)
    out = {}
    for page, rs in pages.items():
        rs = sorted(rs, key=lambda r: -r.y)
        groups, cur, last = [], [], None
        for r in rs:
            if cur and last - r.y > 2.5:
                groups.append(sorted(cur, key=lambda q: q.x))
                cur = []
            last = r.y
            cur.append(r)
        if cur:
            groups.append(sorted(cur, key=lambda q: q.x))
        out[page] = groups
    return out
