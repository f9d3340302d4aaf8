"""Table 2: all five controllers on the paper scenario, beside the paper's values, with verdicts.

:func:`run_all` runs the controllers, :func:`table2` builds the rows (our
metrics, the paper's, the ratio ours/paper), :func:`ranking` checks the
ranking the paper claims, and :func:`assess` gives every cell a verdict from
measured diagnostics:

``matches``
    ours is within a factor :data:`FACTOR` (1.25) of the paper's (for ||e||_s,
    one sample, its whole spread over :data:`PERTURBATIONS` is);
``explained``
    one named change of one assumption (a *row diagnostic*: a run of the
    whole row with that change) brings every cell of the row within that
    factor together;
``partly explained``
    a row diagnostic brings this cell within the factor but leaves another
    cell of the row outside it (both numbers are given);
``inconclusive``
    ||e||_s only: its spread over the perturbations straddles the factor;
``open``
    none of these; the evidence gathered is given with the verdict.

A cause that predicts *our* value (the ADRC's tracking-differentiator lag
predicts C5's ||e||_max within 0.14 %) says why our cell is where it is, not
why the paper's is elsewhere: it is evidence, not a verdict. A diagnostic that
shows a cause the paper's own data implies would explain a cell; none of ours
does (C4's D_p is implied by the paper's ||e||_max but fixes that cell only).

Rankings (:func:`robust_claim`) are claims about the order of the rows: one
holds only if it holds under every perturbation of :data:`PERTURBATIONS` (a
one-sample time shift either way, sensor noise with two seeds) and with each
cell moved to the end of its spread that works against it; it fails only if
it fails under all of them and with each cell moved in its favour; otherwise
it is ``inconclusive``, with the perturbation that flips it.

:func:`assess` also measures what happens before the move (the pre-move
maximum of |z1| and the pump-speed swing of every controller, on our reading
of the scenario and on the literal one, :class:`~eha_analysis.core.params.OnsetParams`),
C2 without its robust terms (``C2-plain``), and whether any controller's pump
speed oscillates in the retraction (a limit cycle, :func:`oscillation`).
Diagnostic runs use the fast engine (:mod:`eha_analysis.simulation.engine`), which is
bitwise equal to the python-control path.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

from eha_analysis.analysis import events, x5_fraction
from eha_analysis.analysis.printed import TABLE2, paper_row
from eha_analysis.simulation.energy import MotorParams, run_energy
from eha_analysis.core.params import Config, PlantParams, allows
from eha_analysis.core.scenario import reference_array, scenario_vector
from eha_analysis.infra.parallel import progress_bar
from eha_analysis.infra.units import fmt, fmt_quantity
from eha_analysis.simulation.controllers import CONTROLLERS, controller_name, paper_gains
from eha_analysis.simulation.results import tracking_metrics
from eha_analysis.simulation.run import simulator
from eha_analysis.simulation.sensors import SensorParams

KEYS = ("e_max_m", "e_1_m_s", "e_s_m")
#: Our value within this factor of the paper's: ``matches``; a row diagnostic that brings
#: every cell of the row within it: ``explained`` (ours: a quarter either way, while the
#: trajectory, the shock and D_p are our assumptions; C2's row agrees within 9 %).
FACTOR = 1.25
VERDICTS = ("matches", "explained", "partly explained", "inconclusive", "open")
#: The perturbations rankings must survive and over which each cell's spread is taken.
PERTURBATIONS = ("nominal", "time shift -1 sample", "time shift +1 sample", "noise seed 1",
                 "noise seed 2")
#: Seeds of the sensor-noise perturbations (sensor noise :data:`NOISE_CHECK`).
NOISE_SEEDS = (1, 2)
#: Oscillation index [rad/s] above which the retraction's pump speed counts as a limit
#: cycle, as a fraction of the feedforward pump speed at the reference's peak speed.
LIMIT_CYCLE_FRACTION = 0.02

#: The paper's Table 2 (section 3.2): (||e||_max [m], ||e||_1 as printed, ||e||_s [m]), from
#: :mod:`eha_analysis.analysis.printed` (its tokens checked against the paper's text). The
#: ||e||_1 column is read as mm s (see :func:`eha_analysis.simulation.results.tracking_metrics`).
PAPER_TABLE2 = TABLE2


def fast_run():
    """The fast engine's ``simulate`` (the diagnostics' runner)."""
    return simulator("fast")


def run_all(cfg: Config, controllers=CONTROLLERS, duration=None, progress=None, run=None):
    """Run each controller (paper gains) on ``cfg``; returns {name: RunResult}.

    ``run``: a ``simulate`` function (default: the python-control reference,
    :func:`eha_analysis.simulation.run.simulator`); ``progress``: None = a bar
    on a terminal, True = always, False = never.
    """
    run = run or simulator("python-control")
    out = {}
    for name in progress_bar(controllers, desc="closed-loop runs", unit="run",
                             progress=progress):
        out[name] = run(cfg, name, duration=duration)
    return out


def run_table2(cfg: Config | None = None, engine="fast", duration=None,
               progress=False) -> "Assessment":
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

    Returns
    -------
    Assessment
        ``rows`` (ours, the paper's, ratios, verdicts, pre-move and retraction
        numbers), ``cells`` (the evidence per cell), ``ranking``.

    Examples
    --------
    >>> import eha_analysis as eha
    >>> t2 = eha.table2()
    >>> t2.rows[2]["controller"], t2.rows[2]["verdict"]["e_max_m"]
    ('C2', 'matches')
    """
    cfg = Config() if cfg is None else cfg
    runs = run_all(cfg, duration=duration, progress=progress, run=simulator(engine))
    return assess(cfg, runs, progress=progress)


