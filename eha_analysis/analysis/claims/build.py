"""Claims: the paper's claims and our checks, built from the Table 2 assessment, the
theorems' checks, the figures' runs and the loops (:func:`claims`).
"""

from __future__ import annotations

import numpy as np

from eha_analysis.analysis import events
from eha_analysis.analysis.claims.claim import (
    ABOUT,
    ATTAINED,
    Claim,
    EULER_MARGIN,
    SHOCK_WINDOW_S,
    WILD_FACTOR,
    _CELL,
    _METRIC,
    _OBS,
    _printed,
    table2_word,
)
from eha_analysis.analysis.printed import PRINTED
from eha_analysis.analysis.table2 import FACTOR, KEYS
from eha_analysis.infra.units import fmt, fmt_quantity


def table2_claims(a) -> list:
    out = []
    for c in a.cells:
        label, unit = _METRIC[c.metric]
        out.append(Claim(f"table2.{c.controller}.{c.metric}", "Table 2", "paper", "Table 2",
                         f"{c.controller}: {label} as printed", c.ours,
                         _printed(f"table2.{c.controller}.{_CELL[c.metric]}"), unit,
                         table2_word(c.verdict), "tab-table2",
                         f"ours within {FACTOR:g}× (our factor)",
                         f"ratio {fmt(c.ratio, 3)}" + (f"; row diagnostic: {c.diagnostic}"
                                                       if c.diagnostic else ""),
                         short=f"{c.controller} {label}"))
    return out + ranking_claims(a)


def _robust_note(rb) -> str:
    if rb["verdict"] == "inconclusive":
        return f"flipped by {rb['flipped_by']}"
    return f"{'true' if rb['nominal'] else 'false'} under every perturbation"


#: A tracking error below this [m] is finer than a position sensor resolves (ours: 1 um,
#: the position noise of the report's sensor-noise perturbation).
RESOLUTION_M = 1e-6


def _resolution_note(a, key) -> str:
    """'; ... below 1 um' where the ranking's leader and C1-high both lie below
    :data:`RESOLUTION_M`: the order is the model's, not one a sensor could see."""
    by = {r["controller"]: r for r in a.rows}
    order = a.ranking[key]["order"]
    if "C1-high" not in by or not order or order[0] == "C1-high":
        return ""
    lead, c1 = by[order[0]].get(key), by["C1-high"].get(key)
    if lead is None or c1 is None or max(lead, c1) >= RESOLUTION_M:
        return ""
    return (f"; {order[0]}'s {fmt_quantity(lead, 'm')} and C1-high's "
            f"{fmt_quantity(c1, 'm')} both lie below {fmt_quantity(RESOLUTION_M, 'm')}, "
            f"finer than a position sensor resolves: the order is the model's")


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
        v, fine = verdict(f"{rid}", rank[key]["C1_high_best"]), _resolution_note(a, key)
        if fine and v == "fails":  # an order no sensor could see neither holds nor fails
            v = "inconclusive"
            fine += " (inconclusive: below a position sensor's resolution)"
        out.append(Claim(
            f"ranking.{rid}", "Table 2 ranking", "paper" if paper else "ours",
            "section 3.2 and Table 2" if paper else "",
            f"C1-high has the smallest {label}", " < ".join(rank[key]["order"]),
            " < ".join(rank["paper_order"][key]) if paper else None, "",
            v, "tab-ranking",
            crit if paper else f"true under every perturbation (ours); {label}, the largest "
                               f"$|z_{{1}}|$ over the last 2 s, is less sensitive to the "
                               f"instant than the one-sample $\\|e\\|_{{s}}$",
            ((_robust_note(rb[rid]) if rid in rb else "") + fine).removeprefix("; "),
            short=f"C1-high best on {label}"))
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


#: A segment's maximum this close [s] to its start or end (an event window's edge) is
#: said to lie on an event's tail (ours: 50 ms).
EDGE_S = 0.05


