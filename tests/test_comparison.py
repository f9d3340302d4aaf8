"""Table 2 rows, ranking and the explanations of values far from the paper's."""

import pytest

from eha_analysis.analysis import table2 as comparison
from eha_analysis.core.params import Config


def fake_rows(scale):
    """Rows whose metrics are the paper's times a per-controller factor."""
    rows = []
    for name, f in scale.items():
        p = comparison.paper_row(name)
        m = {"e_max_m": f * p["e_max_m"], "e_1_m_s": f * p["e_1_m_s"], "e_s_m": f * p["e_s_m"],
             "e_F_m": f * p["e_s_m"]}
        m["e_1_mm_s"] = 1e3 * m["e_1_m_s"]
        rows.append({**comparison.row(name, m), "duration_s": 30.0})
    return rows


def test_ranking_verdicts():
    rows = fake_rows({"C1-high": 1.0, "C1-low": 1.0, "C2": 1.0, "C4": 1.0, "C5": 1.0})
    rk = comparison.ranking(rows)
    assert rk["e_max_m"]["order"] == ["C1-high", "C1-low", "C2", "C5", "C4"]
    assert rk["e_max_m"]["C1_high_best"] and rk["C4_worst_e_max"]
    rows = fake_rows({"C1-high": 100.0, "C1-low": 1.0, "C2": 1.0, "C4": 1.0, "C5": 1.0})
    assert not comparison.ranking(rows)["e_max_m"]["C1_high_best"]


@pytest.fixture(scope="module")
def paper_assessment():
    from eha_analysis.simulation.engine import simulate

    cfg = Config()
    runs = comparison.run_all(cfg, run=simulate, progress=False)
    return cfg, runs, comparison.assess(cfg, runs, progress=False)


def test_verdicts_on_the_paper_preset(paper_assessment):
    cfg, runs, a = paper_assessment
    v = {r["controller"]: r["verdict"] for r in a.rows}
    by = {r["controller"]: r for r in a.rows}
    # C2 with its robust terms reproduces the paper's row (measured 1.813e-3 m, 24.66 mm s)
    assert v["C2"] == {k: "matches" for k in comparison.KEYS}
    for key in ("e_max_m", "e_1_m_s"):
        assert abs(by["C2"]["ratio"][key] - 1) < 0.10
    # C4: the run at the D_p implied by the paper's e_max brings that cell within 1.25x, but
    # that D_p was fitted to the cell: a lead, never its explanation (the cell stays open)
    cells = {(c.controller, c.metric): c for c in a.cells}
    assert v["C4"]["e_max_m"] == "open"
    assert "A lead, not an explanation" in cells[("C4", "e_max_m")].text
    dp = a.diagnostics[comparison.DP_DIAGNOSTIC]
    assert dp.fitted_to == ("C4.e_max_m",)
    assert dp.values["D_p_m3_rad"] == pytest.approx(
        cfg.plant.D_p * by["C4"]["ratio"]["e_max_m"])
    assert comparison.within(dp.metrics["e_max_m"] / by["C4"]["paper"]["e_max_m"])
    assert not comparison.within(dp.metrics["e_1_m_s"] / by["C4"]["paper"]["e_1_m_s"])
    # C5: each fitted h0 fixes its own cell and not the other: leads, not explanations
    assert v["C5"]["e_max_m"] == v["C5"]["e_1_m_s"] == "open"
    for key in ("e_max_m", "e_1_m_s"):
        assert "A lead, not an explanation" in cells[("C5", key)].text
    # no cell is upgraded by a change fitted to it
    for c in a.cells:
        if c.diagnostic is not None:
            assert f"{c.controller}.{c.metric}" not in a.diagnostics[c.diagnostic].fitted_to
    # no single change brings a whole row within 1.25x
    assert a.counts()["explained"] == 0
    # the x5 fraction is a row diagnostic of both C1 rows
    for n in ("C1-high", "C1-low"):
        assert any(k.startswith("C1 with ") for k in a.knobs[n])
    assert sum(a.counts().values()) == 15
    for r in a.rows:
        # nothing happens before the move; the literal reading moves C2 (C2-plain: 5e-3 m)
        assert r["pre_move"]["z1_max_m"] == 0.0 and r["pre_move"]["w_swing_rad_s"] == 0.0
        assert r["pre_move"]["z1_max_m"] <= 0.5 * r["e_max_m"]
        assert not r["retraction"]["limit_cycle"]
    assert by["C2"]["pre_move_literal"]["z1_max_m"] > 1e-4
    plain = {(x["controller"], x["reading"]): x for x in a.variants}
    assert plain[("C2-plain", "literal")]["e_max_at_s"] < 1.0  # set before the move
    assert plain[("C2-plain", "ours")]["e_max_at_s"] > 1.0


