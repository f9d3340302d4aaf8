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
from eha_analysis.report.blocks import (
    Column,
    Items,
    Table,
    Text,
    fmt_number,
)
from eha_analysis.report.context import section
from eha_analysis.report.sections.common import quick_note
from eha_analysis.simulation.results import gains_to_dict


def _gains_text(gains) -> str:
    d = gains_to_dict(gains)
    parts = []
    for k, v in d.items():
        if k == "type":
            continue
        if isinstance(v, dict):
            parts.append(k + " (" + ", ".join(f"{a} = {b:g}" for a, b in v.items()) + ")")
        elif isinstance(v, bool):
            parts.append(f"{k} = {'yes' if v else 'no'}")
        else:
            parts.append(f"{k} = {v:g}")
    return f"{d['type']}: " + ", ".join(parts)


def _energy_blocks(rows, tag: str, title: str) -> list:
    """The energy columns beside Table 2 (feature 19): energy per cycle, peak powers, motor
    torques against the ratings (:func:`eha_analysis.analysis.table2.energy_columns`)."""
    got = [r for r in rows if r.get("energy")]
    if not got:
        return []
    e0 = got[0]["energy"]
    data = [[r["controller"], r["energy"]["energy_J"], r["energy"]["peak_mechanical_W"],
             r["energy"]["peak_electrical_W"], r["energy"]["torque_rms_Nm"],
             r["energy"]["torque_peak_Nm"], r["energy"]["motor_verdict"]] for r in got]
    cols = [Column("controller"), Column("energy per cycle", "J", 4),
            Column("peak mech. power", "W", 3), Column("peak el. power", "W", 3),
            Column("RMS torque", "N m", 3), Column("peak torque", "N m", 3),
            Column("motor")]
    worst = max(abs(r["energy"]["relative_residual"]) for r in got)
    return [Table(f"table2_energy{tag}", f"Beside Table 2 ({title}): electrical energy per "
                  f"cycle (the run's move out and back, regeneration on), peak mechanical "
                  f"power at the pump shaft and peak electrical power, RMS and peak motor "
                  f"torque of a typical 1 kW servo motor (continuous "
                  f"{e0['T_cont_Nm']:g} N m, peak {e0['T_peak_Nm']:g} N m; pump "
                  f"$\\eta_{{mech}}$ = 0.9; `simulation.energy`). Each run's energy balance "
                  f"closes within {100 * worst:.2g} % of its energy.", cols, data)]


