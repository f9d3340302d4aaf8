"""The one assembler of generated code, and the compiled numeric model it assembles.

Generated code is made in one way only: :func:`assemble` writes a module of

1. constants (:func:`constants`: ``NAME = value``, each value's ``repr``),
2. functions printed from sympy expressions by the one printer,
   :func:`eha_analysis.infra.codegen.function_source`,
3. the bodies of templates: Python files that declare themselves templates (they refuse
   to be imported as modules with a one-line ``ImportError``), whose body follows the
   line :data:`BODY` (:func:`template`; the model's in ``core/templates/``, the closed
   loop's in ``simulation/templates/``),

into the one cache, :func:`eha_analysis.infra.gencache.compile_module`, under the one key,
:func:`eha_analysis.infra.gencache.cache_key` of the files the code is made from (the
templates always among them), the constants and the caller's further strings. No other
module prints, reads or joins source text to make code.

:func:`compiled` returns the model module, built once per process, holding

* printed from :mod:`eha_analysis.core.model` (:func:`_model_functions`):
  ``plant_rhs(x, u, p)``, ``plant_rhs_mode(x, u, p, rod)`` (valve state held),
  ``valve_switch(x, p)`` (g), ``plant_aux(x, u, p)``, ``plant_out(x, p)`` (x3, xc_dot),
  ``cm_alpha(x1, p)``, ``cm_beta(x1, p)``, ``cm_gamma(x1, xc, xcd, rod, p)``,
  ``cm_phi(x1, P1, P2, p)``, ``stiff_regime(x, p)`` (> 0 in end-stop contact or with a
  relief valve open), ``plant_jacobian_mode(x, u, p, rod)`` (the 25 entries of
  d rhs / dx, row by row), each returning a tuple; the four that carry the oil's property
  models as ``_<name>_paper`` and ``_<name>_oil``, chosen by the template
  ``core/templates/oil_dispatch.py``;
* from the template ``core/templates/integrator.py`` (:mod:`eha_analysis.core.kernels`):
  ``plant_step(x, w, extra, t, dt, nsub, p, sv)`` (one sample, RK4 sub-steps),
  ``plant_sample(x, w, extra, t, dt, nsub, nstiff, p, sv)`` (the same with ``nstiff``
  sub-steps in the stiff regime), ``plant_step_table(x, w, extra, t, dt, nsub, nstiff, p,
  sv, tab, k)`` (that with the inputs from ``plant_input_table(n, dt, nsub, sv)``; returns
  a tuple), ``plant_rate(t, x, w, extra, p, sv)``, ``plant_outputs(x, p)``
  (``plant_output_values``: as a tuple), ``plant_rates_series(time, states, w, p, sv)``
  and ``plant_inputs(t, w, extra, sv)`` (the input vector w, F, d1, d2 at time t).

The model module's cache key covers every file its code depends on -- the equations, the
templates, the scenario functions they call, the parameter classes and the variable
layout -- and the parameter vector's field order itself
(:data:`~eha_analysis.core.variables.PARAM_NAMES`), so adding or reordering a field
cannot load code that reads shifted parameters. This module does not import sympy: when
the generated file exists (the usual case) it is only imported.
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

from eha_analysis.core.variables import PARAM_NAMES
from eha_analysis.infra.gencache import DEFAULT_HEADER, cache_key, compile_module

_HERE = Path(__file__).parent
#: Folder of the model's templates.
TEMPLATES = _HERE / "templates"
#: The line of a template after which its body (the assembled text) starts.
BODY = "# ---- template body: assembled by eha_analysis.core.generated ----\n"
#: The guard every template carries above :data:`BODY` (so that importing it fails).
GUARD = "if not TYPE_CHECKING:  # the guard: this file is a template\n    raise ImportError("
#: The model's templates, in the order their bodies are assembled.
MODEL_TEMPLATES = (TEMPLATES / "oil_dispatch.py", TEMPLATES / "integrator.py")
#: Files the model's code is made from besides its templates: the equations, the scenario
#: functions the integrator calls, the parameter classes and the variable layout.
MODEL_FILES = tuple(_HERE / f for f in ("model.py", "scenario.py", "params.py", "variables.py"))
#: Every file the model's code is made from (text hashed into the key).
SOURCES = MODEL_FILES + MODEL_TEMPLATES


def template(path) -> str:
    """The body of the template file ``path``: its text after the line :data:`BODY`.

    Raises RuntimeError for a file that is not a template (no guard above the body line),
    so that no module is assembled into generated code by mistake.
    """
    text = Path(path).read_text(encoding="utf-8")
    head, sep, body = text.partition(BODY)
    if not sep or GUARD not in head:
        raise RuntimeError(f"{path}: not a template (it needs the guard and the line "
                           f"{BODY.strip()!r})")
    return body


def constants(values) -> str:
    """Source of module constants ``NAME = value`` (``values``: a mapping; each value a
    str, int, float, bool or tuple of those, written as its ``repr``)."""
    for name, v in values.items():
        if not name.isidentifier() or not _literal(v):
            raise TypeError(f"constant {name!r} = {v!r}: not a plain literal")
    return "".join(f"{name} = {v!r}\n" for name, v in values.items())


def _literal(v) -> bool:
    if isinstance(v, tuple):
        return all(_literal(x) for x in v)
    return isinstance(v, (str, int, float, bool))


def assemble(tag, *, printed=None, templates=(), values=None, sources=(), extra=(),
             header=DEFAULT_HEADER, jit=True):
    """Write (once), import and compile a generated module: the one way code is generated.

    Parameters
    ----------
    tag : str
        Short name of the module (part of its file name).
    printed : callable, optional
        Returns the printed functions' sources (:func:`eha_analysis.infra.codegen.function_source`);
        called only when the module's file must be written.
    templates : sequence of path
        Template files whose bodies follow the printed functions, in order.
    values : mapping, optional
        Module constants written first (:func:`constants`); part of the key.
    sources : sequence of path
        Further files the code is made from (the equations' module, the files of the
        functions the code calls); with the templates, part of the key.
    extra : sequence of str
        Further inputs of the code (e.g. the parameter order); part of the key.
    header, jit
        The module's imports and whether its functions are compiled with numba
        (:func:`eha_analysis.infra.gencache.compile_module`).
    """
    values = dict(values or {})
    templates = tuple(Path(t) for t in templates)

    def build():
        parts = [constants(values)] if values else []
        parts += list(printed()) if printed is not None else []
        return parts + [template(t) for t in templates]

    return compile_module(tag, build, sources=(*sources, *templates),
                          extra=(*extra, *(f"{k}={v!r}" for k, v in values.items())),
                          header=header, jit=jit)


def key() -> str:
    """The model module's cache key (changes with any of :data:`SOURCES` or PARAM_NAMES)."""
    return cache_key(SOURCES, PARAM_NAMES)


