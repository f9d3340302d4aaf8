"""The report: a --quick build into a temporary directory, its files, sections and numbers;
atomic replacement; failed and unavailable sections; the LaTeX and SVG converters."""

import json
import re
from pathlib import Path

import pytest

from eha_analysis.core.params import Config
from eha_analysis.report import (
    Section,
    Table,
    Text,
    Unavailable,
    build_report,
    builder,
)
from eha_analysis.report.blocks import fmt_number, shown
from eha_analysis.report.context import SectionSpec
from eha_analysis.report.html import inline_svg
from eha_analysis.report.latex import LatexError, to_mathml, to_typst

EXPECTED_SECTIONS = ["findings", "table2", "robustness", "theorems", "figures", "adrc", "linear",
                     "observer_poles", "sensitivity", "depth", "montecarlo", "model",
                     "assumptions",
                     "notebooks", "glossary", "provenance"]


@pytest.fixture(scope="module")
def built(quick_report):
    """The session's --quick build of the whole report (conftest.quick_report)."""
    return quick_report.result


def _html(built):
    return (built.out / "eha_report.html").read_text(encoding="utf-8")


def _row_cells(page, first_cell, table=None):
    """Text of the cells of the HTML table row whose first cell is ``first_cell`` (in the
    table with anchor ``tab-<table>`` if given)."""
    if table is not None:
        page = page[page.index(f'id="tab-{table}"'):]
    m = re.search(r"<tr><td[^>]*>" + re.escape(first_cell) + r"</td>(.*?)</tr>", page)
    assert m, f"no table row for {first_cell}"
    return re.findall(r"<td[^>]*>(.*?)</td>", m.group(1))


# ----------------------------------------------------------------------------- quick build
def test_build_writes_files_and_sections(built):
    out = built.out
    for name in ("eha_report.html", "eha_report.pdf", "eha_report.typ"):
        assert (out / name).stat().st_size > 1000, name
    res = out / "results"
    for name in ("table2.json", "table2.csv", "params.json", "parameters.csv",
                 "provenance.json", "ranking.csv"):
        assert (res / name).exists(), name
    for stem in ("fig3_reference", "fig4_tracking_error", "fig5_pump_speed", "fig6_observers",
                 "fig7_diaphragm", "fig8_volumes", "scenario"):
        assert (res / f"{stem}.svg").exists(), stem
    # the report writes no PNG copies (plotting.figure_formats("svg")): half the figure time
    assert not list(res.glob("*.png")), sorted(p.name for p in res.glob("*.png"))
    assert [s.id for s in built.sections] == EXPECTED_SECTIONS
    status = {s.id: s.status for s in built.sections}
    for sid in ("provenance", "model", "assumptions", "table2", "figures"):
        assert status[sid] == "ok", next(s.error for s in built.sections if s.id == sid)
    assert built.ok
    assert not list(out.glob(".build-*")), "temporary build directory left behind"
    # the build's status is beside the report, not in its text: every section, its status and
    # build time, the lint's findings (none)
    status = json.loads((out / "eha_report.json").read_text())
    assert [s["id"] for s in status["sections"]] == EXPECTED_SECTIONS
    assert status["sections"][1]["id"] == "table2" and status["complete"] is True
    assert status["lint"]["findings"] == []
    assert status["command"].startswith("eha-analysis report --out ")


def test_html_is_self_contained_with_mathml_and_contents(built):
    page = _html(built)
    # no remote reference of any kind: not even the SVG/MathML namespace URLs are left
    assert "http://" not in page and "https://" not in page
    assert "<script" not in page and "<link" not in page and "@import" not in page
    assert page.count("<math") > 20 and "<mfrac>" in page
    assert page.count("<svg") >= 7
    for s in shown(built.sections):  # contents list with an anchor per section shown
        assert f'href="#sec-{s.id}"' in page and f'id="sec-{s.id}"' in page
    # a section not requested (the notebooks without --notebooks) is not in the text
    assert 'id="sec-notebooks"' not in page and "not requested" not in page
    ids = re.findall(r'\bid="([^"]+)"', page)
    assert len(ids) == len(set(ids)), "duplicate ids (figure ids must be prefixed)"


