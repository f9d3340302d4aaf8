"""Table 2: a verdict per cell (:func:`assess`, an :class:`Assessment`) and the entry
point :func:`run_table2`.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from eha_analysis.analysis import events, x5_fraction
from eha_analysis.analysis.table2.metrics import (
    FACTOR,
    KEYS,
    NOISE_SEEDS,
    PERTURBATIONS,
    VERDICTS,
    _div,
    energy_columns,
    extra_rows,
    fast_run,
    perturbed_metrics,
    ranking,
    run_all,
    spread,
    table2,
    within,
)
from eha_analysis.analysis.table2.signals import (
    error_by_window,
    event_windows,
    oscillation,
    pre_move,
)
from eha_analysis.core.params import Config, PlantParams, allows
from eha_analysis.infra.parallel import progress_bar
from eha_analysis.infra.units import fmt, fmt_quantity
from eha_analysis.simulation.controllers import paper_gains
from eha_analysis.simulation.run import simulate as simulate_any
from eha_analysis.simulation.run import simulator
from eha_analysis.simulation.sensors import SensorParams


def run_table2(cfg: Config | None = None, engine="fast", duration=None,
               progress=False, controllers=()) -> "Assessment":
    """Table 2 on ``cfg``: the five controllers run and every cell given a verdict.

    Parameters
    ----------
    cfg : Config, optional
        Default: the paper preset.
    engine : str
        ``"fast"`` (default) or ``"python-control"`` for the five runs (the
        diagnostic runs always use the fast engine, bitwise the same).
    duration : float, optional
        Run length [s] (default: the whole scenario).
    progress : bool or None
        Progress bars on stderr (None: on a terminal only).
    controllers : sequence, optional
        Controllers beside the paper's, on the same scenario (``extra_rows``: ours only,
        no verdict): names or specs of user controllers, ``UserController`` objects, or
        python-control LTI systems (``ct.StateSpace`` / ``ct.TransferFunction``, continuous
        ones discretised at the loop's sample time), as :func:`eha_analysis.simulate`
        takes them.

    Returns
    -------
    Assessment
        ``rows`` (ours, the paper's, ratios, verdicts, pre-move and retraction
        numbers), ``cells`` (the evidence per cell), ``ranking``.

    Examples
    --------
    >>> import eha_analysis as eha
    >>> t2 = eha.run_table2()
    >>> t2.rows[2]["controller"], t2.rows[2]["verdict"]["e_max_m"]
    ('C2', 'matches')
    """
    cfg = Config() if cfg is None else cfg
    runs = run_all(cfg, duration=duration, progress=progress, run=simulator(engine))
    a = assess(cfg, runs, progress=progress)
    extra = {}
    for c in controllers:
        res = simulate_any(cfg, c, engine=engine, duration=duration)
        extra[res.controller] = res
    if extra:
        a.extra = extra_rows(cfg, extra)
    return a


@dataclass
class Diagnostic:
    """One measured diagnostic: a run with one change, or a mechanism checked on a run."""

    name: str
    change: str
    metrics: dict = field(default_factory=dict)
    values: dict = field(default_factory=dict)
    #: The cells ("controller.metric", e.g. "C4.e_max_m") whose value chose the change (a
    #: parameter fitted to them): a fit reproduces the number it was fitted to, so it is a
    #: lead for those cells, not evidence (:func:`_cell`).
    fitted_to: tuple = ()


@dataclass
class CellVerdict:
    """The verdict on one Table 2 cell (controller x metric) and its evidence."""

    controller: str
    metric: str
    ours: float
    paper: float
    ratio: float
    verdict: str
    diagnostic: str | None
    text: str
    #: What the runs show about this cell and the verdict's reason, without the row
    #: diagnostics (the report gives those once per row): inline markup.
    evidence: str = ""
    #: {row diagnostic: {metric: ours / paper}} of this cell's row.
    row_ratios: dict = field(default_factory=dict)


@dataclass
class Assessment:
    """Table 2 with a verdict per cell, the pre-move behaviour and the retraction's oscillation.

    Parameters
    ----------
    rows : list of dict
        :func:`table2` rows, each with ``verdict`` {metric: verdict},
        ``pre_move`` (:func:`pre_move`, our reading), ``pre_move_literal``
        (the same with the disturbances from t = 0) and ``retraction``
        (:func:`oscillation`).
    cells : list of CellVerdict
        The evidence and verdict of every cell.
    ranking : dict
        The paper's ranking claims checked on our rows (:func:`ranking`).
    diagnostics : dict of Diagnostic
        Every row diagnostic (``knobs`` names those of each row).
    variants : list of dict
        C2 and C2-plain (without robust terms) on both readings of the
        scenario: metrics, where ||e||_max is reached and the pre-move numbers.
    onset_s : float
        When the scenario's disturbances begin [s] (``scenario.onset.time``).
    move_s : float
        When the reference starts to move [s].
    extra : list of dict
        Rows of controllers that are not in the paper (user controllers,
        :func:`extra_rows`): ours only, no paper value or verdict.
    perturbations : dict
        ``{controller: {perturbation: metrics}}`` (:func:`perturbed_metrics`).
    knobs : dict
        ``{controller: [names of its row diagnostics]}`` (entries of ``diagnostics``).

    Examples
    --------
    >>> import eha_analysis as eha
    >>> t2 = eha.run_table2(duration=2.0)
    >>> sum(t2.counts().values())
    15
    """

    rows: list
    cells: list
    ranking: dict
    diagnostics: dict
    variants: list
    onset_s: float
    move_s: float
    #: Rows of controllers that are not in the paper (user controllers, :func:`extra_rows`):
    #: ours only, no paper value or verdict; printed below the paper's rows.
    extra: list = field(default_factory=list)
    #: {controller: {perturbation: metrics}} (:func:`perturbed_metrics`).
    perturbations: dict = field(default_factory=dict)
    #: {controller: [names of its row diagnostics]} (the entries of ``diagnostics``).
    knobs: dict = field(default_factory=dict)

    def counts(self) -> dict:
        """Number of cells per verdict."""
        return {v: sum(c.verdict == v for c in self.cells) for v in VERDICTS}

    def to_dict(self) -> dict:
        """The assessment as plain JSON-able data (``table2 --json``)."""
        return {"rows": self.rows, "ranking": self.ranking,
                "cells": [dataclasses.asdict(c) for c in self.cells],
                "verdict_counts": self.counts(),
                "diagnostics": {k: dataclasses.asdict(d) for k, d in self.diagnostics.items()},
                "variants": self.variants, "onset_s": self.onset_s, "move_s": self.move_s,
                "extra_rows": self.extra, "perturbations": self.perturbations,
                "row_diagnostics": self.knobs,
                "rules": {"matches": f"ours within a factor {FACTOR:g} of the paper's (e_s: "
                                     f"its whole spread over the perturbations)",
                          "explained": f"one named change of one assumption brings every cell "
                                       f"of the row within {FACTOR:g}x together, at least "
                                       f"one of them a cell it was not fitted to",
                          "partly explained": f"a row diagnostic not fitted to this cell "
                                              f"brings it within {FACTOR:g}x but leaves "
                                              f"another cell of the row outside",
                          "leads": "a change fitted to a cell never counts for that cell: "
                                   "it is named as a lead and the cell stays open",
                          "inconclusive": f"e_s only: its spread straddles {FACTOR:g}x",
                          "open": "none of these",
                          "perturbations": list(PERTURBATIONS)}}


def literal(cfg: Config) -> Config:
    """``cfg`` with the load and mismatch terms read literally, acting from t = 0."""
    return cfg.with_overrides({"scenario": {"onset": {"time": 0.0}}})


def _td_lag(cfg: Config, run, h0: float) -> dict:
    """The ADRC's tracking-differentiator lag: fhan with filter factor h0 is, in its linear
    zone, the critically damped filter v1'' = -(v1 - x1d)/h0^2 - 2 v1'/h0, which lags a
    slowly varying reference by 2 h0 x1d'. Predicted ||e||_max = 2 h0 max|x1d'| and
    ||e||_1 = 2 h0 * integral |x1d'| dt (the distance travelled)."""
    v = np.asarray(run.signals["v1d"], float)
    t = np.asarray(run.time, float)
    dist = float(np.sum(0.5 * (np.abs(v[1:]) + np.abs(v[:-1])) * np.diff(t)))
    return {"e_max_m": 2.0 * h0 * float(np.max(np.abs(v))), "e_1_m_s": 2.0 * h0 * dist,
            "distance_m": dist, "peak_speed_m_s": float(np.max(np.abs(v)))}


def assess(cfg: Config, runs: dict, diag_run=None, progress=None) -> Assessment:
    """Verdicts for every Table 2 cell of ``runs`` (from :func:`run_all`) with their diagnostics.

    ``diag_run`` (default: the fast engine) runs the diagnostics; its
    arguments are those of :func:`eha_analysis.simulation.closedloop.simulate`.
    """

    run = diag_run or fast_run()
    rows = table2(runs)
    by = {r["controller"]: r for r in rows}
    T = min(r["duration_s"] for r in rows) if rows else cfg.simulation.duration
    t_move = cfg.scenario.trajectory.t_extend
    diag: dict = {}
    jobs = []  # (key, cfg, controller, kwargs)
    lit = literal(cfg)
    names = [r["controller"] for r in rows]
    for n in names + ["C2-plain"]:
        jobs.append((("literal", n), lit, n, {"duration": min(T, lit.simulation.duration)}))
    jobs.append((("ours", "C2-plain"), cfg, "C2-plain", {"duration": T}))
    dp = (cfg.plant.D_p * by["C4"]["e_max_m"] / by["C4"]["paper"]["e_max_m"]
          if "C4" in by else 0.0)
    if dp > 0 and allows(PlantParams, "D_p", dp):  # a short run implies no plausible D_p
        jobs.append((("C4-Dp", dp), cfg.with_overrides({"plant": {"D_p": dp}}), "C4",
                     {"duration": T}))
    g5 = paper_gains("C5")
    h0_fit = {}
    if "C5" in by and all(by["C5"]["ratio"][k] > 0 for k in ("e_max_m", "e_1_m_s")):
        for key in ("e_max_m", "e_1_m_s"):
            # the TD lag is proportional to h0: the h0 at which it equals the paper's value
            h0 = g5.h0 / by["C5"]["ratio"][key]
            h0_fit[key] = h0
            jobs.append((("C5-h0", key), cfg, "C5",
                         {"gains": dataclasses.replace(g5, h0=h0), "duration": T}))
    for n in names:
        for seed in NOISE_SEEDS:
            jobs.append((("noise", n, seed), cfg, n,
                         {"sensor": SensorParams(**{**NOISE_CHECK, "seed": seed}),
                          "duration": T}))
    done = {}
    for key, c, n, kw in progress_bar(jobs, desc="diagnostic runs", unit="run",
                                      progress=progress):
        done[key] = run(c, n, **kw)
    knobs = _row_diagnostics(cfg, by, runs, done, h0_fit, T)
    for ks in knobs.values():
        diag.update({d.name: d for d in ks})
    pert = perturbed_metrics(runs, {(k[1], k[2]): v for k, v in done.items()
                                    if k[0] == "noise"})
    spr = spread(pert)

    # ---- pre-move behaviour and the C2 variants
    for r in rows:
        n = r["controller"]
        r["pre_move"] = pre_move(runs[n], t_move)
        r["pre_move"]["over_e_max"] = (r["pre_move"]["z1_max_m"] / r["e_max_m"]
                                       if r["e_max_m"] > 0 else 0.0)
        r["pre_move_literal"] = pre_move(done[("literal", n)], t_move)
        r["retraction"] = oscillation(runs[n], cfg)
        r["energy"] = energy_columns(runs[n])
    variants = []
    for label, reading, res in (("C2", "ours", runs.get("C2")),
                                ("C2-plain", "ours", done[("ours", "C2-plain")]),
                                ("C2", "literal", done.get(("literal", "C2"))),
                                ("C2-plain", "literal", done[("literal", "C2-plain")])):
        if res is None:
            continue
        m = res.metrics()
        z = np.abs(res.z1)
        variants.append({"controller": label, "reading": reading,
                         "robust_terms": bool(res.gains.robust),
                         "e_max_m": m["e_max_m"], "e_max_at_s": float(res.time[int(np.argmax(z))]),
                         "e_1_mm_s": m["e_1_mm_s"], "e_s_m": m["e_s_m"],
                         "e_max_after_move_m": float(np.max(z[res.time >= t_move], initial=0.0)),
                         "pre_move": pre_move(res, t_move)})

    # ---- per-cell verdicts
    cells = []
    for r in rows:
        n = r["controller"]
        r["verdict"] = {}
        r["spread"] = spr[n]
        for key in KEYS:
            cell = _cell(cfg, n, key, r, by, runs, knobs, spr, T)
            r["verdict"][key] = cell.verdict
            cells.append(cell)
    return Assessment(rows, cells, ranking(rows, pert), diag, variants, cfg.scenario.onset.time,
                      t_move, perturbations=pert,
                      knobs={n: [d.name for d in ks] for n, ks in knobs.items()})


def _row_diagnostics(cfg, by, runs, done, h0_fit, T) -> dict:
    """{controller: [Diagnostic]}: the named one-assumption changes run for each row (the
    whole row's metrics in each). C4: the D_p its ||e||_max implies; C5: the TD filter factor
    h0 that matches its ||e||_max, and the one that matches its ||e||_1; C1-high and C1-low:
    the fraction of x5-hat fitted to both rows (:mod:`eha_analysis.analysis.x5_fraction`) and
    sensor noise (:data:`NOISE_CHECK`, seed 1)."""
    out = {}
    dp_run = next(((k, v) for k, v in done.items() if k[0] == "C4-Dp"), None)
    if dp_run is not None:
        (_, dp), res = dp_run
        tail = float(np.max(np.abs(res.z1[res.time >= res.time[-1] - 2.0])))
        out["C4"] = [Diagnostic(DP_DIAGNOSTIC,
                                f"$D_{{p}}$ = {fmt_quantity(dp, 'm^3/rad')} (ours "
                                f"{fmt_quantity(cfg.plant.D_p, 'm^3/rad')}): the value at which "
                                f"C4's {LABEL['e_max_m']} would equal the paper's if it scaled "
                                f"exactly as $1/D_{{p}}$ (fitted to that cell)", res.metrics(),
                                {"D_p_m3_rad": dp, "tail_max_m": tail},
                                fitted_to=("C4.e_max_m",))]
    g5 = paper_gains("C5")
    for key, h0 in h0_fit.items():
        out.setdefault("C5", []).append(Diagnostic(
            f"C5 with $h_{{0}}$ = {fmt_quantity(h0, 's')}",
            f"$h_{{0}}$ = {fmt_quantity(h0, 's')} (ours {fmt_quantity(g5.h0, 's')}, the paper's "
            f"$h$): the filter factor at which the tracking differentiator's lag equals the "
            f"paper's {LABEL[key]}",
            done[("C5-h0", key)].metrics(),
            {"h0_s": h0, "fitted_to": key, "predicted_lag": _td_lag(cfg, runs["C5"], g5.h0)},
            fitted_to=(f"C5.{key}",)))
    c1 = [n for n in x5_fraction.ROWS if n in by]
    if len(c1) == len(x5_fraction.ROWS) and all(by[n]["e_max_m"] > 0 for n in c1):
        xd = x5_fraction.diagnostic(cfg, duration=T)
        for n in c1:
            out.setdefault(n, []).append(Diagnostic(
                f"C1 with {fmt(100 * xd['fraction'], 3)} % of $\\hat{{x}}_{{5}}$",
                f"the law of eq. (17) compensates a fraction {fmt(xd['fraction'], 4)} of "
                f"$\\hat{{x}}_{{5}}$ (C1: 1), fitted to the {LABEL['e_max_m']} and "
                f"{LABEL['e_1_m_s']} cells of both C1 rows", xd["metrics"][n],
                {k: v for k, v in xd.items() if k not in ("metrics", "calibration")},
                fitted_to=tuple(f"{c}.{m}_m" if m == "e_max" else f"{c}.{m}_m_s"
                                for c, m in (cell.split(".") for cell in
                                             x5_fraction.FIT_CELLS))))
    for n in c1:
        if ("noise", n, NOISE_SEEDS[0]) in done:
            out.setdefault(n, []).append(Diagnostic(
                f"{n} with sensor noise", f"sensor noise of standard deviation "
                                          f"{fmt_quantity(NOISE_CHECK['noise_x1'], 'm')}, "
                                          f"{fmt_quantity(NOISE_CHECK['noise_x2'], 'm/s')}, "
                                          f"{fmt_quantity(NOISE_CHECK['noise_P'], 'Pa')} (seed "
                                          f"{NOISE_SEEDS[0]})",
                done[("noise", n, NOISE_SEEDS[0])].metrics()))
    return out


#: The name of C4's row diagnostic (its row run at the D_p its ||e||_max implies).
DP_DIAGNOSTIC = r"C4 at the $D_{p}$ its $\|e\|_{\max}$ implies"
#: Sensor noise of the check that noise does not explain the C1 ||e||_1 gap (1 um, 0.1 mm/s, 2 kPa).
NOISE_CHECK = {"noise_x1": 1e-6, "noise_x2": 1e-4, "noise_P": 2e3, "seed": 1}

#: The metrics in the report's inline markup (LaTeX math); :func:`eha_analysis.infra.units.plain_text`
#: turns them into plain text for the command line.
LABEL = {"e_max_m": r"$\|e\|_{\max}$", "e_1_m_s": r"$\|e\|_{1}$", "e_s_m": r"$\|e\|_{s}$"}


def _fmt(key, v):
    return fmt_quantity(v, "m s" if key == "e_1_m_s" else "m")


def _shape(cfg, run, key, r, T) -> str:
    """What our run shows about one metric, from the run itself (no diagnostic run)."""
    z = np.abs(np.asarray(run.z1, float))
    t = np.asarray(run.time, float)
    if key == "e_max_m":
        win = error_by_window(cfg, run)
        at = float(t[int(np.argmax(z))])
        near = [lo for lo, _ in event_windows(cfg) if lo <= at < lo + 1.0]
        where = (" (at the load step)" if near and near[0] == cfg.scenario.load.t_switch else
                 f" (within 1 s of the event at {fmt(near[0], 3)} s)" if near else
                 " (away from the events)")
        return (f"Our maximum is reached at {fmt(at, 4)} s{where}; away from the events (1 s "
                f"after each) $|z_{{1}}|$ stays below {_fmt(key, win['smooth_m'])}.")
    if key == "e_1_m_s":
        f_ours = _div(r["e_1_m_s"], r["duration_s"] * r["e_max_m"])
        f_pap = _div(r["paper"]["e_1_m_s"], T * r["paper"]["e_max_m"])
        return (f"Our mean $|z_{{1}}|$ is {fmt(100 * f_ours, 2)} % of our maximum, the paper's "
                f"values give {fmt(100 * f_pap, 2)} % ($\\|e\\|_{{1}}/(T\\|e\\|_{{\\max}})$): "
                + ("our error is concentrated in short transients at the events, the paper's "
                   "stays nearer its peak through the run." if f_ours < 0.5 * f_pap else
                   "the error is spread over the run about as in the paper."))
    tail = z[t >= t[-1] - 2.0]
    hinge = tail.max() > 3 * max(tail.min(), 1e-300)
    return (f"$\\|e\\|_{{s}}$ is $|z_{{1}}|$ at the last sample ({fmt(T, 3)} s, at rest after "
            f"the retraction); over the last 2 s our error lies between {_fmt(key, tail.min())} "
            f"and {_fmt(key, tail.max())} ($e_{{F}}$), so the value "
            f"{'hinges' if hinge else 'does not hinge'} on the instant.")


def _side(lo, hi) -> str:
    """Where the ratio range [lo, hi] lies against the factor: within, below, above or
    straddling it."""
    if 1.0 / FACTOR <= lo and hi <= FACTOR:
        return "within"
    if hi < 1.0 / FACTOR:
        return "below"
    if lo > FACTOR:
        return "above"
    return "straddles"


def _cell(cfg, n, key, r, by, runs, knobs, spr, T) -> CellVerdict:
    """The verdict of one cell (module docstring) with its evidence."""
    ours, paper, ratio = r[key], r["paper"][key], r["ratio"][key]
    head = (f"{n} {LABEL[key]}: ours {_fmt(key, ours)}, paper {_fmt(key, paper)} (ratio "
            f"{fmt(ratio, 3)})")

    ratios = {d.name: {k: _div(d.metrics[k], r["paper"][k]) for k in KEYS}
              for d in knobs.get(n, [])}
    rows_text = ""
    if ratios:
        rows_text = (" Row diagnostics (one change each, the whole row; ratios ours/paper): "
                     + "; ".join(f"{nm}: " + ", ".join(f"{LABEL[k]} {fmt(q[k], 3)}"
                                                       for k in KEYS)
                                 for nm, q in ratios.items()) + ".")

    def cell(verdict, name, text, why):
        return CellVerdict(n, key, ours, paper, ratio, verdict, name,
                           f"{head}. {text}{rows_text if verdict != 'matches' else ''} {why}",
                           f"{text} {why}", ratios)

    lo, hi = spr.get(n, {}).get(key, (ours, ours))
    rlo, rhi = _div(lo, paper), _div(hi, paper)
    text = _evidence(cfg, n, key, r, by, runs, {d.name: d for d in knobs.get(n, [])}, T)
    if key == "e_s_m":
        text += (f" $\\|e\\|_{{s}}$ is one sample: over the perturbations (a one-sample time "
                 f"shift either way, sensor noise with seeds {NOISE_SEEDS[0]} and "
                 f"{NOISE_SEEDS[1]}) it lies between {_fmt(key, lo)} and {_fmt(key, hi)} "
                 f"(ratios {fmt(rlo, 3)} to {fmt(rhi, 3)}).")
        if _side(rlo, rhi) == "straddles":
            return cell("inconclusive", None, text, f"That spread straddles {FACTOR:g}× of the "
                                                    f"paper's value.")
    if within(ratio) and (key != "e_s_m" or _side(rlo, rhi) == "within"):
        return cell("matches", None, text, f"Within {FACTOR:g}× of the paper's.")
    diags = {d.name: d for d in knobs.get(n, [])}

    def fitted(nm, k):
        return f"{n}.{k}" in diags[nm].fitted_to

    # a change fitted to a cell reproduces it by construction: it counts for the cells it
    # was not fitted to (explained: the whole row within, one of them a prediction)
    full = [nm for nm, q in ratios.items() if all(within(q[k]) for k in KEYS)
            and any(not fitted(nm, k) for k in KEYS)]
    if full:
        return cell("explained", full[0], text, f"{full[0]} brings every cell of the row "
                                                f"within {FACTOR:g}×.")
    part = [nm for nm, q in ratios.items() if within(q[key]) and not fitted(nm, key)]
    if part:
        q = ratios[part[0]]
        off = [k for k in KEYS if not within(q[k])]
        return cell("partly explained", part[0], text, (
            f"{part[0]} brings this cell to {fmt(q[key], 3)}× but leaves "
            + " and ".join(f"{LABEL[k]} at {fmt(q[k], 3)}×" for k in off)
            + ": one change does not fix the row."))
    leads = [nm for nm, q in ratios.items() if within(q[key]) and fitted(nm, key)]
    if leads:
        q = ratios[leads[0]]
        return cell("open", None, text, (
            f"A lead, not an explanation: {leads[0]} was fitted to this cell and brings it "
            f"to {fmt(q[key], 3)}× (a fitted parameter reproduces the number it is fitted "
            f"to); no change we did not fit brings it within {FACTOR:g}×."))
    return cell("open", None, text, f"No row diagnostic brings it within {FACTOR:g}×.")


def _evidence(cfg, n, key, r, by, runs, knobs, T) -> str:
    """What our runs show about one cell: its shape and the mechanisms we measured."""
    ours, paper = r[key], r["paper"][key]
    lab = LABEL[key]
    if n == "C2":
        return ("C2 is the backstepping law with its robust terms and without observer "
                "compensation (our reading of section 3.1).")
    dpk = knobs.get(DP_DIAGNOSTIC)
    if n == "C4" and dpk is not None:
        m, dp = dpk.metrics, dpk.values["D_p_m3_rad"]
        kP = paper_gains("C4").kP
        if key == "e_max_m":
            return (f"The PID acts on the pump speed, so its position-loop gain is "
                    f"$k_{{P}} D_{{p}}/A_{{1}}$ = {fmt(kP * cfg.plant.D_p / cfg.plant.A_1, 3)} "
                    f"1/s with our $D_{{p}}$ = {fmt_quantity(cfg.plant.D_p, 'm^3/rad')}, which "
                    f"the paper does not give; $\\|e\\|_{{\\max}}$ scales as $1/D_{{p}}$, and the "
                    f"paper's value implies $D_{{p}}$ = {fmt_quantity(dp, 'm^3/rad')}.")
        if key == "e_1_m_s":
            return _shape(cfg, runs[n], key, r, T)
        return (f"At rest after the retraction the PID's integrator ($k_{{i}}$ = "
                f"{fmt(paper_gains('C4').ki, 3)}) pulls $z_{{1}}$ back; at the implied "
                f"$D_{{p}}$ it is at most {_fmt(key, dpk.values['tail_max_m'])} over the last "
                f"2 s.")
    if n == "C5" and key in ("e_max_m", "e_1_m_s"):
        g5 = runs[n].gains
        pred = _td_lag(cfg, runs[n], g5.h0)
        rel = _div(pred[key], ours) - 1
        text = (f"The tracking differentiator (fhan, filter factor $h_{{0}}$ = {g5.h0:g} s, our "
                f"reading of the paper's $h$) lags the reference by "
                f"$2 h_{{0}} \\dot{{x}}_{{1d}}$; that predicts our {lab}, "
                f"{_fmt(key, pred[key])}, within {fmt(100 * abs(rel), 2)} % (the ESO and the "
                f"feedback barely matter): a cause of our value, not of the paper's.")
        if key == "e_1_m_s":
            text += (f" The paper's $\\|e\\|_{{1}}/\\|e\\|_{{\\max}}$ is "
                     f"{fmt(r['paper']['e_1_m_s'] / r['paper']['e_max_m'], 3)} s against "
                     f"{fmt(_div(pred['distance_m'], pred['peak_speed_m_s']), 3)} s for a pure "
                     f"lag on our trajectory (distance/peak speed): the paper's trajectory (only "
                     f"described, Figure 3) would have a lower peak speed for its distance.")
        return text
    if n == "C5":
        return (f"At rest the ADRC's ESO acts as an integrator and drives $z_{{1}}$ to "
                f"{_fmt(key, ours)} by $t$ = {fmt(T, 3)} s ($e_{{F}}$, the maximum over the "
                f"last 2 s, is {_fmt(key, r['e_F_m'])}). Nothing in our model leaves the "
                f"paper's {_fmt(key, paper)} at rest; the paper's ESO and feedback gains are "
                f"not given.")
    shape = _shape(cfg, runs[n], key, r, T)
    if key == "e_1_m_s":
        d = _td_lag(cfg, runs[n], 0.0)["distance_m"]
        shape += (f" A one-sample offset between the piston and the reference (a logger one "
                  f"sample off) adds about distance × dt = {_fmt(key, d * cfg.simulation.dt)} "
                  f"to $\\|e\\|_{{1}}$ (the perturbations' spread).")
    hi = by.get("C1-high")
    if n == "C1-low" and key == "e_max_m" and hi is not None:
        win, wh = error_by_window(cfg, runs[n]), error_by_window(cfg, runs["C1-high"])
        return (f"Away from the scenario's events ({events.TRACKING_SETTLE_S:g} s after the "
                f"move's start, the load step and the shock) C1-low's max $|z_{{1}}|$ is "
                f"{fmt(_div(win['smooth_m'], wh['smooth_m']), 3)}× C1-high's "
                f"({_fmt(key, win['smooth_m'])} against {_fmt(key, wh['smooth_m'])}), the "
                f"paper's $\\|e\\|_{{\\max}}$ ratio is "
                f"{fmt(r['paper']['e_max_m'] / hi['paper']['e_max_m'], 3)}×; at the events the "
                f"ratio is {fmt(_div(win['events_m'], wh['events_m']), 3)}× and our maxima are "
                f"set there.")
    if n == "C1-low" and key == "e_s_m" and hi is not None:
        return shape + (f" C1-high ends at {_fmt(key, hi['e_s_m'])}, so the lower gains leave "
                        f"{fmt(_div(ours, hi['e_s_m']), 3)}× its final error (the paper: "
                        f"{fmt(_div(paper, hi['paper']['e_s_m']), 3)}×).")
    return shape
