"""Which conclusions survive the unknowns: the study of the scenario assumptions."""

import dataclasses
import json
import math
import re

import pytest
from conftest import FULL

from eha_analysis.analysis import robustness
from eha_analysis.analysis.table2 import paper_row
from eha_analysis.core.params import Config
from eha_analysis.infra.plotting import check_figure


def test_every_assumption_is_documented_and_every_level_is_a_valid_parameter_set():
    cfg = Config()
    keys = [a.key for a in robustness.ASSUMPTIONS]
    assert len(keys) == len(set(keys))
    for a in robustness.ASSUMPTIONS:
        assert a.why and a.label and a.levels and a.nominal not in a.levels
        for path in a.paths:  # the nominal is our value of the parameter (or a factor 1)
            obj = cfg
            for part in path.split("."):
                obj = getattr(obj, part)
            assert a.nominal == (1.0 if a.scale else pytest.approx(obj)), (a.key, path)
        for v in a.levels:
            cfg.with_overrides(a.overrides(cfg, v))
    # the paper prints the load and the disturbances' formulas; it gives no trajectory,
    # no shock size, no D_p
    missing = {a.key: a.missing for a in robustness.ASSUMPTIONS}
    assert missing["load"] == "" and missing["D_p"] and missing["shock"] and \
        missing["move_duration"]
    d2 = next(a for a in robustness.ASSUMPTIONS if a.key == "d2")
    ov = d2.overrides(cfg, 2.0)["scenario"]["d2"]
    assert ov == {"offset": 2 * cfg.scenario.d2.offset, "amplitude": 2 * cfg.scenario.d2.amplitude}


def _metrics(value):
    return {"status": "ok", "e_max_m": value, "e_1_m_s": value, "e_s_m": value,
            "e_F_m": value}


def test_a_conclusion_depends_only_on_the_assumptions_that_change_it():
    """Synthetic runs: C4's cells move with D_p and cross the 1.25x band, C1-high stays best
    on every metric: the cells of C4 depend on D_p, the rankings are robust."""
    names = ("C1-high", "C4")
    a_dp = robustness.ASSUMPTIONS[-1]
    a_ld = next(a for a in robustness.ASSUMPTIONS if a.key == "load")
    p4, p1 = paper_row("C4")["e_max_m"], paper_row("C1-high")["e_max_m"]
    nominal = {"C1-high": _metrics(p1), "C4": _metrics(3 * p4)}
    levels = {a_dp.key: [(v, {"C1-high": _metrics(p1), "C4": _metrics(3 * p4 * 1.6e-7 / v)})
                         for v in a_dp.levels],
              a_ld.key: [(v, nominal) for v in a_ld.levels]}
    st = robustness.Study((a_ld, a_dp), names, nominal, levels)
    st.conclude()
    assert st.conclusion("table2.C4.e_max_m") == f"depends on {a_dp.label}"
    assert st.conclusions["table2.C4.e_max_m"]["depends_on"]["D_p"]["values"] == [4e-7, 8e-7, 1.2e-6]
    assert st.conclusion("table2.C1-high.e_max_m") == "robust"
    assert st.conclusion("ranking.C1_high_best.e_max_m") == "robust"
    assert st.conclusion("ranking.C4_worst.e_max_m") == "robust"
    assert st.conclusion("not.a.claim") is None
    assert st.runs == 2 * (1 + 4 + 4)
    # a diverged run changes a conclusion too
    bad = dict(levels)
    bad[a_ld.key] = [(100.0, {"C1-high": {"status": "diverged"}, "C4": _metrics(3 * p4)})]
    st2 = robustness.Study((a_ld, a_dp), names, nominal, bad)
    st2.conclude()
    assert st2.conclusion("table2.C1-high.e_max_m").startswith("depends on load amplitude")


@pytest.fixture(scope="module")
def dp_study():
    """The study over D_p alone (all of them with EHA_FULL), the paper's 30 s runs."""
    assumptions = robustness.ASSUMPTIONS if FULL else (robustness.ASSUMPTIONS[-1],)
    return robustness.study(Config(), assumptions=assumptions, workers=1)