def row(name, metrics) -> dict:
    """One Table 2 row: our metrics (SI), the paper's, and the ratio ours/paper."""
    paper = paper_row(name)
    return {"controller": name, **{k: metrics[k] for k in KEYS},
            "e_1_mm_s": metrics["e_1_mm_s"], "e_F_m": metrics["e_F_m"], "paper": paper,
            "ratio": {k: _div(metrics[k], paper[k]) for k in KEYS}}


def table2(runs: dict) -> list[dict]:
    """Rows for the runs given (in :data:`CONTROLLERS` order)."""
    rows = []
    for n in CONTROLLERS:
        if n in runs:
            rows.append({**row(n, runs[n].metrics()), "duration_s": float(runs[n].time[-1])})
    return rows


def extra_rows(cfg: Config, runs: dict) -> list[dict]:
    """Table 2 rows of controllers that are not in the paper (user controllers,
    :mod:`eha_analysis.simulation.user`), in the order of ``runs``.

    Our metrics, the pre-move numbers and the retraction's oscillation index as the
    paper's rows have them; no paper value, ratio or verdict (``paper`` is None), and
    they take no part in the ranking the paper claims.
    """
    t_move = cfg.scenario.trajectory.t_extend
    rows = []
    for name, res in runs.items():
        m = res.metrics()
        r = {"controller": name, **{k: m[k] for k in KEYS}, "e_1_mm_s": m["e_1_mm_s"],
             "e_F_m": m["e_F_m"], "paper": None, "duration_s": float(res.time[-1]),
             "extra": True}
        r["pre_move"] = pre_move(res, t_move)
        r["retraction"] = oscillation(res, cfg)
        r["energy"] = energy_columns(res)
        rows.append(r)
    return rows


def run_extra(cfg: Config, controllers, duration=None, run=None, progress=None) -> dict:
    """Run user controllers (names or specs, default gains) for :func:`extra_rows`;
    returns {name: RunResult} keyed by each controller's own name."""
    run = run or simulator("python-control")
    out = {}
    for text in progress_bar(list(controllers), desc="extra runs", unit="run",
                             progress=progress):
        name = controller_name(text)
        out[name] = run(cfg, name, gains=paper_gains(text), duration=duration)
    return out


