"""The notebooks: stored without outputs, a tagged parameters cell, and every one executes
headless with reduced parameters and exports to offline HTML (as ``report --notebooks``).

The headless run (once per session, :func:`executed`) also checks what a reader sees: no
``<function ...>`` or other object reprs, tables without an index and with distinct
column names, the notebooks' own figures in the package's style. The sliders are checked
without a kernel: what ``eha.nb.sliders`` displays, the widgets the notebooks' slider specs
make (the depth slider reaches 11,000 m), and that slider functions run the fast engine.
"""

import ast
import inspect
import json
import re
import shutil
from html.parser import HTMLParser
from unittest import mock

import nbformat
import pytest

import eha_analysis as eha
from eha_analysis.report import interactive, notebooks

PATHS = notebooks.notebook_paths()
#: Rich representations: an output with one of them is a table, a plot or math, not a repr.
RICH = ("text/html", "image/png", "image/svg+xml", "text/latex", "text/markdown")
#: What an object's repr looks like in a cell's output.
REPR = re.compile(r"<function |<bound method |<[\w.]+ object at 0x|<[\w.]+ at 0x[0-9a-f]+>")
#: A cell added to the test copies only: the notebooks' own figures (made with eha.nb.figure)
#: are checked against the package's figure style when eha.nb.show displays them.
STYLE_CHECK = """\
import json
import eha_analysis as _eha
_show_unchecked = _eha.nb.show
def _show_checked(*figs):
    import matplotlib.pyplot as _plt
    for _f in figs or [_plt.figure(n) for n in _plt.get_fignums()]:
        if getattr(_f, "_eha_notebook_figure", False):
            print("STYLE-CHECK", json.dumps(_eha.nb.figure_problems(_f)))
    _show_unchecked(*figs)
_eha.nb.show = _show_checked
"""


def _code(nb):
    return [c for c in nb.cells if c.cell_type == "code"]


def test_the_five_notebooks_exist():
    assert [p.name[:2] for p in PATHS] == ["01", "02", "03", "04", "05"]


@pytest.mark.parametrize("path", PATHS, ids=lambda p: p.stem)
def test_notebook_is_stored_clean_with_a_parameters_cell(path):
    nb = nbformat.read(path, as_version=4)
    nbformat.validate(nb)
    code = _code(nb)
    assert all(c.outputs == [] and c.execution_count is None for c in code), \
        f"{path.name}: clear the outputs before committing"
    tagged = [c for c in code if "parameters" in c.metadata.get("tags", [])]
    assert len(tagged) == 1
    for name in ("QUICK", "DURATION", "INTERACTIVE", "PARAMS_FILE"):
        assert f"{name} =" in tagged[0].source
    assert "eha_analysis" in "".join(c.source for c in code)
    assert "widgets" not in nb.metadata, f"{path.name}: widget state stored"


def test_inject_parameters_follows_papermill():
    nb = nbformat.read(PATHS[0], as_version=4)
    notebooks.inject_parameters(nb, {"QUICK": True})
    notebooks.inject_parameters(nb, {"QUICK": False})  # replaces, never stacks
    tags = [c.metadata.get("tags", []) for c in nb.cells]
    i = tags.index(["parameters"])
    assert tags[i + 1] == ["injected-parameters"] and sum("injected-parameters" in t
                                                          for t in tags) == 1
    assert "QUICK = False" in nb.cells[i + 1].source


# ----------------------------------------------------------------------------- headless run
@pytest.fixture(scope="module")
def executed(tmp_path_factory):
    """Every notebook executed headless once (test copies with :data:`STYLE_CHECK`)."""
    src = tmp_path_factory.mktemp("notebooks")
    for path in PATHS:
        nb = nbformat.read(path, as_version=4)
        i = next(k for k, c in enumerate(nb.cells) if "parameters" in c.metadata.get("tags", []))
        nb.cells.insert(i + 1, nbformat.v4.new_code_cell(STYLE_CHECK,
                                                         metadata={"tags": ["style-check"]}))
        nbformat.write(nb, src / path.name)
    out = tmp_path_factory.mktemp("executed")
    runs = notebooks.run_all(out, quick=True, progress=False, directory=src)
    yield out, runs
    shutil.rmtree(src, ignore_errors=True)


