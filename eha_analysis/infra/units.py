"""One unit per quantity, and one number format, for every table, text and figure.

The package computes in SI; what a reader sees is in the display unit of
:data:`DISPLAY` (positions and tracking errors in mm, pressures in MPa,
volumes in L, pump displacements in cm³/rev, ...), the same in the report's
tables, its text and the figures' axes. Results files (CSV, JSON, netCDF)
stay in SI. Where one kind of quantity spans decades, :data:`RULES` states
which of two units a number is written in (pressures in kPa below 1 MPa, times
in ms below 10 ms); :func:`fmt_quantity` follows them and the report lint
(:func:`unit_problem`) checks every number with a unit the report shows.

Numbers are written by :func:`fmt` with a fixed number of significant digits:
plain between 10⁻⁴ and 10⁵, otherwise in engineering notation (a mantissa
from 1 to 999 times a power of ten that is a multiple of three), e.g.
``fmt(1.8126e-3) == "0.00181"``, ``fmt(7e8) == "700×10⁶"``.
"""

from __future__ import annotations

import math
import re

#: SI unit -> (display unit, factor from SI to it).
DISPLAY = {
    "m": ("mm", 1e3), "m/s": ("mm/s", 1e3), "m/s^2": ("mm/s^2", 1e3), "m/s^3": ("mm/s^3", 1e3),
    "Pa": ("MPa", 1e-6), "m^3": ("L", 1e3), "m^3/s": ("cm^3/s", 1e6), "m s": ("mm s", 1e3),
    "m^2": ("cm^2", 1e4), "m^3/rad": ("cm^3/rev", 2e6 * math.pi),
    "m^3/(s Pa)": ("cm^3/(s MPa)", 1e12), "Hz": ("Hz", 1.0), "rad/s": ("rad/s", 1.0),
    # depths below the sea surface are read in metres, not as positions in mm
    "m (depth)": ("m", 1.0),
    # bulk moduli in GPa (a pressure's unit, a different quantity)
    "Pa (modulus)": ("GPa", 1e-9),
}

#: The display unit of each kind of quantity the report shows, as the report's notation
#: paragraph states it (one unit per kind; two by a stated rule where the kind spans decades).
RULES = {
    "length": "lengths in mm, depths below the sea surface in m",
    "speed": "speeds in mm/s",
    "integral of the tracking error": "integrals of the tracking error in mm s",
    "pressure": "pressures in kPa below 1 MPa and in MPa from 1 MPa",
    "bulk modulus": "bulk moduli in GPa",
    "volume": "volumes in L",
    "pump displacement": "pump displacements in cm³/rev",
    "area": "areas in cm²",
    "time": "times in ms below 0.01 s and in s from there",
    "frequency": "frequencies in Hz (angular frequencies in rad/s)",
    "temperature": "temperatures in °C",
    "force": "forces in N",
    "power": "powers in W",
    "energy": "energies in J",
}
#: unit as printed -> (kind, whether it is the kind's display unit). Units absent here are not
#: checked (rad/s, N/s, N m, ...: one unit each in the report).
RULES_BY_UNIT = {
    "mm": ("length", True), "m": ("length", True), "µm": ("length", False),
    "μm": ("length", False), "um": ("length", False), "cm": ("length", False),
    "km": ("length", False), "nm": ("length", False),
    "mm/s": ("speed", True), "m/s": ("speed", False), "µm/s": ("speed", False),
    "mm s": ("integral of the tracking error", True),
    "m s": ("integral of the tracking error", False),
    "µm s": ("integral of the tracking error", False),
    "kPa": ("pressure", True), "MPa": ("pressure", True), "GPa": ("bulk modulus", True),
    "Pa": ("pressure", False), "bar": ("pressure", False), "mbar": ("pressure", False),
    "psi": ("pressure", False),
    "L": ("volume", True), "mL": ("volume", False), "ml": ("volume", False),
    "cm³": ("volume", False), "m³": ("volume", False), "dm³": ("volume", False),
    "cm^3": ("volume", False), "m^3": ("volume", False),
    "cm³/rev": ("pump displacement", True), "cm³/rad": ("pump displacement", False),
    "m³/rad": ("pump displacement", False), "mL/rev": ("pump displacement", False),
    "cm²": ("area", True), "m²": ("area", False), "mm²": ("area", False),
    "s": ("time", True), "ms": ("time", True), "µs": ("time", False),
    "Hz": ("frequency", True), "kHz": ("frequency", False),
    "°C": ("temperature", True), "C": ("temperature", False),
    "N": ("force", True), "kN": ("force", False),
    "W": ("power", True), "kW": ("power", False),
    "J": ("energy", True), "kJ": ("energy", False),
}
_DEPTH_WORDS = ("depth", "deep", "sea", "surface", "ocean", "dive", "below", "down", "water",
                "mission")
