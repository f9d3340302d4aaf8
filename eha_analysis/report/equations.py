"""The model's equations for the report, as LaTeX printed from the one sympy definition.

Nothing is typed a second time: each right-hand side is an expression of
:mod:`eha_analysis.core.model` (``plant_equations()``, ``alpha``, ``beta``,
``gamma``, ``phi``, ``control_model_equations()``...) passed through
``sympy.latex``. For readability, recurring sub-expressions are replaced by
named symbols first (V_1, V_2, P_c, Q_c, ...) with ``xreplace``; each
replacement must match, or :class:`LookupError` is raised (the model changed
and this listing needs a look), and the replaced sub-expressions are
themselves listed as equations.
"""

from __future__ import annotations

import sympy as sp

from eha_analysis.core import model

#: How plant symbols print (sympy's default is fine for A_1, beta_e, P_s0, ...).
SYMBOL_NAMES = {
    "xc": r"x_{c}", "xcd": r"\dot{x}_{c}", "d1": r"\tilde{d}_{1}", "d2": r"\tilde{d}_{2}",
    "stroke": r"x_{\max}", "dP_relief": r"\Delta P_{r}", "G_relief": r"G_{r}",
    "k_stop": r"k_{s}", "c_stop": r"c_{s}", "F_stop": r"F_{s}", "Q_r": r"Q_{r}",
    "V_c": r"V_{c}", "P_c": r"P_{c}", "Q_c": r"Q_{c}", "L_1": r"L_{1}", "L_2": r"L_{2}",
    "L_p": r"L_{p}", "alpha": r"\alpha", "beta": r"\beta", "gamma": r"\gamma",
    "varphi": r"\varphi", "V_1": r"V_{1}", "V_2": r"V_{2}", "s": "s",
    "spring_sign": r"\sigma_{K}", "dp_c0": r"\Delta p_{c0}",
}


def latex(expr) -> str:
    """``sympy.latex`` with the report's symbol names."""
    names = {sym: SYMBOL_NAMES[sym.name] for sym in expr.free_symbols if sym.name in SYMBOL_NAMES}
    return sp.latex(expr, symbol_names=names)


def _abbreviate(expr, pairs, where):
    for sub, sym in pairs:
        new = expr.xreplace({sub: sym})
        if new == expr:  # e.g. -Q_r inside a product: subs matches partial products
            new = expr.subs(sub, sym)
        if new == expr:
            raise LookupError(f"{where}: sub-expression for {sym} not found; "
                              f"eha_analysis.core.model changed, update report/equations.py")
        expr = new
    return expr


def _sym(name):
    return sp.Symbol(name, real=True)


