"""The deep-sea property models in the plant and the depth study: the design point, two
controller policies, the run classes, the chamber pressures and the compensator's margins."""

import dataclasses
import json
import re
from pathlib import Path

import numpy as np
import pytest

from eha_analysis.analysis import beta_ratio
from eha_analysis.analysis import depth as dmod
from eha_analysis.analysis import linear, linear_checks
from eha_analysis.simulation.energy import run_energy
from eha_analysis.core import environment as envmod
from eha_analysis.core import generated, model, variables
from eha_analysis.core import oil as oilmod
from eha_analysis.core import oil_anchor
from eha_analysis.core.environment import EnvironmentParams
from eha_analysis.core.oil import OilParams
from eha_analysis.core.params import Config
from eha_analysis.infra.errors import ParameterError
from eha_analysis.simulation import engine
from eha_analysis.simulation.plant import PlantModel

# ----------------------------------------------------------------------------- the model


@pytest.mark.parametrize("T_C, P", [(20.0, 101325.0), (20.0, 4.5e6), (1.59, 6.1e7),
                                     (2.49, 1.14e8), (10.0, 2.0e5)])
def test_plant_bulk_modulus_is_the_oil_model(T_C, P):
    # model.bulk_modulus (sympy, evaluated on plain numbers) and its numpy twin both equal
    # core.oil.effective_bulk_modulus of the same oil at the same temperature
    oil = OilParams()
    T = T_C + 273.15
    pp = dataclasses.replace(Config().plant, oil_model=1.0, K_oil=float(oilmod.K0(oil, T)),
                             m_K=oil.m_K, X_air=oil.air_fraction, n_air=oil.n_air)
    ref = oilmod.effective_bulk_modulus(oil, T, P)
    sym = float(model.bulk_modulus(P, dataclasses.asdict(pp)))
    num = float(oilmod.plant_bulk_modulus(pp, P))
    assert sym == pytest.approx(ref, rel=1e-12)
    assert num == pytest.approx(ref, rel=1e-12)
    assert model.P_OIL_FLOOR == oilmod.P_OIL_FLOOR
    # with the circuit's walls in series: the same three routes
    walls = dataclasses.replace(pp, c_mech=1.0 / 1.11e9)
    ref = oil_anchor.circuit_bulk_modulus(oil, T, P, None, walls.c_mech)
    assert ref == pytest.approx(1.0 / (1.0 / oilmod.effective_bulk_modulus(oil, T, P)
                                       + walls.c_mech), rel=1e-14)
    assert float(model.bulk_modulus(P, dataclasses.asdict(walls))) == pytest.approx(ref, rel=1e-12)
    assert float(oilmod.plant_bulk_modulus(walls, P)) == pytest.approx(ref, rel=1e-12)


def test_property_models_off_are_exactly_the_constants():
    s = dataclasses.asdict(Config().plant)
    for P in (1e3, 1e5, 4.5e6, 1.2e8):
        assert model.bulk_modulus(P, s) == s["beta_e"]  # bitwise: 0 * finite added
    assert model.friction(s) == s["B_m"]
    assert model.viscosity_factor(s) == 1.0
    pp = Config().plant
    assert float(oilmod.plant_bulk_modulus(pp, 3e6)) == pp.beta_e
    # the compressed-oil energy of a constant modulus is (P - P_ref)^2 / (2 beta_e)
    h = oilmod.compression_energy_density(pp, 4.5e6 + 2e6, 4.5e6)
    assert h == pytest.approx(2e6 ** 2 / (2 * pp.beta_e), rel=1e-13)


@pytest.mark.parametrize("depth, direction, force, x1", [(6000.0, "extend", 150.0, 0.15),
                                                        (0.0, "extend", 200.0, 0.25),
                                                        (11000.0, "retract", -80.0, 0.05)])
