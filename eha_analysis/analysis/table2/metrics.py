"""Table 2: the runs of the paper's controllers, their metric rows beside the paper's,
the rankings and the perturbed metrics the verdicts rest on.
"""

from __future__ import annotations

import math

import numpy as np

from eha_analysis.analysis.printed import TABLE2, paper_row
from eha_analysis.analysis.table2.signals import oscillation, pre_move
from eha_analysis.core.params import Config
from eha_analysis.infra.parallel import progress_bar
from eha_analysis.simulation.controllers import CONTROLLERS, controller_name, paper_gains
from eha_analysis.simulation.energy import MotorParams, run_energy
from eha_analysis.simulation.results import tracking_metrics
from eha_analysis.simulation.run import simulator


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
    servo motor and eta_mech = 0.9, with regeneration).

    Returns ``energy_J`` (electrical energy of the whole run, the move out and back),
    ``peak_mechanical_W``, ``peak_electrical_W``, ``torque_rms_Nm``, ``torque_peak_Nm``,
    the ratings ``T_cont_Nm``, ``T_peak_Nm``, ``rated_power_W`` (``T_cont w_rated``),
    ``peak_power_limit_W`` (``T_peak w_rated``), ``motor_verdict`` and the balance's
    ``relative_residual``.
    """
    en = run_energy(run, motor)
    return {"energy_J": en.energy_in_J, "peak_mechanical_W": en.peak_mechanical_power_W,
            "peak_electrical_W": en.peak_electrical_power_W, "torque_rms_Nm": en.torque_rms_Nm,
            "torque_peak_Nm": en.torque_peak_Nm, "T_cont_Nm": en.motor.T_cont,
            "T_peak_Nm": en.motor.T_peak, "motor_verdict": en.verdict,
            "rated_power_W": en.motor.T_cont * en.motor.w_rated,
            "peak_power_limit_W": en.motor.T_peak * en.motor.w_rated,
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
