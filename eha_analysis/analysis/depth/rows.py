"""Depth study: the pieces of a study (one row per depth, one run per controller and
depth, the diagnosis of a change, the variants, the depth of a fixed ratio).
"""

from __future__ import annotations

import dataclasses
import math
from contextlib import contextmanager

import numpy as np

from eha_analysis.analysis import beta_ratio, compensator as compmod
from eha_analysis.analysis.depth.design import (
    DesignPoint,
    config_at_depth,
    design_point,
    friction,
    plant_at_depth,
    rest_modulus,
)
from eha_analysis.analysis.depth.inputs import LINEAR_POSITION, RATIO_DEPTH_STEP
from eha_analysis.analysis.ingress import chamber_pressures
from eha_analysis.analysis.linear import linearize
from eha_analysis.core import environment as envmod, oil as oilmod, oil_anchor
from eha_analysis.core.environment import EnvironmentParams
from eha_analysis.core.oil import OilParams
from eha_analysis.core.params import Config
from eha_analysis.infra.errors import ParameterError, SimulationDiverged
from eha_analysis.simulation import engine, user
from eha_analysis.simulation.classify import classify, diverged as diverged_class
from eha_analysis.simulation.controllers import TorqueLimit
from eha_analysis.simulation.energy import FIGURE_KEYS, MotorParams, PumpParams


def depth_row(cfg: Config, depth, env: EnvironmentParams, oil: OilParams, design: DesignPoint,
              budget_row, params: compmod.CompensatorParams) -> dict:
    """The controller-independent quantities at one depth (module docstring)."""
    c = config_at_depth(cfg, depth, env, oil, "fixed", params, design)
    pp = c.plant
    T = float(envmod.water_temperature_K(env, depth))
    force = abs(cfg.scenario.load.amplitude) or 200.0
    lm = linearize(pp, LINEAR_POSITION, "extend", "full", force)
    wn, zeta = lm.hydraulic_mode()
    x = lm.op.state
    beta_rest = rest_modulus(pp)
    b = budget_row
    return {"depth_m": float(depth),
            "design_point": bool(abs(float(depth) - design.depth_m) < 1e-6),
            "pressure_abs_Pa": pp.P_s0, "water_temperature_C": T - envmod.ZERO_CELSIUS_K,
            "beta_oil_Pa": float(oilmod.effective_bulk_modulus(
                oil, T, pp.P_s0 + pp.dp_c0, design.anchor.air_fraction)),
            "beta_rest_Pa": beta_rest,
            "beta_P1_Pa": float(oilmod.plant_bulk_modulus(pp, float(x[2]))),
            "beta_P2_Pa": float(oilmod.plant_bulk_modulus(pp, float(x[3]))),
            "beta_ratio_fixed": beta_rest / c.controller_model.beta_e,
            "mu_ratio": pp.mu_ratio, "B_m_eff_N_s_m": friction(pp),
            "C_i_eff": pp.C_i / pp.mu_ratio, "G_v_eff": pp.G_v / pp.mu_ratio,
            "oil_kinematic_viscosity_m2_s": float(oilmod.kinematic_viscosity(oil, T, pp.P_s0)),
            "wn_rad_s": None if wn is None else float(wn),
            "zeta": None if zeta is None else float(zeta),
            "dp_c0_Pa": pp.dp_c0,
            "xc_dive_m": b.xc_dive_m, "travel_left_dive_m": b.travel_left_dive_m,
            "overpressure_dive_Pa": b.overpressure_dive_Pa, "verdict_dive": b.verdict_dive,
            "xc_mission_m": b.xc_mission_m, "travel_left_m": b.travel_left_m,
            "overpressure_Pa": b.overpressure_Pa, "verdict": b.verdict,
            "dV_dive_m3": b.dV_dive_m3, "dV_mission_m3": b.dV_mission_m3}


#: Motor figures of a run row, read only when the run is ``stable``
#: (:meth:`~eha_analysis.simulation.energy.RunEnergy.figures`).
MOTOR_KEYS = FIGURE_KEYS


