"""The findings: every checked claim is built from the result objects, so a changed result
changes its verdict; the findings section, first in the report, shows them with links."""

import copy
import dataclasses
import json

import numpy as np
import pytest

from eha_analysis.analysis import claims, theorem1
from eha_analysis.analysis.table2 import FACTOR, assess, paper_row


@pytest.fixture(scope="module")
def results(quick_report):
    """The result objects of the session's quick report (its build context's cache)."""
    ctx = quick_report.result.context
    t1, t2 = ctx.theorem_checks()
    return ctx.cfg, ctx.assessment(), ctx.runs(), t1, t2, ctx.loops()


@pytest.fixture(scope="module")
def all_claims(quick_report):
    from eha_analysis.report.sections.findings import all_claims

    return all_claims(quick_report.result.context)


def _by_id(cl):
    return {c.id: c for c in cl}


def test_findings_section_is_first_and_matches_the_claims(quick_report, all_claims):
    res = quick_report.result
    assert res.sections[0].id == "findings" and res.sections[-1].id == "provenance"
    cl = all_claims
    saved = json.loads((res.out / "results" / "findings.json").read_text())
    assert [c["id"] for c in saved["claims"]] == [c.id for c in cl]
    assert [c["verdict"] for c in saved["claims"]] == [c.verdict for c in cl]
    assert saved["counts"] == claims.counts(cl)
    assert saved["counts_by_kind"]["paper"] == claims.counts(cl, "paper")
    assert res.sections[0].verdict == claims.verdict_of([c for c in cl if c.kind == "paper"])
    assert len(saved["findings"]) == 6
    # the summary and the headline counts of both kinds open the section
    first = [b.text for b in res.sections[0].blocks[:3] if hasattr(b, "text")]
    assert any(t.startswith("**Summary.**") for t in first)
    assert any(claims.headline(cl) in t for t in first)
    # every Table 2 cell, the rankings, both readings of Theorem 1 per observer, Theorem 2,
    # Figures 5/6, the loops
    ids = {c.id for c in cl}
    assert sum(i.startswith("table2.") for i in ids) == 15
    for i in ("theorem1.load.theorem", "theorem1.comp.theorem", "theorem1.load.implementation",
              "theorem1.comp.implementation", "theorem1.euler_margin", "theorem2",
              "theorem2.z3_over_mL", "theorem2.well_posed", "figure5.shock", "figure6.e4",
              "figure6.e5", "loops.stable", "loops.delay_margin", "ranking.C4_worst.e_max_m",
              "x5_fraction"):
        assert i in ids, i
    # the study of the assumptions fills the robustness column of every cell and ranking
    for c in cl:
        if c.id.startswith(("table2.", "ranking.")):
            assert c.robustness == "robust" or c.robustness.startswith("depends on "), c.id
    page = (res.out / "eha_report.html").read_text(encoding="utf-8")
    # the findings table links each claim to its evidence, and the anchors exist
    for c in cl:
        assert f'href="#{c.evidence}"' in page and f'id="{c.evidence}"' in page, c.evidence
    # the findings come before Table 2 in the page, provenance last
    assert page.index('id="sec-findings"') < page.index('id="sec-table2"') < \
        page.index('id="sec-provenance"')


def test_table2_claims_follow_the_runs(results):
    """Scaling a run's tracking error to the paper's value turns its cell into 'holds'."""
    cfg, a, runs, *_ = results
    before = _by_id(claims.table2_claims(a))["table2.C1-high.e_max_m"]
    assert before.ours == runs["C1-high"].metrics()["e_max_m"]
    assert before.paper == paper_row("C1-high")["e_max_m"]
    ratio = before.ours / before.paper
    if abs(np.log(ratio)) <= np.log(FACTOR):
        pytest.skip("already within the factor in this build")
    changed = dict(runs)
    r = copy.deepcopy(runs["C1-high"])
    # move the piston so that z1 = x1 - x1d is scaled to hit the paper's e_max exactly
    r.signals["x1"] = r.signals["x1d"] + r.z1 / ratio
    changed["C1-high"] = r
    after = _by_id(claims.table2_claims(assess(cfg, changed, progress=False)))
    assert after["table2.C1-high.e_max_m"].ours == pytest.approx(before.paper, rel=1e-9)
    assert after["table2.C1-high.e_max_m"].verdict == "holds"
    assert before.verdict != "holds"


def test_theorem1_claim_follows_the_observer_error(results):
    """An estimate made worse by an offset above the bound (from 2 s on) makes Theorem 1 fail."""
    cfg, a, runs, t1, t2, loops = results
    run = copy.deepcopy(runs["C1-high"])
    bound = next(o for o in t1.observers if o.name == "comp").theorem1_bound
    run.signals["x5h"] = run.signals["x5h"] + 10 * bound * (run.time >= 2.0)
    t1_bad = theorem1.theorem1_check(run)
    c = _by_id(claims.theorem_claims(t1_bad, t2))["theorem1.comp.implementation"]
    assert c.ours > 10 * bound * 0.9
    assert c.verdict == "fails"


