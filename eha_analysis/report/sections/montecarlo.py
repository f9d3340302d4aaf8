"""Section 'montecarlo': seeded studies of :mod:`eha_analysis.analysis.montecarlo` for every
controller (``run_study`` on the fast engine, :data:`MC_WORKERS` local processes), the calls
of ``eha-analysis montecarlo``.
"""

from __future__ import annotations

from eha_analysis.analysis import montecarlo as mc
from eha_analysis.figures import studies as study_figures
from eha_analysis.infra.parallel import LocalExecutor, default_workers
from eha_analysis.report.assumptions import parameter_rows
from eha_analysis.report.blocks import (
    Column,
    Figure,
    Items,
    Table,
    Text,
    fmt_number,
)
from eha_analysis.report.context import section
from eha_analysis.simulation import engine
from eha_analysis.simulation.sensors import SensorParams

#: Controllers of the report's study: all five (about 30 s of runs on 2 workers).
MC_CONTROLLERS = ("C1-high", "C1-low", "C2", "C4", "C5")


#: Runs per controller: full build, --quick.
MC_N = {False: 48, True: 6}


MC_SEED = 0


MC_WORKERS = 2


def _param_unit(cfg, path):
    if path.startswith("sensor."):
        import dataclasses

        units = {f.name: f.metadata.get("unit", "") for f in dataclasses.fields(SensorParams)}
        return units.get(path.split(".", 1)[1], "")
    return {k: u for k, _, u, _, _ in parameter_rows(cfg)}.get(path, "")


