"""Table 2: all five controllers on the paper scenario, beside the paper's values.

:func:`run_all` runs the controllers, :func:`table2` builds the rows (our
metrics, the paper's, the ratio ours/paper), :func:`ranking` checks the
ranking the paper claims, and :func:`explain` writes the report-ready
explanation of every value more than :data:`FACTOR` off the paper, from
measured diagnostics (including a confirming run where one is needed).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from .closedloop import simulate
from .controllers import CONTROLLERS, PAPER_TABLE2, ADRCGains
from .params import Config
from .plotting import progress_bar

KEYS = ("e_max_m", "e_1_m_s", "e_s_m")
#: A value further than this factor from the paper's needs an explanation.
FACTOR = 3.0


def run_all(cfg: Config, controllers=CONTROLLERS, duration=None, progress=None, run=simulate):
    """Run each controller (paper gains) on ``cfg``; returns {name: RunResult}.

    ``progress``: None = a bar on a terminal, True = always, False = never.
    """
    out = {}
    for name in progress_bar(controllers, desc="closed-loop runs", unit="run",
                             progress=progress):
        out[name] = run(cfg, name, duration=duration)
    return out


def paper_row(name) -> dict:
    """The paper's Table 2 values in SI units (||e||_1 read as mm*s) and as printed."""
    pe = PAPER_TABLE2[name]
    return {"e_max_m": pe[0], "e_1_m_s": pe[1] * 1e-3, "e_s_m": pe[2], "e_1_as_printed": pe[1]}


def row(name, metrics) -> dict:
    """One Table 2 row: our metrics (SI), the paper's, and the ratio ours/paper."""
    paper = paper_row(name)
    return {"controller": name, **{k: metrics[k] for k in KEYS},
            "e_1_mm_s": metrics["e_1_mm_s"], "e_F_m": metrics["e_F_m"], "paper": paper,
            "ratio": {k: metrics[k] / paper[k] for k in KEYS}}


def table2(runs: dict) -> list[dict]:
    """Rows for the runs given (in :data:`CONTROLLERS` order)."""
    rows = []
    for n in CONTROLLERS:
        if n in runs:
            rows.append({**row(n, runs[n].metrics()), "duration_s": float(runs[n].time[-1])})
    return rows


def ranking(rows) -> dict:
    """The paper's claims checked on our rows.

    Returns, per metric (and for the alternative final error ``e_F_m``), the
    order best to worst, whether C1-high is best, whether C1-low is second
    best, and whether C4 is worst on ||e||_max.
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
    return out


@dataclass
class Explanation:
    """Why one controller's metric differs from the paper's by more than FACTOR."""

    controller: str
    metric: str
    ratio: float
    text: str


def _flatness(r, paper_duration):
    """Mean |z1| over max |z1| (= ||e||_1 / (T ||e||_max)) of a row, ours and paper's."""
    return (r["e_1_m_s"] / (r["duration_s"] * r["e_max_m"]),
            r["paper"]["e_1_m_s"] / (paper_duration * r["paper"]["e_max_m"]))


def event_windows(cfg: Config, width=1.0):
    """Time windows [s] after the scenario's events: load onset, load jump, shock."""
    scn = cfg.scenario
    ev = [scn.load.t_on, scn.load.t_switch] + ([scn.shock.time] if scn.shock.enabled else [])
    return [(t, t + width) for t in ev]


def error_by_window(cfg: Config, run_result) -> dict:
    """max |z1| [m] within the event windows and away from them (the "smooth" parts)."""
    t, a = run_result.time, np.abs(run_result.z1)
    inside = np.zeros(len(t), bool)
    for lo, hi in event_windows(cfg):
        inside |= (t >= lo) & (t < hi)
    inside |= t < event_windows(cfg)[0][0]  # before the load onset: start-up
    return {"events_m": float(a[inside].max()) if inside.any() else 0.0,
            "smooth_m": float(a[~inside].max()) if (~inside).any() else 0.0}


