"""Report sections of the linear analysis, observer-pole study and sensitivity (quick build).

The three sections are built alone (``builder.build_sections`` with the specs filtered to
their ids) into a temporary directory; their tables are checked against the library.
"""

import csv
import math

import pytest

from eha_analysis.analysis import linear, margins, sensitivity
from eha_analysis.analysis import observer_study as studies_observer
from eha_analysis.core.params import Config
from eha_analysis.report import builder, html, pdf
from eha_analysis.report.blocks import Figure, Table, Text, fmt_number
from eha_analysis.report.context import SECTIONS, Context
from eha_analysis.report.sections import sensitivity as sensitivity_section
from eha_analysis.simulation import closedloop
from eha_analysis.simulation.run import simulator

IDS = ("linear", "observer_poles", "sensitivity")



@pytest.fixture(scope="module")
def built(tmp_path_factory):
    out = tmp_path_factory.mktemp("report_linear")
    ctx = Context(Config(), out, quick=True, progress=False)
    specs = [s for s in SECTIONS if s.id in IDS]
    sections = builder.build_sections(ctx, specs)
    builder.write_tables(ctx, sections)
    return ctx, {s.id: s for s in sections}


def _table(section, tid):
    return next(b for b in section.blocks if isinstance(b, Table) and b.id == tid)


def _text(section):
    return "\n".join(b.text for b in section.blocks if isinstance(b, Text))


def _csv(ctx, tid):
    with (ctx.results / f"{tid}.csv").open() as fh:
        return list(csv.reader(fh))[1:]


def _header(ctx, tid):
    with (ctx.results / f"{tid}.csv").open() as fh:
        return next(csv.reader(fh))


def test_sections_ok_and_render(built):
    ctx, secs = built
    for sid in IDS:
        assert secs[sid].status == "ok", secs[sid].error
    # every formula and inline math is inside the supported LaTeX subset (both renderers)
    page = html.render(list(secs.values()), ctx.results, "t", "s")
    assert page.count("<math") > 40
    pdf.source(list(secs.values()), "t", "s")
    for s in secs.values():
        for b in s.blocks:
            if isinstance(b, Figure):
                assert (ctx.results / f"{b.stem}.svg").exists(), b.stem
    assert closedloop.simulate.__module__ == "eha_analysis.simulation.closedloop"  # engine put back


def test_tables_and_columns(built):
    ctx, _ = built
    expect = {
        "linear_tf_mid": ["quantity", "unit", "control model", "full plant"],
        "linear_margins": ["controller", "$x_{1}$ [m]", "GM", "GM [dB]", "PM [°]"],
        "observer_poles": ["pole", "k", "real part", "imaginary part"],
        "observer_tracking": ["$\\varepsilon_{1}$ [ms]", "max $|z|$", "stable"],
        "sensitivity_static": ["parameter", "value", "unit"],
        "sensitivity_runs": ["parameter", "value", "unit", "controller", "e_max [m]"],
        "sensitivity_summary": ["parameter", "range", "runs"],
    }
    for tid, cols in expect.items():
        assert _header(ctx, tid)[:len(cols)] == cols, tid
    head = _header(ctx, "linear_stroke")
    assert head[0] == "$x_{1}$ [m]" and len(head) == 9
    for name in ("linear_tf_mid", "linear_stroke", "linear_margins", "linear_bode",
                 "observer_poles", "sensitivity_sweeps", "sensitivity_tornado"):
        assert (ctx.results / f"{name}.json").exists(), name
    for name in ("sensitivity_static", "sensitivity_runs", "sensitivity_summary"):
        assert (ctx.results / f"{name}.csv").exists(), name


