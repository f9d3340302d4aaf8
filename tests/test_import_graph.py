"""The package's import graph has no cycle, imports under ``if TYPE_CHECKING:`` included.

import-linter skips the imports a type checker alone sees (``exclude_type_checking_imports``),
and a cycle that exists only there still ties modules together for readers and type
checkers. This test builds the graph itself: every module of ``eha_analysis/`` is parsed
with ``ast``, and every import statement anywhere in it -- at the top, in a function (a
deferred import), under ``TYPE_CHECKING`` -- is an edge to the module it names (``from
package import name`` to ``package.name`` where that is a module).
"""

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "eha_analysis"


def _modules(package: Path) -> dict:
    """Dotted module name -> file, for every .py file of the package."""
    out = {}
    for path in sorted(package.rglob("*.py")):
        parts = list(path.relative_to(package.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


def _resolve(name: str, module: str, is_package: bool, level: int) -> str:
    if not level:
        return name
    base = module.split(".") if is_package else module.split(".")[:-1]
    base = base[:len(base) - (level - 1)]
    return ".".join(base + ([name] if name else []))


def import_graph(package: Path = PACKAGE) -> dict:
    """Module -> set of the package's modules it imports (every import statement)."""
    mods = _modules(package)
    graph = {m: set() for m in mods}
    for mod, path in mods.items():
        is_pkg = path.name == "__init__.py"
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), str(path))):
            targets = []
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = _resolve(node.module or "", mod, is_pkg, node.level)
                targets = [f"{base}.{a.name}" if f"{base}.{a.name}" in mods else base
                           for a in node.names]
            for t in targets:
                while t and t not in mods:  # import a.b.c of a module a.b's attribute
                    t = t.rpartition(".")[0]
                if t and t != mod:
                    graph[mod].add(t)
    return graph


def find_cycle(graph: dict):
    """One cycle of ``graph`` as a list of modules (first = last), or None."""
    state, stack = {}, []

    def visit(node):
        state[node] = 1
        stack.append(node)
        for nxt in sorted(graph[node]):
            if state.get(nxt) == 1:
                return stack[stack.index(nxt):] + [nxt]
            if nxt not in state:
                found = visit(nxt)
                if found:
                    return found
        stack.pop()
        state[node] = 2
        return None

    for node in sorted(graph):
        if node not in state:
            found = visit(node)
            if found:
                return found
    return None


@pytest.fixture(scope="module")
def graph():
    return import_graph()


def test_the_import_graph_has_no_cycle_type_checking_imports_included(graph):
    assert len(graph) > 100 and "eha_analysis.core.generated" in graph
    # the graph sees imports under TYPE_CHECKING and deferred ones
    assert "eha_analysis.core.generated" in graph["eha_analysis.core.templates.integrator"]
    assert "eha_analysis.core.model" in graph["eha_analysis.core.generated"]
    cycle = find_cycle(graph)
    assert cycle is None, "import cycle: " + " -> ".join(cycle)


def test_the_model_is_sympy_only_and_imports_neither_kernels_nor_generated_code(graph):
    model = graph["eha_analysis.core.model"]
    assert not model & {"eha_analysis.core.kernels", "eha_analysis.core.generated",
                        "eha_analysis.infra.codegen", "eha_analysis.infra.gencache"}
    text = (PACKAGE / "core" / "model.py").read_text()
    assert "read_text" not in text and "__file__" not in text and "getsource" not in text


@pytest.mark.parametrize("planted", ["TYPE_CHECKING", "deferred"])
def test_a_planted_cycle_is_found(tmp_path, planted):
    # a copy of the package with the old circle closed again: model -> kernels (under
    # TYPE_CHECKING, which import-linter does not see, or inside a function)
    import shutil

    copy = tmp_path / "eha_analysis"
    shutil.copytree(PACKAGE, copy, ignore=shutil.ignore_patterns("__pycache__"))
    model = copy / "core" / "model.py"
    line = ("\nfrom typing import TYPE_CHECKING\nif TYPE_CHECKING:\n"
            "    from eha_analysis.core import kernels\n" if planted == "TYPE_CHECKING" else
            "\ndef _later():\n    from eha_analysis.core import kernels\n    return kernels\n")
    model.write_text(model.read_text() + line)
    (copy / "core" / "kernels.py").write_text(
        (copy / "core" / "kernels.py").read_text() + "\nfrom eha_analysis.core import model\n")
    cycle = find_cycle(import_graph(copy))
    assert cycle is not None
    assert {"eha_analysis.core.model", "eha_analysis.core.kernels"} <= set(cycle)