@section("montecarlo", "Monte Carlo summary")
def build_montecarlo(ctx):

    n = MC_N[bool(ctx.quick)]
    dists, cm = mc.parse_distributions(None, ctx.cfg)  # the defaults (no [montecarlo] table)
    root = ctx.results / "montecarlo"
    specs, summaries, rows = {}, {}, {}
    executor = LocalExecutor(min(MC_WORKERS, default_workers()), warmup=engine.warmup)
    try:
        for c in MC_CONTROLLERS:
            spec = mc.StudySpec(controller=c, n=n, seed=MC_SEED, base=ctx.cfg, dists=dists,
                                controller_model=cm, duration=ctx.duration)
            summaries[c] = mc.run_study(spec, root / c, executor=executor, progress=False)
            got = mc.read_rows(root / c / mc.RUNS_FILE)
            specs[c], rows[c] = spec, [got[i] for i in range(n)]
    finally:
        executor.close()
    first = summaries[MC_CONTROLLERS[0]]
    mcm, mm = ctx.cfg.controller_model, ctx.cfg.mismatch
    T = ctx.duration if ctx.duration is not None else ctx.cfg.simulation.duration
    labels = {"e_max_m": r"$\|e\|_{\max}$", "e_1_m_s": r"$\|e\|_{1}$",
              "e_s_m": r"$\|e\|_{s}$"}
    ctx.save_json("montecarlo", {
        "controllers": list(MC_CONTROLLERS), "n": n, "seed": MC_SEED, "workers": MC_WORKERS,
        "duration_s": T, "files": {c: f"montecarlo/{c}" for c in MC_CONTROLLERS},
        "definition": {c: specs[c].definition() for c in MC_CONTROLLERS},
        "summaries": summaries})

    # ------------------------------------------------------------ distributions used
    dist_rows = []
    for d in dists:
        a = d.a
        args = ", ".join(f"{k} = {fmt_number(x, 4)}" for k, x in a.items())
        dist_rows.append([f"`{d.path}`", d.kind, args, _param_unit(ctx.cfg, d.path)])
    blocks = []
    if ctx.quick:
        blocks.append(Text(f"**Quick build:** {n} runs of {T:g} s per controller; the "
                           f"statistics only show that the study runs."))
    blocks += [
        Text(f"A seeded Monte Carlo study (`eha_analysis.analysis.montecarlo`, fast engine, "
             f"{MC_WORKERS} local worker processes) of {', '.join(MC_CONTROLLERS)}: N = {n} "
             f"runs per controller of the paper scenario ({T:g} s) with the paper gains on "
             f"uncertain plants. Run i draws its parameters from "
             f"`numpy.random.default_rng([seed, i])` with seed {MC_SEED}, so all controllers "
             f"meet the same plants and sensor noise (paired studies). The controllers' model "
             f"copy is `{cm}`"
             + (f": it keeps the preset's values (beta_e = {fmt_number(mcm.beta_e, 4)} Pa, "
                f"B_m = {fmt_number(mcm.B_m, 4)} N s/m, i.e. {fmt_number(mm.beta_e_factor, 3)} "
                f"and {fmt_number(mm.B_m_factor, 3)} times the nominal plant's) while the "
                "plant varies." if cm == "nominal" else ".")
             + " Study files: `results/montecarlo/<controller>/` (study.json, runs.jsonl, "
               "summary.json); the numbers shown are in `results/montecarlo.json`."),
        Table("mc_distributions", "The uncertain parameters and their distributions (the "
              "defaults, eha_analysis.analysis.montecarlo.DEFAULT_DISTRIBUTIONS; sensor.* are noise "
              "standard deviations).",
              [Column("parameter"), Column("distribution"), Column("arguments"),
               Column("unit")], dist_rows),
    ]
    # ------------------------------------------------------------ statistics
    stat_rows = []
    for c in MC_CONTROLLERS:
        s = summaries[c]
        for key in mc.METRICS:
            m = s["metrics"].get(key)
            if m is None:
                stat_rows.append([c, labels[key], s["n_ok"], s["n_diverged"]] + [None] * 8)
                continue
            stat_rows.append([c, labels[key], s["n_ok"], s["n_diverged"], m["median"],
                              *m["median_ci95"], m["p95"], *m["p95_ci95"], m["max"],
                              m["mean"]])
    ci = first["ci_method"]
    conf = f"{fmt_number(100 * mc.CONFIDENCE, 3)} %"
    blocks.append(Table(
        "mc_statistics", f"Distribution of the Table 2 metrics over the runs (SI units: m, "
        f"m s, m); {conf} confidence intervals, '–' where {n} runs are too few for the bound.",
        [Column("controller"), Column("metric"), Column("ok"), Column("diverged"),
         Column("median", "", 3), Column("CI low", "", 3), Column("CI high", "", 3),
         Column("p95", "", 3), Column("CI low", "", 3), Column("CI high", "", 3),
         Column("max", "", 3), Column("mean", "", 3)], stat_rows,
        note=f"Confidence intervals: quantiles: {ci['quantiles']}; mean: {ci['mean']}."))
    mean_rows = [[c, labels[k], summaries[c]["metrics"][k]["mean"],
                  *summaries[c]["metrics"][k]["mean_ci95"], summaries[c]["metrics"][k]["std"]]
                 for c in MC_CONTROLLERS for k in mc.METRICS if k in summaries[c]["metrics"]]
    blocks.append(Table("mc_mean_ci", f"Mean of each metric with its bootstrap {conf} "
                        "confidence interval, and the standard deviation.",
                        [Column("controller"), Column("metric"), Column("mean", "", 3),
                         Column("CI low", "", 3), Column("CI high", "", 3),
                         Column("std", "", 3)], mean_rows))
    # ------------------------------------------------------------ worst cases
    worst = []
    short = {v: k for k, v in mc.ALIASES.items()}
    for c in MC_CONTROLLERS:
        for key, w in summaries[c]["worst"].items():
            ps = ", ".join(f"{short.get(p, p)} = {fmt_number(x, 4)}"
                           for p, x in w["params"].items())
            worst.append([c, labels[key], w["i"], w["value"], w["sensor_seed"], ps])
    blocks.append(Table("mc_worst", "Worst run of each metric: run index, value and its "
                        "parameters (rerun it with the same seed and index).",
                        [Column("controller"), Column("metric"), Column("run"),
                         Column("value", "", 4), Column("sensor seed"),
                         Column("parameters")], worst))
    # ------------------------------------------------------------ rank correlations
    corr = []
    for c in MC_CONTROLLERS:
        for key, sens in summaries[c]["sensitivity_spearman"].items():
            top = sorted(((abs(r), p, r) for p, r in sens.items() if r is not None),
                         reverse=True)[:3]
            for rank, (_, p, r) in enumerate(top, 1):
                corr.append([c, labels[key], rank, f"`{p}`", r])
    blocks.append(Table("mc_rank_correlations", "The three largest Spearman rank correlations "
                        "between an uncertain parameter and each metric.",
                        [Column("controller"), Column("metric"), Column("rank"),
                         Column("parameter"), Column("Spearman", "", 3)], corr))
    div = [(c, d) for c in MC_CONTROLLERS for d in summaries[c]["diverged"]]
    if div:
        blocks.append(Items([f"{c}: run {d['i']} diverged at t = {d['t_diverged_s']:.4g} s"
                             for c, d in div]))
    else:
        blocks.append(Text(f"No run diverged ({len(MC_CONTROLLERS) * n} runs)."))
    # ------------------------------------------------------------ figures
    blocks.append(Figure(ctx.save_figure(study_figures.plot_mc_ecdf(rows), "mc_metrics_ecdf"),
                         "Empirical distribution functions of the three metrics per "
                         "controller over the Monte Carlo runs (dashed: median, dotted: 95th "
                         "percentile)."))
    blocks.append(Figure(ctx.save_figure(study_figures.plot_mc_sensitivity(rows, dists),
                                         "mc_sensitivity"),
                         "$\\|e\\|_{\\max}$ of each run against each uncertain parameter, "
                         "every controller (same plants)."))
    return blocks