_MODULUS_WORDS = ("modul", "β", "beta")


def unit_problem(value, unit: str, context: str = "", before: str = "") -> str:
    """What is wrong with a number in ``unit`` (``value`` None: a table column's unit), or ''
    when it follows :data:`RULES`. ``context`` is the text around it (a depth in m needs a
    depth word near it), ``before`` the few words before it (a bulk modulus is in GPa)."""
    kind, ok = RULES_BY_UNIT.get(unit, (None, True))
    if kind is None:
        return ""
    rule = RULES[kind]
    if not ok:
        return rule
    low = context.lower()
    v = None if value is None else abs(float(value))
    # a length in m is a depth: a depth word near it, or 10 m or more (no length of the
    # actuator reaches that), or the surface's 0 m
    if unit == "m" and not (any(w in low for w in _DEPTH_WORDS) or v == 0.0
                            or (v is not None and v >= 10.0)):
        return rule
    if unit == "MPa" and any(w in before.lower() for w in _MODULUS_WORDS) and v not in (None,
                                                                                        0.0):
        return RULES["bulk modulus"]
    if v is None or v == 0.0:
        return ""
    # 10 m or more in mm is a depth (no length of the actuator reaches it): depths are in m
    if unit == "mm" and v >= 1e4:
        return rule
    if (unit == "kPa" and v >= 1000) or (unit == "MPa" and not 1 <= v < 1e4):
        return rule
    if (unit == "s" and v < 0.01) or (unit == "ms" and v >= 10):
        return rule
    return ""

_SUPERSCRIPT = {"^2": "²", "^3": "³", "^-1": "⁻¹", "^-2": "⁻²", "^-3": "⁻³"}
_SUP_DIGITS = str.maketrans("-0123456789", "⁻⁰¹²³⁴⁵⁶⁷⁸⁹")


def pretty_unit(unit: str) -> str:
    """A unit as printed text: ``m^3`` -> ``m³``, ``m/s^2`` -> ``m/s²``."""
    for k, v in _SUPERSCRIPT.items():
        unit = unit.replace(k, v)
    return unit


def display(unit: str) -> tuple[str, float]:
    """(display unit as printed, factor from SI) of an SI unit (itself if it has none)."""
    shown, k = DISPLAY.get(unit, (unit, 1.0))
    return pretty_unit(shown), k


def _rounded(a: float, digits: int) -> float:
    # round to the significant digits first: 999.96 with 3 digits is 1000
    return float(f"{a:.{digits - 1}e}")


def is_plain(v: float, digits: int = 3) -> bool:
    """Whether :func:`fmt` writes the finite, non-zero ``v`` plain (not in engineering
    notation): between 10⁻⁴ and 10⁵ once rounded to ``digits`` significant digits."""
    return 1e-4 <= _rounded(abs(float(v)), digits) < 1e5


def _trimmed(text: str) -> str:
    return text.rstrip("0").rstrip(".") if "." in text else text


def fmt(v, digits: int = 3, eng: bool | None = None, trim: bool = False) -> str:
    """``v`` with ``digits`` significant digits (module docstring); booleans as yes/no,
    integers as they are, NaN as an en dash, infinities as ∞.

    ``eng`` True or False forces engineering or plain notation (a table column that reads
    alike, :func:`eha_analysis.report.interactive.table`); ``trim`` drops trailing zeros
    (inputs such as parameter values: ``fmt(7e8, trim=True) == "700×10⁶"``,
    ``fmt(0.5, 4, trim=True) == "0.5"``).
    """
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, int):
        return str(v)
    v = float(v)
    if math.isnan(v):
        return "–"
    if math.isinf(v):
        return "∞" if v > 0 else "−∞"
    if v == 0:
        return "0"
    sign = "−" if v < 0 else ""
    a = _rounded(abs(v), digits)
    exp10 = math.floor(math.log10(a))
    if (1e-4 <= a < 1e5) if eng is None else not eng:
        text = f"{a:.{max(digits - 1 - exp10, 0)}f}"
        return sign + (_trimmed(text) if trim else text)
    e3 = 3 * math.floor(exp10 / 3)
    text = f"{a / 10 ** e3:.{max(digits - 1 - (exp10 - e3), 0)}f}"
    return sign + (_trimmed(text) if trim else text) + "×10" + str(e3).translate(_SUP_DIGITS)


