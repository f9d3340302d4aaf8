"""Where we differ from or add to the paper: one table, read from where the code decides it.

Each deviation's reason is read from the docstring or the field's source at the place in the
code that makes the choice (the "one place" rule of the project), so the report cannot
describe a choice the code does not make. A docstring that no longer has the expected
paragraph raises :class:`LookupError`, and the report shows the section as failed instead of
an incomplete table. The values are the parameter set's (or the depth study's defaults), in
the report's display units.
"""

from __future__ import annotations

import dataclasses
import inspect
import re
from dataclasses import dataclass

from eha_analysis.analysis import compensator, depth, ingress
from eha_analysis.core import environment, model, oil_anchor, params
from eha_analysis.figures import paper as figures
from eha_analysis.infra.units import fmt, fmt_quantity
from eha_analysis.simulation import classify, closedloop, controllers, energy, observers, results
from eha_analysis.simulation import sensors as sensor_model


def rst_to_markup(text: str) -> str:
    """RST docstring text -> the report's inline markup (``code``, :math:, roles, emphasis)."""
    text = re.sub(r":math:`([^`]+)`", r"$\1$", text)
    text = re.sub(r":\w+:`~?([^`]+)`", lambda m: "`" + m.group(1).split(".")[-1] + "`", text)
    text = re.sub(r"``([^`]+)``", r"`\1`", text)
    text = re.sub(r"(?<![*\w])\*(?!\*)([^*]+?)\*(?![*\w])", r"\1", text)
    # the repository's note labels ('the notes on the paper, "Observers" O1') mean nothing
    # to a reader of the report: the reason itself is in the text
    note = r'the notes on the paper, "[^"]+" [A-Z]\d+(?:, [A-Z]\d+)*'
    text = re.sub(r"\s*\(" + note + r"\)", "", text)
    text = re.sub(r";\s*" + note + r"(?=\))", "", text)
    return re.sub(r"\s+", " ", text).strip()


def paragraphs(obj) -> list[str]:
    """The docstring's paragraphs, RST section titles (a line underlined) left out."""
    doc = inspect.getdoc(obj) or ""
    doc = re.sub(r"(?m)^[^\n]*\n[-=~]{3,}[ \t]*$", "", doc)
    return [p.strip() for p in re.split(r"\n\s*\n", doc) if p.strip()]


def paragraph(obj, contains: str, start: bool = False, until: str | None = None) -> str:
    """The first docstring paragraph of ``obj`` containing ``contains``, as inline markup.

    ``start=True`` drops the paragraph's text before ``contains``; ``until``
    ends it after the first occurrence of that text.
    """
    for p in paragraphs(obj):
        p = re.sub(r"\s+", " ", p)
        if contains in p:
            if start:
                p = p[p.index(contains):]
            if until is not None and until in p:
                p = p[:p.index(until) + len(until)]
            return rst_to_markup(p)
    raise LookupError(f"{getattr(obj, '__name__', obj)}: no docstring paragraph containing "
                      f"{contains!r}; update eha_analysis/report/assumptions.py")


def bullets(obj, after: str) -> list[str]:
    """The ``* ...`` bullets of the docstring list that follows the line containing ``after``."""
    doc = inspect.getdoc(obj) or ""
    if after not in doc:
        raise LookupError(f"{obj.__name__}: docstring has no {after!r}")
    tail = doc.split(after, 1)[1]
    items, cur = [], None
    for line in tail.splitlines()[1:]:
        if line.startswith("* "):
            if cur is not None:
                items.append(cur)
            cur = line[2:]
        elif cur is not None and line.startswith("  "):
            cur += " " + line.strip()
        elif cur is not None and not line.strip():
            continue
        elif cur is not None:
            break
    if cur is not None:
        items.append(cur)
    if not items:
        raise LookupError(f"{obj.__name__}: no bullets after {after!r}")
    return [rst_to_markup(i) for i in items]