def test_table2_numbers_in_html_are_the_runs_metrics(built):
    """The Table 2 cells equal the RunResult metrics (formatted with the table's digits)."""
    page = _html(built)
    runs = built.context.runs()
    assert set(runs) == {"C1-high", "C1-low", "C2", "C4", "C5"}
    for name, run in runs.items():
        m = run.metrics()
        cells = _row_cells(page, name, "table2")
        # the table shows lengths in mm (one unit per quantity), the JSON keeps SI
        assert cells[0] == fmt_number(1e3 * m["e_max_m"], 3)
        assert cells[4] == fmt_number(m["e_1_mm_s"], 3)
        assert cells[8] == fmt_number(1e3 * m["e_s_m"], 3)
    rows = json.loads((built.out / "results" / "table2.json").read_text())["rows"]
    for r in rows:  # each cell's verdict beside its numbers
        cells = _row_cells(page, r["controller"], "table2")
        assert [cells[3], cells[7], cells[12]] == [r["verdict"][k] for k in
                                                   ("e_max_m", "e_1_m_s", "e_s_m")]
        # the spread of the one-sample e_s beside it
        lo, hi = r["spread"]["e_s_m"]
        assert cells[9] == f"{fmt_number(1e3 * lo, 2)} to {fmt_number(1e3 * hi, 2)}"
        assert r["e_F_m"] == runs[r["controller"]].metrics()["e_F_m"]
    assert rows[0]["e_max_m"] == runs["C1-high"].metrics()["e_max_m"]
    assert rows[0]["duration_s"] == pytest.approx(3.0)


def test_provenance_in_html_and_json(built):
    page = _html(built)
    prov = json.loads((built.out / "results" / "provenance.json").read_text())
    assert prov["parameter_digest"] == Config().digest()
    assert prov["mode"] == "quick"
    assert re.fullmatch(r"[0-9a-f]{40}|unknown", prov["commit"])
    for key in ("numpy", "sympy", "typst", "latex2mathml"):
        assert key in prov["libraries"]
    assert Config().digest() in page and prov["commit"] in page


def test_pdf_has_numbered_pages_and_table2_as_text(built):
    pypdf = pytest.importorskip("pypdf")
    data = (built.out / "eha_report.pdf").read_bytes()
    assert data.startswith(b"%PDF")
    reader = pypdf.PdfReader(built.out / "eha_report.pdf")
    n = len(reader.pages)
    assert n >= 5
    text = "\n".join(p.extract_text() for p in reader.pages)
    assert f"1 / {n}" in text and f"{n} / {n}" in text
    assert "Table 2" in text and "C1-high" in text
    e_max = built.context.runs()["C1-high"].metrics()["e_max_m"]
    assert fmt_number(1e3 * e_max, 3) in text  # in mm


# ----------------------------------------------------------------------------- robustness
def _spec(sid, fn):
    return SectionSpec(sid, sid.title(), fn)


def _ok(ctx):
    return [Text("fine"), Table("t_ok", "A table.", ["a", "b"], [[1, 2.5]])]


def _previous_report(out: Path):
    """A report a previous build wrote (with the manifest a build writes)."""
    from eha_analysis.report.builder import write_manifest

    (out / "results").mkdir(parents=True)
    (out / "eha_report.html").write_text("OLD HTML")
    (out / "eha_report.pdf").write_bytes(b"%PDF old")
    (out / "results" / "old.csv").write_text("old")
    write_manifest(out)


def _assert_previous_intact(out: Path):
    assert (out / "eha_report.html").read_text() == "OLD HTML"
    assert (out / "eha_report.pdf").read_bytes() == b"%PDF old"
    assert (out / "results" / "old.csv").read_text() == "old"
    assert not list(out.glob(".build-*")) and not list(out.glob(".old-*"))