def run_row(cfg: Config, controller, depth, env: EnvironmentParams, oil: OilParams,
            duration=None, motor: MotorParams | None = None,
            pump: PumpParams | None = None, speed_limit=True, policy="scheduled",
            params: compmod.CompensatorParams | None = None,
            design: DesignPoint | None = None, diagnose=True, valve="laminar",
            figures=True) -> dict:
    """One closed-loop run at ``depth`` on the fast engine: class, metrics, motor, pressures.

    ``speed_limit``: the motor's limits act in the loop: the pump speed command is
    clipped to its ``w_max`` (:func:`eha_analysis.simulation.controllers.saturate`, with
    C4's anti-windup) and the speed it reaches to what its peak torque ``T_peak`` can
    accelerate against the rotor inertia ``J``, its viscous loss and the pump's torque
    (:class:`~eha_analysis.simulation.controllers.TorqueLimit`, when ``J`` > 0); False:
    unlimited.

    The motor figures (:data:`MOTOR_KEYS`) are None unless the run is ``stable`` (and
    ``figures``: off for runs that only need their class); a diverged run has its time
    and message instead of any figure. ``valve``: :func:`plant_at_depth`. A paper controller's
    ``limit cycle`` is rerun with each of :func:`diagnosis_changes` (``diagnose``): the
    row's ``diagnosis`` lists each change with the class it gives, ``cause`` the changes
    that make the run stable.
    """
    motor = MotorParams() if motor is None else motor
    params = compmod.CompensatorParams() if params is None else params
    eta = (PumpParams() if pump is None else pump).eta_mech
    c = config_at_depth(cfg, depth, env, oil, policy, params, design, valve)
    row = {"controller": controller, "depth_m": float(depth), "policy": policy,
           "beta_ctrl_Pa": float(c.controller_model.beta_e)}
    tl = (TorqueLimit(T_peak=motor.T_peak, J=motor.J, B_v=motor.B_v, eta_mech=eta)
          if speed_limit and motor.J > 0 and not user.is_spec(controller) else None)
    w_max = motor.w_max if speed_limit else None
    try:
        run = engine.simulate(c, controller, duration=duration, w_max=w_max, torque_limit=tl)
    except SimulationDiverged as exc:
        rc = _remember((c, controller, duration, w_max, tl), diverged_class(exc))
        row.update(status=rc.kind, run_class=rc.to_dict(), t_diverged_s=exc.time,
                   reason=str(exc), **{k: None for k in MOTOR_KEYS})
    else:
        rc = _remember((c, controller, duration, w_max, tl), classify(run))
        m = run.metrics()
        row.update(status=rc.kind, run_class=rc.to_dict(), e_max_m=m["e_max_m"],
                   e_1_mm_s=m["e_1_mm_s"], e_s_m=m["e_s_m"])
        row.update(run.energy(motor, pump).figures() if rc.stable and figures
                   else {k: None for k in MOTOR_KEYS})
        row["pressures"] = chamber_pressures(run, params.seal_margin, oil.P_air_release).to_dict()
        if not rc.stable:  # the chattering's pressures, kept as evidence, are no verdict
            row["pressures"].update(ingress=f"not assessed ({rc.kind})",
                                    air=f"not assessed ({rc.kind})")
    if not rc.stable and diagnose and not user.is_spec(controller):
        tried = [{"change": what, "class": _simulate_class(cc, controller, duration, w_max,
                                                           tl).kind}
                 for what, cc in diagnosis_changes(cfg, c, policy)]
        row["diagnosis"] = tried
        cures = [d["change"] for d in tried if d["class"] == "stable"]
        row["cause"] = ("stable with " + "; or with ".join(cures)) if cures else \
            "none of the single changes makes it stable"
    return row


def _viscous_plant(pp, **changes):
    """``pp`` with the property models off, its depth's viscous coefficients kept (B_m's
    friction, C_i, C_e, C_p, G_v scaled by ``mu_ratio``) and ``changes`` applied."""
    vf = pp.mu_ratio
    return dataclasses.replace(pp, oil_model=0.0, B_m=friction(pp),
                               C_i=pp.C_i / vf, C_e=pp.C_e / vf, C_p=pp.C_p / vf,
                               G_v=pp.G_v / vf, mu_ratio=1.0, **changes)


