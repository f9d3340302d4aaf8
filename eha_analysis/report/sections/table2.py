"""Section 'table2': Table 2 beside the paper's, with a verdict per cell, on the paper and the calibrated preset.
"""

from __future__ import annotations

import re


import numpy as np

from eha_analysis.analysis import claims
from eha_analysis.analysis import table2 as comparison
from eha_analysis.core.params import load_config, preset_names, preset_path
from eha_analysis.infra.files import write_text
from eha_analysis.infra.units import fmt, fmt_quantity
from eha_analysis.figures.paper import tracking_comparison
from eha_analysis.report.blocks import (
    Column,
    Figure,
    Items,
    Table,
    Text,
    fmt_number,
)
from eha_analysis.report.context import section
from eha_analysis.report.sections.common import quick_note
from eha_analysis.simulation.results import gains_to_dict


#: How each gain prints in the report: field -> (LaTeX symbol, SI unit or "").
GAIN_SYMBOLS = {"k1": ("k_{1}", ""), "k2": ("k_{2}", ""), "k3": ("k_{3}", ""),
                "eps2": (r"\varepsilon_{2}", ""), "eps3": (r"\varepsilon_{3}", ""),
                "alpha1": (r"\alpha_{1}", ""), "alpha2": (r"\alpha_{2}", ""),
                "eps1": (r"\varepsilon_{1}", "s"), "kP": ("k_{P}", ""), "ki": ("k_{i}", ""),
                "kd": ("k_{d}", ""), "r": ("r", ""), "h0": ("h_{0}", "s"),
                "delta": (r"\delta", "m"), "omega_o": (r"\omega_{o}", "rad/s"),
                "omega_c": (r"\omega_{c}", "rad/s")}
#: The switches of the backstepping law in words: field -> (when on, when off).
GAIN_SWITCHES = {"use_observers": ("both ESOs compensated", "no observer compensation"),
                 "robust": ("robust terms", "no robust terms")}


def gains_text(gains) -> str:
    """A controller's gains as the report writes them: symbols, values in display units, the
    law's switches in words (:data:`GAIN_SYMBOLS`, :data:`GAIN_SWITCHES`)."""
    d = gains_to_dict(gains)
    parts = []

    def add(k, v):
        if k in GAIN_SWITCHES:
            parts.append(GAIN_SWITCHES[k][0 if v else 1])
        elif k in GAIN_SYMBOLS:
            sym, unit = GAIN_SYMBOLS[k]
            value = fmt_quantity(v, unit) if unit else fmt(v, 4, trim=True)
            parts.append(f"${sym}$ = {value}")
        elif isinstance(v, (int, float)) and not isinstance(v, bool):
            parts.append(f"{k.replace('_', ' ')} = {fmt(v, 4, trim=True)}")

    for k, v in d.items():
        if k == "type":
            continue
        if isinstance(v, dict):
            for a, b in v.items():
                add(a, b)
        else:
            add(k, v)
    return ", ".join(parts)


#: The motor's columns that scale with the pump displacement D_p, which the paper does not
#: give: the motor runs at w = Q / D_p and delivers a torque proportional to D_p.
DP_DEPENDENT = ("peak mech. power", "peak el. power", "RMS torque", "peak torque")


