"""Section 'depth': the actuator from the surface to full ocean depth with the oil's physics
(:mod:`eha_analysis.analysis.depth`; runs on the fast engine): the design point, two
controller policies, each run's class, the chamber pressures against the sea, the
compensator's margins from its own oil, and what the conclusions depend on.
"""

from __future__ import annotations

import math

from eha_analysis.analysis import depth as dmod
from eha_analysis.analysis.beta_ratio import POSITIONS, RATIO_RTOL
from eha_analysis.analysis.depth import config_at_depth
from eha_analysis.figures.depth import plot_beta_boundary, plot_depth
from eha_analysis.infra import units
from eha_analysis.report.blocks import Column, Figure, Items, Table, Text, fmt_number
from eha_analysis.report.context import section
from eha_analysis.simulation import engine, user
from eha_analysis.simulation.classify import (
    HF_WINDOW_S,
    MAX_HF_RMS_RAD_S,
    MAX_LIMIT_SHARE,
    MAX_REVERSAL_RATE_HZ,
)
from eha_analysis.simulation.energy import PEAK_TORQUE_TOLERANCE

#: Depths of the report [m]: the CLI's default and the bands where the results change
#: (the top tens of metres, 2000-4000 m; the design depth is added).
REPORT_DEPTHS = (0.0, 50.0, 200.0, 1000.0, 2000.0, 3000.0, 4000.0, 6000.0, 8000.0, 11000.0)
#: Depths and controllers of the quick build (a few depths, one controller).
QUICK_DEPTHS = (0.0, 3000.0, 11000.0)
QUICK_CONTROLLERS = ("C2",)


def _n(v, digits=3):
    return "–" if v is None or (isinstance(v, float) and not math.isfinite(v)) \
        else fmt_number(v, digits)


def _m(z):
    """A depth in metres, as few digits as it needs (8.1 m, 50 m, 436.4 m, 11000 m)."""
    return f"{units.fmt(z, 2 if z < 10 else 4, trim=True)} m"


def _depths(zs):
    return ", ".join(_m(z)[:-2] for z in zs) + " m" if zs else "no depth"


def _cure(cures: dict, cause) -> str:
    """A run's cure as a letter of the table's note (the same cure, the same letter)."""
    if not cause:
        return ""
    if cause not in cures:
        cures[cause] = "abcdefghijklmnopqrstuvwxyz"[len(cures) % 26]
    return f"cure ({cures[cause]})"


def _kpa(pa, digits=3):
    return f"{fmt_number(pa / 1e3, digits)} kPa"


def _air_release_text(st) -> str:
    """The runs whose lowest chamber falls below the oil's air-release pressure: stable runs
    only (a limit cycle's pressures describe the chattering: not assessed)."""
    assessed = [r for r in st.run_rows if r["status"] == "stable" and r.get("pressures")]
    low = [r for r in assessed if r["pressures"]["lowest_Pa"] < st.oil.P_air_release]
    skipped = [r for r in st.run_rows if r["status"] != "stable"]
    rel = f"the oil's air-release pressure ({_kpa(st.oil.P_air_release, 4)} absolute)"
    text = ("Below " + rel + " fall: " + ", ".join(
        f"{r['controller']} {r['policy']} at {_m(r['depth_m'])} "
        f"({_kpa(r['pressures']['lowest_Pa'], 4)} absolute)" for r in low) + "."
            if low else "No stable run's chamber falls below " + rel + ".")
    if skipped:
        text += (f" The {len(skipped)} runs that are not stable are not assessed (their "
                 "pressures describe the chattering).")
    return text


