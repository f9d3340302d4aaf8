"""Compensator sizing: the oil-volume budget, verdicts, the x_c sign and the smallest compensator."""

import dataclasses
import math

import gsw
import numpy as np
import pytest

from eha_analysis.analysis.compensator import (
    REPORT_DEPTHS,
    CompensatorParams,
    check_params,
    compensator_budget,
    compensator_params_from_dict,
    deepest_holding_depth,
    fill_sensitivity,
    overpressure,
    size_compensator,
)
from eha_analysis.core.environment import EnvironmentParams, TemperatureProfile
from eha_analysis.core.oil import OilParams
from eha_analysis.core.params import PlantParams
from eha_analysis.infra.errors import ParameterError

PLANT = PlantParams()
#: An oil whose budget is hand-computable: incompressible in temperature, constant K_0,
#: no free air.
SIMPLE_OIL = OilParams(alpha_T=0.0, c_K=0.0, m_K=0.0, air_fraction=0.0, K_0=1.6e9)
A_E = 14.314e-3
FILL = A_E * 0.1                                      # the compensator's oil: 1.4314 L


def isothermal(T_C):
    return EnvironmentParams(profile=TemperatureProfile(depths=(0.0, 11000.0),
                                                        temperatures=(T_C, T_C)))


def test_hand_computed_case_at_1000_m():
    # 20 C everywhere (= the fill), so no thermal term; K_s = K_0: dV = V dP/K_0 exactly
    b = compensator_budget(PLANT, SIMPLE_OIL, isothermal(20.0), [1000.0])
    r = b.rows[0]
    V = 1.1879e-4 + 6.16e-4 + FILL                    # V_01 + V_02 + the fill [m^3]
    dP = 1e4 * gsw.p_from_z(-1000.0, 30.0)            # 10.093 MPa gauge
    compression = V * dP / 1.6e9
    rod = (2.3758e-3 - 1.76e-3) * 0.3                 # (A_1 - A_2) stroke
    leak = 2 * 1e-14 * 1e5 * 28800                    # 2 C_e dp_ch t
    xc = (compression + rod + leak) / A_E             # the plant's x_c: expelling oil
    s = 0.1 - xc                                      # travel left
    dp_c = 4.0e4 - 3100.0 * xc / A_E                  # dp_fill - K_x x_c / A_e
    assert r.dV_thermal_m3 == pytest.approx(0.0, abs=1e-15)
    assert r.dV_air_m3 == 0.0
    assert r.dV_compression_m3 == pytest.approx(compression, rel=1e-12)
    assert r.dV_rod_m3 == pytest.approx(rod, rel=1e-12)
    assert r.dV_leakage_m3 == pytest.approx(leak, rel=1e-12)
    assert r.xc_mission_m == pytest.approx(xc, rel=1e-12)
    assert r.travel_left_m == pytest.approx(s, rel=1e-12)
    assert r.overpressure_Pa == pytest.approx(dp_c, rel=1e-12)
    # the numbers by hand (4 digits): 0.01366 L, 0.1847 L, 0.0576 L; x_c 17.88 mm, 36.13 kPa
    assert (compression, rod, leak) == pytest.approx((1.3665e-5, 1.8474e-4, 5.76e-5), rel=1e-3)
    assert (xc, dp_c) == pytest.approx((0.017885, 36127.0), rel=2e-4)
    assert r.verdict == "holds" and r.verdict_dive == "holds"
    assert r.travel_left_dive_m == pytest.approx(0.1 - compression / A_E, rel=1e-12)


def test_hand_computed_thermal_and_air_terms():
    oil = dataclasses.replace(SIMPLE_OIL, alpha_T=7e-4)
    r = compensator_budget(PLANT, oil, isothermal(10.0), [0.0]).rows[0]
    V = 1.1879e-4 + 6.16e-4 + FILL
    # rho ~ 1/(1 + alpha (T - 15 C)): filled at 20 C, cooled to 10 C
    assert r.dV_thermal_m3 == pytest.approx(V * (1 - (1 - 7e-4 * 5) / (1 + 7e-4 * 5)), rel=1e-12)
    assert r.dV_compression_m3 == pytest.approx(0.0, abs=1e-15)
    air = dataclasses.replace(SIMPLE_OIL, air_fraction=0.01)
    r = compensator_budget(PLANT, air, isothermal(20.0), [1000.0]).rows[0]
    P = 1e4 * gsw.p_from_z(-1000.0, 30.0) + 101325.0
    assert r.dV_air_m3 == pytest.approx(0.01 * V * (1 - 101325.0 / P), rel=1e-12)
    assert r.dV_compression_m3 == pytest.approx(0.99 * V * (P - 101325.0) / 1.6e9, rel=1e-12)


