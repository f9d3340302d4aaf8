"""Section 'depth': the actuator from the surface to full ocean depth with the oil's physics
(:mod:`eha_analysis.analysis.depth`; runs on the fast engine): the design point, two
controller policies, each run's class, the chamber pressures against the sea and the
compensator's margins from its own oil.
"""

from __future__ import annotations

import math

from eha_analysis.analysis import beta_ratio
from eha_analysis.analysis import depth as dmod
from eha_analysis.figures.depth import plot_beta_boundary, plot_depth
from eha_analysis.report.blocks import Column, Figure, Items, Table, Text, fmt_number
from eha_analysis.report.context import section
from eha_analysis.simulation import engine, user
from eha_analysis.simulation.classify import (
    HF_WINDOW_S,
    MAX_HF_RMS_RAD_S,
    MAX_LIMIT_SHARE,
    MAX_REVERSAL_RATE_HZ,
)

#: Depths and controllers of the quick build (a few depths, one controller).
QUICK_DEPTHS = (0.0, 3000.0, 11000.0)
QUICK_CONTROLLERS = ("C2",)


def _n(v, digits=3):
    return "–" if v is None or (isinstance(v, float) and not math.isfinite(v)) \
        else fmt_number(v, digits)


def _m(z):
    return f"{fmt_number(z, 4)} m"


def _depth_list(zs):
    return ", ".join(fmt_number(z, 4) for z in zs) + " m" if zs else "no depth"


def continuity(st, cfg, duration) -> list:
    """The design-depth runs against the paper preset's, per controller and metric:
    ``[(controller, policy, metric, depth value, paper-preset value, ratio)]``."""
    out = []
    for c in st.controllers:
        if user.is_spec(c):
            continue
        ref = engine.simulate(cfg, c, duration=duration).metrics()
        for pol in st.policies:
            r = st.run(c, st.design.depth_m, pol)
            if r["status"] != "stable":
                out.append((c, pol, "class", r["status"], "stable", math.nan))
                continue
            for key, name in (("e_max_m", "e_max"), ("e_1_mm_s", "e_1"), ("e_s_m", "e_s")):
                a, b = r[key], ref[key]
                out.append((c, pol, name, a, b, a / b if b else math.nan))
    return out


