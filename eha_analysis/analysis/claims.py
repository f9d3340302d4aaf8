"""Every claim the workbench checks, with our number, the paper's and a verdict.

Two kinds of claims, counted apart:

``paper``
    a claim the paper makes, with where (``where``: table, figure, section,
    equation) and the number it prints (``paper``; None where it prints none).
    The "paper" column holds only numbers the paper prints, each one of
    :data:`eha_analysis.analysis.printed.PRINTED` (``tests/test_printed.py``). The
    criterion that decides a paper claim on our model (a factor, an event
    window) is ours and is stated in ``criterion``, never in ``paper``.
``ours``
    a check this workbench adds, with its criterion and threshold stated as ours
    and why that threshold (``criterion``).

Built only from result objects (Table 2's
:class:`~eha_analysis.analysis.table2.Assessment`, the Table 2 runs, the
Theorem 1 and Theorem 2 checks, the loop study of the linearized sampled-data
loops, the study of the scenario assumptions), so a changed result changes
its verdict.

Verdicts
--------
``holds``
    the claim is true of our model: a Table 2 cell within a factor 1.25, a
    property (a ranking that survives the perturbations, a bound, a stability
    statement) that is true, a magnitude stated as "about X" within a factor
    :data:`ABOUT` of X;
``fails``
    a property that is false for our model (a bound exceeded, a ranking that
    fails under every perturbation, a behaviour not seen);
``explained``
    a Table 2 cell off the paper's that one named change of one assumption
    brings within 1.25x together with the rest of its row;
``partly explained``
    a Table 2 cell that such a change brings within 1.25x while it leaves
    another cell of the row outside;
``inconclusive``
    a ranking that one perturbation flips, or an ||e||_s whose spread
    straddles 1.25x;
``open``
    a value off the paper's without a shown cause.

``robustness`` is the column of the study of the scenario assumptions
(:mod:`eha_analysis.analysis.robustness`): ``robust`` or ``depends on X`` (the
assumptions whose documented range changes the conclusion), empty where the
study does not cover the claim.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from eha_analysis.analysis import events
from eha_analysis.analysis.printed import PRINTED
from eha_analysis.analysis.table2 import FACTOR, KEYS, NOISE_SEEDS
from eha_analysis.infra.units import fmt, fmt_quantity

KINDS = ("paper", "ours")
VERDICTS = ("holds", "fails", "explained", "partly explained", "inconclusive", "open")
#: A magnitude the paper states as "about X" holds within this factor of X (ours: "about"
#: read as the same order, a factor 2 either way).
ABOUT = 2.0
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


def table2_claims(a) -> list:
    out = []
    for c in a.cells:
        label, unit = _METRIC[c.metric]
        out.append(Claim(f"table2.{c.controller}.{c.metric}", "Table 2", "paper", "Table 2",
                         f"{c.controller}: {label} as printed", c.ours,
                         _printed(f"table2.{c.controller}.{_CELL[c.metric]}"), unit,
                         _TABLE2[c.verdict], "tab-table2",
                         f"ours within {FACTOR:g}× (our factor)",
                         f"ratio {fmt(c.ratio, 3)}" + (f"; row diagnostic: {c.diagnostic}"
                                                       if c.diagnostic else ""),
                         short=f"{c.controller} {label}"))
    return out + ranking_claims(a)


def _robust_note(rb) -> str:
    if rb["verdict"] == "inconclusive":
        return f"flipped by {rb['flipped_by']}"
    return f"{'true' if rb['nominal'] else 'false'} under every perturbation"


def ranking_claims(a) -> list:
    """The ranking claims, each through :func:`eha_analysis.analysis.table2.robust_claim`."""
    rank, out = a.ranking, []
    rb = rank.get("robust", {})
    crit = "true at the nominal run and under every perturbation (ours)"

    def verdict(key, fallback):
        return rb[key]["verdict"] if key in rb else ("holds" if fallback else "fails")

    for key in KEYS + ("e_F_m",):
        label, _ = _METRIC[key]
        rid = f"C1_high_best.{key}"
        paper = key != "e_F_m"
        out.append(Claim(
            f"ranking.{rid}", "Table 2 ranking", "paper" if paper else "ours",
            "section 3.2 and Table 2" if paper else "",
            f"C1-high has the smallest {label}", " < ".join(rank[key]["order"]),
            " < ".join(rank["paper_order"][key]) if paper else None, "",
            verdict(f"{rid}", rank[key]["C1_high_best"]), "tab-ranking",
            crit if paper else f"true under every perturbation (ours); {label}, the largest "
                               f"$|z_{{1}}|$ over the last 2 s, is less sensitive to the "
                               f"instant than the one-sample $\\|e\\|_{{s}}$",
            _robust_note(rb[rid]) if rid in rb else "", short=f"C1-high best on {label}"))
    out.append(Claim("ranking.C4_worst.e_max_m", "Table 2 ranking", "paper",
                     r"Table 2 (its largest printed $\|e\|_{\max}$)",
                     r"the PID (C4) has the largest $\|e\|_{\max}$",
                     " < ".join(rank["e_max_m"]["order"]),
                     " < ".join(rank["paper_order"]["e_max_m"]), "",
                     verdict("C4_worst.e_max_m", rank["C4_worst_e_max"]), "tab-ranking",
                     "true under every perturbation (ours)",
                     _robust_note(rb["C4_worst.e_max_m"]) if "C4_worst.e_max_m" in rb else "",
                     short=r"C4 worst on $\|e\|_{\max}$"))
    return out


def x5_claim(a):
    """The x5-compensation lead as a check of ours, or None when it was not run."""
    name = next((n for n in a.diagnostics if n.startswith("C1 with ")), None)
    if name is None:
        return None
    d = a.diagnostics[name]
    v = d.values
    ratios = {n: {k: v["ratio"][n][k] for k in KEYS} for n in v["ratio"]}
    ok = all(FACTOR ** -1 <= q <= FACTOR for r in ratios.values() for q in r.values())
    worst = max(((n, k) for n in ratios for k in KEYS),
                key=lambda nk: abs(np.log(ratios[nk[0]][nk[1]])))
    return Claim(
        "x5_fraction", "Table 2 diagnostic", "ours", "",
        "one fraction of $\\hat{x}_{5}$ in C1's law (the rest uncompensated, or "
        "over-compensated) brings both C1 rows within 1.25× together",
        f"$f$ = {fmt(v['fraction'], 4)}", None, "",
        "holds" if ok else "fails", "tab-table2",
        f"every cell of both C1 rows within {FACTOR:g}× at the $f$ fitted to their "
        f"$\\|e\\|_{{\\max}}$ and $\\|e\\|_{{1}}$ (ours: a lead; the mechanism is a guess)",
        "; ".join(f"{n}: " + ", ".join(f"{_METRIC[k][0]} {fmt(ratios[n][k], 3)}×" for k in KEYS)
                  for n in ratios)
        + f"; worst: {worst[0]} {_METRIC[worst[1]][0]}; both sides of $f$ = 1: "
          + ", ".join(f"{s} $f$ = {fmt(x['fraction'], 4)} (cost {fmt(x['cost'], 3)})"
                      for s, x in v["sides"].items()),
        short="the x5-compensation lead")


def _margin_text(ratio, what="the bound") -> str:
    """measured/bound as 'within the bound by X %' or 'exceeds the bound by X %'."""
    if ratio <= 1:
        return f"within {what} by {fmt(100 * (1 - ratio), 2)} %"
    return f"exceeds {what} by {fmt(100 * (ratio - 1), 3)} %"


def theorem_claims(t1, t2) -> list:
    out = []
    for o in t1.observers:
        who, e, M = _OBS[o.name]
        v = o.verdicts
        seg = o.segments
        if "theorem" in v:
            th = v["theorem"]
            s = seg[th["segment"]]
            out.append(Claim(
                f"theorem1.{o.name}.theorem", "Theorem 1", "paper", "Theorem 1 (section 2.2)",
                f"the error of {who} ($e_{{{e}}}$) converges to within "
                f"$\\alpha_{{1}}\\varepsilon_{{1}} {M}/\\alpha_{{2}}$ (the observer in "
                f"continuous time, as the theorem states it)", th["measured"], None,
                o.unit_error, "holds" if th["holds"] else "fails", "sec-theorems",
                f"$\\sup|e_{{{e}}}|$ after the transient within its own segment's bound, "
                f"${M} = \\sup|\\dot{{x}}_{{{e}}}|$ inside the samples, outside the event "
                f"windows (ours)",
                f"segment {th['segment'] + 1} ({fmt(s.start_s, 4)}-{fmt(s.end_s, 4)} s): bound "
                f"{fmt_quantity(th['bound'], o.unit_error)}, maximum at "
                f"{fmt(th['measured_at_s'], 5)} s, {_margin_text(th['ratio'])}; halving the fine "
                f"step: {fmt(100 * th['halving_change'], 2)} %",
                short=f"Theorem 1 for {who}"))
        im = v["implementation"]
        s = seg[im["segment"]]
        out.append(Claim(
            f"theorem1.{o.name}.implementation", "Theorem 1", "ours", "",
            f"Theorem 1's formula bounds the error of {who} as implemented (forward Euler at "
            f"{fmt(1 / t1.dt, 3)} Hz)", im["measured"], None, o.unit_error,
            "holds" if im["holds"] else "fails", "sec-theorems",
            f"the {fmt(1 / t1.dt, 3)} Hz $e_{{{e}}}$ within the formula, ${M}$ at the sample "
            f"rate, per segment (ours: the paper simulated this observer; the formula bounds it "
            f"only if $dt\\,\\alpha_{{1}}/\\varepsilon_{{1}} \\leq 2$, here "
            f"{fmt(t1.validity['dt_alpha1_over_eps1'], 3)})",
            f"segment {im['segment'] + 1} ({fmt(s.start_s, 4)}-{fmt(s.end_s, 4)} s): bound "
            f"{fmt_quantity(im['bound'], o.unit_error)}, maximum at "
            f"{fmt(im['measured_at_s'], 5)} s, {_margin_text(im['ratio'])}; its rigorous bound "
            f"{fmt_quantity(im['rigorous_bound'], o.unit_error)} "
            f"{'holds' if im['holds_rigorous'] else 'fails'}",
            short=f"Theorem 1's formula for {who} at {fmt(1 / t1.dt, 3)} Hz"))
    eu = t1.euler
    out.append(Claim(
        "theorem1.euler_margin", "Theorem 1", "ours", "",
        f"the {fmt(1 / t1.dt, 3)} Hz forward-Euler observer keeps $\\varepsilon_{{1}}$ at "
        f"least {EULER_MARGIN:g}× its stability limit", f"{fmt(eu['stability_margin'], 3)}×",
        None, "", "holds" if eu["stability_margin"] >= EULER_MARGIN else "fails",
        "sec-theorems",
        f"$\\varepsilon_{{1}}$ at least {EULER_MARGIN:g}× the smallest stable one (ours: the "
        f"usual 6 dB margin, on the observer's speed $1/\\varepsilon_{{1}}$)",
        f"$\\varepsilon_{{1}}$ = {fmt_quantity(eu['eps1_s'], 's')}; unstable below "
        f"{fmt_quantity(eu['eps1_stable_min_s'], 's')}; Theorem 1's formula is a bound of the "
        f"Euler observer only above {fmt_quantity(eu['eps1_sign_min_s'], 's')}",
        short=f"$\\varepsilon_{{1}}$ {fmt(eu['stability_margin'], 3)}× the Euler stability "
              f"limit"))
    d = t2.to_dict()
    alt, wp = d["z3_over_mL"], d["well_posed"]
    pct = "violated_fraction_outside_events"
    for cid, what, frac, ok in (
            ("theorem2", "$z_{3}$ in N (SI values, as printed)", d[pct],
             d[pct] == 0.0),
            ("theorem2.z3_over_mL", "$z_{3}/m_{L}$ (the unit in which $z_{3}$ enters "
                                    "$\\dot z_{2}$)", alt[pct], alt[pct] == 0.0)):
        out.append(Claim(
            cid, "Theorem 2", "paper", "Theorem 2, eq. (19) (section 2.3)",
            f"$V_{{3}}$ stays within the envelope (19), with {what}",
            f"{fmt(100 * frac, 3)} % above", None, "", "holds" if ok else "fails",
            "sec-theorems",
            f"$V_{{3}}$ with {what.split(' (')[0]} at or below the envelope at every sample "
            f"outside the event windows (ours)",
            f"above it {fmt(100 * (d['violated_fraction'] if cid == 'theorem2' else alt['violated_fraction']), 3)} % "
            f"of all samples", short=f"Theorem 2's envelope with {what.split(' (')[0]}"))
    w, wm = wp["as_printed"], wp["z3_over_mL"]
    out.append(Claim(
        "theorem2.well_posed", "Theorem 2", "ours", "",
        r"with the $\varepsilon$ its robust terms guarantee ($\varepsilon_{2} m_{L} "
        r"\Delta_{2}^{2} + \varepsilon_{3} \Delta_{3}^{2}$, not $\varepsilon_{2} + "
        r"\varepsilon_{3}$), $V_{3}$ stays within the envelope (19)",
        f"$\\varepsilon_{{eff}}$ = {fmt(w['eps_eff'], 3)}", None, "",
        "holds" if (w["holds"] and wm["holds"]) else "fails", "sec-theorems",
        r"$V_{3}$ within (19) with $\varepsilon_{eff}$, from each segment's start, $z_{3}$ "
        r"in N and $z_{3}/m_{L}$ (ours: $-z^{2}/(4\varepsilon) + z\Delta \leq "
        r"\varepsilon\Delta^{2}$, $\Delta$ measured on the run)",
        f"$\\varepsilon_{{eff}}/\\varepsilon$ = {fmt(w['eps_eff_over_eps'], 3)} ($z_{{3}}$ "
        f"in N), {fmt(wm['eps_eff_over_eps'], 3)} ($z_{{3}}/m_{{L}}$); "
        f"$\\sup|\\Delta_{{3}}|$ = {fmt_quantity(w['sup_D3'], 'N/s')}",
        short="Theorem 2 in its well-posed form"))
    return out


def shock_response(run, shock_time) -> dict:
    """The pump speed's largest excursion [rad/s] from its value just before the shock, in the
    :data:`SHOCK_WINDOW_S` after it, and when it last exceeded 10 % of that [s after]."""
    t, w = np.asarray(run.time, float), np.asarray(run.signals["w"], float)
    k = int(np.searchsorted(t, shock_time))
    m = (t >= shock_time) & (t < shock_time + SHOCK_WINDOW_S)
    if k == 0 or not m.any():
        return {"excursion_rad_s": float("nan"), "settle_s": float("nan")}
    dev = np.abs(w[m] - w[k - 1])
    late = np.nonzero(dev > 0.1 * dev.max())[0]
    return {"excursion_rad_s": float(dev.max()),
            "settle_s": float(t[m][late[-1]] - shock_time) if late.size else 0.0}


def away_from_events(cfg, run, signal) -> float:
    """max |signal| outside the event policy's windows and the start-up
    (:func:`eha_analysis.analysis.events.largest_outside`); NaN if no sample is outside."""
    return events.largest_outside(cfg, run.time, signal)[0]


def figure_claims(cfg, runs) -> list:
    out = []
    sh = cfg.scenario.shock
    claim5 = ("after the shock at 20 s C1's pump speed converges quickly while C2's "
              "fluctuates wildly")
    crit5 = (f"C2's largest pump-speed excursion in the {SHOCK_WINDOW_S:g} s after the shock at "
             f"least {WILD_FACTOR:g}× C1-high's (ours: a difference seen at once; the shock's "
             f"size is ours too)")
    if sh.enabled and "C1-high" in runs and "C2" in runs and runs["C2"].time[-1] <= sh.time:
        out.append(Claim("figure5.shock", "Figure 5", "paper", "section 3.2, Figure 5", claim5,
                         "not reached", None, "", "open", "fig-fig5_pump_speed", crit5,
                         f"the runs end at {fmt(float(runs['C2'].time[-1]), 3)} s, before the "
                         f"shock at {fmt(sh.time, 3)} s", short="Figure 5's \"wildly\""))
    elif sh.enabled and "C1-high" in runs and "C2" in runs:
        r1, r2 = shock_response(runs["C1-high"], sh.time), shock_response(runs["C2"], sh.time)
        ratio = r2["excursion_rad_s"] / r1["excursion_rad_s"]
        out.append(Claim("figure5.shock", "Figure 5", "paper", "section 3.2, Figure 5", claim5,
                         f"{fmt(ratio, 3)}×", None, "",
                         "holds" if ratio >= WILD_FACTOR else "fails", "fig-fig5_pump_speed",
                         crit5, f"C2 {fmt(r2['excursion_rad_s'], 3)} rad/s, C1-high "
                                f"{fmt(r1['excursion_rad_s'], 3)} rad/s; back within 10 % "
                                f"after {fmt(r2['settle_s'], 3)} s and "
                                f"{fmt(r1['settle_s'], 3)} s",
                         short=f"Figure 5's C2 pump speed \"fluctuating wildly\" ("
                               f"{fmt(ratio, 3)}× C1-high's)"))
    run = runs.get("C1-high")
    if run is not None and "x4h" in run.signals:
        e = run.estimation_errors()
        for key, unit, what in (("e4", "N/kg", "the load observer's error"),
                                ("e5", "N/s", "the compensator observer's error")):
            paper = PRINTED[f"figure6.{key}"].value
            ours, at = events.largest_outside(cfg, run.time, e[key])
            ok = 1 / ABOUT <= ours / paper <= ABOUT
            out.append(Claim(f"figure6.{key}", "Figure 6", "paper", "section 3.2, Figure 6",
                             f"{what} is about {paper:g} {unit} (printed: "
                             f"{PRINTED[f'figure6.{key}'].unit.split(' (')[0]})",
                             ours, paper, unit, "holds" if ok else "open",
                             "fig-fig6_observers",
                             f"our largest $|e_{{{key[1]}}}|$ outside the event windows "
                             f"within {ABOUT:g}× (ours: \"about\" as the same order)",
                             f"at {fmt(at, 5)} s; ratio {fmt(ours / paper, 3)}",
                             short=f"Figure 6's {what.replace('the ', '').replace(chr(39) + 's', '')}"
                                   f" of about {paper:g} {unit}"))
    return out


def loop_claims(loops) -> list:
    res = loops.results
    stable = all(r.stable for r in res)
    worst = min(res, key=lambda r: r.delay_margin_s)
    return [Claim("loops.stable", "Stability", "paper", "Theorem 2 and Remark 1 (section 2.3)",
                  "the closed loop is stable (the backstepping design bounds the tracking "
                  "error)", f"{sum(r.stable for r in res)} of {len(res)}", None, "",
                  "holds" if stable else "fails", "tab-linear_margins",
                  f"every linearized {fmt(1 / res[0].dt, 4)} Hz loop at the rest points "
                  f"stable (ours)",
                  short="the loops' stability"),
            Claim("loops.delay_margin", "Stability", "ours", "",
                  "the loops tolerate a sample of delay", worst.delay_margin_s * 1e3, None, "ms",
                  "holds" if worst.delay_margin_s >= worst.dt else "fails",
                  "tab-linear_margins",
                  f"smallest delay margin at least one sample, {fmt(1e3 * worst.dt, 3)} ms (ours: "
                  f"computing the law adds up to one sample of delay)",
                  f"smallest: {worst.controller} at $x_{{1}}$ = "
                  f"{fmt_quantity(worst.position, 'm')}",
                  short=f"a delay margin of one sample ({fmt(worst.delay_margin_s * 1e3, 3)} "
                        f"ms)")]


def claims(cfg, assessment, runs, theorem1=None, theorem2=None, loops=None,
           study=None) -> list:
    """Every checked claim (module docstring), in the order: Table 2, its rankings, the x5
    lead, the theorems, Figures 5 and 6, the loops' stability. Missing results are skipped;
    with ``study`` (:func:`eha_analysis.analysis.robustness.study`) the ``robustness``
    column is filled."""
    out = table2_claims(assessment)
    x5 = x5_claim(assessment)
    if x5 is not None:
        out.append(x5)
    if theorem1 is not None and theorem2 is not None:
        out += theorem_claims(theorem1, theorem2)
    out += figure_claims(cfg, runs)
    if loops is not None:
        out += loop_claims(loops)
    if study is not None:
        for c in out:
            c.robustness = study.conclusion(c.id) or ""
    return out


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
        shown = ", ".join(f"{n[v]} {_VERB[v]}" for v in VERDICTS if n[v])
        parts.append(f"{total} {what}: {shown}")
    return "; ".join(parts) + "."


_VERB = {"holds": "hold", "fails": "fail", "explained": "explained",
         "partly explained": "partly explained", "inconclusive": "inconclusive", "open": "open"}


def _ratio_text(r) -> str:
    return f"{fmt(r, 3)}×"


def findings(cfg, assessment, runs, cl, theorem1=None, theorem2=None, loops=None,
             study=None) -> list:
    """The things a reader should take away, as text with inline math, from the results."""
    q = fmt_quantity
    out = []
    by = {c.id: c for c in cl}
    n = counts([c for c in cl if c.topic == "Table 2"])
    rows = {r["controller"]: r for r in assessment.rows}
    c2 = rows["C2"]
    dev = max(abs(c2["ratio"][k] - 1) for k in KEYS)
    out.append(f"**Table 2:** {n['holds']} of {sum(n.values())} cells match the paper within "
               f"{FACTOR:g}× (our factor), {n['explained']} are explained by one change of one "
               f"assumption, {n['partly explained']} partly explained (a change that fixes the "
               f"cell leaves another of its row outside), {n['inconclusive']} inconclusive and "
               f"{n['open']} open. C2 (backstepping with its robust terms, no observer "
               f"compensation) comes closest: within {fmt(100 * dev, 2)} % on every cell.")
    c1 = rows["C1-high"]
    run = runs["C1-high"]
    at = float(run.time[int(np.argmax(np.abs(run.z1)))])
    away = events.largest_outside(cfg, run.time, run.z1, events.TRACKING_SETTLE_S)[0]
    side = {k: ("smaller" if c1["ratio"][k] < 1 else "larger") for k in KEYS}
    out.append(f"**The proposed controller (C1-high) against the paper's numbers:** its "
               f"$\\|e\\|_{{1}}$ is {_ratio_text(1 / c1['ratio']['e_1_m_s'])} "
               f"{side['e_1_m_s']} than printed ({q(c1['e_1_m_s'], 'm s')} against "
               f"{q(c1['paper']['e_1_m_s'], 'm s')}) and its $\\|e\\|_{{s}}$ "
               f"{side['e_s_m']} ({by['table2.C1-high.e_s_m'].verdict}: one sample), but its "
               f"$\\|e\\|_{{\\max}}$ is {_ratio_text(c1['ratio']['e_max_m'])} the printed "
               f"{q(c1['paper']['e_max_m'], 'm')}: {q(c1['e_max_m'], 'm')}, reached at "
               f"{fmt(at, 4)} s at the load step; {events.TRACKING_SETTLE_S:g} s away from the "
               f"events it stays below {q(away, 'm')}.")
    if theorem1 is not None:
        obs = theorem1.observers
        th = {o.name: o.verdicts.get("theorem") for o in obs}
        im = {o.name: o.verdicts["implementation"] for o in obs}
        names = {o.name: f"the {'load' if o.name == 'load' else 'compensator'} observer"
                 for o in obs}
        held = [names[o.name] for o in obs if th[o.name] and th[o.name]["holds"]]
        txt = "**Theorem 1:** "
        if all(th.values()):
            txt += (f"as stated (the observers in continuous time) it holds for "
                    f"{_join(held) or 'neither observer'}: "
                    + "; ".join(f"{names[o.name]}'s error "
                                f"{q(th[o.name]['measured'], o.unit_error)} against its "
                                f"segment's bound {q(th[o.name]['bound'], o.unit_error)} "
                                f"({fmt(th[o.name]['ratio'], 5)} of it)" for o in obs) + ". ")
        over = [o for o in obs if not im[o.name]["holds"]]
        hz = fmt(1 / theorem1.dt, 3)
        txt += (f"The {hz} Hz observers the paper simulated "
                + (("exceed the formula: " + "; ".join(
                    f"{names[o.name]} by {fmt(100 * (im[o.name]['ratio'] - 1), 3)} % "
                    f"({q(im[o.name]['measured'], o.unit_error)} against "
                    f"{q(im[o.name]['bound'], o.unit_error)})" for o in over))
                   if over else "stay within the formula")
                + ", and " + ("all stay" if all(im[o.name]["holds_rigorous"] for o in obs)
                              else "not all stay")
                + " within the rigorous bound of the implemented observer")
        eu = theorem1.euler
        txt += (": a sampled-data effect, not a refutation of the theorem. "
                if over and all(th.values()) and all(t["holds"] for t in th.values()) else ". ")
        txt += (f"$\\varepsilon_{{1}}$ = {q(eu['eps1_s'], 's')} is only "
                f"{fmt(eu['stability_margin'], 3)}× the forward-Euler observer's stability "
                f"limit ({q(eu['eps1_stable_min_s'], 's')}), and below "
                f"{q(eu['eps1_sign_min_s'], 's')} the formula is no bound of that observer.")
        out.append(txt)
    if theorem2 is not None:
        d = theorem2.to_dict()
        w = d["well_posed"]["as_printed"]
        out.append(f"**Theorem 2 as printed is not well posed:** with $z_{{3}}$ in N $V_{{3}}$ is "
                   f"above the envelope of eq. (19) at "
                   f"{fmt(100 * d['violated_fraction_outside_events'], 3)} % of the samples "
                   f"outside the events, with $z_{{3}}/m_{{L}}$ at "
                   f"{fmt(100 * d['z3_over_mL']['violated_fraction_outside_events'], 3)} %. The "
                   f"robust terms $-z/(4\\varepsilon)$ guarantee $\\varepsilon\\Delta^{{2}}$, not "
                   f"$\\varepsilon$: with the residuals measured on the run "
                   f"$\\varepsilon_{{eff}}$ = {fmt(w['eps_eff'], 3)} "
                   f"({fmt(w['eps_eff_over_eps'], 3)}× the printed $\\varepsilon$; "
                   f"{fmt(d['well_posed']['z3_over_mL']['eps_eff_over_eps'], 3)}× with "
                   f"$z_{{3}}/m_{{L}}$), and with it the envelope "
                   f"{'holds' if by['theorem2.well_posed'].verdict == 'holds' else 'fails'}.")
    rk = [c for c in cl if c.id.startswith("ranking.")]
    if rk:
        txt = "; ".join(f"{c.short}: {c.verdict}" + (f" ({c.robustness})" if c.robustness
                                                      else "") for c in rk)
        out.append(f"**Rankings** (each under a one-sample time shift, two noise seeds and each "
                   f"cell moved by its spread; in brackets: over the scenario assumptions): "
                   f"{txt}.")
    if loops is not None:
        worst = min(loops.results, key=lambda r: r.delay_margin_s)
        stable = all(r.stable for r in loops.results)
        thin = worst.delay_margin_s < worst.dt
        out.append(f"**The sampled loop is {'stable' if stable else 'NOT stable'}"
                   f"{' but thin' if stable and thin else ''}:** "
                   f"{sum(r.stable for r in loops.results)} of {len(loops.results)} linearized "
                   f"{fmt(1 / worst.dt, 3)} Hz loops are stable; the smallest delay margin, "
                   f"{worst.controller}'s at $x_{{1}}$ = {q(worst.position, 'm')}, is "
                   f"{fmt(1e3 * worst.delay_margin_s, 3)} ms, {'less' if thin else 'more'} than "
                   f"one sample ({fmt(1e3 * worst.dt, 3)} ms).")
    return out


def _join(items) -> str:
    items = [i for i in items if i]
    if len(items) < 2:
        return "".join(items)
    return ", ".join(items[:-1]) + " and " + items[-1]


def summary(cfg, assessment, runs, cl, theorem1=None, study=None) -> str:
    """The executive summary (page 1), one paragraph from the results: what the paper's
    claims amount to, which controller to use under which conditions and why, and what
    cannot be checked without the paper's missing data."""
    by = {c.id: c for c in cl}
    paper = [c for c in cl if c.kind == "paper"]
    n = counts(cl, "paper")
    rows = {r["controller"]: r for r in assessment.rows}
    txt = (f"**Summary.** Of the {len(paper)} claims of the paper we check, "
           + _join([f"{n[v]} {_VERB[v]}" for v in VERDICTS if n[v]]) + ". ")
    cells = [c for c in paper if c.topic == "Table 2"]
    full = [r for r in rows if all(by[f"table2.{r}.{k}"].verdict == "holds" for k in KEYS)]
    other = [c for c in cells if c.verdict == "holds" and c.id.split(".")[1] not in full]
    held = ([f"Table 2's {r} row" for r in full]
            + ([f"{len(other)} other Table 2 cell{'s' if len(other) > 1 else ''}"]
               if other else [])
            + [c.short for c in paper if c.topic != "Table 2" and c.verdict == "holds"])
    failed = [c.short for c in paper if c.verdict == "fails"]
    txt += (f"What holds: {_join(held) or 'none'}. What fails: {_join(failed) or 'none'}. ")
    rest = [c for c in cells if c.verdict != "holds"]
    if rest:
        txt += (f"The other {len(rest)} Table 2 cells are "
                + _join([f"{sum(c.verdict == v for c in rest)} {_VERB[v]}"
                         for v in VERDICTS if any(c.verdict == v for c in rest)]) + ". ")
    best = [k for k in KEYS + ("e_F_m",)
            if f"ranking.C1_high_best.{k}" in by and by[f"ranking.C1_high_best.{k}"].verdict
            == "holds"]
    if best:
        labels = [_METRIC[k][0] for k in best]
        robust = [_METRIC[k][0] for k in best
                  if by[f"ranking.C1_high_best.{k}"].robustness == "robust"]
        txt += (f"**Use C1-high** (backstepping with both ESOs): it has the smallest "
                f"{_join(labels)} under every perturbation we tried"
                + (f", and {_join(robust)} at every level of every scenario assumption"
                   if robust else "") + ". ")
        run = runs["C1-high"]
        at = float(run.time[int(np.argmax(np.abs(run.z1)))])
        near = [w for a, b, w in events.windows(cfg, events.TRACKING_SETTLE_S) if a <= at < b]
        if near:
            txt += (f"Expect its largest error at the {near[0]} ({fmt_quantity(rows['C1-high']['e_max_m'], 'm')} at "
                    f"{fmt(at, 4)} s). ")
        eu = by.get("theorem1.euler_margin")
        if eu is not None and eu.verdict == "fails" and theorem1 is not None:
            txt += (f"Run its observers faster than {fmt(1 / theorem1.dt, 3)} Hz or with a "
                    f"larger $\\varepsilon_{{1}}$: at the paper's gains $\\varepsilon_{{1}}$ is "
                    f"only {fmt(theorem1.euler['stability_margin'], 3)}× the forward-Euler "
                    f"observer's stability limit. ")
        if "C2" in rows:
            txt += (f"C2, the same law without observers, is the fallback where no ESO can be "
                    f"tuned, at {fmt(rows['C2']['e_max_m'] / rows['C1-high']['e_max_m'], 2)}× "
                    f"C1-high's $\\|e\\|_{{\\max}}$. ")
    if study is not None:
        labs = {a.key: a.label for a in study.assumptions}
        deps = {}
        for cid, c in study.conclusions.items():
            for k in c["depends_on"]:
                deps.setdefault(k, []).append(cid)
        cnt = study.counts()
        top = sorted(deps, key=lambda k: -len(deps[k]))
        cells = []
        for r in rows:
            groups = {}
            for k in KEYS:
                d = study.conclusions.get(f"table2.{r}.{k}", {}).get("depends_on", {})
                if d:
                    groups.setdefault(tuple(labs[x] for x in d), []).append(_METRIC[k][0])
            if groups:
                cells.append(f"{r} " + "; ".join(f"{_join(ms)} on {_join(list(g))}"
                                                 for g, ms in groups.items()))
        txt += (f"**What cannot be checked without the paper's missing data:** "
                f"{cnt['depends']} of the {cnt['depends'] + cnt['robust']} conclusions we "
                f"studied (the Table 2 cells, the rankings, Figure 5's claim) change within "
                f"the documented range of an assumption of ours ("
                + _join([f"{labs[k]} {len(deps[k])}" for k in top]) + "): "
                + "; ".join(cells) + ".")
        miss = {a.missing: None for a in study.assumptions if a.missing and a.key in deps}
        printed = [a.label for a in study.assumptions if not a.missing and a.key in deps]
        if miss:
            txt += (f" To check them a reproduction needs what the paper leaves out: "
                    f"{_join(list(miss))}"
                    + (f" (the {_join(printed)}, printed, only shows how much the cells lean on "
                       f"it)" if printed else "") + ".")
    return txt
