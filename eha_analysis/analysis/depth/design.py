"""Depth study: the design point (the depth the actuator is sized for) and the plant and
configuration at a depth (the oil's and the sea's state there).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

from eha_analysis.analysis import compensator as compmod
from eha_analysis.analysis.depth.inputs import check_depths, check_policies
from eha_analysis.core import environment as envmod, model, oil as oilmod, oil_anchor
from eha_analysis.core.environment import EnvironmentParams
from eha_analysis.core.oil import OilParams
from eha_analysis.core.params import Config
from eha_analysis.infra.errors import ParameterError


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
    anchor: oil_anchor.OilAnchor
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

    Parameters
    ----------
    cfg : Config, optional
        Parameter set whose sea pressure ``plant.P_s0`` and bulk modulus ``plant.beta_e``
        define the point (default: the paper preset).
    env : EnvironmentParams, optional
        Sea water and temperature profile (default: ``EnvironmentParams()``).
    oil : OilParams, optional
        Oil model anchored to ``plant.beta_e`` at the point (default: ``OilParams()``).

    Returns
    -------
    DesignPoint
        Depth [m], absolute pressure [Pa], water temperature [K], the oil's anchor and
        viscosity [Pa s] there.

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
    anchor = oil_anchor.anchor_oil(oil, cfg.plant.beta_e, P, T)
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
