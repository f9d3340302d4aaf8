r"""Hydraulic oil properties against temperature and pressure: viscosity, density, bulk modulus.

Table 1 of the paper gives one effective bulk modulus (beta_e = 7e8 Pa) and
no oil. At depth the oil sits at the sea pressure (the compensator keeps it
there) and at the water's temperature, so both its stiffness and its
viscosity change by large factors between the surface and 11,000 m. This
module gives those properties for a documented default oil
(:class:`OilParams`: an ISO VG 32 mineral hydraulic oil of type HM / HLP,
ISO 6743-4 / DIN 51524-2) and an entrained-air fraction.

Model (T in kelvin, P absolute in Pa, dP = P - P_atm)
-----------------------------------------------------
* **Viscosity against temperature**, Walther's equation as standardised in
  ASTM D341 (*Standard Practice for Viscosity-Temperature Equations and
  Charts for Liquid Petroleum or Hydrocarbon Products*):
  ``log10(log10(nu + 0.7)) = A - B log10(T)`` with nu in mm^2/s, the two
  constants fitted through the datasheet's points at 40 C and 100 C
  (:func:`walther_constants`). The simple ``+ 0.7`` form is the standard's
  for nu >= 2 mm^2/s (the default oil stays above 2.39 mm^2/s up to 150 C).
* **Viscosity against pressure**, Barus (1893):
  ``mu(T, P) = mu(T, P_atm) exp(alpha_p dP)`` with a constant
  pressure-viscosity coefficient. Barus is the usual low-pressure law of
  elastohydrodynamics (Hamrock, Schmid & Jacobson, *Fundamentals of Fluid Film
  Lubrication*, 2nd ed., 2004, ch. 4); it overestimates the rise at high
  pressure, where Roelands' equation is preferred. At full ocean depth
  (114 MPa, 2.5 C) Roelands' equation (Roelands 1966, ``ln(mu/mu_0) =
  (ln mu_0 + 9.67)((1 + dP/1.96e8 Pa)^z - 1)``, mu in Pa s) with z matched to
  the same alpha_p at low pressure gives a rise of 7.4 instead of Barus' 9.7, a smaller difference
  than the spread of alpha_p itself (1.5-2.5e-8 1/Pa: 5.5 to 17); at the
  200 MPa allowed here it is a factor of 2 (26 against 55). Barus is kept,
  and the oil's viscosity above about 100 MPa should be read as an upper
  estimate.
* **Density**: linear thermal expansion at atmospheric pressure,
  ``rho(T, P_atm) = rho_15 / (1 + alpha_T (T - 288.15 K))``, and
  compression with the secant bulk modulus below,
  ``rho(T, P) = rho(T, P_atm) / (1 - dP / K_s(T, P))``.
* **Bulk modulus of the pure oil**: Hayward's linear *isothermal secant* bulk
  modulus (Hayward, *Compressibility equations for liquids: a comparative
  study*, Brit. J. Appl. Phys. 18 (1967) 965-977), ``K_s = K_0(T) + m dP``
  with ``K_s = V_0 dP / (V_0 - V)``, and an exponential temperature law
  ``K_0(T) = K_0,40 exp(-c_K (T - 313.15 K))``. The tangent modulus that the
  plant's ``V/beta dP/dt = Q`` needs follows exactly:
  ``K_t = -V dP/dV = (K_0 + (m - 1) dP)(K_0 + m dP)/K_0`` (about
  ``K_0 + (2m - 1) dP`` at low pressure).
* **Effective bulk modulus with entrained air**, the standard mixture
  formula (Merritt, *Hydraulic Control Systems*, Wiley 1967, sec. 2.4: the
  compliances of oil and free air add in proportion to their volumes;
  reviewed by Gholizadeh, Burton & Schoenau, *Fluid bulk modulus: a literature
  survey*, Int. J. Fluid Power 12(3) (2011) 5-15):
  ``1/beta_e = (V_oil/V)/K_t + (V_air/V)/(n P)``, where the free air, a
  fraction ``X_0`` of the volume at atmospheric pressure, is compressed
  polytropically, ``V_air = X_0 V_0 (P_atm/P)^(1/n)`` (n = 1: isothermal,
  small bubbles in oil; n = 1.4: adiabatic). The air is assumed to stay free
  (no dissolution, Henry's law ignored): at depth this underestimates beta_e
  slightly, since the air is squeezed to a negligible volume anyway.
  Mechanical compliance of hoses and housings is not included (a container
  term 1/beta_c in series would be, as in Merritt).

Table 1's beta_e and the oil: :mod:`eha_analysis.core.oil_anchor` (the entrained-air
fraction that reproduces it, and the depth study's anchoring to it).

Units: SI throughout (kinematic viscosity m^2/s, dynamic Pa s, T in K,
pressures absolute in Pa); the datasheet's mm^2/s appear only inside the
Walther fit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from eha_analysis.core.fields import (
    _Allowed,
    between,
    check_fields,
    document,
    merge_overrides,
    one_of,
    p,
)
from eha_analysis.core.params import PlantParams
from eha_analysis.infra.errors import ParameterError

#: Standard atmosphere [Pa] (ISO 2533).
P_ATM = 101325.0
#: Kelvin of 0 C.
ZERO_CELSIUS_K = 273.15
#: Datasheet reference temperatures [K]: 15 C (density), 40 C and 100 C (viscosity, ISO 3104).
T15_K, T40_K, T100_K = 288.15, 313.15, 373.15
#: Temperatures [K] over which the correlations are used (-40 C to 150 C).
T_RANGE_K = (233.15, 423.15)
#: Absolute pressures [Pa] over which the correlations are used (up to 200 MPa: full
#: ocean depth, 114 MPa, plus the relief valves' 21 MPa with margin).
P_RANGE_PA = (1.0e3, 2.0e8)

_ANY_TEXT = _Allowed(lambda v: isinstance(v, str), "any text")
DS = ("typical datasheet value of ISO VG 32 HM/HLP mineral hydraulic oils (such as Shell "
      "Tellus S2 M 32: 32 mm^2/s at 40 C, 5.4 mm^2/s at 100 C, VI about 100, 875 kg/m^3 at "
      "15 C); typical, not one product's certificate")


@document
@dataclass(frozen=True)
class OilParams:
    """A mineral hydraulic oil: datasheet viscosities, density, compressibility, free air.

    Default: a typical ISO VG 32 HM / HLP oil (ISO 3448 grade: 28.8-35.2
    mm^2/s at 40 C; ISO 6743-4 HM, DIN 51524-2 HLP). Deep-sea actuators use a
    low grade because the water at depth is 1.5-2.5 C, where a VG 32 oil is
    already about 290 mm^2/s at atmospheric pressure (:func:`kinematic_viscosity`).

    Examples
    --------
    >>> from eha_analysis.core.oil import OilParams, kinematic_viscosity
    >>> f"{kinematic_viscosity(OilParams(), 313.15) * 1e6:.2f} mm^2/s"
    '32.00 mm^2/s'
    """

    name: str = p("ISO VG 32 HM/HLP mineral oil", "-", "chosen", "What the oil is.", _ANY_TEXT)
    nu_40: float = p(32.0e-6, "m^2/s", DS, "Kinematic viscosity at 40 C and atmospheric "
                     "pressure (ISO 3104).", between(2.0e-6, 1.0e-2))
    nu_100: float = p(5.4e-6, "m^2/s", DS, "Kinematic viscosity at 100 C and atmospheric "
                      "pressure (ISO 3104; >= 2 mm^2/s, where ASTM D341's simple form holds).",
                      between(2.0e-6, 1.0e-2))
    rho_15: float = p(875.0, "kg/m^3", DS, "Density at 15 C and atmospheric pressure "
                      "(ISO 12185).", between(700.0, 1100.0))
    alpha_T: float = p(7.0e-4, "1/K", "typical of mineral oils of this density (the "
                       "petroleum measurement tables ASTM D1250 / ISO 91 give 6.5e-4 to 7e-4 "
                       "1/K); assumed", "Volumetric thermal expansion coefficient at "
                       "atmospheric pressure.", between(0.0, 2.0e-3))
    K_0: float = p(1.6e9, "Pa", "typical isothermal secant bulk modulus of mineral hydraulic "
                   "oils at 40 C (1.4-1.8 GPa; Hayward 1967; Totten, Handbook of Hydraulic "
                   "Fluid Technology, 2nd ed., 2011); assumed",
                   "Isothermal secant bulk modulus K_0 at 40 C and atmospheric pressure.",
                   between(5.0e8, 5.0e9))
    m_K: float = p(5.6, "-", "Hayward (1967): linear secant modulus, m about 5-6 for mineral "
                   "oils; typical, assumed", "Pressure coefficient m of the secant modulus, "
                   "K_s = K_0 + m dP.", between(0.0, 20.0))
    c_K: float = p(5.0e-3, "1/K", "typical: K_0 of mineral oils falls by about 0.4-0.6 % "
                   "per K (Klaus & O'Brien, J. Basic Eng. 86 (1964) 469); assumed",
                   "Temperature coefficient of K_0: K_0(T) = K_0 exp(-c_K (T - 313.15 K)).",
                   between(0.0, 0.02))
    alpha_p: float = p(2.0e-8, "1/Pa", "typical mineral-oil pressure-viscosity coefficient "
                       "near 40 C (1.5-2.5e-8 1/Pa; Hamrock et al. 2004, ch. 4); assumed "
                       "constant", "Barus pressure-viscosity coefficient.", between(0.0, 1.0e-7))
    air_fraction: float = p(0.001, "-", "chosen: 0.1 % free air at atmospheric pressure, a "
                            "vacuum-filled, de-aerated circuit (assumed; a circuit filled in air "
                            "and run at low pressure carries more); "
                            "calibrate_air_fraction gives what Table 1's 7e8 Pa implies",
                            "Entrained (free) air volume fraction X_0 at atmospheric pressure.",
                            between(0.0, 0.2))
    n_air: float = p(1.0, "-", "chosen: isothermal (small bubbles in oil exchange heat fast; "
                     "1.4 = adiabatic)", "Polytropic exponent of the free air.",
                     between(1.0, 1.4))
    anchor: str = p("compliance", "-", "chosen (module docstring, 'Anchored to Table 1')",
                    "How the model is tied to Table 1's beta_e at the paper's design point: "
                    "'compliance' = the circuit's walls in series (c_mech, closed form), "
                    "'air' = the free-air fraction (calibrate_air_fraction), 'none' = the oil "
                    "as it is (not anchored).", one_of("compliance", "air", "none"))
    P_air_release: float = p(101325.0, "Pa", "chosen: the oil is saturated with air at the "
                             "surface fill (atmospheric pressure); below its saturation "
                             "pressure dissolved air comes out of solution (Henry's law)",
                             "Absolute pressure below which the oil releases air.",
                             between(1.0e2, 1.0e6))

    def __post_init__(self):
        check_fields(self, "oil")
        if not self.nu_100 < self.nu_40:
            raise ParameterError(f"oil.nu_100 = {self.nu_100!r}: must be smaller than oil.nu_40 "
                                 f"= {self.nu_40!r} (m^2/s; viscosity falls with temperature)")


def oil_from_dict(overrides: dict | None = None) -> OilParams:
    """:class:`OilParams` with a ``{key: value}`` table applied (TOML ``[oil]``).

    Unknown keys raise :class:`ParameterError` naming ``oil.KEY`` (with a suggestion).

    Examples
    --------
    >>> from eha_analysis.core.oil import oil_from_dict
    >>> oil_from_dict({"air_fraction": 0.01}).air_fraction
    0.01
    """
    if not overrides:
        return OilParams()
    return merge_overrides(OilParams(), overrides, "oil")


# --------------------------------------------------------------------------- checks
def _array(value, name, unit):
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ParameterError(f"{name} = {value!r}: expected a number in {unit}") from None
    if isinstance(value, bool) or not np.all(np.isfinite(a)):
        raise ParameterError(f"{name} = {value!r}: must be a finite number in {unit}")
    return a


def _show(a):
    return f"{float(a.ravel()[0]):g}" if a.size == 1 else f"[{a.min():g} .. {a.max():g}]"


def check_temperature(T, name="T"):
    """``T`` [K] as an array; ParameterError unless inside :data:`T_RANGE_K` (-40 C to 150 C)."""
    a = _array(T, f"oil temperature {name}", "K")
    lo, hi = T_RANGE_K
    if np.any(a < lo) or np.any(a > hi):
        raise ParameterError(
            f"oil temperature {name} = {_show(a)} K: must be in [{lo:g}, {hi:g}] K (-40 to "
            f"150 C; temperatures are in kelvin: 20 C is 293.15 K)")
    return a


def check_pressure(P, name="P"):
    """``P`` [Pa, absolute] as an array; ParameterError unless inside :data:`P_RANGE_PA`."""
    a = _array(P, f"oil pressure {name}", "Pa")
    lo, hi = P_RANGE_PA
    if np.any(a < lo) or np.any(a > hi):
        raise ParameterError(f"oil pressure {name} = {_show(a)} Pa: must be an absolute "
                             f"pressure in [{lo:g}, {hi:g}] Pa")
    return a


def _out(a):
    a = np.asarray(a, float)
    return float(a) if a.ndim == 0 else a


# --------------------------------------------------------------------------- viscosity
def walther_constants(oil: OilParams) -> tuple[float, float]:
    """ASTM D341 constants (A, B) through the datasheet points (nu in mm^2/s, T in K).

    ``log10(log10(nu + 0.7)) = A - B log10(T)``.
    """
    z40 = math.log10(math.log10(oil.nu_40 * 1e6 + 0.7))
    z100 = math.log10(math.log10(oil.nu_100 * 1e6 + 0.7))
    B = (z40 - z100) / (math.log10(T100_K) - math.log10(T40_K))
    return z40 + B * math.log10(T40_K), B


def kinematic_viscosity_atm(oil: OilParams, T):
    """Kinematic viscosity [m^2/s] at temperature ``T`` [K] and atmospheric pressure (ASTM D341)."""
    Tk = check_temperature(T)
    A, B = walther_constants(oil)
    nu_mm2 = 10.0 ** (10.0 ** (A - B * np.log10(Tk))) - 0.7
    return _out(nu_mm2 * 1e-6)


def density(oil: OilParams, T, P=P_ATM):
    """Density [kg/m^3] at ``T`` [K] and absolute pressure ``P`` [Pa].

    ``rho_15 / (1 + alpha_T (T - 288.15)) / (1 - dP / K_s)`` (module docstring).
    """
    Tk, Pa = check_temperature(T), check_pressure(P)
    dP = Pa - P_ATM
    rho_atm = oil.rho_15 / (1.0 + oil.alpha_T * (Tk - T15_K))
    return _out(rho_atm / (1.0 - dP / secant_bulk_modulus(oil, Tk, Pa)))


def dynamic_viscosity(oil: OilParams, T, P=P_ATM):
    """Dynamic viscosity [Pa s] at ``T`` [K] and ``P`` [Pa]: Walther at P_atm, then Barus.

    Examples
    --------
    >>> from eha_analysis.core.oil import OilParams, dynamic_viscosity
    >>> mu0 = dynamic_viscosity(OilParams(), 313.15)
    >>> round(dynamic_viscosity(OilParams(), 313.15, 101325.0 + 5e7) / mu0, 4)   # exp(1)
    2.7183
    """
    Tk, Pa = check_temperature(T), check_pressure(P)
    mu_atm = np.asarray(kinematic_viscosity_atm(oil, Tk)) * np.asarray(density(oil, Tk, P_ATM))
    return _out(mu_atm * np.exp(oil.alpha_p * (Pa - P_ATM)))


def kinematic_viscosity(oil: OilParams, T, P=P_ATM):
    """Kinematic viscosity [m^2/s] at ``T`` [K] and ``P`` [Pa]: dynamic viscosity / density."""
    return _out(np.asarray(dynamic_viscosity(oil, T, P)) / np.asarray(density(oil, T, P)))


# --------------------------------------------------------------------------- bulk modulus
def K0(oil: OilParams, T):
    """Secant (= tangent) bulk modulus at atmospheric pressure [Pa] at ``T`` [K]."""
    Tk = check_temperature(T)
    return _out(oil.K_0 * np.exp(-oil.c_K * (Tk - T40_K)))


def secant_bulk_modulus(oil: OilParams, T, P):
    """Isothermal secant bulk modulus K_s = K_0(T) + m (P - P_atm) [Pa] of the pure oil."""
    Pa = check_pressure(P)
    return _out(np.asarray(K0(oil, T)) + oil.m_K * (Pa - P_ATM))


def tangent_bulk_modulus(oil: OilParams, T, P):
    """Isothermal tangent bulk modulus -V dP/dV [Pa] of the pure oil (exact for the secant law).

    ``(K_0 + (m - 1) dP)(K_0 + m dP) / K_0`` with dP = P - P_atm.
    """
    Pa = check_pressure(P)
    k0 = np.asarray(K0(oil, T))
    dP = Pa - P_ATM
    return _out((k0 + (oil.m_K - 1.0) * dP) * (k0 + oil.m_K * dP) / k0)


def _fraction(value, name="air_fraction"):
    a = _array(value, f"oil.{name}", "-")
    if np.any(a < 0.0) or np.any(a > 0.2):
        raise ParameterError(f"oil.{name} = {_show(a)}: must be a number in [0, 0.2] (volume "
                             f"fraction of free air at atmospheric pressure)")
    return a


def air_volume_fraction(oil: OilParams, T, P, air_fraction=None):
    """Free-air volume fraction V_air / V [-] at ``T`` [K] and ``P`` [Pa].

    ``air_fraction`` (X_0 at atmospheric pressure) defaults to ``oil.air_fraction``.
    """
    X0 = _fraction(oil.air_fraction if air_fraction is None else air_fraction)
    Pa = check_pressure(P)
    r_oil = (1.0 - X0) * (1.0 - (Pa - P_ATM) / np.asarray(secant_bulk_modulus(oil, T, Pa)))
    r_air = X0 * (P_ATM / Pa) ** (1.0 / oil.n_air)
    return _out(r_air / (r_oil + r_air))


def effective_bulk_modulus(oil: OilParams, T, P, air_fraction=None):
    """Effective (tangent) bulk modulus beta_e [Pa] of oil with free air at ``T`` [K], ``P`` [Pa].

    ``1/beta_e = (1 - phi)/K_t + phi/(n P)``, phi = :func:`air_volume_fraction`
    (Merritt 1967; module docstring). ``air_fraction`` defaults to ``oil.air_fraction``.

    Examples
    --------
    >>> from eha_analysis.core.oil import OilParams, effective_bulk_modulus
    >>> oil = OilParams()
    >>> effective_bulk_modulus(oil, 275.15, 6.1e7) > effective_bulk_modulus(oil, 275.15, 4.5e6)
    True
    """
    phi = np.asarray(air_volume_fraction(oil, T, P, air_fraction))
    Pa = check_pressure(P)
    Kt = np.asarray(tangent_bulk_modulus(oil, T, Pa))
    return _out(1.0 / ((1.0 - phi) / Kt + phi / (oil.n_air * Pa)))


#: Lowest absolute pressure [Pa] at which the plant evaluates the oil model (the same
#: constant as :data:`eha_analysis.core.model.P_OIL_FLOOR`; a test keeps them equal).
P_OIL_FLOOR = 1.0e3


def plant_bulk_modulus(pp: PlantParams, P):
    """beta_e [Pa] the plant uses at absolute pressure ``P`` [Pa] (numpy; arrays allowed).

    The numeric twin of :func:`eha_analysis.core.model.bulk_modulus` (the energy balance
    needs it on arrays without sympy): Table 1's constant ``pp.beta_e`` with
    ``pp.oil_model = 0``, else the oil model with the plant's ``K_oil``, ``m_K``,
    ``X_air``, ``n_air``, ``P_atm`` and the walls' ``c_mech`` (``tests/test_depth.py`` compares
    the two).
    """
    P = np.asarray(P, float)
    if pp.oil_model < 0.5:
        return _out(np.full_like(P, pp.beta_e))
    K0_, m, X, n, Pa = pp.K_oil, pp.m_K, pp.X_air, pp.n_air, pp.P_atm
    P = np.maximum(P, P_OIL_FLOOR)
    dP = P - Pa
    Kt = (K0_ + (m - 1.0) * dP) * (K0_ + m * dP) / K0_
    r_oil = (1.0 - X) * (1.0 - dP / (K0_ + m * dP))
    r_air = X * (Pa / P) ** (1.0 / n)
    phi = r_air / (r_oil + r_air)
    return _out(1.0 / ((1.0 - phi) / Kt + phi / (n * P) + pp.c_mech))


#: Gauss-Legendre nodes and weights on [0, 1] for :func:`compression_energy_density`.
_GL_X, _GL_W = np.polynomial.legendre.leggauss(12)
_GL_X, _GL_W = 0.5 * (_GL_X + 1.0), 0.5 * _GL_W


def compression_energy_density(pp: PlantParams, P, P_ref):
    """h(P) = integral from P_ref to P of (p - P_ref)/beta_e(p) dp [J/m^3] (arrays allowed).

    The energy stored per unit volume of oil compressed from ``P_ref`` to ``P`` with the
    plant's :func:`plant_bulk_modulus`; ``(P - P_ref)^2 / (2 beta_e)`` for a constant
    modulus. 12-point Gauss-Legendre quadrature (the integrand is smooth; exact to
    round-off for a constant modulus).
    """
    P = np.asarray(P, float)
    d = P - P_ref
    p = P_ref + d[..., None] * _GL_X
    f = (p - P_ref) / np.asarray(plant_bulk_modulus(pp, p))
    return _out(d * np.sum(f * _GL_W, axis=-1))


@dataclass(frozen=True)
class OilState:
    """Oil properties at a list of (T, P) points, from :func:`oil_state` (arrays, SI)."""

    temperature_K: np.ndarray
    pressure_Pa: np.ndarray
    kinematic_viscosity_m2_s: np.ndarray
    dynamic_viscosity_Pa_s: np.ndarray
    density_kg_m3: np.ndarray
    tangent_bulk_modulus_Pa: np.ndarray
    effective_bulk_modulus_Pa: np.ndarray
    air_volume_fraction: np.ndarray


def oil_state(oil: OilParams, T, P) -> OilState:
    """All properties of :func:`kinematic_viscosity` ... :func:`effective_bulk_modulus` at once.

    ``T`` [K] and ``P`` [Pa] broadcast against each other.
    """
    Tk, Pa = np.broadcast_arrays(np.atleast_1d(check_temperature(T)),
                                 np.atleast_1d(check_pressure(P)))
    Tk, Pa = Tk.astype(float), Pa.astype(float)
    return OilState(temperature_K=Tk, pressure_Pa=Pa,
                    kinematic_viscosity_m2_s=np.atleast_1d(kinematic_viscosity(oil, Tk, Pa)),
                    dynamic_viscosity_Pa_s=np.atleast_1d(dynamic_viscosity(oil, Tk, Pa)),
                    density_kg_m3=np.atleast_1d(density(oil, Tk, Pa)),
                    tangent_bulk_modulus_Pa=np.atleast_1d(tangent_bulk_modulus(oil, Tk, Pa)),
                    effective_bulk_modulus_Pa=np.atleast_1d(effective_bulk_modulus(oil, Tk, Pa)),
                    air_volume_fraction=np.atleast_1d(air_volume_fraction(oil, Tk, Pa)))


__all__ = ["OilParams", "oil_from_dict", "walther_constants", "kinematic_viscosity_atm",
           "kinematic_viscosity", "dynamic_viscosity", "density", "K0", "secant_bulk_modulus",
           "tangent_bulk_modulus", "air_volume_fraction", "effective_bulk_modulus",
           "OilState", "oil_state",
           "check_temperature", "check_pressure", "P_ATM", "plant_bulk_modulus",
           "compression_energy_density"]
