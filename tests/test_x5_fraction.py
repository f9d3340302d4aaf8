"""The x5-compensation lead as a diagnostic: C1 with a fraction of x5-hat, fitted by calibrate
to both C1 rows of Table 2."""

import numpy as np
import pytest

from eha_analysis.analysis import x5_fraction as xf
from eha_analysis.core.params import Config
from eha_analysis.simulation import engine

#: The fit recorded on the paper preset (30 s runs, fast engine; measured when the diagnostic
#: was added): per side of f = 1 the fitted fraction, the cost and ours/paper of the fitted
#: cells; at the better side also ||e||_s (not fitted).
RECORDED = {
    "under": {"fraction": 0.9369128263031532, "cost": 0.11978699766055721,
              "ratios": {"C1-high.e_max": 1.6055438241913134, "C1-high.e_1": 0.9629252057486118,
                         "C1-low.e_max": 1.0978098703374555, "C1-low.e_1": 0.9299658266809051}},
    "over": {"fraction": 1.063644842919261, "cost": 0.09152877060050373,
             "ratios": {"C1-high.e_max": 1.5085919078028365, "C1-high.e_1": 0.9734142337304007,
                        "C1-low.e_max": 1.1027722939632538, "C1-low.e_1": 0.9410239627402192}},
    "e_s_ratio": {"C1-high": 0.42384782888836203, "C1-low": 0.33452415921350226},
}


def test_the_whole_fraction_is_c1_bitwise():
    cfg = Config()
    for name in ("C1-high", "C1-low"):
        a = engine.simulate(cfg, xf.SPEC, gains=xf.gains_for(name, 1.0), duration=3.0)
        b = engine.simulate(cfg, name, duration=3.0)
        np.testing.assert_array_equal(a.z1, b.z1)
        np.testing.assert_array_equal(a.signals["x5h"], b.signals["x5h"])


def test_a_fraction_below_one_leaves_x5_uncompensated():
    """With f < 1 the tracking error follows the uncompensated (1 - f) x5 (correlation
    near -1 between z1 and x5 where the error is smooth)."""
    cfg = Config()
    run = engine.simulate(cfg, xf.SPEC, gains=xf.gains_for("C1-low", 0.9), duration=12.0)
    ref = engine.simulate(cfg, "C1-low", duration=12.0)
    m = (run.time > 2.0) & (run.time < 12.0)
    dz = run.z1[m] - ref.z1[m]
    assert np.corrcoef(dz, run.signals["x5"][m])[0, 1] < -0.9
    assert np.max(np.abs(run.z1)) > 2 * np.max(np.abs(ref.z1))


def test_the_diagnostic_reproduces_its_recorded_fit():
    d = xf.diagnostic(Config())
    for side, rec in RECORDED.items():
        if side == "e_s_ratio":
            continue
        got = d["sides"][side]
        assert got["fraction"] == pytest.approx(rec["fraction"], rel=1e-6), side
        assert got["cost"] == pytest.approx(rec["cost"], rel=1e-5), side
        for cell, r in rec["ratios"].items():
            assert got["ratios"][cell] == pytest.approx(r, rel=1e-5), (side, cell)
        lo, hi = got["ci95"]
        assert lo < got["fraction"] < hi
    # the better side is kept, and the rows at it carry the unfitted ||e||_s
    assert d["side"] == "over" and d["fraction"] == d["sides"]["over"]["fraction"]
    for row, r in RECORDED["e_s_ratio"].items():
        assert d["ratio"][row]["e_s_m"] == pytest.approx(r, rel=1e-5)
    # either way C1-high's ||e||_max stays 1.5x the paper's: no row is explained
    assert d["ratio"]["C1-high"]["e_max_m"] > 1.25
    assert d["calibration"]["target"]["kind"] == "table2"
    assert [p["name"] for p in d["calibration"]["parameters"]] == ["controller.x5_fraction"]


def test_no_disk_cached_function_calls_a_generated_module():
    # numba's on-disk cache keys on the function's own file: a cached function that calls a
    # generated module's function (its name carries the model's digest) would call the module
    # of an earlier model after the model changed (ModuleNotFoundError); every such function
    # must be salted by the model (the engine's loops) or compiled without the disk cache
    import importlib
    import pkgutil

    import numba

    import eha_analysis
    from eha_analysis.infra import jit

    if not jit.enabled():
        pytest.skip("compilation is off")
    offenders, checked = [], 0
    for info in pkgutil.walk_packages(eha_analysis.__path__, "eha_analysis."):
        if ".export." in info.name or info.name.endswith("__main__") or \
                ".templates." in info.name:  # text for core.generated, not modules
            continue
        mod = importlib.import_module(info.name)
        for name, obj in vars(mod).items():
            if not isinstance(obj, numba.core.registry.CPUDispatcher) or \
                    obj.__module__ != mod.__name__:
                continue
            checked += 1
            if type(obj._cache).__name__ == "NullCache":
                continue
            glob = obj.py_func.__globals__
            for ref in obj.py_func.__code__.co_names:
                target = glob.get(ref)
                if getattr(target, "__module__", "").startswith("_eha_gen_"):
                    offenders.append(f"{info.name}.{name} calls {ref}")
    assert checked > 20
    assert offenders == []