def _edge_text(at_s, seg) -> str:
    """' (X ms after the segment's start, ...)' where a maximum lies within :data:`EDGE_S`
    of its segment's edge, which is an event window's edge: an event's tail, not the
    steady behaviour between events."""
    after, before = at_s - seg.start_s, seg.end_s - at_s
    if on_event_tail(at_s, seg):
        return (f" ({fmt(1e3 * after, 2)} ms after the segment starts, where an event window "
                f"ends: the event's tail)")
    if 0.0 <= before < EDGE_S:
        return (f" ({fmt(1e3 * before, 2)} ms before the segment ends, where an event window "
                f"starts)")
    return ""


def on_event_tail(at_s, seg) -> bool:
    """Whether a maximum at ``at_s`` lies within :data:`EDGE_S` after its segment's start
    (an event window's end)."""
    return 0.0 <= at_s - seg.start_s < EDGE_S


def _margin_text(ratio, what="the bound") -> str:
    """measured/bound as 'within the bound by X %', 'attains the bound' (at least
    :data:`ATTAINED` of it: no margin) or 'exceeds the bound by X %'."""
    if ATTAINED <= ratio <= 1:
        return f"attains {what} ({fmt(ratio, 5)} of it: not exceeded, but with no margin)"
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
                f"$\\alpha_{{1}}\\varepsilon_{{1}} {M}/\\alpha_{{2}}$ (in continuous time, "
                f"as stated)", th["measured"], None,
                o.unit_error, "holds" if th["holds"] else "fails", "sec-theorems",
                f"$\\sup|e_{{{e}}}|$ after the transient within its own segment's bound "
                f"(plus the largest zero-input part in the window), "
                f"${M} = \\sup|\\dot{{x}}_{{{e}}}|$ inside the samples, outside the event "
                f"windows (ours)",
                f"segment {th['segment'] + 1} ({fmt(s.start_s, 4)}-{fmt(s.end_s, 4)} s): bound "
                f"{fmt_quantity(th['bound'], o.unit_error)}, maximum at "
                f"{fmt(th['measured_at_s'], 5)} s{_edge_text(th['measured_at_s'], s)}, "
                f"{_margin_text(th['ratio'])}; halving the fine "
                f"step: {fmt(100 * th['halving_change'], 2)} %",
                short=f"Theorem 1 for {who}"))
        im = v["implementation"]
        s = seg[im["segment"]]
        out.append(Claim(
            f"theorem1.{o.name}.implementation", "Theorem 1", "ours", "",
            f"Theorem 1's formula bounds the error of {who} as implemented (forward Euler at "
            f"{fmt(1 / t1.dt, 3)} Hz)", im["measured"], None, o.unit_error,
            "holds" if im["holds"] else "fails", "sec-theorems",
            f"the {fmt(1 / t1.dt, 3)} Hz $e_{{{e}}}$ after the observer's transient within "
            f"the formula, ${M}$ at the sample rate, per segment (ours: the paper simulated "
            f"this observer; the formula bounds it "
            f"only if $dt\\,\\alpha_{{1}}/\\varepsilon_{{1}} \\leq 2$, here "
            f"{fmt(t1.validity['dt_alpha1_over_eps1'], 3)})",
            f"segment {im['segment'] + 1} ({fmt(s.start_s, 4)}-{fmt(s.end_s, 4)} s): bound "
            f"{fmt_quantity(im['bound'], o.unit_error)}, maximum after the observer's "
            f"transient (from {fmt(s.window_start_s, 5)} s) at "
            f"{fmt(im['measured_at_s'], 5)} s{_edge_text(im['measured_at_s'], s)}, "
            f"{_margin_text(im['ratio'])}; its rigorous bound "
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
        every = d["violated_fraction"] if cid == "theorem2" else alt["violated_fraction"]
        out.append(Claim(
            # z3/mL is our reading of the printed theorem: a check of ours, not a claim of
            # the paper's (which is counted once, as printed)
            cid, "Theorem 2", "paper" if cid == "theorem2" else "ours",
            "Theorem 2, eq. (19) (section 2.3)" if cid == "theorem2" else "",
            f"$V_{{3}}$ stays within the envelope (19), with {what}",
            f"{fmt(100 * frac, 3)} % of the samples above outside the event windows; "
            f"{fmt(100 * every, 3)} % of all samples", None, "", "holds" if ok else "fails",
            "sec-theorems",
            f"$V_{{3}}$ with {what.split(' (')[0]} at or below the envelope at every sample "
            f"outside the event windows (ours: the theorem assumes bounded-rate "
            f"disturbances; the events are jumps)",
            "the samples above it all at the events" if frac == 0.0 < every else "",
            short=f"Theorem 2's envelope with {what.split(' (')[0]}"
                  + (" (outside the events)" if frac == 0.0 < every else "")))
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


def without_shock(cfg):
    """``cfg`` with the shock off: the run a shock's effect is measured against."""
    return cfg.with_overrides({"scenario": {"shock": {"enabled": False}}})


def shock_response(run, shock_time, reference=None, after_s=0.0) -> dict:
    """The pump speed's response to the shock in the :data:`SHOCK_WINDOW_S` after it [rad/s].

    With ``reference``, the same run without the shock (:func:`without_shock`), the
    deviation is ``w - w_reference``: the shock's own effect, without the trajectory's change
    of the speed in the window (the retraction's ramp moves w by some 120 rad/s there);
    without it, the change from the value just before the shock. Returns the largest
    deviation in the window (``excursion_rad_s``), the largest from ``after_s`` after the
    shock to the window's end (``after_rad_s``: what is left once the pulse and its event
    window have passed) and when the deviation last exceeded 10 % of its largest
    (``settle_s``, s after the shock)."""
    t, w = np.asarray(run.time, float), np.asarray(run.signals["w"], float)
    k = int(np.searchsorted(t, shock_time))
    m = (t >= shock_time) & (t < shock_time + SHOCK_WINDOW_S)
    if k == 0 or not m.any():
        return {"excursion_rad_s": float("nan"), "after_rad_s": float("nan"),
                "settle_s": float("nan")}
    if reference is not None:
        wr = np.asarray(reference.signals["w"], float)
        n = min(w.size, wr.size)
        m[n:] = False
        signed = w[:n][m[:n]] - wr[:n][m[:n]]
    else:
        signed = w[m] - w[k - 1]
    dev = np.abs(signed)
    big = dev > 0.1 * dev.max()
    late = np.nonzero(big)[0]
    rest = t[m] >= shock_time + after_s
    # how often the deviation changes sign while above 10 % of its peak (a fluctuation
    # changes it many times; an overshoot once)
    sg = np.sign(signed[big])
    return {"excursion_rad_s": float(dev.max()),
            "after_rad_s": float(dev[rest].max()) if rest.any() else float("nan"),
            "settle_s": float(t[m][late[-1]] - shock_time) if late.size else 0.0,
            "sign_changes": int(np.sum(sg[1:] != sg[:-1])) if sg.size else 0}


def figure5_ratio(cfg, runs=None, simulate=None) -> tuple:
    """(C2's over C1-high's settling time after the shock, both responses): each run against
    the same run without the shock, settled when its deviation stays within 10 % of its
    largest. ``runs``: the runs with the shock where they exist; ``simulate``: the engine's
    simulate (default the fast one)."""
    if simulate is None:
        from eha_analysis.simulation.engine import simulate
    sh = cfg.scenario.shock
    end = sh.time + SHOCK_WINDOW_S
    # from the shock to the end of its event window (the event policy's, as everywhere)
    after = next(b for a, b, nm in events.windows(cfg) if nm == "shock") - sh.time
    ref = without_shock(cfg)
    out = {}
    for n in ("C1-high", "C2"):
        run = (runs or {}).get(n)
        if run is None:
            run = simulate(cfg, n, duration=end)
        out[n] = shock_response(run, sh.time, simulate(ref, n, run.gains, duration=end), after)
    return out["C2"]["settle_s"] / out["C1-high"]["settle_s"], out


def away_from_events(cfg, run, signal) -> float:
    """max |signal| outside the event policy's windows and the start-up
    (:func:`eha_analysis.analysis.events.largest_outside`); NaN if no sample is outside."""
    return events.largest_outside(cfg, run.time, signal)[0]


def figure_claims(cfg, runs) -> list:
    out = []
    sh = cfg.scenario.shock
    claim5 = ("after the shock at 20 s C1's pump speed converges quickly while C2's "
              "fluctuates wildly")
    crit5 = (f"C2's pump speed, against its run without the shock, at least {WILD_FACTOR:g}× "
             f"C1-high's time to settle within 10 % of its largest deviation (ours: "
             f"\"converges quickly\" against not; \"wildly\" is not tested; the shock's size "
             f"is ours)")
    if sh.enabled and "C1-high" in runs and "C2" in runs and runs["C2"].time[-1] <= sh.time:
        out.append(Claim("figure5.shock", "Figure 5", "paper", "section 3.2, Figure 5", claim5,
                         "not reached", None, "", "open", "fig-fig5_pump_speed", crit5,
                         f"the runs end at {fmt(float(runs['C2'].time[-1]), 3)} s, before the "
                         f"shock at {fmt(sh.time, 3)} s", short="Figure 5's \"wildly\""))
    elif sh.enabled and "C1-high" in runs and "C2" in runs:
        ratio, r = figure5_ratio(cfg, runs)
        r1, r2 = r["C1-high"], r["C2"]
        out.append(Claim("figure5.shock", "Figure 5", "paper", "section 3.2, Figure 5", claim5,
                         f"{fmt(ratio, 3)}×", None, "",
                         "holds" if ratio >= WILD_FACTOR else "fails", "fig-fig5_pump_speed",
                         crit5, f"settled after {fmt_quantity(r1['settle_s'], 's')} (C1-high) "
                                f"and {fmt_quantity(r2['settle_s'], 's')} (C2); largest "
                                f"deviations alike ({fmt_quantity(r1['excursion_rad_s'], 'rad/s')}"
                                f", {fmt_quantity(r2['excursion_rad_s'], 'rad/s')}); C2's "
                                f"changes sign {r2['sign_changes']} "
                                f"time{'s' if r2['sign_changes'] != 1 else ''} above 10 % of it"
                                + (": an overshoot, not a fluctuation"
                                   if r2["sign_changes"] <= 2 else ""),
                         short=f"Figure 5's C1 pump speed settling faster than C2's after the "
                               f"shock ({fmt(ratio, 3)}×"
                               + ("; C2 overshoots, it does not fluctuate"
                                  if r2["sign_changes"] <= 2 else "") + ")"))
    run = runs.get("C1-high")
    if run is not None and "x4h" in run.signals:
        e = run.estimation_errors()
        for key, unit, what in (("e4", "N/kg", "the load observer's error"),
                                ("e5", "N/s", "the compensator observer's error")):
            paper = PRINTED[f"figure6.{key}"].value
            ours, at = events.largest_outside(cfg, run.time, e[key])
            ok = 1 / ABOUT <= ours / paper <= ABOUT
            out.append(Claim(f"figure6.{key}", "Figure 6", "paper", "section 3.2, Figure 6",
                             f"{what} is about {paper:g} {unit} (our reading of the "
                             f"printed unit)",
                             # the paper column: the number and unit as printed (our
                             # reading of the unit is in the claim's text)
                             ours, f"{fmt(paper, 3)} "
                                   f"{PRINTED[f'figure6.{key}'].unit.split(' (')[0]}", unit,
                             "holds" if ok else "open",
                             "fig-fig6_observers",
                             f"our largest $|e_{{{key[1]}}}|$ outside the event windows "
                             f"within {ABOUT:g}× (ours: \"about\" as the same order)",
                             f"at {fmt(at, 5)} s (any sample outside the windows); ratio "
                             f"{fmt(ours / paper, 3)}",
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
                  f"every linearized {fmt(1 / res[0].dt, 4)} Hz loop at the rest points of "
                  f"the nominal plant stable (ours: local stability)",
                  f"GM at least {fmt(min(r.gain_margin_upper for r in res), 3)}, $M_{{s}}$ at "
                  f"most {fmt(max(r.Ms for r in res), 3)}",
                  short="the loops' local stability at rest (nominal plant)"),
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
