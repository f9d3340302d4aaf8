"""Section 'adrc': C5's tuning rule and the gain study of the retraction's limit cycle.
"""

from __future__ import annotations

from eha_analysis.analysis import adrc_study as studies_adrc
from eha_analysis.figures import studies as study_figures
from eha_analysis.infra.parallel import LocalExecutor
from eha_analysis.infra.units import fmt
from eha_analysis.report.blocks import (
    Column,
    Figure,
    Table,
    Text,
)
from eha_analysis.report.context import section
from eha_analysis.simulation import engine
from eha_analysis.simulation.controllers import paper_gains


@section("adrc", "C5 (ADRC): the tuning rule and where the limit cycle starts")
def build_adrc(ctx):
    g = paper_gains("C5")
    # the cycle appears in the retraction (16-28 s): always whole runs (fast engine), and
    # under --quick a two-point grid on each side of the edge
    grid = ({"omega_o": (g.omega_o, 150.0), "omega_c": (g.omega_c,)} if ctx.quick else {})

    with LocalExecutor(warmup=engine.warmup) as ex:
        st = studies_adrc.adrc_study(ctx.cfg, executor=ex, progress=ctx.bars(), **grid)
    ctx.save_json("adrc_study", st.to_dict())
    ch = st.chosen
    onset = st.onset()
    first = [v for v in onset.values() if v is not None]
    safe = not ch["limit_cycle"] and ch["linear_stable"]
    rows = [[p["omega_o_rad_s"], p["omega_c_rad_s"], p["oscillation_rad_s"],
             "yes" if p["limit_cycle"] else "no",
             p["gain_margin"] if p["gain_margin"] is not None else "unstable",
             p["Ms"] if p["Ms"] is not None else "–",
             "–" if p["limit_cycle"] else p.get("e_max_m", float("nan"))]
            for p in st.points]
    return [
        Text(f"**Verdict: the chosen point ($\\omega_{{o}}$ = {g.omega_o:g} rad/s, "
             f"$\\omega_{{c}}$ = {g.omega_c:g} rad/s) "
             f"{'shows no limit cycle' if safe else 'oscillates'}** (oscillation index "
             f"{fmt(ch['oscillation_rad_s'], 3)} rad/s against the threshold "
             f"{fmt(ch['threshold_rad_s'], 3)} rad/s); its linearized loop at the lowest "
             f"hydraulic mode has a gain margin of {fmt(ch['gain_margin'], 3)} and a sensitivity "
             f"peak $M_{{s}}$ of {fmt(ch['Ms'], 3)}. The grid first shows the cycle at "
             f"$\\omega_{{o}}$ = "
             f"{min(first) if first else float('nan'):g} to "
             f"{max(first) if first else float('nan'):g} rad/s (depending on $\\omega_c$; "
             f"the grid point below each is stable), "
             f"where the linear gain margin falls to 1: "
             f"{fmt(min(first) / g.omega_o if first else float('nan'), 2)}× the chosen "
             f"observer bandwidth."),
        Text(("**Quick build:** two grid points only. " if ctx.quick else "") +
             "The paper gives C5 only $\\delta$ = 0.5 and $h$ = 0.1. Its gains follow Gao's "
             "bandwidth parameterization: in the linear zone of fal the ESO is linear, "
             "$\\beta_{1} = 2\\omega_{o}$ and $\\beta_{2} = \\omega_{o}^{2}\\delta^{0.75}$ "
             "place both observer poles at $-\\omega_{o}$, and "
             "$k_{p} = \\omega_{c} \\delta^{0.5}$ gives the feedback gain $\\omega_{c}$. "
             f"The first-order model leaves out the hydraulic mode, whose lowest natural "
             f"frequency along the stroke is {fmt(st.omega_h_min_rad_s, 4)} rad/s (full plant, "
             f"retracting at $x_{{L}}$ = 0); $\\omega_{{o}}$ = {g.omega_o:g} rad/s is about a "
             f"quarter of it and $\\omega_{{c}} = \\omega_{{o}}/4$. The grid below "
             f"({st.duration_s:g} s runs) measures the pump speed's oscillation in the "
             "retraction and the linear loop's margins at that operating point."),
        Figure(ctx.save_figure(study_figures.plot_adrc_study(st), "adrc_study"),
               "C5 gain study: oscillation index of the pump speed in the retraction (left; "
               "dashed: the limit-cycle threshold) and the gain margin of the linearized loop "
               "at $x_{L}$ = 0, retracting (right; dash-dotted: 1), over the observer "
               "bandwidth, per "
               "controller bandwidth; the star is the chosen point."),
        Table("adrc_study", "C5 gain study: per grid point, the retraction's oscillation index, "
              "the linear loop's gain margin and sensitivity peak at the critical point, and "
              "the run's maximum tracking error (– for a limit cycle: its error describes "
              "the chattering, not the task). The gain study's runs have no motor speed or "
              "torque limit, so an oscillation index can exceed what the motor could do.",
              [Column(r"$\omega_{o}$", "rad/s", 4), Column(r"$\omega_{c}$", "rad/s", 3),
               Column("oscillation", "rad/s", 3), Column("limit cycle"),
               Column("gain margin", "", 3), Column("$M_{s}$", "", 3),
               Column(r"$\|e\|_{\max}$", "m", 3)], rows),
    ]
