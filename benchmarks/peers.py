"""The plant under one input on every engine a user might pick: time per run and error.

One task for every peer: the plant of the paper preset in open loop, with the scenario's load,
mismatch terms and shock off (an exported FMU's only inputs are then the pump speed), driven
by the pump-speed staircase w_k of the paper scenario's closed-loop C1-high run (held over
each 1 ms sample). The peers:

- the fast engine: its compiled loop with a controller that replays w_k (RK4, the preset's
  sub-steps per sample, valve switches located);
- the python-control path: the same controller in python-control's sampled-data loop;
- the exported FMU in FMPy: its CVode (variable step, the FMU's event indicators) and its
  fixed-step explicit Euler (FMPy's other model-exchange solver, one step per output
  interval: ``--euler-step``);
- scipy's ``solve_ivp`` (LSODA, Radau) on the plant's generated right-hand side
  (:meth:`PlantModel.rate`), restarted at every sample (w jumps there).

Each row: the CPU time of one run (the best of ``--repeat`` where a run is short), its ratio to
the fast engine's, and the largest error in position and chamber pressure against a fine
reference (the fast engine's integrator with ``--reference`` sub-steps per sample). One
process, one table; the machine is shared and noisy: read the ratios.

    .venv/bin/python benchmarks/peers.py [--duration 3] [--reference 160] [--euler-step 1e-5]
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import tempfile
import time
from pathlib import Path

import numpy as np

from eha_analysis.core.params import Config, D1Params, D2Params, LoadParams, ShockParams
from eha_analysis.core.variables import STATE_NAMES
from eha_analysis.infra.jit import njit
from eha_analysis.simulation import engine, user
from eha_analysis.simulation.plant import PlantModel
from eha_analysis.simulation.run import simulate


def quiet(cfg: Config) -> Config:
    """``cfg`` with the scenario's load, mismatch terms and shock off."""
    scn = dataclasses.replace(cfg.scenario, load=LoadParams(amplitude=0.0),
                              d1=D1Params(amplitude=0.0), d2=D2Params(offset=0.0, amplitude=0.0),
                              shock=ShockParams(enabled=False))
    return cfg.replace(scenario=scn)


@dataclasses.dataclass(frozen=True)
class ReplayGains:
    """No gains: the replay's input is the recorded staircase."""


@njit
def replay_step(state, meas, ref, est, params, dt):
    """w_k = params[k]; the state counts the samples."""
    k = int(state[0])
    if k >= params.shape[0]:
        k = params.shape[0] - 1
    new = np.empty(1)
    new[0] = state[0] + 1.0
    return new, params[k]


def replay_controller(w: np.ndarray) -> user.UserController:
    """A user controller that plays the staircase ``w`` [rad/s] back, sample by sample."""
    table = np.ascontiguousarray(w, float)
    return user.register(user.UserController(
        name="replay", gains=ReplayGains, step=replay_step,
        parameters=lambda cfg, g: table, n_states=1, state_names=("k",), state_units=("-",),
        description="plays a recorded pump-speed staircase back (open loop)"))


def states_of(run) -> np.ndarray:
    """(n, 5) plant states of a run."""
    return np.stack([run.signals[k] for k in STATE_NAMES], axis=1)


def cpu(fn, repeat=1):
    """(best CPU seconds of ``repeat`` calls, the last result)."""
    best, out = float("inf"), None
    for _ in range(repeat):
        t = time.process_time()
        out = fn()
        best = min(best, time.process_time() - t)
    return best, out


def fmu_runs(cfg, w, x0, dt, rtol, euler_step):
    """{name: (CPU s, (n, 5) states)} of the exported FMU in FMPy (CVode; Euler)."""
    import fmpy

    from eha_analysis.export.fmu import export_fmu
    from eha_analysis.export.fmu.validate import held_input

    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "plant.fmu"
        export_fmu(cfg, path)
        n = len(w)
        sig = held_input(w, dt)
        start = dict(zip(STATE_NAMES, map(float, x0)))
        unzipped = fmpy.extract(str(path))
        md = fmpy.read_model_description(unzipped)
        # FMPy's Euler takes one step per output interval (its step_size sets no smaller
        # step in model exchange): the Euler run records every step and is sampled at dt
        for name, kw in ((f"FMU in FMPy, CVode (rtol {rtol:g})",
                          {"solver": "CVode", "relative_tolerance": rtol, "output_interval": dt}),
                         (f"FMU in FMPy, Euler (step {euler_step:g} s)",
                          {"solver": "Euler", "output_interval": euler_step,
                           "step_size": euler_step})):
            def go(kw=kw):
                return fmpy.simulate_fmu(unzipped, model_description=md, stop_time=n * dt,
                                         input=sig, start_values=start,
                                         output=list(STATE_NAMES), record_events=False,
                                         fmi_type="ModelExchange", **kw)
            t, res = cpu(go)
            # the samples' times (an output interval of dt; events may add rows: keep dt's)
            keep = np.searchsorted(res["time"], np.arange(n + 1) * dt - 1e-12)
            keep = np.clip(keep, 0, len(res) - 1)
            out[name] = (t, np.stack([res[s][keep] for s in STATE_NAMES], axis=1))
    return out