def explain(cfg: Config, rows, run=simulate, runs=None) -> list[Explanation]:
    """Report-ready explanations for values more than :data:`FACTOR` off the paper.

    Diagnostics are measured, not asserted: the "flatness" of the error
    (||e||_1 / (T ||e||_max)) ours and the paper's; for the PID, whose loop gain
    is proportional to the unknown pump displacement D_p, the D_p the paper's
    ||e||_max implies and a confirming run at that D_p; for the ADRC, the
    parameters the paper does not give; for C1-low, the C1-low/C1-high ratio
    of the error at the scenario's events and away from them (``runs``: the
    Table 2 runs, rerun with ``run`` if not given).
    """
    T = cfg.simulation.duration
    cache = {"runs": dict(runs or {})}  # diagnostic runs, shared by one call
    out = []
    by = {r["controller"]: r for r in rows}
    for r in rows:
        name = r["controller"]
        off = {k: v for k, v in r["ratio"].items() if not (1 / FACTOR <= v <= FACTOR)}
        for key, ratio in off.items():
            out.append(Explanation(name, key, ratio, _text(cfg, name, key, ratio, r, by, T,
                                                           run, cache)))
    return out




def _pid_dp_check(cfg, r, run, cache):
    """D_p implied by the paper's C4 ||e||_max (error ~ 1/D_p) and a run at that D_p."""
    key = cfg.digest()
    if key not in cache:
        dp = cfg.plant.D_p * r["e_max_m"] / r["paper"]["e_max_m"]
        m = run(cfg.with_overrides({"plant": {"D_p": dp}}), "C4").metrics()
        cache[key] = (dp, m)
    return cache[key]


#: Sensor noise of the check that noise does not explain the C1 ||e||_1 gap (1 um, 0.1 mm/s, 2 kPa).
NOISE_CHECK = {"noise_x1": 1e-6, "noise_x2": 1e-4, "noise_P": 2e3, "seed": 1}


def _noise_check(cfg, name, run, cache):
    from .sensors import SensorParams

    key = (cfg.digest(), name)
    if key not in cache:
        cache[key] = run(cfg, name, sensor=SensorParams(**NOISE_CHECK)).metrics()
    return cache[key]


def _table_run(cfg, name, run, cache):
    """The Table 2 run of ``name`` (given to :func:`explain`, or run once here)."""
    if name not in cache["runs"]:
        cache["runs"][name] = run(cfg, name)
    return cache["runs"][name]


def _adrc_kp_check(cfg, run, cache):
    key = (cfg.digest(), "C5-kp")
    if key not in cache:
        g = dataclasses.replace(ADRCGains(), kp=2 * ADRCGains().kp)
        cache[key] = run(cfg, "C5", gains=g).metrics()
    return cache[key]