@section("depth", "Deep-sea physics to full ocean depth")
def build_depth(ctx):
    depths = QUICK_DEPTHS if ctx.quick else dmod.DEFAULT_DEPTHS
    ctrls = QUICK_CONTROLLERS if ctx.quick else dmod.DEFAULT_CONTROLLERS
    st = dmod.depth_study(ctx.cfg, depths, ctrls, duration=ctx.duration, progress=ctx.bars())
    summ = dmod.summary(st)
    ctx.save_json("depth_study", {"summary": summ, **st.to_dict()})
    d, a = st.design, st.design.anchor
    zmax = max(st.depths_m)
    cont = continuity(st, ctx.cfg, ctx.duration)
    worst = max((abs(x[5] - 1.0) for x in cont if math.isfinite(x[5])), default=math.nan)

    items = [
        f"**Design point.** Table 1's $P_{{s0}}$ = {fmt_number(d.pressure_abs_Pa / 1e6, 3)} "
        f"MPa, read as absolute, is the TEOS-10 sea pressure at {_m(d.depth_m)} "
        f"({fmt_number(d.temperature_K - 273.15, 3)} °C in the default profile). There the oil "
        f"model with {fmt_number(100 * a.air_fraction, 2)} % free air gives "
        f"{fmt_number(a.beta_fluid_Pa / 1e9, 3)} GPa; the circuit's walls (hoses, housings, "
        f"seals) of {_n(a.beta_mech_Pa / 1e9)} GPa in series bring it to Table 1's "
        f"{fmt_number(a.beta_Pa / 1e9, 3)} GPa (our anchoring; 15 % of free air would do the "
        f"same at that point but is squeezed out at depth). Table 1's friction and leakages "
        f"hold at the oil's viscosity there."]
    if cont:
        items.append(
            f"**Continuity with Table 2.** The runs at the design depth reproduce the paper "
            f"preset's Table 2 cells of " + ", ".join(sorted({x[0] for x in cont}))
            + f" within {fmt_number(100 * worst, 2)} % (both policies; our check, threshold 2 "
            f"%): the depth study starts where the paper's scenario sits.")
    for pol in st.policies:
        for c in st.controllers:
            v = summ["policies"][pol][c]
            bad = [(float(z), k) for z, k in v["classes"].items() if k != "stable"]
            head = f"**{c}, {pol} model.** "
            if not bad:
                text = head + f"Stable at every depth ({_depth_list(st.depths_m)})."
            else:
                causes = []
                for z, k in bad:
                    r = st.run(c, z, pol)
                    causes.append(f"{k} at {_m(z)}"
                                  + (f" ({r['cause']})" if r.get("cause") else ""))
                text = head + "Not a result at every depth: " + "; ".join(causes) + "."
            r = st.run(c, zmax, pol)
            if r["status"] == "stable":
                text += (f" At {_m(zmax)}: {r['run_class']['reversals']} speed reversals, "
                         f"RMS torque {_n(r['torque_rms_Nm'])} N m against the motor's "
                         f"continuous {fmt_number(st.motor.T_cont, 3)} N m, energy "
                         f"{_n(r['energy_J'])} J per cycle ({r['motor_verdict']}).")
            if pol == "fixed" and c in st.boundaries:
                b = st.boundaries[c]
                text += " " + beta_ratio.boundary_text(b).split(": ", 1)[1] + (
                    f" (ratio $\\beta_{{plant}}/\\beta_{{ctrl}}$); over "
                    f"{_m(b['depths']['depths_m_range'][0])} to "
                    f"{_m(b['depths']['depths_m_range'][1])} the fixed model meets "
                    f"{fmt_number(b['depths']['ratio_range'][0], 3)} to "
                    f"{fmt_number(b['depths']['ratio_range'][1], 3)}")
                crossed = [(k, z) for k in ("sim_lower", "sim_upper")
                           for z in (b["depths"].get(k) or [])]
                text += ("; shallower than " + ", ".join(
                    _m(z) for k, z in crossed if k == "sim_lower") + " the oil is too soft for "
                    "it."
                    if any(k == "sim_lower" for k, _ in crossed) else
                    "; it stays inside the working range.")
            items.append(text)
    dips = [(r["policy"], r["controller"], r["depth_m"], r["pressures"]["worst_below_sea_Pa"])
            for r in st.run_rows if r["status"] == "stable" and r.get("pressures")]
    if dips:
        deep = max(dips, key=lambda x: x[3])
        at_design = [x for x in dips if x[2] == d.depth_m]
        items.append(
            f"**Chambers against the sea.** In motion the chamber tied to the compensator is "
            f"fed through the pressure-operated valve, whose pressure drop pulls it below the "
            f"compensator: at the design depth the lowest chamber falls "
            + (f"{fmt_number(max(x[3] for x in at_design) / 1e3, 3)} kPa below the sea "
               if at_design else "") +
            f"even with the compensator's {fmt_number(st.params.dp_fill / 1e3, 3)} kPa, at "
            f"{_m(deep[2])} {fmt_number(deep[3] / 1e3, 3)} kPa ({deep[1]}, {deep[0]}), because "
            f"the laminar valve's conductance falls with the cold oil's viscosity. A chamber "
            f"below the sea by more than the seal's "
            f"{fmt_number(st.params.seal_margin / 1e3, 3)} kPa is an ingress risk (our "
            f"criterion): "
            + ", ".join(sorted({f"{x[1]} {x[0]}" for x in dips
                                if x[3] > st.params.seal_margin})) + " at some depth. "
            + ("Air release (below " + fmt_number(st.oil.P_air_release / 1e3, 4)
               + " kPa absolute) occurs only at the surface: "
               + ", ".join(sorted({f"{r['controller']} {r['policy']}" for r in st.run_rows
                                   if (r.get("pressures") or {}).get("air") == "air release"}))
               + "." if any((r.get("pressures") or {}).get("air") == "air release"
                            for r in st.run_rows) else "No chamber falls below the oil's "
               "air-release pressure."))
    c = st.compensator
    rmax = st.depth_row(zmax)
    failing = [r for r in st.depth_rows if r["verdict"] != "holds"]
    items.append(
        f"**Compensator.** Holding {fmt_number(1e3 * c['V_fill_m3'], 3)} L of oil "
        f"($A_{{e}}$ × {fmt_number(1e3 * st.params.travel, 3)} mm of travel), it "
        + ("holds the mission at every depth" if not failing else
           "fails at " + ", ".join(f"{_m(r['depth_m'])} ({r['verdict']})" for r in failing))
        + f": at {_m(zmax)} the mission draws {fmt_number(1e3 * rmax['dV_mission_m3'], 3)} L "
        f"($x_{{c}}$ = {fmt_number(1e3 * rmax['xc_mission_m'], 3)} mm), leaving "
        f"{fmt_number(1e3 * rmax['travel_left_m'], 3)} mm of travel and "
        f"{fmt_number(rmax['overpressure_Pa'] / 1e3, 3)} kPa over the sea (the seal's minimum: "
        f"{fmt_number(st.params.dp_min / 1e3, 3)} kPa). The smallest travel for that depth is "
        f"{fmt_number(1e3 * c['sizing']['travel_min_m'], 3)} mm, the smallest preload "
        f"{fmt_number(c['sizing']['dp_fill_min_Pa'] / 1e3, 3)} kPa. Table 1's "
        f"$V_{{c0}}$ = {fmt_number(1e3 * c['V_c0_m3'], 3)} L cannot be this oil: behind "
        f"{fmt_number(1e4 * ctx.cfg.plant.A_e, 3)} cm² it would need "
        f"{fmt_number(c['V_c0_travel_m'], 2)} m of travel; it stays eq. (5)'s compressible "
        f"volume only, where it changes the loop by less than a part per million (the "
        f"sensitivity section's tornado). Filled to "
        + ", ".join(f"{fmt_number(100 * f['fill_fraction'], 2)} %" for f in c["fill_sensitivity"])
        + f" of its travel, the compensator keeps "
        + ", ".join(f"{fmt_number(1e3 * f['travel_left_m'], 3)} mm" for f in c["fill_sensitivity"])
        + f" of travel at {_m(zmax)} (" + ", ".join(sorted({f["verdict"] for f in
                                                           c["fill_sensitivity"]})) + ").")
    blocks = [Items(items), Text(
        "Sea pressure alone changes nothing in the paper's model (every pressure enters "
        "relative to $P_{s0}$ and the oil's properties are constants); depth acts through the "
        "oil, the compensator and the controllers' model of them. The plant runs with the "
        "property models on: TEOS-10 sea pressure, the water temperature of a typical "
        "open-ocean profile, $\\beta_{e}$ of each chamber at its absolute pressure, the viscous "
        "terms scaled with the oil's viscosity, the compensator's spring relaxing from the "
        "overpressure its oil budget leaves after the dive, and the 1 kW servo motor's speed "
        "and torque limits in the loop. Two controller policies: *fixed* keeps Table 1's "
        "model (0.95 × 0.70 GPa) at every depth, a robustness question; *scheduled* takes the "
        "model's $\\beta_{e}$ and $B_{m}$ from the oil at the depth with the paper's 0.95 "
        f"mismatch, what a designer would deploy. Runs of {fmt_number(st.duration_s, 3)} s on "
        f"the paper scenario{', quick build' if ctx.quick else ''}. Each run is classified "
        f"(our criteria): a *limit cycle* reverses its pump speed more than "
        f"{fmt_number(MAX_REVERSAL_RATE_HZ, 2)} times a second, sits at the motor's torque or "
        f"speed limit in more than {fmt_number(100 * MAX_LIMIT_SHARE, 2)} % of its samples, or "
        f"has more than {fmt_number(MAX_HF_RMS_RAD_S, 2)} rad/s RMS of speed ripple above "
        f"{fmt_number(0.443 / HF_WINDOW_S, 2)} Hz; its energy and torques describe the chattering, "
        "not the task, and are not given; the single change that makes it stable is.")]

    p = st.params
    blocks.append(Table(
        "depth_assumptions", "The compensator, seal, oil and mission assumptions of the depth "
        "study (ours; the paper gives none of them).",
        [Column("item"), Column("value", "", 4), Column("unit"), Column("why")],
        [["diaphragm travel", 1e3 * p.travel, "mm", "0.74 × the diaphragm's diameter"],
         ["fill at the surface", 1e3 * p.fill_fraction * ctx.cfg.plant.A_e * p.travel, "L",
          f"{fmt_number(100 * p.fill_fraction, 3)} % of $A_{{e}}$ × travel"],
         ["spring preload at the fill", p.dp_fill / 1e3, "kPa", "0.1-0.5 bar is usual"],
         ["seal's minimum overpressure", p.dp_min / 1e3, "kPa", "keeps the seals loaded"],
         ["seal's reverse margin", p.seal_margin / 1e3, "kPa", "a lip seal seals one way"],
         ["mission time", p.mission_time / 3600, "h", "external leakage counted"],
         ["fill temperature", p.T_fill - 273.15, "°C", "workshop"],
         ["free air at 1 atm", 100 * a.air_fraction, "%", "vacuum-filled circuit"],
         ["air-release pressure", st.oil.P_air_release / 1e3, "kPa", "saturated at the fill"],
         ["walls' modulus", a.beta_mech_Pa / 1e9 if math.isfinite(a.beta_mech_Pa) else None,
          "GPa", "fits Table 1's 0.70 GPa at the design point"]]))

    rows = [[r["depth_m"], r["pressure_abs_Pa"] / 1e6, r["water_temperature_C"],
             r["beta_rest_Pa"] / 1e9, r["beta_ratio_fixed"], r["mu_ratio"], r["wn_rad_s"],
             1e3 * r["xc_mission_m"], 1e3 * r["travel_left_m"], r["overpressure_Pa"] / 1e3,
             r["verdict"] + (" (design point)" if r["design_point"] else "")]
            for r in st.depth_rows]
    blocks.append(Table(
        "depth_plant", "Per depth: absolute sea pressure, water temperature, the circuit's "
        "effective $\\beta_{e}$ at the chambers' rest pressure, its ratio to the fixed model's "
        "0.665 GPa, the oil's viscosity over the design point's, the full plant's hydraulic "
        f"natural frequency at $x_{{1}}$ = {dmod.LINEAR_POSITION:g} m holding the load, and "
        "the compensator after the mission (full stroke, 8 h of leakage): its displacement "
        "$x_{c}$ from the surface fill, the travel left, its overpressure, its verdict.",
        [Column("depth", "m (depth)", 5), Column("$P_{sea}$", "MPa", 4), Column("$T$", "°C", 3),
         Column("$\\beta_{e}$", "GPa", 3), Column("ratio", "", 3),
         Column("$\\mu/\\mu^{*}$", "", 3), Column("$\\omega_{h}$", "rad/s", 4),
         Column("$x_{c}$", "mm", 3), Column("travel left", "mm", 3),
         Column("$P_{c} - P_{sea}$", "kPa", 3), Column("compensator")], rows))

    runs = []
    for r in st.run_rows:
        pr = r.get("pressures") or {}
        stable = r["status"] == "stable"
        runs.append([r["policy"], r["controller"], r["depth_m"], r["status"],
                     1e3 * r["e_max_m"] if r.get("e_max_m") is not None else None,
                     r.get("energy_J"), r.get("peak_electrical_W"), r.get("torque_rms_Nm"),
                     r.get("torque_peak_Nm"),
                     pr["worst_below_sea_Pa"] / 1e3 if stable and pr else None,
                     r["motor_verdict"] if stable else (r.get("cause") or "")])
    blocks.append(Table(
        "depth_runs", "Per policy, controller and depth: the run's class, $\\|e\\|_{\\max}$ "
        "(of a limit cycle: not a result), and for stable runs the electrical energy per "
        "cycle, the peak electrical power, the RMS and peak motor torque against the 1 kW "
        f"servo motor's ratings ({fmt_number(st.motor.T_cont, 3)} N m continuous, "
        f"{fmt_number(st.motor.T_peak, 3)} N m peak) and how far the lowest chamber falls "
        "below the sea; for the others, the single change that makes them stable.",
        [Column("policy"), Column("controller"), Column("depth", "m (depth)", 5), Column("class"),
         Column("$\\|e\\|_{\\max}$", "mm", 3), Column("energy", "J", 3),
         Column("peak el. power", "W", 3), Column("RMS torque", "N m", 3),
         Column("peak torque", "N m", 3), Column("below the sea", "kPa", 3),
         Column("motor, or the cure")], runs))
    blocks.append(Figure(ctx.save_figure(plot_depth(st), "depth_study"),
                         "The depth study against depth (dotted vertical line: the paper's "
                         "depth): the fixed model's $\\beta$ ratio with each controller's "
                         "working range, the oil's viscosity and the hydraulic natural "
                         "frequency, $\\|e\\|_{\\max}$ (crosses: limit cycles), the RMS torque "
                         "of the stable runs against the continuous rating, how far the "
                         "lowest chamber falls below the sea, and the compensator's travel and "
                         "overpressure after the mission against the seal's minimum."))
    if st.boundaries:
        blocks.append(Figure(ctx.save_figure(plot_beta_boundary(st), "depth_beta_boundary"),
                             "The linearized sampled loop's gain margin at mid-stroke against "
                             "the ratio of the plant's bulk modulus to the controller's model "
                             "(the oil models off; a gap: the linear loop is unstable), the "
                             "ratios beyond which the simulated runs stop being stable "
                             "(dashed), and the range the fixed model meets between the "
                             "surface and the deepest depth (shaded)."))
    return blocks

