"""One assembler of generated code (core/generated.py) and templates that are not modules.

Generated code is made in one way: core.generated.assemble writes constants, functions
printed from sympy (infra.codegen) and the bodies of template files into the one cache
(infra.gencache). A template declares itself one: importing it as a module fails with a
one-line ImportError that says where its code runs.
"""

import ast
import importlib
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from eha_analysis.core import generated

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "eha_analysis"
TEMPLATES = sorted(p for p in PACKAGE.rglob("templates/*.py") if p.name != "__init__.py")


def _dotted(path: Path) -> str:
    return ".".join(path.relative_to(ROOT).with_suffix("").parts)


def test_the_templates_are_the_model_and_loop_templates():
    names = {p.relative_to(PACKAGE).as_posix() for p in TEMPLATES}
    assert names == {"core/templates/integrator.py", "core/templates/oil_dispatch.py",
                     "simulation/templates/closed_loop.py"}
    assert set(generated.MODEL_TEMPLATES) <= set(TEMPLATES)


@pytest.mark.parametrize("path", TEMPLATES, ids=lambda p: p.name)
def test_importing_a_template_as_a_module_fails_with_one_line(path):
    name = _dotted(path)
    sys.modules.pop(name, None)
    with pytest.raises(ImportError) as exc:
        importlib.import_module(name)
    msg = str(exc.value)
    assert "\n" not in msg
    assert msg.startswith(f"{path.relative_to(ROOT).as_posix()} is a template, not a module: ")
    assert name not in sys.modules
    # its body is what the assembler takes (the guard stays above it)
    body = generated.template(path)
    assert "raise ImportError" not in body and "TYPE_CHECKING" not in body
    ast.parse(body)


def test_a_planted_import_of_a_template_is_refused_with_the_one_line_error(tmp_path):
    # a module that imports the integrator's template as if it were the kernels
    planted = tmp_path / "planted.py"
    planted.write_text("from eha_analysis.core.templates import integrator\n"
                       "integrator.plant_step\n")
    proc = subprocess.run([sys.executable, str(planted)], capture_output=True, text=True,
                          timeout=120, cwd=ROOT)
    assert proc.returncode == 1
    last = proc.stderr.strip().splitlines()[-1]
    assert last == ("ImportError: eha_analysis/core/templates/integrator.py is a template, not "
                    "a module: its functions run inside the generated model module (use "
                    "eha_analysis.core.kernels or eha_analysis.core.generated)")


def test_the_kernels_module_is_what_it_says_it_is():
    # kernels.plant_step raised NameError on valve_switch when kernels.py was the
    # integrator's text imported as a module; now it is the compiled function
    from eha_analysis.core import kernels
    from eha_analysis.core.params import Config
    from eha_analysis.simulation.plant import PlantModel

    from eha_analysis.simulation import engine

    pm = PlantModel.from_config(Config())
    x = engine.prepare(Config(), "C4").x0  # at rest
    out, back = (kernels.plant_step(x, w, np.zeros(3), 0.0, 1e-3, 2, pm.pvec, pm.svec)
                 for w in (50.0, -50.0))
    assert np.array_equal(out, generated.compiled().plant_step(x, 50.0, np.zeros(3), 0.0,
                                                                1e-3, 2, pm.pvec, pm.svec))
    assert out[1] > back[1]  # the pump's direction moves the piston
    with pytest.raises(AttributeError, match="the integrator's functions: plant_inputs"):
        kernels.valve_switch  # noqa: B018  (printed from the equations, not the integrator's)


def test_the_assembler_takes_only_templates(tmp_path):
    module = tmp_path / "module.py"
    module.write_text("def f():\n    return 1\n")
    with pytest.raises(RuntimeError, match="not a template"):
        generated.template(module)
    # a marker without the guard is not enough
    module.write_text(generated.BODY + "def f():\n    return 1\n")
    with pytest.raises(RuntimeError, match="not a template"):
        generated.template(module)


def test_constants_are_plain_literals():
    assert generated.constants({"A": 1, "B": "x'y", "C": (1.5, True)}) == \
        "A = 1\nB = \"x'y\"\nC = (1.5, True)\n"
    for bad in ({"A": object()}, {"1A": 1}, {"A": [1, 2]}):
        with pytest.raises(TypeError, match="not a plain literal"):
            generated.constants(bad)


def test_a_template_body_with_constants_and_printed_functions_is_assembled(tmp_path,
                                                                           monkeypatch):
    import sympy as sp

    from eha_analysis.infra import codegen

    monkeypatch.setenv("EHA_CACHE_DIR", str(tmp_path / "cache"))
    tpl = tmp_path / "probe_template.py"
    tpl.write_text('"""A probe."""\nfrom typing import TYPE_CHECKING\n\n' + generated.GUARD
                   + '"probe is a template")\n\n' + generated.BODY
                   + "def twice(v):\n    return SCALE * square(v)[0]\n")
    x = sp.Symbol("x", real=True)
    mod = generated.assemble("probe", templates=(tpl,), values={"SCALE": 2.0},
                             printed=lambda: [codegen.function_source("square", [("v", [x])],
                                                                      [x ** 2])],
                             extra=("test",), jit=False)
    assert mod.twice(np.array([3.0])) == 18.0
    assert Path(mod.__file__).parent == tmp_path / "cache" / "codegen"
    # the key covers the template and the constants
    again = generated.assemble("probe", templates=(tpl,), values={"SCALE": 3.0},
                               printed=lambda: [codegen.function_source(
                                   "square", [("v", [x])], [x ** 2])], extra=("test",),
                               jit=False)
    assert again is not mod and again.twice(np.array([3.0])) == 27.0


def test_code_is_generated_in_one_place():
    """No module but core/generated.py hands code to the cache, and none makes code from
    text: no inspect.getsource, exec, eval or compile of source, no lambdify text."""
    banned_names = {"exec", "eval", "compile"}
    banned_attrs = {"compile_module", "getsource", "lambdify", "function_source"}
    allowed = {("core/generated.py", "compile_module"),  # the assembler hands it to the cache
               ("core/generated.py", "function_source"),  # ... printed by the one printer
               ("analysis/linear/jacobians.py", "function_source")}
    found = []
    for path in sorted(PACKAGE.rglob("*.py")):
        rel = path.relative_to(PACKAGE).as_posix()
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if not isinstance(node, ast.Call):
                continue
            f = node.func
            name = f.id if isinstance(f, ast.Name) and f.id in banned_names | banned_attrs \
                else f.attr if isinstance(f, ast.Attribute) and f.attr in banned_attrs else None
            if name and (rel, name) not in allowed:
                found.append(f"{rel}:{node.lineno}: {name}(...)")
    assert found == []