def quantity_unit(v, unit: str) -> tuple[str, float]:
    """(unit as printed, factor from SI) of the SI value ``v`` in ``unit``, by :data:`RULES`:
    the display unit, or the second unit of its kind's rule (a pressure below 1 MPa in kPa,
    a time below 10 ms in ms)."""
    a = abs(float(v)) if v is not None and not isinstance(v, bool) else None
    if unit == "Pa" and a is not None and 0 < a < 1e6:
        return "kPa", 1e-3
    if unit == "s" and a is not None and 0 < a < 0.01:
        return "ms", 1e3
    return display(unit)


def fmt_quantity(v, unit: str, digits: int = 3) -> str:
    """An SI value as text in its display unit (:func:`quantity_unit`), e.g.
    ``fmt_quantity(1.81e-3, "m") == "1.81 mm"``, ``fmt_quantity(4e4, "Pa") == "40.0 kPa"``."""
    if isinstance(v, bool) or v is None:
        return fmt(v, digits) if v is not None else "–"
    shown, k = quantity_unit(v, unit)
    return f"{fmt(float(v) * k, digits)} {shown}".rstrip()


_MACROS = {r"\|": "‖", r"\max": "max", r"\min": "min", r"\Delta": "Δ", r"\alpha": "α",
           r"\beta": "β", r"\varepsilon": "ε", r"\epsilon": "ε", r"\omega": "ω",
           r"\lambda": "λ", r"\gamma": "γ", r"\delta": "δ", r"\zeta": "ζ", r"\rho": "ρ",
           r"\tau": "τ", r"\pi": "π", r"\mu": "µ", r"\sigma": "σ", r"\times": "×",
           r"\cdot": "·", r"\le": "≤", r"\ge": "≥", r"\infty": "∞", r"\approx": "≈",
           r"\,": " ", r"\ ": " ", r"\quad": "  "}
_ACCENT = {"hat": "\u0302", "tilde": "\u0303", "dot": "\u0307", "ddot": "\u0308", "bar": "\u0304"}


def _plain_math(tex: str) -> str:
    tex = re.sub(r"\\(hat|tilde|dot|ddot|bar)\{(\w)\}", lambda m: m.group(2) + _ACCENT[m.group(1)],
                 tex)
    tex = re.sub(r"\\frac\{([^{}]*)\}\{([^{}]*)\}", r"(\1)/(\2)", tex)
    tex = re.sub(r"\\(?:mathrm|text|operatorname)\{([^{}]*)\}", r"\1", tex)
    for k in sorted(_MACROS, key=len, reverse=True):
        tex = tex.replace(k, _MACROS[k])
    tex = re.sub(r"_\{([^{}]*)\}", r"_\1", tex)
    tex = re.sub(r"\^\{([^{}]*)\}", lambda m: "^" + m.group(1), tex)
    tex = re.sub(r"\^(-?\d+)", lambda m: m.group(1).translate(_SUP_DIGITS), tex)
    return tex.replace("{", "").replace("}", "")


def plain_text(markup: str) -> str:
    """The report's inline markup (``$...$`` LaTeX, ``**bold**``, backticks, links) as plain
    Unicode text for the command line: ``$\\|e\\|_{\\max}$`` -> ``‖e‖_max``."""
    out = re.sub(r"\$([^$]+)\$", lambda m: _plain_math(m.group(1)), markup)
    out = re.sub(r"\[([^\]]+)\]\(#[\w-]+\)", r"\1", out)
    return out.replace("**", "").replace("`", "")


# ============================================================================ SI dimensions
# Added for the FMU's unit definitions (eha_analysis.export.fmu): the dimension of a unit
# string of the parameter metadata, the unit of a time derivative, and the display units a
# tool that offers a choice may list (the project's own, DISPLAY, first).

#: The SI base units (and the radian, which FMI lists as a base unit) in FMI's order.
SI_BASE = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")
_SI_ATOMS = {"kg": {"kg": 1}, "m": {"m": 1}, "s": {"s": 1}, "rad": {"rad": 1}, "A": {"A": 1},
             "K": {"K": 1}, "N": {"kg": 1, "m": 1, "s": -2}, "Pa": {"kg": 1, "m": -1, "s": -2},
             "-": {}, "1": {}}
#: Display units besides DISPLAY's for tools that offer several (name, factor from SI).
_OTHER_DISPLAY = {"m": (("mm", 1e3),), "Pa": (("MPa", 1e-6), ("bar", 1e-5)),
                  "rad/s": (("rpm", 60.0 / (2.0 * math.pi)),), "m^3": (("L", 1e3),),
                  "m^3/s": (("L/min", 6e4),)}


