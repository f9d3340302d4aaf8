"""Depth study: the entry point :func:`depth_study` and its summary."""

from __future__ import annotations

import dataclasses
import time

from eha_analysis.analysis import compensator as compmod
from eha_analysis.analysis.depth.design import design_point
from eha_analysis.analysis.depth.inputs import (
    DEFAULT_CONTROLLERS,
    DEFAULT_DEPTHS,
    POLICIES,
    check_controllers,
    check_depths,
    check_policies,
)
from eha_analysis.analysis.depth.result import DepthStudy
from eha_analysis.analysis.depth.rows import (
    MOTOR_KEYS,
    VARIANT_DEPTHS,
    _boundary_task,
    _run_chunk,
    _variant_rows,
    depth_row,
    fixed_ratio_depths,
    remembered_classes,
)
from eha_analysis.core.environment import EnvironmentParams
from eha_analysis.core.oil import OilParams
from eha_analysis.core.params import Config
from eha_analysis.infra.errors import ParameterError
from eha_analysis.infra.parallel import progress_bar, run_tasks
from eha_analysis.simulation import user
from eha_analysis.simulation.energy import MotorParams, PumpParams


def depth_study(cfg: Config | None = None, depths=DEFAULT_DEPTHS,
                controllers=DEFAULT_CONTROLLERS, env: EnvironmentParams | None = None,
                oil: OilParams | None = None, params: compmod.CompensatorParams | None = None,
                motor: MotorParams | None = None, pump: PumpParams | None = None,
                duration=None, executor=None, progress=None, speed_limit=True,
                policies=POLICIES, include_design=True, boundary=True,
                with_variants=True) -> DepthStudy:
    """Run the depth study (module docstring).

    Parameters
    ----------
    cfg : Config, optional
        The base parameter set (paper preset): its Table 1 values define the design point.
    depths : sequence of float
        Depths [m] in [0, 11000], covered by the temperature profile.
    controllers : sequence of str
        Controllers run at each depth (default :data:`DEFAULT_CONTROLLERS`: C1-high, C2).
    env, oil, params, motor, pump : optional
        Environment (latitude, salinity, temperature profile), oil, compensator/mission,
        motor and pump; defaults as documented in their classes.
    duration : float, optional
        Length of each run [s] (default: the whole scenario).
    executor : optional
        An :mod:`eha_analysis.infra.parallel` executor for the runs (default: this process).
    progress : bool or None
        Progress bar on stderr (None: on a terminal only).
    speed_limit : bool
        The motor's speed and torque limits in the loop (default).
    policies : sequence of str
        Controller policies (:data:`POLICIES`).
    include_design : bool
        Add the design depth z* to ``depths``.
    boundary : bool
        With ``fixed``: the beta-ratio boundary of each paper controller
        (:mod:`eha_analysis.analysis.beta_ratio`) and the depths where it is crossed.
    with_variants : bool
        Rerun the paper controllers at :data:`VARIANT_DEPTHS` with each of
        :func:`variants` (the assumptions the conclusions hinge on), classes only.

    Returns
    -------
    DepthStudy

    Examples
    --------
    >>> from eha_analysis.analysis.depth import depth_study
    >>> st = depth_study(depths=[6000.0], controllers=["C2"], duration=2.0, progress=False,
    ...                  boundary=False, with_variants=False)
    >>> st.run("C2", 6000.0, "scheduled")["status"]
    'stable'
    """
    t0 = time.perf_counter()
    cfg = Config() if cfg is None else cfg
    env = EnvironmentParams() if env is None else env
    oil = OilParams() if oil is None else oil
    motor = MotorParams() if motor is None else motor
    pump = PumpParams() if pump is None else pump
    params = compmod.CompensatorParams() if params is None else params
    compmod.check_params(cfg.plant, params)
    controllers = check_controllers(controllers, "controllers")
    policies = check_policies(policies, "policies")
    design = design_point(cfg, env, oil)
    depths = check_depths(depths, "depths")
    if include_design and design.depth_m not in depths:
        depths = tuple(sorted(depths + (design.depth_m,)))
    if not env.profile.covers(depths):
        pr = env.profile
        raise ParameterError(f"depths: {min(depths):g}-{max(depths):g} m outside the temperature "
                             f"profile's range [{pr.depths[0]:g}, {pr.depths[-1]:g}] m")
    duration = cfg.run_duration(duration)
    budget = compmod.compensator_budget(cfg.plant, oil, env, depths, params)
    rows = [depth_row(cfg, z, env, oil, design, b, params) for z, b in zip(depths, budget.rows)]
    deepest = max(depths)
    comp = {"V_circuit_m3": budget.V_circuit_m3, "V_fill_m3": budget.V_fill_m3,
            "V_charge_m3": budget.V_charge_m3, "V_c0_m3": cfg.plant.V_c0,
            "V_c0_travel_m": cfg.plant.V_c0 / cfg.plant.A_e,
            "usable_volume_m3": cfg.plant.A_e * params.travel,
            "rod_volume_m3": (cfg.plant.A_1 - cfg.plant.A_2) * cfg.plant.stroke,
            "deepest_holding_mission_m": compmod.deepest_holding_depth(cfg.plant, oil, env,
                                                                       params, True),
            "deepest_holding_dive_m": compmod.deepest_holding_depth(cfg.plant, oil, env,
                                                                    params, False),
            "sizing": dataclasses.asdict(compmod.size_compensator(deepest, cfg.plant, oil, env,
                                                                  params)),
            "fill_sensitivity": compmod.fill_sensitivity(deepest, plant=cfg.plant, oil=oil,
                                                         env=env, params=params)}
    jobs = [(cfg, c, z, env, oil, duration, motor, pump, speed_limit, pol, params, design)
            for pol in policies for c in controllers for z in depths]
    paper = [c for c in controllers if not user.is_spec(c)]
    do_boundary = boundary and "fixed" in policies and speed_limit
    # the boundaries and the variants first: each is some twenty runs
    tasks = {("boundary", c): ("boundary", cfg, c, motor, pump, duration) for c in paper} \
        if do_boundary else {}
    if with_variants and paper:
        tasks["variants"] = ("variants", cfg, tuple(paper), policies, env, oil, params, motor,
                             pump, duration, speed_limit, VARIANT_DEPTHS)
    tasks.update({i: ("runs", [job]) for i, job in enumerate(jobs)})
    out = [None] * len(jobs)
    bounds, varied = {}, []
    bar = progress_bar(total=len(tasks), desc="depth study", unit="task", progress=progress)
    try:
        with remembered_classes(), run_tasks(_study_task, tasks, executor) as results:
            for key, res in results:
                if key == "variants":
                    varied = res
                elif isinstance(key, tuple):
                    bounds[key[1]] = res
                else:
                    out[key] = res[0]
                bar.update(1)
    finally:
        bar.close()
    for c in paper if do_boundary else ():
        bounds[c]["depths"] = fixed_ratio_depths(cfg, env, oil, design, params, bounds[c])
    return DepthStudy(depths_m=depths, controllers=controllers, policies=policies,
                      design=design, depth_rows=rows, run_rows=out, compensator=comp,
                      boundaries={c: bounds[c] for c in paper if c in bounds},
                      variants=varied,
                      duration_s=duration, motor=motor, pump=pump, oil=oil, env=env,
                      params=params, wall_s=time.perf_counter() - t0,
                      speed_limit=bool(speed_limit))


