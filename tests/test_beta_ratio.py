"""The beta-ratio boundary: linearized sampled loop against the simulated runs."""

import math
import warnings

import pytest

import eha_analysis as eha
from eha_analysis.analysis import beta_ratio as br
from eha_analysis.analysis.margins import loop_analysis


def test_ratio_config_holds_the_controller_model():
    cfg = eha.load()
    for r in (0.2, 1.0, 3.0):
        c = br.ratio_config(cfg, r)
        assert c.controller_model.beta_e == pytest.approx(cfg.controller_model.beta_e,
                                                          rel=1e-15)
        assert c.plant.beta_e / c.controller_model.beta_e == pytest.approx(r, rel=1e-15)
        assert c.plant.oil_model == 0.0


@pytest.mark.parametrize("controller, ratio", [("C1-high", 1.053), ("C2", 0.5), ("C4", 1.3)])
def test_gain_margin_from_poles_is_python_controls(controller, ratio):
    # the eigenvalue bisection against control.stability_margins on the frequency response
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        lp = loop_analysis(br.ratio_config(eha.load(), ratio), controller, 0.15)
    assert br.gain_margin(lp.L, lp.dt) == pytest.approx(lp.gain_margin_upper, rel=2e-3)


def test_boundaries_linear_and_simulated():
    # measured: C1-high's runs are stable for 0.423-1.53, its linearized loop for 0.352-1.53;
    # C2's for any ratio below 3.79 (down to the grid's 0.1), linear and simulated alike
    c1 = br.beta_boundary(eha.load(), "C1-high")
    assert c1.sim_lower[1] < c1.sim_lower[0] and 0.40 < c1.sim_lower[0] < 0.45
    assert 1.45 < c1.sim_upper[0] < 1.6 and c1.sim_upper[1] / c1.sim_upper[0] < 1.011
    assert 0.33 < c1.linear_lower[0] < 0.37
    assert c1.linear_upper[0] == pytest.approx(c1.sim_upper[0], rel=0.03)
    # the gain margin of the least stable position falls towards 1 as the plant stiffens
    # past the model, and the curve agrees with the linear boundary (1.53)
    gm = {p["ratio"]: p["gain_margin"] for p in c1.curve}
    assert gm[1.0] > gm[1.3] > 1.0 and gm[1.6] is None and gm[2.0] is None
    assert {p["ratio"]: p["stable"] for p in c1.curve}[1.3]
    # with a model that follows the plant, C1-high's gains still need 0.375 GPa (measured)
    assert 0.3e9 < c1.matched_softest[0] < 0.45e9
    assert c1.matched_softest[1] < c1.matched_softest[0]
    c2 = br.beta_boundary(eha.load(), "C2")
    assert c2.matched_softest is None  # stable down to 0.05 GPa
    assert c2.sim_lower is None and c2.linear_lower is None
    assert 3.6 < c2.sim_upper[0] < 4.0
    assert c2.linear_upper[0] == pytest.approx(c2.sim_upper[0], rel=0.05)
    text = br.boundary_text(c1.to_dict())
    assert text.startswith("C1-high: its runs stop being stable below 0.42")
    assert "its linearized loop (at x1 = 0.05/0.15/0.25 m) is unstable below 0.349" in text


def test_c5_is_simulated_only():
    b = br.beta_boundary(eha.load(), "C5", duration=3.0)
    assert not b.linearized and b.curve == [] and b.linear_upper is None
    assert "not linearized" in br.boundary_text(b.to_dict())
    assert math.isfinite(b.nominal_ratio)