def energy_columns(run, motor: MotorParams | None = None) -> dict:
    """Energy per cycle, peak powers and motor torques of a run against the motor's ratings
    (the columns beside Table 2; :func:`eha_analysis.simulation.energy.run_energy`, its default
    1 kW servo motor and eta_mech = 0.9, with regeneration).

    Returns ``energy_J`` (electrical energy of the whole run, the move out and back),
    ``peak_mechanical_W``, ``peak_electrical_W``, ``torque_rms_Nm``, ``torque_peak_Nm``,
    the ratings ``T_cont_Nm``, ``T_peak_Nm``, ``motor_verdict`` and the balance's
    ``relative_residual``.
    """
    en = run_energy(run, motor)
    return {"energy_J": en.energy_in_J, "peak_mechanical_W": en.peak_mechanical_power_W,
            "peak_electrical_W": en.peak_electrical_power_W, "torque_rms_Nm": en.torque_rms_Nm,
            "torque_peak_Nm": en.torque_peak_Nm, "T_cont_Nm": en.motor.T_cont,
            "T_peak_Nm": en.motor.T_peak, "motor_verdict": en.verdict,
            "relative_residual": en.balance.relative_residual}


def ranking(rows, perturbations=None) -> dict:
    """The paper's claims checked on our rows.

    Returns, per metric (and for the alternative final error ``e_F_m``), the
    order best to worst, whether C1-high is best, whether C1-low is second
    best, and whether C4 is worst on ||e||_max. With ``perturbations``
    ({controller: {perturbation: metrics}}, :func:`perturbed_metrics`) also
    ``robust``: per metric the claim "C1-high is best" and, for ||e||_max,
    "C4 is worst", each through :func:`robust_claim`.
    """
    out = {}
    for key in KEYS + ("e_F_m",):
        order = [r["controller"] for r in sorted(rows, key=lambda r: r[key])]
        out[key] = {"order": order, "C1_high_best": order[0] == "C1-high",
                    "C1_low_second": len(order) > 1 and order[1] == "C1-low"}
    emax = out["e_max_m"]["order"]
    out["C4_worst_e_max"] = emax[-1] == "C4"
    paper_order = {k: [n for n, _ in sorted(((r["controller"], r["paper"][k]) for r in rows),
                                            key=lambda p: p[1])] for k in KEYS}
    out["paper_order"] = paper_order
    if perturbations:
        names = [r["controller"] for r in rows]
        rb = {}
        for key in KEYS + ("e_F_m",):
            vals = {p: {n: perturbations[n][p][key] for n in names}
                    for p in perturbations[names[0]]}
            if "C1-high" in names:
                rb[f"C1_high_best.{key}"] = robust_claim(vals, "C1-high", best=True)
            if key == "e_max_m" and "C4" in names:
                rb["C4_worst.e_max_m"] = robust_claim(vals, "C4", best=False)
        out["robust"] = rb
    return out


def robust_claim(values: dict, who: str, best=True) -> dict:
    """Whether "``who`` has the smallest (``best``) / largest value" survives perturbations.

    ``values`` is ``{perturbation: {controller: value}}`` with a ``"nominal"`` entry.
    The claim ``holds`` if it is true under every perturbation and with every
    value moved to the end of its spread (its range over the perturbations) that
    works against it (``who`` at its worst, the others at their best); it
    ``fails`` if it is false under every perturbation and with every value moved
    in its favour; otherwise it is ``inconclusive``, and ``flipped_by`` names the
    first perturbation whose verdict differs from the nominal one, or "each cell
    moved by its spread".
    """

    def claim(v):
        others = [x for c, x in v.items() if c != who]
        return v[who] < min(others) if best else v[who] > max(others)

    per = {p: bool(claim(v)) for p, v in values.items()}
    names = list(values["nominal"])
    lo = {c: min(v[c] for v in values.values()) for c in names}
    hi = {c: max(v[c] for v in values.values()) for c in names}
    worst, good = (hi, lo) if best else (lo, hi)
    against = {c: worst[c] if c == who else good[c] for c in names}
    favour = {c: good[c] if c == who else worst[c] for c in names}
    nominal = per["nominal"]
    flip = next((p for p, v in per.items() if v != nominal), None)
    if nominal and flip is None and claim(against):
        verdict = "holds"
    elif not nominal and flip is None and not claim(favour):
        verdict = "fails"
    else:
        verdict = "inconclusive"
        flip = flip or "each cell moved by its spread"
    return {"claim": f"{who} has the {'smallest' if best else 'largest'} value",
            "verdict": verdict, "nominal": nominal, "per_perturbation": per,
            "flipped_by": flip if verdict == "inconclusive" else None,
            "spread": {c: [lo[c], hi[c]] for c in names}}