def _energy_blocks(rows, tag: str, title: str, dp_note: str) -> list:
    """The energy columns beside Table 2: energy per cycle, peak powers, motor torques against
    the ratings (:func:`eha_analysis.analysis.table2.energy_columns`); the columns that depend
    on the unknown pump displacement are marked."""
    got = [r for r in rows if r.get("energy")]
    if not got:
        return []
    e0 = got[0]["energy"]
    data = [[r["controller"], r["energy"]["energy_J"], r["energy"]["peak_mechanical_W"],
             r["energy"]["peak_electrical_W"], r["energy"]["torque_rms_Nm"],
             r["energy"]["torque_peak_Nm"], r["energy"]["motor_verdict"]] for r in got]

    def col(name, unit="", digits=3):
        return Column(name + (" †" if name in DP_DEPENDENT else ""), unit, digits)

    cols = [col("controller"), col("net energy per cycle", "J", 4),
            col("peak mech. power", "W"),
            col("peak el. power", "W"), col("RMS torque", "N m"), col("peak torque", "N m"),
            col("motor")]
    worst = max(abs(r["energy"]["relative_residual"]) for r in got)
    return [Table(f"table2_energy{tag}", f"Beside Table 2 ({title}): electrical energy per "
                  f"cycle (the run's move out and back, regeneration on), peak mechanical "
                  f"power at the pump shaft and peak electrical power, RMS and peak motor "
                  f"torque of a typical servo motor (rated "
                  f"{fmt_number(e0['rated_power_W'], 3)} W: {e0['T_cont_Nm']:g} N m "
                  f"continuous at 3000 r/min; peak {e0['T_peak_Nm']:g} N m; pump "
                  f"$\\eta_{{mech}}$ = 0.9). The motor column checks the RMS torque, the peak "
                  f"torque, the peak speed and the motor's peak mechanical power against the short-time "
                  f"limit, peak torque at rated speed "
                  f"({fmt_number(e0['peak_power_limit_W'], 3)} W, ours). Each run's energy "
                  f"balance closes within {fmt(100 * worst, 2)} % of its energy. †: {dp_note}", cols, data)]


def _verdict_table(a, tag: str, title: str) -> Table:
    rows = a.rows
    T = rows[0]["duration_s"] if rows else float("nan")
    table = []
    for r in rows:
        p, q = r["paper"], r["ratio"]
        v = {k: _word(x) for k, x in r["verdict"].items()}
        es = r.get("spread", {}).get("e_s_m", [r["e_s_m"], r["e_s_m"]])
        table.append([r["controller"], r["e_max_m"], p["e_max_m"], q["e_max_m"],
                      v["e_max_m"], r["e_1_mm_s"], p["e_1_as_printed"], q["e_1_m_s"],
                      v["e_1_m_s"], r["e_s_m"],
                      f"{fmt_number(1e3 * es[0], 2)} to {fmt_number(1e3 * es[1], 2)}",
                      p["e_s_m"], q["e_s_m"], v["e_s_m"]])
    cols = [Column("controller"),
            Column(r"$\|e\|_{\max}$", "m", 3), Column("paper", "m", 3), Column("ratio", "", 3),
            Column("verdict"),
            Column(r"$\|e\|_{1}$", "mm s", 3), Column("paper", "mm s", 4),
            Column("ratio", "", 3), Column("verdict"),
            Column(r"$\|e\|_{s}$", "m", 3), Column("spread", "m"),
            Column("paper", "m", 3), Column("ratio", "", 3),
            Column("verdict")]
    return Table(f"table2{tag}", f"Table 2 of the paper beside ours ({title}, {T:g} s runs): "
                 f"largest, integral and final tracking error, with the verdict of each cell; "
                 f"spread: the range of the one-sample $\\|e\\|_{{s}}$ over the "
                 f"perturbations.", cols, table)


def _diagnostics_table(a) -> Table:
    """Each row diagnostic once: the change it makes and the ratios of its whole row. The
    rows of one change follow each other (the change said in the first, "the same change"
    in the next), in the order the changes first appear."""
    groups: dict = {}  # change -> its rows, in the controllers' order
    for n in [r["controller"] for r in a.rows]:
        cell = next((c for c in a.cells if c.controller == n), None)
        for name, q in (cell.row_ratios if cell else {}).items():
            fixed = [comparison.LABEL[k] for k in comparison.KEYS if comparison.within(q[k])]
            change = a.diagnostics[name].change if name in a.diagnostics else name
            fit = [comparison.LABEL[k] for k in comparison.KEYS
                   if name in a.diagnostics and f"{n}.{k}" in a.diagnostics[name].fitted_to]
            groups.setdefault(change, []).append(
                [n, q["e_max_m"], q["e_1_m_s"], q["e_s_m"], ", ".join(fit) if fit else "none",
                 ", ".join(fixed) if fixed else "none"])
    data = [[row[0], change if i == 0 else "the same change", *row[1:]]
            for change, rows in groups.items() for i, row in enumerate(rows)]
    return Table("table2_diagnostics", "The row diagnostics: runs of a whole Table 2 row with "
                 "one change of one assumption, the ratios ours / paper of the row's three "
                 "cells, the cells whose value chose the change (fitted to: for those the "
                 f"change is a lead, not evidence) and the cells it brings within "
                 f"{comparison.FACTOR:g}×.",
                 [Column("row"), Column("the one change"),
                  Column(r"$\|e\|_{\max}$ ratio", "", 3), Column(r"$\|e\|_{1}$ ratio", "", 3),
                  Column(r"$\|e\|_{s}$ ratio", "", 3), Column("fitted to"),
                  Column("cells within")], data)


