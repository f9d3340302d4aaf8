"""Claims: the findings and the summary, as text."""

from __future__ import annotations

import numpy as np

from eha_analysis.analysis import events
from eha_analysis.analysis.claims.build import on_event_tail
from eha_analysis.analysis.claims.claim import ATTAINED, VERDICTS, _METRIC, counts, verb
from eha_analysis.analysis.table2 import FACTOR, KEYS, NOISE_CHECK
from eha_analysis.infra.units import fmt, fmt_quantity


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
               f"assumption, {n['partly explained']} partly explained (a change not fitted to "
               f"the cell fixes it but leaves another of its row outside), "
               f"{n['inconclusive']} inconclusive and {n['open']} open (fits to a cell are "
               f"leads for it, not evidence). C2 (backstepping with its robust terms, no observer "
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
                                f"({fmt(th[o.name]['ratio'], 5)} of it"
                                + ("; attained, with no margin" if ATTAINED <= th[o.name]['ratio']
                                   <= 1 else "") + ")" for o in obs) + ". ")
        over = [o for o in obs if not im[o.name]["holds"]]
        # an excess whose maximum lies on an event's tail is not shown to be the sampling's
        after = {o.name: im[o.name]["measured_at_s"] - o.segments[im[o.name]["segment"]].start_s
                 for o in over}  # [s] from the segment's start, an event window's end
        tail = {o.name: on_event_tail(im[o.name]["measured_at_s"],
                                      o.segments[im[o.name]["segment"]]) for o in over}
        hz = fmt(1 / theorem1.dt, 3)
        txt += (f"The {hz} Hz observers the paper simulated "
                + (("exceed the formula: " + "; ".join(
                    f"{names[o.name]} by {fmt(100 * (im[o.name]['ratio'] - 1), 3)} % "
                    f"({q(im[o.name]['measured'], o.unit_error)} against "
                    f"{q(im[o.name]['bound'], o.unit_error)}"
                    + (f", {fmt(1e3 * after[o.name], 2)} ms after an event window ends: "
                       "the event's tail" if tail[o.name]
                       else "") + ")" for o in over))
                   if over else "stay within the formula")
                + ", and " + ("all stay" if all(im[o.name]["holds_rigorous"] for o in obs)
                              else "not all stay")
                + " within the rigorous bound of the implemented observer")
        eu = theorem1.euler
        proven = all(th.values()) and all(t["holds"] for t in th.values())
        if over and proven and not any(tail.values()):
            txt += ": a sampled-data effect, not a refutation of the theorem. "
        elif over and proven:
            txt += (": not a refutation of the theorem, which holds in continuous time; where "
                    "the excess lies on an event's tail, a longer run between events would be "
                    "needed to call it the sampling's. ")
        else:
            txt += ". "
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


#: Samples after the fastest change of C1-high's pump speed in which its reversals are
#: counted (ours: 12 ms, about the observers' transient).
REVERSAL_SAMPLES = 12


def _torque_text(cfg, runs, en) -> str:
    """Where C1-high's peak motor torque comes from: the rotor's acceleration at the
    fastest change of the pump speed, with the speed's reversals there (the forward-Euler
    ESO's fast mode), against C2's; a transient, not a sizing figure."""
    fq = fmt_quantity
    run = runs["C1-high"]
    t, w = np.asarray(run.time, float), np.asarray(run.signals["w"], float)
    dw = np.diff(w)
    k = int(np.argmax(np.abs(dw) / np.diff(t)))
    seg = dw[k:k + REVERSAL_SAMPLES]
    flips = int(np.sum(np.sign(seg[1:]) * np.sign(seg[:-1]) < 0))
    at = float(t[k])
    near = [nm for a, b, nm in events.windows(cfg, events.TRACKING_SETTLE_S) if a <= at < b]
    where = f"at the {near[0]} ({fmt(at, 5)} s)" if near else f"at {fmt(at, 5)} s"
    e1 = en["C1-high"]
    txt = (f"Its peak motor torque, {fq(e1['torque_peak_Nm'], 'N m')} (rating "
           f"{fq(e1['T_peak_Nm'], 'N m')}), accelerates the rotor {where}, where its speed "
           f"steps change sign {flips} times in {fq(REVERSAL_SAMPLES * cfg.simulation.dt, 's')}"
           f" (the Euler observers' fast mode)")
    if "C2" in en:
        txt += f"; C2 peaks at {fq(en['C2']['torque_peak_Nm'], 'N m')} there without observers"
    return (txt + ": a transient of an ideal load step, not a sizing figure (it scales with "
                  "the pump displacement, not given, and the rotor's inertia, ours). ")


