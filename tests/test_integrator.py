"""The plant's sample integrator (core/templates/integrator.py, core.kernels): valve switches, sliding, the load jump.

The valve's switch moves the compensator flow from one chamber to the other,
and the load jumps at t_switch. Fixed-step RK4 across either has an O(h)
error per event; the integrator locates them inside the sub-step instead, and
slides on P1 = P2 where both valve states push P1 - P2 back to zero. These
tests pin the resulting convergence (the previous integrator converged at
first order: C2's position error was 4.8e-5 m at 4 and 2.8e-5 m at 8 sub-steps
on the first test's trajectory).
"""

import numpy as np
import pytest

from eha_analysis.core import generated, variables
from eha_analysis.core.params import Config
from eha_analysis.simulation import engine
from eha_analysis.simulation.plant import PlantModel


def _open_loop(cfg, w, nsub, x0):
    """Plant alone, driven by the pump speeds w (one per sample), nsub sub-steps."""
    fn, pm, dt = generated.compiled(), PlantModel.from_config(cfg), cfg.simulation.dt
    xs = [np.asarray(x0, float)]
    for k in range(len(w) - 1):
        xs.append(fn.plant_step(xs[-1], float(w[k]), np.zeros(3), k * dt, dt, nsub, pm.pvec,
                                pm.svec))
    return np.array(xs)


#: The disturbances read literally, from t = 0 (scenario.onset.time = 0): before the move
#: the plant drifts towards zero load, where the valve switches and slides
LITERAL = {"scenario": {"onset": {"time": 0.0}}}


@pytest.fixture(scope="module")
def c2_start():
    """C2-plain's first 1.2 s, disturbances from t = 0: valve switches near 0.25 s and
    0.70 s, sliding from 26 to 83 ms."""
    cfg = Config().with_overrides(LITERAL)
    run = engine.simulate(cfg, "C2-plain", duration=1.2)
    x0 = [run.signals[k][0] for k in variables.STATE_NAMES]
    return cfg, run, run.signals["w"], x0


def test_fourth_order_through_valve_switches_and_sliding(c2_start):
    cfg, _, w, x0 = c2_start
    ref = _open_loop(cfg, w, 64, x0)[:, 0]
    err = {n: np.abs(_open_loop(cfg, w, n, x0)[:, 0] - ref).max() for n in (4, 8)}
    # measured 1.9e-8 m and 2.6e-9 m (7.3x per halving of h)
    assert err[4] < 1e-7
    assert err[8] < err[4] / 4


def test_sliding_holds_the_chamber_pressures_equal(c2_start):
    _, run, _, _ = c2_start
    dP = run.signals["P1"] - run.signals["P2"]
    # both valve states push P1 - P2 to zero here: the valve hovers (Filippov sliding);
    # a chattering valve left -4 to -25 Pa at the samples
    assert np.abs(dP[30:80]).max() < 1e-6
    assert np.abs(dP[100:200]).min() > 1e3  # and it leaves the surface again


def test_load_jump_between_samples_keeps_high_order():
    # the load is 200 N until t_switch = 0.5003 s (not a sample or sub-step boundary), then 0
    cfg = Config().with_overrides({"scenario": {"load": {"t_on": -10.0, "t_switch": 0.5003},
                                                **LITERAL["scenario"]}})
    x0 = engine.prepare(cfg, "C4").x0
    w = np.full(1000, 30.0)
    ref = _open_loop(cfg, w, 64, x0)[:, 1]
    err = {n: np.abs(_open_loop(cfg, w, n, x0)[:, 1] - ref).max() for n in (2, 4)}
    # measured 5.1e-7 and 2.3e-8 m/s; a sub-step across the jump would leave ~h/6 * 2 m/s^2
    assert err[2] < 5e-6
    assert err[4] < err[2] / 8


def test_input_table_reproduces_direct_evaluation_bitwise():
    # the engine's table of stage inputs, built for one amplitude, serves another one, and
    # a load jump inside a sample (0.0203 s) takes the direct path in both
    cfg = Config().with_overrides({"scenario": {"load": {"t_on": -10.0, "t_switch": 0.0203},
                                                **LITERAL["scenario"]}})
    fn, pm, dt = generated.compiled(), PlantModel.from_config(cfg), cfg.simulation.dt
    n, nsub = 60, 3
    tab = fn.plant_input_table(n, dt, nsub, pm.svec)
    sv = pm.svec.copy()
    sv[6] = 137.0  # another load amplitude: same table
    x, extra = engine.prepare(cfg, "C4").x0, np.array([1.0, -2.0, 3.0])
    for k in range(n):
        a = fn.plant_step(x, 40.0, extra, k * dt, dt, nsub, pm.pvec, sv)
        b = np.array(fn.plant_step_table(tuple(x), 40.0, extra, k * dt, dt, nsub, nsub, pm.pvec,
                                         sv, tab, k))
        # finer sub-steps in the stiff regime only (end stops, relief): not reached here
        c = fn.plant_sample(x, 40.0, extra, k * dt, dt, nsub, 4 * nsub, pm.pvec, sv)
        assert np.array_equal(a, b) and np.array_equal(a, c), k
        x = a


def test_kernels_module_runs_as_plain_python_like_the_compiled_code():
    # the integrator's template assembled with the printed equations runs as plain Python
    # (what a debugger steps through) like the compiled code; core.kernels gives the
    # compiled functions by name (the module is what it says it is)
    from eha_analysis.core import kernels

    fn, py = generated.compiled(), generated.compiled(jit=False)
    assert kernels.plant_step is fn.plant_step and "plant_truth_fine" in kernels.names()
    assert not hasattr(py.plant_step, "py_func")  # plain Python indeed
    cfg = Config().with_overrides(LITERAL)
    pm, dt = PlantModel.from_config(cfg), cfg.simulation.dt
    x = engine.prepare(cfg, "C4").x0
    for k, w in enumerate((0.0, 300.0, -250.0, 5.0)):  # valve switches along the way
        t = 0.2 + k * dt
        a = py.plant_step(x, w, np.zeros(3), t, dt, 4, pm.pvec, pm.svec)
        b = kernels.plant_step(x, w, np.zeros(3), t, dt, 4, pm.pvec, pm.svec)
        # same operations in Python and machine code: equal to round-off (1e-12 relative)
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-15)
        x = b
