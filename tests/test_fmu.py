"""The plant as an FMI 2.0 Model Exchange FMU (``eha-analysis export-fmu``): it builds, FMPy
validates it, its variables carry the parameter metadata, and FMPy's CVode run of it
reproduces the project's own plant (RK4 sub-steps with the valve switches located and
sliding on P1 = P2) in open loop: a pump-speed step, a sine of the pump speed (the valve
switches and slides), and a run into the end stop and the relief valve."""

import dataclasses
import os
import platform
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from eha_analysis.core import variables
from eha_analysis.core.params import (
    Config,
    D1Params,
    D2Params,
    LoadParams,
    PlantParams,
    ShockParams,
)
from eha_analysis.simulation.plant import OUTPUT_NAMES, PlantModel, equilibrium_state

fmpy = pytest.importorskip("fmpy", reason="FMPy (fmpy==0.3.32) is needed to build and run the FMU")

_cc = os.environ.get("CC") or "gcc"
HAVE_CC = shutil.which(_cc) is not None or (not os.environ.get("CC") and shutil.which("cc"))
LINUX64 = platform.system() == "Linux" and platform.machine() == "x86_64"
needs_cc = pytest.mark.skipif(not (HAVE_CC and LINUX64),
                              reason=f"no C compiler ({_cc}, cc) on the PATH or not linux64: "
                                     "the FMU's binary cannot be built here")

DT = 1e-3  #: sample of the input staircase and of the comparison [s]
NSUB = 64  #: RK4 sub-steps of the reference per sample (h = 15.6 us)
RTOL = 1e-10  #: CVode's relative tolerance (absolute: RTOL * the states' nominal values)
X1_TOL = 1e-8  #: agreement in position [m]
P_TOL = 1e-6  #: agreement in pressure, relative to the largest pressure of the run


@pytest.fixture(scope="module")
def fmu_path(tmp_path_factory):
    if not (HAVE_CC and LINUX64):
        pytest.skip("no C compiler or not linux64")
    from eha_analysis.export.fmu import export_fmu

    path = tmp_path_factory.mktemp("fmu") / "plant.fmu"
    export_fmu(Config(), path)
    return path


@pytest.fixture(scope="module")
def md(fmu_path):
    return fmpy.read_model_description(str(fmu_path))


def _quiet(cfg):
    """The scenario's load and mismatch terms off: the FMU's inputs are the only ones."""
    scn = dataclasses.replace(cfg.scenario, load=LoadParams(amplitude=0.0),
                              d1=D1Params(amplitude=0.0), d2=D2Params(offset=0.0, amplitude=0.0),
                              shock=ShockParams(enabled=False))
    return cfg.replace(scenario=scn)


def _reference(x0, w, nsub=NSUB, cfg=None):
    """The project's plant (PlantModel.step) over the samples of ``w`` (held in each)."""
    pm = PlantModel.from_config(_quiet(cfg or Config()))
    xs = [np.asarray(x0, float)]
    for k, wk in enumerate(w):
        xs.append(pm.step(k * DT, xs[-1], wk, DT, nsub))
    return np.array(xs)


def _fmu_run(path, x0, w, rtol=None):
    """FMPy's CVode run of the FMU with the pump speed as a staircase (held per sample)."""
    from eha_analysis.export.fmu.validate import held_input

    n = len(w)
    sig = held_input(w, DT)
    start = dict(zip(variables.STATE_NAMES, map(float, x0)))
    res = fmpy.simulate_fmu(str(path), stop_time=n * DT, input=sig, output_interval=DT,
                            relative_tolerance=rtol or RTOL, record_events=False,
                            start_values=start, output=list(variables.STATE_NAMES) + ["valve"],
                            timeout=30)
    assert np.allclose(res["time"], np.arange(n + 1) * DT, rtol=0, atol=1e-12)
    return np.stack([res[n] for n in variables.STATE_NAMES], axis=1), np.asarray(res["valve"])


def _agree(path, x0, w, cfg=None):
    ref = _reference(x0, w, cfg=cfg)
    got, valve = _fmu_run(path, x0, w)
    dx1 = np.max(np.abs(got[:, 0] - ref[:, 0]))
    dP = np.max(np.abs(got[:, 2:4] - ref[:, 2:4]))
    scale = np.max(np.abs(ref[:, 2:4]))
    assert dx1 < X1_TOL, f"max |x1 difference| {dx1:.3g} m"
    assert dP < P_TOL * scale, f"max |P difference| {dP:.3g} Pa of {scale:.3g} Pa"
    return ref, got, valve