def test_symbolic_linearization_with_pressure_dependent_beta(depth, direction, force, x1):
    # the symbolic Jacobian (beta_e of each chamber a function of its pressure) against
    # control.linearize of the plant block, as tests/test_linear.py does for the paper preset
    cfg = dmod.config_at_depth(Config(), depth)
    lm = linear.linearize(cfg, x1, direction, "full", force)
    assert lm.op.valve_rule == "agrees"
    sym = lm.ss(scaled=True)
    num = linear_checks.numeric_linearization(cfg, x1, direction, force)
    # control.linearize takes a forward difference of 1 Pa (1e-6 MPa); at the surface the
    # free air makes beta_e(P) vary on the scale of P = 0.1 MPa itself, so its truncation
    # error there is ~1 Pa / 0.1 MPa = 1e-5: 1e-4 at the surface, 1e-6 below (the central
    # difference below checks the surface to 1e-7)
    rtol = 1e-4 if depth == 0.0 else 1e-6
    for name, a, b in (("A", sym.A, num.A), ("B", sym.B, num.B), ("C", sym.C, num.C),
                       ("D", sym.D, num.D)):
        atol = 1e-9 * np.max(np.abs(a), axis=1, keepdims=True)
        bad = np.abs(a - b) > rtol * np.abs(a) + atol
        assert not bad.any(), f"{name}: symbolic {a[bad]} vs numeric {b[bad]}"
    fn = generated.compiled()
    pv = variables.param_vector(cfg.plant)
    rod = 1.0 if lm.op.rod_side else 0.0
    for j, h in ((2, 10.0), (3, 10.0)):  # central differences in P1, P2 [Pa]
        xp, xm = lm.op.state.copy(), lm.op.state.copy()
        xp[j] += h
        xm[j] -= h
        col = (np.array(fn.plant_rhs_mode(xp, lm.op.inputs, pv, rod))
               - np.array(fn.plant_rhs_mode(xm, lm.op.inputs, pv, rod))) / (2 * h)
        assert col[2:4] == pytest.approx(lm.A[2:4, j], rel=1e-7)
    # the pressure dependence is in it: dP1'/dP1 has the term V1' dbeta/dP ... ; the head-side
    # coupling A[2, 1] = -beta(P1) A_1 / V_1 uses the chamber's own modulus
    pp = cfg.plant
    b1 = float(oilmod.plant_bulk_modulus(pp, lm.op.state[2]))
    assert lm.A[2, 1] == pytest.approx(-b1 * pp.A_1 / pp.V1(x1), rel=1e-12)
    assert abs(b1 / pp.beta_e - 1.0) > 0.05  # not Table 1's constant


def test_the_oil_is_anchored_to_table_1_at_the_design_point():
    # Table 1's P_s0 = 4.5 MPa absolute is the sea at 436.4 m, 9.33 C (TEOS-10, the default
    # profile); there the circuit's modulus is Table 1's 0.70 GPa (within 1 %)
    d = dmod.design_point()
    assert d.pressure_abs_Pa == 4.5e6
    assert envmod.sea_pressure(EnvironmentParams(), d.depth_m) == pytest.approx(4.5e6, rel=1e-9)
    assert d.depth_m == pytest.approx(436.41, abs=0.05)
    assert d.temperature_K - 273.15 == pytest.approx(9.33, abs=0.01)
    assert d.anchor.beta_Pa == pytest.approx(7e8, rel=1e-12)
    assert d.anchor.beta_fluid_Pa == pytest.approx(1.892e9, rel=1e-3)  # the oil, 0.1 % air
    assert d.anchor.beta_mech_Pa == pytest.approx(1.111e9, rel=1e-3)   # the walls in series
    cfg = dmod.config_at_depth(Config(), d.depth_m, design=d)
    pp = cfg.plant
    for P in (pp.P_s0, pp.P_s0 + pp.dp_c0, pp.P_s0 + 2e5):  # the chambers' range in a run
        assert float(oilmod.plant_bulk_modulus(pp, P)) == pytest.approx(7e8, rel=0.01)
    assert pp.mu_ratio == pytest.approx(1.0, rel=1e-12)     # Table 1's viscous terms hold
    # the alternative anchor, free air, needs 15 % of it
    air = oil_anchor.anchor_oil(OilParams(anchor="air"), 7e8, 4.5e6, d.temperature_K)
    assert air.beta_Pa == pytest.approx(7e8, rel=1e-9) and 0.15 < air.air_fraction < 0.16
    # an oil already softer than the target cannot be anchored by walls: a one-line error
    soft = OilParams(air_fraction=0.2)
    with pytest.raises(ParameterError, match=r"oil\.anchor = 'compliance': cannot reproduce "
                                             r"plant\.beta_e = 7e\+08 Pa"):
        dmod.design_point(oil=soft)


