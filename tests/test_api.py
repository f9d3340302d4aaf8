"""The public API (eha_analysis.__all__): documented with an example that runs, cheap to import,
and the only thing the notebooks use."""

import ast
import doctest
import inspect
import json
import subprocess
import sys
from pathlib import Path

import pytest

import eha_analysis as eha

NOTEBOOKS = sorted((Path(__file__).resolve().parents[1] / "notebooks").glob("*.ipynb"))
#: Libraries a notebook may import besides the API (the display and the numbers).
OTHER_LIBRARIES = {"numpy", "matplotlib", "IPython", "tempfile", "pathlib", "dataclasses"}


def _public():
    return [(n, getattr(eha, n)) for n in eha.__all__ if n != "__version__"]


@pytest.mark.parametrize("name", [n for n, o in _public() if callable(o)])
def test_every_public_callable_has_a_numpydoc_docstring_with_an_example(name):
    doc = inspect.getdoc(getattr(eha, name)) or ""
    assert doc.splitlines()[0].strip(), name
    assert "Examples\n--------" in doc, f"{name}: no Examples section"


@pytest.mark.parametrize("name", [n for n, o in _public() if callable(o)])
def test_the_examples_run(name):
    obj = getattr(eha, name)
    finder = doctest.DocTestFinder(recurse=False)
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    tests = finder.find(obj, name, globs={})
    assert tests and tests[0].examples, name
    for t in tests:
        runner.run(t)
    assert runner.failures == 0, f"{name}: {runner.failures} example(s) failed"


def test_import_is_cheap_and_names_load_on_use():
    code = ("import sys, eha_analysis as eha; "
            "print(sorted(m for m in ('numpy', 'numba', 'control', 'sympy', 'matplotlib') "
            "if m in sys.modules)); eha.load; print('numba' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.split("\n")
    assert out[0] == "[]" and out[1] == "False"
    with pytest.raises(AttributeError, match="no attribute 'nothing_here'"):
        eha.nothing_here  # noqa: B018


def _imports(source: str):
    """(module, names) of every import statement in a notebook cell (magics skipped)."""
    lines = [ln for ln in source.splitlines() if not ln.lstrip().startswith(("%", "!"))]
    for node in ast.walk(ast.parse("\n".join(lines))):
        if isinstance(node, ast.ImportFrom):
            yield node.module, [a.name for a in node.names]
        elif isinstance(node, ast.Import):
            for a in node.names:
                yield a.name, []


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.name)
def test_notebooks_use_only_the_public_api(path):
    cells = [c for c in json.loads(path.read_text())["cells"] if c["cell_type"] == "code"]
    for c in cells:
        src = "".join(c["source"])
        for module, names in _imports(src):
            top = module.split(".")[0]
            if top == "eha_analysis":
                assert module == "eha_analysis", f"{path.name}: imports {module}"
                bad = [n for n in names if n not in eha.__all__]
                assert not bad, f"{path.name}: {bad} not in the public API"
            else:
                assert top in OTHER_LIBRARIES, f"{path.name}: imports {module}"
        # attribute use through the module: eha.<name>
        for node in ast.walk(ast.parse("\n".join(ln for ln in src.splitlines()
                                                 if not ln.lstrip().startswith("%")))):
            if isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) \
                    and node.value.id == "eha":
                assert node.attr in eha.__all__, f"{path.name}: eha.{node.attr}"
            # the notebook helpers: eha.nb.<name>
            if isinstance(node, ast.Attribute) and isinstance(node.value, ast.Attribute) \
                    and node.value.attr == "nb" and isinstance(node.value.value, ast.Name) \
                    and node.value.value.id == "eha":
                assert node.attr in eha.nb.__all__, f"{path.name}: eha.nb.{node.attr}"


def test_public_names_are_the_names_they_are_defined_with():
    """No renaming on export: eha.X is the object defined as X (constants aside)."""
    renamed = [(n, o.__name__) for n, o in _public()
               if n != "nb" and hasattr(o, "__name__") and o.__name__ != n]
    assert renamed == []
    assert {"nb", "run_table2", "theorem1_check", "controller_gains", "preset_names",
            "sensitivity_sweep", "montecarlo", "MonteCarloStudy", "fit"} <= set(eha.__all__)


def test_notebook_helpers_live_in_their_own_namespace():
    helpers = {"model_equations", "parameter_rows", "sliders", "show", "table", "figure",
               "legend_above", "trace", "figure_problems", "sweep_table", "sweep_summary"}
    assert set(eha.nb.__all__) == helpers and not helpers & set(eha.__all__)
    assert all(getattr(eha.nb, n).__name__ == n for n in helpers)
    # the former top-level names still resolve (scripts, the README), to the same objects
    assert eha.show is eha.nb.show and eha.gains is eha.controller_gains
    assert eha.table2 is eha.run_table2 and eha.theorem1 is eha.theorem1_check
    with pytest.raises(AttributeError, match="no attribute 'nothing_here'"):
        eha.nb.nothing_here  # noqa: B018


def test_every_entry_point_takes_the_configuration_first():
    """An entry point that takes a configuration takes it as its first argument, ``cfg``."""
    wrong = []
    for n, o in _public():
        if inspect.isfunction(o):
            params = list(inspect.signature(o).parameters)
            if "cfg" in params and params[0] != "cfg":
                wrong.append(n)
    assert wrong == []