def _model_functions() -> list:
    """The model module's printed functions (deferred: imports sympy, runs only when the
    module's file must be written)."""
    import sympy as sp

    from eha_analysis.core import model
    from eha_analysis.infra.codegen import function_source

    X, U, P, ROD = model.X, model.U, model.P, model.ROD
    rhs, aux = model.plant_equations()
    x1, xc, xcd, rod, P1, P2 = sp.symbols("x1 xc xcd rod P1 P2", real=True)
    sc = lambda n: (n, [])  # noqa: E731  scalar argument

    def both(name, args, exprs):  # the paper's and the oil model's variant (oil_dispatch.py)
        return [function_source(f"_{name}_paper", args, model.paper_variant(exprs)),
                function_source(f"_{name}_oil", args, exprs)]

    return [
        *both("plant_rhs", [("x", X), ("u", U), ("p", P)], list(rhs)),
        *both("plant_rhs_mode", [("x", X), ("u", U), ("p", P), sc("rod")],
              list(model.plant_equations(rod=ROD)[0])),
        function_source("valve_switch", [("x", X), ("p", P)],
                        [model.valve_switch(X[1], X[2], X[3])]),
        function_source("stiff_regime", [("x", X), ("p", P)],
                        [model.stiff_regime(X[0], X[2], X[3])]),
        function_source("plant_jacobian_mode", [("x", X), ("u", U), ("p", P), sc("rod")],
                        [sp.Float(e) if e.is_Number else e for e in model.plant_jacobian()]),
        *both("plant_aux", [("x", X), ("u", U), ("p", P)], list(aux)),
        # x3 and xc' depend on the state only: the plant block has no direct feedthrough
        *both("plant_out", [("x", X), ("p", P)], [aux[0], aux[1]]),
        function_source("cm_alpha", [sc("x1"), ("p", P)], [model.alpha(x1)]),
        function_source("cm_beta", [sc("x1"), ("p", P)], [model.beta(x1)]),
        function_source("cm_gamma", [sc("x1"), sc("xc"), sc("xcd"), sc("rod"), ("p", P)],
                        [model.gamma(x1, xc, xcd, rod)]),
        function_source("cm_phi", [sc("x1"), sc("P1"), sc("P2"), ("p", P)],
                        [model.phi(x1, P1, P2)]),
    ]


@lru_cache(maxsize=None)
def compiled(jit: bool = True):
    """The generated and compiled numeric functions (module docstring), built once per
    process; ``jit=False``: the same module in plain Python (what the compiled code does,
    step by step, for tests and debugging)."""
    return assemble("model", printed=_model_functions, templates=MODEL_TEMPLATES,
                    sources=MODEL_FILES, extra=PARAM_NAMES, jit=jit)


def __getattr__(name):
    """``generated.plant_step`` etc.: the compiled module's functions (for readers and linters)."""
    if name.startswith("__"):
        raise AttributeError(name)
    return getattr(compiled(), name)