def test_config_at_depth_under_both_policies():
    env = EnvironmentParams()
    fixed = dmod.config_at_depth(Config(), 6000.0, policy="fixed")
    sched = dmod.config_at_depth(Config(), 6000.0, policy="scheduled")
    pp, cm = fixed.plant, fixed.controller_model
    assert pp == sched.plant
    assert pp.P_s0 == envmod.sea_pressure(env, 6000.0)
    assert pp.oil_model == 1.0 and cm.oil_model == 0.0
    assert pp.spring_sign == -1.0 and 3.8e4 < pp.dp_c0 < 4.0e4  # the overpressure after the dive
    # fixed: Table 1's model; scheduled: 0.95 of the circuit's modulus and friction there
    assert cm.beta_e == pytest.approx(0.95 * 7e8) and cm.B_m == pytest.approx(0.95 * 2000.0)
    beta = float(oilmod.plant_bulk_modulus(pp, pp.P_s0 + pp.dp_c0))
    assert sched.controller_model.beta_e == pytest.approx(0.95 * beta, rel=1e-12)
    assert sched.controller_model.B_m == pytest.approx(
        0.95 * 2000.0 * (1 + 0.5 * (pp.mu_ratio - 1)), rel=1e-12)
    assert cm.P_s0 == pp.P_s0  # the controllers read pressures against the ambient
    # 1.59 C and 61 MPa against the design point's 9.33 C and 4.5 MPa: 5.5 times as viscous
    assert 5.0 < pp.mu_ratio < 6.0
    assert pp.K_oil == pytest.approx(float(oilmod.K0(OilParams(), 1.59 + 273.15)))
    with pytest.raises(ParameterError, match=r"policy scheduld: expected fixed or scheduled"):
        dmod.config_at_depth(Config(), 6000.0, policy="scheduld")


def test_sea_pressure_alone_changes_nothing():
    # the paper's model at 11,000 m of sea pressure, property models off: the same run
    cfg = Config()
    deep = cfg.with_overrides({"plant": {"P_s0": float(envmod.sea_pressure(
        EnvironmentParams(), 11000.0))}})
    a = engine.simulate(cfg, "C1-high", duration=3.0).metrics()
    b = engine.simulate(deep, "C1-high", duration=3.0).metrics()
    for k in ("e_max_m", "e_1_m_s"):
        assert b[k] == pytest.approx(a[k], rel=1e-5), k


def test_near_constant_oil_model_reproduces_the_paper_run():
    # oil model on with no air and a modulus that hardly varies: the paper's run (0.1 %)
    cfg = Config()
    flat = cfg.with_overrides({"plant": {"oil_model": 1.0, "X_air": 0.0, "K_oil": 7e8,
                                         "m_K": 1.0}})
    a = engine.simulate(cfg, "C2", duration=6.0).metrics()
    b = engine.simulate(flat, "C2", duration=6.0).metrics()
    assert b["e_max_m"] == pytest.approx(a["e_max_m"], rel=1e-3)


def test_energy_balance_closes_at_depth():
    cfg = dmod.config_at_depth(Config(), 1000.0)
    run = engine.simulate(cfg, "C2", duration=8.0, w_max=628.3)
    en = run_energy(run)
    assert abs(en.balance.relative_residual) < 0.01
    assert abs(en.balance.relative_residual_hydraulic) < 1e-3
    # friction and leakage are the scaled ones: friction B_m (1 - f + f mu) x2^2
    assert en.balance.terms["viscous_friction"] > 0


# ----------------------------------------------------------------------------- the study


