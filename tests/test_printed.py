"""What the paper prints: every printed value is quoted from the paper's excerpts in the
repository, and no claim shows a "paper" number that is not one of them."""

import math
from pathlib import Path

import pytest

from eha_analysis.analysis import printed
from eha_analysis.analysis.table2 import PAPER_TABLE2, paper_row

EXCERPTS = Path(__file__).resolve().parent.parent / "docs" / "paper-excerpts.md"


def test_every_printed_value_is_quoted_from_the_paper():
    text = EXCERPTS.read_text(encoding="utf-8")
    assert len(printed.PRINTED) >= 20
    for p in printed.PRINTED.values():
        assert p.quote in text, f"{p.key}: quote not in docs/paper-excerpts.md"
        assert p.as_printed in p.quote, f"{p.key}: {p.as_printed!r} not in its quote"
        assert printed.parse(p.as_printed) == p.value, p.key
        assert p.where and p.unit, p.key


@pytest.mark.parametrize("token, value", [("0.538", 0.538), ("5×10^{-5}", 5e-5),
                                          ("9.5 imes10^{-7}", 9.5e-7), ("3 imes 10^{-4}", 3e-4),
                                          ("125", 125.0)])
def test_printed_tokens_read_as_their_numbers(token, value):
    assert printed.parse(token) == value


def test_a_number_that_is_not_printed_is_refused():
    with pytest.raises(ValueError):
        printed.parse("about 5e-3")
    assert printed.is_printed(0.538e-3)  # ||e||_1 in m s
    assert printed.is_printed(5e-5) and printed.is_printed(300.0)
    assert not printed.is_printed(2.0)  # Figure 5's factor is ours
    assert not printed.is_printed(1.25)


def test_table2_is_the_printed_table():
    assert PAPER_TABLE2 == printed.TABLE2
    assert PAPER_TABLE2["C1-low"] == (1.5e-3, 19.172, 3.5e-5)
    assert paper_row("C4")["e_1_m_s"] == pytest.approx(0.125)


def test_no_claim_shows_a_paper_number_the_paper_does_not_print(quick_report):
    from eha_analysis.report.sections.findings import all_claims

    cl = all_claims(quick_report.result.context)
    numeric = [c for c in cl if isinstance(c.paper, (int, float))]
    assert len(numeric) >= 15  # the 15 cells of Table 2
    for c in numeric:
        assert math.isfinite(c.paper) and printed.is_printed(c.paper), (c.id, c.paper)
    for c in cl:
        if isinstance(c.paper, str) and c.id.startswith("figure6."):
            # Figure 6's magnitudes as printed, with the printed unit (N, (N m)/s), not ours
            p = printed.PRINTED[c.id]
            value, unit = c.paper.split(" ", 1)
            assert printed.is_printed(float(value)) and float(value) == p.value, c.paper
            assert unit == p.unit.split(" (")[0] and unit != c.unit, c.paper
        elif isinstance(c.paper, str):  # the paper's order of Table 2's printed rows
            assert c.id.startswith("ranking."), c.id
        if c.kind == "ours":
            assert c.paper is None, c.id
