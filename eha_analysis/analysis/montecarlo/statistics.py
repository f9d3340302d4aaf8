"""Monte Carlo: the statistics of a study (quantiles with confidence intervals, bootstrap
means, Spearman correlations) and its summary.
"""

from __future__ import annotations

import numpy as np

#: Table 2 metrics summarised by the study (tracking_metrics keys).
METRICS = ("e_max_m", "e_1_m_s", "e_s_m")
METRIC_LABELS = {"e_max_m": "||e||_max [m]", "e_1_m_s": "||e||_1 [m s]", "e_s_m": "||e||_s [m]"}


BOOTSTRAP_RESAMPLES = 2000
CONFIDENCE = 0.95


def quantile_ci(x_sorted, q: float, conf: float = CONFIDENCE):
    """Distribution-free CI of the q-quantile from order statistics.

    Returns (lower, upper, coverage): [X_(l), X_(u)] with
    P(X_(l) <= xi_q <= X_(u)) = B(u-1) - B(l-1) >= conf for B the Bin(n, q) cdf;
    a bound that needs more runs is None.
    """
    from scipy.stats import binom

    n = len(x_sorted)
    a = (1.0 - conf) / 2.0
    cdf = binom.cdf(np.arange(n + 1), n, q)  # cdf[k] = P(K <= k)
    lo_ok = np.nonzero(cdf <= a)[0]  # candidates for l - 1
    hi_ok = np.nonzero(cdf >= 1.0 - a)[0]  # candidates for u - 1
    l = int(lo_ok[-1]) + 1 if len(lo_ok) else None
    u = int(hi_ok[0]) + 1 if len(hi_ok) else None
    if u is not None and u > n:
        u = None
    cov = (cdf[u - 1] if u else 1.0) - (cdf[l - 1] if l else 0.0)
    return (float(x_sorted[l - 1]) if l else None, float(x_sorted[u - 1]) if u else None,
            float(cov))