@pytest.fixture(scope="module")
def study():
    return dmod.depth_study(depths=[0.0, 3000.0, 11000.0], controllers=["C2"], duration=4.0,
                            progress=False, boundary=False, with_variants=False)


def test_depth_study_rows(study):
    rows = {r["depth_m"]: r for r in study.depth_rows}
    z_star = study.design.depth_m
    assert sorted(rows) == [0.0, z_star, 3000.0, 11000.0] and rows[z_star]["design_point"]
    # the circuit stiffens with depth (free air squeezed out, Hayward's modulus rising, the
    # walls' compliance the same) and the hydraulic mode with it; the cold oil's viscosity
    # rises against the design point's
    assert rows[0.0]["beta_rest_Pa"] < 2e8 < rows[3000.0]["beta_rest_Pa"] \
        < rows[11000.0]["beta_rest_Pa"] < 9e8
    assert rows[z_star]["beta_rest_Pa"] == pytest.approx(7e8, rel=0.01)
    assert rows[z_star]["beta_ratio_fixed"] == pytest.approx(1 / 0.95, rel=0.01)
    assert rows[0.0]["wn_rad_s"] < rows[3000.0]["wn_rad_s"] < rows[11000.0]["wn_rad_s"]
    assert rows[11000.0]["mu_ratio"] > 10 and rows[0.0]["mu_ratio"] < 1.0
    assert all(r["verdict"] == "holds" for r in rows.values())
    for pol in dmod.POLICIES:
        r = study.run("C2", 0.0, pol)
        assert r["status"] == "stable" and r["energy_J"] > 0 and r["torque_rms_Nm"] > 0
        assert abs(r["balance_relative_residual"]) < 0.01
        assert r["pressures"]["sea_pressure_Pa"] == rows[0.0]["pressure_abs_Pa"]
    s = dmod.summary(study)
    assert s["policies"]["scheduled"]["C2"]["all_stable"]
    assert s["compensator"]["11000"]["verdict"] == "holds"
    json.dumps(study.to_dict())  # JSON-able
    json.dumps(s)


def test_the_design_depth_row_is_the_paper_presets_table_2():
    # the continuity between the two studies: C1-high and C2 at the paper's own depth
    # reproduce the paper preset's Table 2 cells within 2 % (measured: 0.41 % at most)
    d = dmod.design_point()
    for c in ("C1-high", "C2"):
        ref = engine.simulate(Config(), c).metrics()
        for pol in dmod.POLICIES:
            r = dmod.run_row(Config(), c, d.depth_m, EnvironmentParams(), OilParams(),
                             policy=pol, design=d)
            assert r["status"] == "stable", (c, pol)
            for key in ("e_max_m", "e_1_mm_s", "e_s_m"):
                assert r[key] == pytest.approx(ref[key], rel=0.02), (c, pol, key)


def test_the_plant_and_the_budget_read_x_c_alike():
    # one sign for x_c (expelling oil): over the extension the plant's compensator gives the
    # rod volume the budget counts, and its pressure is the budget's overpressure at the
    # same displacement from the surface fill
    from eha_analysis.analysis import compensator as compmod
    from eha_analysis.core.variables import AUX_NAMES

    params = compmod.CompensatorParams()
    cfg = dmod.config_at_depth(Config(), 1000.0, policy="scheduled", params=params)
    pp = cfg.plant
    run = engine.simulate(cfg, "C2", duration=13.5)
    k = int(round(13.0 / cfg.simulation.dt))  # the extension ends at 13 s
    xc, x1 = run.signals["xc"], run.signals["x1"]
    rod = (pp.A_1 - pp.A_2) * (x1[k] - x1[0]) / pp.A_e
    assert xc[k] - xc[0] > 0
    assert xc[k] - xc[0] == pytest.approx(rod, rel=0.03)  # leakage and compression aside
    row = compmod.compensator_budget(pp, OilParams(), EnvironmentParams(), [1000.0],
                                     params).rows[0]
    fn = generated.compiled()
    aux = dict(zip(AUX_NAMES, fn.plant_aux(run.states[:, k], np.zeros(4),
                                           variables.param_vector(pp))))
    budget = float(compmod.overpressure(Config().plant, params, row.xc_dive_m + xc[k]))
    assert aux["Pc"] - pp.P_s0 == pytest.approx(budget, rel=1e-9)
    assert aux["Pc"] - pp.P_s0 < pp.dp_c0  # drawing oil relaxed the spring


