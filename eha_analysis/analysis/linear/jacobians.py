"""The linearization's Jacobians and eq. (6)'s closed forms: derived once with sympy, printed
and cached in one way.

Symbolic (:func:`full_jacobians`, :func:`control_jacobians`): ``sympy.Matrix.jacobian`` of
the one definition of the equations in :mod:`eha_analysis.core.model` -- the plant's state
Jacobian is :func:`eha_analysis.core.model.plant_jacobian` itself (the integrator's
stiffness estimate evaluates the same expression with the valve state as a symbol), with
the valve branch fixed before differentiating. Eq. (6)'s closed forms (:func:`closed_form`:
transfer functions, hydraulic stiffness, omega_h, zeta_h) are derived from the control
model's Jacobians, not typed.

Numeric (:func:`full_matrices`, :func:`control_matrices`, :func:`closed_form_values`): the
entries printed by the model's printer (:func:`eha_analysis.infra.codegen.function_source`;
the Jacobians with sympy's common-subexpression pass as it comes, the closed forms whole:
bitwise the numbers ``sympy.lambdify`` gave them) into a module that
:func:`eha_analysis.core.generated.assemble` writes to the generated-code cache, in plain
Python (``jit=False``: a few evaluations per analysis do not pay for a compilation). The
symbolic derivation then runs once per cache key instead of once per process; the key
covers the model's files, this file and the parameter order, as the compiled model's does.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np
import sympy as sp

from eha_analysis.core import generated, model, variables
from eha_analysis.core.params import PlantParams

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


# ----------------------------------------------------------------------------- eq. (6)
@dataclass(frozen=True)
class ClosedForm:
    """Closed-form linear quantities of eq. (6) as sympy expressions.

    Symbols: the parameters of :data:`eha_analysis.core.model.P`, the Laplace
    variable ``s``, the chamber volumes V_1, V_2 (:data:`V1_SYM`,
    :data:`V2_SYM`) and the diaphragm position ``xc``.

    Attributes
    ----------
    s : sympy.Symbol
        Laplace variable [1/s].
    tf_w_x1, tf_w_x3, tf_F_x1 : sympy.Expr
        Transfer functions w -> x1 [m/(rad/s)... i.e. m s/rad], w -> x3 [N s/rad], F -> x1 [m/N].
    stiffness : sympy.Expr
        Hydraulic stiffness K_h = alpha(x1) [N/m] (constant term of the pole polynomial).
    natural_frequency : sympy.Expr
        Hydraulic natural frequency omega_h [rad/s].
    damping : sympy.Expr
        Hydraulic damping ratio zeta_h [-].
    gamma_coefficient_extend, gamma_coefficient_retract : sympy.Expr
        d gamma/d x_c' [N/m] of each branch (eq. 6 with the x_c' factor), at x_c = xc.
    """

    s: sp.Symbol
    tf_w_x1: sp.Expr
    tf_w_x3: sp.Expr
    tf_F_x1: sp.Expr
    stiffness: sp.Expr
    natural_frequency: sp.Expr
    damping: sp.Expr
    gamma_coefficient_extend: sp.Expr
    gamma_coefficient_retract: sp.Expr

    def latex(self) -> dict:
        """LaTeX strings of every expression (keys as the attribute names)."""
        return {f.name: sp.latex(getattr(self, f.name)) for f in dataclasses.fields(self)
                if f.name != "s"}

    def evaluate(self, plant: PlantParams, x1: float, xc: float = 0.0) -> dict:
        """Numeric stiffness [N/m], natural frequency [rad/s], damping [-] and gamma
        coefficients [N/m] at position x1 [m] and diaphragm position xc [m]."""
        return closed_form_values(plant, x1, xc)


_CF_KEYS = ("stiffness", "natural_frequency", "damping", "gamma_coefficient_extend",
            "gamma_coefficient_retract")


#: Chamber-volume symbols used to present the closed forms:
#: V_1 = V_01 + A_1 x_1, V_2 = V_02 - A_2 x_1 [m^3].
V1_SYM, V2_SYM = sp.symbols("V_1 V_2", positive=True)


def volume_subs(x1=None):
    """Substitution {V_1: V_01 + A_1 x1, V_2: V_02 - A_2 x1} (x1 a symbol or a number [m])."""
    x1 = sp.Symbol("x1", real=True) if x1 is None else x1
    V1, V2 = model.volumes(x1)
    return {V1_SYM: V1, V2_SYM: V2}


@lru_cache(maxsize=None)
def closed_form() -> ClosedForm:
    """Derive the closed-form transfer functions, stiffness, omega_h and zeta_h of eq. (6).

    The transfer functions are C (sI - A)^-1 B of the symbolic Jacobians of
    :func:`eha_analysis.core.model.control_model_equations` at rest (x2 = 0, w = 0),
    written with the chamber volumes V_1, V_2 (:data:`V1_SYM`, :data:`V2_SYM`;
    :func:`volume_subs` maps them back to x1). omega_h and zeta_h come from the
    monic quadratic factor s^2 + c1 s + c0 of the F -> x1 pole polynomial
    (omega_h = sqrt(c0), zeta_h = c1 / (2 sqrt(c0))); K_h = m_L c0.

    Examples
    --------
    >>> import eha_analysis as eha
    >>> cf = eha.closed_form()
    >>> round(cf.evaluate(eha.load().plant, 0.15)["natural_frequency"], 1)
    380.5
    """
    states, inputs, A, B = control_jacobians()
    x1, x2, x3 = states
    w, F, g = inputs
    S = model.SYM
    to_vol = {S["V_01"]: V1_SYM - S["A_1"] * x1, S["V_02"]: V2_SYM + S["A_2"] * x1}
    at_rest = {x2: 0, w: 0}
    A0 = A.subs(at_rest).subs(to_vol).applyfunc(sp.cancel)
    B0 = B.subs(at_rest).subs(to_vol).applyfunc(sp.cancel)
    s = sp.Symbol("s")
    G = (s * sp.eye(3) - A0).LUsolve(B0)
    tf_w_x1 = sp.factor(sp.cancel(G[0, 0]))
    tf_w_x3 = sp.factor(sp.cancel(G[2, 0]))
    tf_F_x1 = sp.factor(sp.cancel(G[0, 1]))
    den = sp.Poly(sp.denom(sp.cancel(G[0, 1])), s)
    if den.degree() != 2:  # pragma: no cover - guards a model change
        raise RuntimeError(f"F -> x1 denominator of degree {den.degree()}, expected 2")
    a2, a1, a0 = den.all_coeffs()
    c1, c0 = sp.cancel(a1 / a2), sp.cancel(a0 / a2)
    stiffness = sp.factor(S["m_L"] * c0)
    wn = sp.sqrt(c0)
    zeta = sp.simplify(c1 / (2 * sp.sqrt(c0)))
    xc = sp.Symbol("xc", real=True)
    g_ext = sp.simplify(model.gamma(x1, xc, 1, 1).subs(to_vol))
    g_ret = sp.simplify(model.gamma(x1, xc, 1, 0).subs(to_vol))
    return ClosedForm(s, tf_w_x1, tf_w_x3, tf_F_x1, stiffness, wn, zeta, g_ext, g_ret)


# ----------------------------------------------------------------------------- numeric
#: The numeric Jacobians' functions in the cached module, by valve branch.
_FULL = {True: "full_jacobians_rod", False: "full_jacobians_head"}


def _printed() -> list:
    """The Jacobians' entries printed as functions returning them row by row, A then B ...,
    and the closed forms' values (deferred: runs only when the cached module must be
    written)."""
    from eha_analysis.infra.codegen import function_source

    out = []
    for rod_side, name in _FULL.items():
        mats = full_jacobians(rod_side)
        out.append(function_source(name, [("x", model.X), ("u", model.U), ("p", model.P)],
                                   [e for M in mats for e in M], cse="default"))
    states, inputs, A, B = control_jacobians()
    out.append(function_source("control_jacobians", [("x", states), ("u", inputs),
                                                     ("p", model.P)], [*A, *B],
                               cse="default"))
    cf = closed_form()
    x1, xc = sp.Symbol("x1", real=True), sp.Symbol("xc", real=True)
    out.append(function_source("closed_form_values", [("v", [V1_SYM, V2_SYM, x1, xc]),
                                                      ("p", model.P)],
                               [getattr(cf, k) for k in _CF_KEYS], cse=None))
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


def closed_form_values(plant: PlantParams, x1: float, xc: float = 0.0) -> dict:
    """:meth:`ClosedForm.evaluate`: stiffness [N/m], natural frequency [rad/s], damping [-]
    and gamma coefficients [N/m] at position x1 [m] and diaphragm position xc [m] (from the
    cached module: no symbolic derivation in a process that finds it)."""
    vals = module().closed_form_values((plant.V1(x1), plant.V2(x1), x1, xc),
                                       variables.param_vector(plant))
    return dict(zip(_CF_KEYS, (float(v) for v in vals)))
