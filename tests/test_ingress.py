"""Sea-water ingress and air release: the chambers' lowest pressures against a hand computation."""

import numpy as np
import pytest

import eha_analysis as eha
from eha_analysis.analysis import depth as dmod
from eha_analysis.analysis.ingress import chamber_pressures
from eha_analysis.core import generated
from eha_analysis.core.params import Config
from eha_analysis.core.variables import AUX_NAMES, param_vector


def test_lowest_chamber_pressure_by_hand():
    run = eha.simulate(eha.load(), "C1-high")
    chk = chamber_pressures(run)
    P2 = run.signals["P2"]
    k = int(np.argmin(P2))
    # by hand: the rod side's lowest pressure and when, against the sea's 4.5 MPa
    assert chk.chambers["P2"]["min_Pa"] == P2[k] == P2.min()
    assert chk.chambers["P2"]["t_min_s"] == run.time[k]
    assert chk.chambers["P2"]["below_sea_Pa"] == 4.5e6 - P2[k]
    # why: the valve feeds the rod side while extending, and its laminar drop Q_c / G_v
    # pulls the chamber below the compensator; at the minimum P_2 = P_c - Q_c / G_v
    pp = run.config.plant
    fn = generated.compiled()
    x = run.states[:, k]
    u = np.array([run.signals["w"][k], 0.0, 0.0, 0.0])
    aux = dict(zip(AUX_NAMES, fn.plant_aux(x, u, param_vector(pp))))
    assert aux["s"] == 1.0  # tied to the rod side
    assert P2[k] == pytest.approx(aux["Pc"] - aux["Qc"] / pp.G_v, rel=1e-12)
    # measured on the paper preset: 43.7 kPa below the sea at t = 6.96 s (peak extension
    # speed), the compensator 0.5 kPa below it
    assert chk.chambers["P2"]["below_sea_Pa"] == pytest.approx(43.7e3, rel=0.01)
    assert chk.ingress == "ingress risk" and chk.air == "no air release"
    # a seal rated for 50 kPa of reverse pressure holds it
    assert chamber_pressures(run, seal_margin=5e4).ingress == "sealed"


def test_at_the_surface_the_chambers_fall_below_the_air_release_pressure():
    # C2 at 0 m stays above the sea (the compensator's 40 kPa) ...
    cfg = dmod.config_at_depth(Config(), 0.0, policy="scheduled")
    chk = chamber_pressures(eha.simulate(cfg, "C2", duration=10.0))
    assert chk.ingress == "sealed" and chk.worst_below_sea_Pa < 0
    assert chk.air == "no air release" and chk.lowest_Pa > 101325.0
    # ... and a release pressure above its lowest chamber is flagged
    assert chamber_pressures(eha.simulate(cfg, "C2", duration=10.0),
                             air_release=2e5).air == "air release"