def test_a_limit_cycle_gives_no_motor_figures_and_names_its_cure():
    # C1-high at the surface: the air-softened circuit (0.15 GPa) is too soft for its gains
    # even with the model scheduled; Table 1's stiffness makes it stable (measured). In 10 s
    # the motor sits at its torque limit (1.6 % of the samples, 3.9-5.1 s) and the ripple
    # (7.2 rad/s) stays just below its threshold: saturated, not yet a limit cycle (over
    # 30 s it is one: 60 speed reversals per second)
    r = dmod.run_row(Config(), "C1-high", 0.0, EnvironmentParams(), OilParams(),
                     duration=10.0, policy="scheduled")
    assert r["status"] == "saturated"
    assert r["run_class"]["reversal_rate_hz"] < 5.0 and r["run_class"]["hf_rms_rad_s"] < 8.0
    assert r["run_class"]["torque_limit_share"] > 0.01
    assert all(r[k] is None for k in dmod.MOTOR_KEYS)
    assert r["run_class"]["reasons"]
    cures = {d["change"]: d["class"] for d in r["diagnosis"]}
    assert cures["a constant 0.70 GPa oil (Table 1's) with a matched model"] == "stable"
    assert "a constant 0.70 GPa oil" in r["cause"]


def test_fixed_policy_boundary_maps_to_depths():
    # the fixed model meets 0.23 (surface) to 1.25 (11,000 m); C1-high's runs work between
    # 0.42 and 1.53 (measured), so the surface layer is beyond its lower limit
    from eha_analysis.analysis import compensator as compmod

    b = beta_ratio.beta_boundary(Config(), "C1-high", duration=None, linear=False).to_dict()
    z = dmod.fixed_ratio_depths(Config(), EnvironmentParams(), OilParams(), dmod.design_point(),
                                compmod.CompensatorParams(), b)
    assert z["ratio_range"][0] == pytest.approx(0.230, abs=0.005)
    assert z["ratio_range"][1] == pytest.approx(1.246, abs=0.005)
    assert len(z["sim_lower"]) == 1 and 0.0 < z["sim_lower"][0] < 50.0
    assert z["sim_upper"] == []


# ----------------------------------------------------------------------------- the command


def test_cli_depth_json_and_files(run_cli, tmp_path):
    code, out, err = run_cli("depth", "--depths", "0,6000", "--controllers", "C2",
                             "--duration", "2", "--workers", "2", "--json", "--out", tmp_path)
    assert code == 0, err
    doc = json.loads(out)
    z_star = doc["design_point"]["depth_m"]
    assert doc["depths_m"] == [0.0, z_star, 6000.0] and doc["controllers"] == ["C2"]
    assert {(r["policy"], r["depth_m"]) for r in doc["runs"]} == {
        (p, z) for p in ("fixed", "scheduled") for z in (0.0, z_star, 6000.0)}
    assert doc["summary"]["compensator"]["6000"]["verdict"] == "holds"
    assert doc["design_point"]["pressure_reading"] == "absolute"
    assert doc["beta_ratio_boundaries"]["C2"]["sim_upper"][0] == pytest.approx(3.8, rel=0.05)
    assert [v["variant"] for v in doc["variants"]] == ["air", "more air", "orifice valve"]
    for name in ("depth.json", "depth_study.svg", "depth_beta_boundary.svg"):
        assert (tmp_path / name).is_file(), name


def test_cli_depth_temperature_profile(run_cli, tmp_path):
    f = tmp_path / "ctd.csv"
    f.write_text("depth_m,temperature_C\n0,10\n# a comment\n5000,4\n")
    code, out, err = run_cli("depth", "--depths", "0,2500", "--controllers", "C2",
                             "--duration", "1", "--workers", "1", "--json", "--no-variants",
                             "--no-boundary",
                             "--temperature-profile", f)
    assert code == 0, err
    rows = {r["depth_m"]: r for r in json.loads(out)["depth_rows"]}
    assert rows[2500.0]["water_temperature_C"] == pytest.approx(7.0)