# ----------------------------------------------------------------------------- build
@needs_cc
def test_fmu_builds_and_passes_fmpy_validation(fmu_path, md):
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(fmu_path)) == []
    import zipfile

    from eha_analysis.export.fmu import c_template

    with zipfile.ZipFile(fmu_path) as zf:
        names = set(zf.namelist())
        source, header = zf.read("sources/eha_plant.c"), zf.read("sources/eha_model.h")
    assert {"modelDescription.xml", "binaries/linux64/eha_plant.so",
            "sources/eha_plant.c", "sources/eha_model.h"} <= names
    # the sources: the package's C file as it is, and the header generated for this model
    assert source.decode() == c_template()
    assert f'#define MODEL_GUID "{md.guid}"'.encode() in header
    assert md.fmiVersion == "2.0" and md.modelExchange.modelIdentifier == "eha_plant"
    assert md.coSimulation is None
    # valve (2) + end stops (2) + the end stops' compression-only force (2) + relief (2)
    assert md.numberOfEventIndicators == 8
    assert len(md.derivatives) == 5


@needs_cc
def test_variables_carry_the_parameter_metadata(md):
    v = {x.name: x for x in md.modelVariables}
    pp = PlantParams()
    for f in dataclasses.fields(PlantParams):
        if f.name == "valve_mode":
            continue
        x = v[f.name]
        assert x.causality == "parameter" and x.type == "Real"
        assert x.unit == f.metadata["unit"]
        assert x.description.startswith(f.metadata["doc"])
        assert float(x.start) == getattr(pp, f.name)
        assert x.variability == ("fixed" if f.name in ("A_1", "A_2", "A_e", "V_01", "V_02",
                                                       "V_c0", "stroke", "P_s0") else "tunable")
    assert v["valve_by_pressure"].type == "Boolean" and v["valve_by_pressure"].start == "true"
    # the states start at the scenario's rest point (x_1d(0) = 0.05 m, nothing to hold)
    x0 = equilibrium_state(pp, Config().scenario.trajectory.x_start, 0.0)
    for n, u, d, s in zip(variables.STATE_NAMES, variables.STATE_UNITS, variables.STATE_DOCS,
                          x0):
        assert v[n].unit == u and v[n].description.startswith(d) and float(v[n].start) == s
        assert v[n].causality == "output" and v[f"der({n})"].derivative is v[n]
    for n, u in zip(variables.INPUT_NAMES, variables.INPUT_UNITS):
        assert v[n].causality == "input" and v[n].unit == u and float(v[n].start) == 0.0
    assert [o.variable.name for o in md.outputs] == ["x1", "x2", "P1", "P2", "xc", "x3",
                                                     "xc_dot"]
    assert set(OUTPUT_NAMES) == {o.variable.name for o in md.outputs}
    units = {u.name: u for u in md.unitDefinitions}
    b = units["m^3/(s Pa)"].baseUnit
    assert (b.kg, b.m, b.s) == (-1, 4, 1)
    b = units["Pa"].baseUnit
    assert (b.kg, b.m, b.s) == (1, -1, -2)
    assert (units["N s/m"].baseUnit.kg, units["N s/m"].baseUnit.s) == (1, -1)
    assert v["der(x2)"].unit == "m/s^2" and v["der(P1)"].unit == "Pa/s"
    # display units: the project's (infra.units.DISPLAY) first, then others a tool may offer
    assert [(d.name, d.factor) for d in units["Pa"].displayUnits] == [("MPa", 1e-6),
                                                                       ("bar", 1e-5)]
    assert [(d.name, d.factor) for d in units["m^3/(s Pa)"].displayUnits] == [
        ("cm^3/(s MPa)", 1e12)]
    assert [d.name for d in units["rad/s"].displayUnits] == ["rpm"]
    # the switches are found in the sympy equations: the end stops are among them
    modes = " ".join(x.description for x in md.modelVariables if x.name.startswith("mode_"))
    assert "x1 < 0" in modes and "stroke < x1" in modes


def test_unit_dimensions_come_from_infra_units():
    from eha_analysis.infra.errors import ParameterError
    from eha_analysis.infra.units import derivative_unit, si_exponents

    assert si_exponents("N s/m") == {"kg": 1, "s": -1}
    assert si_exponents("m^3/(s Pa)") == {"kg": -1, "m": 4, "s": 1}
    assert si_exponents("-") == {} and si_exponents("kg m^2") == {"kg": 1, "m": 2}
    assert derivative_unit("m/s") == "m/s^2" and derivative_unit("Pa") == "Pa/s"
    for bad in ("furlong", "m^3/(s Pa", "m^"):
        with pytest.raises(ParameterError, match=r"^unit .*: cannot read it") as exc:
            si_exponents(bad)
        assert "\n" not in str(exc.value)