def diagnosis_changes(cfg: Config, c: Config, policy) -> list:
    """The single changes tried on a run that is not stable, as (what, Config) pairs.

    ``cfg`` is the base parameter set, ``c`` the run's (:func:`config_at_depth`).
    """
    pp, mm = c.plant, cfg.mismatch
    out = []
    if policy == "fixed":
        out.append(("the controller's model scheduled to the depth", c.with_overrides(
            {"mismatch": {"beta_e_factor": mm.beta_e_factor * rest_modulus(pp) / pp.beta_e,
                          "B_m_factor": mm.B_m_factor * friction(pp) / pp.B_m if pp.B_m
                          else 1.0}})))
    out.append(("the oil's viscosity of the design point",
                c.replace(plant=dataclasses.replace(pp, mu_ratio=1.0))))
    out.append(("the valve's conductance of the design point",
                c.replace(plant=dataclasses.replace(pp, G_v=pp.G_v * pp.mu_ratio))))
    vp = _viscous_plant(pp, beta_e=cfg.plant.beta_e)
    out.append((f"a constant {cfg.plant.beta_e / 1e9:.2f} GPa oil (Table 1's) with a matched "
                "model", c.replace(plant=vp).with_overrides(
                    {"mismatch": {"beta_e_factor": mm.beta_e_factor, "B_m_factor":
                                  mm.B_m_factor}})))
    return out


#: The classes of the runs made so far within :func:`remembered_classes` (None: outside),
#: by the run's arguments (config, controller, duration, w_max, torque limit).
_CLASSES = None


@contextmanager
def remembered_classes():
    """Within the block, a run whose class is all that is needed (:func:`_simulate_class`:
    a diagnosis' change) is not run again where this process has run the same arguments
    already (a variant's run at a depth, another row's change): the run is deterministic,
    so its class is the same."""
    global _CLASSES
    before, _CLASSES = _CLASSES, {}
    try:
        yield
    finally:
        _CLASSES = before


def _remember(key, rc):
    if _CLASSES is not None:
        _CLASSES[key] = rc
    return rc


def _simulate_class(c, controller, duration, w_max, tl):
    """The class of one run (``diverged`` as a class, not an exception)."""
    key = (c, controller, duration, w_max, tl)
    if _CLASSES is not None and key in _CLASSES:
        return _CLASSES[key]
    try:
        run = engine.simulate(c, controller, duration=duration, w_max=w_max, torque_limit=tl)
    except SimulationDiverged as exc:
        return _remember(key, diverged_class(exc))
    return _remember(key, classify(run))


#: Depths at which the study's variants are rerun [m] (the design depth is added).
VARIANT_DEPTHS = (0.0, 3000.0, 11000.0)


def variants(oil: OilParams) -> list:
    """The assumptions the depth study's conclusions hinge on, each changed alone:
    ``[(name, what, oil, valve)]``."""
    return [
        ("air", "Table 1's 0.70 GPa at the design point from free air (15 %) instead of the "
                "walls", dataclasses.replace(oil, anchor="air"), "laminar"),
        ("more air", "0.5 % of free air instead of 0.1 % (the walls anchored to it)",
         dataclasses.replace(oil, air_fraction=max(oil.air_fraction, 0.005)), "laminar"),
        ("orifice valve", "a valve whose flow does not depend on the viscosity ($G_{v}$ of the "
                          "design point at every depth)", oil, "orifice"),
    ]


def _variant_rows(cfg, controllers, policies, env, oil, params, motor, pump, duration,
                  speed_limit, depths):
    """Each variant's runs at ``depths``: classes and chamber pressures (no motor figures,
    no diagnosis), its fixed model's beta ratio at those depths."""
    out = []
    for name, what, oil_v, valve in variants(oil):
        try:
            design = design_point(cfg, env, oil_v)
        except ParameterError as exc:
            out.append({"variant": name, "what": what, "error": str(exc)})
            continue
        zs = tuple(sorted(set(depths) | {design.depth_m}))
        runs = []
        for pol in policies:
            for c in controllers:
                for z in zs:
                    try:
                        runs.append(run_row(cfg, c, z, env, oil_v, duration, motor, pump,
                                            speed_limit, pol, params, design, diagnose=False,
                                            valve=valve, figures=False))
                    except ParameterError as exc:  # e.g. a model beyond the mismatch's range
                        runs.append({"policy": pol, "controller": c, "depth_m": z,
                                     "status": "not run", "reason": str(exc)})
        budget = compmod.compensator_budget(cfg.plant, oil_v, env, zs, params)
        ratio = [rest_modulus(plant_at_depth(cfg, z, env, oil_v, design,
                                             b.overpressure_dive_Pa, valve))
                 / cfg.controller_model.beta_e for z, b in zip(zs, budget.rows)]
        out.append({"variant": name, "what": what, "depths_m": list(zs),
                    "beta_ratio_fixed": ratio, "design_point": design.to_dict(),
                    "runs": [{k: r.get(k) for k in ("policy", "controller", "depth_m",
                                                     "status", "e_max_m", "reason")}
                             | {"below_sea_Pa": (r.get("pressures") or {}).get(
                                 "worst_below_sea_Pa")} for r in runs]})
    return out