def energy_continuity(st, cfg, duration, controller="C1-high") -> dict | None:
    """Why the design-depth run's motor figures differ from Table 2's (same controller):
    the energy drawn (this section's column) and the net energy with regeneration (Table
    2's), and the peak electrical power of Table 2's run alone, with the motor's limits,
    and with the compensator's overpressure after the dive (``dp_c0``, which Table 2's runs
    do not have). None where the design-depth run is not stable."""
    if controller not in st.controllers:
        return None
    r = st.run(controller, st.design.depth_m, "scheduled" if "scheduled" in st.policies
               else st.policies[0])
    if r["status"] != "stable" or r.get("energy_drawn_J") is None:
        return None
    dp_c0 = config_at_depth(cfg, st.design.depth_m, st.env, st.oil, r["policy"], st.params,
                            st.design).plant.dp_c0
    ref = engine.simulate(cfg, controller, duration=duration).energy(st.motor, st.pump)
    pre = engine.simulate(cfg.with_overrides({"plant": {"dp_c0": dp_c0}}), controller,
                          duration=duration).energy(st.motor, st.pump)
    return {"controller": controller, "policy": r["policy"],
            "table2_net_J": ref.energy_in_J, "table2_drawn_J": ref.energy_drawn_J,
            "depth_drawn_J": r["energy_drawn_J"],
            "table2_peak_W": ref.peak_electrical_power_W,
            "depth_peak_W": r["peak_electrical_W"], "dp_c0_Pa": dp_c0,
            "table2_with_dp_c0_peak_W": pre.peak_electrical_power_W}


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


#: A limit cycle whose time at the motor's limits starts within this long after the shock's
#: start is said to be set off by the shock [s] (the shock's size is ours, not the paper's).
SHOCK_ONSET_S = 2.0


def _shock_set_off(r, shock) -> str:
    """' set off by the shock ...' where a run's time at the limits starts just after it."""
    win = (r.get("run_class") or {}).get("limit_window_s")
    if not (shock.enabled and win and 0.0 <= win[0] - shock.time <= SHOCK_ONSET_S):
        return ""
    return (f"; at the limits from {fmt_number(win[0], 4)} to {fmt_number(win[1], 4)} s, "
            f"set off by the {fmt_number(shock.time, 3)} s shock, whose size is ours")


def _classes_text(st, c, pol, shock) -> str:
    """Where a controller's runs are stable and where not, with each one's cure."""
    runs = [st.run(c, z, pol) for z in st.depths_m]
    bad = [r for r in runs if r["status"] != "stable"]
    if not bad:
        return f"stable at all {len(runs)} depths"
    parts = []
    for r in bad:
        why = "; ".join(r["run_class"]["reasons"]) if r.get("run_class") and r["run_class"]["reasons"] \
            else ""
        parts.append(f"{r['status']} at {_m(r['depth_m'])} ({why}" + _shock_set_off(r, shock)
                     + (f"; {r['cause']}" if r.get("cause") else "") + ")")
    good = [r["depth_m"] for r in runs if r["status"] == "stable"]
    return f"stable at {_depths(good)}; " + "; ".join(parts)