def _word(verdict: str) -> str:
    """A Table 2 verdict as the report words it: the findings' word for it (the assessment's
    "matches" is "holds"), one word for one verdict everywhere in the report."""
    return claims.table2_word(verdict)


def _evidence_items(a) -> list:
    """The evidence of each cell; a row whose cells share one text (C2's) gets one item."""
    items = []
    for n in [r["controller"] for r in a.rows]:
        cells = [c for c in a.cells if c.controller == n]
        if len({c.verdict for c in cells}) == 1 and cells[0].verdict == "matches":
            items.append(f"**{n}, all three cells: hold.** "
                         + cells[0].evidence.rsplit(" Within", 1)[0]
                         + f" Every cell is within {comparison.FACTOR:g}× of the paper's (the "
                         f"one-sample $\\|e\\|_{{s}}$ over its whole spread).")
            continue
        for c in cells:
            items.append((f"**{c.controller}, {comparison.LABEL[c.metric]}: {_word(c.verdict)}.**",
                          c.evidence))
    return _shared_once(items)


#: A sentence of at least this many words that several cells' evidence shares is said once.
SHARED_WORDS = 10
_SENTENCE = re.compile(r"(?<=[.:])\s+(?=[A-Z$])")


def _shared_once(items) -> list:
    """The evidence items, each a (lead, text) pair or a plain string; a long sentence that
    several items share verbatim is taken out of them and said once, before the list, with
    the cells it applies to (a reader should not read it five times)."""
    where: dict = {}
    for i, it in enumerate(items):
        if isinstance(it, tuple):
            for s in _SENTENCE.split(it[1]):
                if len(re.findall(r"\w+", s)) >= SHARED_WORDS:
                    where.setdefault(s, []).append(i)
    shared = {s: ix for s, ix in where.items() if len(set(ix)) > 1}
    out = []
    for it in items:
        if isinstance(it, tuple):
            lead, text = it
            kept = [s for s in _SENTENCE.split(text) if s not in shared]
            out.append(f"{lead} " + " ".join(kept) if kept else lead)
        else:
            out.append(it)
    blocks = []
    for s, ix in shared.items():
        cells = "; ".join(dict.fromkeys(re.sub(r"\*\*|:[^:]*$", "", items[i][0]).strip()
                                        for i in ix))
        blocks.append(Text(f"**For {cells}:** {s}"))
    return blocks + [Items(out)]


def _ranking_blocks(a, tag: str) -> list:
    order = []
    rank = a.ranking
    rb = rank.get("robust", {})

    def robust(rid):
        x = rb.get(rid)
        if x is None:
            return "–"
        return x["verdict"] + (f" (flipped by {x['flipped_by']})" if x["flipped_by"] else "")

    for key, label in (("e_max_m", r"$\|e\|_{\max}$"), ("e_1_m_s", r"$\|e\|_{1}$"),
                       ("e_s_m", r"$\|e\|_{s}$"), ("e_F_m", "$e_{F}$")):
        o = rank[key]
        order.append([label, " < ".join(o["order"]),
                      " < ".join(rank["paper_order"][key]) if key in rank["paper_order"]
                      else "–", o["C1_high_best"], robust(f"C1_high_best.{key}"),
                      o["C1_low_second"]])
    return [Table(f"ranking{tag}", "Ranking, best to worst, ours and the paper's; whether "
                  "C1-high is best at the nominal run and under the perturbations (a "
                  "one-sample time shift either way, sensor noise with two seeds, each cell "
                  "moved by its spread: holds, fails, or inconclusive with the perturbation "
                  "that flips it).",
                  [Column("metric"), Column("ours"), Column("paper"),
                   Column("C1-high best"), Column("under the perturbations"),
                   Column("C1-low second")], order),
            Text(f"The paper's claim that the PID (C4) has the largest "
                 f"$\\|e\\|_{{\\max}}$: **{robust('C4_worst.e_max_m')}** "
                 f"(nominal: {'yes' if rank['C4_worst_e_max'] else 'no'}).")]