def _table2_blocks(ctx, cfg, runs, a, tag: str, title: str) -> list:
    """Table 2 with verdicts, the ranking, the pre-move behaviour and the evidence per cell."""

    rows = a.rows
    T = rows[0]["duration_s"] if rows else float("nan")
    table = []
    for r in rows:
        p, q, v = r["paper"], r["ratio"], r["verdict"]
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
            Column(r"$\|e\|_{s}$", "m", 3), Column("spread [mm]"),
            Column("paper", "m", 3), Column("ratio", "", 3),
            Column("verdict")]
    c = a.counts()
    rules = a.to_dict()["rules"]
    blocks = [
        Text(f"**Verdicts ({title}):** {c['matches']} of {len(a.cells)} cells match the paper "
             f"within {comparison.FACTOR:g}×, {c['explained']} are explained, "
             f"{c['partly explained']} partly explained, {c['inconclusive']} inconclusive, "
             f"{c['open']} open. Rules (ours): matches = {rules['matches']}; explained = "
             f"{rules['explained']}; partly explained = {rules['partly explained']}; "
             f"inconclusive = {rules['inconclusive']}; open = {rules['open']}. The row "
             f"diagnostics are runs of the whole row with one change (named in the evidence); "
             f"a cause that predicts our own value is evidence, not a verdict. "
             f"$\\|e\\|_{{s}}$ is one sample: its spread is over "
             f"{', '.join(comparison.PERTURBATIONS[1:])}."),
        Table(f"table2{tag}", f"Table 2 of the paper beside ours ({title}, {T:g} s runs): "
              f"maximum, integral and final tracking error, with the verdict of each cell; "
              f"spread: the range of the one-sample $\\|e\\|_{{s}}$ over the "
              f"perturbations.",
              cols, table),
    ]
    blocks += _energy_blocks(rows, tag, title)
    pm = [[r["controller"], r["pre_move"]["z1_max_m"], r["pre_move"]["w_swing_rad_s"],
           r["pre_move_literal"]["z1_max_m"], r["pre_move_literal"]["w_min_rad_s"],
           r["pre_move_literal"]["w_max_rad_s"], r["retraction"]["index_rad_s"],
           "yes" if r["retraction"]["limit_cycle"] else "no"] for r in rows]
    blocks.append(Table(
        f"table2_pre_move{tag}", f"Before the move ($t$ < {a.move_s:g} s): the largest "
        f"$|z_{{1}}|$ and the pump speed's swing on our reading of the scenario (load and "
        f"mismatch terms from {a.onset_s:g} s) and on the literal one (from $t$ = 0); and the "
        f"oscillation index of the pump speed in the retraction (RMS of $w$ minus its 25 ms "
        f"moving average, largest 0.5 s window; a limit cycle above "
        f"{100 * comparison.LIMIT_CYCLE_FRACTION:g} % of the feedforward speed, "
        f"{fmt(rows[0]['retraction']['threshold_rad_s'], 3)} rad/s).",
        [Column("controller"), Column("max $|z_{1}|$", "m", 3), Column("$w$ swing", "rad/s", 3),
         Column("literal: max $|z_{1}|$", "m", 3), Column("literal: min $w$", "rad/s", 3),
         Column("literal: max $w$", "rad/s", 3), Column("retraction oscillation", "rad/s", 3),
         Column("limit cycle")], pm))
    if a.variants:
        blocks.append(Table(
            f"table2_c2_variants{tag}", "C2 with its robust terms (the paper's C2, as we read "
            "section 3.1) and without them (C2-plain), on both readings of the scenario.",
            [Column("law"), Column("reading"), Column(r"$\|e\|_{\max}$", "m", 3),
             Column("at", "s", 3), Column(r"$\|e\|_{\max}$ after the move", "m", 3),
             Column(r"$\|e\|_{1}$", "mm s", 3), Column("pre-move max $|z_{1}|$", "m", 3)],
            [[v["controller"], v["reading"], v["e_max_m"], v["e_max_at_s"],
              v["e_max_after_move_m"], v["e_1_mm_s"], v["pre_move"]["z1_max_m"]]
             for v in a.variants]))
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
    blocks.append(Table(f"ranking{tag}", "Ranking, best to worst, ours and the paper's; "
                        "whether C1-high is best at the nominal run and under the "
                        "perturbations (a one-sample time shift either way, sensor noise with "
                        "two seeds, each cell moved by its spread: holds, fails, or "
                        "inconclusive with the perturbation that flips it).",
                        [Column("metric"), Column("ours"), Column("paper"),
                         Column("C1-high best"), Column("under the perturbations"),
                         Column("C1-low second")], order))
    blocks.append(Text(f"The paper's claim that the PID (C4) has the largest "
                       f"$\\|e\\|_{{\\max}}$: **{robust('C4_worst.e_max_m')}** "
                       f"(nominal: {'yes' if rank['C4_worst_e_max'] else 'no'})."))
    x5 = next((d for n, d in a.diagnostics.items() if n.startswith("C1 with ")), None)
    if x5 is not None:
        v = x5.values
        sides = "; ".join(f"{s}: f = {fmt(x['fraction'], 4)} (95 % interval "
                          f"{fmt(x['ci95'][0], 4)} to {fmt(x['ci95'][1], 4)}, cost "
                          f"{fmt(x['cost'], 3)})" if x["ci95"] else
                          f"{s}: f = {fmt(x['fraction'], 4)}" for s, x in v["sides"].items())
        n_in = sum(comparison.within(v["ratio"][n][k]) for n in v["ratio"]
                   for k in comparison.KEYS)
        full = [n for n in v["ratio"] if all(comparison.within(v["ratio"][n][k])
                                             for k in comparison.KEYS)]
        rat = "; ".join(f"{n} " + ", ".join(f"{comparison.LABEL[k]} {fmt(v['ratio'][n][k], 3)}×"
                                           for k in comparison.KEYS) for n in v["ratio"])
        blocks.append(Text(
            f"**The x5-compensation lead, tested** (`eha_analysis.analysis.x5_fraction`): C1's law "
            f"with a fraction f of the compensator-disturbance estimate $\\hat{{x}}_{{5}}$ in "
            f"eq. (17), one f for both gain sets, fitted by `calibrate` to the "
            f"$\\|e\\|_{{\\max}}$ and $\\|e\\|_{{1}}$ cells of both C1 rows, on each "
            f"side of f = 1 ({sides}). At the better fit, f = {fmt(v['fraction'], 4)}: {rat}. "
            f"It brings {n_in} of the {len(v['ratio']) * len(comparison.KEYS)} C1 cells within "
            f"{comparison.FACTOR:g}×; "
            + (f"every cell of {' and '.join(full)}, which it explains"
               if full else "not every cell of either row, so it explains no row")
            + ": a lead whose mechanism is a guess."))
    blocks.append(Text("Evidence per cell (the diagnostic named in each item is a run with "
                       "one change, on the fast engine):"))
    blocks.append(Items([f"**{x.controller}, {comparison.LABEL[x.metric]}: {x.verdict}.** "
                         + re.sub(r"^.*?\(ratio [^)]*\)\. ", "", x.text) for x in a.cells]))
    return blocks