def si_exponents(unit: str) -> dict:
    """SI base-unit exponents of a unit string of the parameter metadata.

    Products are written with spaces (``N s/m``), quotients with ``/`` (each ``/`` divides
    by the product that follows it), powers with ``^`` and groups in parentheses
    (``m^3/(s Pa)``); ``-`` and ``1`` are dimensionless. An unreadable unit is a one-line
    :class:`~eha_analysis.infra.errors.ParameterError` naming it.

    >>> si_exponents("m^3/(s Pa)") == {"kg": -1, "m": 4, "s": 1}
    True
    """
    from eha_analysis.infra.errors import ParameterError

    tokens = re.findall(r"[A-Za-z]+|-?\d+|[\^/()\-]", unit.replace("*", " "))
    pos = 0

    def peek():
        return tokens[pos] if pos < len(tokens) else None

    def take():
        nonlocal pos
        pos += 1
        return tokens[pos - 1]

    def add(a, b, k=1):
        out = dict(a)
        for u, e in b.items():
            out[u] = out.get(u, 0) + k * e
        return {u: e for u, e in out.items() if e}

    def factor():
        t = take()
        if t == "(":
            val = quotient()
            if take() != ")":
                raise ValueError("unbalanced parentheses")
        elif t in _SI_ATOMS:
            val = _SI_ATOMS[t]
        else:
            raise ValueError(f"unknown unit {t!r}; known: {', '.join(_SI_ATOMS)}")
        if peek() == "^":
            take()
            val = {u: e * int(take()) for u, e in val.items()}
        return val

    def product():
        val = factor()
        while peek() not in (None, "/", ")"):
            val = add(val, factor())
        return val

    def quotient():
        val = product()
        while peek() == "/":
            take()
            val = add(val, product(), -1)
        return val

    try:
        val = quotient()
        if pos != len(tokens):
            raise ValueError("trailing text")
    except (ValueError, IndexError) as exc:
        raise ParameterError(f"unit {unit!r}: cannot read it ({exc})") from None
    return val


def derivative_unit(unit: str) -> str:
    """Unit of the time derivative of a quantity in ``unit`` (``m/s`` -> ``m/s^2``)."""
    if unit.endswith("/s"):
        return unit[:-2] + "/s^2"
    return f"{unit}/s"


def display_choices(unit: str) -> tuple:
    """The display units of an SI unit a tool may offer, as (name, factor from SI): the
    project's (:data:`DISPLAY`) first, then the others of common use (bar, rpm, L, L/min);
    names as written (``mm/s^2``), not :func:`pretty_unit`'s."""
    # a display unit that is the SI unit itself (rad/s, Hz) is no choice to offer
    out = [DISPLAY[unit]] if unit in DISPLAY and DISPLAY[unit][0] != unit else []
    out += [d for d in _OTHER_DISPLAY.get(unit, ()) if d[0] not in {n for n, _ in out}]
    return tuple(out)


# ----------------------------------------------------------------------------- unit tables
#: SI unit of each of the plant's signals: the states, the inputs and the auxiliary outputs
#: (:mod:`eha_analysis.core.variables` orders them), by name.
SIGNAL_UNITS = {
    "x1": "m", "x2": "m/s", "P1": "Pa", "P2": "Pa", "xc": "m",  # states
    "w": "rad/s", "F": "N", "d1": "N", "d2": "N/s",  # inputs
    "x3": "N", "xc_dot": "m/s", "Qc": "m^3/s", "Pc": "Pa", "s": "-", "V1": "m^3", "V2": "m^3",
    "L_ext": "m^3/s",  # auxiliary outputs
}
#: SI unit of each gain of the paper's controllers and observers, by field name
#: (:class:`~eha_analysis.simulation.controllers.BacksteppingGains`, ``PIDGains``,
#: ``ADRCGains``, :class:`~eha_analysis.simulation.observers.ESOGains`); the fields take
#: their unit from here, and every reader takes it from the field.
GAIN_UNITS = {
    "k1": "1/s", "k2": "1/s", "k3": "1/s", "eps2": "N m/s", "eps3": "N^2/s",
    "alpha1": "-", "alpha2": "-", "eps1": "s",
    "kP": "rad/(s m)", "ki": "rad/(s^2 m)", "kd": "rad/m",
    "r": "m/s^2", "h0": "s", "delta": "m", "omega_o": "rad/s", "omega_c": "rad/s",
}
#: SI unit of each Table 2 metric, by its key in the metrics.
METRIC_UNITS = {"e_max_m": "m", "e_1_m_s": "m s", "e_s_m": "m"}
