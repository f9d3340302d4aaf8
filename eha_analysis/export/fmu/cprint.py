"""C printing of the FMU's equations: sympy's C99 printer with common subexpressions, one
``static`` function per group of expressions (``eha_rhs``, ``eha_aux``, the valve's switch
and the modes' indicators), the body of the generated header (:mod:`.header`)."""

from __future__ import annotations

import sympy as sp
from sympy.printing.c import C99CodePrinter

from eha_analysis.core import model, variables
from eha_analysis.export.fmu.events import PlantEquations, plant_equations_for_events


class _CPrinter(C99CodePrinter):
    """C99, relations in parentheses (they appear as values: ``(x1 < 0) ? ... : ...``)."""

    def _print_Relational(self, expr):
        return "(" + super()._print_Relational(expr) + ")"


PRINTER = _CPrinter()


def c_function(name, args, exprs, scalar_return=False) -> str:
    """C source of ``static void name(args..., double *out_)`` filling ``out_[i] = exprs[i]``
    (or ``static double name(args...)`` returning the single expression).

    ``args``: list of (C name, symbols) -- an array whose entries bind the symbols in
    order -- or (C name, None), a scalar argument named like its symbol. Only the
    symbols used are bound; common subexpressions are named ``t_k`` (sympy's cse).
    """
    subs, reduced = sp.cse(list(exprs), symbols=sp.numbered_symbols("t_"), optimizations="basic")
    used = set()
    for _, e in subs:
        used |= e.free_symbols
    for e in reduced:
        used |= e.free_symbols
    params = [f"double {a}" if syms is None else f"const double *{a}" for a, syms in args]
    if not scalar_return:
        params.append("double *out_")
    head = "static double" if scalar_return else "static void"
    lines = [f"{head} {name}({', '.join(params)})", "{"]
    for arg, syms in args:
        bound = [(k, s) for k, s in enumerate(syms or ()) if s in used]
        if (sp.Symbol(arg, real=True) not in used) if syms is None else not bound:
            lines.append(f"    (void){arg};")
        for k, s in bound:
            lines.append(f"    const double {s.name} = {arg}[{k}];")
    for sym, e in subs:
        lines.append(f"    const double {sym.name} = {PRINTER.doprint(e)};")
    if scalar_return:
        lines.append(f"    return {PRINTER.doprint(reduced[0])};")
    else:
        for k, e in enumerate(reduced):
            lines.append(f"    out_[{k}] = {PRINTER.doprint(e)};")
    lines.append("}")
    return "\n".join(lines) + "\n"


def equations_c_source(eq: PlantEquations | None = None) -> str:
    """The C functions printed from the sympy equations: ``eha_rhs`` and ``eha_aux`` (the
    state derivatives and auxiliary outputs with the valve state ``rod`` and the modes
    held), ``eha_switch`` (g) and ``eha_switch_rate`` (dg/dt of a rate vector),
    ``eha_indicators``, ``eha_indicator_rates`` and ``eha_conditions`` (the modes' event
    indicators, their rates and their relations)."""
    eq = eq or plant_equations_for_events()
    X, U, P = model.X, model.U, model.P
    fsyms = sp.symbols([f"f_{n}" for n in variables.STATE_NAMES], real=True)
    rel_values = [sp.Piecewise((1, r), (0, True)) for r in eq.relations]
    parts = [
        c_function("eha_rhs", [("x_", X), ("u_", U), ("p_", P), ("rod", None), ("m_", eq.modes)],
                   list(eq.rhs)),
        c_function("eha_aux", [("x_", X), ("u_", U), ("p_", P), ("rod", None), ("m_", eq.modes)],
                   list(eq.aux)),
        c_function("eha_switch", [("x_", X), ("p_", P)], [eq.switch], scalar_return=True),
        c_function("eha_switch_rate", [("f_", fsyms), ("p_", P)], [eq.switch_rate(fsyms)],
                   scalar_return=True),
        c_function("eha_indicators", [("x_", X), ("u_", U), ("p_", P)], list(eq.indicators)),
        c_function("eha_conditions", [("x_", X), ("u_", U), ("p_", P)], rel_values),
        c_function("eha_indicator_rates", [("x_", X), ("u_", U), ("p_", P), ("f_", fsyms)],
                   [sum((sp.diff(z, xk) * fk for xk, fk in zip(X, fsyms)), sp.S.Zero)
                    for z in eq.indicators]),
    ]
    return "\n".join(parts)