def _x5_text(a):
    x5 = next((d for n, d in a.diagnostics.items() if n.startswith("C1 with ")), None)
    if x5 is None:
        return []
    v = x5.values
    sides = "; ".join(f"{s}: $f$ = {fmt(x['fraction'], 4)} (95 % interval "
                      f"{fmt(x['ci95'][0], 4)} to {fmt(x['ci95'][1], 4)}, cost "
                      f"{fmt(x['cost'], 3)})" if x["ci95"] else
                      f"{s}: $f$ = {fmt(x['fraction'], 4)}" for s, x in v["sides"].items())
    n_in = sum(comparison.within(v["ratio"][n][k]) for n in v["ratio"]
               for k in comparison.KEYS)
    full = [n for n in v["ratio"] if all(comparison.within(v["ratio"][n][k])
                                         for k in comparison.KEYS)]
    rat = "; ".join(f"{n} " + ", ".join(f"{comparison.LABEL[k]} {fmt(v['ratio'][n][k], 3)}×"
                                       for k in comparison.KEYS) for n in v["ratio"])
    return [Text(
        f"**The compensation lead, tested:** C1's law with a fraction $f$ of the "
        f"compensator-disturbance estimate $\\hat{{x}}_{{5}}$ in eq. (17), one $f$ for both "
        f"gain sets, fitted to the $\\|e\\|_{{\\max}}$ and $\\|e\\|_{{1}}$ cells of both C1 "
        f"rows, on each side of $f$ = 1 ({sides}). At the better fit, $f$ = "
        f"{fmt(v['fraction'], 4)}: {rat}. It brings {n_in} of the "
        f"{len(v['ratio']) * len(comparison.KEYS)} C1 cells within {comparison.FACTOR:g}×; "
        + (f"every cell of {' and '.join(full)}, which it explains"
           if full else "not every cell of either row, so it explains no row")
        + ": a lead whose mechanism is a guess.")]


def _scenario_tables(a, tag: str) -> list:
    rows = a.rows
    pm = [[r["controller"], r["pre_move"]["z1_max_m"], r["pre_move"]["w_swing_rad_s"],
           r["pre_move_literal"]["z1_max_m"], r["pre_move_literal"]["w_min_rad_s"],
           r["pre_move_literal"]["w_max_rad_s"], r["retraction"]["index_rad_s"],
           "yes" if r["retraction"]["limit_cycle"] else "no"] for r in rows]
    out = [Table(
        f"table2_pre_move{tag}", f"Before the move ($t$ < {a.move_s:g} s): the largest "
        f"$|z_{{1}}|$ and the pump speed's swing on our reading of the scenario (load and "
        f"mismatch terms from {a.onset_s:g} s) and on the literal reading (from $t$ = 0); and "
        f"the oscillation index of the pump speed in the retraction (RMS of $w$ minus its "
        f"moving average over 0.025 s, largest 0.5 s window; \"oscillating\" above "
        f"{100 * comparison.LIMIT_CYCLE_FRACTION:g} % of the feedforward speed, "
        f"{fmt(rows[0]['retraction']['threshold_rad_s'], 3)} rad/s, our threshold; the "
        f"deep-sea section classes whole runs by reversals and ripple instead).",
        [Column("controller"), Column("max $|z_{1}|$", "m", 3), Column("$w$ swing", "rad/s", 3),
         Column("literal: max $|z_{1}|$", "m", 3), Column("literal: min $w$", "rad/s", 3),
         Column("literal: max $w$", "rad/s", 3), Column("retraction oscillation", "rad/s", 3),
         Column("oscillating")], pm)]
    if a.variants:
        out.append(Table(
            f"table2_c2_variants{tag}", "C2 with its robust terms (the paper's C2, as we read "
            "section 3.1) and without them (C2-plain), on both readings of the scenario.",
            [Column("law"), Column("reading"), Column(r"$\|e\|_{\max}$", "m", 3),
             Column("at", "s", 3), Column(r"$\|e\|_{\max}$ after the move", "m", 3),
             Column(r"$\|e\|_{1}$", "mm s", 3), Column("before the move: max $|z_{1}|$", "m", 3)],
            [[v["controller"], v["reading"], v["e_max_m"], v["e_max_at_s"],
              v["e_max_after_move_m"], v["e_1_mm_s"], v["pre_move"]["z1_max_m"]]
             for v in a.variants]))
    return out