def test_linear_numbers_are_the_library_values(built):
    ctx, secs = built
    cfg = ctx.cfg
    sec = secs["linear"]
    rows = {round(r[0], 9): r for r in _table(sec, "linear_stroke").rows}
    r = rows[0.15]
    ctl = linear.linearize(cfg, 0.15, "extend", "control").summary("w", "x1")
    full = linear.linearize(cfg, 0.15, "retract", "full").summary("w", "x1")
    assert r[1] == pytest.approx(ctl.natural_frequency_rad_s, rel=1e-9)
    assert r[2] == pytest.approx(ctl.damping, rel=1e-9)
    assert r[7] == pytest.approx(full.natural_frequency_rad_s, rel=1e-9)
    cf = linear.closed_form().evaluate(cfg.plant, 0.15)
    assert fmt_number(cf["natural_frequency"], 5) in _text(sec)
    rows = {(m[0], m[1]): m for m in _table(sec, "linear_margins").rows}
    assert set(c for c, _ in rows) == {"C1-high", "C1-low", "C2", "C4", "C5"}
    lr = margins.loop_analysis(cfg, "C1-high", 0.15)
    row = rows[("C1-high", 0.15)]
    assert row[4] == pytest.approx(lr.phase_margin_deg, rel=1e-9)
    assert row[8] == pytest.approx(lr.delay_margin_s, rel=1e-9)  # SI, shown per cell
    assert row[-1] is lr.stable
    assert "Negative phase margins of C1" in _text(sec) and "−0.6583" in _text(sec)


def test_observer_poles_at_the_paper_gains(built):
    _, secs = built
    rows = _table(secs["observer_poles"], "observer_poles").rows
    cont = sorted(r[2] for r in rows if r[0].startswith("continuous $s$ (eigenvalues"))
    assert cont == pytest.approx([-1658.3, -501.7], abs=0.05)
    ref = studies_observer.observer_poles(10.8, 20.8, 0.005, 1e-3)
    disc = sorted(r[2] for r in rows if r[0].startswith("implemented $z$"))
    assert disc == pytest.approx(sorted(complex(z).real for z in ref.discrete_poles), rel=1e-12)
    track = {r[0]: r for r in _table(secs["observer_poles"], "observer_tracking").rows}
    assert track[4.0][6] == "diverged" and track[5.0][2] is True  # eps1 in ms
    numbers = {r[0]: r[1:] for r in _table(secs["observer_poles"], "observer_numbers").rows}
    unit, value = numbers["smallest $\\varepsilon_{1}$ with a stable implemented update"]
    assert unit == "ms"  # times below 10 ms in ms
    eps_min = 1e-3 * value
    assert studies_observer.observer_poles(10.8, 20.8, eps_min * 1.001, 1e-3).stable_discrete
    assert not studies_observer.observer_poles(10.8, 20.8, eps_min * 0.999, 1e-3).stable_discrete


def test_sensitivity_sweeps(built):
    ctx, secs = built
    sec = secs["sensitivity"]
    static = _csv(ctx, "sensitivity_static")
    assert [float(r[1]) for r in static if r[0] == "K_x"] == pytest.approx([1550, 3100, 6200,
                                                                          31000])
    assert not [r for r in static if r[0] == "depth"]  # depth: its own section (test_depth.py)
    runs = _csv(ctx, "sensitivity_runs")
    assert {r[3] for r in runs if r[0] == "K_x"} == {"C1-high", "C2"}
    # flat results: one sentence and one table, no figure of flat lines
    summary = _table(sec, "sensitivity_summary").rows
    assert [r[0] for r in summary] == ["$K_{x}$", "$A_{e}$", "$V_{c0}$"]
    assert summary[0][2] == "C1-high, C2"
    from eha_analysis.report.lint import _value  # the report's number format read back

    largest = max(_value(r[3].split()[0]) for r in summary)  # [%]
    assert largest < 100 * sensitivity_section.FLAT
    assert "**None of the compensator's parameters we varied" in _text(sec)
    assert not [b for b in sec.blocks if isinstance(b, Figure)]
    # the effect that is none is said so, not written as a percentage of round-off
    assert all(r[6] == "none (to machine precision)" for r in summary), [r[6] for r in summary]


def test_fast_engine_in_the_studies_gives_the_reference_values():
    cfg = Config()
    ref = sensitivity.evaluate(cfg, ("C1-high",), duration=1.5)
    fast = sensitivity.evaluate(cfg, ("C1-high",), duration=1.5,
                                simulate=simulator("fast"))
    for key, v in ref["runs"]["C1-high"].items():
        assert fast["runs"]["C1-high"][key] == pytest.approx(v, rel=1e-6), key
    assert math.isfinite(ref["wn_full_rad_s"])