def _study_task(kind, *args):
    """One task of the study: a chunk of runs, a controller's beta-ratio boundary, the
    variants."""
    return {"runs": _run_chunk, "boundary": _boundary_task, "variants": _variant_rows}[kind](
        *args)


def summary(study: DepthStudy) -> dict:
    """The study's conclusions with the numbers behind them (JSON-able).

    Per policy and controller: the classes over depth, the deepest depth, the motor at the
    deepest stable run, the chamber pressures' verdicts; per depth the compensator's
    verdict with its margins; the design point.
    """
    out = {"design_point": study.design.to_dict(), "compensator": {}, "policies": {}}
    for r in study.depth_rows:
        out["compensator"][f"{r['depth_m']:g}"] = {
            "verdict": r["verdict"], "travel_left_m": r["travel_left_m"],
            "overpressure_Pa": r["overpressure_Pa"], "xc_mission_m": r["xc_mission_m"],
            "verdict_dive": r["verdict_dive"]}
    for pol in study.policies:
        per = {}
        for c in study.controllers:
            runs = [study.run(c, z, pol) for z in study.depths_m]
            classes = {f"{r['depth_m']:g}": r["status"] for r in runs}
            deepest = runs[-1]
            per[c] = {"classes": classes,
                      "all_stable": all(r["status"] == "stable" for r in runs),
                      "at_deepest": {k: deepest.get(k) for k in (
                          "status", "e_max_m", "e_1_mm_s", *MOTOR_KEYS[:-3], "motor_verdict")},
                      "deepest_reversal_rate_hz": deepest.get("run_class", {}).get(
                          "reversal_rate_hz"),
                      "ingress": {f"{r['depth_m']:g}": (r.get("pressures") or {}).get("ingress")
                                  for r in runs},
                      "air": {f"{r['depth_m']:g}": (r.get("pressures") or {}).get("air")
                              for r in runs}}
            if pol == "fixed" and c in study.boundaries:
                b = study.boundaries[c]
                per[c]["boundary"] = {k: b[k] for k in ("sim_lower", "sim_upper",
                                                        "linear_lower", "linear_upper")}
                per[c]["boundary_depths_m"] = b["depths"]
        out["policies"][pol] = per
    return out