def _outputs(out, name):
    """(cell index, output) of an executed notebook's code cells."""
    nb = json.loads((out / name).read_text())
    for i, c in enumerate(nb["cells"]):
        if c["cell_type"] == "code":
            for o in c.get("outputs", []):
                yield i, o


def _text(value):
    return "".join(value) if isinstance(value, list) else str(value)


def test_every_notebook_executes_headless_and_exports_offline_html(executed):
    out, runs = executed
    assert [r.name for r in runs] == [p.name for p in PATHS]
    failed = {r.name: r.error[-2000:] for r in runs if r.status != "ok"}
    assert not failed, failed
    for r in runs:
        page = (out / r.html).read_text(encoding="utf-8")
        assert "http://" not in page and "https://" not in page, r.name
        assert "<script" not in page.lower(), r.name
        assert "data:image/png;base64" in page, f"{r.name}: no figure output"
        assert any(True for _ in _outputs(out, r.name))
    assert "<math" in (out / "01_model_and_parameters.html").read_text()


@pytest.mark.parametrize("path", PATHS, ids=lambda p: p.stem)
def test_cells_show_plots_and_tables_not_reprs(executed, path):
    out, _ = executed
    for i, o in _outputs(out, path.name):
        if o["output_type"] == "stream":
            text = _text(o["text"])
            assert not REPR.search(text), f"{path.name} cell {i}: {text[:200]!r}"
        elif o["output_type"] in ("execute_result", "display_data"):
            data = o["data"]
            plain = _text(data.get("text/plain", ""))
            assert "<function" not in plain, f"{path.name} cell {i}: {plain[:200]!r}"
            assert any(m in data for m in RICH), \
                f"{path.name} cell {i} shows a repr, not a table or a plot: {plain[:200]!r}"


class _Tables(HTMLParser):
    """Header texts and whether the body has row headers (an index), per <table>."""

    def __init__(self):
        super().__init__()
        self.tables, self._cell, self._part = [], None, None

    def handle_starttag(self, tag, attrs):
        if tag == "table":
            self.tables.append({"head": [], "body_th": 0})
        elif tag in ("thead", "tbody"):
            self._part = tag
        elif tag == "th":
            if self._part == "tbody":
                self.tables[-1]["body_th"] += 1
            else:
                self._cell = []

    def handle_endtag(self, tag):
        if tag == "th" and self._cell is not None:
            self.tables[-1]["head"].append("".join(self._cell).strip())
            self._cell = None

    def handle_data(self, data):
        if self._cell is not None:
            self._cell.append(data)


@pytest.mark.parametrize("path", PATHS, ids=lambda p: p.stem)
def test_tables_have_no_index_and_distinct_human_column_names(executed, path):
    out, _ = executed
    tables = []
    for i, o in _outputs(out, path.name):
        html = _text(o.get("data", {}).get("text/html", ""))
        if "<table" in html:
            parser = _Tables()
            parser.feed(html)
            tables += [(i, t) for t in parser.tables]
    assert tables, f"{path.name}: no table"
    for i, t in tables:
        head = t["head"]
        assert t["body_th"] == 0, f"{path.name} cell {i}: the table shows an index"
        assert len(set(head)) == len(head), f"{path.name} cell {i}: repeated columns {head}"
        assert all(h and not h.isdigit() for h in head), f"{path.name} cell {i}: {head}"
        assert not any(re.fullmatch(r"[a-z0-9]+(_[a-zA-Z0-9]+)+", h) for h in head), \
            f"{path.name} cell {i}: a raw key as column name: {head}"


def test_the_notebooks_own_figures_follow_the_package_style(executed):
    out, _ = executed
    checked = {}
    for path in PATHS:
        for i, o in _outputs(out, path.name):
            for line in _text(o.get("text", "")).splitlines():
                if line.startswith("STYLE-CHECK "):
                    problems = json.loads(line[len("STYLE-CHECK "):])
                    assert problems == [], f"{path.name} cell {i}: {problems}"
                    checked[path.name[:2]] = checked.get(path.name[:2], 0) + 1
    # 01: stiffness and open loop; 02: C1 gains; 05: depth
    assert {k: v >= 1 for k, v in checked.items()} == {"01": True, "02": True, "05": True}


