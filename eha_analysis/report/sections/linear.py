"""Section 'linear': transfer functions, Bode plots, loop margins (Bode and Nyquist diagrams of
the loops, C5 beside the paper's four) and the hydraulic mode along the stroke.

The calls of ``eha-analysis linearize`` and ``margins`` (:mod:`eha_analysis.analysis.linear`);
formulas printed by ``sympy.latex`` from the library's expressions, every number from a
result object.
"""

from __future__ import annotations

import dataclasses
import math

from eha_analysis.analysis import claims, linear, margins
from eha_analysis.analysis import observer_study as studies_observer
from eha_analysis.figures import linear as linear_figures
from eha_analysis.report import equations
from eha_analysis.report.blocks import (
    Column,
    Equation,
    Figure,
    Table,
    Text,
    fmt_number,
)
from eha_analysis.infra.units import fmt_quantity
from eha_analysis.report.context import section
from eha_analysis.report.sections.common import (
    EPS_VALUES,
    complex_list,
    complex_text,
    number_or_none,
    range_text,
)
from eha_analysis.simulation.controllers import paper_gains
from eha_analysis.simulation.observers import ESOGains


@section("linear", "Linear analysis: transfer functions, Bode, margins, natural frequency "
                   "versus stroke")
def build_linear(ctx):

    import numpy as np

    cfg, plant = ctx.cfg, ctx.cfg.plant
    mid = plant.stroke / 2.0
    cf = linear.closed_form()
    tex = equations.latex
    vol = linear.volume_subs()
    blocks = [
        Text("Small-signal models at rest ($x_{2} = 0$, $w = 0$), from the symbolic Jacobians "
             "of the one model definition. The **control model** is paper eq. (6) in "
             "$(x_{1}, x_{2}, x_{3})$ with inputs $(w, F, \\gamma)$ and the leakage left out; "
             "its $w \\to x_{1}$ transfer function has the closed form below (derived and "
             "printed from the same symbolic model). The **full plant** is the "
             "5-state simulation model with the valve branch of the motion direction "
             "(extend: rod side tied, retract: head side tied), the compensator and the "
             "leakage."),
        Equation(r"\frac{X_{1}(s)}{W(s)} = " + tex(cf.tf_w_x1), "lin-tf-w-x1",
                 "eq. (6) linearized"),
        Equation(r"V_{1} = " + tex(vol[linear.V1_SYM]) + r",\qquad V_{2} = "
                 + tex(vol[linear.V2_SYM]), "lin-volumes", "chamber volumes"),
        Equation(r"K_{h} = " + tex(cf.stiffness), "lin-stiffness", "hydraulic stiffness"),
        Equation(r"\omega_{h} = " + tex(cf.natural_frequency), "lin-omega-h",
                 "natural frequency"),
        Equation(r"\zeta_{h} = " + tex(cf.damping), "lin-zeta-h", "damping ratio"),
    ]

    # --- one operating point at mid-stroke, both models (the `linearize --json` objects)
    reports = {m: linear.linearization_summary(cfg, mid, "extend", m, 0.0)[1] for m in linear.MODELS}
    cfv = cf.evaluate(plant, mid)
    ctx.save_json("linear_tf_mid", {"position_m": mid, "direction": "extend", "force_N": 0.0,
                                    "closed_form_at_position": cfv, "models": reports,
                                    "closed_form_latex": cf.latex()})
    c, f = reports["control"], reports["full"]

    def row(name, unit, key, fn=number_or_none):
        return [name, unit, fn(c[key]), fn(f[key])]

    rows = [
        ["number of poles", "", len(c["poles"]), len(f["poles"])],
        ["number of zeros", "", len(c["zeros"]), len(f["zeros"])],
        ["poles", "rad/s", complex_list(c["poles"]), complex_list(f["poles"])],
        ["zeros", "rad/s", complex_list(c["zeros"]), complex_list(f["zeros"])],
        row("gain $k$", "", "gain"),
        ["velocity gain $\\lim s G(s)$", "mm/rad", 1e3 * c["velocity_gain_m_rad"],
         1e3 * f["velocity_gain_m_rad"]],
        row("$\\omega_{h}$ (lowest complex pole pair)", "rad/s", "natural_frequency_rad_s"),
        row("$\\zeta_{h}$", "", "damping"),
        ["the plant's valve at the point", "", "–", VALVE_RULE[f["valve_rule"]]],
    ]
    rel = abs(cfv["natural_frequency"] / c["natural_frequency_rad_s"] - 1.0)
    blocks += [
        Text(f"At mid-stroke, $x_{{1}}$ = {fmt_quantity(mid, 'm')}, extend branch, no load, "
             f"the closed forms give $K_{{h}}$ = {fmt_number(cfv['stiffness'], 5)} N/m, "
             f"$\\omega_{{h}}$ = {fmt_number(cfv['natural_frequency'], 5)} rad/s and "
             f"$\\zeta_{{h}}$ = {fmt_number(cfv['damping'], 4)} (relative difference of "
             f"$\\omega_{{h}}$ to the numeric eigenvalues: {fmt_number(rel, 2)}). At zero "
             f"load both chamber pressures are equal, so this point lies on the valve's "
             f"switching surface; the full plant's extend branch is there a one-sided "
             f"linearization."),
        Table("linear_tf_mid", f"The $w \\to x_{{1}}$ transfer function at "
              f"$x_{{1}}$ = {fmt_quantity(mid, 'm')} (extend, no load): control model (eq. 6) "
              f"and full plant. $G(s) = k \\prod (s - z_{{i}}) / \\prod (s - p_{{i}})$, "
              f"output in m per input in rad/s (SI, as the gain $k$).",
              [Column("quantity"), Column("unit"), Column("control model", "", 5),
               Column("full plant", "", 5)], rows,
              note=f"Poles and zeros below {fmt_number(linear.SLOW_MODE_RAD_S, 2)} rad/s are the "
                   f"leakage's pressure-level mode and the integrator, at the level of the "
                   f"arithmetic's rounding; they count as at the origin for the velocity gain."),
    ]

    # --- natural frequency and damping along the stroke (both models, both directions)
    st = linear.stroke_study(plant, np.linspace(0.0, plant.stroke, 31), force=0.0)
    ctx.save_json("linear_stroke", {"force_N": 0.0, "rows": st.rows})
    keys = [(m, d) for m in linear.MODELS for d in linear.DIRECTIONS]
    series = {(m, d, k): st.series(m, d, k) for m, d in keys
              for k in ("natural_frequency_rad_s", "damping")}
    table = []
    for i, x in enumerate(st.positions):
        if i % 5:
            continue
        r = [float(x)]
        for m, d in keys:
            r += [float(series[(m, d, "natural_frequency_rad_s")][i]),
                  float(series[(m, d, "damping")][i])]
        table.append(r)
    cols = [Column("$x_{1}$", "m", 3)]  # shown in mm
    for m, d in keys:
        label = "control" if m == "control" else "full"
        cols += [Column(f"$\\omega_{{h}}$ {label}, {d}", "rad/s", 4),
                 Column(f"$\\zeta_{{h}}$ {label}, {d}", "", 3)]
    same = max(float(np.max(np.abs(series[("control", "extend", k)]
                                   - series[("control", "retract", k)])))
               for k in ("natural_frequency_rad_s", "damping"))
    wn_f = {d: series[("full", d, "natural_frequency_rad_s")] for d in linear.DIRECTIONS}
    z_f = {d: series[("full", d, "damping")] for d in linear.DIRECTIONS}
    wn_c = series[("control", "extend", "natural_frequency_rad_s")]
    z_c = series[("control", "extend", "damping")]
    softer = all(bool(np.all(wn_f[d] < wn_c)) for d in linear.DIRECTIONS)
    damped = all(bool(np.all(z_f[d] > z_c)) for d in linear.DIRECTIONS)
    verdict = (f"{'a lower' if softer else 'not everywhere a lower'} natural frequency and "
               f"{'more' if damped else 'not everywhere more'} damping than the control "
               f"model at the same position")
    blocks += [
        Text(f"Along the stroke (no load): the control model's $\\omega_{{h}}$ ranges over "
             f"{fmt_number(np.nanmin(wn_c), 4)}-{fmt_number(np.nanmax(wn_c), 4)} rad/s "
             f"($\\zeta_{{h}}$ {fmt_number(np.nanmin(z_c), 3)}-{fmt_number(np.nanmax(z_c), 3)}) "
             f"and does not depend on the direction (largest difference between the two "
             f"columns: {fmt_number(same, 2)}; $\\gamma$ is an input of eq. (6)). The full "
             f"plant (compensator, leakage, valve branch) has {verdict}: "
             f"$\\omega_{{h}}$ = {fmt_number(np.nanmin(wn_f['extend']), 4)}-"
             f"{fmt_number(np.nanmax(wn_f['extend']), 4)} rad/s extending, "
             f"{fmt_number(np.nanmin(wn_f['retract']), 4)}-"
             f"{fmt_number(np.nanmax(wn_f['retract']), 4)} rad/s retracting."),
        Table("linear_stroke", "Hydraulic natural frequency and damping of $w \\to x_{1}$ "
              "versus position, control model and full plant, both directions (no load; "
              "every 5th point of the figure's grid).", cols, table),
        Figure(ctx.save_figure(linear_figures.plot_stroke(st), "linear_hydraulic_mode"),
               "Hydraulic natural frequency and damping along the stroke: control model "
               "(solid) and full plant (dashed), extend and retract (circles; the control "
               "model's two directions coincide)."),
    ]

    # --- Bode family across the stroke (as `linearize --out`)
    positions = np.linspace(0.0, plant.stroke, 7)[1:-1]
    curves = [linear.bode_curve(plant, float(x), m, "extend", 0.0)
              for m in linear.MODELS for x in positions]
    ctx.save_json("linear_bode", [{"model": cv.model, "position_m": cv.position,
                                   "direction": cv.direction, "omega_rad_s": cv.omega,
                                   "magnitude_m_s_rad": cv.magnitude, "phase_deg": cv.phase_deg,
                                   "natural_frequency_rad_s": cv.natural_frequency_rad_s,
                                   "damping": cv.damping} for cv in curves])
    fig = linear_figures.plot_bode_family(
        curves, r"$w \to x_1$ along the stroke (extend branch, no load)")
    blocks.append(Figure(ctx.save_figure(fig, "linear_bode_stroke"),
                         f"Bode diagram of the plant, $w \\to x_{{1}}$, at "
                         f"{', '.join(f'{1e3 * x:g}' for x in positions)} mm: control model "
                         f"(solid) and full plant (dashed), extend branch, no load."))

    # --- loop margins of the sampled-data loop as implemented
    ls = ctx.loops()
    ctx.conclude(claims.verdict_of(claims.loop_claims(ls)))
    # C5 beside them (linearized in the linear zone of fal; not part of the paper's claim)
    c5 = ctx.cached("loops_c5", lambda: margins.loop_study(
        cfg, ("C5",), tuple(sorted({r.position for r in ls.results})), progress=ctx.bars()))
    every = margins.LoopStudy(ls.results + c5.results)
    nyq = math.pi / cfg.simulation.dt
    lrows = every.rows
    for r, res in zip(lrows, every.results):
        r["L_at_nyquist_abs"] = float(abs(np.squeeze(res.L(-1.0))))
        r["closed_loop_poles"] = res.closed_loop_poles
    obs = paper_gains("C1-high").observer
    eso = studies_observer.observer_poles(obs.alpha1, obs.alpha2, obs.eps1, cfg.simulation.dt)
    z_neg = min(eso.discrete_poles, key=lambda v: complex(v).real)
    # counter-check of the reading below: C1-high with a larger eps1, whose implemented ESO
    # has no pole near z = -1
    eps_chk = EPS_VALUES[2]
    g_chk = dataclasses.replace(paper_gains("C1-high"),
                                observer=ESOGains(obs.alpha1, obs.alpha2, eps_chk))
    chk = margins.loop_analysis(cfg, "C1-high", mid, gains=g_chk)
    eso_chk = studies_observer.observer_poles(obs.alpha1, obs.alpha2, eps_chk,
                                              cfg.simulation.dt)
    chk_row = {**chk.to_dict(), "eps1_s": eps_chk,
               "L_at_nyquist_abs": float(abs(np.squeeze(chk.L(-1.0)))),
               "eso_discrete_poles": eso_chk.discrete_poles}
    ctx.save_json("linear_margins", {"force_N": ls.results[0].force, "nyquist_rad_s": nyq,
                                     "eso_discrete_poles": eso.discrete_poles, "rows": lrows,
                                     "check_larger_eps1": chk_row})
    mt = []
    for r in lrows:
        mt.append([r["controller"], r["position_m"], r["gain_margin"], r["gain_margin_dB"],
                   r["phase_margin_deg"], r["gain_crossover_rad_s"], len(r["crossovers"]),
                   sum(1 for _, p in r["crossovers"] if p < 0),
                   r["delay_margin_s"] if math.isfinite(r["delay_margin_s"]) else None,
                   r["Ms"], r["L_at_nyquist_abs"], 1.0 - r["max_closed_loop_pole_magnitude"],
                   _slowest_s(r["max_closed_loop_pole_magnitude"], cfg.simulation.dt),
                   r["stable"]])
    force = ls.results[0].force
    worst = {}
    for res in every.results:
        if res.controller not in worst or res.delay_margin_s < worst[res.controller].delay_margin_s:
            worst[res.controller] = res
    least = min(worst.values(), key=lambda r: r.delay_margin_s)
    blocks += [
        Text(f"Loop margins of the sampled-data loop **as implemented**: the full plant "
             f"discretized with a zero-order hold at $\\Delta t$ = "
             f"{fmt_quantity(cfg.simulation.dt, 's')}, the forward-Euler ESOs and the control "
             f"law linearized at rest holding {force:g} N, the loop broken at the plant input "
             f"$w$. The margins are computed on the exact frequency response between "
             f"{fmt_number(margins.MARGIN_OMEGA_MIN, 2)} rad/s and Nyquist "
             f"($\\pi/\\Delta t$ = {fmt_number(nyq, 4)} rad/s); PM is that of the crossover "
             f"of smallest magnitude, with its sign; the delay margin is the smallest extra input "
             f"delay that destabilizes, over all crossovers. C5 is linearized in the linear "
             f"zone of fal, where a rest point's errors lie; it is not part of the paper's "
             f"stability claim (the findings count the other four)."),
        Table("linear_margins", "Loop margins at the plant input (GM: smallest destabilizing "
              "gain increase, – where none; crossovers: gain crossovers in the band). The "
              "closed loop's distance from the unit circle, $1 - \\max|z|$, and the time "
              "constant of its slowest mode, $-\\Delta t/\\ln\\max|z|$, show how stable "
              "the slowest mode is.",
              [Column("controller"), Column("$x_{1}$", "m", 3), Column("GM", "", 3),
               Column("GM", "dB", 3), Column("PM", "°", 3), Column("$\\omega_{c}$", "rad/s", 4),
               Column("crossovers"), Column("negative-PM crossovers"),
               Column("delay margin", "s", 3, per_cell=True), Column("$M_{s}$", "", 3),
               Column("$|L|$ at Nyquist", "", 3),
               Column("$1 - \\max|z|$ closed loop", "", 3),
               Column("slowest mode's time constant", "s", 3),
               Column("stable")], mt),
        Figure(ctx.save_figure(linear_figures.plot_loop_margins(list(worst.values())),
                               "linear_loop_bode"),
               "Bode diagram of the loop gain $L$ of each controller at the position of its "
               "smallest delay margin, with the margins marked: each gain crossover dotted, "
               "its phase margin a bar from $-180$°, each gain margin a bar from 0 dB; the "
               "title of each row states the margins."),
        Figure(ctx.save_figure(linear_figures.plot_nyquist(least), "linear_nyquist"),
               f"Nyquist diagram of the loop with the smallest delay margin, {least.controller} "
               f"at $x_{{1}}$ = {fmt_quantity(least.position, 'm')}: $L$ over the band and "
               f"its mirror image, the unit circle and the critical point $-1$ (right: near "
               f"$-1$)."),
    ]
    blocks += _margin_remarks(lrows, eso, z_neg, nyq, cfg.simulation.dt)
    w_top = max(w for w, _ in chk_row["crossovers"]) if chk_row["crossovers"] else math.nan
    n_neg = sum(1 for _, pm in chk_row["crossovers"] if pm < 0)
    blocks.append(Text(
        f"Counter-check: C1-high at $x_{{1}}$ = {fmt_quantity(mid, 'm')} with "
        f"$\\varepsilon_{{1}}$ = {fmt_quantity(eps_chk, 's')} instead of "
        f"{fmt_quantity(obs.eps1, 's')} (implemented ESO poles "
        f"$z$ = {complex_list(eso_chk.discrete_poles, 3)}): $|L(z = -1)|$ = "
        f"{fmt_number(chk_row['L_at_nyquist_abs'], 3)}, highest crossover "
        f"{fmt_number(w_top, 4)} rad/s, PM "
        f"{fmt_number(chk.phase_margin_deg, 3)}° at {fmt_number(chk.gain_crossover_rad_s, 4)} "
        f"rad/s ({n_neg} of {len(chk_row['crossovers'])} crossovers beyond $-180$°), delay "
        f"margin {fmt_number(1e3 * chk.delay_margin_s, 3)} ms, "
        f"{'stable' if chk.stable else 'not stable'}."))
    return blocks