def _dp_note(cfg, other=None) -> str:
    """Why the marked motor columns are uncertain: they scale with D_p, which the paper does
    not give (with the other preset's peak electrical power beside, if given)."""
    text = (f"depends on the pump displacement $D_{{p}}$, which the paper does not give (ours "
            f"{fmt_quantity(cfg.plant.D_p, 'm^3/rad')}): the pump turns at the flow over "
            f"$D_{{p}}$, so a smaller $D_{{p}}$ turns it faster and the torque that "
            f"accelerates the rotor, which makes the peaks here, grows, while the pump's own "
            f"torque (the pressure difference times $D_{{p}}$) grows with $D_{{p}}$")
    if other is not None:
        cal, rows = other
        peak = max(rows, key=lambda r: r["energy"]["peak_electrical_W"])
        text += (f"; at the calibrated {fmt_quantity(cal.plant.D_p, 'm^3/rad')} the largest "
                 f"peak electrical power is {fmt(peak['energy']['peak_electrical_W'], 3)} W "
                 f"({peak['controller']})")
    return text + "."


@section("table2", "Table 2: tracking errors, ours beside the paper's")
def build_table2(ctx):
    runs = ctx.runs()
    a = ctx.assessment()
    ctx.conclude(claims.verdict_of(claims.table2_claims(a)))
    ctx.save_json("table2", a.to_dict())
    save_time_histories(ctx, runs)
    cc = ctx.cross_check()
    ctx.save_json("engine_cross_check", cc)
    T = a.rows[0]["duration_s"] if a.rows else float("nan")
    title = "paper preset" if ctx.params_path is None else "this build's parameter set"
    calibrated = _calibrated(ctx) if ctx.params_path is None else None
    c = a.counts()
    blocks = quick_note(ctx)
    blocks += [
        Text(f"All five controllers on the paper scenario ({T:g} s, the paper's gains, ideal "
             f"sensors). Ratios are ours over the paper's; the paper's $\\|e\\|_{{1}}$ column "
             f"is read as mm s (the assumptions section says why). **Verdicts:** "
             f"{c['matches']} of {len(a.cells)} cells match the paper within "
             f"{comparison.FACTOR:g}× (our factor; the one-sample $\\|e\\|_{{s}}$ over its "
             f"whole spread), {c['explained']} are explained (a row diagnostic, one change of "
             f"one assumption, brings the whole row within {comparison.FACTOR:g}×), "
             f"{c['partly explained']} partly explained (a row diagnostic not fitted to the "
             f"cell brings it within but leaves another cell of its row outside), "
             f"{c['inconclusive']} inconclusive (the spread straddles "
             f"{comparison.FACTOR:g}×), {c['open']} open. A change whose parameter was "
             f"fitted to a cell reproduces that cell by construction: it is named as a lead "
             f"and never counts for that cell. A cause that predicts our own value is "
             f"evidence, not a verdict."),
        _verdict_table(a, "", title),
        Figure(ctx.save_figure(tracking_comparison(runs, a.rows, comparison.FACTOR),
                               "tracking_comparison"),
               "Every controller's tracking error against the paper's Table 2. Top: the "
               "largest $|z_{1}|$ of each 0.05 s from the move's start on one log scale "
               "(before the move every $|z_{1}|$ is 0), the paper's $\\|e\\|_{\\max}$ of "
               "each controller dashed in its colour and its $\\|e\\|_{s}$ as a circle at "
               "the run's end. Bottom: ours against the paper's for each metric; on the grey "
               f"band a cell is within {comparison.FACTOR:g}× of the paper's."),
        Text("**Evidence.** Each row diagnostic is one run of the whole row with one change; "
             "its ratios are given once below, and each cell's item says what our runs show "
             "and how the verdict follows."),
        _diagnostics_table(a),
        *_evidence_items(a),
    ]
    blocks += _x5_text(a)
    blocks += _ranking_blocks(a, "")
    blocks += _scenario_tables(a, "")
    other = (calibrated[0], calibrated[2].rows) if calibrated else None
    blocks += _energy_blocks(a.rows, "", title, _dp_note(ctx.cfg, other))
    if ctx.controllers:
        blocks += _extra_blocks(ctx)
    if calibrated:
        blocks += _calibrated_blocks(ctx, a, *calibrated)
    blocks.append(Text(
        f"Cross-check: {cc['controller']} simulated a second way, as interconnected "
        f"python-control blocks, gives "
        + ("the same numbers bit for bit" if cc["max_signal_difference"] == 0 else
           f"signals that differ by at most {fmt(cc['max_signal_difference'], 3)} (SI units)")
        + ". The time histories of the runs are in the results folder beside the report."))
    blocks.append(Table("gains", "The gains of each run.",
                        [Column("controller"), Column("gains")],
                        [[n, gains_text(r.gains)] for n, r in runs.items()]))
    return blocks