def shifted_metrics(run, shift: int) -> dict:
    """The Table 2 metrics of ``run`` read one sample off: z1[k] = x1[k + shift] - x1d[k]
    (a logger that samples the piston ``shift`` samples late, or early), over the samples
    where both exist; ||e||_s then falls on the last of them."""
    t = np.asarray(run.time, float)
    x1 = np.asarray(run.signals["x1"], float)
    x1d = np.asarray(run.signals["x1d"], float)
    if shift >= 0:
        return tracking_metrics(t[:t.size - shift], x1[shift:] - x1d[:x1d.size - shift])
    return tracking_metrics(t[-shift:], x1[:shift] - x1d[-shift:])


def perturbed_metrics(runs: dict, noisy: dict) -> dict:
    """{controller: {perturbation: metrics}} over :data:`PERTURBATIONS`: the run itself, its
    one-sample time shifts (:func:`shifted_metrics`) and the runs with sensor noise
    (``noisy``: {(controller, seed): RunResult})."""
    out = {}
    for n, res in runs.items():
        d = {"nominal": res.metrics(), "time shift -1 sample": shifted_metrics(res, -1),
             "time shift +1 sample": shifted_metrics(res, 1)}
        for seed in NOISE_SEEDS:
            if (n, seed) in noisy:
                d[f"noise seed {seed}"] = noisy[(n, seed)].metrics()
        out[n] = d
    return out


def spread(pert: dict) -> dict:
    """{controller: {metric: [min, max]}} over the perturbations of :func:`perturbed_metrics`."""
    return {n: {k: [min(m[k] for m in d.values()), max(m[k] for m in d.values())]
                for k in KEYS + ("e_F_m",)} for n, d in pert.items()}


def _div(a, b):
    """a/b, or nan where b is 0 (a run too short to have the quantity)."""
    return a / b if b else math.nan


def within(ratio, factor=FACTOR) -> bool:
    """True if ours/paper lies within [1/factor, factor]."""
    return 1.0 / factor <= ratio <= factor


# ----------------------------------------------------------------------------- signals
def event_windows(cfg: Config, width=events.TRACKING_SETTLE_S):
    """Time windows [s] of the tracking-error diagnostics: the scenario's events
    (:func:`eha_analysis.analysis.events.scenario_events`: the disturbance onset with the move,
    the load step, the shock pulse), each to ``width`` after its end."""
    return [(a, b) for a, b, _ in events.windows(cfg, width)]


def event_mask(cfg: Config, t) -> np.ndarray:
    """True at the samples ``t`` [s] inside an event window (:func:`event_windows`) or in
    the start-up."""
    return events.inside(cfg, t, events.TRACKING_SETTLE_S)


def error_by_window(cfg: Config, run_result) -> dict:
    """max |z1| [m] within the event windows and away from them (the "smooth" parts)."""
    a = np.abs(run_result.z1)
    inside = event_mask(cfg, run_result.time)
    return {"events_m": float(a[inside].max()) if inside.any() else 0.0,
            "smooth_m": float(a[~inside].max()) if (~inside).any() else 0.0}


