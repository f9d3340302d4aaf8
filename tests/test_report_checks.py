"""The report's theorem-check and Monte Carlo sections: a --quick build of just those two."""

import csv
import json

import pytest

from eha_analysis.analysis import theorem1, theorem2
from eha_analysis.core.params import Config
from eha_analysis.report import SECTIONS, Table, build_report
from eha_analysis.report.blocks import fmt_number
from eha_analysis.report.sections.montecarlo import MC_CONTROLLERS, MC_N
from eha_analysis.report.sections.theorems import THEOREM_CONTROLLER

IDS = ("theorems", "montecarlo")  # ctx.runs() (the Table 2 runs) is computed lazily


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    out = tmp_path_factory.mktemp("report_checks")
    # with the glossary: the report lint requires an entry for every symbol and term used
    specs = [s for s in SECTIONS if s.id in IDS + ("glossary",)]
    assert [s.id for s in specs] == list(IDS) + ["glossary"]
    return build_report(Config(), out, quick=True, progress=False, specs=specs)


def _section(built, sid):
    return next(s for s in built.sections if s.id == sid)


def _tables(sec):
    return {b.id: b for b in sec.blocks if isinstance(b, Table)}


def test_sections_ok(built):
    for sid in IDS:
        s = _section(built, sid)
        assert s.status == "ok", s.error
    assert built.ok


def test_theorem1_tables_equal_theorems_module(built):
    run = built.context.runs()[THEOREM_CONTROLLER]
    res = theorem1.theorem1_check(run)
    tables = _tables(_section(built, "theorems"))
    for o in res.observers:
        t = tables[f"theorem1_{o.name}"]
        names = [c.name for c in t.columns]
        assert any("M / \\alpha_{2}" in n for n in names)           # Theorem 1 bound
        assert any(n.startswith("rigorous bound (") for n in names)  # as implemented
        assert any("measured" in n for n in names) and "at" in names
        # per segment: the theorem as stated (continuous) and the 1 kHz implementation
        assert len(t.rows) == 2 * len(o.segments)
        for i, sg in enumerate(o.segments):
            c, d = t.rows[2 * i], t.rows[2 * i + 1]
            assert c[3] == "continuous" and d[3] == "1000 Hz"
            assert c[4:8] == [sg.continuous["M"], sg.continuous["bound"],
                              sg.continuous["measured"], sg.continuous["measured_at_s"]]
            assert d[1:8] == [sg.start_s, sg.end_s, "1000 Hz", sg.M, sg.theorem1_bound,
                              sg.measured, sg.measured_at_s]
            assert c[9] == ("pass" if sg.continuous["holds"] else "fail")
            assert [d[9], d[11]] == ["pass" if sg.holds[k] else "fail"
                                     for k in ("theorem1", "discrete")]
            assert d[10] == sg.discrete_bound
        # the same numbers in the CSV, and the JSON of the section
        with open(built.out / "results" / f"theorem1_{o.name}.csv") as fh:
            rows = list(csv.reader(fh))
        assert float(rows[2][6]) == pytest.approx(o.segments[0].measured, rel=1e-12)
    saved = json.loads((built.out / "results" / "theorem1.json").read_text())
    assert saved["observers"][0]["measured"] == pytest.approx(res.observers[0].measured,
                                                              rel=1e-12)
    assert saved["validity"]["condition_discrete"] == res.validity["condition_discrete"]
    t2 = json.loads((built.out / "results" / "theorem2.json").read_text())
    assert t2["max_violation"] == pytest.approx(theorem2.theorem2_check(run).max_violation,
                                                rel=1e-12)
    for stem in ("theorem1_errors", "theorem1_gain_study_map", "theorem2_lyapunov"):
        assert (built.out / "results" / f"{stem}.svg").exists(), stem


def test_montecarlo_table_has_n_runs(built):
    n = MC_N[True]
    t = _tables(_section(built, "montecarlo"))["mc_statistics"]
    assert len(t.rows) == 3 * len(MC_CONTROLLERS)
    for row in t.rows:
        assert row[0] in MC_CONTROLLERS
        assert row[2] + row[3] == n                     # ok + diverged = N
        if row[2]:
            med, lo, hi, p95, mx = row[4], row[5], row[6], row[7], row[10]
            assert lo <= med <= hi and med <= p95 <= mx
    saved = json.loads((built.out / "results" / "montecarlo.json").read_text())
    for c in MC_CONTROLLERS:
        s = saved["summaries"][c]
        assert s["n"] == s["n_done"] == n and s["duration_s"] == 3.0
        lines = (built.out / "results" / "montecarlo" / c / "runs.jsonl").read_text()
        assert len(lines.splitlines()) == n
    assert {"mc_distributions", "mc_worst", "mc_rank_correlations", "mc_mean_ci"} <= set(
        _tables(_section(built, "montecarlo")))


def test_pdf_and_html_show_the_theorem1_table(built):
    pypdf = pytest.importorskip("pypdf")
    res = theorem1.theorem1_check(built.context.runs()[THEOREM_CONTROLLER])
    reader = pypdf.PdfReader(built.out / "eha_report.pdf")
    text = "\n".join(p.extract_text() for p in reader.pages)
    page = (built.out / "eha_report.html").read_text(encoding="utf-8")
    assert "Theorem 1 and Theorem 2 checks" in text and "Monte Carlo summary" in text
    for o in res.observers:
        th = o.verdicts["theorem"]
        for v in (o.M, o.theorem1_bound, o.discrete_bound, o.measured, th["measured"],
                  th["bound"]):
            assert fmt_number(v, 4) in text, (o.name, v)
            assert fmt_number(v, 4) in page, (o.name, v)
    assert 'id="tab-theorem1_load"' in page and 'id="tab-mc_statistics"' in page
