r"""The sea around the actuator: pressure, in-situ temperature and density at depth (TEOS-10).

Today the plant only sees depth through ``P_s0`` and uses pressures relative
to it, so depth changes nothing in its dynamics (:mod:`eha_analysis.analysis.sensitivity`).
What depth really does goes through the oil (bulk modulus, viscosity,
:mod:`eha_analysis.core.oil`) and through the compensator's oil budget
(:mod:`eha_analysis.analysis.compensator`); both need the water's pressure and
temperature at depth, which this module gives.

Model
-----
* **Sea pressure** from TEOS-10 (IOC, SCOR and IAPSO 2010, *The international
  thermodynamic equation of seawater - 2010*, Manuals and Guides No. 56)
  through the ``gsw`` package (the Gibbs SeaWater toolbox):
  ``gsw.p_from_z(z = -depth, latitude)`` solves the hydrostatic balance with
  the latitude-dependent gravity of the Geodetic Reference System 1980
  (Moritz 2000) and the 75-term density of Roquet et al. (2015) for a
  standard ocean (SA = 35.16504 g/kg, CT = 0 C; no dynamic-height anomaly).
  It returns *sea pressure* in dbar (absolute pressure minus 10.1325 dbar);
  the gauge pressure in Pa is 1e4 times that, the absolute pressure adds the
  standard atmosphere 101325 Pa (ISO 2533). At 11,000 m and 30 deg latitude this is
  113.55 MPa gauge, 2.7 % more than rho g h with rho = 1025 kg/m^3 (the
  constant-density estimate of :func:`eha_analysis.analysis.sensitivity.depth_to_pressure`):
  sea water is compressed to 1075 kg/m^3 at that depth.
* **In-situ temperature** from a table of (depth, temperature) points,
  interpolated linearly in depth (:class:`TemperatureProfile`). The default
  is a *typical* open-ocean profile, not data from any site (see the class).
* **Density** ``gsw.rho(SA, CT, p)`` with the Conservative Temperature
  ``CT = gsw.CT_from_t(SA, t, p)`` of the in-situ temperature. The 75-term
  expression is fitted inside the "oceanographic funnel" (McDougall et al.
  2003), which ends near 8000 dbar; below that it is extrapolated. Checked
  against the full Gibbs function (``gsw.rho_t_exact``) on the default
  profile (``tests/test_environment.py``): within 1e-6 relative from the
  surface to 11,000 m (largest 6e-7, at the warm surface), so the
  extrapolation is harmless for engineering use.

Assumptions: a horizontally uniform, static ocean (no currents, no tides, no
dynamic height); constant Absolute Salinity with depth (default the TEOS-10
Standard Ocean reference value 35.16504 g/kg); temperature interpolated
linearly between the table's points.

Units: depth [m] positive down, latitude [deg] north positive, temperatures in
degrees Celsius where the function names say ``_C`` (ocean convention, what
``gsw`` takes), kelvin where they say ``_K``; pressures in Pa.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
from dataclasses import dataclass, field

import numpy as np

from eha_analysis.core.fields import between, check_fields, document, merge_overrides, p
from eha_analysis.infra.errors import ParameterError

#: Standard atmosphere [Pa] (ISO 2533; TEOS-10's 10.1325 dbar offset of sea pressure).
P_ATM = 101325.0
#: Pa per dbar.
PA_PER_DBAR = 1.0e4
#: Kelvin of 0 degrees Celsius.
ZERO_CELSIUS_K = 273.15
#: Full ocean depth handled here [m] (Challenger Deep is about 10,935 m).
MAX_DEPTH = 11000.0
#: Plausible in-situ sea-water temperatures [C]: sea water freezes near -1.9 C at the
#: surface (lower under pressure); 40 C exceeds any open-ocean surface temperature.
T_SEA_RANGE_C = (-2.5, 40.0)
#: TEOS-10 Standard Ocean reference Absolute Salinity S_SO [g/kg] (IOC et al. 2010, sec. 2.4).
SA_STANDARD = 35.16504

# --------------------------------------------------------------------------- default profile
#: Depths [m] of the default temperature profile.
DEFAULT_PROFILE_DEPTHS = (0.0, 50.0, 100.0, 200.0, 300.0, 400.0, 500.0, 700.0, 1000.0, 1500.0,
                          2000.0, 2500.0, 3000.0, 4000.0, 5000.0, 6000.0, 7000.0, 8000.0,
                          9000.0, 10000.0, 11000.0)
#: In-situ temperatures [C] of the default profile at :data:`DEFAULT_PROFILE_DEPTHS`.
DEFAULT_PROFILE_TEMPERATURES = (20.0, 19.8, 17.5, 14.0, 11.5, 9.8, 8.5, 6.3, 4.6, 3.4,
                                2.7, 2.3, 2.0, 1.55, 1.45, 1.59, 1.74, 1.91,
                                2.09, 2.28, 2.49)
PROFILE_SOURCE = (
    "typical open-ocean (subtropical / mid-latitude annual-mean) profile, rounded; not site "
    "data. 0-5000 m: the shape of the annual-mean profiles of the World Ocean Atlas 2018 "
    "(Locarnini et al. 2018, NOAA Atlas NESDIS 81) and of the textbook profiles in Talley et "
    "al. (2011), Descriptive Physical Oceanography, 6th ed., ch. 4: a warm mixed layer (20 C, "
    "50 m), the main thermocline to about 1000 m (4.6 C), deep water 2-1.5 C. 5000-11000 m: "
    "the adiabat of the 5000 m water (constant potential temperature, in-situ values from "
    "TEOS-10, gsw.t_from_CT; in-situ temperature rises by about 0.012 K/MPa), which gives "
    "2.49 C at 11,000 m, close to the ~2.5 C Mantyla & Reid (1978, Deep-Sea Res. 25, 169) "
    "measured near the bottom of the Mariana Trench")


@dataclass(frozen=True)
class TemperatureProfile:
    """In-situ water temperature against depth: a table interpolated linearly in depth.

    Attributes
    ----------
    depths : tuple of float
        Depths of the points [m], strictly increasing, in [0, 11000] m.
    temperatures : tuple of float
        In-situ temperature at each depth [C], in [-2.5, 40] C.
    source : str
        Where the table comes from (for the report).

    The default (:data:`DEFAULT_PROFILE_DEPTHS`, :data:`DEFAULT_PROFILE_TEMPERATURES`)
    is a typical open-ocean profile from the surface to 11,000 m, not site
    data; its source is :data:`PROFILE_SOURCE`. Give a measured CTD cast for a
    real site.

    Examples
    --------
    >>> from eha_analysis.core.environment import TemperatureProfile
    >>> TemperatureProfile(depths=(0.0, 100.0), temperatures=(10.0, 5.0)).at(50.0)
    7.5
    """

    depths: tuple = DEFAULT_PROFILE_DEPTHS
    temperatures: tuple = DEFAULT_PROFILE_TEMPERATURES
    source: str = PROFILE_SOURCE

    def __post_init__(self):
        name = "environment.profile"
        d = _float_tuple(self.depths, f"{name}.depths", "m")
        t = _float_tuple(self.temperatures, f"{name}.temperatures", "C")
        if len(d) != len(t):
            raise ParameterError(f"{name}.temperatures: {len(t)} values for {len(d)} depths "
                                 f"(one temperature per depth)")
        if len(d) < 1:
            raise ParameterError(f"{name}.depths = (): at least one point is needed")
        for a, b in zip(d[:-1], d[1:]):
            if not b > a:
                raise ParameterError(f"{name}.depths = {d!r}: must be strictly increasing "
                                     f"({b:g} m follows {a:g} m)")
        for v in d:
            if not 0.0 <= v <= MAX_DEPTH:
                raise ParameterError(f"{name}.depths: {v!r} m must be in [0, {MAX_DEPTH:g}] m")
        lo, hi = T_SEA_RANGE_C
        for v in t:
            if not lo <= v <= hi:
                raise ParameterError(f"{name}.temperatures: {v!r} C must be in [{lo:g}, "
                                     f"{hi:g}] C (liquid sea water)")
        if not isinstance(self.source, str):
            raise ParameterError(f"{name}.source = {self.source!r}: expected a string")
        object.__setattr__(self, "depths", d)
        object.__setattr__(self, "temperatures", t)

    def covers(self, depth) -> bool:
        """True if every depth [m] lies inside the table's range."""
        z = np.asarray(depth, float)
        return bool(np.all((z >= self.depths[0]) & (z <= self.depths[-1])))

    def at(self, depth):
        """In-situ temperature [C] at ``depth`` [m] (scalar or array), linear interpolation.

        Raises :class:`ParameterError` if a depth lies outside the table.
        """
        z = np.asarray(depth, float)
        if not self.covers(z):
            raise ParameterError(
                f"depth = {_show(z)} m: outside the temperature profile's range "
                f"[{self.depths[0]:g}, {self.depths[-1]:g}] m (environment.profile.depths)")
        out = np.interp(z, self.depths, self.temperatures)
        return float(out) if out.ndim == 0 else out