@section("table2", "Table 2: tracking errors, ours beside the paper's")
def build_table2(ctx):
    runs = ctx.runs()
    a = ctx.assessment()
    ctx.conclude(claims.verdict_of(claims.table2_claims(a)))
    ctx.save_json("table2", a.to_dict())
    histories = save_time_histories(ctx, runs)
    cc = ctx.cross_check()
    ctx.save_json("engine_cross_check", cc)
    T = a.rows[0]["duration_s"] if a.rows else float("nan")
    blocks = quick_note(ctx)
    blocks.append(Text(
        f"All five controllers on the paper scenario ({T:g} s, paper gains, ideal sensors). "
        f"Ratios are ours / paper's; the paper's $\\|e\\|_{{1}}$ column is read as mm s (see "
        f"the assumptions). $e_{{F}}$, the maximum $|z_{{1}}|$ over the last 2 s, is in "
        f"`results/table2.json` beside the literal final error "
        f"$\\|e\\|_{{s}} = |z_{{1}}(t_{{f}})|$."))
    blocks += _table2_blocks(ctx, ctx.cfg, runs, a, "", "paper preset"
                             if ctx.params_path is None else "this build's parameter set")
    if ctx.controllers:
        blocks += _extra_blocks(ctx)
    if ctx.params_path is None and "paper-calibrated" in preset_names():
        cal, _ = load_config("paper-calibrated")

        # the fast engine: bitwise the python-control path (tested), 5 runs in 0.2 s
        runs_c = ctx.cached("runs_calibrated", lambda: comparison.run_all(
            cal, duration=ctx.duration, progress=ctx.bars(), run=comparison.fast_run()))
        ac = ctx.cached("assessment_calibrated",
                        lambda: comparison.assess(cal, runs_c, progress=ctx.bars()))
        ctx.save_json("table2_calibrated", ac.to_dict())
        blocks.append(Text(_calibrated_text(ctx.cfg, cal)))
        blocks += _table2_blocks(ctx, cal, runs_c, ac, "_calibrated", "calibrated preset")
    blocks.append(Text(
        f"The five runs use the compiled engine; the python-control reference run of "
        f"{cc['controller']} beside it differs by at most {cc['max_signal_difference']:.3g} in "
        f"any signal (0: bitwise equal) and took {cc['wall_time_python_control_s']:.3g} s "
        f"against {cc['wall_time_fast_s']:.3g} s (`results/engine_cross_check.json`). Every "
        f"run's time history is in `results/runs/` as netCDF and CSV "
        f"({', '.join(sorted(histories))}; signals and units in `reports/README.md`)."))
    blocks.append(Table("gains", "Gains of each run and its wall-clock time.",
                        [Column("controller"), Column("gains"), Column("run time", "s", 3)],
                        [[n, _gains_text(r.gains), r.wall_time_s] for n, r in runs.items()]))
    return blocks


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
    return [Table("table2_extra", "Controllers not in the paper (`report --controller`), on "
                  "the same scenario and plant as Table 2: ours only, no verdict.",
                  [Column("controller"), Column(r"$\|e\|_{\max}$", "m", 3),
                   Column(r"$\|e\|_{1}$", "mm s", 3), Column(r"$\|e\|_{s}$", "m", 3),
                   Column("max $|z_{1}|$ before the move", "m", 3),
                   Column("energy per cycle", "J", 4)], data)]


def _calibrated_text(cfg, cal) -> str:
    """Which parameters the calibrated preset changes, from its file's [calibration] table."""
    import tomllib

    meta = tomllib.loads(preset_path("paper-calibrated").read_text()).get("calibration", {})
    fitted = meta.get("fitted", {})
    parts = []
    for key, f in fitted.items():
        ci = f.get("ci95")
        unit = f.get("unit", "")
        interval = (f"95 % interval {fmt_quantity(ci[0], unit)} to {fmt_quantity(ci[1], unit)}"
                    if ci else f"no interval: {f.get('ci95_note', 'not recorded')}")
        parts.append(f"`{key}` = {fmt_quantity(f['value'], unit, 4)} ({interval}; paper preset "
                     f"{fmt_quantity(f.get('start', float('nan')), unit, 4)})")
    return ("**Table 2 on the calibrated preset** (`--params paper-calibrated`): "
            + ("; ".join(parts) if parts else "no fitted values recorded")
            + f", fitted by `eha-analysis calibrate` to {meta.get('targets', 'the paper')}"
              f" ({meta.get('note', '')}).")


def save_time_histories(ctx, runs) -> dict:
    """Every run as ``results/runs/run_<controller>.nc`` (netCDF-4, units in each variable's
    attributes; :meth:`RunResult.load` or ``xarray.open_dataset``) and ``.csv`` (SI, the unit
    in each column's header: ``x1 [m]``); names -> paths. Signals: ``reports/README.md``."""
    out = {}
    folder = ctx.results / "runs"
    folder.mkdir(parents=True, exist_ok=True)
    for name, run in runs.items():
        nc = run.save(folder / f"run_{name}.nc")
        csv = folder / f"run_{name}.csv"
        ds = run.to_xarray()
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