def test_the_fill_is_the_compensators_own_oil_not_table_1s_V_c0():
    b = compensator_budget(depths=REPORT_DEPTHS)
    assert b.V_fill_m3 == pytest.approx(FILL, rel=1e-15)
    assert b.V_charge_m3 == pytest.approx(PLANT.V_01 + PLANT.V_02 + FILL, rel=1e-15)
    assert b.V_fill_m3 <= PLANT.A_e * CompensatorParams().travel * (1 + 1e-15)
    # 71.6 L behind A_e would need 5.0 m of travel; read as oil it was 99 % of the budget
    assert PLANT.V_c0 / PLANT.A_e == pytest.approx(5.0021, rel=1e-4)
    big = compensator_budget(PLANT, OilParams(), EnvironmentParams(), [11000.0],
                             CompensatorParams(travel=PLANT.V_c0 / PLANT.A_e, dp_fill=1.1e6))
    circuit = compensator_budget(PLANT, OilParams(), EnvironmentParams(), [250.0, 11000.0],
                                 CompensatorParams(fill_fraction=1e-9))
    own = [r.dV_dive_m3 for r in circuit.rows]        # the circuit alone: 5 to 42 mL
    assert 4e-6 < own[0] < 6e-6 and 4e-5 < own[1] < 4.4e-5
    big_dive = big.rows[0].dV_dive_m3                 # 4.11 L, 99.0 % of it the 71.6 L's own
    assert (big_dive - own[1]) / big_dive > 0.985


def test_budget_at_the_report_depths():
    b = compensator_budget(depths=REPORT_DEPTHS)
    rows = b.rows
    assert [r.depth_m for r in rows] == list(REPORT_DEPTHS)
    assert b.overpressure_surface_Pa == pytest.approx(4.0e4, rel=1e-12)
    dive = [r.dV_dive_m3 for r in rows]
    assert dive[0] == pytest.approx(0.0, abs=1e-12) and all(np.diff(dive) > 0)
    # with its own 1.43 L the compensator holds the mission to full ocean depth:
    # 0.37 L drawn at 11,000 m (x_c 25.5 mm of 100 mm), 34.5 kPa left (measured)
    assert all(r.verdict == "holds" for r in rows)
    deep = rows[-1]
    assert deep.dV_mission_m3 == pytest.approx(3.655e-4, rel=1e-3)
    assert deep.xc_mission_m == pytest.approx(0.02554, rel=1e-3)
    assert deep.overpressure_Pa == pytest.approx(34470.0, rel=1e-3)
    assert deep.dV_compression_m3 > deep.dV_thermal_m3  # deep: compression dominates
    assert deepest_holding_depth() == 11000.0
    # without the preload (the spring's 21.7 kPa at the fill) the 10 kPa threshold falls at
    # 247 m no more: the compensator's own oil no longer dominates
    assert deepest_holding_depth(params=CompensatorParams(dp_fill=3100 * 0.1 / A_E)) == 11000.0


def test_one_x_c_sign_for_the_budget_and_the_plant():
    # the budget's overpressure is the plant's compensator_pressure with the relaxing spring
    from eha_analysis.core import model

    par = CompensatorParams(dp_fill=3.0e4)
    s = {**vars(PLANT), "spring_sign": -1.0, "dp_c0": 3.0e4}
    for xc in (0.0, 0.01, 0.05):
        expected = 3.0e4 - PLANT.K_x * xc / PLANT.A_e  # drawing oil relaxes the spring
        assert float(overpressure(PLANT, par, xc)) == pytest.approx(expected, rel=1e-11)
        assert float(model.compensator_pressure(xc, s)) - PLANT.P_s0 == pytest.approx(
            expected, rel=1e-11)
    # x_c grows as oil is drawn: deeper (more shrinkage) means a larger x_c
    rows = compensator_budget(depths=[1000.0, 6000.0]).rows
    assert 0 < rows[0].xc_dive_m < rows[1].xc_dive_m
    assert rows[0].travel_left_dive_m == pytest.approx(0.1 - rows[0].xc_dive_m, rel=1e-14)