@document
@dataclass(frozen=True)
class EnvironmentParams:
    """Where the actuator works: depth, latitude, salinity and the water's temperature profile.

    The profile must cover ``depth``; pressure, temperature and density at
    other depths (a list of a dive) come from :func:`sea_state`.

    Examples
    --------
    >>> from eha_analysis.core.environment import EnvironmentParams, sea_pressure
    >>> f"{sea_pressure(EnvironmentParams(depth=1000.0)) / 1e6:.3f} MPa"
    '10.194 MPa'
    """

    depth: float = p(450.0, "m", "chosen: about the paper's P_s0 = 4.5 MPa (Table 1), which "
                     "TEOS-10 puts at 436 m (4.64 MPa absolute at 450 m)",
                     "Depth of the actuator below the sea surface (positive down).",
                     between(0.0, MAX_DEPTH))
    latitude: float = p(30.0, "deg", "chosen: a mid-latitude ocean",
                        "Latitude (north positive); sets gravity in TEOS-10's p_from_z.",
                        between(-90.0, 90.0))
    SA: float = p(SA_STANDARD, "g/kg", "TEOS-10 Standard Ocean reference salinity S_SO "
                  "(IOC et al. 2010)", "Absolute Salinity of the water (constant with depth).",
                  between(0.0, 42.0))
    profile: TemperatureProfile = field(default_factory=TemperatureProfile)

    def __post_init__(self):
        check_fields(self, "environment")
        if not isinstance(self.profile, TemperatureProfile):
            raise ParameterError(f"environment.profile = {self.profile!r}: expected a "
                                 f"TemperatureProfile (depths, temperatures)")
        if not self.profile.covers(self.depth):
            pr = self.profile
            raise ParameterError(
                f"environment.depth = {self.depth!r}: the temperature profile covers only "
                f"[{pr.depths[0]:g}, {pr.depths[-1]:g}] m (environment.profile.depths); "
                f"extend the profile or choose a depth inside it")

    def at_depth(self, depth) -> "EnvironmentParams":
        """Copy at another ``depth`` [m] (validated)."""
        return dataclasses.replace(self, depth=depth)


