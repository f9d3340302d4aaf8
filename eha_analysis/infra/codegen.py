"""Print sympy expressions as plain Python functions (one definition, many consumers).

The model equations live once, as sympy expressions in :mod:`eha_analysis.core.model`.
:func:`function_source` prints them as plain Python (``math`` functions,
``x if c else y`` for ``Piecewise``, common subexpressions named);
:mod:`eha_analysis.infra.gencache` writes, imports and compiles the result.
"""

from __future__ import annotations

import sympy as sp
from sympy.printing.pycode import PythonCodePrinter


class _Printer(PythonCodePrinter):
    def _print_Max(self, expr):
        a, b = expr.args[0], sp.Max(*expr.args[1:]) if len(expr.args) > 2 else expr.args[1]
        return f"max({self._print(a)}, {self._print(b)})"

    def _print_Min(self, expr):
        a, b = expr.args[0], sp.Min(*expr.args[1:]) if len(expr.args) > 2 else expr.args[1]
        return f"min({self._print(a)}, {self._print(b)})"


def function_source(name, arrays, exprs, cse="basic"):
    """Python source of ``def name(*arrays): return (exprs...)``.

    Parameters
    ----------
    name : str
        Function name.
    arrays : list of (str, list of sympy.Symbol)
        Each argument is a 1-D array whose entries are bound to the symbols,
        in order (``x1 = x[0]`` ...). A symbol list of length 0 means a
        scalar argument named by the string.
    exprs : list of sympy.Expr
        Returned as a tuple.
    cse : "basic", "default" or None
        Common subexpressions named: by ``sympy.cse`` with its "basic" optimizations (the
        model's functions), by ``sympy.cse`` as it comes ("default": as
        ``sympy.lambdify(cse=True)`` names them), or none (None: each expression printed
        whole, as ``sympy.lambdify`` prints it by default). The linearization's numbers
        are those lambdify gave them, bitwise (:mod:`eha_analysis.analysis.linear.jacobians`).
    """
    printer = _Printer({"fully_qualified_modules": True, "standard": "python3"})
    lines = [f"def {name}({', '.join(a for a, _ in arrays)}):"]
    for arg, syms in arrays:
        for k, s in enumerate(syms):
            lines.append(f"    {s.name} = {arg}[{k}]")
    if cse is None:
        subs, reduced = [], list(exprs)
    else:
        subs, reduced = sp.cse(list(exprs), symbols=sp.numbered_symbols("_c"),
                               optimizations="basic" if cse == "basic" else None)
    for sym, e in subs:
        lines.append(f"    {sym.name} = {printer.doprint(e)}")
    body = ", ".join(printer.doprint(e) for e in reduced)
    lines.append(f"    return ({body},)")
    return "\n".join(lines) + "\n"