def test_a_changed_result_changes_the_verdict(paper_assessment):
    from eha_analysis.simulation.engine import simulate

    cfg, runs, a = paper_assessment
    dp = a.diagnostics[comparison.DP_DIAGNOSTIC].values["D_p_m3_rad"]
    cfg2 = cfg.with_overrides({"plant": {"D_p": dp}})
    runs2 = dict(runs, C4=simulate(cfg2, "C4"))
    b = comparison.assess(cfg, runs2, progress=False)
    c4 = next(r for r in b.rows if r["controller"] == "C4")
    assert c4["verdict"]["e_max_m"] == "matches"  # 7.95e-3 m against 7.1e-3 m
    assert comparison.within(1.25) and comparison.within(0.8) and not comparison.within(1.26)


def test_limit_cycle_detector_flags_the_old_adrc_gains(cfg):
    import dataclasses

    from eha_analysis.simulation.controllers import paper_gains
    from eha_analysis.simulation.engine import simulate

    # near the old guess (its beta2 = 1e4 and kp = 30 are omega_o = 129.7, omega_c = 42.4)
    old = dataclasses.replace(paper_gains("C5"), omega_o=129.7, omega_c=42.4)
    osc = comparison.oscillation(simulate(cfg, "C5", gains=old), cfg)
    assert osc["limit_cycle"] and osc["index_rad_s"] > 10 * osc["threshold_rad_s"]
    ok = comparison.oscillation(simulate(cfg, "C5"), cfg)
    assert not ok["limit_cycle"] and ok["index_rad_s"] < 0.1 * ok["threshold_rad_s"]


def test_error_by_window_separates_the_events():
    import numpy as np

    cfg = Config()  # events: load onset 1 s, load jump 15 s, shock 20 s; windows of 1 s

    class Run:
        time = np.arange(0, 30.001, 0.001)
        z1 = np.where((time >= 15.0) & (time < 15.2), 3e-4, 2e-6)

    w = comparison.error_by_window(cfg, Run())
    assert w == {"events_m": 3e-4, "smooth_m": 2e-6}
    # one window of TRACKING_SETTLE_S after the end of each event (the shock lasts 50 ms)
    assert comparison.event_windows(cfg) == [(1.0, 2.0), (15.0, 16.0), (20.0, 21.05)]