def source(cls, name: str) -> str:
    """A parameter field's source text, without its "chosen (not given in the paper)" lead."""
    md = {f.name: f.metadata for f in dataclasses.fields(cls)}[name]
    text = md.get("source", "")
    if not text:
        raise LookupError(f"{cls.__name__}.{name}: no source; update the field")
    text = re.sub(r"^chosen \(not (?:given )?in the paper\)[:,]?\s*", "", text).strip()
    return text[0].upper() + text[1:] if text else "Ours."


def _join(*texts) -> str:
    """Sources joined into one sentence: "; " between them, the later ones' first letter
    lower case."""
    return "; ".join([texts[0]] + [t[0].lower() + t[1:] for t in texts[1:] if t])


@dataclass(frozen=True)
class Deviation:
    """One place where we differ from or add to the paper: its kind, what, our value or
    choice, what the paper prints, why (read from the code) and the sections that use it."""

    kind: str
    topic: str
    ours: str
    paper: str
    reason: str
    used_in: tuple


#: How the table names the sections that use a deviation.
SECTION_NAMES = {"table2": "Table 2", "robustness": "assumptions study",
                 "theorems": "theorems", "figures": "figures", "adrc": "C5",
                 "linear": "linear analysis", "observer_poles": "observer poles",
                 "sensitivity": "sensitivity", "depth": "depth", "montecarlo": "Monte Carlo",
                 "model": "model"}
#: Every closed-loop run of the report (the plant's and the scenario's choices).
RUNS = ("table2", "robustness", "theorems", "figures", "adrc", "sensitivity", "depth",
        "montecarlo")
#: How the table names :data:`RUNS` as a whole (the section's text lists them once).
EVERY_RUN = "every run"


def used_in_text(used) -> str:
    """The sections of a deviation's ``used_in`` as report links; a deviation every
    closed-loop run uses (:data:`RUNS`) reads :data:`EVERY_RUN` (then any other section)."""
    used = list(used)

    def link(s):
        return f"[{SECTION_NAMES.get(s, s)}](#sec-{s})"

    if set(RUNS) <= set(used):
        return ", ".join([EVERY_RUN] + [link(s) for s in used if s not in RUNS])
    return ", ".join(link(s) for s in used)


def _q(v, unit, digits=3) -> str:
    """A value in its display unit (temperatures in K as °C, times of hours in h)."""
    if unit == "K":
        return f"{fmt(v - 273.15, digits)} °C"
    if unit == "s" and v >= 3600:
        return f"{fmt(v / 3600, digits)} h"
    if unit in ("", "-"):
        return fmt(v, digits, trim=True)
    return fmt_quantity(v, unit, digits)


def _field(cfg_obj, cls, name, digits=3) -> str:
    md = {f.name: f.metadata for f in dataclasses.fields(cls)}[name]
    return _q(getattr(cfg_obj, name), md.get("unit", ""), digits)