def environment_from_dict(overrides: dict | None = None) -> EnvironmentParams:
    """:class:`EnvironmentParams` with a ``{key: value}`` table applied (TOML ``[environment]``).

    Unknown keys raise :class:`ParameterError` naming ``environment.KEY``; the
    profile is the sub-table ``profile`` with ``depths`` and ``temperatures``.

    Examples
    --------
    >>> from eha_analysis.core.environment import environment_from_dict
    >>> environment_from_dict({"depth": 6000.0}).depth
    6000.0
    """
    base = EnvironmentParams()
    if not overrides:
        return base
    if not isinstance(overrides, dict):
        raise ParameterError(f"environment = {overrides!r}: expected a table of keys")
    names = [f.name for f in dataclasses.fields(EnvironmentParams)]
    for key in overrides:
        if key not in names:
            hint = difflib.get_close_matches(str(key), names, n=1, cutoff=0.5)
            tip = f"; did you mean '{hint[0]}'?" if hint else ""
            raise ParameterError(f"environment.{key}: unknown key{tip} (allowed: "
                                 f"{', '.join(names)})")
    values = {n: getattr(base, n) for n in names}
    values.update({k: v for k, v in overrides.items() if k != "profile"})
    if "profile" in overrides:
        prof = overrides["profile"]
        if isinstance(prof, dict) and "source" not in prof:
            prof = {**prof, "source": "given in the parameter table"}
        values["profile"] = merge_overrides(base.profile, prof, "environment.profile")
    return EnvironmentParams(**values)