@pytest.mark.parametrize("argv, needle", [
    (("--depths=-1,1000",), "--depths: depth -1 m must be in [0, 11000] m"),
    (("--depths", "0,11500"), "--depths: depth 11500 m must be in [0, 11000] m"),
    (("--depths", "0,abc"), "--depths"),
    (("--air-fraction", "0.3"), "oil.air_fraction = 0.3"),
    (("--air-fraction=-0.01",), "oil.air_fraction = -0.01"),
    (("--controllers", "C9"), "--controllers: 'C9'"),
    (("--policy", "surface"), "--policy surface: expected fixed or scheduled"),
])
def test_cli_depth_bad_input(run_cli, argv, needle):
    code, out, err = run_cli("depth", "--workers", "1", *argv)
    assert code == 2
    assert needle in err and len(err.strip().splitlines()) == 1, err


def test_cli_depth_bad_profile_and_oil_key(run_cli, tmp_path):
    f = tmp_path / "ctd.csv"
    f.write_text("0,10\n3000,4\n2000,5\n")
    code, out, err = run_cli("depth", "--temperature-profile", f)
    assert code == 2 and "strictly increasing (2000 m follows 3000 m)" in err
    assert len(err.strip().splitlines()) == 1
    p = tmp_path / "p.toml"
    p.write_text("[oil]\nnu_41 = 3.2e-5\n")
    code, out, err = run_cli("depth", "--params", p)
    assert code == 2 and "oil.nu_41: unknown key; did you mean 'nu_40'?" in err, err
    assert len(err.strip().splitlines()) == 1
    # the compensator's fill never exceeds A_e x travel; a spring that would pull is named
    for table, needle in (("fill_fraction = 1.2", "compensator.fill_fraction = 1.2: must be a "
                                                   "number in (0, 1]"),
                          ("travel = -0.1", "compensator.travel = -0.1: must be a number > 0"),
                          ("dp_fill = 5000.0", "compensator.dp_fill = 5000.0: must be >= ")):
        p.write_text(f"[compensator]\n{table}\n")
        code, out, err = run_cli("depth", "--params", p)
        assert code == 2 and needle in err and len(err.strip().splitlines()) == 1, err


# ----------------------------------------------------------------------------- beside Table 2


def test_energy_columns_beside_table2():
    from eha_analysis.analysis.table2 import energy_columns
    from eha_analysis.report.blocks import Table
    from eha_analysis.report.sections.table2 import _energy_blocks

    run = engine.simulate(Config(), "C1-high")
    e = energy_columns(run)
    # the paper preset's C1-high run: 159.70 J per cycle (tests/test_energy.py's balance)
    assert e["energy_J"] == pytest.approx(159.70, rel=1e-4)
    assert e["motor_verdict"] == "within ratings" and e["torque_rms_Nm"] < e["T_cont_Nm"]
    assert abs(e["relative_residual"]) < 1e-6
    (table,) = _energy_blocks([{"controller": "C1-high", "energy": e}], "", "paper preset",
                              "depends on the pump displacement.")
    assert isinstance(table, Table) and table.rows[0][1] == e["energy_J"]
    # the columns that scale with the unknown pump displacement are marked, with why
    marked = [c.name for c in table.columns if c.name.endswith("†")]
    assert "peak el. power †" in marked and "energy per cycle" not in marked
    assert table.caption.endswith("†: depends on the pump displacement.")
    assert _energy_blocks([{"controller": "C1-high"}], "", "x", "") == []