def _calibrated(ctx):
    """(config, runs, assessment) on the calibrated preset, or None where there is none."""
    if "paper-calibrated" not in preset_names():
        return None
    cal, _ = load_config("paper-calibrated")
    # the fast engine: bitwise the python-control path (tested), 5 runs in 0.2 s
    runs_c = ctx.cached("runs_calibrated", lambda: comparison.run_all(
        cal, duration=ctx.duration, progress=ctx.bars(), run=comparison.fast_run()))
    ac = ctx.cached("assessment_calibrated",
                    lambda: comparison.assess(cal, runs_c, progress=ctx.bars()))
    ctx.save_json("table2_calibrated", ac.to_dict())
    return cal, runs_c, ac


#: A number that moves by more than this factor between the presets is shown beside.
CHANGED = 1.1


def _calibrated_blocks(ctx, a, cal, runs_c, ac) -> list:
    """The calibrated preset beside the paper preset only where it changes something: the
    verdicts that change, the cells and motor figures that move by more than
    :data:`CHANGED`; no evidence repeated."""
    by = {(c.controller, c.metric): c for c in a.cells}
    byc = {(c.controller, c.metric): c for c in ac.cells}
    rows = []
    for key, c in by.items():
        cc = byc[key]
        if cc.verdict != c.verdict or not 1 / CHANGED < cc.ours / c.ours < CHANGED:
            rows.append([f"{key[0]} {comparison.LABEL[key[1]]}",
                         _fmt_metric(key[1], c.ours), f"{fmt(c.ratio, 3)}×, {_word(c.verdict)}",
                         _fmt_metric(key[1], cc.ours), f"{fmt(cc.ratio, 3)}×, {_word(cc.verdict)}"])
    rk, rkc = a.ranking.get("robust", {}), ac.ranking.get("robust", {})
    for rid, x in rk.items():
        y = rkc.get(rid)
        if y is not None and y["verdict"] != x["verdict"]:
            rows.append([rid.replace("_", " "), "–", x["verdict"], "–", y["verdict"]])
    er = {r["controller"]: r["energy"] for r in a.rows}
    for r in ac.rows:
        e0, e1 = er[r["controller"]], r["energy"]
        for key, what, unit in (("peak_electrical_W", "peak electrical power", "W"),
                                ("torque_peak_Nm", "peak torque", "N m")):
            if not 1 / CHANGED < e1[key] / e0[key] < CHANGED:
                rows.append([f"{r['controller']} {what}", f"{fmt(e0[key], 3)} {unit}",
                             e0["motor_verdict"], f"{fmt(e1[key], 3)} {unit}",
                             e1["motor_verdict"]])
    changed = [r for r in rows if r[2].split(", ")[-1] != r[4].split(", ")[-1]]
    return [
        Text(_calibrated_text(ctx.cfg, cal) + " "
             + (f"It changes {len(changed)} verdict{'s' if len(changed) != 1 else ''}; "
                if changed else "It changes no verdict; ")
             + "the numbers it moves by more than "
               f"{100 * (CHANGED - 1):g} % are below (every other number of this section is "
               "within that of the paper preset's)."),
        Table("table2_calibrated", "What the calibrated preset changes: ours and the "
              "verdict on the paper preset and on the calibrated preset.",
              [Column("quantity"), Column("paper preset"), Column("ratio, verdict"),
               Column("calibrated preset"), Column("ratio, verdict")], rows),
    ]


def _fmt_metric(key, v) -> str:
    return fmt_quantity(v, "m s" if key == "e_1_m_s" else "m")


