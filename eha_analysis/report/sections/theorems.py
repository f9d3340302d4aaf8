"""Section 'theorems': Theorem 1 (ESO error bounds) and Theorem 2 (Lyapunov envelope) checked on
the Table 2 run of C1-high (``ctx.runs()``, nothing simulated twice), the calls of
``eha-analysis theorem1/theorem2``; the gain study runs on the fast engine.
"""

from __future__ import annotations

from eha_analysis.analysis import claims, events, theorem1
from eha_analysis.analysis.theorem1 import gains as theorem1_gains
from eha_analysis.figures import theorems as theorem_figures
from eha_analysis.infra.plotting import pyplot
from eha_analysis.report.blocks import (
    Column,
    Equation,
    Figure,
    Items,
    Table,
    Text,
)
from eha_analysis.report.context import section
from eha_analysis.infra.units import fmt_quantity
from eha_analysis.report.sections.common import nan_for_none, number_text, percent_text, svg_stem
from eha_analysis.simulation.run import simulator

#: The run the theorems are checked on (the Table 2 run of this controller).
THEOREM_CONTROLLER = "C1-high"


#: Gain study grids (alpha1, alpha2, eps1) and run length [s]: full build, --quick.
GAIN_STUDY = {False: ((6.0, 10.8, 16.0), (10.0, 20.8, 50.0), (0.005, 0.01, 0.02), 3.0),
              True: ((6.0, 10.8, 16.0), (20.8,), (0.005,), 1.0)}


def _verdict(ok: bool) -> str:
    return "pass" if ok else "fail"


def _yes(ok: bool) -> str:
    return "yes" if ok else "no"


def _observer_table(o, o_dt) -> Table:
    """One ESO: per segment, the theorem as stated (continuous) and the 1 kHz implementation,
    each with its M, its bound, the measured sup|e| and where it is reached."""
    rows = []
    hz = f"{1 / o_dt:g} Hz"
    for i, sg in enumerate(o.segments):
        c = sg.continuous
        if c:
            rows.append([f"{i + 1}", sg.start_s, sg.end_s, "continuous", c["M"], c["bound"],
                         c["measured"], c["measured_at_s"], c["measured"] / c["bound"],
                         _verdict(c["holds"]), None, None])
        rows.append([f"{i + 1}", sg.start_s, sg.end_s, hz, sg.M, sg.theorem1_bound,
                     sg.measured, sg.measured_at_s, sg.measured / sg.theorem1_bound,
                     _verdict(sg.holds["theorem1"]), sg.discrete_bound,
                     _verdict(sg.holds["discrete"])])
    e = o.estimates[1]
    ue, ug = o.unit_error, o.unit_g
    cols = [Column("segment"), Column("from", "s", 5), Column("to", "s", 5),
            Column("observer"), Column("$M$", ug, 4),
            Column(r"$\alpha_{1} \varepsilon_{1} M / \alpha_{2}$", ue, 4),
            Column(r"measured $\sup|e|$", ue, 4), Column("at", "s", 6),
            Column("measured / bound", "", 6), Column("Theorem 1"),
            Column(f"rigorous bound ({hz})", ue, 4), Column("rigorous")]
    name = {"load": "load ESO", "comp": "compensator ESO"}.get(o.name, o.name)
    cap = (f"Theorem 1, {name} ($e_{{{e}}} = x_{{{e}}} - \\hat{{x}}_{{{e}}}$): per segment "
           f"between the event windows, the observer in continuous time (the theorem as "
           f"stated; $M$ = sup $|\\dot{{x}}_{{{e}}}|$ inside the samples) and as implemented "
           f"({hz} forward Euler; $M$ from the sample-rate derivative), each measurement "
           f"against its own segment's bound, after the observer transient; a bound passes if "
           f"the measured value is at most the bound plus the largest zero-input part in the "
           f"window.")
    return Table(f"theorem1_{o.name}", cap, cols, rows)