def test_a_ranking_built_to_tie_is_inconclusive_with_the_perturbation_that_flips_it():
    """Two rows equal at the nominal run: the perturbation that puts C1-high behind flips
    "C1-high is best", so the claim is inconclusive and names it; with a clear lead it holds;
    with a clear deficit it fails."""
    vals = {"nominal": {"C1-high": 1.0, "C2": 1.0 + 1e-12, "C4": 5.0},
            "time shift -1 sample": {"C1-high": 0.99, "C2": 1.0, "C4": 5.0},
            "time shift +1 sample": {"C1-high": 1.01, "C2": 1.0, "C4": 5.0},
            "noise seed 1": {"C1-high": 1.0, "C2": 1.001, "C4": 5.0}}
    rb = comparison.robust_claim(vals, "C1-high", best=True)
    assert rb["nominal"] is True
    assert rb["verdict"] == "inconclusive"
    assert rb["flipped_by"] == "time shift +1 sample"
    assert rb["spread"]["C1-high"] == [0.99, 1.01]
    # every perturbation keeps the order, but the spreads overlap: still inconclusive
    close = {p: {"C1-high": 1.0 + d, "C2": 1.02 + d, "C4": 5.0}
             for p, d in (("nominal", 0.0), ("noise seed 1", 0.015), ("noise seed 2", -0.015))}
    rb = comparison.robust_claim(close, "C1-high")
    assert rb["verdict"] == "inconclusive"
    assert rb["flipped_by"] == "each cell moved by its spread"
    far = {p: {"C1-high": 1.0 * f, "C2": 2.0, "C4": 5.0 * f} for p, f in
           (("nominal", 1.0), ("noise seed 1", 1.1))}
    assert comparison.robust_claim(far, "C1-high")["verdict"] == "holds"
    assert comparison.robust_claim(far, "C2")["verdict"] == "fails"
    assert comparison.robust_claim(far, "C4", best=False)["verdict"] == "holds"


def test_shifted_metrics_read_the_piston_one_sample_off():
    import numpy as np

    class Run:
        time = np.arange(0.0, 1.0005, 0.001)
        signals = {"x1d": 0.02 * time, "x1": 0.02 * time}  # perfect tracking of a ramp

    m = comparison.shifted_metrics(Run(), 1)
    # x1[k+1] - x1d[k] = 0.02 m/s * 1 ms everywhere
    assert m["e_max_m"] == pytest.approx(2e-5, rel=1e-9)
    assert m["e_s_m"] == pytest.approx(2e-5, rel=1e-9)
    assert m["e_1_m_s"] == pytest.approx(2e-5 * 0.999, rel=1e-9)
    assert comparison.shifted_metrics(Run(), -1)["e_max_m"] == pytest.approx(2e-5, rel=1e-9)


def test_e_s_spread_and_rankings_under_the_perturbations(paper_assessment):
    """Every cell has a spread over the perturbations that contains its nominal value; the
    rankings are checked under every one of them."""
    cfg, runs, a = paper_assessment
    assert set(a.perturbations["C1-high"]) == set(comparison.PERTURBATIONS)
    for r in a.rows:
        for k in comparison.KEYS:
            lo, hi = r["spread"][k]
            assert lo <= r[k] <= hi
    rb = a.ranking["robust"]
    assert set(rb) == {f"C1_high_best.{k}" for k in comparison.KEYS + ("e_F_m",)} | {
        "C4_worst.e_max_m"}
    for x in rb.values():
        assert x["verdict"] in ("holds", "fails", "inconclusive")
        assert set(x["per_perturbation"]) == set(comparison.PERTURBATIONS)


def test_a_ranking_finer_than_a_sensor_resolves_is_inconclusive_not_failed(paper_assessment):
    """C1-high not first on a metric where it and the leader both lie below 1 um: the order
    is the model's, not one a position sensor could see, so the ranking claim is
    inconclusive (the paper's ||e||_s: C1-high's and C2's both below 1 um)."""
    from eha_analysis.analysis.claims.build import RESOLUTION_M, ranking_claims

    cfg, runs, a = paper_assessment
    by = {r["controller"]: r for r in a.rows}
    fine = 0
    for c in ranking_claims(a):
        if not c.id.startswith("ranking.C1_high_best."):
            continue
        key = c.id.split(".")[-1]
        lead = a.ranking[key]["order"][0]
        if lead != "C1-high" and max(by[lead][key], by["C1-high"][key]) < RESOLUTION_M:
            fine += 1
            assert c.verdict == "inconclusive", c.id
            assert "below a position sensor's resolution" in c.note
        elif "resolution" in c.evidence:
            raise AssertionError(f"{c.id}: a resolution note without sub-um values")
    assert fine >= 1  # the paper scenario has one: ||e||_s