def _text(cfg, name, key, ratio, r, by, T, run, cache):
    pp = cfg.plant
    ours, paper = r[key], r["paper"][key]
    head = (f"{name} {key}: ours {ours:.3g}, paper {paper:.3g} (ratio {ratio:.3g}). ")
    if name == "C4" and key in ("e_max_m", "e_1_m_s"):
        dp, m = _pid_dp_check(cfg, r, run, cache)
        from .controllers import paper_gains
        g = paper_gains("C4")
        return head + (
            f"The PID acts on the pump speed, so its position-loop gain is k_P D_p / A_1 = "
            f"{g.kP * pp.D_p / pp.A_1:.3g} 1/s with our D_p = {pp.D_p:.3g} m^3/rad; the paper "
            f"does not give D_p. The tracking error of this loop scales as 1/D_p: the paper's "
            f"||e||_max implies D_p = {dp:.3g} m^3/rad, and a run at that D_p gives "
            f"||e||_max = {m['e_max_m']:.3g} m, ||e||_1 = {m['e_1_mm_s']:.3g} mm s, "
            f"||e||_s = {m['e_s_m']:.3g} m (paper {r['paper']['e_max_m']:.3g} m, "
            f"{r['paper']['e_1_as_printed']:.3g}, {r['paper']['e_s_m']:.3g} m). C1, C2 and C5 "
            f"divide by their model's D_p and are insensitive to it.")
    if name == "C5" and key == "e_s_m":
        return head + (
            f"||e||_s is the error at the last sample. The ADRC's ESO acts as an integrator "
            f"at rest and drives z1 to {ours:.2g} m by t = {T:g} s; over the last 2 s its "
            f"maximum is e_F = {r['e_F_m']:.3g} m, against {by.get('C1-high', r)['e_F_m']:.3g} m "
            f"for C1-high. The paper does not give the ADRC's ESO and NLSEF gains (only "
            f"delta and h), so its C5 error at rest is not reproducible from the paper.")
    if name == "C5":
        m2 = _adrc_kp_check(cfg, run, cache)
        return head + (
            "The paper gives only delta = 0.5 and h = 0.1 for C5; the ESO gains (beta1, "
            "beta2), the NLSEF gain kp, the TD speed factor r and the model gain b0 = D_p/A_1 "
            f"are our choices (controllers.ADRCGains), and its error depends on them: with "
            f"kp doubled ({2 * ADRCGains().kp:g}) the same run gives ||e||_max = "
            f"{m2['e_max_m']:.3g} m and ||e||_1 = {m2['e_1_mm_s']:.3g} mm s.")
    if key == "e_1_m_s" and name.startswith("C1"):
        f_ours, f_paper = _flatness(r, T)
        return head + (
            f"Our C1 error is concentrated in short transients (the load onset at 1 s, the "
            f"load jump at 15 s, the shock at 20 s) and is far smaller between them: its mean "
            f"|z1| is {100 * f_ours:.2g} % of its maximum, while the paper's values give "
            f"{100 * f_paper:.2g} % (||e||_1 / (T ||e||_max)). The paper's error thus stays "
            f"near its peak through the run, which points at a persistent error source in its "
            f"simulation that ours lacks or compensates (the ESOs cancel the slowly varying "
            f"mismatch terms almost completely here). Sensor noise does not explain it: with "
            f"noise of 1 um, 0.1 mm/s and 2 kPa the same run gives ||e||_1 = "
            f"{_noise_check(cfg, name, run, cache)['e_1_mm_s']:.3g} mm s. The trajectory is "
            f"only described in the paper (Figure 3), and the error's integral depends on it.")
    if name == "C1-low":
        hi = by.get("C1-high")
        rel = f"{r[key] / hi[key]:.3g}" if hi else "n/a"
        rel_p = f"{r['paper'][key] / hi['paper'][key]:.3g}" if hi else "n/a"
        w_lo = error_by_window(cfg, _table_run(cfg, "C1-low", run, cache))
        w_hi = error_by_window(cfg, _table_run(cfg, "C1-high", run, cache))
        return head + (
            f"Our C1-low is {rel}x C1-high on this metric, the paper's {rel_p}x. Away from "
            f"the scenario's events (load onset, load jump at 15 s, shock; 1 s after each) "
            f"our C1-low/C1-high ratio of max |z1| is "
            f"{w_lo['smooth_m'] / w_hi['smooth_m']:.3g}x ({w_lo['smooth_m']:.3g} m against "
            f"{w_hi['smooth_m']:.3g} m), close to the paper's e_max ratio "
            f"{r['paper']['e_max_m'] / hi['paper']['e_max_m']:.3g}x; at the events it is "
            f"{w_lo['events_m'] / w_hi['events_m']:.3g}x, and our maxima are set there (the "
            f"load jump). So the gain reduction costs what the paper reports where the error "
            f"is smooth; the paper's maxima are not set by the jump, and its error level "
            f"between events is higher than ours (see the ||e||_1 explanation).")
    return head + ("No specific diagnostic; the unknown D_p, trajectory and disturbance "
                   "placement (NOTES.md) all enter.")
