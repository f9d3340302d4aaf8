"""Table 2 rows, ranking and the explanations of values far from the paper's."""

import pytest

from eha_analysis import comparison
from eha_analysis.params import Config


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


def test_explanations_exactly_for_values_beyond_3x():
    calls = []

    def run(cfg, name, **kw):  # stands in for simulate: records the diagnostic runs
        calls.append((name, cfg.plant.D_p, kw))

        class R:
            def metrics(self):
                return {"e_max_m": 1e-3, "e_1_mm_s": 10.0, "e_s_m": 1e-5}
        return R()

    cfg = Config()
    rows = fake_rows({"C1-high": 2.9, "C1-low": 1.0, "C2": 0.5, "C4": 7.0, "C5": 1.0})
    notes = comparison.explain(cfg, rows, run=run)
    assert {(n.controller, n.metric) for n in notes} == {("C4", k) for k in comparison.KEYS}
    # the PID diagnostic reruns C4 at the D_p that the paper's e_max implies (error ~ 1/D_p)
    assert calls[0][0] == "C4" and calls[0][1] == pytest.approx(7.0 * cfg.plant.D_p)
    assert "1.12e-06 m^3/rad" in notes[0].text


def test_error_by_window_separates_the_events():
    import numpy as np

    cfg = Config()  # events: load onset 1 s, load jump 15 s, shock 20 s; windows of 1 s

    class Run:
        time = np.arange(0, 30.001, 0.001)
        z1 = np.where((time >= 15.0) & (time < 15.2), 3e-4, 2e-6)

    w = comparison.error_by_window(cfg, Run())
    assert w == {"events_m": 3e-4, "smooth_m": 2e-6}
    assert comparison.event_windows(cfg) == [(1.0, 2.0), (15.0, 16.0), (20.0, 21.0)]
