"""Parameters: Table 1 values, documentation metadata, TOML overrides, validation."""

import dataclasses
import json

import pytest

from eha_analysis.core.params import Config, PlantParams, load_config
from eha_analysis.infra.errors import ParameterError

TABLE1_SI = {"m_L": 100.0, "B_m": 2000.0, "A_1": 2.3758e-3, "A_2": 1.76e-3, "A_e": 14.314e-3,
             "beta_e": 7e8, "P_s0": 4.5e6, "V_c0": 0.0716, "K_x": 3100.0}


def test_paper_preset_is_table1_exactly():
    pp = PlantParams()
    for key, value in TABLE1_SI.items():
        assert getattr(pp, key) == value, key


def test_inferred_volumes_reproduce_the_paper_interval():
    # section 2.1.3: beta_e*A/V in [2e9, 14e9] Pa/m over the stroke (rel. tol 1e-4)
    pp = PlantParams()
    b1 = [pp.beta_e * pp.A_1 / pp.V1(x) for x in (0.0, pp.stroke)]
    b2 = [pp.beta_e * pp.A_2 / pp.V2(x) for x in (0.0, pp.stroke)]
    assert b1[0] == pytest.approx(14e9, rel=1e-4) and b1[1] == pytest.approx(2e9, rel=1e-4)
    assert b2[0] == pytest.approx(2e9, rel=1e-4) and b2[1] == pytest.approx(14e9, rel=1e-4)


def test_leakage_defaults_inside_paper_range():
    pp = PlantParams()
    for key in ("C_i", "C_e", "C_p"):
        assert 0.0 <= getattr(pp, key) <= 2.4e-11


def test_every_field_has_unit_source_and_docstring():
    for cls in (PlantParams,):
        for f in dataclasses.fields(cls):
            assert f.metadata["unit"] and f.metadata["source"], f.name
            assert f"{f.name} :" in cls.__doc__


def test_controller_model_is_scaled_copy():
    cm = Config().controller_model
    assert cm.beta_e == pytest.approx(0.95 * 7e8, rel=1e-15)
    assert cm.B_m == pytest.approx(0.95 * 2000.0, rel=1e-15)
    assert cm.A_1 == PlantParams().A_1


def test_toml_overrides_keep_other_keys(toml_file):
    path = toml_file("[plant]\nK_x = 6200\n[scenario.trajectory]\nx_end = 0.2\n")
    cfg, _ = load_config(path)
    assert cfg.plant.K_x == 6200.0 and cfg.plant.A_1 == 2.3758e-3
    assert cfg.scenario.trajectory.x_end == 0.2 and cfg.scenario.trajectory.x_start == 0.05


def test_json_keys_round_trip_through_toml(toml_file):
    d = Config().to_dict()["plant"]
    lines = "\n".join(f"{k} = {json.dumps(v)}" for k, v in d.items())
    cfg, _ = load_config(toml_file("[plant]\n" + lines + "\n"))
    assert dataclasses.asdict(cfg.plant) == d


@pytest.mark.parametrize("text, words", [
    ("[plant]\nA1 = 1e-3\n", ["plant.A1", "unknown key", "did you mean 'A_1'"]),
    ("[plant]\nA_2 = -1e-3\n", ["plant.A_2", "-0.001", "> 0"]),
    ("[plant]\nV_01 = 0\n", ["plant.V_01", "> 0"]),
    ("[plant]\nm_L = \"heavy\"\n", ["plant.m_L", "'heavy'", "expected a number"]),
    ("[plant]\nvalve_mode = \"open\"\n", ["plant.valve_mode", "'open'", "one of"]),
    ("[scenario.trajectory]\nx_end = 0.35\n", ["scenario.trajectory.x_end", "0.35", "stroke"]),
    ("[plnt]\nm_L = 1\n", ["[plnt]", "did you mean '[plant]'"]),
])
def test_invalid_files_name_the_field(toml_file, text, words):
    with pytest.raises(ParameterError) as exc:
        load_config(toml_file(text))
    for w in words:
        assert w in str(exc.value)


