"""Claims: a claim (:class:`Claim`), its verdicts and their counts."""

from __future__ import annotations

from dataclasses import dataclass

from eha_analysis.analysis.printed import PRINTED


KINDS = ("paper", "ours")
VERDICTS = ("holds", "fails", "explained", "partly explained", "inconclusive", "open")
#: A magnitude the paper states as "about X" holds within this factor of X (ours: "about"
#: read as the same order, a factor 2 either way).
ABOUT = 2.0
#: measured/bound at or above which a bound that holds is called attained, not passed with
#: margin (ours: within 0.1 %).
ATTAINED = 0.999
#: Window after the shock's start in which Figure 5's pump speeds are compared [s].
SHOCK_WINDOW_S = 1.0
#: "Fluctuates wildly" versus "converges quickly": C2's pump-speed excursion after the shock
#: at least this many times C1-high's (ours: a difference a reader sees at once on Figure 5).
WILD_FACTOR = 2.0
#: The 1 kHz observer's eps1 should be at least this many times its forward-Euler stability
#: limit (ours: the usual 6 dB gain margin of a loop, read on the observer's speed 1/eps1).
EULER_MARGIN = 2.0

_METRIC = {"e_max_m": (r"$\|e\|_{\max}$", "m"), "e_1_m_s": (r"$\|e\|_{1}$", "m s"),
           "e_s_m": (r"$\|e\|_{s}$", "m"), "e_F_m": (r"$e_{F}$", "m")}
_TABLE2 = {"matches": "holds", "explained": "explained", "partly explained": "partly explained",
           "inconclusive": "inconclusive", "open": "open"}


def table2_word(verdict: str) -> str:
    """A Table 2 cell's verdict (:data:`eha_analysis.analysis.table2.VERDICTS`) in the
    claims' words (``matches`` is ``holds``)."""
    return _TABLE2.get(verdict, verdict)


_CELL = {"e_max_m": "e_max", "e_1_m_s": "e_1", "e_s_m": "e_s"}
_OBS = {"load": ("the load observer", "4", "M_{1}"),
        "comp": ("the compensator observer", "5", "M_{2}")}
#: The paper's statements the claims quote (verbatim, in docs/paper-excerpts.md).
RANKING_QUOTE = "It clearly holds that C1 achieved higher tacking accuracy than C2, C4, and C5."
FIG5_QUOTE = ("the control input of the C1 controller can converge quickly because of the "
              "compensation of the extended state observer. Still, the control output of the "
              "C2 controller fluctuates wildly.")


@dataclass
class Claim:
    """One checked claim: its kind, what is claimed, our value, the paper's, the verdict."""

    id: str
    topic: str
    kind: str  # "paper" or "ours"
    where: str  # the paper's table, figure, section or equation ("" for ours)
    claim: str
    ours: float | str
    paper: float | str | None  # a printed number (printed.PRINTED), the paper's order, None
    unit: str
    verdict: str
    evidence: str  # anchor of the section or table that shows it
    criterion: str = ""  # how we decide; ours, with its threshold and why
    note: str = ""
    robustness: str = ""  # "robust", "depends on X", "" (not studied)
    short: str = ""  # a few words for the summary (default: the claim)

    def __post_init__(self):
        self.short = self.short or self.claim


def _printed(key):
    """The SI value of a printed number (Table 2's ||e||_1 in m s)."""
    p = PRINTED[key]
    return p.value * p.si


def verdict_of(cl) -> str | None:
    """One verdict for a group of claims: fails if one fails, else open if one is open, else
    inconclusive, partly explained, explained if one is, else holds (None for no claims)."""
    if not cl:
        return None
    for v in ("fails", "open", "inconclusive", "partly explained", "explained"):
        if any(c.verdict == v for c in cl):
            return v
    return "holds"


def counts(cl, kind=None) -> dict:
    """Number of claims per verdict (of one ``kind`` if given)."""
    cl = [c for c in cl if kind is None or c.kind == kind]
    return {v: sum(c.verdict == v for c in cl) for v in VERDICTS}


def headline(cl) -> str:
    """The counts of both kinds of claims in one sentence each (page 1)."""
    parts = []
    for kind, what in (("paper", "claims of the paper"), ("ours", "checks this workbench adds")):
        n = counts(cl, kind)
        total = sum(n.values())
        shown = ", ".join(f"{n[v]} {verb(v, n[v])}" for v in VERDICTS if n[v])
        parts.append(f"{total} {what}: {shown}")
    return "; ".join(parts) + "."


_VERB = {"holds": "hold", "fails": "fail", "explained": "explained",
         "partly explained": "partly explained", "inconclusive": "inconclusive", "open": "open"}


def verb(v: str, n: int) -> str:
    """The verdict ``v`` as the verb of ``n`` claims: "1 fails", "3 fail"."""
    return v if n == 1 and v in ("holds", "fails") else _VERB[v]
