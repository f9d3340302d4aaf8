"""Template of the oil-model dispatch: text that core/generated.py assembles, not a module.

Each function here evaluates the paper's equations when ``oil_model = 0`` and those with
the oil's property models otherwise; both variants are printed from the same sympy
expressions (:func:`eha_analysis.core.model.plant_equations`, and
:func:`eha_analysis.core.model.paper_variant` for the first) as ``_<name>_paper`` and
``_<name>_oil`` into the assembled module (:mod:`eha_analysis.core.generated`).

With the models off (every preset) the oil expressions (powers and logarithms of the
bulk-modulus model, three per right-hand side) are not evaluated at all: the loop runs as
fast as before the models existed (they doubled its time), and the values are those of the
full definition with ``oil_model = 0`` (``beta_e + 0 (...)`` is beta_e exactly), i.e.
bitwise the paper's. ``_OIL_MODEL`` is a module constant, which numba compiles as the
literal index.
"""
from typing import TYPE_CHECKING

if not TYPE_CHECKING:  # the guard: this file is a template
    raise ImportError("eha_analysis/core/templates/oil_dispatch.py is a template, not a "
                      "module: its functions run inside the generated model module (use "
                      "eha_analysis.core.generated)")

if TYPE_CHECKING:  # printed from the sympy equations into the assembled module
    from eha_analysis.core.generated import (
        _plant_aux_oil,
        _plant_aux_paper,
        _plant_out_oil,
        _plant_out_paper,
        _plant_rhs_mode_oil,
        _plant_rhs_mode_paper,
        _plant_rhs_oil,
        _plant_rhs_paper,
    )

# ---- template body: assembled by eha_analysis.core.generated ----
from eha_analysis.core.variables import PARAM_NAMES as _PARAM_NAMES

#: Index of ``oil_model`` in the parameter vector p (the order is part of the module's key).
_OIL_MODEL = _PARAM_NAMES.index("oil_model")


def plant_rhs(x, u, p):
    if p[_OIL_MODEL] == 0.0:  # oil_model off: the paper's equations
        return _plant_rhs_paper(x, u, p)
    return _plant_rhs_oil(x, u, p)


def plant_rhs_mode(x, u, p, rod):
    if p[_OIL_MODEL] == 0.0:
        return _plant_rhs_mode_paper(x, u, p, rod)
    return _plant_rhs_mode_oil(x, u, p, rod)


def plant_aux(x, u, p):
    if p[_OIL_MODEL] == 0.0:
        return _plant_aux_paper(x, u, p)
    return _plant_aux_oil(x, u, p)


def plant_out(x, p):
    if p[_OIL_MODEL] == 0.0:
        return _plant_out_paper(x, p)
    return _plant_out_oil(x, p)