def test_rod_volume_must_stay_positive():
    with pytest.raises(ParameterError, match="plant.V_02"):
        PlantParams(V_02=4e-4)


# ----------------------------------------------------------------------------- one field factory
def _factory_classes():
    from eha_analysis.simulation.controllers import (ADRCGains, BacksteppingGains, PIDGains,
                                                     TorqueLimit)
    from eha_analysis.simulation.energy import MotorParams, PumpParams
    from eha_analysis.simulation.observers import ESOGains
    from eha_analysis.simulation.sensors import SensorParams

    from eha_analysis.core import params

    scenario = (params.MismatchParams, params.TrajectoryParams, params.LoadParams,
                params.D1Params, params.D2Params, params.ShockParams, params.OnsetParams,
                params.SimulationParams)
    return (PlantParams, *scenario, BacksteppingGains, PIDGains, ADRCGains, ESOGains,
            SensorParams, TorqueLimit, MotorParams, PumpParams)


@pytest.mark.parametrize("cls", _factory_classes(), ids=lambda c: c.__name__)
def test_every_numeric_field_comes_from_the_field_factory(cls):
    """Plant parameters, the paper's and the observer's gains, the sensors, the torque limit,
    the motor and the pump: every number has its unit, source, meaning and allowed range
    in the field (core.fields.p), nowhere else."""
    for f in dataclasses.fields(cls):
        if f.type in ("float", "int"):
            assert {"unit", "source", "doc", "allowed"} <= set(f.metadata), (cls, f.name)


def test_the_gain_units_are_the_fields_and_infra_units_owns_the_table():
    from eha_analysis.analysis import calibration
    from eha_analysis.infra import units
    from eha_analysis.simulation.controllers import paper_gains

    assert not hasattr(calibration, "GAIN_UNITS")
    fit = calibration.fittable(Config(), paper_gains("C5"))
    assert fit["controller.omega_o"] == (50.0, "rad/s") == (50.0, units.GAIN_UNITS["omega_o"])
    fit = calibration.fittable(Config(), paper_gains("C1-high"))
    assert fit["controller.observer.eps1"] == (0.005, "s")
    assert fit["controller.eps3"] == (0.001, "N^2/s")


@pytest.mark.parametrize("make, message", [
    ("BacksteppingGains(k1=-1.0)",
     "controller.k1 = -1.0: must be a number > 0 (a non-positive gain makes the loop unstable)"),
    ("PIDGains(ki=-2.0)", "controller.ki = -2.0: must be a number >= 0 (rad/(s^2 m))"),
    ("ESOGains(eps1=0.0)",
     "observer.eps1 = 0.0: must be a number > 0 (a non-positive gain makes the loop unstable)"),
    ("ADRCGains(r=float('nan'))", "controller.r = nan: must be a finite number (a number > 0)"),
    ("SensorParams(noise_x1=1e300)", "sensor.noise_x1 = 1e+300: must be a number >= 0 and <= 10 "
     "(m; a sensor whose noise or step exceeds the whole range measures nothing)"),
    ("SensorParams(seed=1.5)", "sensor.seed = 1.5: must be an integer >= 0"),
    ("TorqueLimit(T_peak=9.55, J=2e-4, eta_mech=1.5)",
     "torque_limit.eta_mech = 1.5: must be a number in (0, 1] (-)"),
])
def test_a_bad_field_gets_one_line_naming_field_value_and_range(make, message):
    from eha_analysis.infra.errors import ParameterError
    from eha_analysis.simulation import controllers, observers, sensors

    names = {**vars(controllers), **vars(observers), **vars(sensors)}
    with pytest.raises(ParameterError) as err:
        eval(make, names)  # noqa: S307
    assert str(err.value) == message


def test_a_users_gain_is_a_field_of_the_same_factory():
    from eha_analysis.core import fields
    from eha_analysis.simulation import user

    f = user.gain(2.0, "1/s", "A rate.")
    g = fields.p(2.0, "1/s", user.USER_SOURCE, "A rate.")
    assert dict(f.metadata, allowed=None) == dict(g.metadata, allowed=None)
    assert f.metadata["allowed"].text == "a number > 0"