# ----------------------------------------------------------------------------- the C file
def _compile_strict(tmp_path, template, header=True):
    """gcc -std=c99 -O2 -Wall -Wextra -Werror -pedantic of ``template`` with the generated
    header of the paper preset beside it (or without it): (return code, stderr)."""
    from eha_analysis.export.fmu import HEADER_NAME, fmi_headers_dir, model_header, start_point

    x0, u0 = start_point(Config())
    (tmp_path / "fmi2_model.c").write_text(template)
    if header:
        (tmp_path / HEADER_NAME).write_text(model_header(Config().plant, x0, u0,
                                                         "{0-0-0-0-0}", "eha_plant"))
    res = subprocess.run([_cc, "-std=c99", "-O2", "-fPIC", "-Wall", "-Wextra", "-Werror",
                          "-pedantic", "-I", str(fmi_headers_dir()), "-c", "-o",
                          str(tmp_path / "fmi2_model.o"), str(tmp_path / "fmi2_model.c")],
                         capture_output=True, text=True, timeout=120)
    return res.returncode, res.stderr


def test_the_c_file_is_a_real_file_that_includes_the_generated_header():
    from eha_analysis.export import fmu
    from eha_analysis.export.fmu import C_FILE_NAME, HEADER_NAME, c_template

    text = c_template()
    assert text == (Path(fmu.__file__).with_name(C_FILE_NAME)).read_text()
    assert f'#include "{HEADER_NAME}"' in text and "@@" not in text
    # no C left in the Python modules: the FMI calls are in the C file only
    for py in Path(fmu.__file__).parent.glob("*.py"):
        assert "fmi2Status" not in py.read_text(), py.name
    x0, u0 = fmu.start_point(Config())
    header = fmu.model_header(Config().plant, x0, u0, "{g}", "eha_plant")
    assert "@@" not in header and '#define MODEL_GUID "{g}"' in header
    for name in ("eha_rhs", "eha_aux", "eha_switch", "eha_switch_rate", "eha_indicators",
                 "eha_conditions", "eha_indicator_rates", "X_START", "P_TUNABLE"):
        assert name in header and name in text, name


@pytest.mark.skipif(shutil.which(_cc) is None, reason=f"no {_cc} on the PATH")
def test_the_c_file_compiles_without_warnings(tmp_path):
    from eha_analysis.export.fmu import c_template

    code, err = _compile_strict(tmp_path, c_template())
    assert code == 0 and err == "", err
    assert (tmp_path / "fmi2_model.o").stat().st_size > 10_000
    # the check can fail: a planted unused variable is a warning, an error under -Werror
    planted = c_template().replace("static double sliding_share(double a1, double a0)\n{",
                                   "static double sliding_share(double a1, double a0)\n{\n"
                                   "    int unused_;", 1)
    assert planted != c_template()
    code, err = _compile_strict(tmp_path, planted)
    assert code != 0 and "unused_" in err and "-Werror" in err
    # and it does not compile without its header (the compiler names the missing file)
    (tmp_path / "eha_model.h").unlink()
    code, err = _compile_strict(tmp_path, c_template(), header=False)
    assert code != 0 and "eha_model.h" in err


# ----------------------------------------------------------------------------- equations
def _derivatives(fmu):
    import ctypes

    dx = (ctypes.c_double * 5)()
    fmu.getDerivatives(dx, 5)
    assert np.array_equal(list(dx), fmu.getReal(list(range(5, 10))))  # der(x) variables
    return np.array(list(dx))


def _init_at(fmu, x, u):
    fmu.reset()
    fmu.setupExperiment(startTime=0.0)
    fmu.setReal(list(range(5)), list(map(float, x)))
    fmu.setReal(list(range(10, 14)), list(map(float, u)))
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()