def test_interrupted_build_leaves_previous_report(tmp_path):
    _previous_report(tmp_path)

    def interrupt(ctx):
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        build_report(Config(), tmp_path, progress=False,
                     specs=[_spec("a", _ok), _spec("b", interrupt)])
    _assert_previous_intact(tmp_path)


def test_render_failure_leaves_previous_report(tmp_path, monkeypatch):
    from eha_analysis.report import pdf

    _previous_report(tmp_path)

    def broken(path, *rest):
        raise RuntimeError("typst failed")

    monkeypatch.setattr(pdf, "compile_pdf", broken)
    with pytest.raises(RuntimeError, match="typst failed"):
        build_report(Config(), tmp_path, progress=False, specs=[_spec("a", _ok)])
    _assert_previous_intact(tmp_path)


def test_failed_section_is_shown_and_command_exits_nonzero(tmp_path, monkeypatch, run_cli):
    def broken(ctx):
        raise ValueError("study exploded: 42")

    def missing(ctx):
        raise Unavailable("not requested: no_such_study")

    monkeypatch.setattr(builder, "SECTIONS",
                        [_spec("a", _ok), _spec("b", broken), _spec("c", missing)])
    _previous_report(tmp_path)
    code, out, err = run_cli("report", "--quick", "--out", tmp_path)
    assert code == 1
    assert "failed" in out and "b" in err
    failed = tmp_path / "failed-build"  # a build with failed sections goes beside the report
    page = (failed / "eha_report.html").read_text()
    assert "This section failed" in page and "study exploded: 42" in page
    # the section not requested is left out of the text; the status file beside it says why
    assert "no_such_study" not in page and "badge" not in page
    status = {x["id"]: x for x in json.loads((failed / "eha_report.json").read_text())["sections"]}
    assert status["c"]["status"] == "unavailable" and "no_such_study" in status["c"]["note"]
    assert status["b"]["status"] == "failed" and not json.loads(
        (failed / "eha_report.json").read_text())["complete"]
    assert (failed / "results" / "t_ok.csv").read_text().splitlines() == ["a,b", "1,2.5"]
    assert (failed / "eha_report.pdf").read_bytes().startswith(b"%PDF-")
    note = (failed / "FAILED.txt").read_text()
    assert re.search(r"^- b \(B\): .*study exploded: 42", note, re.M), note
    _assert_previous_intact(tmp_path)  # the previous complete report is kept


def test_unavailable_is_not_a_failure(tmp_path):
    def pending(ctx):
        raise Unavailable("later")

    res = build_report(Config(), tmp_path, progress=False, specs=[_spec("x", pending)])
    assert res.ok and res.sections[0].status == "unavailable"
    assert res.sections[0].note == "later"


def test_section_builder_may_return_a_section(tmp_path):
    def custom(ctx):
        return Section("y", "Y", [Text("partial")], status="failed", error="two of five failed")

    res = build_report(Config(), tmp_path, progress=False, specs=[_spec("y", custom)])
    assert not res.ok and "two of five failed" in res.files["html"].read_text()
    assert res.location == tmp_path / "failed-build" and not res.published


# ----------------------------------------------------------------------------- converters
@pytest.mark.parametrize("tex, typ", [
    (r"\frac{a}{b}", "frac(a, b)"),
    (r"x_{1}^{2}", "x_(1)^(2)"),
    (r"\dot{x}_{c} + \ddot{x}", "dot(x)_(c) + dot.double(x)"),
    (r"\beta_{e} \geq 0", "β_(e) ≥ 0"),
    (r"\left(a, b\right)", r"lr(( a \, b ))"),
    (r"\|e\|_{\max} + |z|", 'norm(e)_(op("max")) + abs(z)'),
    (r"\begin{cases} 1 & \text{for}\: s = 1 \\ 0 & \text{otherwise} \end{cases}",
     'cases(1 & "for" med s = 1, 0 & "otherwise")'),
    (r"ab", "a b"),
    (r"a/b", r"a \/ b"),
])
def test_latex_to_typst(tex, typ):
    assert to_typst(tex) == typ