# ----------------------------------------------------------------------------- sliders
def _slider_calls(path):
    """(function name, {name: spec expression}) of every eha.nb.sliders(...) call."""
    nb = nbformat.read(path, as_version=4)
    for c in _code(nb):
        for node in ast.walk(ast.parse("\n".join(ln for ln in c.source.splitlines()
                                                 if not ln.lstrip().startswith("%")))):
            if isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) \
                    and node.func.attr == "sliders":
                yield c.source, node.args[0].id, {k.arg: k.value for k in node.keywords}


def _spec(expr):
    """A slider spec of a notebook, evaluated with the names the notebooks use in them."""
    names = {"cfg": eha.load(), "eha": eha, "PAPER": eha.controller_gains("C1-high")}
    return eval(compile(ast.Expression(expr), "<spec>", "eval"), names)  # noqa: S307


@pytest.mark.parametrize("path", PATHS, ids=lambda p: p.stem)
def test_every_slider_spec_makes_its_widget(path):
    calls = list(_slider_calls(path))
    for _, fn, specs in calls:
        values = {k: _spec(v) for k, v in specs.items()}
        widgets = interactive.controls(**values)
        for k, spec in values.items():
            if isinstance(spec, list):  # a dropdown
                assert widgets[k].value == spec[0]
                continue
            lo, hi, step, value = spec[:4]
            w = widgets[k]
            assert (w.min, w.max, w.step, w.value) == (lo, hi, step, value), f"{fn}: {k}"


def test_the_depth_slider_and_the_depth_sweep_reach_the_deepest_ocean():
    path = next(p for p in PATHS if p.name.startswith("05"))
    specs = [s for _, _, s in _slider_calls(path) if "depth" in s]
    assert specs, "no depth slider in notebook 05"
    for s in specs:
        depth = _spec(s["depth"])
        assert depth[1] == 11000.0
        slider = interactive.controls(depth=depth)["depth"]
        assert slider.max == 11000.0 and f"{slider.max:{slider.readout_format}}" == "11000"
    source = "".join(c.source for c in _code(nbformat.read(path, as_version=4)))
    assert re.search(r"np\.linspace\(0\.0, 11000\.0, N_VALUES\)", source)


def test_slider_functions_and_studies_run_the_fast_engine():
    assert inspect.signature(eha.simulate).parameters["engine"].default == "fast"
    slider_fns = 0
    for path in PATHS:
        code = "\n".join(c.source for c in _code(nbformat.read(path, as_version=4)))
        tree = ast.parse("\n".join(ln for ln in code.splitlines()
                                   if not ln.lstrip().startswith("%")))
        defs = {n.name: n for n in ast.walk(tree) if isinstance(n, ast.FunctionDef)}
        for node in ast.walk(tree):
            if not (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute)):
                continue
            kw = {k.arg: k.value for k in node.keywords}
            if node.func.attr == "simulate":
                engine = kw.get("engine")
                assert engine is None or ast.literal_eval(engine) == "fast", path.name
            if node.func.attr == "sensitivity_sweep":
                assert ast.unparse(kw["simulate"]) == "eha.simulate", path.name
        for _, fn, _ in _slider_calls(path):
            slider_fns += 1
            for node in ast.walk(defs[fn]):
                if isinstance(node, ast.Call) and ast.unparse(node.func) == "eha.simulate":
                    kw = {k.arg: ast.literal_eval(k.value) for k in node.keywords
                          if k.arg == "engine"}
                    assert kw == {"engine": "fast"}, f"{path.name}: {fn} runs {kw}"
    assert slider_fns == 5


def test_sliders_display_controls_and_output_and_return_none():
    calls, shown = [], []

    def fn(k1=1.0, model="a"):
        calls.append((k1, model))
        return eha.nb.table([{"k_1 [1/s]": k1}])

    with mock.patch("IPython.display.display", side_effect=lambda *o, **k: shown.extend(o)):
        result = eha.nb.sliders(fn, True, k1=(0.0, 10.0, 0.5, 3.0, "k_1 [1/s]"), model=["a", "b"])
        assert result is None  # a cell ending with it shows no <function ...> repr
        assert calls == [(3.0, "a")]
        box = next(o for o in shown if type(o).__name__ == "VBox")
        slider, dropdown, output = box.children
        assert (slider.description, slider.max, slider.value) == ("k_1 [1/s]", 10.0, 3.0)
        assert type(output).__name__ == "Output"
        assert any(isinstance(o, interactive.Table) for o in shown)  # fn's result displayed
        slider.value = 4.0
        dropdown.value = "b"
    assert calls == [(3.0, "a"), (4.0, "a"), (4.0, "b")]