def bootstrap_mean_ci(x, seed, resamples=BOOTSTRAP_RESAMPLES, conf=CONFIDENCE):
    """Percentile-bootstrap CI of the mean (seeded: reproducible)."""
    x = np.asarray(x, float)
    n = len(x)
    if n < 2:
        return None, None
    rng = np.random.default_rng([int(seed), 0xB007])
    means = np.empty(resamples)
    block = max(1, 2_000_000 // n)
    for s in range(0, resamples, block):
        m = min(block, resamples - s)
        means[s:s + m] = x[rng.integers(0, n, (m, n))].mean(axis=1)
    a = (1.0 - conf) / 2.0
    lo, hi = np.quantile(means, [a, 1.0 - a])
    return float(lo), float(hi)


def _spearman(a, b):
    from scipy.stats import rankdata

    ra, rb = rankdata(a), rankdata(b)
    if np.std(ra) == 0 or np.std(rb) == 0:
        return None
    return float(np.corrcoef(ra, rb)[0, 1])


def physical_bounds(row: dict, spec) -> dict:
    """(``spec``: the study's :class:`~eha_analysis.analysis.montecarlo.spec.MonteCarloStudy`,
    not imported here, since spec imports this module's :data:`METRICS`.) Largest values the metrics of a run can take: a position error cannot exceed the
    stroke (x1 and x1d both lie in it) [m], its integral the stroke times the run [m s]."""
    stroke = float(row["params"].get("plant.stroke", spec.base.plant.stroke))
    length = spec.base.run_duration(spec.duration)
    return {"e_max_m": stroke, "e_1_m_s": stroke * length, "e_s_m": stroke}


def _outside_bounds(rows, spec) -> list:
    out = []
    for r in rows:
        for key, bound in physical_bounds(r, spec).items():
            if r[key] > bound * (1.0 + 1e-9):
                what = "the stroke times the run" if key == "e_1_m_s" else "the stroke"
                out.append({"i": r["i"], "metric": key, "value": r[key], "bound": bound,
                            "finding": f"run {r['i']}: {key} = {r[key]:.4g} exceeds {bound:.4g} "
                                       f"({what}): not a tracking error the plant can have "
                                       "(a damaged row or a defect); left out of the "
                                       "statistics"})
    return out


def summarize(rows, spec) -> dict:
    """Distribution of the Table 2 metrics, CIs, worst cases and rank correlations.

    A run whose metrics lie outside :func:`physical_bounds` (an error larger than the
    stroke) is a finding, listed under ``findings`` and left out of the statistics."""
    ok = [r for r in rows if r["status"] == "ok"]
    bad = [r for r in rows if r["status"] != "ok"]
    findings = _outside_bounds(ok, spec)
    odd = {f["i"] for f in findings}
    ok = [r for r in ok if r["i"] not in odd]
    out = {"controller": spec.controller, "n": spec.n, "n_done": len(rows), "n_ok": len(ok),
           "n_diverged": len(bad), "seed": int(spec.seed), "duration_s": spec.duration,
           "controller_model": spec.controller_model,
           "ci_method": {"quantiles": "order statistics (distribution-free, exact binomial "
                                      f"coverage >= {CONFIDENCE:.0%})",
                         "mean": f"percentile bootstrap, {BOOTSTRAP_RESAMPLES} resamples, "
                                 "seeded by the study seed"},
           "metrics": {}, "worst": {}, "sensitivity_spearman": {},
           "diverged": [{"i": r["i"], "t_diverged_s": r["t_diverged_s"], "params": r["params"],
                         "sensor_seed": r["sensor_seed"]} for r in bad],
           "findings": findings, "n_outside_bounds": len(odd)}
    paths = [d.path for d in spec.dists]
    for key in METRICS:
        if not ok:
            break
        x = np.array([r[key] for r in ok], float)
        xs = np.sort(x)
        med = quantile_ci(xs, 0.5)
        p95 = quantile_ci(xs, 0.95)
        mlo, mhi = bootstrap_mean_ci(x, spec.seed)
        out["metrics"][key] = {
            "unit": METRIC_LABELS[key].split("[")[1].rstrip("]"),
            "mean": float(x.mean()), "mean_ci95": [mlo, mhi],
            "std": float(x.std(ddof=1)) if len(x) > 1 else None,
            "min": float(xs[0]), "median": float(np.median(x)), "median_ci95": list(med[:2]),
            "p95": float(np.quantile(x, 0.95)), "p95_ci95": list(p95[:2]),
            "max": float(xs[-1])}
        w = max(ok, key=lambda r: (r[key], -r["i"]))
        out["worst"][key] = {"i": w["i"], "value": w[key], "params": w["params"],
                             "sensor_seed": w["sensor_seed"]}
        out["sensitivity_spearman"][key] = {
            p: _spearman([r["params"][p] for r in ok], x) for p in paths} if len(ok) > 2 else {}
    return out


def format_summary(s: dict) -> str:
    """Human-readable summary (the CLI's text output)."""
    lines = [f"Monte Carlo {s['controller']}: {s['n_done']}/{s['n']} runs, {s['n_ok']} ok, "
             f"{s['n_diverged']} diverged (seed {s['seed']}, controller model "
             f"{s['controller_model']})"]
    lines += [f"finding: {f['finding']}" for f in s.get("findings", [])[:10]]
    if s["metrics"]:
        lines.append(f"{'metric':<14} {'median':>10} {'95% CI':>23} {'p95':>10} {'95% CI':>23} "
                     f"{'max':>10} {'mean':>10}")

        def f(v):
            return "n/a" if v is None else f"{v:.3e}"
        for key, m in s["metrics"].items():
            lines.append(f"{METRIC_LABELS[key]:<14} {m['median']:>10.3e} "
                         f"{'[' + f(m['median_ci95'][0]) + ', ' + f(m['median_ci95'][1]) + ']':>23}"
                         f" {m['p95']:>10.3e} "
                         f"{'[' + f(m['p95_ci95'][0]) + ', ' + f(m['p95_ci95'][1]) + ']':>23}"
                         f" {m['max']:>10.3e} {m['mean']:>10.3e}")
        lines.append(f"CIs: quantiles {s['ci_method']['quantiles']}; mean "
                     f"{s['ci_method']['mean']}.")
        for key, w in s["worst"].items():
            ps = ", ".join(f"{k}={v:.4g}" for k, v in w["params"].items())
            lines.append(f"worst {key}: run {w['i']} = {w['value']:.3e} ({ps}; sensor seed "
                         f"{w['sensor_seed']})")
        sens = s["sensitivity_spearman"].get("e_max_m") or {}
        top = sorted(((abs(v), k, v) for k, v in sens.items() if v is not None), reverse=True)[:3]
        if top:
            lines.append("largest rank correlations with e_max: "
                         + ", ".join(f"{k} {v:+.2f}" for _, k, v in top))
    for d in s["diverged"][:10]:
        lines.append(f"diverged: run {d['i']} at t = {d['t_diverged_s']:.4f} s")
    for p in s.get("figures", []):
        lines.append(f"figure: {p}")
    return "\n".join(lines)
