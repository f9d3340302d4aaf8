"""Section 'montecarlo': seeded studies of :mod:`eha_analysis.analysis.montecarlo` for every
controller (``run_study`` on the fast engine, :data:`MC_WORKERS` local processes), the calls
of ``eha-analysis montecarlo``; the runs of :data:`BAND_CONTROLLERS` again with their time
histories for the percentile bands.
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
from eha_analysis.infra.units import fmt, fmt_quantity, quantity_unit
from eha_analysis.report import notation
from eha_analysis.report.context import section
from eha_analysis.simulation import engine
from eha_analysis.simulation.run import simulator
from eha_analysis.simulation.sensors import SensorParams

#: Controllers of the report's study: all five (about 30 s of runs on 2 workers).
MC_CONTROLLERS = ("C1-high", "C1-low", "C2", "C4", "C5")
#: Runs per controller: full build, --quick.
MC_N = {False: 48, True: 6}
#: The study's seed (run i draws from numpy's default_rng([seed, i])).
MC_SEED = 0
#: Local worker processes of the study.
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
    ctx.save_json("montecarlo", {
        "controllers": list(MC_CONTROLLERS), "n": n, "seed": MC_SEED, "workers": MC_WORKERS,
        "duration_s": T, "files": {c: f"montecarlo/{c}" for c in MC_CONTROLLERS},
        "definition": {c: specs[c].definition() for c in MC_CONTROLLERS},
        "summaries": summaries})

    # ------------------------------------------------------------ distributions used
    dist_rows = []
    for d in dists:
        unit = _param_unit(ctx.cfg, d.path)
        shown, k = quantity_unit(max((abs(x) for x in d.a.values()), default=None), unit)
        args = ", ".join(f"{name} {fmt_number(x * k, 4)}" for name, x in d.a.items())
        dist_rows.append([notation.parameter(d.path), d.kind, args, shown])
    blocks = []
    if ctx.quick:
        blocks.append(Text(f"**Quick build:** {n} runs of {T:g} s per controller; the "
                           f"statistics only show that the study runs."))
    blocks += [
        Text(f"A seeded Monte Carlo study of {', '.join(MC_CONTROLLERS)}: {n} runs per "
             f"controller of the paper scenario ({T:g} s) with the paper's gains on uncertain "
             f"plants. Each run draws its parameters and its sensor-noise seed from its own "
             f"random stream (seed {MC_SEED} and the run's number), so every controller meets "
             f"the same plants and the same noise (paired studies)."
             + (f" The controllers' model copy keeps the preset's values ($\\beta_{{e}}$ = "
                f"{fmt_quantity(mcm.beta_e, 'Pa (modulus)', 4)}, $B_{{m}}$ = "
                f"{fmt(mcm.B_m, 4)} N s/m, {fmt(mm.beta_e_factor, 3)} and "
                f"{fmt(mm.B_m_factor, 3)} times the nominal plant's) while the plant varies: "
                f"the robustness question." if cm == "nominal" else
                " The controllers' model copy follows each sampled plant.")),
        Table("mc_distributions", "The uncertain parameters and their distributions (the "
              "sensor entries are standard deviations of the noise).",
              [Column("parameter"), Column("distribution"), Column("arguments"),
               Column("unit")], dist_rows),
    ]
    head = len(blocks)  # the figures go here, after the definitions
    # ------------------------------------------------------------ statistics
    stat_rows = []
    for c in MC_CONTROLLERS:
        s_ = summaries[c]
        for key in mc.METRICS:
            m = s_["metrics"].get(key)
            label = f"{LABELS[key]} [{'mm s' if key == 'e_1_m_s' else 'mm'}]"
            if m is None:
                stat_rows.append([c, label, s_["n_ok"], s_["n_diverged"]] + [None] * 7)
                continue
            stat_rows.append([c, label, s_["n_ok"], s_["n_diverged"]]
                             + [_mm(x) for x in (m["median"], *m["median_ci95"], m["p95"],
                                                 *m["p95_ci95"], m["max"])])
    conf = f"{fmt_number(100 * mc.CONFIDENCE, 3)} %"
    ci = first["ci_method"]
    blocks.append(Table(
        "mc_statistics", f"The Table 2 metrics over the runs: median and 95th percentile with "
        f"their {conf} confidence intervals (order statistics), and the largest; '–' where "
        f"{n} runs are too few for the bound.",
        [Column("controller"), Column("metric"), Column("stable"), Column("diverged"),
         Column("median", "", 3), Column("from", "", 3), Column("to", "", 3),
         Column("95th percentile", "", 3), Column("from", "", 3), Column("to", "", 3),
         Column("largest", "", 3)], stat_rows,
        note=f"Confidence intervals of the quantiles: {_plain(ci['quantiles'])}"))
    mean_rows = [[c, f"{LABELS[k]} [{'mm s' if k == 'e_1_m_s' else 'mm'}]",
                  *[_mm(x) for x in (summaries[c]["metrics"][k]["mean"],
                                     *summaries[c]["metrics"][k]["mean_ci95"],
                                     summaries[c]["metrics"][k]["std"])]]
                 for c in MC_CONTROLLERS for k in mc.METRICS if k in summaries[c]["metrics"]]
    blocks.append(Table("mc_mean_ci", f"The mean of each metric with its bootstrap {conf} "
                        "confidence interval, and the standard deviation.",
                        [Column("controller"), Column("metric"), Column("mean", "", 3),
                         Column("from", "", 3), Column("to", "", 3),
                         Column("standard deviation", "", 3)], mean_rows))
    # ------------------------------------------------------------ worst cases
    worst = []
    for c in MC_CONTROLLERS:
        for key, w in summaries[c]["worst"].items():
            unit = "mm s" if key == "e_1_m_s" else "mm"
            worst.append([c, f"{LABELS[key]} [{unit}]", w["i"], _mm(w["value"])])
    blocks.append(Table("mc_worst", "The worst run of each metric (its number rebuilds it: "
                        "the seed and the number give its parameters).",
                        [Column("controller"), Column("metric"), Column("run"),
                         Column("value", "", 4)], worst))
    # ------------------------------------------------------------ rank correlations
    corr = []
    for c in MC_CONTROLLERS:
        for key, sens in summaries[c]["sensitivity_spearman"].items():
            top = sorted(((abs(r), p, r) for p, r in sens.items() if r is not None),
                         reverse=True)[:3]
            corr.append([c, LABELS[key]] + [f"{notation.parameter(p)} ({fmt(r, 2)})"
                                            for _, p, r in top] + [""] * (3 - len(top)))
    blocks.append(Table("mc_rank_correlations", "The three uncertain parameters with the "
                        "largest Spearman rank correlation with each metric (the correlation "
                        "in brackets).",
                        [Column("controller"), Column("metric"), Column("first"),
                         Column("second"), Column("third")], corr))
    div = [(c, d) for c in MC_CONTROLLERS for d in summaries[c]["diverged"]]
    if div:
        blocks.append(Items([f"{c}: run {d['i']} diverged at $t$ = {fmt(d['t_diverged_s'], 4)} "
                             f"s" for c, d in div]))
    else:
        blocks.append(Text(f"No run diverged ({len(MC_CONTROLLERS) * n} runs)."))
    # ------------------------------------------------------------ figures (shown before the
    # statistics: they float to the top of a page while the tables fill the rest)
    figures = []
    bands = {c: {**study_figures.mc_band_percentiles(_recorded(specs[c], n, ctx.duration)),
                 "nominal": study_figures.band_series(ctx.runs()[c])} for c in BAND_CONTROLLERS}
    figures.append(Figure(ctx.save_figure(study_figures.plot_mc_bands(bands), "mc_bands"),
                          f"The Monte Carlo runs over time ({n} plants each): percentile bands "
                          f"of the tracking error and the pump speed of "
                          f"{' and '.join(BAND_CONTROLLERS)}, with the nominal plant's run "
                          f"dashed."))
    figures.append(Figure(ctx.save_figure(study_figures.plot_mc_ecdf(rows), "mc_metrics_ecdf"),
                         "Empirical distribution functions of the three metrics per "
                         "controller over the Monte Carlo runs (dashed: median, dotted: 95th "
                         "percentile)."))
    figures.append(Figure(ctx.save_figure(study_figures.plot_mc_sensitivity(rows, dists),
                                         "mc_sensitivity"),
                         "$\\|e\\|_{\\max}$ of each run against each uncertain parameter, "
                         "every controller (same plants)."))
    return blocks[:head] + figures + blocks[head:]


#: The metrics' labels (inline markup).
LABELS = {"e_max_m": r"$\|e\|_{\max}$", "e_1_m_s": r"$\|e\|_{1}$", "e_s_m": r"$\|e\|_{s}$"}
#: Controllers whose Monte Carlo runs are rerun with their time histories for the bands.
BAND_CONTROLLERS = ("C1-high", "C2")


def _mm(v):
    """A tracking-error metric [m or m s] in the report's mm (mm s); None stays None."""
    return None if v is None else 1e3 * v


def _plain(text: str) -> str:
    """A statistics note in words (the study's notes write 'alpha/2', 'n=48')."""
    return (str(text).replace("distribution-free, ", "").replace("alpha", "α")
            .replace(">=", "at least").replace("<=", "at most"))


def _recorded(spec, n: int, duration):
    """The band series (:func:`eha_analysis.figures.studies.band_series`) of the study's runs
    ``0 .. n-1`` run again on the fast engine with their time histories (the study keeps
    metrics only): the same plants and noise, run by run; each run's record is dropped once
    its series is taken."""
    run = simulator("fast")
    for i in range(n):
        cfg, sensor, _, _ = spec.build(i)
        yield study_figures.band_series(run(cfg, spec.controller, gains=spec.gains,
                                            sensor=sensor, duration=duration))
