r"""The depth study: the actuator from the surface to full ocean depth with the oil's physics.

Sea pressure alone changes nothing in the paper's model: every pressure enters
relative to P_s0 and beta_e, B_m and the leakage coefficients are constants, so
raising P_s0 shifts both chambers and the compensator together
(``tests/test_depth.py`` checks it). What depth does goes through the oil, the
compensator and the controller's model of them, which this study puts in.

The design point: Table 1 is the oil at the paper's depth
----------------------------------------------------------
Table 1's :math:`P_{s0}` = 4.5 MPa is read as the absolute sea pressure; TEOS-10 puts
it at the paper's depth (436 m with the default latitude and profile), where the soaked
oil is at the water's temperature (9.3 °C). Table 1's values are taken to hold there:

* :math:`\beta_e` = 0.70 GPa is the circuit's effective bulk modulus at that pressure and
  temperature: the oil model (with its 0.1 % of free air) gives 1.89 GPa there, so the
  rest of the compliance is put in the circuit's walls (hoses, housings, seals) in
  series with the oil, walls of 1.11 GPa. The walls see the pressure difference across
  them, which the sea pressure does not change, so their compliance is the same at every
  depth; the oil's own modulus rises with the pressure and falls with the temperature.
  (The alternative attributes the whole gap to 15 % of free air at atmospheric
  pressure, which the sea pressure squeezes out: 2.7 to 4.7 times Table 1's modulus at
  depth.)
* :math:`B_m`, :math:`C_i`, :math:`C_e`, :math:`C_p` and :math:`G_v` hold at the oil's
  viscosity there: at another depth the viscous part of :math:`B_m` and the laminar
  coefficients scale with the oil's viscosity over the design point's.

Code: :func:`design_point`, :func:`~eha_analysis.core.oil.anchor_oil` (``oil.anchor =
"compliance"``, the default, or ``"air"``), ``plant.c_mech``, ``plant.mu_ratio``.

So the depth row at z* is the paper preset, up to the oil's small pressure
dependence within a run and the compensator's spring (below): its Table 2
cells agree with the paper preset's within 2 % (``tests/test_depth.py``).

At each depth
-------------
* the sea's absolute pressure and the water's temperature come from TEOS-10
  and the temperature profile (:mod:`eha_analysis.core.environment`); the
  actuator has soaked, so the oil is at the water's temperature;
* the plant runs with the property models on (``plant.oil_model = 1``,
  :mod:`eha_analysis.core.model`): beta_e of each chamber and of the compensator
  at its absolute pressure, the viscous terms scaled by ``mu_ratio``;
* the compensator's spring relaxes as it empties (``spring_sign = -1``) from the
  overpressure its oil budget leaves after the dive
  (:mod:`eha_analysis.analysis.compensator`: the budget and the plant read x_c and
  the overpressure the same way; ``dp_c0``), so the run starts from the
  compensator's state at that depth;
* the motor's speed and torque limits act in the loop
  (:class:`~eha_analysis.simulation.controllers.TorqueLimit`).

Two controller policies (:data:`POLICIES`):

* fixed: the controllers keep their model of the design point (0.95 times 0.70 GPa,
  0.95 times Table 1's :math:`B_m`), a robustness question; the ratio of the plant's
  bulk modulus to the model's at each depth is compared with the boundary of the
  model-mismatch study;
* scheduled: the controllers' :math:`\beta_e` and :math:`B_m` are the circuit's at that
  depth and temperature (at the chambers' rest pressure), with the paper's 0.95
  mismatch, what a designer would deploy. (The control laws use no leakage coefficient:
  their observers estimate it with the rest of :math:`x_5`.)

Code: :data:`POLICIES`, :attr:`~eha_analysis.core.params.Config.controller_model`,
:mod:`eha_analysis.analysis.beta_ratio`.

Every run is classified (:mod:`eha_analysis.simulation.classify`): motor demand
(energy, power, torques against the ratings) is read only from ``stable`` runs;
a ``limit cycle`` is reported as a finding with its evidence. Each run's lowest
chamber pressures are checked against the sea and the oil's air-release
pressure (:mod:`eha_analysis.analysis.ingress`).
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field

import numpy as np

from eha_analysis.analysis import beta_ratio
from eha_analysis.analysis import compensator as compmod
from eha_analysis.analysis.ingress import chamber_pressures
from eha_analysis.analysis.linear import linearize
from eha_analysis.core import environment as envmod
from eha_analysis.core import model
from eha_analysis.core import oil as oilmod
from eha_analysis.core.catalog import ALL_CONTROLLERS as CONTROLLERS
from eha_analysis.core.environment import EnvironmentParams
from eha_analysis.core.oil import OilParams
from eha_analysis.core.params import Config
from eha_analysis.infra.errors import ParameterError, SimulationDiverged
from eha_analysis.infra.parallel import progress_bar, run_tasks
from eha_analysis.simulation import engine, user
from eha_analysis.simulation.classify import classify
from eha_analysis.simulation.classify import diverged as diverged_class
from eha_analysis.simulation.controllers import TorqueLimit
from eha_analysis.simulation.energy import FIGURE_KEYS, MotorParams, PumpParams

#: The depths of the study by default [m] (the design depth z* is added to them).
DEFAULT_DEPTHS = (0.0, 1000.0, 3000.0, 6000.0, 11000.0)
#: Controllers of the study by default.
DEFAULT_CONTROLLERS = ("C1-high", "C2")
#: The controller policies (module docstring).
POLICIES = ("fixed", "scheduled")
#: Operating point of the linearization: mid-stroke, extension branch [m].
LINEAR_POSITION = 0.15
#: Depth grid on which the fixed policy's beta ratio is mapped to depths [m].
RATIO_DEPTH_STEP = 10.0


def check_depths(depths, option="--depths") -> tuple:
    """Depths [m] as a tuple of floats, each in [0, 11000] m, at least one, no repeats."""
    try:
        vals = [float(d) for d in depths]
    except (TypeError, ValueError):
        raise ParameterError(f"{option} {depths!r}: expected numbers in m") from None
    if not vals:
        raise ParameterError(f"{option}: at least one depth is needed (m)")
    for d in vals:
        if not math.isfinite(d) or not 0.0 <= d <= envmod.MAX_DEPTH:
            raise ParameterError(f"{option}: depth {d:g} m must be in [0, "
                                 f"{envmod.MAX_DEPTH:g}] m (sea surface to full ocean depth)")
    if len(set(vals)) != len(vals):
        listed = ", ".join(f"{d:g}" for d in vals)
        raise ParameterError(f"{option}: depth listed twice ({listed} m)")
    return tuple(sorted(vals))


def check_controllers(controllers, option="--controllers") -> tuple:
    """Controller names as a tuple; each one of :data:`CONTROLLERS` or a user controller's
    spec (``module:NAME``, ``file.py:NAME``, an entry point; :mod:`eha_analysis.simulation.user`,
    resolved here so that a broken one is a one-line error before any run)."""
    out = tuple(controllers)
    if not out:
        raise ParameterError(f"{option}: at least one controller is needed (allowed: "
                             f"{', '.join(CONTROLLERS)})")
    for c in out:
        if user.is_spec(c):
            user.resolve(c)
        elif c not in CONTROLLERS:
            raise ParameterError(f"{option}: {c!r} is not a controller (allowed: "
                                 f"{', '.join(CONTROLLERS)})")
    return out


def check_policies(policies, option="--policy") -> tuple:
    """Controller policies as a tuple, each of :data:`POLICIES`, no repeats."""
    out = tuple(policies)
    bad = [p for p in out if p not in POLICIES]
    if not out or bad:
        raise ParameterError(f"{option} {','.join(map(str, out)) or repr('')}: expected "
                             f"{' or '.join(POLICIES)} (or both, comma-separated)")
    if len(set(out)) != len(out):
        raise ParameterError(f"{option}: a policy listed twice ({', '.join(out)})")
    return out


# --------------------------------------------------------------------------- design point
@dataclass(frozen=True)
class DesignPoint:
    """Where Table 1 holds: the paper's depth, its pressure and the oil there.

    Attributes
    ----------
    depth_m : float
        The depth whose TEOS-10 absolute sea pressure is Table 1's P_s0 [m].
    pressure_abs_Pa : float
        Table 1's P_s0, read as absolute [Pa].
    temperature_K : float
        The water's (and the soaked oil's) temperature there [K].
    anchor : OilAnchor
        How the oil model reproduces Table 1's beta_e there.
    viscosity_Pa_s : float
        The oil's dynamic viscosity there: Table 1's B_m and leakages hold at it [Pa s].
    """

    depth_m: float
    pressure_abs_Pa: float
    temperature_K: float
    anchor: oilmod.OilAnchor
    viscosity_Pa_s: float

    def to_dict(self) -> dict:
        """Plain values (JSON-able)."""
        a = self.anchor
        return {"depth_m": self.depth_m, "pressure_abs_Pa": self.pressure_abs_Pa,
                "pressure_reading": "absolute",
                "temperature_C": self.temperature_K - envmod.ZERO_CELSIUS_K,
                "viscosity_Pa_s": self.viscosity_Pa_s, "anchor": a.method,
                "beta_target_Pa": a.beta_target_Pa, "beta_fluid_Pa": a.beta_fluid_Pa,
                "beta_Pa": a.beta_Pa, "air_fraction": a.air_fraction,
                "c_mech_per_Pa": a.c_mech_per_Pa,
                "beta_mech_Pa": a.beta_mech_Pa if math.isfinite(a.beta_mech_Pa) else None,
                "note": a.note}


def design_point(cfg: Config | None = None, env: EnvironmentParams | None = None,
                 oil: OilParams | None = None) -> DesignPoint:
    """The paper's design point and the oil anchored to it (module docstring).

    Examples
    --------
    >>> from eha_analysis.analysis.depth import design_point
    >>> dp = design_point()
    >>> f"{dp.depth_m:.1f} m, {dp.temperature_K - 273.15:.2f} C, {dp.anchor.beta_Pa / 1e9:.2f} GPa"
    '436.4 m, 9.33 C, 0.70 GPa'
    """
    cfg = Config() if cfg is None else cfg
    env = EnvironmentParams() if env is None else env
    oil = OilParams() if oil is None else oil
    P = float(cfg.plant.P_s0)
    z = float(envmod.depth_of_pressure(env, P))
    T = float(envmod.water_temperature_K(env, z))
    anchor = oilmod.anchor_oil(oil, cfg.plant.beta_e, P, T)
    if not anchor.feasible:
        raise ParameterError(f"oil.anchor = {anchor.method!r}: cannot reproduce plant.beta_e = "
                             f"{cfg.plant.beta_e:g} Pa at the design point ({anchor.note})")
    return DesignPoint(depth_m=z, pressure_abs_Pa=P, temperature_K=T, anchor=anchor,
                       viscosity_Pa_s=float(oilmod.dynamic_viscosity(oil, T, P)))


#: How the compensator valve's flow depends on the oil's viscosity (:func:`plant_at_depth`).
VALVES = ("laminar", "orifice")


def plant_at_depth(cfg: Config, depth, env: EnvironmentParams, oil: OilParams,
                   design: DesignPoint, dp_c0=0.0, valve="laminar"):
    """The plant at ``depth`` [m]: sea pressure, the anchored oil, the spring relaxing from
    ``dp_c0`` [Pa] (module docstring).

    ``valve``: ``laminar`` (default; the plant's laminar valve, its conductance G_v falling
    with the viscosity like the leakages) or ``orifice`` (a valve whose flow does not
    depend on the viscosity: G_v of the design point at every depth).
    """
    z = check_depths([depth], "depth")[0]
    if valve not in VALVES:
        raise ParameterError(f"valve = {valve!r}: must be one of {', '.join(VALVES)}")
    P = float(envmod.sea_pressure(env, z))
    T = float(envmod.water_temperature_K(env, z))
    a = design.anchor
    mu = float(oilmod.dynamic_viscosity(oil, T, P)) / design.viscosity_Pa_s
    return dataclasses.replace(
        cfg.plant, P_s0=P, oil_model=1.0, K_oil=float(oilmod.K0(oil, T)), m_K=oil.m_K,
        X_air=a.air_fraction, n_air=oil.n_air, P_atm=oilmod.P_ATM, c_mech=a.c_mech_per_Pa,
        mu_ratio=mu, spring_sign=-1.0, dp_c0=float(dp_c0),
        G_v=cfg.plant.G_v * (mu if valve == "orifice" else 1.0))


def friction(pp) -> float:
    """The plant's friction coefficient B_m (its viscous part scaled) [N s/m]
    (:func:`eha_analysis.core.model.friction` on the plant's numbers)."""
    return float(model.friction(vars(pp)))


def rest_modulus(pp) -> float:
    """The circuit's modulus at the chambers' rest pressure P_s0 + dp_c0 [Pa]."""
    return float(oilmod.plant_bulk_modulus(pp, pp.P_s0 + pp.dp_c0))


def config_at_depth(cfg: Config, depth, env: EnvironmentParams | None = None,
                    oil: OilParams | None = None, policy="scheduled",
                    params: compmod.CompensatorParams | None = None,
                    design: DesignPoint | None = None, valve="laminar") -> Config:
    """The parameter set at ``depth`` [m] under a controller ``policy`` (module docstring).

    The compensator's overpressure after the dive (its budget with ``params``) is the
    plant's ``dp_c0``; ``scheduled`` sets the mismatch factors so that the controller
    model's beta_e and B_m are 0.95 of the circuit's at that depth.

    Examples
    --------
    >>> from eha_analysis.analysis.depth import config_at_depth
    >>> from eha_analysis.core.params import Config
    >>> c = config_at_depth(Config(), 6000.0, policy="fixed")
    >>> round(c.plant.P_s0 / 1e6, 2), c.plant.oil_model, round(c.controller_model.beta_e / 1e9, 3)
    (61.37, 1.0, 0.665)
    """
    env = EnvironmentParams() if env is None else env
    oil = OilParams() if oil is None else oil
    params = compmod.CompensatorParams() if params is None else params
    design = design_point(cfg, env, oil) if design is None else design
    check_policies([policy], "policy")
    z = check_depths([depth], "depth")[0]
    dp = compmod.compensator_budget(cfg.plant, oil, env, [z], params).rows[0].overpressure_dive_Pa
    pp = plant_at_depth(cfg, z, env, oil, design, dp, valve)
    out = cfg.replace(plant=pp)
    if policy == "scheduled":
        f_beta, f_B = cfg.mismatch.beta_e_factor, cfg.mismatch.B_m_factor
        mm = {"beta_e_factor": f_beta * rest_modulus(pp) / pp.beta_e}
        if pp.B_m > 0:
            mm["B_m_factor"] = f_B * friction(pp) / pp.B_m
        out = out.with_overrides({"mismatch": mm})
    return out


# --------------------------------------------------------------------------- result
@dataclass(frozen=True)
class DepthStudy:
    """Result of :func:`depth_study` (JSON: :meth:`to_dict`).

    Attributes
    ----------
    depths_m : tuple of float
        The depths, the design depth among them [m].
    controllers, policies : tuple of str
    design : DesignPoint
    depth_rows : list of dict
        Per depth: sea and oil state, plant coefficients, the fixed model's beta ratio,
        hydraulic mode, compensator state and margins.
    run_rows : list of dict
        Per (policy, controller, depth): class, tracking metrics, motor figures (stable
        runs only), chamber pressures.
    compensator : dict
        The budget's charge, the deepest holding depths, the sizing at the deepest
        depth and the fill sensitivity there.
    boundaries : dict
        Controller -> :meth:`~eha_analysis.analysis.beta_ratio.BetaBoundary.to_dict`
        with the depths where the fixed policy crosses it (empty without ``fixed``).
    variants : list of dict
        Per variant of :func:`variants`: its runs' classes and chamber pressures at
        :data:`VARIANT_DEPTHS` and its fixed model's beta ratio there.
    duration_s : float
    motor, pump, oil, env, params
    wall_s : float
    """

    depths_m: tuple
    controllers: tuple
    policies: tuple
    design: DesignPoint
    depth_rows: list
    run_rows: list
    compensator: dict
    boundaries: dict
    duration_s: float
    variants: list = field(default_factory=list)
    motor: MotorParams = field(default_factory=MotorParams)
    pump: PumpParams = field(default_factory=PumpParams)
    oil: OilParams = field(default_factory=OilParams)
    env: EnvironmentParams = field(default_factory=EnvironmentParams)
    params: compmod.CompensatorParams = field(default_factory=compmod.CompensatorParams)
    wall_s: float = 0.0
    speed_limit: bool = True

    def run(self, controller, depth, policy=None) -> dict:
        """The run row of ``controller`` at ``depth`` [m] (``policy`` default the first)."""
        policy = self.policies[0] if policy is None else policy
        for r in self.run_rows:
            if (r["controller"] == controller and r["depth_m"] == float(depth)
                    and r["policy"] == policy):
                return r
        raise KeyError((controller, depth, policy))

    def depth_row(self, depth) -> dict:
        """The depth row at ``depth`` [m]."""
        for r in self.depth_rows:
            if r["depth_m"] == float(depth):
                return r
        raise KeyError(depth)

    def series(self, key, controller=None, policy=None) -> np.ndarray:
        """``key`` against :attr:`depths_m` (nan where a run has no such value)."""
        rows = self.depth_rows if controller is None else \
            [self.run(controller, d, policy) for d in self.depths_m]
        return np.array([float(r[key]) if r.get(key) is not None else math.nan
                         for r in rows])

    def to_dict(self) -> dict:
        """Plain dict (JSON-able)."""
        return {"depths_m": list(self.depths_m), "controllers": list(self.controllers),
                "policies": list(self.policies), "duration_s": self.duration_s,
                "design_point": self.design.to_dict(), "depth_rows": self.depth_rows,
                "runs": self.run_rows, "compensator": self.compensator,
                "beta_ratio_boundaries": self.boundaries, "variants": self.variants,
                "motor": dataclasses.asdict(self.motor), "pump": dataclasses.asdict(self.pump),
                "oil": dataclasses.asdict(self.oil),
                "compensator_params": dataclasses.asdict(self.params),
                "environment": {"latitude": self.env.latitude, "SA": self.env.SA,
                                "profile_depths_m": list(self.env.profile.depths),
                                "profile_temperatures_C": list(self.env.profile.temperatures),
                                "profile_source": self.env.profile.source},
                "speed_limit": self.speed_limit, "wall_s": self.wall_s}


# --------------------------------------------------------------------------- pieces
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
        rc = diverged_class(exc)
        row.update(status=rc.kind, run_class=rc.to_dict(), t_diverged_s=exc.time,
                   reason=str(exc), **{k: None for k in MOTOR_KEYS})
    else:
        rc = classify(run)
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


def _simulate_class(c, controller, duration, w_max, tl):
    """The class of one run (``diverged`` as a class, not an exception)."""
    try:
        run = engine.simulate(c, controller, duration=duration, w_max=w_max, torque_limit=tl)
    except SimulationDiverged as exc:
        return diverged_class(exc)
    return classify(run)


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
    # core.oil.circuit_bulk_modulus is plant_bulk_modulus's formula, tests/test_depth.py)
    a = design.anchor
    beta = oilmod.circuit_bulk_modulus(oil, sea.temperature_C + envmod.ZERO_CELSIUS_K,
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
        with run_tasks(_study_task, tasks, executor) as results:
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