def summary(cfg, assessment, runs, cl, theorem1=None, study=None) -> str:
    """The executive summary (page 1), one paragraph from the results: what the paper's
    claims amount to, which controller to use under which conditions and why, and what
    cannot be checked without the paper's missing data."""
    by = {c.id: c for c in cl}
    paper = [c for c in cl if c.kind == "paper"]
    n = counts(cl, "paper")
    rows = {r["controller"]: r for r in assessment.rows}
    txt = (f"**Summary.** Of the {len(paper)} claims of the paper we check, "
           + _join([f"{n[v]} {verb(v, n[v])}" for v in VERDICTS if n[v]]) + ". ")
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
                + _join([f"{sum(c.verdict == v for c in rest)} "
                         f"{verb(v, sum(c.verdict == v for c in rest))}"
                         for v in VERDICTS if any(c.verdict == v for c in rest)]) + ". ")
        c1 = [r for r in assessment.rows if r["controller"] in ("C1-high", "C1-low")]
        qs = [q for r in c1 for q in (r["ratio"][k] for k in KEYS) if q and q > 0]
        if qs and max(max(qs), 1 / min(qs)) > FACTOR:
            hi, lo = max(qs), min(qs)
            side = ([f"up to {fmt(hi, 3)}× above"] if hi > FACTOR else []) + (
                [f"down to 1/{fmt(1 / lo, 2)} of it ({fmt(lo, 3)}×)"] if lo < 1 / FACTOR else [])
            txt += (f"The proposed controller's rows (C1-high, C1-low) differ from the "
                    f"paper's: {' and '.join(side)}. ")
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
                   if robust else "") + ". "
                + f"That rests on ideal sensors (Table 2) or nearly ideal ones (the "
                  f"perturbations: at most {fmt_quantity(NOISE_CHECK['noise_P'], 'Pa')} of "
                  f"pressure noise); a pressure transducer accurate to 0.1 % of a 40 MPa "
                  f"range has about 40 kPa, which we have not checked. ")
        en = {n: r["energy"] for n, r in rows.items() if r.get("energy")}
        if "C1-high" in en:
            txt += _torque_text(cfg, runs, en)
        run = runs["C1-high"]
        at = float(run.time[int(np.argmax(np.abs(run.z1)))])
        near = [w for a, b, w in events.windows(cfg, events.TRACKING_SETTLE_S) if a <= at < b]
        if near:
            txt += (f"Expect its largest error at the {near[0]} ({fmt_quantity(rows['C1-high']['e_max_m'], 'm')} at "
                    f"{fmt(at, 4)} s). ")
        eu = by.get("theorem1.euler_margin")
        if eu is not None and eu.verdict == "fails" and theorem1 is not None:
            txt += (f"At the paper's gains its observers' $\\varepsilon_{{1}}$ is only "
                    f"{fmt(theorem1.euler['stability_margin'], 3)}× the forward-Euler "
                    f"observer's stability limit at {fmt(1 / theorem1.dt, 3)} Hz: a larger "
                    f"$\\varepsilon_{{1}}$ buys margin at a cost in tracking error ("
                    f"[the observer-pole study](#sec-observer_poles)); a faster observer rate "
                    f"was not simulated. ")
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
                cells.append(f"{r}: " + ", ".join(f"{_join(ms)} on {_join(list(g))}"
                                                  for g, ms in groups.items()))
        for cid, c in study.conclusions.items():
            if not cid.startswith("table2.") and c.get("depends_on") and cid in by:
                what = "the claim" if by[cid].kind == "paper" else "our check"
                cells.append(f"{what} '{by[cid].short}' on "
                             + _join([labs[x] for x in c["depends_on"]]))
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
