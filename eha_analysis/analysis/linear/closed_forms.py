"""Closed forms of eq. (6): transfer functions, hydraulic stiffness, omega_h and zeta_h.

Derived symbolically from the Jacobians of the control-oriented model
(:func:`eha_analysis.analysis.linear.jacobians.control_jacobians`), not typed.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from functools import lru_cache

import sympy as sp

from eha_analysis.analysis.linear.jacobians import control_jacobians
from eha_analysis.core import model, variables
from eha_analysis.core.params import PlantParams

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
        vals = _closed_form_fn()(plant.V1(x1), plant.V2(x1), x1, xc, variables.param_vector(plant))
        return dict(zip(_CF_KEYS, (float(v) for v in vals)))


_CF_KEYS = ("stiffness", "natural_frequency", "damping", "gamma_coefficient_extend",
            "gamma_coefficient_retract")


@lru_cache(maxsize=None)
def _closed_form_fn():
    cf = closed_form()
    args = (V1_SYM, V2_SYM, sp.Symbol("x1", real=True), sp.Symbol("xc", real=True), model.P)
    return sp.lambdify(args, [getattr(cf, k) for k in _CF_KEYS], modules="math")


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
