"""Section 'sensitivity': compensator stiffness, area and volume sweeps and the tornado
(:mod:`eha_analysis.analysis.sensitivity`; runs on the fast engine), summarised in a sentence
and one table where they change nothing (the figures only where something changes).
"""

from __future__ import annotations

from eha_analysis.analysis import sensitivity as sv
from eha_analysis.figures import studies as study_figures
from eha_analysis.infra.units import fmt, quantity_unit
from eha_analysis.report import notation
from eha_analysis.report.blocks import (
    Column,
    Figure,
    Table,
    Text,
)
from eha_analysis.report.context import section
from eha_analysis.report.sections.common import fast_runner, number_or_none

#: Sensitivity sweeps: parameter, values (factors of the nominal value; metres for depth,
#: None = the nominal depth of P_s0), controllers with closed-loop runs.
#: The swept parameters' symbols (the compensator valve's conductance G_v, its preload and
#: the spring's sign are not swept; the text names what is).
_TEX = {"K_x": "K_{x}", "A_e": "A_{e}", "V_c0": "V_{c0}"}
SWEEPS = (("K_x", (0.5, 1.0, 2.0, 10.0), ("C1-high", "C2")),
          ("A_e", (0.5, 1.0, 2.0), ("C1-high",)),
          ("V_c0", (0.5, 1.0, 2.0), ("C1-high",)))
# depth: its own section (report/sections/depth.py), with the oil's and the compensator's
# physics; a sweep of P_s0 alone changes nothing by construction.


