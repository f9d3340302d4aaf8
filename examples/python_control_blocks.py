"""The actuator's blocks in a python-control user's own loop: a PI controller from ct.tf.

Run it with ``python examples/python_control_blocks.py`` (about a minute, most of it
compiling the fast engine's loop for the new controller once). It

1. wires ``plant_system``, ``scenario_system`` and a PI controller ``ct.tf`` discretised
   at 1 ms with ``ct.interconnect`` and runs the paper scenario with
   ``ct.input_output_response``;
2. runs the same controller with ``simulate`` on both engines (the fast engine and the
   python-control path: bitwise the same run);
3. compares the two, and linearizes the plant at a rest point with ``ct.linearize``.

The hand-built loop holds the scenario's load and mismatch terms over each 1 ms sample
(they are signals of the loop), whereas ``simulate`` evaluates them at the integrator's
stage times and ends a sub-step at the onset and the load switch; the script prints the
difference this makes.
"""

import time
import warnings

import control as ct
import numpy as np

import eha_analysis as eha
from eha_analysis.simulation.pcontrol import operating_point, plant_system, scenario_system
from eha_analysis.simulation.plant import initial_state
from eha_analysis.simulation.run import simulate

cfg = eha.load()  # the paper preset
dt = cfg.simulation.dt  # 1 ms

# --- 1. the loop, wired by python-control ------------------------------------------------
plant = plant_system(cfg, dt=dt)  # sampled: RK4 sub-steps, inputs held over the sample
scenario = scenario_system(cfg)  # F, d1, d2 and the reference x1d, v1d, a1d, j1d
kp, ki = 2000.0, 2.0e4  # w = kp e + ki int(e) [rad/s per m, rad/s per m s]
pi = ct.sample_system(ct.tf([kp, ki], [1.0, 0.0], inputs="e", outputs="w"), dt, name="PI")
error = ct.summing_junction(inputs=["x1d", "-x1"], output="e", name="error")
loop = ct.interconnect([plant, scenario, pi, error], inputs=[],
                       outputs=["x1", "x1d", "w", "x3", "P1", "P2"], name="pi_loop", dt=dt,
                       check_unused=False)
print(f"loop: {loop.nstates} states {list(loop.state_labels)}")

n = int(round(cfg.simulation.duration / dt))
T = np.arange(n + 1) * dt
X0 = np.concatenate([initial_state(cfg), np.zeros(loop.nstates - 5)])  # at rest at x1d(0)
t0 = time.perf_counter()
resp = ct.input_output_response(loop, T, 0, X0, t_eval=T)
t_ct = time.perf_counter() - t0
z1_ct = resp.outputs[0] - resp.outputs[1]
print(f"ct.input_output_response: {n} samples in {t_ct:.1f} s; "
      f"||e||_max = {1e3 * np.abs(z1_ct).max():.4f} mm")

# --- 2. the same controller through simulate, on both engines ----------------------------
runs = {}
for engine in ("fast", "python-control"):
    simulate(cfg, pi, engine=engine, duration=0.01)  # compile once, outside the timing
    t0 = time.perf_counter()
    runs[engine] = simulate(cfg, pi, engine=engine)
    print(f"simulate(cfg, pi, engine={engine!r}): {time.perf_counter() - t0:.2f} s; "
          f"||e||_max = {1e3 * runs[engine].metrics()['e_max_m']:.4f} mm")
fast, ref = runs["fast"], runs["python-control"]
same = all(np.array_equal(fast.signals[k], ref.signals[k]) for k in ref.signals)
print(f"fast engine vs python-control path: bitwise equal in all {len(ref.signals)} "
      f"signals: {same}")

# --- 3. the hand-built loop against simulate ---------------------------------------------
dx1 = np.abs(resp.outputs[0] - fast.signals["x1"]).max()
dw = np.abs(resp.outputs[2] - fast.signals["w"]).max()
de = abs(np.abs(z1_ct).max() - fast.metrics()["e_max_m"])
print(f"ct loop (scenario held per sample) vs simulate: max |dx1| = {dx1:.3e} m, "
      f"max |dw| = {dw:.3e} rad/s, ||e||_max differs by {de:.3e} m "
      f"({de / fast.metrics()['e_max_m']:.1e} relative)")
data = fast.to_timeresponse()
print(f"run as ct.TimeResponseData: {len(data.output_labels)} outputs, "
      f"{len(data.state_labels)} states, inputs {list(data.input_labels)}")

# --- 4. linearization off and on the valve's switching surface ---------------------------
cont = plant_system(cfg)
lin = ct.linearize(cont, *operating_point(cfg, x1=0.15))
full = eha.linearize(cfg, 0.15, model_name="full")
a, b = np.sort_complex(lin.poles()), np.sort_complex(full.poles())
big = np.abs(b) > 1e-4
print("poles at x1 = 0.15 m [rad/s]:", np.array2string(a[big], precision=6))
print(f"vs eha.linearize(model_name='full'): max relative difference "
      f"{np.max(np.abs(a[big] - b[big]) / np.abs(b[big])):.2e} (poles above 1e-4 rad/s); the "
      f"slow leakage pair differs by {np.max(np.abs(a[~big] - b[~big])):.1e} rad/s")
with warnings.catch_warnings(record=True) as caught:
    warnings.simplefilter("always")
    ct.linearize(cont, [0.15, 0.0, cfg.plant.P_s0, cfg.plant.P_s0, 0.0], [0, 0, 0, 0])
print("at P1 = P2:", caught[0].category.__name__, "-", caught[0].message)