def _gain_study_table(study) -> Table:
    hz = f"{1 / study.dt:g} Hz"
    rows = []
    for p in study.points:
        r = [p["alpha1"], p["alpha2"], p["eps1"], p["zeta"], _yes(p["continuous_valid"]),
             _yes(p["discrete_valid"]), p["l1_over_dc_discrete"]]
        if p["ran"]:
            r += [p["load"]["ratio_continuous"], p["comp"]["ratio_continuous"],
                  p["load"]["ratio_theorem1"], p["comp"]["ratio_theorem1"],
                  p["load"]["ratio_discrete"], p["comp"]["ratio_discrete"], _yes(p["loop_ok"])]
        else:
            r += [None] * 6 + ["not simulated" if "error" not in p else "diverged"]
        rows.append(r)
    cols = [Column(r"$\alpha_{1}$", "", 3), Column(r"$\alpha_{2}$", "", 3),
            Column(r"$\varepsilon_{1}$", "s", 3), Column(r"$\zeta$", "", 3),
            Column("valid (cont.)"), Column(f"valid ({hz})"),
            Column(r"$\|h_{d}\|_{1}$ / DC", "", 4),
            Column("$e_{4}$ cont. / Thm 1", "", 3), Column("$e_{5}$ cont. / Thm 1", "", 3),
            Column(f"$e_{{4}}$ {hz} / Thm 1", "", 3), Column(f"$e_{{5}}$ {hz} / Thm 1", "", 3),
            Column("$e_{4}$ / discrete", "", 3), Column("$e_{5}$ / discrete", "", 3),
            Column("loop on track")]
    return Table("theorem1_gain_study",
                 f"Theorem 1 over a grid of observer gains ({study.controller}, "
                 f"{study.duration:g} s runs): analytic verdict, discrete "
                 f"L1 norm over the DC gain (above 1: the formula is not a bound at {hz}) and "
                 f"the measured $\\sup|e|$ over the bound (above 1: exceeded) of the "
                 f"continuous observer and of the {hz} one, each at its binding segment.",
                 cols, rows)