@needs_cc
def test_derivatives_equal_the_projects_rate_in_every_branch(fmu_path, md):
    from fmpy.fmi2 import FMU2Model

    unzipped = fmpy.extract(str(fmu_path))
    fmu = FMU2Model(guid=md.guid, unzipDirectory=unzipped, modelIdentifier="eha_plant",
                    instanceName="check")
    fmu.instantiate()
    pm = PlantModel.from_config(_quiet(Config()))
    rng = np.random.default_rng(7)
    branches = set()
    try:
        for k in range(300):  # both valve positions, both stops, relief open or closed
            lo, hi = [(-2e-3, 0.0), (0.0, 0.3), (0.3, 0.302)][k % 3]  # in a stop, free, in a stop
            x = [rng.uniform(lo, hi), rng.uniform(-0.05, 0.05), rng.uniform(1e6, 3e7),
                 rng.uniform(1e6, 3e7), rng.uniform(-0.01, 0.01)]
            u = [rng.uniform(-300, 300), rng.uniform(-2e3, 2e3), rng.uniform(-50, 50),
                 rng.uniform(-1e3, 1e3)]
            _init_at(fmu, x, u)
            got = _derivatives(fmu)
            ref = pm.rate(0.0, x, u[0], extra=u[1:])
            # stated tolerance: 1e-12 of the largest term's scale (printing order differs)
            np.testing.assert_allclose(got, ref, rtol=1e-9, atol=1e-12 * np.abs(ref).max())
            aux = np.array(fmu.getReal(list(range(14, 22))))
            np.testing.assert_allclose(aux, pm.aux(0.0, x, u[0], extra=u[1:]), rtol=1e-9,
                                       atol=1e-20)
            branches.add((fmu.getInteger([0])[0], x[0] < 0, x[0] > 0.3,
                          abs(x[2] - x[3]) > 2.1e7))
        assert {b[0] for b in branches} == {0, 1} and any(b[1] for b in branches)
        assert any(b[2] for b in branches) and any(b[3] for b in branches)

        # on P1 = P2 where both valve positions push P1 - P2 back: the project's Filippov rate
        fn = __import__("eha_analysis.core.generated", fromlist=["compiled"]).compiled()
        x = [0.05, 0.002, 4.4e6, 4.4e6, 1e-3]  # P_c above both chambers: both rise to it
        u = [20.0, 0.0, 0.0, 0.0]
        _init_at(fmu, x, u)
        assert fmu.getInteger([0])[0] == 2  # sliding
        got = _derivatives(fmu)
        ref = np.array(fn.sliding_rate(tuple(x), tuple(u), pm.pvec, 1.0))
        np.testing.assert_allclose(got, ref, rtol=1e-12, atol=1e-12 * np.abs(ref).max())
        assert abs(got[2] - got[3]) < 1e-9 * abs(got[2])  # P1 - P2 held
        lam = fmu.getReal([18])[0]  # s: the compensator flow's share into the rod side
        assert 0.0 < lam < 1.0
    finally:
        fmu.terminate()
        fmu.freeInstance()
        shutil.rmtree(unzipped, ignore_errors=True)


# ----------------------------------------------------------------------------- agreement
@needs_cc
def test_pump_speed_step_agrees_with_the_projects_plant(fmu_path):
    x0 = equilibrium_state(PlantParams(), 0.05, 0.0)
    w = np.where(np.arange(300) * DT >= 0.01, 100.0, 0.0)  # 0 -> 100 rad/s at 10 ms
    ref, got, _ = _agree(fmu_path, x0, w)
    assert ref[-1, 0] - ref[0, 0] > 1.5e-3  # it moved (1.97 mm in 0.3 s)


@needs_cc
def test_pump_speed_sine_switches_and_slides_like_the_projects_plant(fmu_path):
    x0 = equilibrium_state(PlantParams(), 0.05, 0.0)
    t = np.arange(1000) * DT
    ref, got, valve = _agree(fmu_path, x0, 100.0 * np.sin(2 * np.pi * 2.0 * t))
    g = ref[:, 2] - ref[:, 3]
    assert np.sum(np.diff(np.sign(g[np.abs(g) > 1.0])) != 0) >= 4  # the pressures cross
    assert {0, 1, 2} <= set(valve.tolist())  # both positions, and sliding
    sliding = valve == 2
    assert sliding.sum() >= 10
    # while the FMU slides, P1 = P2 in both (the project's plant slides at the same samples)
    assert np.max(np.abs(g[sliding])) < 1e-3  # Pa
    assert np.max(np.abs(got[sliding, 2] - got[sliding, 3])) < 1e-3  # Pa