@pytest.mark.parametrize("tex", [r"\unknowncommand{x}", r"\frac{a}", r"\begin{align} a \end{align}",
                                 r"x^", "a { b"])
def test_latex_outside_the_subset_is_rejected(tex):
    with pytest.raises(LatexError):
        to_typst(tex)


def test_mathml_has_no_namespace_url():
    mml = to_mathml(r"\frac{a}{b}", display=True)
    assert mml.startswith("<math") and "http" not in mml and "<mfrac>" in mml


def test_inline_svg_prefixes_ids_and_drops_namespaces():
    svg = ('<?xml version="1.0"?><svg xmlns="http://www.w3.org/2000/svg" '
           'xmlns:xlink="http://www.w3.org/1999/xlink" width="10pt" height="5pt" '
           'viewBox="0 0 10 5"><metadata><rdf:RDF>x</rdf:RDF></metadata><defs>'
           '<clipPath id="p1"><rect/></clipPath><path id="m2"/></defs>'
           '<g clip-path="url(#p1)"><use xlink:href="#m2" style="fill: #ff0000"/></g></svg>')
    out = inline_svg(svg, "f3")
    assert "http" not in out and "metadata" not in out and "<?xml" not in out
    assert 'id="f3-p1"' in out and "url(#f3-p1)" in out and 'href="#f3-m2"' in out
    assert "#ff0000" in out and 'width="10pt"' not in out


# ----------------------------------------------------------------------------- time histories
def _readme_signals():
    """signal -> unit from the table in reports/README.md."""
    text = (Path(__file__).parents[1] / "reports" / "README.md").read_text()
    return dict(re.findall(r"^\| `(\w+)` \| ([^|]+?) \|", text, re.M))


def test_time_histories_load_back_with_xarray(built):
    xr = pytest.importorskip("xarray")
    import numpy as np

    from eha_analysis.simulation.results import SIGNALS, RunResult

    runs = built.context.runs()
    documented = _readme_signals()
    folder = built.out / "results" / "runs"
    for name, run in runs.items():
        with xr.open_dataset(folder / f"run_{name}.nc", engine="h5netcdf") as ds:
            np.testing.assert_array_equal(ds["time"].values, run.time)
            for k, v in run.signals.items():
                np.testing.assert_array_equal(ds[k].values, v)
                assert ds[k].attrs["units"] == SIGNALS[k][0]
            np.testing.assert_array_equal(ds["z1"].values, run.z1)
        back = RunResult.load(folder / f"run_{name}.nc")
        assert back.controller == name and back.metrics() == run.metrics()
        header = (folder / f"run_{name}.csv").read_text().splitlines()[0].split(",")
        assert header[0] == "time [s]"
        for col in header:
            sig, unit = re.fullmatch(r"(\w+) \[([^\]]+)\]", col).groups()
            # every signal of the CSV is documented in reports/README.md with its unit
            assert documented.get(sig) == unit, (sig, unit, documented.get(sig))
        # the CSV's values: 10 significant digits of the run's (relative 5e-10, plus 1e-300)
        data = np.loadtxt(folder / f"run_{name}.csv", delimiter=",", skiprows=1)
        assert data.shape == (len(run.time), len(header))
        np.testing.assert_allclose(data[:, 0], run.time, rtol=5e-10, atol=1e-300)
        np.testing.assert_allclose(data[:, header.index("x1 [m]")], run.signals["x1"],
                                   rtol=5e-10, atol=1e-300)
    cc = json.loads((built.out / "results" / "engine_cross_check.json").read_text())
    assert cc["max_signal_difference"] == 0.0  # the python-control run equals the fast one