def variant_summary(v: dict) -> str:
    """One sentence of a variant of :func:`variants` (a row of :attr:`DepthStudy.variants`)."""
    if "error" in v:
        return v["error"]
    zmax = max(v["depths_m"])
    bad = [f"{r['controller']} {r['policy']} at {r['depth_m']:g} m ({r['status']})"
           for r in v["runs"] if r["status"] not in ("stable", "not run")]
    # a run refused before it started (e.g. a scheduled model beyond the mismatch's range)
    # is no evidence of stability either way: said apart
    skipped = [f"{r['controller']} {r['policy']} at {r['depth_m']:g} m"
               for r in v["runs"] if r["status"] == "not run"]
    dips = [r["below_sea_Pa"] for r in v["runs"] if r["status"] == "stable"
            and r.get("below_sea_Pa") is not None and r["depth_m"] == zmax]
    return (f"the fixed model meets {min(v['beta_ratio_fixed']):.2g} to "
            f"{max(v['beta_ratio_fixed']):.3g}; "
            + ("every run stable" if not bad and not skipped else
               "every run that ran stable" if not bad else "not stable: " + ", ".join(bad))
            + (f"; not run (a model beyond the controllers' range): {', '.join(skipped)}"
               if skipped else "")
            + (f"; lowest chamber {max(dips) / 1e3:.3g} kPa below the sea at {zmax:g} m"
               if dips else ""))


def _run_chunk(jobs):
    return [run_row(*job) for job in jobs]


def _boundary_task(cfg, controller, motor, pump, duration):
    return beta_ratio.beta_boundary(cfg, controller, motor, pump, duration).to_dict()


def fixed_ratio_depths(cfg: Config, env, oil, design, params, boundary: dict) -> dict:
    """The depths [m] where the fixed policy's beta ratio crosses ``boundary``'s simulated and
    linear limits (a grid of :data:`RATIO_DEPTH_STEP` m over the profile; None if never).

    Returns ``{"sim_lower": [z, ...], "sim_upper": ..., "linear_lower": ..., ...}``: the
    depths at which the ratio crosses the limit's midpoint.
    """
    pr = env.profile
    z = np.arange(pr.depths[0], min(pr.depths[-1], envmod.MAX_DEPTH) + 0.5 * RATIO_DEPTH_STEP,
                  RATIO_DEPTH_STEP)
    z[-1] = min(z[-1], pr.depths[-1], envmod.MAX_DEPTH)
    budget = compmod.compensator_budget(cfg.plant, oil, env, z, params)
    dp = np.array([b.overpressure_dive_Pa for b in budget.rows])
    sea = envmod.sea_state(env, z)
    # rest_modulus of plant_at_depth on the whole grid at once (the same oil model:
    # core.oil_anchor.circuit_bulk_modulus is plant_bulk_modulus's formula, tests/test_depth.py)
    a = design.anchor
    beta = oil_anchor.circuit_bulk_modulus(oil, sea.temperature_C + envmod.ZERO_CELSIUS_K,
                                       sea.pressure_abs_Pa + dp, a.air_fraction, a.c_mech_per_Pa)
    ratio = np.asarray(beta, float) / cfg.controller_model.beta_e
    out = {"depths_m_range": [float(z[0]), float(z[-1])],
           "ratio_range": [float(ratio.min()), float(ratio.max())]}
    for key in ("sim_lower", "sim_upper", "linear_lower", "linear_upper"):
        pair = boundary.get(key)
        if pair is None:
            out[key] = None
            continue
        r = math.sqrt(pair[0] * pair[1])
        s = np.sign(ratio - r)
        k = np.nonzero(s[1:] * s[:-1] < 0)[0]
        out[key] = [float(z[i] + (r - ratio[i]) * (z[i + 1] - z[i]) / (ratio[i + 1] - ratio[i]))
                    for i in k]
    return out