def plant_listing():
    """``[(label, lhs LaTeX, rhs expression, note), ...]`` for the simulation plant."""
    x1, x2, P1, P2, xc = model.X
    # the paper's plant (oil_model = 0: constant beta_e, B_m, leakages); the property
    # models of the depth study are listed in words by the model section
    rhs, aux = model.plant_equations(oil_properties=False)
    V1s, V2s, Pcs, Qcs, Qrs, Vcs, Fs, s = map(_sym, ("V_1", "V_2", "P_c", "Q_c", "Q_r", "V_c",
                                                     "F_stop", "s"))
    V1, V2 = model.volumes(x1)
    Pc = model.compensator_pressure(xc)
    Vc = model.compensator_volume(xc)
    Qr = model.relief_flow(P1, P2)
    rod = model.valve_rod_side(x2, P1, P2)
    Qc = aux[2]
    Fstop = [p for p in rhs[1].atoms(sp.Piecewise)]
    if len(Fstop) != 1:
        raise LookupError("plant force balance: expected one Piecewise (the end stops)")
    Fstop = Fstop[0]
    # valve branches: Qc1 (head side) and Qc2 (rod side), built as model.plant_equations does
    Qc1 = sp.Piecewise((0, rod), (Qc, True))
    Qc2 = sp.Piecewise((Qc, rod), (0, True))
    vol = [(V1, V1s), (V2, V2s)]
    dx2 = _abbreviate(rhs[1], [(Fstop, Fs)], "force balance")
    dP1 = _abbreviate(rhs[2], [(Qc1, (1 - s) * Qcs), (Qr, Qrs)] + vol[:1], "head-side pressure")
    dP2 = _abbreviate(rhs[3], [(Qc2, s * Qcs), (Qr, Qrs)] + vol[1:], "rod-side pressure")
    dxc = _abbreviate(rhs[4], [(Qc, Qcs), (Vc, Vcs)], "compensator")
    qc = _abbreviate(Qc, [(rod, sp.Eq(s, 1)), (Pc, Pcs)], "compensator flow")
    return [
        ("plant-force", r"\dot{x}_{1} = x_{2},\quad \dot{x}_{2}", dx2, "paper eq. (1)"),
        ("plant-p1", r"\dot{P}_{1}", dP1, "paper eq. (2)"),
        ("plant-p2", r"\dot{P}_{2}", dP2, "paper eq. (2)"),
        ("plant-xc", r"\dot{x}_{c}", dxc, "paper eq. (5), massless diaphragm"),
        ("plant-qc", r"Q_{c}", qc, "paper eqs. (3)-(4); s = 1: rod side tied"),
        ("plant-pc", r"P_{c}", Pc, "paper, static diaphragm balance"),
        ("plant-vc", r"V_{c}", Vc, "compressible volume on the compensator side, eq. (5)"),
        ("plant-v1", r"V_{1}", V1, "head-side volume"),
        ("plant-v2", r"V_{2}", V2, "rod-side volume"),
        ("plant-qr", r"Q_{r}", Qr, "cross-port relief valves (ours)"),
        ("plant-stop", r"F_{s}", Fstop, "end stops (ours)"),
    ]


def control_listing():
    """``[(label, lhs, rhs, note), ...]`` for the control-oriented model, eq. (6)."""
    x1 = model.X[0]
    xc = model.X[4]
    xcd, s = _sym("xcd"), _sym("s")
    al, be, ga = _sym("alpha"), _sym("beta"), _sym("gamma")
    states, inputs, rhs = model.control_model_equations()
    x1c = states[0]
    dx3 = _abbreviate(rhs[2], [(model.alpha(x1c), al), (model.beta(x1c), be)], "eq. (6)")
    dx3 = dx3.xreplace({inputs[2]: ga})
    g = sp.Piecewise((model.gamma(x1, xc, xcd, 1), sp.Eq(s, 1)),
                     (model.gamma(x1, xc, xcd, 0), True))
    vol = [(v, _sym(n)) for v, n in zip(model.volumes(x1), ("V_1", "V_2"))]
    g = _abbreviate(g, [(model.compensator_volume(xc), _sym("V_c"))] + vol, "gamma")
    phi = model.phi(x1, model.X[2], model.X[3])
    L1, L2, Lp, _ = model.leakages(model.X[2], model.X[3])
    phi = _abbreviate(phi, [(L1, _sym("L_1")), (L2, _sym("L_2")), (Lp, _sym("L_p"))] + vol, "phi")
    return [
        ("cm-x3", r"\dot{x}_{3}", dx3, "paper eq. (6), leakage neglected"),
        ("cm-alpha", r"\alpha(x_{1})", _abbreviate(model.alpha(x1), vol, "alpha"), "paper eq. (6)"),
        ("cm-beta", r"\beta(x_{1})", _abbreviate(model.beta(x1), vol, "beta"), "paper eq. (6)"),
        ("cm-gamma", r"\gamma", g, "paper eq. (6) with the factor $\\dot{x}_{c}$ the paper dropped"),
        ("cm-phi", r"\varphi", phi, "paper eq. (6), leakage term"),
    ]


def equations(listing):
    """``[(label, full LaTeX, note)]`` of a listing."""
    return [(label, f"{lhs} = {latex(rhs)}", note) for label, lhs, rhs, note in listing]


def model_equations() -> list:
    """The plant's and the control model's equations: ``[(label, LaTeX, note), ...]``.

    Printed by ``sympy.latex`` from the one symbolic definition (:mod:`eha_analysis.core.model`).

    Examples
    --------
    >>> import eha_analysis as eha
    >>> label, tex, note = eha.model_equations()[0]
    >>> bool(tex)
    True
    """
    return equations(plant_listing() + control_listing())
