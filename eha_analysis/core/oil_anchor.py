r"""Table 1's effective bulk modulus and the oil model of :mod:`eha_analysis.core.oil`.

What Table 1's beta_e = 7e8 Pa means
------------------------------------
The paper gives 7e8 Pa as *the* effective bulk modulus, at its sea pressure
P_s0 = 4.5 MPa (about 440 m; this repository treats P_s0 as absolute).
:func:`calibrate_air_fraction` finds the entrained-air fraction X_0 for which
this model gives 7e8 Pa at a chosen pressure and temperature. Measured with
the default oil at 20 C (``tests/test_oil.py`` pins them):

* at P = P_s0 = 4.5 MPa absolute: X_0 = 0.150 isothermal (0.077 with n = 1.4;
  0.155 if P_s0 is read as gauge, 4.6 MPa absolute), 15 % free air at
  atmospheric pressure, some thirty times what a de-aerated circuit holds;
  read this way 7e8 Pa is not an oil-plus-air value but a lumped,
  conservative design figure (hoses, seals, housing compliance);
* at P = P_atm (a surface bench value): X_0 = 8.7e-5 (0.009 %), a very well
  de-aerated oil.

Either way the same conclusion for the oil alone: the free air is squeezed
out, and at 6000 m (61 MPa, 1.6 C) and 11,000 m (114 MPa, 2.5 C) its beta_e
approaches the pure oil's tangent modulus, 2.6 GPa and 3.3 GPa, four to five
times Table 1's value. With the default 0.1 % of free air, beta_e at 20 C is
96 MPa at atmospheric pressure, 134 MPa at 0.02 MPa over it (a compensator's
overpressure at the surface) and 1.80 GPa at 4.5 MPa (1.89 GPa at 9.33 C).

Anchored to Table 1
-------------------
The depth study takes Table 1 to hold at the paper's design point (4.5 MPa absolute,
the sea at 436 m, 9.3 °C) and ties the model to Table 1's :math:`\beta_e` = 0.70 GPa
there in one of three ways:

* compliance (the default): the oil keeps its 0.1 % of free air (1.89 GPa there) and
  the rest of the circuit's compliance is put in its walls (hoses, housings, seals) in
  series: walls of 1.11 GPa. Walls see the pressure difference across them, which the
  sea does not change, so they hold at every depth: the circuit then goes from
  0.15 GPa at the surface (140 kPa absolute, 20 °C) to 0.83 GPa at 11,000 m. This reads
  Table 1's 0.70 GPa as what textbooks give it, an effective design value of the whole
  circuit.
* air: the whole gap is free air, 15.4 % at atmospheric pressure, squeezed out at
  depth (3.3 GPa at 11,000 m): thirty times what a de-aerated circuit holds.
* none: the oil as it is (1.89 GPa at the design point, not Table 1's).

Code: :func:`eha_analysis.analysis.depth.design_point`, :func:`anchor_oil` (the oil's
``anchor``), :func:`circuit_bulk_modulus` (``c_mech = 1/beta_target - 1/beta_oil`` in
closed form), :func:`calibrate_air_fraction`.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from eha_analysis.core.oil import (
    P_ATM,
    ZERO_CELSIUS_K,
    OilParams,
    _out,
    check_pressure,
    check_temperature,
    effective_bulk_modulus,
    secant_bulk_modulus,
    tangent_bulk_modulus,
)
from eha_analysis.core.params import PlantParams
from eha_analysis.infra.errors import ParameterError


@dataclass(frozen=True)
class AirCalibration:
    """Result of :func:`calibrate_air_fraction`.

    Attributes
    ----------
    beta_target_Pa : float
        The effective bulk modulus to reproduce [Pa].
    pressure_Pa, temperature_K : float
        Where it is reproduced (absolute pressure [Pa], temperature [K]).
    n_air : float
        Polytropic exponent used.
    beta_oil_Pa : float
        Tangent modulus of the pure oil there [Pa] (the largest beta_e possible).
    air_volume_fraction : float
        Free-air fraction V_air/V at that pressure [-] (nan if infeasible).
    air_fraction : float
        X_0, the free-air fraction at atmospheric pressure [-] (nan if infeasible).
    feasible : bool
        True if 0 <= X_0 <= 0.2 reproduces the target.
    note : str
        What the result means, in one sentence.
    """

    beta_target_Pa: float
    pressure_Pa: float
    temperature_K: float
    n_air: float
    beta_oil_Pa: float
    air_volume_fraction: float
    air_fraction: float
    feasible: bool
    note: str

    def oil(self, base: OilParams | None = None) -> OilParams:
        """``base`` (default oil) with the calibrated air fraction (ParameterError if infeasible)."""
        if not self.feasible:
            raise ParameterError(f"oil.air_fraction: no calibrated value ({self.note})")
        return dataclasses.replace(base or OilParams(), air_fraction=self.air_fraction)


def calibrate_air_fraction(oil: OilParams | None = None, beta_target=None, P=None,
                           T=293.15) -> AirCalibration:
    """The free-air fraction X_0 at which beta_e(T, P) equals ``beta_target``.

    Parameters
    ----------
    oil : OilParams, optional
        The oil (its ``air_fraction`` is ignored, its ``n_air`` used).
    beta_target : float, optional
        Effective bulk modulus to reproduce [Pa]; default Table 1's beta_e = 7e8 Pa.
    P : float, optional
        Absolute pressure [Pa] at which to reproduce it; default Table 1's
        P_s0 = 4.5 MPa (the paper's sea pressure, which this repository treats
        as absolute; add P_atm for the gauge reading: 4.6 MPa raises X_0 by 4 %).
        ``P = 101325`` gives the surface (bench) reading.
    T : float
        Oil temperature [K]; default 293.15 K (20 C, a bench; the paper gives none).

    Returns
    -------
    AirCalibration
        Closed form: phi = (1/beta - 1/K_t)/(1/(nP) - 1/K_t) is the free-air
        fraction at P; X_0 follows from the oil's and the air's volume ratios.
        Infeasible (``feasible = False``, nan) if the pure oil is already
        softer than the target or X_0 would exceed 0.2.

    What it means: attributing the whole gap between the oil's own modulus
    and the target to free air. The module docstring gives the values for
    Table 1 and their reading.

    Examples
    --------
    >>> from eha_analysis.core.oil_anchor import calibrate_air_fraction
    >>> cal = calibrate_air_fraction(P=101325.0)
    >>> f"{cal.air_fraction:.2e}"
    '8.75e-05'
    """
    oil = OilParams() if oil is None else oil
    pp = PlantParams()
    beta = pp.beta_e if beta_target is None else float(beta_target)
    P = pp.P_s0 if P is None else P
    Pa = float(check_pressure(P))
    Tk = float(check_temperature(T))
    if not (math.isfinite(beta) and beta > 0):
        raise ParameterError(f"beta_target = {beta_target!r}: must be a number > 0 (Pa)")
    Kt = float(tangent_bulk_modulus(oil, Tk, Pa))
    nP = oil.n_air * Pa
    common = dict(beta_target_Pa=beta, pressure_Pa=Pa, temperature_K=Tk, n_air=oil.n_air,
                  beta_oil_Pa=Kt)
    if beta >= Kt:
        return AirCalibration(**common, air_volume_fraction=math.nan, air_fraction=math.nan,
                              feasible=False,
                              note=f"the pure oil's tangent modulus {Kt:.4g} Pa is not above "
                                   f"the target {beta:.4g} Pa: no free air can explain it")
    phi = (1.0 / beta - 1.0 / Kt) / (1.0 / nP - 1.0 / Kt)
    c_oil = 1.0 - (Pa - P_ATM) / float(secant_bulk_modulus(oil, Tk, Pa))
    c_air = (P_ATM / Pa) ** (1.0 / oil.n_air)
    q = phi / (1.0 - phi) * c_oil / c_air
    X0 = q / (1.0 + q)
    ok = 0.0 <= X0 <= 0.2
    note = (f"{100 * X0:.3g} % free air at atmospheric pressure ({100 * phi:.3g} % at "
            f"{Pa / 1e6:.4g} MPa) gives beta_e = {beta:.4g} Pa at {Tk - ZERO_CELSIUS_K:.4g} C")
    if not ok:
        note += "; more than the 20 % this model allows"
    return AirCalibration(**common, air_volume_fraction=phi if ok else math.nan,
                          air_fraction=X0 if ok else math.nan, feasible=ok, note=note)


ANCHOR_METHODS = ("compliance", "air", "none")


@dataclass(frozen=True)
class OilAnchor:
    """The oil model tied to a target modulus at one point (:func:`anchor_oil`).

    Attributes
    ----------
    method : str
        ``compliance``, ``air`` or ``none`` (:attr:`OilParams.anchor`).
    pressure_Pa, temperature_K : float
        The design point (absolute pressure [Pa], temperature [K]).
    beta_target_Pa : float
        The modulus to reproduce there [Pa] (Table 1's beta_e).
    beta_fluid_Pa : float
        The oil with its free air there, before the walls [Pa].
    air_fraction : float
        X_0 the circuit is given [-] (the oil's, or the calibrated one with ``air``).
    c_mech_per_Pa : float
        The walls' compliance per unit volume [1/Pa] (0 unless ``compliance``).
    beta_Pa : float
        The anchored circuit's modulus at the design point [Pa] (the target, except with
        ``none`` or when the anchor is infeasible).
    feasible : bool
    note : str
    """

    method: str
    pressure_Pa: float
    temperature_K: float
    beta_target_Pa: float
    beta_fluid_Pa: float
    air_fraction: float
    c_mech_per_Pa: float
    beta_Pa: float
    feasible: bool
    note: str

    @property
    def beta_mech_Pa(self) -> float:
        """The walls' own modulus 1/c_mech [Pa] (inf for rigid walls)."""
        return 1.0 / self.c_mech_per_Pa if self.c_mech_per_Pa > 0 else math.inf


def circuit_bulk_modulus(oil: OilParams, T, P, air_fraction=None, c_mech=0.0):
    """Effective modulus of the oil with free air in walls of compliance ``c_mech`` [1/Pa].

    ``1/beta = 1/beta_fluid(T, P) + c_mech`` (walls in series with the fluid, Merritt 1967
    sec. 2.4); ``beta_fluid`` = :func:`effective_bulk_modulus`.
    """
    be = np.asarray(effective_bulk_modulus(oil, T, P, air_fraction))
    return _out(1.0 / (1.0 / be + float(c_mech)))


def anchor_oil(oil: OilParams | None = None, beta_target=None, P=None, T=293.15,
               method=None) -> OilAnchor:
    """Tie the oil model to ``beta_target`` at (``P``, ``T``) by ``method``.

    Parameters
    ----------
    oil : OilParams, optional
        The oil; its ``anchor`` is the default ``method``.
    beta_target : float, optional
        Default Table 1's beta_e = 7e8 Pa.
    P : float, optional
        Absolute pressure [Pa]; default Table 1's P_s0 = 4.5 MPa (read as absolute).
    T : float
        Oil temperature [K] at the design point.
    method : str, optional
        ``compliance`` (default): keep the oil's free air, put the rest of the circuit's
        compliance in its walls, ``c_mech = 1/beta_target - 1/beta_fluid`` (closed form);
        ``air``: the free-air fraction of :func:`calibrate_air_fraction`, rigid walls;
        ``none``: the oil as it is.

    Returns
    -------
    OilAnchor

    Examples
    --------
    >>> from eha_analysis.core.oil_anchor import anchor_oil
    >>> a = anchor_oil(T=282.43)
    >>> f"{a.beta_Pa:.4g} Pa, walls {a.beta_mech_Pa:.3g} Pa"
    '7e+08 Pa, walls 1.11e+09 Pa'
    """
    oil = OilParams() if oil is None else oil
    method = oil.anchor if method is None else method
    if method not in ANCHOR_METHODS:
        raise ParameterError(f"oil.anchor = {method!r}: must be one of "
                             f"{', '.join(map(repr, ANCHOR_METHODS))}")
    pp = PlantParams()
    beta = pp.beta_e if beta_target is None else float(beta_target)
    Pa = float(check_pressure(pp.P_s0 if P is None else P))
    Tk = float(check_temperature(T))
    if not (math.isfinite(beta) and beta > 0):
        raise ParameterError(f"beta_target = {beta_target!r}: must be a number > 0 (Pa)")
    fluid = float(effective_bulk_modulus(oil, Tk, Pa))
    common = dict(method=method, pressure_Pa=Pa, temperature_K=Tk, beta_target_Pa=beta,
                  beta_fluid_Pa=fluid)
    where = f"at {Pa / 1e6:.4g} MPa and {Tk - ZERO_CELSIUS_K:.3g} C"
    if method == "none":
        return OilAnchor(**common, air_fraction=oil.air_fraction, c_mech_per_Pa=0.0,
                         beta_Pa=fluid, feasible=True,
                         note=f"not anchored: the oil with {100 * oil.air_fraction:.3g} % free "
                              f"air gives {fluid:.4g} Pa {where}")
    if method == "air":
        cal = calibrate_air_fraction(oil, beta, Pa, Tk)
        if not cal.feasible:
            return OilAnchor(**common, air_fraction=oil.air_fraction, c_mech_per_Pa=0.0,
                             beta_Pa=fluid, feasible=False, note=cal.note)
        return OilAnchor(**common, air_fraction=cal.air_fraction, c_mech_per_Pa=0.0,
                         beta_Pa=float(effective_bulk_modulus(oil, Tk, Pa, cal.air_fraction)),
                         feasible=True, note=cal.note)
    c = 1.0 / beta - 1.0 / fluid
    if c < 0.0:
        return OilAnchor(**common, air_fraction=oil.air_fraction, c_mech_per_Pa=0.0,
                         beta_Pa=fluid, feasible=False,
                         note=f"the oil with its air is already softer ({fluid:.4g} Pa) than "
                              f"the target {beta:.4g} Pa {where}: no wall compliance explains it")
    return OilAnchor(**common, air_fraction=oil.air_fraction, c_mech_per_Pa=c,
                     beta_Pa=float(circuit_bulk_modulus(oil, Tk, Pa, None, c)), feasible=True,
                     note=f"the oil with {100 * oil.air_fraction:.3g} % free air gives "
                          f"{fluid:.4g} Pa {where}; walls of {1.0 / c:.4g} Pa in series make "
                          f"{beta:.4g} Pa")


__all__ = ["AirCalibration", "calibrate_air_fraction", "OilAnchor", "anchor_oil",
           "circuit_bulk_modulus", "ANCHOR_METHODS"]