@section("depth", "Deep-sea physics to full ocean depth")
def build_depth(ctx):
    depths = QUICK_DEPTHS if ctx.quick else REPORT_DEPTHS
    ctrls = QUICK_CONTROLLERS if ctx.quick else dmod.DEFAULT_CONTROLLERS
    st = dmod.depth_study(ctx.cfg, depths, ctrls, duration=ctx.duration, progress=ctx.bars(),
                          with_variants=not ctx.quick)
    summ = dmod.summary(st)
    ctx.save_json("depth_study", {"summary": summ, **st.to_dict()})
    d, a, p = st.design, st.design.anchor, st.params
    zmax = max(st.depths_m)
    deep = st.depth_row(zmax)
    cont = continuity(st, ctx.cfg, ctx.duration)
    worst = max((abs(x[5] - 1.0) for x in cont if math.isfinite(x[5])), default=math.nan)

    blocks = [Text(
        "C1-high is the paper's ESO-based backstepping controller with its high gains, C2 the "
        "classic backstepping controller. Two controller policies: **fixed** keeps Table 1's "
        "model (0.95 × 0.70 GPa and 0.95 × Table 1's $B_{m}$) at every depth, a robustness "
        "question; **scheduled** takes the model's $\\beta_{e}$ and $B_{m}$ from the oil at "
        "the depth (0.95 of the circuit's), what a designer would schedule if the circuit's "
        "$\\beta_{e}$ at depth were known (it rests on our split of the compliance between "
        "walls and air, below). Each run is "
        "classified by our criteria: **stable**; **limit cycle**, when its pump speed reverses "
        f"more than {fmt_number(MAX_REVERSAL_RATE_HZ, 2)} times a second or has more than "
        f"{fmt_number(MAX_HF_RMS_RAD_S, 2)} rad/s RMS of ripple above "
        f"{fmt_number(0.443 / HF_WINDOW_S, 2)} Hz (above every loop's bandwidth); "
        f"**saturated**, when it does neither but sits at the motor's torque or speed limit "
        f"in more than {fmt_number(100 * MAX_LIMIT_SHARE, 2)} % of the samples; or "
        "**diverged**. The tracking error, energy and torques of a limit cycle or a saturated "
        "run describe the chattering or the saturation, not the task: they are not given as "
        "demand; what is given is the single change that makes the run stable. A class holds at the depth that was run, "
        f"nothing is claimed between the depths ({_depths(st.depths_m)}).")]

    items = [
        f"**Design point.** Table 1's $P_{{s0}}$ = {fmt_number(d.pressure_abs_Pa / 1e6, 3)} MPa "
        f"is read as absolute: the sea's absolute pressure (TEOS-10) reaches it at "
        f"{_m(d.depth_m)}, where the water is {fmt_number(d.temperature_K - 273.15, 3)} °C "
        f"(30° latitude, a typical open-ocean profile). The oil, a VG 32 mineral hydraulic oil "
        f"with {fmt_number(100 * a.air_fraction, 2)} % free air, has "
        f"{fmt_number(a.beta_fluid_Pa / 1e9, 3)} GPa there; walls (hoses, housings, seals) of "
        f"{_n(a.beta_mech_Pa / 1e9)} GPa in series, fitted to make it so, give Table 1's "
        f"{fmt_number(a.beta_Pa / 1e9, 3)} GPa. Table 1's friction and leakages hold at the "
        f"oil's viscosity there."]
    if cont:
        items.append(
            "**Continuity with Table 2.** At the design depth "
            + " and ".join(sorted({x[0] for x in cont}))
            + f" reproduce the paper preset's tracking errors ($\\|e\\|_{{\\max}}$, "
            f"$\\|e\\|_{{1}}$, $\\|e\\|_{{s}}$) within {fmt_number(100 * worst, 2)} % under both "
            "policies (our check, threshold 2 %). The motor's load is not the same: these runs "
            "have the motor's torque limit in the loop, Table 2's runs have none.")
    stable_rows = [r for r in st.run_rows if r["status"] == "stable" and r.get("pressures")]
    if stable_rows:
        dips = {(r["policy"], r["controller"], r["depth_m"]): r["pressures"]["worst_below_sea_Pa"]
                for r in stable_rows}
        below = sorted({k[2] for k, v in dips.items() if v > p.seal_margin})
        sealed = sorted({k[2] for k, v in dips.items() if v <= p.seal_margin})
        at_z = [v for k, v in dips.items() if k[2] == zmax]
        at_design = [v for k, v in dips.items() if k[2] == d.depth_m]
        orifice = next((v for v in st.variants if v["variant"] == "orifice valve"
                        and "error" not in v), None)
        orifice_dip = max((r["below_sea_Pa"] for r in orifice["runs"]
                           if r["status"] == "stable" and r.get("below_sea_Pa") is not None
                           and r["depth_m"] == max(orifice["depths_m"])), default=None) \
            if orifice else None
        orifice_all = [r["below_sea_Pa"] for r in orifice["runs"] if r["status"] == "stable"
                       and r.get("below_sea_Pa") is not None] if orifice else []
        items.append(
            "**Sea water at the rod seal.** In motion the chamber tied to the compensator is "
            "fed through the pressure-operated valve, whose pressure drop pulls it below the "
            "compensator, and below the sea: "
            + (f"by {_kpa(max(at_design))} at the design depth despite the compensator's "
               f"{_kpa(st.depth_row(d.depth_m)['dp_c0_Pa'])} overpressure, " if at_design else "")
            + (f"by {_kpa(max(at_z))} at {_m(zmax)}" if at_z else "")
            + f", where the oil is {fmt_number(deep['oil_kinematic_viscosity_m2_s'] * 1e6, 3)} "
            f"mm²/s and the laminar valve passes {fmt_number(deep['mu_ratio'], 3)} times less "
            f"oil per pascal than at the design point. By our criterion (no reverse pressure "
            f"difference on the seal, margin {_kpa(p.seal_margin)}) every stable run at "
            f"{_depths(below)} is an ingress risk; at {_depths(sealed)} the chambers stay above "
            "the sea."
            + (f" With a valve of constant conductance (the design point's $G_{{v}}$ at every "
               f"depth: the variant 'orifice valve' below) the lowest chamber at "
               f"{_m(max(orifice['depths_m']))} is {_kpa(orifice_dip)} below the sea instead: "
               "the growth with depth is the laminar valve's viscosity; the reverse pressure "
               f"itself stays at every depth of that variant ({_kpa(min(orifice_all))} to "
               f"{_kpa(max(orifice_all))}, the surface included), so sealing needs a larger "
               f"valve than our $G_{{v}}$ (the paper gives none; the assumptions section), "
               "which we have not run."
               if orifice_dip and orifice_all else "")
            + " " + _air_release_text(st))
    for pol in st.policies:
        for c in st.controllers:
            text = f"**{c}, {pol} model:** {_classes_text(st, c, pol, ctx.cfg.scenario.shock)}"
            # variants that make a run not stable where our own run of it is stable
            var_bad = sorted({v["variant"] for v in st.variants if "error" not in v
                              for r in v["runs"] if r["controller"] == c
                              and r["policy"] == pol
                              and r["status"] not in ("stable", "not run")
                              and st.run(c, r["depth_m"], pol)["status"] == "stable"})
            plural = "s" if len(var_bad) > 1 else ""
            text += (f" (with our assumptions; the variant{plural} "
                     + ", ".join(f"'{x}'" for x in var_bad)
                     + (" below makes" if len(var_bad) == 1 else " below make")
                     + " runs at some of these depths not stable)." if var_bad else ".")
            if pol == "fixed" and c in st.boundaries:
                b = st.boundaries[c]
                bd = b["depths"]

                def rng(lo, hi):
                    return (f"{fmt_number(max(lo), 3)} to " if lo else "below the grid's "
                            f"{fmt_number(b['grid'][0], 2)} to ") + (
                        f"{fmt_number(min(hi), 3)}" if hi else
                        f"beyond the grid's {fmt_number(b['grid'][-1], 2)}")
                same_up = bool(b["linear_upper"] == b["sim_upper"] and b["sim_upper"])
                same_lo = bool(b["linear_lower"] == b["sim_lower"] and b["sim_lower"])
                same = same_up or same_lo
                text += (f" With the oil models off, its runs work for "
                         f"$\\beta_{{plant}}/\\beta_{{ctrl}}$ from "
                         f"{rng(b['sim_lower'], b['sim_upper'])}, its linearized loop (stable "
                         f"at $x_{{1}}$ = {', '.join(fmt_number(1e3 * x, 3) for x in POSITIONS)} "
                         f"mm) from "
                         f"{rng(b['linear_lower'], b['linear_upper'])}; the fixed model meets "
                         f"{fmt_number(bd['ratio_range'][0], 2)} to "
                         f"{fmt_number(bd['ratio_range'][1], 3)} between the surface and "
                         f"{_m(bd['depths_m_range'][1])}")
                if same:
                    which = ("both limits" if same_up and same_lo else
                             "the upper limit" if same_up else "the lower limit")
                    text += (f" (the run-based and the linear limits coincide at {which}, both "
                             f"bisected to {fmt_number(100 * RATIO_RTOL, 2)} % on the same "
                             "grid: there the runs start to chatter where the sampled linear "
                             "loop loses stability"
                             + ("" if same_up and same_lo else
                                "; at the other they differ, as the ranges show: the "
                                "viscosity and the valve act besides the ratio") + ")")
                lower = bd.get("sim_lower") or []
                text += (f", so it leaves that range from the surface down to {_m(max(lower))} depth "
                         "(the oil too soft)." if lower else ", inside that range.")
                soft = b.get("matched_softest_Pa")
                if soft:
                    text += (f" The range is measured around Table 1's 0.70 GPa; its gains "
                             f"need a circuit of at least {fmt_number(max(soft) / 1e9, 2)} GPa "
                             f"even with a model that follows it (the 0.95 mismatch), which "
                             f"the surface's {fmt_number(st.depth_row(min(st.depths_m))['beta_rest_Pa'] / 1e9, 2)} "
                             "GPa is not; the viscosity and the valve act besides the ratio.")
            r = st.run(c, zmax, pol)
            if r["status"] == "stable":
                n_rev = r["run_class"]["reversals"]
                text += (f" At {_m(zmax)}: {n_rev} speed reversal{'s' if n_rev != 1 else ''} "
                         f"in {fmt_number(st.duration_s, 2)} s, RMS motor torque "
                         f"{_n(r['torque_rms_Nm'])} N m against the continuous "
                         f"{fmt_number(st.motor.T_cont, 3)} N m, {_n(r['energy_drawn_J'])} J "
                         f"drawn per cycle ({r['motor_verdict']}).")
            items.append(text)
    peaks = [r for r in stable_rows if r.get("peak_electrical_W") is not None]
    if peaks:
        top = max(peaks, key=lambda r: r["peak_electrical_W"])
        fric = deep["B_m_eff_N_s_m"] / ctx.cfg.plant.B_m
        shallow = min(peaks, key=lambda r: (r["depth_m"], r["energy_drawn_J"]))
        deepest = [r for r in peaks if r["depth_m"] == zmax]
        m = st.motor
        w_pks = sorted(r["speed_peak_rad_s"] for r in peaks if r.get("speed_peak_rad_s"))
        over = [r for r in st.run_rows
                if r["status"] == "stable" and r.get("motor_verdict") == "exceeds ratings"]
        items.append(
            "**Motor.** The energy drawn per cycle (the scenario's extension and retraction, "
            f"{fmt_number(st.duration_s, 2)} s) rises from "
            f"{_n(shallow['energy_drawn_J'])} J at {_m(shallow['depth_m'])} to "
            + (f"{_n(max(r['energy_drawn_J'] for r in deepest))} J at {_m(zmax)}"
               if deepest else f"{_n(max(r['energy_drawn_J'] for r in peaks))} J")
            + " (not monotonically: runs that touch the torque limit after the shock draw "
            f"more; the table of runs below), most of it the cold oil's friction "
            f"({fmt_number(fric, 2)} times Table 1's $B_{{m}}$ at {_m(zmax)}, half of $B_{{m}}$ "
            "taken as viscous). The peak electrical power of a stable run reaches "
            f"{_n(top['peak_electrical_W'])} W ({top['controller']} {top['policy']}, "
            f"{_m(top['depth_m'])}), "
            f"{fmt_number(top['peak_electrical_W'] / (m.T_cont * m.w_rated), 2)} times the "
            f"motor's rated {_n(m.T_cont * m.w_rated)} W, at its peak torque and speed "
            "limits: a run that touches its limits is a transient at the edge of the motor "
            "model, not a demand to size a motor by. 'Within ratings' in the tables means "
            "within the motor model's limits: RMS torque up to the continuous "
            f"{fmt_number(m.T_cont, 3)} N m, peak torque up to {fmt_number(m.T_peak, 3)} N m "
            f"(a sample {fmt_number(100 * PEAK_TORQUE_TOLERANCE, 2)} % above counts as within: "
            "the limit holds at each sample's start), speed up to "
            f"{fmt_number(m.w_max, 3)} rad/s and the motor's mechanical power $|T_{{em}} w|$ "
            f"up to {_n(m.T_peak * m.w_rated)} W (peak torque at the rated speed: above it a "
            f"servo's torque falls as its voltage limits it; ours)"
            + (": " + ", ".join(f"{r['controller']} {r['policy']} at {_m(r['depth_m'])}"
                                for r in over) + " exceed the ratings"
               if over else "") + ". The stable runs' pumps peak at "
            f"{fmt_number(w_pks[0], 3)} to {fmt_number(w_pks[-1], 3)} rad/s in the move, "
            f"{fmt_number(w_pks[0] / m.w_rated, 3)} to {fmt_number(w_pks[-1] / m.w_rated, 3)} "
            f"times the rated {fmt_number(m.w_rated, 3)} rad/s (the trajectory asks for it); the "
            "motor model in the loop gives its peak torque at every speed up to that limit (an "
            "assumption; the power rating flags the runs where it matters), and the drive's "
            "current, the bus voltage and the supply are not checked.")
    c = st.compensator
    failing = [r for r in st.depth_rows if r["verdict"] != "holds"]
    sz = c["sizing"]
    fill = ctx.cfg.plant.A_e * p.travel * p.fill_fraction
    warm = st.oil.alpha_T * c["V_charge_m3"]  # expansion per kelvin above the fill [m^3/K]
    items.append(
        f"**Compensator.** It holds {fmt_number(1e3 * c['V_fill_m3'], 3)} L of oil "
        f"($A_{{e}}$ × {fmt_number(1e3 * p.travel, 3)} mm of travel) for a circuit of "
        f"{fmt_number(1e3 * c['V_circuit_m3'], 3)} L and a rod volume of "
        f"{fmt_number(1e3 * c['rod_volume_m3'], 3)} L; its spring gives "
        f"{_kpa(p.dp_fill)} over the sea when filled at the surface. "
        + ("It holds the mission at every depth" if not failing else
           "It fails at " + ", ".join(f"{_m(r['depth_m'])} ({r['verdict']})" for r in failing))
        + f" by its own criteria (a static budget: travel left, overpressure at least "
        f"{_kpa(p.dp_min)}; it does not prevent the reverse pressure at the rod seal in "
        "motion, above): at "
        f"{_m(zmax)} the dive and the mission draw {fmt_number(1e3 * deep['dV_mission_m3'], 3)} "
        f"L ($x_{{c}}$ = {fmt_number(1e3 * deep['xc_mission_m'], 3)} mm), leaving "
        f"{fmt_number(1e3 * deep['travel_left_m'], 3)} mm of travel and "
        f"{_kpa(deep['overpressure_Pa'])}. The smallest travel for that depth, with nothing "
        f"left at its end, is {fmt_number(1e3 * sz['travel_min_m'], 3)} mm: less than the "
        f"{fmt_number(1e3 * deep['xc_mission_m'], 3)} mm drawn here, because a smaller "
        "compensator holds less oil of its own to shrink with the cold and the pressure. Its "
        f"preload must be at least {_kpa(sz['dp_fill_min_Pa'])}, "
        f"the spring's force at the empty end being positive over "
        f"{fmt_number(1e3 * p.s_fill, 3)} mm of filled travel (the seal's criterion alone "
        f"would need {_kpa(p.dp_min + ctx.cfg.plant.K_x * deep['xc_mission_m'] / ctx.cfg.plant.A_e)}). "
        f"Filled to " + ", ".join(f"{fmt_number(100 * f['fill_fraction'], 2)} %"
                                  for f in c["fill_sensitivity"])
        + " of its travel it keeps " + ", ".join(f"{fmt_number(1e3 * f['travel_left_m'], 3)} mm"
                                                 for f in c["fill_sensitivity"])
        + f" at {_m(zmax)}. Filled full at {fmt_number(p.T_fill - 273.15, 2)} °C it has no "
        f"room for the oil's expansion on a warm deck ({fmt_number(1e3 * warm, 2)} L, "
        f"{fmt_number(1e3 * warm / ctx.cfg.plant.A_e, 2)} mm of travel, per kelvin). Table 1's "
        f"$V_{{c0}}$ = {fmt_number(1e3 * c['V_c0_m3'], 3)} L cannot be this oil: behind "
        f"{fmt_number(1e4 * ctx.cfg.plant.A_e, 3)} cm² it would need "
        f"{fmt_number(1e3 * c['V_c0_travel_m'], 2)} mm of travel; it stays eq. (5)'s "
        f"compressible "
        f"volume, where it changes the loop by less than a part per million (the sensitivity "
        f"section's tornado); the budget counts the fill, {fmt_number(1e3 * fill, 3)} L.")
    if st.variants:
        items.append("**What these conclusions depend on** (each assumption changed alone, "
                      f"the runs at {_depths(sorted(set(st.variants[0].get('depths_m', []))))}"
                      "): " + " ".join(f"{v['what'][0].upper() + v['what'][1:]}: {dmod.variant_summary(v)}."
                                       for v in st.variants))
    blocks.insert(1, Items(items))  # the definitions above, then the conclusions

    blocks.append(Text("The oil, compensator, seal and mission assumptions of this study (ours; "
                       "the paper gives none of them) are in the [table of deviations]"
                       "(#tab-deviations), each with its reason."))
    rows = [[r["depth_m"], r["pressure_abs_Pa"] / 1e6, r["water_temperature_C"],
             r["beta_rest_Pa"] / 1e9, r["beta_ratio_fixed"], r["mu_ratio"],
             r["B_m_eff_N_s_m"] / (ctx.cfg.plant.B_m * ctx.cfg.mismatch.B_m_factor),
             r["wn_rad_s"], 1e3 * r["xc_mission_m"], 1e3 * r["travel_left_m"],
             r["overpressure_Pa"] / 1e3,
             r["verdict"] + (" (design point)" if r["design_point"] else "")]
            for r in st.depth_rows]
    # the study's figure first: it floats to the top of a page while the tables fill the rest
    blocks.append(Figure(ctx.save_figure(plot_depth(st), "depth_study"),
                         "The depth study against depth (dotted vertical line: the paper's "
                         "depth): the fixed model's $\\beta$ ratio against each controller's "
                         "working range, the circuit's $\\beta_{e}$ and the hydraulic natural "
                         "frequency; $\\|e\\|_{\\max}$ (crosses and pluses: runs that are not "
                         "stable); for the stable runs the RMS torque against the continuous "
                         "rating, the energy drawn per cycle and how far the lowest chamber "
                         "falls below the sea; the compensator's travel and overpressure after "
                         "the dive and after the mission against the seal's minimum."))
    boundary = []  # the boundary figure, placed after the runs' table (below)
    if st.boundaries:
        boundary.append(Figure(ctx.save_figure(plot_beta_boundary(st), "depth_beta_boundary"),
                             "With the oil models off: the linearized sampled loop's gain "
                             "margin, at the least stable of $x_{1}$ = 50, 150 and 250 mm, "
                             "against the ratio of the plant's bulk modulus to the controller's "
                             "model (a gap: the linear loop is unstable there), the ratios "
                             "beyond which the simulated runs stop being stable (dashed), and "
                             "the range of ratios the fixed model meets between the surface "
                             "and the deepest depth of the study (shaded)."))
    blocks.append(Table(
        "depth_plant", "Per depth: absolute sea pressure, water temperature, the circuit's "
        "effective $\\beta_{e}$ at the chambers' rest pressure and its ratio to the fixed "
        "model's 0.665 GPa, the oil's viscosity over the design point's and the plant's "
        "friction over the fixed model's, the full plant's hydraulic natural frequency at "
        f"$x_{{1}}$ = {units.fmt_quantity(dmod.LINEAR_POSITION, 'm')} holding the load (it "
        f"rises faster than "
        "$\\sqrt{\\beta_{e}}$ because the thick oil's valve decouples the compensator), and "
        "the compensator after the mission (full stroke, 8 h of leakage): its displacement "
        "$x_{c}$ from the surface fill, the travel left, its overpressure and its verdict.",
        [Column("depth", "m (depth)", 5, trim=True), Column("$P_{sea}$", "MPa", 4), Column("$T$", "°C", 3),
         Column("$\\beta_{e}$", "GPa", 3), Column("ratio", "", 3),
         Column("$\\mu/\\mu^{*}$", "", 3), Column("friction ratio", "", 3),
         Column("$\\omega_{h}$", "rad/s", 4), Column("$x_{c}$", "mm", 3),
         Column("travel left", "mm", 3), Column("$P_{c} - P_{sea}$", "kPa", 3),
         Column("compensator")], rows))
    runs, cures = [], {}  # a cure's text is said once, in the table's note, by letter
    for r in st.run_rows:
        pr = r.get("pressures") or {}
        stable = r["status"] == "stable"
        runs.append([r["policy"], r["controller"], r["depth_m"], r["status"],
                     1e3 * r["e_max_m"] if stable and r.get("e_max_m") is not None else None,
                     r.get("energy_drawn_J"), r.get("peak_electrical_W"), r.get("torque_rms_Nm"),
                     r.get("torque_peak_Nm"),
                     pr["worst_below_sea_Pa"] / 1e3 if stable and pr else None,
                     r["motor_verdict"] if stable else _cure(cures, r.get("cause"))])
    runs_table = (Table(
        "depth_runs", "Per policy, controller and depth: the run's class; for stable runs "
        "$\\|e\\|_{\\max}$, the electrical energy drawn per cycle, the peak electrical power, "
        "the RMS and peak motor torque against the ratings of the servo motor "
        f"(rated {fmt_number(st.motor.T_cont * st.motor.w_rated, 3)} W: "
        f"{fmt_number(st.motor.T_cont, 3)} N m continuous, {fmt_number(st.motor.T_peak, 3)} "
        "N m peak; the motor column also checks the peak speed and the motor's peak power "
        f"against peak torque at rated speed, "
        f"{fmt_number(st.motor.T_peak * st.motor.w_rated, 3)} W) and how far the lowest chamber falls below the sea (negative: it stays "
        "above); for the others the single change that makes them stable (by letter: the "
        "note below the table).",
        [Column("policy"), Column("controller"), Column("depth", "m (depth)", 5, trim=True),
         Column("class"), Column("$\\|e\\|_{\\max}$", "mm", 3), Column("energy drawn", "J", 3),
         Column("peak el. power", "W", 3), Column("RMS torque", "N m", 3),
         Column("peak torque", "N m", 3), Column("below the sea", "kPa", 3),
         Column("motor, or the cure")], runs,
        note="; ".join(f"({k}) {text}" for text, k in cures.items()) + "." if cures else ""),)
    # how the runs' energy and power compare with Table 2's
    ec = energy_continuity(st, ctx.cfg, ctx.duration)
    if ec:
        blocks.append(Text(
            f"**Energy and power against Table 2.** The table of runs below gives the energy "
            f"drawn per cycle: {ec['controller']} {_n(ec['depth_drawn_J'])} J at the design "
            f"depth ({ec['policy']}) against {_n(ec['table2_drawn_J'])} J drawn in Table 2's "
            f"run, whose table gives the net energy with regeneration "
            f"({_n(ec['table2_net_J'])} J). The peak electrical power rises from "
            f"{_n(ec['table2_peak_W'])} W (Table 2) to {_n(ec['depth_peak_W'])} W, mostly "
            f"through the compensator's overpressure after the dive "
            f"({_kpa(ec['dp_c0_Pa'], 3)}, which Table 2's runs do not have): Table 2's run with "
            f"it alone peaks at {_n(ec['table2_with_dp_c0_peak_W'])} W."))
    if st.variants:
        # one row per variant, policy and controller, one column per depth: a stable run's
        # lowest chamber below the sea [kPa], else its class
        depths = sorted({r["depth_m"] for v in st.variants for r in v.get("runs", [])})
        cells: dict = {}
        for v in st.variants:
            for r in v.get("runs", []):
                key = (v["variant"], r["policy"], r["controller"])
                stable = r["status"] == "stable" and r.get("below_sea_Pa") is not None
                cells.setdefault(key, {})[r["depth_m"]] = (r["below_sea_Pa"] / 1e3 if stable
                                                            else r["status"])
        vrows = [list(key) + [c.get(z) for z in depths] for key, c in cells.items()]
        blocks.append(Table(
            "depth_variants", "What the conclusions depend on: the runs again with one "
            "assumption changed ('air': Table 1's modulus from 15 % free air instead of the "
            "walls; 'more air': 0.5 % free air; 'orifice valve': a valve whose flow does not "
            "depend on the viscosity). Each depth's column: how far the lowest chamber of a "
            "stable run falls below the sea (negative: it stays above), or the run's class; "
            "'not run': the scheduled model would lie beyond the mismatch's allowed range (the "
            "circuit at the surface is then a few MPa stiff).",
            [Column("variant"), Column("policy"), Column("controller")]
            + [Column(f"depth {_m(z)}", "kPa", 3, align="right") for z in depths], vrows))
    # the order that fills the pages: the study's figure takes a page of its own while the
    # plant's and the variants' tables and the energy text fill the page the conclusions end
    # on; the runs' table, a page long, follows whole and the boundary figure after it
    return blocks + list(runs_table) + boundary
