"""The linearization's Jacobians: derived once with sympy, printed and cached in one way.

Symbolic (:func:`full_jacobians`, :func:`control_jacobians`): ``sympy.Matrix.jacobian`` of
the one definition of the equations in :mod:`eha_analysis.core.model` -- the plant's state
Jacobian is :func:`eha_analysis.core.model.plant_jacobian` itself (the integrator's
stiffness estimate evaluates the same expression with the valve state as a symbol), with
the valve branch fixed before differentiating.

Numeric (:func:`full_matrices`, :func:`control_matrices`): the entries printed by the
model's printer (:func:`eha_analysis.infra.codegen.function_source`, with sympy's default
common-subexpression pass, as ``lambdify`` printed them before) into a module that
:func:`eha_analysis.core.generated.assemble` writes to the generated-code cache, in plain
Python (``jit=False``: a few evaluations per analysis do not pay for a compilation). The
symbolic derivation then runs once per cache key instead of once per process; the key
covers the model's files, this file and the parameter order, as the compiled model's does.
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

import numpy as np
import sympy as sp

from eha_analysis.core import generated, model, variables

#: Shapes of the full model's A, B, C, D (states x1, x2, P1, P2, xc; inputs w, F, d1, d2;
#: outputs x1, x2, x3, P1, P2, xc, xc_dot) and of the control model's A, B.
FULL_SHAPES = ((5, 5), (5, 4), (7, 5), (7, 4))
CONTROL_SHAPES = ((3, 3), (3, 3))


@lru_cache(maxsize=None)
def full_jacobians(rod_side: bool):
    """Symbolic Jacobians of the simulation plant with the valve branch fixed.

    Parameters
    ----------
    rod_side : bool
        True: compensator tied to the rod side (s = 1); False: head side.

    Returns
    -------
    A, B, C, D : sympy.Matrix
        d rhs/d X (5x5), d rhs/d U (5x4), d y/d X (7x5), d y/d U (7x4), with
        y = (x1, x2, x3, P1, P2, xc, xc_dot). End-stop and relief terms remain
        as Piecewise/Heaviside of the state.
    """
    rod = sp.Integer(1 if rod_side else 0)
    rhs, aux = model.plant_equations(rod=rod)
    X, U = sp.Matrix(model.X), sp.Matrix(model.U)
    vbp = model.SYM["valve_by_pressure"]
    if rhs.has(vbp) or aux[:2, :].has(vbp):  # pragma: no cover - guards a model change
        raise RuntimeError("valve condition not found in plant_equations(); the branch "
                           "substitution of linear.full_jacobians needs updating")
    y = sp.Matrix([X[0], X[1], aux[0], X[2], X[3], X[4], aux[1]])
    return model.plant_jacobian(rod=rod), rhs.jacobian(U), y.jacobian(X), y.jacobian(U)


@lru_cache(maxsize=None)
def control_jacobians():
    """Symbolic Jacobians of eq. (6): A = d f/d (x1,x2,x3), B = d f/d (w,F,gamma).

    Returns
    -------
    states, inputs : tuple of sympy.Symbol
    A, B : sympy.Matrix (3x3, 3x3)
    """
    states, inputs, rhs = model.control_model_equations()
    return states, inputs, rhs.jacobian(sp.Matrix(states)), rhs.jacobian(sp.Matrix(inputs))


#: The numeric Jacobians' functions in the cached module, by valve branch.
_FULL = {True: "full_jacobians_rod", False: "full_jacobians_head"}


def _printed() -> list:
    """The Jacobians' entries printed as functions returning them row by row, A then B ...
    (deferred: runs only when the cached module must be written)."""
    from eha_analysis.infra.codegen import function_source

    out = []
    for rod_side, name in _FULL.items():
        mats = full_jacobians(rod_side)
        out.append(function_source(name, [("x", model.X), ("u", model.U), ("p", model.P)],
                                   [e for M in mats for e in M], optimizations=None))
    states, inputs, A, B = control_jacobians()
    out.append(function_source("control_jacobians", [("x", states), ("u", inputs),
                                                     ("p", model.P)], [*A, *B],
                               optimizations=None))
    return out


@lru_cache(maxsize=None)
def module():
    """The cached module of the numeric Jacobians (module docstring)."""
    return generated.assemble("linear", printed=_printed,
                              sources=(*generated.SOURCES, Path(__file__)),
                              extra=variables.PARAM_NAMES, jit=False)


def _matrices(values, shapes) -> tuple:
    flat = np.asarray(values, dtype=float)
    out, k = [], 0
    for r, c in shapes:
        out.append(flat[k:k + r * c].reshape(r, c))
        k += r * c
    return tuple(out)


def full_matrices(rod_side: bool, x, u, p) -> tuple:
    """A, B, C, D of the full plant (:func:`full_jacobians`) at state x, inputs u and
    parameter vector p [SI], as float arrays."""
    return _matrices(getattr(module(), _FULL[bool(rod_side)])(x, u, p), FULL_SHAPES)


def control_matrices(x, u, p) -> tuple:
    """A, B of eq. (6) (:func:`control_jacobians`) at (x1, x2, x3), (w, F, gamma) and
    parameter vector p [SI], as float arrays."""
    return _matrices(module().control_jacobians(x, u, p), CONTROL_SHAPES)