#: How the report states whether the plant's own valve picks the linearized branch.
VALVE_RULE = {"agrees": "the plant's valve picks the linearized branch",
              "boundary": "the point lies on the valve's switching surface",
              "disagrees": "the plant's valve picks the other branch"}


def _margin_remarks(rows, eso, z_neg, nyq, dt):
    """The reading of the margin table; every number and every claim checked on the rows."""
    out = []
    c1 = [r for r in rows if r["controller"].startswith("C1")]
    neg = [r for r in c1 if r["phase_margin_deg"] < 0]
    if neg:
        wc = [r["gain_crossover_rad_s"] for r in neg]
        pm = [r["phase_margin_deg"] for r in neg]
        lny = min(r["L_at_nyquist_abs"] for r in neg)
        last = all(r["gain_crossover_rad_s"] == max(w for w, _ in r["crossovers"]) for r in neg)
        near = min(wc) >= 0.5 * nyq and lny > 1.0
        zs_s = complex_text(eso.discrete_poles_as_s[list(eso.discrete_poles).index(z_neg)], 4)
        stable = all(r["stable"] for r in c1)
        dm_row = min(c1, key=lambda r: r["delay_margin_s"])
        dm = dm_row["delay_margin_s"]
        text = (f"**Negative phase margins of C1.** The loop has PM "
                f"{range_text(pm, 3)}° for {', '.join(sorted({r['controller'] for r in neg}))}, "
                f"at crossovers of {range_text(wc)} rad/s")
        if near:
            text += (f"{', the last crossovers' if last else ''}, close to the Nyquist frequency "
                     f"{fmt_number(nyq, 4)} rad/s. The forward-Euler ESO at the paper's gains has "
                     f"a discrete error pole at $z = {complex_text(z_neg, 4)}$ (continuous equivalent "
                     f"$\\ln z / \\Delta t$ = {zs_s} rad/s, i.e. at the Nyquist frequency), "
                     f"and $|L|$ rises above 1 again near Nyquist ($|L(z = -1)| \\geq$ "
                     f"{fmt_number(lny, 3)}), so that crossover lies beyond $-180$°.")
        else:
            text += (f" (Nyquist: {fmt_number(nyq, 4)} rad/s; $|L(z = -1)| \\geq$ "
                     f"{fmt_number(lny, 3)}).")
        text += (f" The column of negative-PM crossovers shows how many of the crossings pass "
                 f"beyond $-180$°. A negative PM is not instability here: the closed-loop "
                 f"poles are {'all' if stable else 'not all'} inside the unit circle (column "
                 f"$1 - \\max|z|$). The robust number is the delay margin, the smallest over "
                 f"all crossovers: {fmt_number(1e3 * dm, 3)} ms for {dm_row['controller']} "
                 f"at $x_{{1}}$ = {fmt_quantity(dm_row['position_m'], 'm')}, "
                 f"{'less' if dm < dt else 'more'} than one sample ($\\Delta t$ = "
                 f"{fmt_quantity(dt, 's')}).")
        out.append(Text(text))
    other = [r for r in rows if not r["controller"].startswith("C1") and r["phase_margin_deg"] < 0]
    if other:
        names = sorted({r["controller"] for r in other})
        far = max(r["gain_crossover_rad_s"] for r in other) < 0.5 * nyq
        verdict = ("these loops are stable as well" if all(r["stable"] for r in other)
                   else "not all of these loops are stable")
        out.append(Text(
            f"{', '.join(names)} {'also shows' if len(names) == 1 else 'also show'} a negative "
            f"PM, at crossovers of "
            f"{range_text([r['gain_crossover_rad_s'] for r in other])} rad/s"
            f"{', far below Nyquist' if far else ''} ($|L(z = -1)| \\leq$ "
            f"{fmt_number(max(r['L_at_nyquist_abs'] for r in other), 3)}), where $L$ crosses "
            f"the unit circle beyond $-180$°; "
            f"{verdict}, with delay margins of at least "
            f"{fmt_number(1e3 * min(r['delay_margin_s'] for r in other), 3)} ms."))
    return out


def _slowest_s(zmax: float, dt: float):
    """The time constant [s] of a discrete pole of magnitude ``zmax`` < 1 at sample time
    ``dt``: ``-dt / ln zmax`` (None for a pole on or outside the unit circle)."""
    return -dt / math.log(zmax) if 0.0 < zmax < 1.0 else None