def test_the_pid_row_depends_on_d_p_and_c1_compensates_it(dp_study):
    """The PID's loop gain is kP D_p / A_1, so C4's ||e||_max scales as 1/D_p and reaches the
    paper's value inside the range; C1 and C2 divide by D_p in their law."""
    st = dp_study
    r = dict(st.ratios("C4", "e_max_m")["D_p"])
    assert r[1.2e-6] == pytest.approx(r[1.6e-7] * 1.6e-7 / 1.2e-6, rel=0.15)
    assert "pump displacement" in st.conclusion("table2.C4.e_max_m")
    for name in ("C1-high", "C2"):
        vals = [x for _, x in st.ratios(name, "e_max_m")["D_p"]]
        assert max(vals) / min(vals) < 1.25, name
    # Figure 5's claim (C2's pump speed, against its run without the shock, >= 2x C1-high's
    # time to settle) at every level: measured 3.0x
    f5 = st.conclusions["figure5.shock"]
    assert f5["nominal"] is True and f5["depends_on"] == {}
    assert st.figure5["nominal"] == pytest.approx(3.0, rel=0.05)
    assert all(r >= 2.0 for _, r in st.figure5["D_p"]), st.figure5["D_p"]
    doc = st.to_dict()
    json.dumps(doc, allow_nan=False)
    assert doc["runs"] == st.runs and set(doc["verdicts"]) == set(st.conclusions)
    assert all(math.isfinite(m["e_max_m"]) for m in doc["nominal"].values())


def test_the_tornado_reads(dp_study):
    from eha_analysis.figures.robustness import order, tornado_figure

    fig = tornado_figure(dp_study)
    assert check_figure(fig) == []
    assert order(dp_study)[0] == "D_p" or FULL


def test_the_unknowns_command(run_cli, tmp_path):
    code, out, err = run_cli("unknowns", "--duration", "1.5", "--workers", "1", "--json",
                             "--out", tmp_path)
    assert code == 0, err
    d = json.loads(out)
    assert {"assumptions", "conclusions", "verdicts", "runs", "wall_s"} <= set(d)
    assert d["runs"] == 5 * (1 + sum(len(a.levels) for a in robustness.ASSUMPTIONS))
    assert (tmp_path / "robustness_tornado.svg").stat().st_size > 1000
    assert json.loads((tmp_path / "robustness.json").read_text())["runs"] == d["runs"]
    code, out, err = run_cli("unknowns", "--duration", "-1")
    assert code == 2 and err.startswith("error: ") and err.count("\n") == 1


def test_study_rejects_a_level_outside_the_parameter_range():
    bad = dataclasses.replace(robustness.ASSUMPTIONS[-1], levels=(-1.0,))
    with pytest.raises(Exception, match="assumption D_p = -1"):
        robustness.study(Config(), assumptions=(bad,), duration=0.01, workers=1)


def test_the_findings_read_the_study_back_from_the_other_build_process(tmp_path, dp_study):
    """The builder gives the study's section the second process; the findings (built last, in
    the first) read it back from results/robustness.json: the same conclusions."""
    from eha_analysis.infra.files import write_json
    from eha_analysis.report.context import Context

    back = robustness.Study.from_dict(json.loads(json.dumps(dp_study.to_dict())))
    assert back.conclusions == dp_study.conclusions and back.runs == dp_study.runs
    ctx = Context(Config(), tmp_path, progress=False)
    write_json(ctx.results / "robustness.json", dp_study.to_dict())
    got = ctx.robustness()
    assert {c: got.conclusion(c) for c in got.conclusions} == \
        {c: dp_study.conclusion(c) for c in dp_study.conclusions}


def test_unknowns_with_a_diverging_run_printed_nan_in_its_json(run_cli, tmp_path):
    # fuzz campaign, seed 31: a Δd̃2 decay of 703 1/s makes runs of the study diverge with a
    # non-finite state, whose reason the JSON keeps: it read 'state: x1=nan, ...'
    params = tmp_path / "decay.toml"
    params.write_text("[scenario.d2]\ndecay = 703\n")
    code, out, err = run_cli("unknowns", "--json", "--workers", "1", "--duration", "0.05",
                             "--params", params)
    assert code == 0, err
    d = json.loads(out)
    reasons = [r for r in _strings(d) if "diverged at t =" in r]
    assert reasons and all("x1=not a number" in r for r in reasons)
    assert not re.search(r"(?<![A-Za-z_])(nan|NaN)(?![A-Za-z_])", out)


def _strings(doc):
    if isinstance(doc, str):
        yield doc
    elif isinstance(doc, dict):
        for v in doc.values():
            yield from _strings(v)
    elif isinstance(doc, list):
        for v in doc:
            yield from _strings(v)