# --------------------------------------------------------------------------- helpers
def _float_tuple(values, name, unit):
    try:
        seq = tuple(values)
    except TypeError:
        raise ParameterError(f"{name} = {values!r}: expected a list of numbers in {unit}") from None
    out = []
    for v in seq:
        if isinstance(v, bool) or not isinstance(v, (int, float, np.floating, np.integer)) \
                or not math.isfinite(float(v)):
            raise ParameterError(f"{name}: {v!r} is not a finite number in {unit}")
        out.append(float(v))
    return tuple(out)


def _show(z):
    z = np.asarray(z, float)
    if z.size == 1:
        return f"{float(z.ravel()[0]):g}"
    return f"[{z.min():g} .. {z.max():g}]"


def _depths(env: EnvironmentParams, depth):
    """Depth array (or scalar) to evaluate: ``env.depth`` if None; checked against the range."""
    z = np.asarray(env.depth if depth is None else depth, float)
    if not np.all(np.isfinite(z)) or np.any(z < 0.0) or np.any(z > MAX_DEPTH):
        shown = _show(z) if np.all(np.isfinite(z)) else repr(depth)
        raise ParameterError(f"depth = {shown} m: must be in [0, {MAX_DEPTH:g}] m")
    return z


def _out(a):
    a = np.asarray(a, float)
    return float(a) if a.ndim == 0 else a


# --------------------------------------------------------------------------- functions
def sea_pressure_dbar(env: EnvironmentParams, depth=None):
    """TEOS-10 sea pressure [dbar] (absolute minus 10.1325 dbar) at ``depth`` [m].

    ``gsw.p_from_z(-depth, env.latitude)``; ``depth`` defaults to ``env.depth``
    and may be an array.
    """
    import gsw  # deferred: only the deep-sea physics needs it

    z = _depths(env, depth)
    return _out(gsw.p_from_z(-z, env.latitude))


def sea_gauge_pressure(env: EnvironmentParams, depth=None):
    """Gauge pressure of the sea [Pa] (above the standard atmosphere) at ``depth`` [m].

    Examples
    --------
    >>> from eha_analysis.core.environment import EnvironmentParams, sea_gauge_pressure
    >>> sea_gauge_pressure(EnvironmentParams(depth=0.0))
    0.0
    """
    return _out(PA_PER_DBAR * np.asarray(sea_pressure_dbar(env, depth)) + 0.0)


def sea_pressure(env: EnvironmentParams, depth=None):
    """Absolute pressure of the sea [Pa] at ``depth`` [m]: gauge + 101325 Pa."""
    return _out(np.asarray(sea_gauge_pressure(env, depth)) + P_ATM)


def depth_of_pressure(env: EnvironmentParams, P_abs) -> float:
    """Depth [m] at which TEOS-10's absolute sea pressure is ``P_abs`` [Pa] (the inverse of
    :func:`sea_pressure` at ``env.latitude``; bisection to 1e-9 m).

    Examples
    --------
    >>> from eha_analysis.core.environment import EnvironmentParams, depth_of_pressure
    >>> round(depth_of_pressure(EnvironmentParams(), 4.5e6), 1)
    436.4
    """
    P = float(P_abs)
    lo, hi = 0.0, MAX_DEPTH
    p_lo, p_hi = sea_pressure(env, lo), sea_pressure(env, hi)
    if not (math.isfinite(P) and p_lo <= P <= p_hi):
        raise ParameterError(f"P = {P_abs!r} Pa: outside the absolute sea pressures of 0-"
                             f"{MAX_DEPTH:g} m ([{p_lo:g}, {p_hi:.6g}] Pa, TEOS-10)")
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if sea_pressure(env, mid) < P:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def water_temperature_C(env: EnvironmentParams, depth=None):
    """In-situ water temperature [C] at ``depth`` [m] from the profile (linear interpolation)."""
    return env.profile.at(_depths(env, depth))


