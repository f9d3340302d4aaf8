r"""Compensator sizing: the oil-volume budget of the whole circuit for a dive and a mission.

The compensator (rolling diaphragm of effective area A_e on a spring K_x,
paper section 2.1.3 and Table 1) must supply every volume the sealed oil
circuit loses on the way down and in service, and still keep the oil above
the sea pressure so that sea water cannot pass the seals. This module adds
those volumes up at each depth of a list and compares them with what the
compensator can give.

Two volumes, kept apart
-----------------------
* **The oil the compensator holds** (its *fill*): at most its usable volume
  A_e x ``travel``; filled at the surface to ``fill_fraction`` of it
  (:class:`CompensatorParams`). With Table 1's A_e = 14.314e-3 m^2 and the
  default 0.1 m of travel it holds 1.43 L.
* **Eq. (5)'s compressible volume** V_c = V_c0 - A_e x_c, with Table 1's
  V_c0 = 0.0716 m^3, enters only the plant's compensator dynamics
  (:mod:`eha_analysis.core.model`), where the paper uses it; its effect there,
  V_c K_x/(beta_e A_e) = 2.2e-5 m^2 against A_e = 1.43e-2 m^2, is small.

Table 1's :math:`V_{c0}` cannot be the oil in a compensator of that area and travel:
71.6 L behind 143 cm² would need 5000 mm of diaphragm travel. Read as oil it would
dominate the budget (99 % of the volume drawn at depth is the shrinkage of that 71.6 L,
while the circuit itself loses 0.005 to 0.042 L between 250 m and 11,000 m); so it is
not read as oil here, and stays eq. (5)'s compressible volume.

Budget (volumes the compensator must supply, m^3, positive = oil drawn from it)
-------------------------------------------------------------------------------
The whole charge is filled at the surface at atmospheric pressure and the
fill temperature ``T_fill``; at depth it is at the sea pressure P (the
compensator's overpressure, < 0.1 MPa, is neglected against P) and at the
in-situ water temperature T (the actuator has soaked; while it works the oil
is warmer and the budget smaller, so this is the worst case). The charge is
the circuit, V_circ = V_01 + V_02 + (A_1 - A_2) x_fill (chambers with their
lines at the piston position of the fill), plus the compensator's fill. Of
that volume a fraction X_0 is free air (:class:`~eha_analysis.core.oil.OilParams`).

*Dive* (the charge at depth, :mod:`eha_analysis.core.oil`, :mod:`eha_analysis.core.environment`):

* thermal contraction ``V_oil (1 - rho(T_fill, P_atm)/rho(T, P_atm))``
  (the oil's volumetric thermal expansion coefficient);
* compression ``V_oil rho(T_fill, P_atm) (1/rho(T, P_atm) - 1/rho(T, P))``
  (the oil's secant bulk modulus at T);
* free air, compressed isothermally at the water temperature (a slow dive):
  ``V_air,0 (1 - (P_atm/P)(T/T_fill))``.

*Mission* (the dive plus):

* the rod volume ``(A_1 - A_2)(stroke - x_fill)``: extending from the fill
  position to the end of the stroke draws it from the compensator (the rod
  leaves the cylinder);
* external leakage to the sea over the mission,
  ``2 C_e dp_ch t_mission``: both chambers leak with the plant's coefficient
  C_e at a mean overpressure dp_ch over the sea.

The rigid housings are taken as incompressible under the sea pressure (it acts
on both sides of their walls; steel shrinks by 0.07 % at 114 MPa, which would
*reduce* the need); dissolution of the air is ignored.

Compensator state and the sign of x_c
-------------------------------------
The budget speaks in the plant's :math:`x_c`: the diaphragm's displacement from the
surface fill state, positive when it *expels* oil, so a volume drawn from the
compensator moves it by that volume over :math:`A_e`, and the travel left is the filled
travel less :math:`x_c`. The spring relaxes as the compensator empties: from the spring
preload at the fill state, the overpressure over the sea falls by :math:`K_x x_c/A_e`.

.. math:: P_c - P_{sea} = dp_{fill} - K_x x_c / A_e

It is :func:`eha_analysis.core.model.compensator_pressure` with
``spring_sign = -1`` and ``dp_c0 = dp_fill``, evaluated by that same function
(:func:`overpressure`), so the budget and the plant of the depth study read
x_c and the overpressure the same way (``tests/test_compensator.py``). The
spring must push on the diaphragm over its whole travel: ``dp_fill >= K_x
fill_fraction travel / A_e`` (no tension at the empty end).

Verdict per depth: ``holds``; ``runs out of travel`` (s < 0: the diaphragm
bottoms out before the budget is met); ``loses overpressure`` (the
overpressure falls below ``dp_min``, :class:`CompensatorParams`); ``overfills``
(the oil expands more than the compensator can take back, which happens only
if the water is warmer than the fill).

Sizing (:func:`size_compensator`) inverts the same relations at one depth:
the smallest travel (usable volume A_e travel, filled to ``fill_fraction``)
whose own shrinkage it also covers, ``travel >= a / (A_e f (1 - b))`` with the
budget ``dV = a + b V_fill`` (a: circuit, rod, leakage; b: the fraction of its
own oil a compensator loses by contraction, compression and air); the smallest
preload ``dp_fill`` that keeps ``dp_min`` after the budget; the stiffest spring
K_x that keeps it at the given preload. :func:`fill_sensitivity` gives the
margins against the fill.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from eha_analysis.core import environment as envmod
from eha_analysis.core import model
from eha_analysis.core import oil as oilmod
from eha_analysis.core.environment import EnvironmentParams
from eha_analysis.core.fields import (
    between,
    check_fields,
    document,
    merge_overrides,
    nonnegative,
    p,
)
from eha_analysis.core.oil import OilParams
from eha_analysis.core.params import PlantParams
from eha_analysis.infra.errors import ParameterError

CH = "chosen (not in the paper)"
#: The depths the report tabulates [m].
REPORT_DEPTHS = (0.0, 1000.0, 3000.0, 6000.0, 11000.0)
#: Verdicts, in order of severity.
VERDICTS = ("holds", "loses overpressure", "runs out of travel", "overfills")


@document
@dataclass(frozen=True)
class CompensatorParams:
    """What the paper does not give about the compensator, its seals and the mission.

    The compensator's area and spring are the plant's (A_e, K_x of
    :class:`~eha_analysis.core.params.PlantParams`, Table 1); the oil it holds is
    ``fill_fraction`` A_e ``travel`` (module docstring: not Table 1's V_c0).
    """

    travel: float = p(0.1, "m", CH + ": 0.74 times the diaphragm's effective diameter, "
                      "135 mm", "Diaphragm travel from full to empty "
                      "(usable volume A_e * travel).")
    fill_fraction: float = p(1.0, "-", CH + ": filled full at the surface",
                             "Part of the usable volume filled with oil at the surface "
                             "(the fill: fill_fraction A_e travel, at most A_e travel).",
                             between(0.0, 1.0, open_lo=True))
    dp_fill: float = p(4.0e4, "Pa", CH + ": 40 kPa, within the 10 to 50 kPa that spring "
                       "compensators of subsea oil-filled housings are commonly set to; with "
                       "Table 1's spring (21.7 kPa over the 100 mm travel) it keeps 18 kPa at "
                       "the empty end", "Spring preload: the overpressure P_c - P_sea at the surface "
                       "fill state (x_c = 0).", nonnegative())
    dp_min: float = p(1.0e4, "Pa", CH + ": 10 kPa, the smallest positive pressure difference "
                      "at which the rod and diaphragm seals are taken to stay loaded from the "
                      "oil side (a seal's rating, not one product's); ten times the hydrostatic "
                      "head across a compensator 100 mm tall (1 kPa)",
                      "Smallest overpressure P_c - P_sea that counts as keeping sea water out.")
    seal_margin: float = p(0.0, "Pa", CH + ": 0, no reverse pressure difference accepted "
                           "(a lip seal seals from the oil side only)",
                           "Reverse pressure difference (sea over chamber) the rod seal holds: "
                           "a chamber below P_sea - seal_margin is an ingress risk.",
                           nonnegative())
    T_fill: float = p(293.15, "K", CH + ": filled at 20 °C in the workshop",
                      "Oil temperature when filled at the surface.", between(233.15, 423.15))
    fill_position: float = p(0.0, "m", CH + ": filled fully retracted",
                             "Piston position x_L when the circuit is filled.", nonnegative())
    mission_time: float = p(28800.0, "s", CH + ": an 8 h working dive",
                            "Time under water over which external leakage is counted.",
                            nonnegative())
    dp_chamber: float = p(1.0e5, "Pa", CH + ": mean chamber overpressure over the sea, the order "
                          "of the C1-high run's (up to 96 kPa on the head side and 47 kPa on "
                          "the rod side)", "Mean overpressure of each chamber over the sea during "
                          "the mission (drives the external leakage C_e).", nonnegative())

    def __post_init__(self):
        check_fields(self, "compensator")

    @property
    def s_fill(self) -> float:
        """Travel filled at the surface [m]: fill_fraction * travel."""
        return self.fill_fraction * self.travel


def compensator_params_from_dict(overrides: dict | None = None) -> CompensatorParams:
    """:class:`CompensatorParams` with a ``{key: value}`` table applied (unknown keys rejected)."""
    if not overrides:
        return CompensatorParams()
    return merge_overrides(CompensatorParams(), overrides, "compensator")


def check_params(plant: PlantParams, params: CompensatorParams) -> None:
    """The checks that need the plant too: the fill position inside the stroke, a spring
    that pushes over the whole travel (one-line :class:`ParameterError` naming the field)."""
    if params.fill_position > plant.stroke:
        raise ParameterError(f"compensator.fill_position = {params.fill_position!r}: must be "
                             f"inside the stroke [0, {plant.stroke:g}] m (plant.stroke)")
    need = plant.K_x * params.s_fill / plant.A_e
    if params.dp_fill < need * (1.0 - 1e-12):
        raise ParameterError(
            f"compensator.dp_fill = {params.dp_fill!r}: must be >= {need:.6g} Pa, the spring's "
            f"K_x fill_fraction travel / A_e (plant.K_x = {plant.K_x:g} N/m over "
            f"{params.s_fill:g} m of filled travel), or the spring would pull at the empty end")


@dataclass(frozen=True)
class BudgetRow:
    """The oil budget at one depth. Volumes in m^3 (drawn from the compensator), travel in m.

    Attributes
    ----------
    depth_m, pressure_abs_Pa, water_temperature_C : float
        Where (TEOS-10 absolute sea pressure, in-situ temperature).
    oil_kinematic_viscosity_m2_s, oil_effective_bulk_modulus_Pa : float
        The oil there (at the sea pressure and the water temperature), for the report.
    dV_thermal_m3, dV_compression_m3, dV_air_m3 : float
        The dive's terms (module docstring); ``dV_dive_m3`` their sum.
    dV_rod_m3, dV_leakage_m3 : float
        The mission's extra terms; ``dV_mission_m3`` the dive's plus these.
    xc_dive_m, xc_mission_m : float
        The diaphragm's displacement x_c = dV / A_e (the plant's sign: expelling oil).
    travel_left_dive_m, overpressure_dive_Pa, verdict_dive : float, float, str
        After the dive, at rest at the fill position.
    travel_left_m, overpressure_Pa, verdict : float, float, str
        After the mission (piston extended to the end of the stroke, leakage).
    """

    depth_m: float
    pressure_abs_Pa: float
    water_temperature_C: float
    oil_kinematic_viscosity_m2_s: float
    oil_effective_bulk_modulus_Pa: float
    dV_thermal_m3: float
    dV_compression_m3: float
    dV_air_m3: float
    dV_dive_m3: float
    dV_rod_m3: float
    dV_leakage_m3: float
    dV_mission_m3: float
    xc_dive_m: float
    xc_mission_m: float
    travel_left_dive_m: float
    overpressure_dive_Pa: float
    verdict_dive: str
    travel_left_m: float
    overpressure_Pa: float
    verdict: str

    def as_dict(self) -> dict:
        """Plain dict (JSON-able)."""
        return {k: (float(v) if not isinstance(v, str) else v) for k, v in vars(self).items()}


@dataclass(frozen=True)
class CompensatorSizing:
    """The smallest compensator that holds a mission to ``depth_m`` (:func:`size_compensator`).

    Attributes
    ----------
    depth_m : float
        Depth [m].
    dV_mission_m3 : float
        Volume drawn over the mission [m^3] with the given compensator.
    travel_min_m, usable_volume_min_m3 : float
        Smallest travel (and A_e * travel) that covers the mission, its own shrinkage
        included, at the given fill fraction [m, m^3]; nan if none does.
    dp_fill_min_Pa : float
        Smallest preload (overpressure at the fill state) that keeps ``dp_min`` after the
        mission with the given travel [Pa]; at least the spring's no-tension value.
    K_x_max_N_m : float
        Stiffest spring that keeps ``dp_min`` after the mission at the given preload
        [N/m] (inf if the budget draws nothing; nan if the travel runs out).
    own_loss_fraction : float
        b: the fraction of its own oil a compensator loses to that depth [-].
    note : str
    """

    depth_m: float
    dV_mission_m3: float
    travel_min_m: float
    usable_volume_min_m3: float
    dp_fill_min_Pa: float
    K_x_max_N_m: float
    own_loss_fraction: float
    note: str


@dataclass(frozen=True)
class CompensatorBudget:
    """The budget at each depth of a list (:func:`compensator_budget`).

    Attributes
    ----------
    rows : tuple of BudgetRow
    params : CompensatorParams
    plant : PlantParams
    oil : OilParams
    V_circuit_m3, V_fill_m3, V_charge_m3 : float
        The circuit's oil, the compensator's fill and their sum at the surface [m^3].
    s_fill_m : float
        Travel filled at the surface [m].
    overpressure_surface_Pa : float
        Overpressure at the surface after the fill [Pa] (the preload ``dp_fill``).
    """

    rows: tuple
    params: CompensatorParams
    plant: PlantParams
    oil: OilParams
    V_circuit_m3: float
    V_fill_m3: float
    V_charge_m3: float
    s_fill_m: float
    overpressure_surface_Pa: float

    def verdicts(self) -> dict:
        """Depth [m] -> mission verdict."""
        return {r.depth_m: r.verdict for r in self.rows}

    def table(self) -> list[dict]:
        """The rows as plain dicts."""
        return [r.as_dict() for r in self.rows]


# --------------------------------------------------------------------------- pieces
def charge_volumes(plant: PlantParams, params: CompensatorParams, travel=None) -> dict:
    """The oil charge at the fill [m^3]: ``circuit``, ``compensator`` (its fill), ``total``.

    ``travel`` overrides ``params.travel`` (used by the sizing).
    """
    check_params(plant, params)
    travel = params.travel if travel is None else float(travel)
    circ = plant.V_01 + plant.V_02 + (plant.A_1 - plant.A_2) * params.fill_position
    fill = params.fill_fraction * plant.A_e * travel
    return {"circuit": circ, "compensator": fill, "total": circ + fill}


def dive_volumes(oil: OilParams, V_total, T_fill, T, P):
    """Thermal, compression and air terms [m^3] for a charge ``V_total`` [m^3] (arrays over T, P).

    ``T_fill``, ``T`` in K, ``P`` absolute in Pa (module docstring).
    """
    T = np.asarray(T, float)
    P = np.asarray(P, float)
    X0 = oil.air_fraction
    V_oil = (1.0 - X0) * V_total
    V_air = X0 * V_total
    r_fill = oilmod.density(oil, T_fill, oilmod.P_ATM)
    r_T = np.asarray(oilmod.density(oil, T, oilmod.P_ATM))
    r_TP = np.asarray(oilmod.density(oil, T, P))
    thermal = V_oil * (1.0 - r_fill / r_T)
    compression = V_oil * r_fill * (1.0 / r_T - 1.0 / r_TP)
    air = V_air * (1.0 - (oilmod.P_ATM / P) * (T / T_fill))
    return thermal, compression, air


def mission_volumes(plant: PlantParams, params: CompensatorParams) -> tuple[float, float]:
    """Rod and external-leakage terms [m^3] of the mission (module docstring)."""
    rod = (plant.A_1 - plant.A_2) * (plant.stroke - params.fill_position)
    leak = 2.0 * plant.C_e * params.dp_chamber * params.mission_time
    return rod, leak


def spring_plant(plant: PlantParams, params: CompensatorParams, dp=None) -> PlantParams:
    """``plant`` with the compensator's spring law of this module: the spring relaxes as it
    empties (``spring_sign = -1``) from the overpressure ``dp`` [Pa] at x_c = 0 (default the
    preload ``dp_fill``)."""
    return dataclasses.replace(plant, spring_sign=-1.0,
                               dp_c0=params.dp_fill if dp is None else float(dp))


def overpressure(plant: PlantParams, params: CompensatorParams, xc):
    """P_c - P_sea [Pa] at the diaphragm displacement ``xc`` [m] from the fill state.

    :func:`eha_analysis.core.model.compensator_pressure` with the fields of
    :func:`spring_plant`: ``dp_fill - K_x x_c / A_e`` (module docstring).
    """
    s = {**vars(plant), "spring_sign": -1.0, "dp_c0": params.dp_fill}
    return model.compensator_pressure(np.asarray(xc, float), s) - s["P_s0"]


def verdict(params: CompensatorParams, s, dp) -> str:
    """The verdict for travel left ``s`` [m] and overpressure ``dp`` [Pa] (module docstring)."""
    if s < 0.0:
        return "runs out of travel"
    if s > params.travel * (1.0 + 1e-9):  # round-off of a zero budget is not an overfill
        return "overfills"
    if dp < params.dp_min:
        return "loses overpressure"
    return "holds"


# --------------------------------------------------------------------------- budget
def compensator_budget(cfg=None, oil: OilParams | None = None,
                       env: EnvironmentParams | None = None, depths=REPORT_DEPTHS,
                       params: CompensatorParams | None = None, *,
                       plant: PlantParams | None = None) -> CompensatorBudget:
    """The oil budget and the compensator's verdict at each of ``depths`` [m].

    Parameters
    ----------
    cfg : Config or PlantParams, optional
        The configuration, whose plant is the actuator (or that plant itself; default the
        paper preset's): V_01, V_02, A_1, A_2, stroke, C_e and the compensator's A_e and
        K_x.
    oil : OilParams, optional
        The oil (default ISO VG 32 with 0.1 % free air).
    env : EnvironmentParams, optional
        Latitude, salinity and the temperature profile (its ``depth`` is not used).
    depths : sequence of float
        Depths [m] in [0, 11000], inside the profile.
    params : CompensatorParams, optional
        Travel, fill, spring preload, minimum overpressure, fill temperature,
        mission time and chamber overpressure.
    plant : PlantParams, optional
        The actuator by keyword (as ``cfg``'s plant; it wins over ``cfg``).

    Returns
    -------
    CompensatorBudget

    Examples
    --------
    >>> from eha_analysis.analysis.compensator import compensator_budget
    >>> import eha_analysis as eha
    >>> b = compensator_budget(eha.load(), depths=[11000.0])
    >>> r = b.rows[0]
    >>> f"{r.dV_mission_m3 * 1e3:.2f} L, x_c {r.xc_mission_m * 1e3:.1f} mm, {r.verdict}"
    '0.37 L, x_c 25.5 mm, holds'
    """
    if plant is None:
        plant = getattr(cfg, "plant", cfg) if cfg is not None else PlantParams()
    oil = OilParams() if oil is None else oil
    env = EnvironmentParams() if env is None else env
    params = CompensatorParams() if params is None else params
    sea = envmod.sea_state(env, depths)
    T = sea.temperature_C + envmod.ZERO_CELSIUS_K
    P = sea.pressure_abs_Pa
    vol = charge_volumes(plant, params)
    th, co, air = dive_volumes(oil, vol["total"], params.T_fill, T, P)
    rod, leak = mission_volumes(plant, params)
    s_fill = params.s_fill
    nu = np.atleast_1d(oilmod.kinematic_viscosity(oil, T, P))
    be = np.atleast_1d(oilmod.effective_bulk_modulus(oil, T, P))
    dive_all = th + co + air
    dp_dive = np.atleast_1d(overpressure(plant, params, dive_all / plant.A_e))
    dp_mission = np.atleast_1d(overpressure(plant, params, (dive_all + rod + leak) / plant.A_e))
    rows = []
    for k in range(len(sea.depth_m)):
        dive = float(dive_all[k])
        mission = dive + rod + leak
        xc_d, xc_m = dive / plant.A_e, mission / plant.A_e
        s_d, s_m = s_fill - xc_d, s_fill - xc_m
        dp_d, dp_m = float(dp_dive[k]), float(dp_mission[k])
        rows.append(BudgetRow(
            depth_m=float(sea.depth_m[k]), pressure_abs_Pa=float(P[k]),
            water_temperature_C=float(sea.temperature_C[k]),
            oil_kinematic_viscosity_m2_s=float(nu[k]), oil_effective_bulk_modulus_Pa=float(be[k]),
            dV_thermal_m3=float(th[k]), dV_compression_m3=float(co[k]), dV_air_m3=float(air[k]),
            dV_dive_m3=dive, dV_rod_m3=rod, dV_leakage_m3=leak, dV_mission_m3=float(mission),
            xc_dive_m=xc_d, xc_mission_m=xc_m, travel_left_dive_m=float(s_d),
            overpressure_dive_Pa=dp_d, verdict_dive=verdict(params, s_d, dp_d),
            travel_left_m=float(s_m), overpressure_Pa=dp_m, verdict=verdict(params, s_m, dp_m)))
    return CompensatorBudget(rows=tuple(rows), params=params, plant=plant, oil=oil,
                             V_circuit_m3=vol["circuit"], V_fill_m3=vol["compensator"],
                             V_charge_m3=vol["total"], s_fill_m=s_fill,
                             overpressure_surface_Pa=float(overpressure(plant, params, 0.0)))


def deepest_holding_depth(plant: PlantParams | None = None, oil: OilParams | None = None,
                          env: EnvironmentParams | None = None,
                          params: CompensatorParams | None = None, mission=True,
                          step=10.0) -> float:
    """Largest depth [m] down to which every depth holds (grid of ``step`` m, then bisection).

    ``mission=False`` uses the dive budget. Returns 0.0 if the surface already
    fails and the profile's deepest point if every depth holds.
    """
    env = EnvironmentParams() if env is None else env
    lo_z, hi_z = env.profile.depths[0], min(env.profile.depths[-1], envmod.MAX_DEPTH)
    grid = np.arange(lo_z, hi_z + 0.5 * step, step)
    grid[-1] = min(grid[-1], hi_z)

    def ok(z):
        rows = compensator_budget(plant, oil, env, np.atleast_1d(z), params).rows
        return np.array([(r.verdict if mission else r.verdict_dive) == "holds" for r in rows])

    good = ok(grid)
    if not good[0]:
        return float(grid[0])
    if good.all():
        return float(grid[-1])
    k = int(np.argmin(good))  # first failing grid point
    a, b = grid[k - 1], grid[k]
    for _ in range(40):
        m = 0.5 * (a + b)
        if ok(m)[0]:
            a = m
        else:
            b = m
    return float(a)


def _mission_need(plant, oil, params, T, P, travel=None) -> float:
    """Volume [m^3] drawn over the mission at (T [K], P [Pa]) with ``travel`` [m]."""
    vol = charge_volumes(plant, params, travel)
    th, co, air = dive_volumes(oil, vol["total"], params.T_fill, T, P)
    rod, leak = mission_volumes(plant, params)
    return float(th + co + air) + rod + leak


def size_compensator(depth, plant: PlantParams | None = None, oil: OilParams | None = None,
                     env: EnvironmentParams | None = None,
                     params: CompensatorParams | None = None) -> CompensatorSizing:
    """The smallest travel and preload, and the stiffest spring, that hold a mission to
    ``depth`` [m].

    See the module docstring (Sizing). The mission budget is used.

    Examples
    --------
    >>> from eha_analysis.analysis.compensator import size_compensator
    >>> s = size_compensator(11000.0)
    >>> f"travel >= {s.travel_min_m * 1e3:.1f} mm, preload >= {s.dp_fill_min_Pa / 1e3:.1f} kPa"
    'travel >= 21.0 mm, preload >= 21.7 kPa'
    """
    plant = PlantParams() if plant is None else plant
    oil = OilParams() if oil is None else oil
    env = EnvironmentParams() if env is None else env
    params = CompensatorParams() if params is None else params
    sea = envmod.sea_state(env, [depth])
    T = float(sea.temperature_C[0]) + envmod.ZERO_CELSIUS_K
    P = float(sea.pressure_abs_Pa[0])
    dV = _mission_need(plant, oil, params, T, P)
    a = _mission_need(plant, oil, params, T, P, travel=0.0)
    V_per_travel = params.fill_fraction * plant.A_e  # fill per m of travel [m^2]
    b = (_mission_need(plant, oil, params, T, P, travel=1.0) - a) / V_per_travel
    notes = []
    if b < 1.0:
        travel_min = max(0.0, a / (V_per_travel * (1.0 - b)))
    else:
        travel_min = math.nan
        notes.append("a compensator loses more than its own oil: no travel is enough")
    xc = dV / plant.A_e
    s_left = params.s_fill - xc
    no_tension = plant.K_x * params.s_fill / plant.A_e
    dp_fill_min = max(params.dp_min + plant.K_x * xc / plant.A_e, no_tension)
    if s_left < 0.0:
        K_max = math.nan
        notes.append(f"the travel runs out ({params.travel:g} m is less than the "
                     f"{travel_min:.4g} m needed): no spring helps")
    elif xc <= 0.0:
        K_max = math.inf
    else:
        # dp_fill - K x_c / A_e >= dp_min and no tension, K s_fill / A_e <= dp_fill
        K_max = (params.dp_fill - params.dp_min) * plant.A_e / xc
        if params.s_fill > 0:
            K_max = min(K_max, params.dp_fill * plant.A_e / params.s_fill)
        if K_max < 0:
            notes.append(f"the preload {params.dp_fill:g} Pa is below dp_min "
                         f"{params.dp_min:g} Pa: no spring helps")
    return CompensatorSizing(depth_m=float(depth), dV_mission_m3=dV, travel_min_m=travel_min,
                             usable_volume_min_m3=plant.A_e * travel_min,
                             dp_fill_min_Pa=dp_fill_min, K_x_max_N_m=K_max, own_loss_fraction=b,
                             note="; ".join(notes) if notes else "ok")


def fill_sensitivity(depth, fractions=(0.25, 0.5, 0.75, 1.0), plant: PlantParams | None = None,
                     oil: OilParams | None = None, env: EnvironmentParams | None = None,
                     params: CompensatorParams | None = None) -> list[dict]:
    """The mission's margins at ``depth`` [m] against the surface fill fraction.

    Each row: ``fill_fraction``, ``fill_m3``, ``xc_mission_m``, ``travel_left_m``,
    ``overpressure_Pa``, ``verdict``. The preload ``dp_fill`` is held; a fraction whose
    spring would pull at the empty end is reported as such.
    """
    plant = PlantParams() if plant is None else plant
    params = CompensatorParams() if params is None else params
    rows = []
    for f in fractions:
        par = dataclasses.replace(params, fill_fraction=float(f))
        r = compensator_budget(plant, oil, env, [depth], par).rows[0]
        rows.append({"fill_fraction": par.fill_fraction,
                     "fill_m3": par.fill_fraction * plant.A_e * par.travel,
                     "xc_mission_m": r.xc_mission_m, "travel_left_m": r.travel_left_m,
                     "overpressure_Pa": r.overpressure_Pa, "verdict": r.verdict})
    return rows