def pre_move(run, t_move: float) -> dict:
    """Before the trajectory starts (t < ``t_move`` [s]): max |z1| [m] and the pump speed's
    range and swing [rad/s]; ``z1_max_at_s`` is where the maximum is."""
    t = np.asarray(run.time, float)
    m = t < t_move
    if not m.any():
        return {"z1_max_m": 0.0, "z1_max_at_s": None, "w_min_rad_s": 0.0, "w_max_rad_s": 0.0,
                "w_swing_rad_s": 0.0}
    z = np.abs(np.asarray(run.z1, float)[m])
    w = np.asarray(run.signals["w"], float)[m]
    k = int(np.argmax(z))
    return {"z1_max_m": float(z[k]), "z1_max_at_s": float(t[m][k]) if z[k] > 0 else None,
            "w_min_rad_s": float(w.min()), "w_max_rad_s": float(w.max()),
            "w_swing_rad_s": float(w.max() - w.min())}


def feedforward_speed(cfg: Config) -> float:
    """Pump speed [rad/s] that moves the piston at the reference's peak speed: A_1 max|x1d'|/D_p."""

    T = np.arange(0.0, cfg.simulation.duration, 0.01)
    v = reference_array(T, scenario_vector(cfg.scenario))[1]
    return float(cfg.plant.A_1 * np.max(np.abs(v)) / cfg.plant.D_p)


def oscillation(run, cfg: Config, window=0.5, smooth=0.025) -> dict:
    """Whether the pump speed oscillates during the retraction (a limit cycle).

    The index is the largest RMS [rad/s], over windows of ``window`` s in the
    retraction, of the pump speed minus its moving average over ``smooth`` s
    (what is left is the oscillation faster than about 1/smooth). It counts
    as a limit cycle above :data:`LIMIT_CYCLE_FRACTION` of
    :func:`feedforward_speed`. ``valve_switches`` counts the sign changes of
    P_1 - P_2 at the samples in the retraction.
    """
    t = np.asarray(run.time, float)
    w = np.asarray(run.signals["w"], float)
    dt = float(t[1] - t[0]) if t.size > 1 else cfg.simulation.dt
    # the smoothing window, at most the run (np.convolve's "same" keeps the longer length)
    n = max(1, min(int(round(smooth / dt)), w.size))
    hf = w - np.convolve(w, np.ones(n) / n, mode="same")
    tr = cfg.scenario.trajectory
    t0, t1 = tr.t_retract, min(tr.t_retract + tr.T_retract, float(t[-1]))
    best, at = 0.0, None
    for a in np.arange(t0, t1, window):
        m = (t >= a) & (t < a + window)
        if m.sum() > 2 * n:
            v = float(np.sqrt(np.mean(hf[m] ** 2)))
            if v > best:
                best, at = v, float(a)
    m = (t >= t0) & (t <= t1)
    g = np.asarray(run.signals["P1"], float)[m] - np.asarray(run.signals["P2"], float)[m]
    switches = int(np.count_nonzero(np.diff(g >= 0.0)))
    limit = LIMIT_CYCLE_FRACTION * feedforward_speed(cfg)
    return {"index_rad_s": best, "window_start_s": at, "threshold_rad_s": limit,
            "limit_cycle": bool(best > limit), "valve_switches": switches,
            "retraction_s": [t0, t1]}