def test_sliders_headless_call_the_function_once_and_return_its_result():
    calls = []
    out = eha.nb.sliders(lambda k1, m: calls.append((k1, m)) or k1, False,
                      k1=(0.0, 10.0, 1.0, 3.0), m=["x", "y"])
    assert out == 3.0 and calls == [(3.0, "x")]


def test_a_slider_range_is_widened_to_its_initial_value():
    # e.g. K_x from a parameter file beyond the slider's range
    slider = interactive.controls(K_x=(500.0, 20000.0, 100.0, 31000.0))["K_x"]
    assert (slider.min, slider.max, slider.value) == (500.0, 31000.0, 31000.0)
    with pytest.raises(ValueError, match="above max"):
        interactive.controls(depth=(11000.0, 0.0, 100.0, 440.0))


# ----------------------------------------------------------------------------- tables, plots
def test_table_hides_the_index_refuses_repeated_names_and_keeps_significant_digits():
    t = eha.nb.table([{"e_max [m]": 0.5, "ratio e_max": 0.5, "verdict": "agrees"},
                   {"e_max [m]": 1.5e-6, "ratio e_max": 12.0, "verdict": None}], digits=4)
    html = t._repr_html_()
    assert "<th" in html.split("<tbody>")[0] and "<th" not in html.split("<tbody>")[1]
    # the report's number format (units.fmt), one notation per column
    assert list(t.formatted()["e_max [m]"]) == ["500.0×10⁻³", "1.500×10⁻⁶"]
    assert list(t.formatted()["ratio e_max"]) == ["0.5000", "12.00"]
    assert list(t.formatted()["verdict"]) == ["agrees", "–"]
    assert repr(t).splitlines()[0].split() == ["e_max", "[m]", "ratio", "e_max", "verdict"]
    with pytest.raises(ValueError, match="distinct"):
        eha.nb.table([[1.0, 2.0]], columns=["paper", "paper"])


def test_trace_states_a_quantity_that_does_not_vary_instead_of_drawing_round_off():
    import matplotlib.pyplot as plt

    fig, ax = eha.nb.figure(1, 2)
    y = [0.0221088, 0.0221088 * (1 + 2e-13), 0.0221088 * (1 - 1e-13)]
    assert eha.nb.trace(ax[0], [0.0, 5500.0, 11000.0], y, "$e_1$ [mm s]") is None
    assert not ax[0].lines and "0.02211 mm s throughout" in ax[0].texts[0].get_text()
    assert ax[0].get_xlim() == (0.0, 11000.0)
    assert eha.nb.trace(ax[1], [0.0, 1.0, 2.0], [1.0, 2.0, 4.0], "$x_1$ [mm]") is not None
    for a in ax:
        a.set_xlabel("depth [m]")
    assert eha.nb.figure_problems(fig) == []
    plt.close(fig)


def test_an_interactive_run_shows_the_controls_and_the_output_without_a_repr(tmp_path):
    """Notebook 01 with INTERACTIVE = True in a kernel (no front end): the slider cell shows
    the widgets; the output area holds the figure and the table."""
    values = {**notebooks.parameters(quick=True), "INTERACTIVE": True}
    nb, error = notebooks.execute(PATHS[0], values, cwd=tmp_path)
    assert not error, error[-2000:]
    outputs = [o for c in _code(nb) for o in c.outputs]
    assert not any("<function" in json.dumps(o) for o in outputs)
    assert any("application/vnd.jupyter.widget-view+json" in o.get("data", {}) for o in outputs)
    state = nb.metadata["widgets"]["application/vnd.jupyter.widget-state+json"]["state"]
    shown = [m for v in state.values() if v["model_name"] == "OutputModel"
             for o in v["state"]["outputs"] for m in o.get("data", {})]
    assert "image/png" in shown and "text/html" in shown