def test_report_depth_section_quick(tmp_path):
    from eha_analysis.report.blocks import Figure, Items, Table, Text
    from eha_analysis.report.context import Context
    from eha_analysis.report.sections import depth as section

    ctx = Context(Config(), tmp_path, quick=True, progress=False)
    blocks = section.build_depth(ctx)
    tables = {b.id: b for b in blocks if isinstance(b, Table)}
    # the study's assumptions are rows of the report's one table of deviations and assumptions
    assert set(tables) == {"depth_plant", "depth_runs"}
    z_star = dmod.design_point().depth_m
    assert [r[0] for r in tables["depth_plant"].rows] == sorted(section.QUICK_DEPTHS + (z_star,))
    assert {r[1] for r in tables["depth_runs"].rows} == set(section.QUICK_CONTROLLERS)
    assert {r[0] for r in tables["depth_runs"].rows} == set(dmod.POLICIES)
    depth_col = tables["depth_plant"].columns[0]
    from eha_analysis.report.blocks import column_unit
    assert column_unit(depth_col) == "m"  # depths in metres, not read as positions in mm
    # the terms first (policies, run classes), then the conclusions
    assert isinstance(blocks[0], Text) and "**fixed** keeps Table 1's model" in blocks[0].text
    assert isinstance(blocks[1], Items)
    items = " ".join(blocks[1].items)
    assert "**Design point.**" in items and "**Compensator.**" in items
    assert "Continuity with Table 2." in items and "**Sea water at the rod seal.**" in items
    figs = [b for b in blocks if isinstance(b, Figure)]
    assert len(figs) == 2 and all((ctx.results / f"{f.stem}.svg").is_file() for f in figs)
    assert (ctx.results / "depth_study.json").is_file()


def test_cli_depth_takes_a_user_controller(run_cli):
    # the README's LQR example beside C2; measured e_max 4.68e-6 m (0 m) and
    # 6.90e-6 m (6000 m) in runs of 3 s, C2 6.71e-4 m and 1.59e-3 m
    spec = str(Path(__file__).resolve().parents[1] / "examples" / "lqr_controller.py") + ":LQR"
    code, out, err = run_cli("depth", "--depths", "0,6000", "--controllers", f"C2,{spec}",
                             "--duration", "3", "--workers", "1", "--json", "--no-variants",
                             "--no-boundary")
    assert code == 0, err
    runs = {(r["controller"], r["policy"], r["depth_m"]): r for r in json.loads(out)["runs"]}
    lqr = [r for (c, _, _), r in runs.items() if c.endswith(":LQR")]
    assert len(lqr) == 6 and all(r["status"] == "stable" for r in lqr)  # 3 depths x 2
    for r in lqr:  # the LQR tracks better than C2 at both depths
        assert r["e_max_m"] < 0.1 * runs[("C2", r["policy"], r["depth_m"])]["e_max_m"]


def test_cli_depth_broken_user_controller_is_one_line(run_cli):
    code, _, err = run_cli("depth", "--controllers", "no_such_module_xyz:Nope")
    assert code == 2 and err.count("\n") == 1 and "no_such_module_xyz" in err


def test_cli_depth_estimates_its_work_before_the_runs(run_cli, tmp_path):
    path = tmp_path / "fine.toml"
    path.write_text("[simulation]\ndt = 1e-7\n", encoding="utf-8")
    # 2 policies x 2 controllers x 6 depths (the design depth added) + 2 x 40 boundary runs
    # + 12 variant runs per policy and controller
    code, out, err = run_cli("depth", "--params", path)
    assert code == 2 and out == "" and err.count("\n") == 1, err
    assert err.startswith("error: depth: 152 runs of 3e+08 samples") and "--yes-large" in err


def test_motor_limits_act_in_the_depth_runs():
    # C1-high at the surface with Table 1's model chatters: with the motor's speed and torque
    # limits in the loop its speed sits at the torque limit in most samples (measured 81 %);
    # without them it is never at one, and the limit cycle has no motor figures either way
    args = (Config(), "C1-high", 0.0, EnvironmentParams(), OilParams())
    lim = dmod.run_row(*args, duration=3.0, speed_limit=True, policy="fixed", diagnose=False)
    free = dmod.run_row(*args, duration=3.0, speed_limit=False, policy="fixed", diagnose=False)
    assert lim["status"] == "limit cycle" and lim["run_class"]["torque_limit_share"] > 0.3
    assert free["run_class"]["torque_limit_share"] == 0.0
    assert lim["energy_J"] is None and lim["torque_rms_Nm"] is None
    # a stable run at depth keeps its peak torque within the sampled limit's tolerance
    ok = dmod.run_row(Config(), "C1-high", 6000.0, EnvironmentParams(), OilParams())
    assert ok["status"] == "stable"
    assert ok["torque_peak_Nm"] <= 9.55 * 1.02 and ok["motor_verdict"] == "within ratings"