@section("sensitivity", "Compensator sensitivity")
def build_sensitivity(ctx):
    import numpy as np


    cfg, p0 = ctx.cfg, ctx.cfg.plant
    position = p0.stroke / 2.0
    T = ctx.duration if ctx.duration is not None else cfg.simulation.duration
    depth0 = sv.pressure_to_depth(p0.P_s0)
    results = {}
    with sv.remembered_rows():  # each sweep's nominal value and the tornado's: one run
        for param, vals, ctrls in SWEEPS:
            if param == "depth":
                values = [depth0 if v is None else v for v in vals]
            else:
                values = [getattr(p0, param) * v for v in vals]
            results[param] = sv.sweep(cfg, param, values, ctrls, ctx.duration, position,
                                      progress=ctx.bars(), simulate=fast_runner())
        tor = sv.tornado(cfg, None, "C1-high", "e_max_m", ctx.duration, position,
                         progress=ctx.bars(), simulate=fast_runner())
    ctx.save_json("sensitivity_sweeps", {k: r.to_dict() for k, r in results.items()})
    ctx.save_json("sensitivity_tornado", tor.to_dict())

    def nominal(res):
        if res.param == "depth":
            return depth0
        return getattr(p0, res.param)

    # the detail of every swept value: the results folder (the report shows the summary)
    static, runs = [], []
    for param, res in results.items():
        for r in res.rows:
            static.append([param, r["value"], res.unit, r["gamma_coef_extend_N_m"],
                           r["gamma_peak_estimate_N_s"], number_or_none(r["wn_full_rad_s"]),
                           number_or_none(r["zeta_full"]), number_or_none(r["wn_control_rad_s"])])
            for c in res.controllers:
                m = r["runs"].get(c, {})
                runs.append([param, r["value"], res.unit, c] + (
                    [None] * 4 if "error" in m else
                    [m["e_max_m"], m["e_1_mm_s"], m["e_s_m"], m["gamma_max_N_s"]]))
    ctx.save_csv("sensitivity_static", ["parameter", "value", "unit", "dgamma/dxc_dot [N/m]",
                                        "gamma estimate [N/s]", "omega_h full [rad/s]",
                                        "zeta_h full", "omega_h control [rad/s]"], static)
    ctx.save_csv("sensitivity_runs", ["parameter", "value", "unit", "controller", "e_max [m]",
                                      "e_1 [mm s]", "e_s [m]", "max |gamma| [N/s]"], runs)

    def spread(res, key, controller=None):
        """The largest relative change of a quantity over a sweep, against the nominal row
        (None where a value is missing)."""
        y = res.series(key, controller)
        x = np.array(res.values)
        k = int(np.argmin(np.abs(x - nominal(res))))
        if not np.isfinite(y[k]) or y[k] == 0 or not np.all(np.isfinite(y)):
            return None
        return float(np.max(np.abs(y / y[k] - 1.0)))

    rows, largest = [], 0.0
    for param, res in results.items():
        lo, hi = min(res.values), max(res.values)
        shown, k = quantity_unit(max(abs(lo), abs(hi)), res.unit)
        outcome = []
        for c in res.controllers:
            for key in ("e_max_m", "e_1_m_s", "e_s_m"):
                v = spread(res, key, c)
                outcome.append(v)
                largest = max(largest, v if v is not None else np.inf)
        wn = spread(res, "wn_full_rad_s")
        largest = max(largest, wn if wn is not None else np.inf)
        rows.append([notation.parameter(f"plant.{param}"),
                     f"{fmt(lo * k, 3)} to {fmt(hi * k, 3)} {shown}", ", ".join(res.controllers),
                     _pct(max((v for v in outcome if v is not None), default=None)), _pct(wn),
                     _pct(spread(res, "gamma_coef_extend_N_m")),
                     _pct(spread(res, "gamma_peak_estimate_N_s"))])
    k_t = tor.metric
    tor_max = max((abs(e[f"{k_t}_rel_{side}"]) for e in tor.entries for side in ("low", "high")
                   if e[f"{k_t}_rel_{side}"] is not None), default=0.0)
    est = [r["gamma_peak_estimate_N_s"] for res in results.values() for r in res.rows]
    est_spread = (max(est) - min(est)) / max(abs(v) for v in est)
    flat = largest < FLAT and tor_max < FLAT
    blocks = [Text(
        f"**{'None of' if flat else 'Not all of'} the compensator's parameters we varied "
        f"(" + ", ".join(f"${{{_TEX[p]}}}$" for p, _, _ in SWEEPS) + ") moves the "
        f"tracking or the hydraulic mode by more than {fmt(100 * FLAT, 2)} %**: over the "
        f"ranges below, the Table 2 metrics of the closed-loop runs ({T:g} s on the paper "
        f"scenario{', quick build' if ctx.quick else ''}) change by at most "
        f"{_pct(largest)} and the full plant's $\\omega_{{h}}$ (holding "
        f"{abs(cfg.scenario.load.amplitude):g} N) by no more; the one-at-a-time tornado over "
        f"the same parameters and the sea pressure moves C1-high's $\\|e\\|_{{\\max}}$ by at "
        f"most {_pct(tor_max)}. What does change is the compensator's coefficient "
        f"$\\partial\\gamma/\\partial\\dot{{x}}_{{c}}$ of eq. (6), but not the disturbance "
        f"it makes: the static $\\gamma$ estimate at the trajectory's peak speed is the same "
        f"for every swept value ("
        + ("identical to machine precision" if abs(est_spread) < ROUND_OFF else
           f"relative spread {fmt(est_spread, 2)}") + "), because the "
        f"compensator supplies the flow $(A_{{1}} - A_{{2}})\\,\\dot{{x}}_{{1}}$ whatever "
        f"its stiffness, area or volume, and the coefficient and the diaphragm speed change "
        f"inversely. Depth has its own section ([the deep sea](#sec-depth)): with constant "
        f"oil properties it would enter only through pressure differences to $P_{{s0}}$.")]
    blocks.append(Table("sensitivity_summary", "The sweeps (one parameter at a time, the "
                        "others nominal): the range, the controllers run, and the largest "
                        "relative change over the range of their Table 2 metrics, of the full "
                        "plant's hydraulic natural frequency, of the compensator coefficient "
                        "and of the static disturbance estimate.",
                        [Column("parameter"), Column("range"), Column("runs"),
                         Column(r"$\|e\|_{\max}$, $\|e\|_{1}$, $\|e\|_{s}$"),
                         Column(r"$\omega_{h}$"),
                         Column(r"$\partial\gamma/\partial\dot{x}_{c}$"),
                         Column(r"static $\gamma$")], rows))
    if not flat:  # a sweep that changes something is drawn
        for res in results.values():
            blocks.append(Figure(ctx.save_figure(study_figures.plot_sweep(res),
                                                 f"sensitivity_{res.param}"),
                                 f"Sensitivity to {notation.parameter('plant.' + res.param)}: "
                                 f"tracking errors, $\\gamma$ and the hydraulic natural "
                                 f"frequency versus the swept value."))
        blocks.append(Figure(ctx.save_figure(study_figures.plot_tornado(tor),
                                             "sensitivity_tornado"),
                             "Tornado: relative change of C1-high's $\\|e\\|_{\\max}$, of the "
                             "static $\\gamma$ estimate and of $\\omega_{h}$ at the low (blue) "
                             "and high (red) end of each parameter."))
    return blocks


#: Below this largest relative change (1 %) a sweep changes nothing a reader needs to see:
#: the section states it and shows the table, no figure.
FLAT = 0.01


#: A relative change below this is floating-point round-off, not an effect (stated as such).
ROUND_OFF = 1e-12


def _pct(v) -> str:
    if v is None:
        return "–"
    return "none (to machine precision)" if abs(v) < ROUND_OFF else f"{fmt(100 * v, 2)} %"