@section("theorems", "Theorem 1 and Theorem 2 checks")
def build_theorems(ctx):
    pyplot()  # the report's matplotlib style (SVG text as text) for the module's figures
    run = ctx.runs()[THEOREM_CONTROLLER]
    # the calls of eha-analysis theorem1 / theorem2 (cli.theorems)
    res1, res2 = ctx.theorem_checks()
    ctx.conclude(claims.verdict_of(claims.theorem_claims(res1, res2)))
    a1s, a2s, e1s, study_T = GAIN_STUDY[bool(ctx.quick)]
    dt = ctx.cfg.simulation.dt
    study = theorem1.gain_study(ctx.cfg, THEOREM_CONTROLLER, a1s, a2s, e1s, duration=study_T,
                                runner=simulator("fast"), progress=False,
                                settle=res1.settle_s)
    d1, d2, ds = res1.to_dict(), res2.to_dict(), study.to_dict()
    T = float(run.time[-1])
    d1.update(duration_s=T, engine=run.engine, parameter_digest=ctx.cfg.digest())
    d2.update(duration_s=T, engine=run.engine, parameter_digest=ctx.cfg.digest())
    ctx.save_json("theorem1", d1)
    ctx.save_json("theorem2", d2)
    ctx.save_json("theorem1_gain_study", ds)

    g, v = res1.gains, res1.validity
    blocks = []
    if ctx.quick:
        inside = ", ".join(e["what"] for e in d2["events"]) or "neither load jump nor shock"
        blocks.append(Text(f"**Quick build:** the run is {T:g} s long (events inside: "
                           f"{inside}); the gain study is a {len(study.points)}-point grid of "
                           f"{study_T:g} s runs."))
    # ------------------------------------------------------------ Theorem 1
    eu = res1.euler
    blocks += [
        Text(f"Both checks use the Table 2 run of {run.controller} ({T:g} s, the paper's "
             f"gains $\\alpha_{{1}}$ = {g.alpha1:g}, $\\alpha_{{2}}$ = {g.alpha2:g}, "
             f"$\\varepsilon_{{1}}$ = {fmt_quantity(g.eps1, 's')}, sampled every "
             f"{fmt_quantity(res1.dt, 's')}). **The event policy** (ours, one for Figure 6, "
             f"Theorem 1 and Theorem 2): {events.POLICY}. In this run the windows "
             f"are " + ", ".join(f"{w} {number_text(a, 4)} to {number_text(b, 4)} s"
                                for a, b, w in res1.excluded) + ". **Theorem 1** bounds the "
             f"extended-state errors of the two ESOs after their transient by"),
        Equation(r"|e_{x}(t)| \leq \frac{\alpha_{1} \varepsilon_{1} M}{\alpha_{2}} \quad "
                 r"(t \geq T), \qquad M = \sup |\dot{x}_{4}| \text{ or } "
                 r"\sup |\dot{x}_{5}|",
                 "theorem1", "paper Theorem 1"),
        Text(f"**Two readings, two verdicts.** The theorem **as stated** is about the observers "
             f"of eqs. (8)-(9) in continuous time: we run them as such on the run's plant, "
             f"each {fmt_quantity(dt, 's')} sample re-integrated at {theorem1.FINE_STEPS} "
             f"points with the pump "
             f"speed held, and take the exact response of the continuous error system to the "
             f"true $x_{{4}}$, $x_{{5}}$ (halving that step moves every segment's "
             f"$\\sup|e|$ by at most "
             f"{number_text(100 * max(o.verdicts['theorem']['halving_change'] for o in res1.observers), 2)} %; "
             f"we require under {100 * theorem1.HALVING_TOL:g} %); $M$ is "
             f"$\\sup|\\dot{{x}}|$ inside the samples. The **{1 / dt:g} Hz implementation** is the "
             f"forward-Euler observer the paper simulated and the loop runs; its $M$ is the "
             f"largest sample-rate derivative $g_{{d}}$ of the true $x_{{4}}$, $x_{{5}}$ (the "
             f"forward difference over one sample, the held input's jumps included), and "
             f"beside the formula we check the rigorous bound of that implemented error "
             f"system, "
             f"$\\|h_{{d,g}}\\|_{{1}} M + \\|h_{{d,\\rho}}\\|_{{1}} \\sup|\\rho|$ "
             f"($\\|h_{{d,g}}\\|_{{1}}$ = {fmt_quantity(res1.gain_discrete, 's', 6)}, "
             f"$\\|h_{{d,\\rho}}\\|_{{1}}$ = {number_text(res1.gain_discrete_rho, 4)}; $\\rho$ is "
             f"the one-step Euler residual of the measured state)."),
        Text(f"**Where the formula is a valid bound.** For the continuous observer: "
             f"$\\alpha_{{1}}^{{2}} \\geq 4 \\alpha_{{2}}$; for the observer as "
             f"implemented: $\\alpha_{{1}}^{{2}} \\geq 4 \\alpha_{{2}}$ and "
             f"$dt\\,\\alpha_{{1}}/\\varepsilon_{{1}} \\leq 2$. The paper's gains have "
             f"$\\zeta$ = "
             f"{number_text(v['zeta'], 4)} and $dt \\alpha_{{1}} / \\varepsilon_{{1}}$ = "
             f"{number_text(v['dt_alpha1_over_eps1'], 4)}, so the formula is a valid bound for the "
             f"continuous observer: **{_yes(v['continuous_valid'])}** "
             f"($\\|h\\|_{{1}}$ / DC = {number_text(v['l1_over_dc_continuous'], 6)}); for the "
             f"{1 / dt:g} Hz observer: **{_yes(v['discrete_valid'])}** ($\\|h_{{d,g}}\\|_{{1}}$ / "
             f"DC = {number_text(v['l1_over_dc_discrete'], 6)})."),
    ]
    blocks += [_observer_table(o, res1.dt) for o in res1.observers]
    verdicts = []
    for o in res1.observers:
        vd, e = o.verdicts, o.estimates[1]
        th, im = vd["theorem"], vd["implementation"]
        q = lambda v: fmt_quantity(v, o.unit_error, 4)  # noqa: E731
        name = "load" if o.name == "load" else "compensator"
        verdicts.append(
            f"**$e_{{{e}}}$ ({name} ESO), the theorem: {_verdict(th['holds'])}.** The "
            f"continuous observer's largest error, {q(th['measured'])} at "
            f"{number_text(th['measured_at_s'], 6)} s, against its segment's bound "
            f"{q(th['bound'])} (segment {th['segment'] + 1}; {number_text(th['ratio'], 6)} of "
            f"it). **At {1 / dt:g} Hz: {_verdict(im['holds'])} against the formula**, "
            f"{q(im['measured'])} at {number_text(im['measured_at_s'], 6)} s against "
            f"{q(im['bound'])} (segment {im['segment'] + 1}; {number_text(im['ratio'], 4)}×); "
            f"against its rigorous bound {q(im['rigorous_bound'])}: "
            f"**{_verdict(im['holds_rigorous'])}**. That error splits (largest over the "
            f"window) into a zero-input part {q(o.measured_parts['zero_input'])}, a part "
            f"driven by $g$ of {q(o.measured_parts['g'])} and a part driven by $\\rho$ of "
            f"{q(o.measured_parts['rho'])}.")
        if o.held_input:
            hi = o.held_input
            verdicts[-1] += (f" Of $g_{{d}}$, the largest jump per sample is "
                             f"{q(hi['sample_jump_max'])}, the slope inside a sample up to "
                             f"{fmt_quantity(hi['M_intra_sample'], o.unit_g, 4)}.")
    verdicts.append(
        f"**The margin of $\\varepsilon_{{1}}$ over the Euler observer's stability limit** "
        f"(a finding of its own): sampled every {fmt_quantity(dt, 's')}, the forward-Euler "
        f"observer is unstable for $\\varepsilon_{{1}}$ below "
        f"{fmt_quantity(eu['eps1_stable_min_s'], 's', 4)}; the paper's "
        f"{fmt_quantity(eu['eps1_s'], 's')} is **{number_text(eu['stability_margin'], 3)}×** "
        f"that limit (spectral radius {number_text(eu['spectral_radius'], 4)}), and "
        f"Theorem 1's formula is a bound of that observer only above "
        f"{fmt_quantity(eu['eps1_sign_min_s'], 's')} "
        f"({number_text(eu['sign_margin'], 3)}× ours). An observer "
        f"{number_text(100 * (1 - 1 / eu['stability_margin']), 2)} % faster (smaller "
        f"$\\varepsilon_{{1}}$) would not run.")
    blocks.append(Items(verdicts))
    ex = [[j["what"], j["t_jump_s"], j["end_s"], "load" if o.name == "load" else
           "compensator", j["jump_in_truth"],
           j["sup_g_excluded"], j["peak_error_excluded"], j["peak_error_excluded_at_s"],
           j.get("peak_error_excluded_continuous")]
          for o in res1.observers for j in o.excluded]
    if ex:
        blocks.append(Table(
            "theorem1_excluded", "The event windows excluded from Theorem 1 (and Figure 6, "
            "Theorem 2): the jump of the true disturbance there, its largest rate $|g|$ and "
            "the largest errors of both observers inside (N/kg and N/(kg s) for the load ESO, "
            "N/s and N/s² for the compensator ESO).",
            [Column("event"), Column("from", "s", 5), Column("to", "s", 5),
             Column("observer"), Column("jump of $x$", "", 4), Column(r"$\sup|g|$", "", 3),
             Column(f"peak $|e|$ {1 / dt:g} Hz", "", 4), Column("at", "s", 6),
             Column("peak $|e|$ continuous", "", 4)], ex))
    blocks.append(Figure(svg_stem(theorem_figures.plot_theorem1(res1, ctx.results,
                                                                 "theorem1_errors")),
                         f"Theorem 1, {run.controller}: $|e|$ of the {1 / dt:g} Hz observers "
                         f"(black) and of the continuous ones (largest inside each sample, "
                         f"purple) against each segment's bounds; grey: observer transient, "
                         f"red: the excluded event windows."))
    # ------------------------------------------------------------ gain study
    ran = [p for p in study.points if p["ran"]]
    good = [p for p in ran if p["loop_ok"]]
    n_unstable = sum(1 for p in study.points if not p["discrete_stable"])
    n_error = sum(1 for p in study.points if "error" in p)

    def n_above(pts, key):
        return sum(1 for p in pts if any(p[k][key] > 1 for k in ("load", "comp")))

    blocks += [
        Text(f"**Gain study.** {len(study.points)} observer gain sets around the paper's: "
             f"{len(ran)} simulated, {n_unstable} not (unstable {1 / dt:g} Hz Euler "
             f"observer), "
             f"{n_error} diverged; {len(good)} of the runs keep the closed loop on track "
             f"(largest $|z_{{1}}|$ at most "
             f"{fmt_quantity(theorem1_gains.Z1_LIMIT_M, 'm')}, ours). "
             f"Continuous observer above Theorem 1's formula (either ESO): "
             f"{n_above(ran, 'ratio_continuous')} of the {len(ran)} runs "
             f"({n_above(good, 'ratio_continuous')} of the {len(good)} with the loop on track); "
             f"{1 / dt:g} Hz observer above it: "
             f"{n_above(ran, 'ratio_theorem1')} of the {len(ran)} runs "
             f"({n_above(good, 'ratio_theorem1')} of the {len(good)} with the loop on track); "
             f"above the discrete bound: {n_above(ran, 'ratio_discrete')} of {len(ran)} "
             f"({n_above(good, 'ratio_discrete')} of {len(good)})."),
        _gain_study_table(study),
        Figure(svg_stem(theorem_figures.plot_gain_study(study, ctx.results, dt,
                                              stem="theorem1_gain_study_map")),
               "Where Theorem 1's formula is a bound (left column: analytic verdict over "
               "$\\alpha_{1}$, $\\alpha_{2}$, one row per $\\varepsilon_{1}$, with the "
               "discrete ratio $\\|h_{d}\\|_{1}$ / DC as contours) and the measured / "
               "Theorem 1 bound ratios of the gain study (load ESO, compensator ESO; the "
               "numbers beside the points; the colour scale spans the runs that stayed on "
               "track, and a run off track, ringed red, takes its top colour with its number "
               "printed)."),
    ]
    # ------------------------------------------------------------ Theorem 2
    alt, rs, wp = d2["z3_over_mL"], d2["restart_after_jump"], d2["well_posed"]
    w, wm = wp["as_printed"], wp["z3_over_mL"]
    gb = run.gains
    mL = ctx.cfg.controller_model.m_L

    def needed(scale, x):
        """The force channel's residual [N/s] below which eps_eff <= eps (eq. 19 as printed)."""
        room = max(x["eps"] - x["eps_eff_load_channel"], 0.0)
        return (room / (scale ** 2 * gb.eps3)) ** 0.5

    t2 = [
        Text("**Theorem 2** claims that the Lyapunov function "
             "$V_{3} = (z_{1}^{2} + z_{2}^{2} + z_{3}^{2}) / 2$ of the backstepping design stays "
             "below the envelope"),
        Equation(r"V_{3}(t) \leq e^{-2 \lambda t} V_{3}(0) + \frac{\varepsilon}{2 \lambda}"
                 r"\left(1 - e^{-2 \lambda t}\right), \quad \lambda = \min\{k_{1}, B_{m} / "
                 r"m_{L} + k_{2}, k_{3}\}, \quad \varepsilon = \varepsilon_{2} + "
                 r"\varepsilon_{3}", "theorem2", "paper eq. (19)"),
        Text(f"For {res2.controller}: $\\lambda$ = {number_text(res2.lam)} 1/s; in the mixed "
             f"SI values of $V_{{3}}$ (no single unit, see below) $\\varepsilon$ = "
             f"{number_text(res2.eps)}, $V_{{3}}(0)$ = {number_text(res2.V3_0, 3)}, final bound "
             f"$\\varepsilon / (2 \\lambda)$ = {number_text(d2['final_bound_eps_over_2lambda'], 4)}. "
             f"The paper gives no units; $z_{{1}}$ is in m, $z_{{2}}$ in m/s and $z_{{3}}$ a "
             f"force in N, so $V_{{3}}$ adds m², m²/s² and N², and $z_{{3}}$ enters "
             f"$\\dot z_{{2}}$ as $z_{{3}}/m_{{L}}$ (m/s²). **As printed, with $z_{{3}}$ in N:** "
             f"the envelope **{'holds' if res2.holds else 'does not hold'}**; outside the event "
             f"windows $V_{{3}}$ is above it at "
             f"{percent_text(nan_for_none(d2['violated_fraction_outside_events']))} of the "
             f"samples (excesses in the SI values of $V_{{3}}$, whose terms mix units: "
             f"max excess {number_text(nan_for_none(d2['max_violation_outside_events']), 4)}; "
             f"{percent_text(d2['violated_fraction'])} of all samples, the largest excess "
             f"{number_text(res2.max_violation, 4)} at {number_text(d2['max_violation_at_s'], 5)} s, "
             f"where $z_{{3}}^{{2}}/2$ makes "
             f"{percent_text(d2['share_of_V3_at_max_violation']['z3'], 4)} of $V_{{3}}$). "
             f"**With $z_{{3}}/m_{{L}}$:** "
             f"{percent_text(nan_for_none(alt['violated_fraction_outside_events']))} outside the "
             f"windows ({percent_text(alt['violated_fraction'])} of all samples, at the events). "
             f"The largest $|z_{{1}}|$ is {fmt_quantity(d2['max_abs']['z1_m'], 'm')}, "
             f"$|z_{{2}}|$ {fmt_quantity(d2['max_abs']['z2_m_s'], 'm/s')} and $|z_{{3}}|$ "
             f"{fmt_quantity(d2['max_abs']['z3_N'], 'N', 4)}."),
        Text(f"**What the robust terms guarantee.** Completing the square, "
             f"$-z^{{2}}/(4\\varepsilon) + z\\Delta \\leq \\varepsilon \\Delta^{{2}}$ for every "
             f"$z$ (equality at $z = 2\\varepsilon\\Delta$): the term $-z_{{3}}/(4\\varepsilon_{{3}}"
             f")$ of eq. (17) bounds its channel's share of $\\dot V_{{3}}$ by "
             f"$\\varepsilon_{{3}}\\Delta_{{3}}^{{2}}$, and $-z_{{2}}/(4\\varepsilon_{{2}})$ of eq. "
             f"(14) by $\\varepsilon_{{2}} m_{{L}} \\Delta_{{2}}^{{2}}$, not by "
             f"$\\varepsilon_{{3}}$ and $\\varepsilon_{{2}}$ as eq. (18) states, which holds only "
             f"where $|\\Delta| \\leq 1$ in the channel's unit. Dimensionally the robust terms "
             f"make $\\varepsilon_{{2}}$ s/kg and $\\varepsilon_{{3}}$ s, eq. (18) makes them "
             f"N m/s and N²/s: the printed envelope is not well posed. Measured on the run "
             f"(outside the event windows): "
             f"$\\sup|\\Delta_{{2}}|$ = {fmt_quantity(w['sup_D2'], 'm/s^2', 4)} at "
             f"{number_text(w['sup_D2_at_s'], 5)} s, $\\sup|\\Delta_{{3}}|$ = "
             f"{number_text(w['sup_D3'], 4)} N/s at {number_text(w['sup_D3_at_s'], 5)} s, so "
             f"$\\varepsilon_{{eff}}$ = $\\varepsilon_{{2}} m_{{L}} \\Delta_{{2}}^{{2}} + "
             f"\\varepsilon_{{3}} \\Delta_{{3}}^{{2}}$ = {number_text(w['eps_eff'], 4)} with "
             f"$z_{{3}}$ in N ({number_text(w['eps_eff_over_eps'], 4)}× the printed "
             f"$\\varepsilon$) and {number_text(wm['eps_eff'], 4)} with $z_{{3}}/m_{{L}}$ "
             f"({number_text(wm['eps_eff_over_eps'], 4)}×). **The well-posed form** (eq. (19) "
             f"with $\\varepsilon_{{eff}}$, restarted after each event window with $V_{{3}}$ "
             f"there, the cross terms dropped as the paper's proof drops them): "
             f"**{'holds' if w['holds'] else 'fails'}** with $z_{{3}}$ in N "
             f"({percent_text(w['violated_fraction_outside_events'])} of the samples above) and "
             f"**{'holds' if wm['holds'] else 'fails'}** with $z_{{3}}/m_{{L}}$ "
             f"({percent_text(wm['violated_fraction_outside_events'])}). For the printed "
             f"envelope to hold as a guarantee, the force channel's residual would have to stay "
             f"below {number_text(needed(1.0, w), 3)} N/s with $z_{{3}}$ in N, or "
             f"{number_text(needed(1.0 / mL, wm), 3)} N/s with $z_{{3}}/m_{{L}}$; the run's "
             f"reaches {number_text(w['sup_D3'], 4)} N/s."),
    ]
    if rs:
        t2.append(Text(f"Restarted at {number_text(rs['t_s'], 5)} s after the load jump (with "
                       f"$V_{{3}}$ there, {number_text(rs['V3_at_restart'], 4)}, as $V_{{3}}(0)$), "
                       f"the printed envelope with $z_{{3}}$ in N: "
                       f"**{'holds' if rs['holds'] else 'does not hold'}**, max violation "
                       f"{number_text(rs['max_violation'], 4)}, violated "
                       f"{percent_text(rs['violated_fraction'])}."))
    t2.append(Figure(svg_stem(theorem_figures.plot_theorem2(res2, ctx.results, "theorem2_lyapunov")),
                     f"Theorem 2, {res2.controller}: $V_{{3}}$ (SI values), its components and "
                     f"the envelope of eq. (19); dotted: $V_{{3}}$ with $z_{{3}} / m_{{L}}$; "
                     f"shaded: the event windows."))
    return blocks + t2
