"""Hydraulic oil: Walther viscosity, Barus, density, secant/tangent bulk modulus, free air."""

import dataclasses
import math

import numpy as np
import pytest

from eha_analysis.core import oil as oilmod
from eha_analysis.core.oil import (
    P_ATM,
    OilParams,
    air_volume_fraction,
    density,
    dynamic_viscosity,
    effective_bulk_modulus,
    kinematic_viscosity,
    kinematic_viscosity_atm,
    oil_from_dict,
    oil_state,
    secant_bulk_modulus,
    tangent_bulk_modulus,
)
from eha_analysis.core.oil_anchor import calibrate_air_fraction
from eha_analysis.core.params import PlantParams
from eha_analysis.infra.errors import ParameterError

OIL = OilParams()


def test_walther_reproduces_the_datasheet_points():
    # the brief's tolerance is 0.5 %; the two-point fit passes through them exactly (1e-9)
    assert kinematic_viscosity_atm(OIL, 313.15) == pytest.approx(OIL.nu_40, rel=5e-3)
    assert kinematic_viscosity_atm(OIL, 373.15) == pytest.approx(OIL.nu_100, rel=5e-3)
    assert kinematic_viscosity_atm(OIL, 313.15) == pytest.approx(32e-6, rel=1e-9)
    assert kinematic_viscosity_atm(OIL, 373.15) == pytest.approx(5.4e-6, rel=1e-9)
    other = OilParams(nu_40=46e-6, nu_100=6.8e-6)  # a VG 46 datasheet
    assert kinematic_viscosity(other, 313.15) == pytest.approx(46e-6, rel=5e-3)
    assert kinematic_viscosity(other, 373.15) == pytest.approx(6.8e-6, rel=5e-3)


def test_walther_is_a_straight_line_in_its_chart_coordinates():
    A, B = oilmod.walther_constants(OIL)
    T = np.array([260.0, 300.0, 350.0, 400.0])
    nu_mm2 = np.asarray(kinematic_viscosity_atm(OIL, T)) * 1e6
    np.testing.assert_allclose(np.log10(np.log10(nu_mm2 + 0.7)), A - B * np.log10(T),
                               rtol=1e-12)
    assert 3.0 < B < 4.5  # mineral oils of VI ~100 (ASTM D341 charts)


def test_viscosity_of_cold_deep_water_oil():
    nu = np.asarray(kinematic_viscosity_atm(OIL, np.array([275.15, 293.15, 313.15, 353.15])))
    assert np.all(np.diff(nu) < 0)
    assert 250e-6 < nu[0] < 330e-6  # measured 287 mm^2/s at 2 C (VG 32)


def test_barus_pressure_correction():
    mu0 = dynamic_viscosity(OIL, 293.15)
    for dP in (1e6, 4.4e6, 1.1e8):
        assert dynamic_viscosity(OIL, 293.15, P_ATM + dP) / mu0 == pytest.approx(
            math.exp(OIL.alpha_p * dP), rel=1e-12)
    assert dynamic_viscosity(OIL, 293.15) == pytest.approx(
        kinematic_viscosity_atm(OIL, 293.15) * density(OIL, 293.15), rel=1e-14)
    # kinematic = dynamic / density at pressure
    P = P_ATM + 6e7
    assert kinematic_viscosity(OIL, 280.0, P) == pytest.approx(
        dynamic_viscosity(OIL, 280.0, P) / density(OIL, 280.0, P), rel=1e-14)


def test_density_against_temperature_and_pressure():
    assert density(OIL, 288.15) == pytest.approx(875.0, rel=1e-15)
    assert density(OIL, 313.15) == pytest.approx(875.0 / (1 + 7e-4 * 25.0), rel=1e-14)
    P = P_ATM + 5e7
    Ks = secant_bulk_modulus(OIL, 288.15, P)
    assert density(OIL, 288.15, P) == pytest.approx(875.0 / (1 - 5e7 / Ks), rel=1e-14)


def test_secant_bulk_modulus_at_two_pressures():
    # the defining values: K_s(P_atm) = K_0(T), K_s(P_atm + 100 MPa) = K_0(T) + m 1e8 (1e-12)
    for T in (275.15, 313.15):
        k0 = OIL.K_0 * math.exp(-OIL.c_K * (T - 313.15))
        assert secant_bulk_modulus(OIL, T, P_ATM) == pytest.approx(k0, rel=1e-12)
        assert secant_bulk_modulus(OIL, T, P_ATM + 1e8) == pytest.approx(k0 + 5.6e8, rel=1e-12)
    assert secant_bulk_modulus(OIL, 313.15, P_ATM) == pytest.approx(1.6e9, rel=1e-12)


@pytest.mark.parametrize("dP", [1e6, 1e8])
def test_tangent_modulus_is_minus_v_dp_dv_of_the_density_law(dP):
    # two routes agree: the closed form against a central difference of 1/rho (rel 1e-6)
    T, h = 280.0, 1e4
    P = P_ATM + dP
    v = lambda q: 1.0 / density(OIL, T, q)  # noqa: E731
    numeric = -v(P) * (2 * h) / (v(P + h) - v(P - h))
    assert tangent_bulk_modulus(OIL, T, P) == pytest.approx(numeric, rel=1e-6)
    assert tangent_bulk_modulus(OIL, T, P_ATM) == pytest.approx(
        secant_bulk_modulus(OIL, T, P_ATM), rel=1e-14)