def deviations(cfg) -> list[Deviation]:
    """Every deviation and assumption of the report's parameter set ``cfg``, by kind."""
    pl, sc = cfg.plant, cfg.scenario
    P = params.PlantParams
    law = bullets(controllers.backstepping_law, "Corrections of the printed law")
    conv = bullets(model, "Conventions we chose")
    comp = compensator.CompensatorParams()
    C = compensator.CompensatorParams
    env = environment.EnvironmentParams()
    E = environment.EnvironmentParams
    motor = energy.MotorParams()
    pump = energy.PumpParams()
    tr = sc.trajectory
    out = [
        # ---------------------------------------------------------------- the paper corrected
        Deviation("typo", "observer sign, eqs. (8)-(9)", r"$-\alpha_{2}/\varepsilon_{1}^{2}$",
                  r"$+\alpha_{2}/\varepsilon_{1}^{2}$ (an unstable observer)",
                  paragraph(observers, "Sign correction"), ("theorems", "observer_poles",
                                                            "table2")),
        Deviation("typo", "eq. (14)", r"$\dot{x}_{2d}$; $m_{L}\hat{x}_{4}$ in $F_{Ld1}$",
                  r"$\dot{x}_{2eq}$", law[0], ("table2", "theorems")),
        Deviation("typo", "eq. (17)", r"$\alpha x_{2}$ and $+\hat{x}_{5}$",
                  r"$x_{2}$, no $\hat{x}_{5}$", law[1], ("table2", "theorems")),
        Deviation("typo", r"$\gamma$ of eq. (6)", r"with the factor $\dot{x}_{c}$",
                  "without it", paragraph(model, "The paper prints"),
                  ("model", "linear", "sensitivity")),
        Deviation("typo", r"unit of Table 2's $\|e\|_{1}$", "mm s", "m s",
                  paragraph(results.tracking_metrics, "The paper's column", start=True,
                            until="both are given."), ("table2",)),
        # ---------------------------------------------------------------- values not given
        Deviation("value", "pump displacement $D_{p}$", _field(pl, P, "D_p"), "not given",
                  source(P, "D_p"), RUNS),
        Deviation("value", "dead volumes $V_{01}$, $V_{02}$",
                  f"{_field(pl, P, 'V_01')}, {_field(pl, P, 'V_02')}", "not given",
                  _join(source(P, "V_01"), source(P, "V_02").split(": ", 1)[-1]), RUNS),
        Deviation("value", r"stroke $x_{\max}$", _field(pl, P, "stroke"), "not given",
                  source(P, "stroke"), RUNS),
        Deviation("value", "leakage $C_{i}$, $C_{e}$, $C_{p}$",
                  ", ".join(_field(pl, P, n) for n in ("C_i", "C_e", "C_p")), "a range",
                  source(P, "C_i"), RUNS),
        Deviation("value", "valve conductance $G_{v}$", _field(pl, P, "G_v"), "not given",
                  source(P, "G_v"), RUNS),
        Deviation("value", r"relief valves $\Delta P_{r}$, $G_{r}$",
                  f"{_field(pl, P, 'dP_relief')}, {_field(pl, P, 'G_relief')}",
                  "not in the paper", source(P, "dP_relief"), RUNS),
        Deviation("value", "end stops $k_{s}$, $c_{s}$",
                  f"{_field(pl, P, 'k_stop')}, {_field(pl, P, 'c_stop')}", "not in the paper",
                  conv[5], RUNS),
        Deviation("value", "compensator volume $V_{c0}$", _field(pl, P, "V_c0"), "71.6 L",
                  paragraph(compensator, "cannot be the oil in a"), ("model", "depth")),
        Deviation("value", "trajectory (Figure 3)",
                  f"{fmt_quantity(tr.x_start, 'm')} to {fmt_quantity(tr.x_end, 'm')} in "
                  f"{fmt_quantity(tr.T_extend, 's')} from {fmt_quantity(tr.t_extend, 's')}, "
                  f"back in {fmt_quantity(tr.T_retract, 's')} from "
                  f"{fmt_quantity(tr.t_retract, 's')}",
                  "described, not given",
                  paragraph(params.TrajectoryParams, "7th-order") + " "
                  + source(params.TrajectoryParams, "T_extend").strip("()").capitalize() + ".",
                  RUNS),
        Deviation("value", "shock at 20 s",
                  f"{fmt_quantity(sc.shock.amplitude, 'N/s')} for "
                  f"{fmt_quantity(sc.shock.duration, 's')}", "not sized",
                  paragraph(params.ShockParams, "half-sine"), RUNS),
        Deviation("value", "integrator sub-steps per sample", f"{cfg.simulation.substeps:g}",
                  "not given", source(params.SimulationParams, "substeps"), RUNS),
        Deviation("value", "pump efficiency $\\eta_{mech}$", fmt(pump.eta_mech, 2),
                  "not given", source(energy.PumpParams, "eta_mech"), ("table2", "depth")),
        Deviation("value", "servo motor",
                  f"{fmt(motor.T_cont, 3)} N m continuous, {fmt(motor.T_peak, 3)} N m peak, "
                  f"{fmt(motor.w_max, 3)} rad/s at most", "not given",
                  source(energy.MotorParams, "T_cont"), ("table2", "depth")),
        # ---------------------------------------------------------------- the plant model
        Deviation("model", "diaphragm displacement $x_{c}$",
                  "positive when it expels oil", "not stated", conv[0], RUNS),
        Deviation("model", "massless compensator", "the paper's static relation",
                  "not stated", conv[1], RUNS),
        Deviation("model", "pressure-operated valve", "tied to the lower-pressure chamber",
                  "by the motion direction, eqs. (3)-(4)", conv[2], RUNS),
        Deviation("model", "valve switching", "instant; sliding where it would chatter",
                  "not stated", conv[3], RUNS),
        Deviation("model", "leakage directions", "external to the sea", "not stated",
                  conv[4], RUNS),
        Deviation("model", "mismatch force $\\Delta\\tilde{d}_{1}$", "a force in eq. (1)",
                  "where it enters not stated", paragraph(params.D1Params, "Our choice"), RUNS),
        Deviation("model", "mismatch rate $\\Delta\\tilde{d}_{2}$",
                  "split between the chambers", "where it enters not stated",
                  paragraph(params.D2Params, "Our choice", start=True), RUNS),
        Deviation("model", "sampled-data loop", "zero-order hold, forward Euler",
                  "a fixed 1 ms step", paragraph(closedloop, "zero-order hold") + " "
                  + paragraph(observers, "Discretisation"), RUNS),
        Deviation("model", "sensors", "ideal", "no sensor model",
                  "Table 2 and the figures use ideal sensors (no noise, no quantization). "
                  + paragraph(sensor_model, "measured load force"), RUNS),
        # ---------------------------------------------------------------- the scenario
        Deviation("scenario", "onset of the load and the mismatch terms",
                  f"with the move, at {fmt_quantity(sc.onset.time, 's')}",
                  "shifts by one second", paragraph(params.OnsetParams, "Our choice"),
                  RUNS),
        Deviation("scenario", "which run Figures 6-8 show", "C1-high", "not stated",
                  paragraph(figures, "Figures 6-8 and the pressures show", start=True,
                            until="proposed controller)."), ("figures",)),
        # ---------------------------------------------------------------- the controllers
        Deviation("control", "robust terms", "the paper's literal form", "as printed",
                  paragraph(controllers, "robust terms"), ("table2", "theorems")),
        Deviation("control", "C2, the classic backstepping controller",
                  "C1's law with robust terms, no observers", "gains only",
                  paragraph(controllers, "the classic backstepping controller"),
                  ("table2", "findings")),
        Deviation("control", r"C5's $h$ and $\delta$",
                  r"$h$ the filter factor $h_{0}$, $\delta$ in metres", "numbers only",
                  paragraph(controllers.ADRCGains, "Interpretation"), ("table2", "adrc")),
        Deviation("control", "C5 tuning rule",
                  r"$\omega_{o}$ = 50 rad/s, $\omega_{c} = \omega_{o}/4$", "no gains",
                  paragraph(controllers.ADRCGains, "Tuning rule"), ("table2", "adrc")),
    ]
    # ---------------------------------------------------------------- the depth study
    pol = bullets(depth, "Two controller policies")
    ing = bullets(ingress, "this module checks both")
    out += [
        Deviation("depth", "design point", "Table 1 holds at 436 m, 9.3 °C",
                  "4.5 MPa, no depth", " ".join(
                      [paragraph(depth, "is read as the absolute sea pressure")]
                      + bullets(depth, "Table 1's values are taken to hold there")),
                  ("depth",)),
        Deviation("depth", "oil and walls", "ISO VG 32 oil and walls of 1.11 GPa",
                  "one bulk modulus", " ".join(
                      [paragraph(oil_anchor, "The depth study takes Table 1", start=True)]
                      + bullets(oil_anchor, "The depth study takes Table 1")), ("depth",)),
        Deviation("depth", "free air", _q(pl.X_air * 100, "-") + " %",
                  "not given", source(params.PlantParams, "X_air"), ("depth",)),
        Deviation("depth", "friction that scales with the viscosity",
                  _q(pl.f_visc * 100, "-") + " % of it", "not split",
                  source(params.PlantParams, "f_visc"), ("depth",)),
        Deviation("depth", "compensator travel", _field(comp, C, "travel"), "not given",
                  source(C, "travel"), ("depth",)),
        Deviation("depth", "compensator fill", _q(comp.fill_fraction * 100, "-")
                  + " % of the travel", "not given", source(C, "fill_fraction"), ("depth",)),
        Deviation("depth", "spring preload", _field(comp, C, "dp_fill"), "not given",
                  source(C, "dp_fill"), ("depth",)),
        Deviation("depth", "spring law", "relaxes as it empties", "the static relation",
                  paragraph(compensator, "The budget speaks in"), ("depth",)),
        Deviation("depth", "seal thresholds",
                  f"{_field(comp, C, 'dp_min')} over the sea"
                  + (f", {_field(comp, C, 'seal_margin')} reverse" if comp.seal_margin else
                     ", no reverse pressure"), "not given",
                  _join(source(C, "dp_min"), source(C, "seal_margin")), ("depth",)),
        Deviation("depth", "external leakage over the mission",
                  f"at {_field(comp, C, 'dp_chamber')} over the sea, the same at every depth",
                  "not given", source(C, "dp_chamber"), ("depth",)),
        Deviation("depth", "sea water", f"latitude {_field(env, E, 'latitude')}, a typical "
                  "open-ocean temperature profile, not site data", "not given",
                  _join(source(E, "latitude"), "The water's temperature from a rounded annual-mean "
                        "open-ocean profile (the World Ocean Atlas 2018's shape to 5000 m, the "
                        f"adiabat of the 5000 m water below: {fmt(env.profile.temperatures[-1], 3)} °C at "
                        f"{fmt(env.profile.depths[-1], 5)} m); a measured "
                        "cast replaces it (a measured temperature profile can be given)."), ("depth",)),
        Deviation("depth", "mission", f"{_field(comp, C, 'mission_time')}, filled at "
                  f"{_field(comp, C, 'T_fill')}", "not given",
                  _join(source(C, "mission_time"), source(C, "T_fill")), ("depth",)),
        Deviation("depth", "controller policies", "fixed and scheduled", "one",
                  " ".join(pol), ("depth",)),
        Deviation("depth", "run classes",
                  f"{fmt(classify.MAX_REVERSAL_RATE_HZ, 2)} reversals per second, "
                  f"{fmt(100 * classify.MAX_LIMIT_SHARE, 2)} % at a limit, "
                  f"{fmt(classify.MAX_HF_RMS_RAD_S, 2)} rad/s of ripple",
                  "none", paragraph(classify, "The thresholds are ours").rstrip(":") + ".",
                  ("depth",)),
        Deviation("depth", "chamber pressures against the sea", "ingress below the sea, "
                  "air release below 1 atm", "not looked at", " ".join(ing), ("depth",)),
    ]
    return out


def parameter_rows(cfg):
    """``[(key, value, unit, source, doc)]`` for every field of the parameter set.

    Parameters
    ----------
    cfg : Config
        The parameter set (every nested dataclass field is a row).

    Returns
    -------
    list of tuple
        ``(key, value, unit, source, doc)``, the key dotted (``plant.m_L``).

    Examples
    --------
    >>> import eha_analysis as eha
    >>> eha.parameter_rows(eha.load())[0][:3]
    ('plant.m_L', 100.0, 'kg')
    """
    rows = []

    def walk(obj, prefix):
        for f in dataclasses.fields(obj):
            v = getattr(obj, f.name)
            if dataclasses.is_dataclass(v):
                walk(v, f"{prefix}.{f.name}")
            else:
                md = f.metadata
                rows.append((f"{prefix}.{f.name}", v, md.get("unit", ""), md.get("source", ""),
                             md.get("doc", "")))

    for table in ("plant", "mismatch", "scenario", "simulation"):
        walk(getattr(cfg, table), table)
    return rows
