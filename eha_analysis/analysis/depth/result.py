"""Depth study: its result, :class:`DepthStudy`."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

from eha_analysis.analysis import compensator as compmod
from eha_analysis.analysis.depth.design import DesignPoint
from eha_analysis.analysis.depth.rows import variants
from eha_analysis.core.environment import EnvironmentParams
from eha_analysis.core.oil import OilParams
from eha_analysis.simulation.energy import MotorParams, PumpParams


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