# ----------------------------------------------------------------------------- verdicts
@dataclass
class Diagnostic:
    """One measured diagnostic: a run with one change, or a mechanism checked on a run."""

    name: str
    change: str
    metrics: dict = field(default_factory=dict)
    values: dict = field(default_factory=dict)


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

    Attributes
    ----------
    rows : list of dict
        :func:`table2` rows, each with ``verdict`` {metric: verdict},
        ``pre_move`` (:func:`pre_move`, our reading), ``pre_move_literal``
        (the same with the disturbances from t = 0) and ``retraction``
        (:func:`oscillation`).
    cells : list of CellVerdict
    ranking : dict
    diagnostics : dict of Diagnostic
        Every row diagnostic (``knobs`` names those of each row).
    variants : list of dict
        C2 and C2-plain (without robust terms) on both readings of the
        scenario: metrics, where ||e||_max is reached and the pre-move numbers.

    Examples
    --------
    >>> import eha_analysis as eha
    >>> t2 = eha.table2(duration=2.0)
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
                                       f"of the row within {FACTOR:g}x together",
                          "partly explained": f"a row diagnostic brings this cell within "
                                              f"{FACTOR:g}x but leaves another outside",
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
                                f"C4's {LABEL['e_max_m']}, which scales as $1/D_{{p}}$, equals "
                                f"the paper's", res.metrics(),
                                {"D_p_m3_rad": dp, "tail_max_m": tail})]
    g5 = paper_gains("C5")
    for key, h0 in h0_fit.items():
        out.setdefault("C5", []).append(Diagnostic(
            f"C5 with $h_{{0}}$ = {fmt_quantity(h0, 's')}",
            f"$h_{{0}}$ = {fmt_quantity(h0, 's')} (ours {fmt_quantity(g5.h0, 's')}, the paper's "
            f"$h$): the filter factor at which the tracking differentiator's lag equals the "
            f"paper's {LABEL[key]}",
            done[("C5-h0", key)].metrics(),
            {"h0_s": h0, "fitted_to": key, "predicted_lag": _td_lag(cfg, runs["C5"], g5.h0)}))
    c1 = [n for n in x5_fraction.ROWS if n in by]
    if len(c1) == len(x5_fraction.ROWS) and all(by[n]["e_max_m"] > 0 for n in c1):
        xd = x5_fraction.diagnostic(cfg, duration=T)
        for n in c1:
            out.setdefault(n, []).append(Diagnostic(
                f"C1 with {fmt(100 * xd['fraction'], 3)} % of $\\hat{{x}}_{{5}}$",
                f"the law of eq. (17) compensates a fraction {fmt(xd['fraction'], 4)} of "
                f"$\\hat{{x}}_{{5}}$ (C1: 1), fitted to the {LABEL['e_max_m']} and "
                f"{LABEL['e_1_m_s']} cells of both C1 rows", xd["metrics"][n],
                {k: v for k, v in xd.items() if k not in ("metrics", "calibration")}))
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
    full = [nm for nm, q in ratios.items() if all(within(q[k]) for k in KEYS)]
    if full:
        return cell("explained", full[0], text, f"{full[0]} brings every cell of the row "
                                                f"within {FACTOR:g}×.")
    part = [nm for nm, q in ratios.items() if within(q[key])]
    if part:
        q = ratios[part[0]]
        off = [k for k in KEYS if not within(q[k])]
        return cell("partly explained", part[0], text, (
            f"{part[0]} brings this cell to {fmt(q[key], 3)}× but leaves "
            + " and ".join(f"{LABEL[k]} at {fmt(q[k], 3)}×" for k in off)
            + ": one change does not fix the row."))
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


