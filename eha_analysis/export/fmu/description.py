"""The FMU's modelDescription.xml (FMI 2.0, Model Exchange): its variables and value
references, their units (dimensions from :func:`eha_analysis.infra.units.si_exponents`),
and the model structure's dependencies read from the sympy expressions."""

from __future__ import annotations

import dataclasses
import xml.etree.ElementTree as ET
from dataclasses import dataclass

import sympy as sp

from eha_analysis import __version__
from eha_analysis.core import model, variables
from eha_analysis.core.params import PlantParams
from eha_analysis.export.fmu.cprint import PRINTER
from eha_analysis.export.fmu.events import KNOWN, PlantEquations, plant_equations_for_events
from eha_analysis.infra import units
from eha_analysis.simulation.plant import OUTPUT_NAMES

#: Parameters fixed after initialization (geometry, reference pressure, valve mode: the
#: start state and the switching structure derive from them); the others are tunable.
FIXED_PARAMETERS = ("A_1", "A_2", "A_e", "V_01", "V_02", "V_c0", "stroke", "P_s0",
                    "valve_by_pressure")

VALVE_DOC = ("compensator valve: 0 tied to the head side, 1 tied to the rod side, 2 sliding "
             "on g = 0 (Filippov; both positions push g back to zero)")


@dataclass(frozen=True)
class Variable:
    """One ScalarVariable of the model description."""

    name: str
    type: str  # Real, Integer, Boolean
    vr: int
    causality: str
    variability: str
    initial: str | None
    description: str
    unit: str | None = None
    start: float | bool | None = None
    nominal: float | None = None
    derivative: str | None = None  # name of the state (Real derivatives)


#: Layout of the Real value references: states, their derivatives, inputs, auxiliary
#: quantities, parameters (0, 5, 10, 14, 22; the generated header passes them to the C file).
VR_X = 0
VR_DX = VR_X + len(variables.STATE_NAMES)
VR_U = VR_DX + len(variables.STATE_NAMES)
VR_AUX = VR_U + len(variables.INPUT_NAMES)
VR_P = VR_AUX + len(variables.AUX_NAMES)
#: Names of the Real parameters (all numeric PlantParams fields), in the order of p[].
REAL_PARAMS = variables.PARAM_NAMES[:-1]
assert variables.PARAM_NAMES[-1] == "valve_by_pressure"