def test_paper_equations_do_not_evaluate_the_oil_model():
    # the generated right-hand sides dispatch on oil_model: the paper's variant holds no oil
    # term (K_oil, X_air, mu_ratio), so the presets' runs do not pay for the models (they
    # doubled the loop's time: 46 ms against 26 ms per 30 s run, measured)
    import inspect

    fn = generated.compiled()
    for name in ("plant_rhs", "plant_rhs_mode", "plant_aux", "plant_out"):
        def body(f):  # without the argument bindings (every parameter is named: K_oil = p[22])
            return "\n".join(ln for ln in inspect.getsource(f.py_func).splitlines()
                             if not re.fullmatch(r"\s+\w+ = [xup]\[\d+\]", ln))

        paper, full = body(getattr(fn, f"_{name}_paper")), body(getattr(fn, f"_{name}_oil"))
        assert "K_oil" not in paper and "X_air" not in paper and "mu_ratio" not in paper
        assert "K_oil" in full
    cfg = dmod.config_at_depth(Config(), 3000.0)
    pm = PlantModel.from_config(cfg)
    x = np.array([0.1, 0.01, pm.pvec[variables.PARAM_NAMES.index("P_s0")] + 2e6,
                  pm.pvec[variables.PARAM_NAMES.index("P_s0")] + 1e5, 0.0])
    u = np.array([50.0, 0.0, 0.0, 0.0])
    assert fn.plant_rhs(x, u, pm.pvec) == fn._plant_rhs_oil(x, u, pm.pvec)
    paper = PlantModel.from_config(Config()).pvec
    assert fn.plant_rhs(x, u, paper) == fn._plant_rhs_paper(x, u, paper)
    assert fn._plant_rhs_oil(x, u, paper) == fn._plant_rhs_paper(x, u, paper)  # bitwise


def test_the_report_reads_only_stable_runs_as_results():
    # a limit cycle's pressures describe the chattering: never quoted as an air-release
    # finding; a run set off by the shock says so; a run refused before it started is no
    # evidence of instability (said apart from the limit cycles)
    from types import SimpleNamespace

    from eha_analysis.core.params import ShockParams
    from eha_analysis.report.sections import depth as sec

    def row(status, lowest, window=None):
        return {"status": status, "controller": "C1-high", "policy": "fixed", "depth_m": 0.0,
                "pressures": {"lowest_Pa": lowest},
                "run_class": {"limit_window_s": window, "reasons": ["x"]}}

    st = SimpleNamespace(oil=SimpleNamespace(P_air_release=101325.0),
                         run_rows=[row("limit cycle", 94750.0), row("stable", 120000.0)])
    text = sec._air_release_text(st)
    assert "94.75" not in text and "No stable run" in text and "1 runs that are not" in text
    st.run_rows.append(row("stable", 95000.0))
    assert "95.00 kPa absolute" in sec._air_release_text(st)
    shock = ShockParams()
    assert "set off by the 20.0 s shock" in sec._shock_set_off(row("limit cycle", 0, [20.69, 26.4]),
                                                               shock)
    assert sec._shock_set_off(row("limit cycle", 0, [0.169, 22.4]), shock) == ""
    v = {"depths_m": [0.0, 11000.0], "beta_ratio_fixed": [0.5, 1.2],
         "runs": [{"controller": "C2", "policy": "scheduled", "depth_m": 0.0, "status": "not run",
                   "below_sea_Pa": None},
                  {"controller": "C2", "policy": "fixed", "depth_m": 0.0, "status": "stable",
                   "below_sea_Pa": 100.0}]}
    text = dmod.variant_summary(v)
    assert "every run that ran stable" in text and "not run" in text and "not stable" not in text