def test_effective_bulk_modulus_falls_with_air_and_rises_with_pressure():
    T = 293.15
    fractions = [0.0, 1e-4, 1e-3, 1e-2, 0.1, 0.2]
    be = [effective_bulk_modulus(OIL, T, 4.5e6, X) for X in fractions]
    assert all(a > b for a, b in zip(be[:-1], be[1:]))
    assert be[0] == pytest.approx(tangent_bulk_modulus(OIL, T, 4.5e6), rel=1e-14)
    P = np.array([P_ATM, 1e6, 4.5e6, 3e7, 6e7, 1.14e8, 2e8])
    for X in (0.0, 1e-3, 0.05):
        assert np.all(np.diff(effective_bulk_modulus(OIL, T, P, X)) > 0)
    # at full ocean depth the air no longer matters (within 0.1 %) even at 1 %
    P11 = 1.1365e8
    assert effective_bulk_modulus(OIL, 275.64, P11, 0.01) == pytest.approx(
        tangent_bulk_modulus(OIL, 275.64, P11), rel=1e-3)


def test_air_volume_fraction_follows_the_polytropic_law():
    X0 = 0.01
    assert air_volume_fraction(OIL, 293.15, P_ATM, X0) == pytest.approx(X0, rel=1e-14)
    adia = dataclasses.replace(OIL, n_air=1.4)
    P = 1e6
    r_oil = (1 - X0) * (1 - (P - P_ATM) / secant_bulk_modulus(adia, 293.15, P))
    r_air = X0 * (P_ATM / P) ** (1 / 1.4)
    assert air_volume_fraction(adia, 293.15, P, X0) == pytest.approx(r_air / (r_oil + r_air),
                                                                     rel=1e-14)


def test_calibration_to_table1_beta_e():
    pp = PlantParams()
    cal = calibrate_air_fraction()
    assert cal.feasible and cal.pressure_Pa == pp.P_s0 and cal.beta_target_Pa == pp.beta_e
    assert effective_bulk_modulus(OIL, 293.15, pp.P_s0, cal.air_fraction) == pytest.approx(
        7e8, rel=1e-9)
    assert cal.oil().air_fraction == cal.air_fraction
    # the values the module docstring quotes (measured; rel 1e-3)
    assert cal.air_fraction == pytest.approx(0.1497, rel=1e-3)
    adia = calibrate_air_fraction(dataclasses.replace(OIL, n_air=1.4))
    assert adia.air_fraction == pytest.approx(0.07712, rel=1e-3)
    surface = calibrate_air_fraction(P=P_ATM)
    assert surface.air_fraction == pytest.approx(8.745e-5, rel=1e-3)
    assert effective_bulk_modulus(OIL, 293.15, P_ATM, surface.air_fraction) == pytest.approx(
        7e8, rel=1e-9)


def test_calibration_reports_what_it_cannot_do():
    stiff = calibrate_air_fraction(beta_target=5e9)
    assert not stiff.feasible and math.isnan(stiff.air_fraction)
    assert "no free air can explain it" in stiff.note
    soft = calibrate_air_fraction(beta_target=1e6)
    assert not soft.feasible and "more than the 20 %" in soft.note
    with pytest.raises(ParameterError, match="oil.air_fraction: no calibrated value"):
        soft.oil()


def test_oil_state_broadcasts():
    st = oil_state(OIL, 275.15, [P_ATM, 3e7, 1.1e8])
    assert st.effective_bulk_modulus_Pa.shape == (3,)
    assert np.all(np.diff(st.kinematic_viscosity_m2_s) > 0)


@pytest.mark.parametrize("kwargs, needle", [
    ({"air_fraction": 0.25}, r"oil\.air_fraction = 0\.25: must be a number in \[0, 0\.2\]"),
    ({"air_fraction": -0.01}, r"oil\.air_fraction = -0\.01"),
    ({"n_air": 1.6}, r"oil\.n_air = 1\.6"),
    ({"nu_100": 40e-6}, r"oil\.nu_100 = 4e-05: must be smaller than oil\.nu_40"),
    ({"rho_15": "heavy"}, r"oil\.rho_15 = 'heavy'"),
    ({"K_0": 0.0}, r"oil\.K_0 = 0\.0"),
])
def test_invalid_oil_fields_are_named(kwargs, needle):
    with pytest.raises(ParameterError, match=needle):
        OilParams(**kwargs)


def test_invalid_arguments_are_named():
    with pytest.raises(ParameterError, match=r"oil temperature T = -10 K: must be in "
                                             r"\[233\.15, 423\.15\] K.*kelvin"):
        kinematic_viscosity(OIL, -10.0)
    with pytest.raises(ParameterError, match=r"oil temperature T = 20 K"):  # Celsius by mistake
        density(OIL, 20.0)
    with pytest.raises(ParameterError, match=r"oil pressure P = -1e\+06 Pa"):
        effective_bulk_modulus(OIL, 293.15, -1e6)
    with pytest.raises(ParameterError, match=r"oil\.air_fraction = 0\.3: must be a number in"):
        effective_bulk_modulus(OIL, 293.15, 1e6, air_fraction=0.3)
    with pytest.raises(ParameterError, match=r"oil temperature T = nan"):
        tangent_bulk_modulus(OIL, float("nan"), 1e6)


def test_overrides_table_and_unknown_keys():
    assert oil_from_dict({"nu_40": 46e-6, "nu_100": 6.8e-6}).nu_40 == 46e-6
    with pytest.raises(ParameterError, match=r"oil\.air_fracton: unknown key; did you mean "
                                             r"'air_fraction'\?"):
        oil_from_dict({"air_fracton": 0.01})


def test_every_field_is_documented_with_unit_and_source():
    for f in dataclasses.fields(OilParams):
        assert f.metadata["unit"] and f.metadata["source"], f.name
        assert f"{f.name} :" in OilParams.__doc__
