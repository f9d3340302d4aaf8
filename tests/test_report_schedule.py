"""The report builder's two processes: which sections each takes, and what a dead one leaves.

The build's own process builds the sections that share the Table 2 runs (``builder.HERE``)
and the findings; both processes take the others from one shared counter, longest first.
"""

import concurrent.futures as cf
import multiprocessing as mp

from eha_analysis.core.params import Config
from eha_analysis.report import builder, schedule
from eha_analysis.report.context import SECTIONS, Context


def test_the_shared_sections_go_longest_first_and_leave_the_shared_ones_here():
    order = [s.id for s in builder._shared_order(SECTIONS)]
    assert not set(order) & set(builder.HERE)
    assert not {s.id for s in SECTIONS if s.last} & set(order)
    costs = [builder.COST_S.get(i, 0.0) for i in order]
    assert costs == sorted(costs, reverse=True)
    assert order[:2] == ["depth", "montecarlo"]


def test_the_counter_hands_out_each_index_once_across_processes():
    counter = mp.get_context("spawn").Value("i", 0)
    got = []
    while (i := builder._claim(counter, 5)) is not None:
        got.append(i)
    assert got == [0, 1, 2, 3, 4] and builder._claim(counter, 5) is None


def test_two_processes_build_every_section_once_in_report_order(tmp_path):
    ids = ("observer_poles", "model", "assumptions", "glossary")
    specs = [s for s in SECTIONS if s.id in ids]
    ctx = Context(Config(), tmp_path, quick=True, progress=False)
    secs = builder.build_sections(ctx, specs, workers=2)
    assert [s.id for s in secs] == [s.id for s in specs]
    assert all(s.status == "ok" for s in secs), [(s.id, s.status, s.error) for s in secs]
    assert sorted(s.id for s in ctx.sections) == sorted(ids)  # each once


def test_a_dead_second_process_fails_the_sections_it_took_not_the_others(tmp_path):
    ctx = Context(Config(), tmp_path, quick=True, progress=False)
    shared = [s for s in SECTIONS if s.id in ("model", "assumptions", "observer_poles")]
    built = {"model": builder.Section("model", "Model")}  # this process built one
    future = cf.Future()
    future.set_exception(RuntimeError("killed"))
    builder._collect(future, shared, built, ctx)
    assert built["model"].status == "ok"
    for sid in ("assumptions", "observer_poles"):
        assert built[sid].status == "failed"
        assert "the second build process failed" in built[sid].error


def test_the_second_process_gets_every_setting_of_the_build(tmp_path):
    """A section built in the second process sees the same settings (the notebooks' folder,
    the user controllers, quick, the parameter file) as one built here."""
    ctx = Context(Config(), tmp_path, quick=True, progress=False, notebooks=True,
                  notebooks_dir=tmp_path / "nbs", controllers=("examples/x.py:X",),
                  params_path="p.toml")
    again = Context(Config(), tmp_path, progress=False, **schedule._settings(ctx))
    for name in ("quick", "notebooks", "notebooks_dir", "controllers", "params_path"):
        assert getattr(again, name) == getattr(ctx, name), name