def water_temperature_K(env: EnvironmentParams, depth=None):
    """In-situ water temperature [K] at ``depth`` [m]."""
    return _out(np.asarray(water_temperature_C(env, depth)) + ZERO_CELSIUS_K)


def conservative_temperature_C(env: EnvironmentParams, depth=None):
    """TEOS-10 Conservative Temperature [C] of the in-situ water at ``depth`` [m]."""
    import gsw

    p_dbar = np.asarray(sea_pressure_dbar(env, depth))
    return _out(gsw.CT_from_t(env.SA, np.asarray(water_temperature_C(env, depth)), p_dbar))


def seawater_density(env: EnvironmentParams, depth=None):
    """In-situ density of sea water [kg/m^3] at ``depth`` [m] (TEOS-10, ``gsw.rho``).

    Examples
    --------
    >>> from eha_analysis.core.environment import EnvironmentParams, seawater_density
    >>> round(seawater_density(EnvironmentParams(depth=0.0)), 1)
    1024.8
    """
    import gsw

    p_dbar = np.asarray(sea_pressure_dbar(env, depth))
    CT = np.asarray(conservative_temperature_C(env, depth))
    return _out(gsw.rho(env.SA, CT, p_dbar))


@dataclass(frozen=True)
class SeaState:
    """The sea at a list of depths (arrays over ``depth_m``), from :func:`sea_state`.

    Attributes
    ----------
    depth_m : ndarray
        Depths [m].
    pressure_gauge_Pa, pressure_abs_Pa : ndarray
        Sea pressure above the atmosphere and absolute [Pa].
    temperature_C : ndarray
        In-situ water temperature [C].
    density_kg_m3 : ndarray
        In-situ sea-water density [kg/m^3].
    latitude_deg, SA_g_kg : float
        The latitude and Absolute Salinity used.
    """

    depth_m: np.ndarray
    pressure_gauge_Pa: np.ndarray
    pressure_abs_Pa: np.ndarray
    temperature_C: np.ndarray
    density_kg_m3: np.ndarray
    latitude_deg: float
    SA_g_kg: float

    def rows(self) -> list[dict]:
        """One dict per depth (plain floats, JSON-able)."""
        return [{"depth_m": float(d), "pressure_gauge_Pa": float(pg),
                 "pressure_abs_Pa": float(pa), "temperature_C": float(t),
                 "density_kg_m3": float(r)}
                for d, pg, pa, t, r in zip(self.depth_m, self.pressure_gauge_Pa,
                                           self.pressure_abs_Pa, self.temperature_C,
                                           self.density_kg_m3)]


def sea_state(env: EnvironmentParams, depths=None) -> SeaState:
    """Pressure, temperature and density of the sea at each of ``depths`` [m].

    ``depths`` defaults to ``(env.depth,)``; every depth must lie in [0, 11000] m
    and inside the profile.

    Examples
    --------
    >>> from eha_analysis.core.environment import EnvironmentParams, sea_state
    >>> st = sea_state(EnvironmentParams(), [0.0, 11000.0])
    >>> [round(float(t), 2) for t in st.temperature_C]
    [20.0, 2.49]
    """
    z = np.atleast_1d(_depths(env, env.depth if depths is None else depths)).astype(float)
    pg = np.atleast_1d(sea_gauge_pressure(env, z))
    return SeaState(depth_m=z, pressure_gauge_Pa=pg, pressure_abs_Pa=pg + P_ATM,
                    temperature_C=np.atleast_1d(water_temperature_C(env, z)),
                    density_kg_m3=np.atleast_1d(seawater_density(env, z)),
                    latitude_deg=env.latitude, SA_g_kg=env.SA)