def solve_ivp_run(pm: PlantModel, w, x0, dt, method, rtol):
    """(n + 1, 5) states of ``solve_ivp`` restarted at every sample (w held in each)."""
    from scipy.integrate import solve_ivp

    xs = [np.asarray(x0, float)]
    x = xs[0]
    atol = rtol * np.array([1e-3, 1e-3, 1e6, 1e6, 1e-3])  # m, m/s, Pa, Pa, m
    for k, wk in enumerate(w):
        sol = solve_ivp(lambda t, y, wk=wk: pm.rate(t, y, wk), (k * dt, (k + 1) * dt), x,
                        method=method, rtol=rtol, atol=atol)
        if not sol.success:
            raise RuntimeError(f"solve_ivp {method} failed at t = {k * dt:.3f} s: "
                               f"{sol.message}")
        x = sol.y[:, -1]
        xs.append(x)
    return np.array(xs)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=3.0,
                    help="simulated time of the task [s] (the first seconds of the paper "
                         "scenario; 30 for the whole)")
    ap.add_argument("--reference", type=int, default=160,
                    help="RK4 sub-steps per sample of the fine reference")
    ap.add_argument("--rtol", type=float, default=1e-6,
                    help="relative tolerance of CVode, LSODA and Radau")
    ap.add_argument("--euler-step", type=float, default=1e-5,
                    help="step of FMPy's fixed-step Euler [s] (a divisor of the 1 ms sample)")
    ap.add_argument("--repeat", type=int, default=10, help="runs of the fast engine (best)")
    args = ap.parse_args()

    base = Config()
    dt = base.simulation.dt
    closed = simulate(base, "C1-high", duration=args.duration)
    w = np.asarray(closed.signals["w"], float)[:-1]  # w_k held over sample k
    cfg = quiet(base)
    ctrl = replay_controller(w)
    engine.warmup()
    simulate(cfg, ctrl.name, duration=args.duration)  # the replay's loop compiled
    fine = cfg.with_overrides({"simulation": {"substeps": args.reference}})
    ref = states_of(simulate(fine, ctrl.name, duration=args.duration))
    x0 = ref[0]

    rows = []
    t_fast, run = cpu(lambda: simulate(cfg, ctrl.name, duration=args.duration), args.repeat)
    rows.append((f"fast engine (RK4, {cfg.simulation.substeps} sub-steps)", t_fast,
                 states_of(run)))
    t_pc, run = cpu(lambda: simulate(cfg, ctrl.name, engine="python-control",
                                     duration=args.duration))
    rows.append(("python-control path (same RK4)", t_pc, states_of(run)))
    try:
        for name, (t, xs) in fmu_runs(cfg, w, x0, dt, args.rtol, args.euler_step).items():
            rows.append((name, t, xs))
    except (ImportError, OSError, RuntimeError) as exc:  # no FMPy or no C compiler
        print(f"FMU rows left out: {exc}")
    pm = PlantModel.from_config(cfg)
    for method in ("LSODA", "Radau"):
        t, xs = cpu(lambda m=method: solve_ivp_run(pm, w, x0, dt, m, args.rtol))
        rows.append((f"solve_ivp {method}", t, xs))

    print(f"task: the plant in open loop under C1-high's pump-speed staircase, first "
          f"{args.duration:g} s of the paper scenario (load, mismatch terms and shock off); "
          f"reference: the fast engine's integrator at {args.reference} sub-steps per sample; "
          f"tolerances {args.rtol:g} (CVode, LSODA, Radau), Euler step {args.euler_step:g} s; "
          f"machine: {os.cpu_count()} cores, load average "
          f"{', '.join(f'{v:.2f}' for v in os.getloadavg())}")
    print(f"{'peer':42s} {'CPU per run [s]':>16s} {'ratio':>9s} {'max|dx1| [m]':>13s} "
          f"{'max|dP| [Pa]':>13s}")
    for name, t, xs in rows:
        n = min(len(xs), len(ref))
        dx1 = float(np.max(np.abs(xs[:n, 0] - ref[:n, 0])))
        dP = float(np.max(np.abs(xs[:n, 2:4] - ref[:n, 2:4])))
        print(f"{name:42s} {t:16.4f} {t / t_fast:8.1f}x {dx1:13.2e} {dP:13.2e}")


if __name__ == "__main__":
    main()