@needs_cc
@pytest.mark.parametrize("rtol, x1_tol", [(1e-6, 1e-6), (1e-8, 1e-7)])
def test_loose_tolerances_do_not_make_the_valve_chatter(fmu_path, rtol, x1_tol):
    # where both positions push P1 - P2 below zero, a P1 - P2 that is zero to within rounding
    # must not flip the valve back and forth (it did, endlessly, at t = 0.236 s with rtol 1e-8
    # before the valve was decided by the rates of P1 - P2 rather than by its sign)
    x0 = equilibrium_state(PlantParams(), 0.05, 0.0)
    w = 100.0 * np.sin(2 * np.pi * 2.0 * np.arange(1000) * DT)
    got, valve = _fmu_run(fmu_path, x0, w, rtol=rtol)  # the whole second, within the timeout
    assert np.count_nonzero(np.diff(valve)) < 60
    assert np.max(np.abs(got[:, 0] - _reference(x0, w)[:, 0])) < x1_tol  # m


@needs_cc
def test_direction_valve_mode_agrees_with_the_projects_plant(tmp_path):
    # valve_mode = 'direction' (the paper's eqs. 3-4): g = x2, the valve switches with the
    # direction of motion
    from eha_analysis.export.fmu import export_fmu

    cfg = Config().with_overrides({"plant": {"valve_mode": "direction"}})
    path = tmp_path / "direction.fmu"
    export_fmu(cfg, path)
    md = fmpy.read_model_description(str(path))
    assert {v.name: v for v in md.modelVariables}["valve_by_pressure"].start == "false"
    x0 = equilibrium_state(cfg.plant, 0.05, 0.0)
    w = 100.0 * np.sin(2 * np.pi * 2.0 * np.arange(1000) * DT)
    ref, got, valve = _agree(path, x0, w, cfg=cfg)
    assert {0, 1} <= set(valve.tolist())


@needs_cc
def test_run_into_the_end_stop_and_relief_agrees_with_the_projects_plant(fmu_path):
    pp = PlantParams()
    x0 = equilibrium_state(pp, 0.002, 0.0)
    ref, got, valve = _agree(fmu_path, x0, np.full(600, -300.0))
    assert ref[:, 0].min() < -3e-4  # pressed into the stop at x1 = 0
    assert np.max(ref[:, 3] - ref[:, 2]) > pp.dP_relief  # the relief valve opened
    assert {0, 1} <= set(valve.tolist())


# ----------------------------------------------------------------------------- command line
@needs_cc
def test_params_override_changes_the_parameter_start_value(run_cli, toml_file, tmp_path, md):
    out = tmp_path / "k.fmu"
    code, stdout, err = run_cli("export-fmu", "--out", out, "--params",
                                toml_file("[plant]\nK_x = 6200.0\n"))
    assert code == 0, err
    assert f"wrote {out}" in stdout and "8 event indicators" in stdout
    md2 = fmpy.read_model_description(str(out))
    v = {x.name: x for x in md2.modelVariables}
    assert float(v["K_x"].start) == 6200.0
    assert float({x.name: x for x in md.modelVariables}["K_x"].start) == 3100.0
    assert md2.guid != md.guid  # derived from the content
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(out)) == []


@pytest.mark.parametrize("out, message", [
    ("/proc/eha-no-such-dir/plant.fmu", "error: --out /proc/eha-no-such-dir/plant.fmu: cannot "
                                        "create"),
    ("plant.zip", "must end in .fmu"),
])
def test_bad_out_is_one_line_with_exit_code_2(run_cli, tmp_path, out, message):
    out = out if out.startswith("/") else tmp_path / out
    code, stdout, err = run_cli("export-fmu", "--out", out)
    assert code == 2
    assert err.startswith("error: ") and err.strip().count("\n") == 0
    assert message in err
    assert not (tmp_path / "plant.zip").exists()


def test_position_outside_the_stroke_is_rejected(run_cli, tmp_path):
    code, _, err = run_cli("export-fmu", "--out", tmp_path / "p.fmu", "--position", "0.5")
    assert code == 2 and err.startswith("error: --position") and err.count("\n") == 1


@needs_cc
def test_a_failed_build_leaves_the_previous_file(run_cli, tmp_path, monkeypatch):
    out = tmp_path / "plant.fmu"
    out.write_bytes(b"previous")
    monkeypatch.setenv("CC", shutil.which("false") or "false")  # a compiler that fails
    code, _, err = run_cli("export-fmu", "--out", out)
    assert code == 2 and err.startswith("error: export-fmu:") and err.count("\n") == 1
    assert out.read_bytes() == b"previous"
    assert [p.name for p in tmp_path.iterdir()] == ["plant.fmu"]  # no temporary left