def format_table(a: Assessment) -> str:
    """The CLI's Table 2: ours, paper, ratio and verdict per cell; then the pre-move and
    retraction columns and the ranking."""
    sym = {"matches": "=", "explained": "e", "partly explained": "p", "inconclusive": "~",
           "open": "?"}
    lines = [f"{'controller':<9} {'e_max [m]':>10} {'paper':>8} {'ratio':>6}   "
             f"{'e_1 [mm s]':>10} {'paper':>8} {'ratio':>6}   {'e_s [m]':>9} {'paper':>8} "
             f"{'ratio':>8}   {'e_F [m]':>9}"]
    for r in a.rows:
        p, q, v = r["paper"], r["ratio"], r["verdict"]
        lines.append(
            f"{r['controller']:<9} {r['e_max_m']:>10.3e} {p['e_max_m']:>8.2g} "
            f"{q['e_max_m']:>5.3g}{sym[v['e_max_m']]}   {r['e_1_mm_s']:>10.4g} "
            f"{p['e_1_as_printed']:>8.5g} {q['e_1_m_s']:>5.3g}{sym[v['e_1_m_s']]}   "
            f"{r['e_s_m']:>9.3e} {p['e_s_m']:>8.2g} {q['e_s_m']:>7.3g}{sym[v['e_s_m']]}   "
            f"{r['e_F_m']:>9.3e}")
    for r in a.extra:  # controllers not in the paper: ours only
        lines.append(
            f"{r['controller']:<9} {r['e_max_m']:>10.3e} {'-':>8} {'':>6}   "
            f"{r['e_1_mm_s']:>10.4g} {'-':>8} {'':>6}   {r['e_s_m']:>9.3e} {'-':>8} "
            f"{'':>8}   {r['e_F_m']:>9.3e}   (not in the paper)")
    c = a.counts()
    lines.append(f"verdicts: = matches (within {FACTOR:g}x) {c['matches']}, e explained "
                 f"{c['explained']}, p partly explained {c['partly explained']}, ~ inconclusive "
                 f"{c['inconclusive']}, ? open {c['open']}")
    lines.append("")
    lines.append(f"before the move (t < {a.move_s:g} s; disturbances from {a.onset_s:g} s, "
                 f"'literal': from t = 0) and in the retraction:")
    lines.append(f"{'controller':<9} {'max|z1| [m]':>11} {'w [rad/s]':>15}   "
                 f"{'literal: max|z1|':>16} {'w [rad/s]':>15}   {'retraction osc.':>15}")
    for r in a.rows:
        pm, pl, rt = r["pre_move"], r["pre_move_literal"], r["retraction"]
        lines.append(
            f"{r['controller']:<9} {pm['z1_max_m']:>11.3g} "
            f"{_range(pm):>15}   {pl['z1_max_m']:>16.3g} {_range(pl):>15}   "
            f"{rt['index_rad_s']:>8.3g} rad/s{' CYCLE' if rt['limit_cycle'] else ''}")
    for r in a.extra:
        pm, rt = r["pre_move"], r["retraction"]
        lines.append(
            f"{r['controller']:<9} {pm['z1_max_m']:>11.3g} {_range(pm):>15}   {'-':>16} "
            f"{'-':>15}   {rt['index_rad_s']:>8.3g} rad/s{' CYCLE' if rt['limit_cycle'] else ''}")
    return "\n".join(lines)


def _range(pm):
    return f"[{pm['w_min_rad_s']:.4g}, {pm['w_max_rad_s']:.4g}]"


def format_ranking(rank: dict) -> str:
    rb = rank.get("robust", {})

    def robust(rid):
        x = rb.get(rid)
        if x is None:
            return ""
        return f"; under the perturbations: {x['verdict']}" + (
            f" (flipped by {x['flipped_by']})" if x["flipped_by"] else "")

    out = []
    for key in KEYS + ("e_F_m",):
        rk = rank[key]
        out.append(f"ranking {key:<8}: {' < '.join(rk['order'])}"
                   f"  (C1-high best: {'yes' if rk['C1_high_best'] else 'NO'}"
                   f"{robust(f'C1_high_best.{key}')}; "
                   f"C1-low second: {'yes' if rk['C1_low_second'] else 'NO'})")
    out.append(f"C4 worst on e_max: {'yes' if rank['C4_worst_e_max'] else 'NO'}"
               f"{robust('C4_worst.e_max_m')}")
    return "\n".join(out)


def format_variants(a: Assessment) -> str:
    out = ["C2 with and without its robust terms (C2-plain), on our reading and the literal:"]
    for v in a.variants:
        out.append(f"  {v['controller']:<8} {v['reading']:<7}: ||e||_max {v['e_max_m']:.3e} m at "
                   f"{v['e_max_at_s']:.3g} s (after the move {v['e_max_after_move_m']:.3e} m), "
                   f"||e||_1 {v['e_1_mm_s']:.4g} mm s; before the move max|z1| "
                   f"{v['pre_move']['z1_max_m']:.3g} m, w {_range(v['pre_move'])} rad/s")
    return "\n".join(out)