def test_figure6_claim_follows_the_error_level(results):
    """e4 about the paper's 5e-3 N/kg holds; the same run with the error times 100 is open."""
    cfg, a, runs, *_ = results
    run = runs["C1-high"]
    c = _by_id(claims.figure_claims(cfg, runs))["figure6.e4"]
    e4 = run.estimation_errors()["e4"]
    assert c.ours == pytest.approx(claims.away_from_events(cfg, run, e4))
    scaled = copy.deepcopy(run)
    scaled.signals["x4h"] = scaled.signals["x4"] - 100 * e4 * (5e-3 / max(c.ours, 1e-12))
    c2 = _by_id(claims.figure_claims(cfg, {**runs, "C1-high": scaled}))["figure6.e4"]
    assert c2.ours == pytest.approx(100 * 5e-3, rel=1e-6)
    assert c2.verdict == "open"


def test_loop_claims_follow_the_margins(results):
    *_, loops = results
    ok = _by_id(claims.loop_claims(loops))
    worst = min(loops.results, key=lambda r: r.delay_margin_s)
    assert ok["loops.delay_margin"].ours == pytest.approx(1e3 * worst.delay_margin_s)
    thin = copy.copy(loops)
    thin.results = [dataclasses.replace(r, delay_margin_s=0.5 * r.dt) for r in loops.results]
    assert _by_id(claims.loop_claims(thin))["loops.delay_margin"].verdict == "fails"
    unstable = copy.copy(loops)
    unstable.results = [dataclasses.replace(loops.results[0], stable=False)] + \
        list(loops.results[1:])
    assert _by_id(claims.loop_claims(unstable))["loops.stable"].verdict == "fails"


def test_verdict_of_a_group():
    def c(v):
        return claims.Claim("x", "t", "paper", "Table 2", "c", 1.0, 1.0, "", v, "e")
    assert claims.verdict_of([]) is None
    assert claims.verdict_of([c("holds"), c("explained")]) == "explained"
    assert claims.verdict_of([c("explained"), c("partly explained")]) == "partly explained"
    assert claims.verdict_of([c("partly explained"), c("inconclusive")]) == "inconclusive"
    assert claims.verdict_of([c("inconclusive"), c("open")]) == "open"
    assert claims.verdict_of([c("holds"), c("open"), c("explained")]) == "open"
    assert claims.verdict_of([c("open"), c("fails")]) == "fails"
    assert claims.verdict_of([c("holds")]) == "holds"


def test_every_claim_says_its_kind_and_where(all_claims):
    """A claim of the paper names where the paper makes it; a check of ours has no paper
    value and states its criterion as ours."""
    assert {c.kind for c in all_claims} == set(claims.KINDS)
    for c in all_claims:
        assert c.verdict in claims.VERDICTS, c.id
        if c.kind == "paper":
            assert c.where.strip(), f"{c.id}: a paper claim without its place in the paper"
            assert any(w in c.where for w in ("Table", "Figure", "section", "Theorem")), c.id
        else:
            assert c.where == "" and c.paper is None, c.id
            assert "(ours" in c.criterion, f"{c.id}: {c.criterion!r}"


def test_headline_counts_the_two_kinds_apart(all_claims):
    text = claims.headline(all_claims)
    for kind, what in (("paper", "claims of the paper"), ("ours", "checks this workbench adds")):
        n = sum(c.kind == kind for c in all_claims)
        assert f"{n} {what}" in text


def test_figure5_measures_the_shock_against_the_run_without_it():
    """The shock's effect on the pump speed is w minus the same run's w without the shock:
    measured from w just before the shock, the retraction's own ramp (some 120 rad/s in the
    window) would dominate and make both controllers look alike."""
    from eha_analysis.core.params import Config
    from eha_analysis.simulation import engine

    cfg = Config()
    ratio, r = claims.figure5_ratio(cfg)
    assert ratio == pytest.approx(3.0, rel=0.05)  # C2 settles in 0.207 s, C1-high in 0.069 s
    assert r["C2"]["after_rad_s"] > 5 * r["C1-high"]["after_rad_s"]  # 4.66 and 0.410 rad/s
    assert r["C2"]["sign_changes"] <= 2  # an overshoot, not a fluctuation
    assert r["C2"]["excursion_rad_s"] == pytest.approx(r["C1-high"]["excursion_rad_s"], rel=0.1)
    raw = claims.shock_response(engine.simulate(cfg, "C2", duration=21.0), 20.0)
    assert raw["excursion_rad_s"] > 5 * r["C2"]["excursion_rad_s"]
    off = claims.without_shock(cfg)
    assert not off.scenario.shock.enabled and cfg.scenario.shock.enabled
