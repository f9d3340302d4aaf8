"""Section 'model': the plant's equations printed from the sympy definition, its parameters and the scenario.
"""

from __future__ import annotations

from eha_analysis.core import variables
from eha_analysis.figures.paper import SCENARIO_CAPTION, scenario_figure
from eha_analysis.report import equations
from eha_analysis.report.assumptions import parameter_rows
from eha_analysis.report.blocks import (
    Column,
    Equation,
    Figure,
    Table,
    Text,
)
from eha_analysis.infra.units import display, fmt, fmt_quantity, quantity_unit
from eha_analysis.report import notation
from eha_analysis.report.context import section


@section("model", "The model and its parameters")
def build_model(ctx):
    ctx.save_json("params", ctx.cfg.to_dict())
    sym = equations.latex
    import sympy as sp

    def symbol(name):
        return "$" + sym(sp.Symbol(name, real=True)) + "$"

    # the equations are in SI; the report shows each signal in its display unit
    signals = ([[symbol(n), "state", u, display(u)[0], d] for n, u, d in
                zip(variables.STATE_NAMES, variables.STATE_UNITS, variables.STATE_DOCS)] +
               [[symbol(n), "input", u, display(u)[0], d] for n, u, d in
                zip(variables.INPUT_NAMES, variables.INPUT_UNITS, variables.INPUT_DOCS)])
    blocks = [
        Text("The simulation plant has five states and four inputs (paper section 2.1). "
             "Every equation below is printed from the one symbolic definition of the model, "
             "from which the simulation code is also generated; recurring sub-expressions are "
             "shown by name and listed after."),
        Table("signals", "States and inputs of the simulation plant.",
              [Column("symbol"), Column("kind"), Column("unit in the equations (SI)"),
               Column("shown in"), Column("meaning")], signals),
    ]
    for label, tex, note in equations.equations(equations.plant_listing()):
        blocks.append(Equation(tex, label, note))
    blocks.append(Text("These are the paper's equations, with constant $\\beta_{e}$, $B_{m}$ "
                       "and leakage coefficients (the oil property models off, in every "
                       "preset). The depth study switches the property models on in the same "
                       "definition: $\\beta_{e}$ of each chamber and of the compensator from "
                       "the oil at its absolute pressure and the water's temperature (with "
                       "free air), and the viscous part of $B_{m}$ and $C_{i}$, $C_{e}$, "
                       "$C_{p}$, $G_{v}$ scaled with the oil's viscosity."))
    blocks.append(Text("Here $s = 1$ when the compensator is tied to the rod side. The "
                       "control-oriented model of paper eq. (6) is written in the load force "
                       "$x_{3} = (P_{1} - P_{s0}) A_{1} - (P_{2} - P_{s0}) A_{2}$; the "
                       "controllers and observers use it with the controller's model copy."))
    for label, tex, note in equations.equations(equations.control_listing()):
        blocks.append(Equation(tex, label, note))
    rows = [[notation.parameter(k), *(_SWITCHES[k](v) if k in _SWITCHES else
                                      _shown(v, "Pa (modulus)" if k in _MODULI else unit)),
             source_text(src)] for k, v, unit, src, _ in parameter_rows(ctx.cfg)]
    blocks.append(Table("parameters", "The parameter set: each value in its display unit and "
                        "where it comes from (Table 1: the paper's Table 1; the table of "
                        "deviations gives the reason for each value the paper does not print). "
                        "The symbols are in the glossary.",
                        [Column("parameter"), Column("value", align="right"), Column("unit"),
                         Column("source")], rows))
    blocks.append(Text("The scenario of paper section 3.1 drives every closed-loop run: the "
                       "reference trajectory ([Figure 3 of the paper, replicated]"
                       "(#fig-fig3_reference)), the external load $F(t)$ and the mismatch terms "
                       r"$\Delta\tilde{d}_{1}(t)$, $\Delta\tilde{d}_{2}(t)$ with the shock at "
                       f"{ctx.cfg.scenario.shock.time:g} s (below)."))
    blocks.append(Figure(_scenario_figure(ctx), SCENARIO_CAPTION))
    cm = ctx.cfg.controller_model
    mm = ctx.cfg.mismatch
    blocks.append(Table("controller_model", "The controllers' and observers' model copy "
                        "differs from the plant in two values (paper section 3.1).",
                        [Column("parameter"), Column("plant", align="right"),
                         Column("model copy", align="right"), Column("factor", "", 3)],
                        [[r"$\beta_{e}$", fmt_quantity(ctx.cfg.plant.beta_e, "Pa (modulus)", 4),
                          fmt_quantity(cm.beta_e, "Pa (modulus)", 4), mm.beta_e_factor],
                         ["$B_{m}$", f"{fmt(ctx.cfg.plant.B_m, 4)} N s/m",
                          f"{fmt(cm.B_m, 4)} N s/m", mm.B_m_factor]]))
    return blocks


def _scenario_figure(ctx) -> str:
    """The scenario's load and mismatch terms over the whole run (the trajectory is the
    paper's Figure 3, in the figures section)."""
    return ctx.save_figure(scenario_figure(ctx.cfg), "scenario")


#: Parameters in these SI units are shown in another display unit than their kind's default.
_MODULI = {"plant.beta_e", "plant.K_oil"}


#: Parameters that are switches, shown as words (value, unit).
_SWITCHES = {
    "plant.oil_model": lambda v: ("on (the depth study)" if v else
                                  "off (constant properties, as the paper)", "–"),
    "plant.spring_sign": lambda v: ("+1 (the paper's law)" if v > 0 else
                                    "−1 (a spring that relaxes as oil is expelled)", "–"),
    "plant.c_mech": lambda v: (("none (rigid walls; the depth study fits the walls)", "–")
                               if v == 0 else _shown(v, "1/Pa")),
}


def _shown(v, unit):
    """(value, unit) of a parameter as the report shows it: numbers in the display unit of
    their kind (:func:`eha_analysis.infra.units.quantity_unit`), switches and names as
    words."""
    if isinstance(v, bool):
        return ("yes" if v else "no"), ""
    if isinstance(v, str):
        return v, ""
    if unit in ("", "-"):
        return fmt(v, 6, trim=True), "–"
    shown, k = quantity_unit(v, unit)
    return fmt(v * k, 6, trim=True), shown


def source_text(src: str) -> str:
    """A parameter's source as the parameter table gives it: the paper's reference, or "ours"
    for a value the paper does not give (its reason is in the table of deviations)."""
    if src.startswith(("chosen", "inferred")):
        return "ours (deviations table)"
    if "(" in src and src.startswith("Table 1"):
        return "Table 1"
    return src
