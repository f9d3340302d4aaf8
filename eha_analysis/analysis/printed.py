r"""What the paper prints: every number the findings may show in their "paper" column.

Each :class:`Printed` value carries the paper's token as printed (e.g.
``5×10^{-5}``), the number it reads as (SI where the paper gives a unit; the
||e||_1 column as printed, read as mm s elsewhere), where it is (table, figure,
section) and a verbatim quote of the passage that prints it. The quotes are in
``docs/paper-excerpts.md``, a verbatim copy of the passages of the paper the
workbench checks; ``tests/test_printed.py`` checks every quote against that
file and every token against its number, and that no claim shows a "paper"
number that is not listed here.

A claim the paper makes without a number (Theorem 1's formula, "fluctuates
wildly") has ``paper = None``; a threshold we choose to decide it is ours and
never goes into the "paper" column (:mod:`eha_analysis.analysis.claims`).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

#: Table 2 as the extraction of the paper prints it: the row label, then the three tokens.
_TABLE2_ROWS = {
    "C1-high": ("C1 high gain\t5×10^{-5}\t0.538\t$9.5 imes10^{-7}$",
                ("5×10^{-5}", "0.538", "9.5 imes10^{-7}")),
    "C1-low": ("C1 low gain\t$1.5 imes10^{-3}$\t19.172\t$3.5 imes10^{-5}$",
               ("1.5 imes10^{-3}", "19.172", "3.5 imes10^{-5}")),
    "C2": ("C2 high gain\t$1.8 imes10^{-3}$\t25.164\t0.001",
           ("1.8 imes10^{-3}", "25.164", "0.001")),
    "C4": ("C4 PID\t$7.1 imes10^{-3}$\t125\t$8.2 imes10^{-4}$",
           ("7.1 imes10^{-3}", "125", "8.2 imes10^{-4}")),
    "C5": ("C5 ADRC [35]\t$2.4 imes10^{-3}$\t39.54\t$3 imes 10^{-4}$",
           ("2.4 imes10^{-3}", "39.54", "3 imes 10^{-4}")),
}
#: Table 2's columns: key, unit as we read it.
_TABLE2_COLUMNS = (("e_max", "m"), ("e_1", "mm s (printed m·s)"), ("e_s", "m"))

_FIG6 = ("in which uncertain load error is about 5×10^{-3} N (0.25%FS), and disturbance "
         "error of pressure compensator is approximately 300 (N·m)/s (0.3%FS)")


@dataclass(frozen=True)
class Printed:
    """One number the paper prints."""

    key: str
    value: float
    as_printed: str
    unit: str
    where: str
    quote: str
    si: float = 1.0  # the factor to SI where we read the value in other units (mm, mm s)


def parse(token: str) -> float:
    """The number a printed token stands for: ``0.538``, ``5×10^{-5}``, ``3 imes 10^{-4}``
    (the extraction's lost ``\\times``)."""
    m = re.fullmatch(r"\s*([0-9.]+)\s*(?:(?:×|imes|\\times)\s*10\^\{(-?\d+)\})?\s*", token)
    if m is None:
        raise ValueError(f"not a printed number: {token!r}")
    # read as the decimal literal (3.5e-5, not 3.5 * 10**-5: the nearest double, exactly)
    return float(m.group(1) + (f"e{int(m.group(2))}" if m.group(2) else ""))


def _build() -> dict:
    out = {}
    for ctrl, (line, tokens) in _TABLE2_ROWS.items():
        for (col, unit), tok in zip(_TABLE2_COLUMNS, tokens):
            key = f"table2.{ctrl}.{col}"
            out[key] = Printed(key, parse(tok), tok, unit, "Table 2", line,
                               1e-3 if col == "e_1" else 1.0)
    out["figure6.e4"] = Printed("figure6.e4", 5e-3, "5×10^{-3}", "N (read as N/kg)",
                                "section 3.2, Figure 6", _FIG6)
    out["figure6.e5"] = Printed("figure6.e5", 300.0, "300", "(N·m)/s (read as N/s)",
                                "section 3.2, Figure 6", _FIG6)
    out["discussion.e_max"] = Printed(
        "discussion.e_max", 0.05, "0.05", "mm", "section 4",
        "Our research limited the position errors to 0.05 mm by the simulation", 1e-3)
    out["shock.time"] = Printed("shock.time", 20.0, "20", "s", "section 3.2, Figure 5",
                                "When a shock disturbance $\\Delta \\tilde{d}_2$ is given at 20 s")
    out["simulation.dt"] = Printed("simulation.dt", 1e-3, "0.001", "s", "section 3.1",
                                   "The step of calculating simulation set 0.001 s")
    return out


#: Every printed value, by key.
PRINTED = _build()

#: The paper's Table 2 (section 3.2): (||e||_max [m], ||e||_1 as printed, ||e||_s [m]).
TABLE2 = {c: tuple(PRINTED[f"table2.{c}.{col}"].value for col, _ in _TABLE2_COLUMNS)
          for c in _TABLE2_ROWS}


def paper_row(name) -> dict:
    """The paper's Table 2 values in SI units (||e||_1 read as mm*s) and as printed."""
    pe = TABLE2[name]
    return {"e_max_m": pe[0], "e_1_m_s": pe[1] * 1e-3, "e_s_m": pe[2], "e_1_as_printed": pe[1]}


def is_printed(value, rel=1e-12) -> bool:
    """Whether ``value`` is one of the printed numbers, as printed or in SI (``si``: the
    ||e||_1 column read as mm s, the discussion's 0.05 mm)."""
    v = float(value)
    return any(math.isclose(v, c, rel_tol=rel, abs_tol=0.0)
               for p in PRINTED.values() for c in (p.value, p.value * p.si))