def test_verdicts_lose_overpressure_and_overfill():
    # 30 % filled, 12 kPa of preload (6.5 kPa is the no-tension minimum): at 11,000 m the
    # 21.7 mm drawn leave 8 mm of travel and 7.3 kPa
    soft = CompensatorParams(fill_fraction=0.3, dp_fill=1.2e4)
    r = compensator_budget(PLANT, params=soft, depths=[11000.0]).rows[0]
    assert r.verdict == "loses overpressure" and r.overpressure_Pa < 1e4 and r.travel_left_m > 0
    warm = compensator_budget(PLANT, OilParams(), isothermal(30.0), [0.0],
                              CompensatorParams(T_fill=283.15, fill_fraction=1.0)).rows[0]
    assert warm.dV_dive_m3 < 0 and warm.verdict_dive == "overfills"
    short = compensator_budget(PLANT, params=CompensatorParams(travel=0.02),
                               depths=[11000.0]).rows[0]
    assert short.verdict == "runs out of travel" and short.travel_left_m < 0


def test_sizing_inverts_the_budget():
    env = EnvironmentParams()
    s11 = size_compensator(11000.0)
    # the smallest travel holds just above and runs out just below
    for factor, ok in ((1.0 + 1e-6, True), (1.0 - 1e-3, False)):
        par = CompensatorParams(travel=s11.travel_min_m * factor)
        r = compensator_budget(PLANT, OilParams(), env, [11000.0], par).rows[0]
        assert (r.travel_left_m >= 0) is ok, (factor, r.travel_left_m)
    assert s11.usable_volume_min_m3 == pytest.approx(PLANT.A_e * s11.travel_min_m, rel=1e-15)
    assert 0.020 < s11.travel_min_m < 0.022          # measured 21.0 mm
    assert 0.05 < s11.own_loss_fraction < 0.07       # a compensator loses 5.7 % of its oil
    # the stiffest spring: full, it is the spring's no-tension bound at the empty end ...
    assert s11.K_x_max_N_m == pytest.approx(4.0e4 * PLANT.A_e / 0.1, rel=1e-12)
    # ... a quarter full, the one that just keeps dp_min
    quarter = CompensatorParams(fill_fraction=0.25)
    sq = size_compensator(11000.0, params=quarter)
    stiff = dataclasses.replace(PLANT, K_x=sq.K_x_max_N_m)
    r = compensator_budget(stiff, depths=[11000.0], params=quarter).rows[0]
    assert r.overpressure_Pa == pytest.approx(1e4, rel=1e-9)
    # the smallest preload: the spring's no-tension value dominates here (21.7 kPa)
    assert s11.dp_fill_min_Pa == pytest.approx(PLANT.K_x * 0.1 / PLANT.A_e, rel=1e-12)
    short = size_compensator(11000.0, params=CompensatorParams(travel=0.015))
    assert math.isnan(short.K_x_max_N_m) and "no spring helps" in short.note


def test_fill_sensitivity_rows():
    rows = fill_sensitivity(11000.0)
    assert [r["fill_fraction"] for r in rows] == [0.25, 0.5, 0.75, 1.0]
    # less oil: less own shrinkage but less travel to give
    assert all(np.diff([r["xc_mission_m"] for r in rows]) > 0)
    assert all(np.diff([r["travel_left_m"] for r in rows]) > 0)
    assert all(r["fill_m3"] <= A_E * 0.1 * (1 + 1e-15) for r in rows)


def test_invalid_parameters_are_named():
    with pytest.raises(ParameterError, match=r"compensator\.travel = 0\.0"):
        CompensatorParams(travel=0.0)
    with pytest.raises(ParameterError, match=r"compensator\.fill_fraction = 1\.5: must be a "
                                             r"number in \(0, 1\]"):
        CompensatorParams(fill_fraction=1.5)
    with pytest.raises(ParameterError, match=r"compensator\.fill_position = 0\.5: must be inside "
                                             r"the stroke"):
        compensator_budget(params=CompensatorParams(fill_position=0.5), depths=[0.0])
    with pytest.raises(ParameterError, match=r"compensator\.dp_fill = 10000\.0: must be >= "
                                             r"21657\.1 Pa"):
        check_params(PLANT, CompensatorParams(dp_fill=1e4))
    with pytest.raises(ParameterError, match=r"compensator\.mision_time: unknown key; did you "
                                             r"mean 'mission_time'\?"):
        compensator_params_from_dict({"mision_time": 1.0})
    with pytest.raises(ParameterError, match=r"depth = 12000 m: must be in \[0, 11000\] m"):
        compensator_budget(depths=[12000.0])