def _fmt(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    return repr(float(v))


def nominal_values(pp: PlantParams) -> tuple:
    """Nominal magnitudes of the states (an integrator's absolute tolerances scale with them):
    the stroke [m], a stroke per second [m/s], the sea pressure [Pa] and the diaphragm travel
    that tops up a full stroke's rod-side difference [m]."""
    return (pp.stroke, pp.stroke / 1.0, pp.P_s0, pp.P_s0, (pp.A_1 - pp.A_2) * pp.stroke / pp.A_e)


def model_variables(pp: PlantParams, x0, u0, eq: PlantEquations) -> list:
    """All ScalarVariables, in model-description order."""
    md = {f.name: f.metadata for f in dataclasses.fields(PlantParams)}
    nom = nominal_values(pp)
    out = []
    for k, (n, u, d) in enumerate(zip(variables.STATE_NAMES, variables.STATE_UNITS,
                                      variables.STATE_DOCS)):
        out.append(Variable(n, "Real", VR_X + k, "output", "continuous", "exact",
                            f"{d} (state)", u, float(x0[k]), nominal=nom[k]))
    for k, (n, u, d) in enumerate(zip(variables.STATE_NAMES, variables.STATE_UNITS,
                                      variables.STATE_DOCS)):
        out.append(Variable(f"der({n})", "Real", VR_DX + k, "local", "continuous", "calculated",
                            f"time derivative of the {d}", units.derivative_unit(u),
                            derivative=n))
    for k, (n, u, d) in enumerate(zip(variables.INPUT_NAMES, variables.INPUT_UNITS,
                                      variables.INPUT_DOCS)):
        out.append(Variable(n, "Real", VR_U + k, "input", "continuous", None, d, u,
                            float(u0[k])))
    for k, (n, u, d) in enumerate(zip(variables.AUX_NAMES, variables.AUX_UNITS,
                                      variables.AUX_DOCS)):
        if n == "s":
            d += "; while sliding, the share of the compensator flow into the rod side (lam)"
        out.append(Variable(n, "Real", VR_AUX + k, "output" if n in OUTPUT_NAMES else "local",
                            "continuous", "calculated", d, "1" if u == "-" else u))
    for k, n in enumerate(REAL_PARAMS):
        m = md[n]
        var = "fixed" if n in FIXED_PARAMETERS else "tunable"
        out.append(Variable(n, "Real", VR_P + k, "parameter", var, "exact",
                            f"{m['doc']} Source: {m['source']}.", m["unit"],
                            float(getattr(pp, n))))
    vm = md["valve_mode"]
    out.append(Variable("valve_by_pressure", "Boolean", 0, "parameter", "fixed", "exact",
                        "valve_mode == 'pressure' (true) or 'direction' (false): " + vm["doc"],
                        start=pp.valve_mode == "pressure"))
    out.append(Variable("valve", "Integer", 0, "local", "discrete", "calculated", VALVE_DOC))
    for k, rel in enumerate(eq.relations):
        out.append(Variable(eq.modes[k].name, "Boolean", 1 + k, "local", "discrete", "calculated",
                            f"switch of the plant equations: {PRINTER.doprint(rel).strip('()')} "
                            "(held between events; event indicator "
                            f"{PRINTER.doprint(eq.indicators[k])})"))
    return out


def _unit_element(parent, name):
    u = ET.SubElement(parent, "Unit", name=name)
    exps = units.si_exponents(name)
    ET.SubElement(u, "BaseUnit", {b: str(exps[b]) for b in units.SI_BASE if b in exps})
    for dn, factor in units.display_choices(name):
        ET.SubElement(u, "DisplayUnit", name=dn, factor=repr(factor))


def model_description_xml(pp: PlantParams, x0, u0, guid: str, model_identifier: str,
                          c_file: str, eq: PlantEquations | None = None) -> str:
    """The modelDescription.xml text (FMI 2.0, Model Exchange)."""
    eq = eq or plant_equations_for_events()
    vars_ = model_variables(pp, x0, u0, eq)
    n_z = 2 + len(eq.modes)
    root = ET.Element("fmiModelDescription", {
        "fmiVersion": "2.0", "modelName": model_identifier, "guid": guid,
        "description": "Underwater electro-hydrostatic actuator plant (Nie et al., Electronics "
                       "2022, 11, 1286, eqs. 1-5): pump, single-rod cylinder, pressure "
                       "compensator with its valve, end stops, relief valves",
        "version": __version__,
        "generationTool": f"eha_analysis {__version__} (sympy {sp.__version__})",
        "variableNamingConvention": "flat", "numberOfEventIndicators": str(n_z)})
    me = ET.SubElement(root, "ModelExchange", {
        "modelIdentifier": model_identifier, "needsExecutionTool": "false",
        "completedIntegratorStepNotNeeded": "true",
        "canBeInstantiatedOnlyOncePerProcess": "false",
        "canNotUseMemoryManagementFunctions": "false", "canGetAndSetFMUstate": "true",
        "canSerializeFMUstate": "true", "providesDirectionalDerivative": "false"})
    ET.SubElement(ET.SubElement(me, "SourceFiles"), "File", name=c_file)
    units = ET.SubElement(root, "UnitDefinitions")
    for name in sorted({v.unit for v in vars_ if v.unit}):
        _unit_element(units, name)
    cats = ET.SubElement(root, "LogCategories")
    ET.SubElement(cats, "Category", name="logEvents", description="valve switches and modes")
    ET.SubElement(cats, "Category", name="logStatusError", description="errors")
    ET.SubElement(root, "DefaultExperiment", startTime="0.0", stopTime="1.0", tolerance="1e-06")
    mv = ET.SubElement(root, "ModelVariables")
    index = {}
    for i, v in enumerate(vars_, start=1):
        index[v.name] = i
        attrs = {"name": v.name, "valueReference": str(v.vr), "description": v.description,
                 "causality": v.causality, "variability": v.variability}
        if v.initial:
            attrs["initial"] = v.initial
        sv = ET.SubElement(mv, "ScalarVariable", attrs)
        t = {}
        if v.unit:
            t["unit"] = v.unit
        if v.derivative:
            t["derivative"] = str(index[v.derivative])
        if v.start is not None:
            t["start"] = _fmt(v.start)
        if v.nominal is not None:
            t["nominal"] = _fmt(v.nominal)
        ET.SubElement(sv, v.type, t)
    der_deps, aux_deps = eq.dependencies()
    known_index = {s: index[s.name] for s in KNOWN}

    def dep_text(syms):
        return " ".join(str(i) for i in sorted(known_index[s] for s in syms))

    ms = ET.SubElement(root, "ModelStructure")
    outs = ET.SubElement(ms, "Outputs")
    for v in vars_:
        if v.causality == "output":
            if v.name in variables.STATE_NAMES:
                deps = {model.SYM[v.name]}
            else:
                deps = aux_deps[variables.AUX_NAMES.index(v.name)]
            ET.SubElement(outs, "Unknown", index=str(index[v.name]), dependencies=dep_text(deps))
    ders = ET.SubElement(ms, "Derivatives")
    for k, n in enumerate(variables.STATE_NAMES):
        ET.SubElement(ders, "Unknown", index=str(index[f"der({n})"]),
                      dependencies=dep_text(der_deps[k]))
    init = ET.SubElement(ms, "InitialUnknowns")
    for v in vars_:  # outputs and derivatives calculated at initialization (ascending index)
        if v.initial == "calculated" and (v.causality == "output" or v.derivative):
            ET.SubElement(init, "Unknown", index=str(index[v.name]))
    ET.indent(root, space="  ")
    body = ET.tostring(root, encoding="unicode")
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + body + "\n"