def _extra_blocks(ctx) -> list:
    """The rows of the user controllers of ``report --controller`` (ours only: not in the
    paper, so no paper value, ratio or verdict), on the fast engine."""
    runs = ctx.cached("runs_extra", lambda: comparison.run_extra(
        ctx.cfg, ctx.controllers, duration=ctx.duration, run=comparison.fast_run(),
        progress=ctx.bars()))
    rows = comparison.extra_rows(ctx.cfg, runs)
    ctx.save_json("table2_extra", rows)
    data = [[r["controller"], r["e_max_m"], r["e_1_mm_s"], r["e_s_m"],
             r["pre_move"]["z1_max_m"], r["energy"]["energy_J"]] for r in rows]
    return [Table("table2_extra", "Controllers not in the paper (the report's own), on the "
                  "same scenario and plant as Table 2: ours only, no verdict.",
                  [Column("controller"), Column(r"$\|e\|_{\max}$", "m", 3),
                   Column(r"$\|e\|_{1}$", "mm s", 3), Column(r"$\|e\|_{s}$", "m", 3),
                   Column("max $|z_{1}|$ before the move", "m", 3),
                   Column("net energy per cycle", "J", 4)], data)]


#: The symbols of the parameters a preset may fit (the calibrated preset fits D_p).
FITTED_SYMBOLS = {"plant.D_p": ("the pump displacement", "D_{p}")}


#: A fitted value whose 95 % interval spans more than this factor is not identified by the
#: cells it was fitted to (ours).
UNIDENTIFIED = 10.0


def _calibrated_text(cfg, cal) -> str:
    """Which parameters the calibrated preset fits, from its file's [calibration] table."""
    import tomllib

    meta = tomllib.loads(preset_path("paper-calibrated").read_text()).get("calibration", {})
    parts = []
    for key, f in meta.get("fitted", {}).items():
        ci = f.get("ci95")
        unit = f.get("unit", "")
        what, sym = FITTED_SYMBOLS.get(key, (key.rsplit(".", 1)[-1].replace("_", " "), ""))
        name = f"{what} ${sym}$" if sym else what
        interval = (f"95 % interval {fmt_quantity(ci[0], unit)} to {fmt_quantity(ci[1], unit)}"
                    if ci else "no interval")
        if ci and ci[0] > 0 and ci[1] / ci[0] > UNIDENTIFIED:
            interval += (f", wider than a factor {UNIDENTIFIED:g}: the cells do not identify "
                         f"it")
        parts.append(f"{name} = {fmt_quantity(f['value'], unit)} ({interval}; the paper "
                     f"preset's {fmt_quantity(f.get('start', float('nan')), unit)})")
    return ("**The calibrated preset** is the paper preset with "
            + ("; ".join(parts) if parts else "no fitted values")
            + r", fitted to C4's $\|e\|_{\max}$ and $\|e\|_{1}$, the only cells that parameter "
              "moves (so for those two cells it is a lead, not evidence).")


def save_time_histories(ctx, runs) -> dict:
    """Every run as ``results/runs/run_<controller>.nc`` (netCDF-4, units in each variable's
    attributes; :meth:`RunResult.load` or ``xarray.open_dataset``) and ``.csv`` (SI, the unit
    in each column's header: ``x1 [m]``); names -> paths. Signals: ``reports/README.md``."""
    out = {}
    folder = ctx.results / "runs"
    folder.mkdir(parents=True, exist_ok=True)
    for name, run in runs.items():
        ds = run.to_xarray()
        nc = run.save(folder / f"run_{name}.nc", ds)
        csv = folder / f"run_{name}.csv"
        names = list(ds.data_vars)
        header = ["time [s]"] + [f"{c} [{ds[c].attrs['units']}]" if ds[c].attrs.get("units")
                                 else c for c in names]
        cols = np.column_stack([ds["time"].values] + [ds[c].values for c in names])
        # one %-format per row (pandas' float_format took 5 s per run, this 0.5 s)
        row = ",".join(["%.10g"] * cols.shape[1])
        write_text(csv, ",".join(header) + "\n"
                   + "\n".join(row % tuple(r) for r in cols.tolist()) + "\n")
        out[name] = [str(nc), str(csv)]
    return out
