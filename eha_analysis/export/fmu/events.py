"""The plant's equations as the FMU evaluates them: every switch on the state or the
inputs frozen as a Boolean mode with its event indicator, and the valve's switching
function (the package docstring, :mod:`eha_analysis.export.fmu`, explains the events).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import sympy as sp
from sympy.core.relational import Relational

from eha_analysis.core import model
from eha_analysis.infra.errors import EHAError

#: The states and inputs: a relation on them is a switch (an event), one on parameters is not.
KNOWN = frozenset(model.X) | frozenset(model.U)
_HALF = sp.Rational(1, 2)
def _depends_on_knowns(e) -> bool:
    return bool(e.free_symbols & KNOWN)


def _max_min_as_piecewise(expr):
    """Each Max/Min of the state or inputs as a Piecewise with a relation (its switch)."""
    def is_switch(e):
        return isinstance(e, (sp.Max, sp.Min)) and _depends_on_knowns(e)

    def rewrite(e):
        a = e.args[0]
        b = type(e)(*e.args[1:]) if len(e.args) > 2 else e.args[1]
        cond = sp.Ge(a, b) if isinstance(e, sp.Max) else sp.Le(a, b)
        return sp.Piecewise((a, cond), (b, True))

    while expr.has(sp.Max, sp.Min) and any(is_switch(e) for e in sp.preorder_traversal(expr)):
        expr = expr.replace(is_switch, rewrite)
    return expr


def _indicator(rel):
    """Continuous function that is > 0 where the relation holds (its event indicator)."""
    if isinstance(rel, (sp.StrictLessThan, sp.LessThan)):
        return rel.rhs - rel.lhs
    if isinstance(rel, (sp.StrictGreaterThan, sp.GreaterThan)):
        return rel.lhs - rel.rhs
    raise EHAError(f"export-fmu: the plant equations switch on {rel}, which is not an "
                   "inequality; an FMU event needs a sign change")


@dataclass(frozen=True)
class PlantEquations:
    """The plant's equations in the form the FMU evaluates (mode-frozen, see module doc).

    Attributes
    ----------
    rhs, aux : sympy.Matrix
        d/dt of the states and the auxiliary outputs of ``plant_equations(rod=ROD)``
        with each switch on the state or inputs replaced by ``mode_k > 1/2``.
    modes : tuple of sympy.Symbol
        The Boolean mode variables (1: the relation holds).
    relations : tuple of sympy relational
        The relation behind each mode (evaluated at events).
    indicators : tuple of sympy.Expr
        The event indicator of each mode (> 0 where the relation holds).
    switch : sympy.Expr
        The valve's switching function g(x).
    switch_gradient : tuple of sympy.Expr
        dg/dx (constant: g is linear in the state), so dg/dt = dg/dx . f.
    """

    rhs: sp.Matrix
    aux: sp.Matrix
    modes: tuple
    relations: tuple
    indicators: tuple
    switch: sp.Expr
    switch_gradient: tuple

    def switch_rate(self, f):
        """dg/dt for the rate vector ``f``."""
        return sum((gk * fk for gk, fk in zip(self.switch_gradient, f)), sp.S.Zero)

    def dependencies(self):
        """The states and inputs each state derivative and each auxiliary output depends on,
        in either valve position and while sliding (there through lam(a1, a0), where the
        two positions differ). Returns (per derivative, per aux output) lists of sets."""
        f1, f0 = self.rhs.subs(model.ROD, 1), self.rhs.subs(model.ROD, 0)
        b1, b0 = self.aux.subs(model.ROD, 1), self.aux.subs(model.ROD, 0)
        lam = self.switch_rate(f1).free_symbols | self.switch_rate(f0).free_symbols

        def deps(e1, e0):
            s = e1.free_symbols | e0.free_symbols
            if sp.simplify(e1 - e0) != 0:
                s |= lam
            return s & KNOWN

        return ([deps(e1, e0) for e1, e0 in zip(f1, f0)],
                [deps(e1, e0) for e1, e0 in zip(b1, b0)])


@lru_cache(maxsize=None)
def plant_equations_for_events() -> PlantEquations:
    """The plant equations with every switch on the state or inputs frozen as a mode."""
    # the paper's plant (plant.oil_model = 0 substituted): with the deep-sea
    # property models in, dependencies()' simplify of the branch differences takes minutes;
    # the FMU's oil_model parameter is therefore inert (the FMU is the paper preset's plant)
    rhs, aux = model.plant_equations(rod=model.ROD, oil_properties=False)
    rhs = rhs.applyfunc(_max_min_as_piecewise)
    aux = aux.applyfunc(_max_min_as_piecewise)
    rels = set()
    for e in list(rhs) + list(aux):
        rels |= {r for r in e.atoms(Relational) if _depends_on_knowns(r)}
    rels = sorted(rels, key=sp.default_sort_key)
    modes = tuple(sp.Symbol(f"mode_{k + 1}", real=True) for k in range(len(rels)))
    repl = {r: sp.StrictGreaterThan(m, _HALF) for r, m in zip(rels, modes)}
    rhs_f, aux_f = rhs.xreplace(repl), aux.xreplace(repl)
    for e in list(rhs_f) + list(aux_f):
        left = [r for r in e.atoms(Relational) if _depends_on_knowns(r)]
        if left:
            raise EHAError(f"export-fmu: switch {left[0]} of the plant equations was not frozen")
    g = model.valve_switch(*model.X[1:4])
    grad = tuple(sp.diff(g, xk) for xk in model.X)
    if any(_depends_on_knowns(gk) for gk in grad):
        raise EHAError("export-fmu: the valve's switching function is not linear in the state")
    return PlantEquations(rhs_f, aux_f, modes, tuple(rels), tuple(_indicator(r) for r in rels),
                          g, grad)
