"""The plant alone at a constant pump speed (``eha-analysis open-loop``), through its sampled-data block.
"""

from __future__ import annotations

from dataclasses import dataclass

import control as ct
import numpy as np

from eha_analysis.core.params import Config, D1Params, D2Params, LoadParams, ShockParams
from eha_analysis.core.validate import check_config, check_number, shown
from eha_analysis.infra.errors import ParameterError, SimulationDiverged
from eha_analysis.simulation.blocks import discrete_block
from eha_analysis.simulation.plant import initial_state


@dataclass
class OpenLoopResult:
    """Open-loop run at constant pump speed."""

    time: np.ndarray
    states: np.ndarray
    outputs: np.ndarray
    speed: float
    contact: dict | None
    diverged: SimulationDiverged | None = None

    def final(self) -> dict:
        """Final position, velocity, pressures and compensator state (SI units)."""
        x = self.states[:, -1]
        y = self.outputs[:, -1]
        return {"time_s": float(self.time[-1]), "x1_m": float(x[0]), "x2_m_s": float(x[1]),
                "P1_Pa": float(x[2]), "P2_Pa": float(x[3]), "x3_N": float(y[2]),
                "xc_m": float(x[4]), "xc_dot_m_s": float(y[6])}


def first_contact(time, x1, stroke):
    """First end-stop contact (time [s], position [m], which stop) or None."""
    hit = np.nonzero((x1 < 0.0) | (x1 > stroke))[0]
    if len(hit) == 0:
        return None
    k = int(hit[0])
    return {"time_s": float(time[k]), "x1_m": float(x1[k]),
            "stop": "head end (x_L = 0)" if x1[k] < 0 else f"rod end (x_L = {stroke:g} m)"}


#: Largest pump speed of an open-loop run [rad/s] (about 1e6 rpm; motors reach about 1e4).
MAX_SPEED = 1e5


def check_arguments(cfg: Config, speed, duration, options=("speed", "duration")) -> tuple:
    """(speed, duration) of an open-loop run, checked (``options`` name them in the errors):
    the parameter set's every value, a finite speed within +-:data:`MAX_SPEED`, a finite
    duration of at least one sample; a one-line ParameterError otherwise."""
    check_config(cfg)
    w = check_number(speed, options[0], unit="rad/s")
    if abs(w) > MAX_SPEED:
        raise ParameterError(f"{shown(options[0], speed)}: must be within +-{MAX_SPEED:g} rad/s "
                             "(about 1e6 rpm, beyond any pump motor)")
    d = check_number(duration, options[1], positive=True, unit="s")
    if d < cfg.simulation.dt:
        raise ParameterError(f"{shown(options[1], duration)}: must be at least one sample, "
                             f"simulation.dt = {cfg.simulation.dt:g} s")
    return w, d


def open_loop(cfg: Config, speed: float, duration: float, x0=None, with_scenario=True):
    """Run the sampled-data plant block at a constant pump speed through python-control.

    Parameters
    ----------
    cfg : Config
        Plant, scenario (its load and mismatch terms) and sample time / sub-steps.
    speed : float
        Pump speed w [rad/s], held constant.
    duration : float
        Length of the run [s].
    x0 : array_like, optional
        Initial state; default :func:`initial_state` (at rest, load balanced).
    with_scenario : bool
        If False, the scenario's load and mismatch terms are switched off.

    Returns
    -------
    OpenLoopResult
        End-stop contact (time, position) is reported, not hidden; a diverging
        integration ends the run early with ``diverged`` set to the error.

    Examples
    --------
    >>> import eha_analysis as eha
    >>> r = eha.open_loop(eha.load(), 100.0, 0.5)
    >>> r.contact is None and r.final()["x2_m_s"] > 0
    True
    """
    speed, duration = check_arguments(cfg, speed, duration)
    if not with_scenario:
        import dataclasses

        scn = dataclasses.replace(cfg.scenario, load=LoadParams(amplitude=0.0),
                                  d1=D1Params(amplitude=0.0),
                                  d2=D2Params(offset=0.0, amplitude=0.0),
                                  shock=ShockParams(enabled=False))
        cfg = cfg.replace(scenario=scn)
    if x0 is None:
        x0 = initial_state(cfg)
    dt = cfg.simulation.dt
    n = int(round(duration / dt))
    T = np.arange(n + 1) * dt
    sys = discrete_block(cfg, where="open-loop run")
    U = np.zeros((4, n + 1))
    U[0] = speed
    diverged = None
    try:
        resp = ct.input_output_response(sys, T, U, x0, t_eval=T)
        time, states, outputs = resp.time, resp.states, resp.outputs
    except SimulationDiverged as exc:
        diverged = exc
        # recompute up to the failure with the kernel to return what was valid
        time, states = _run_kernel(sys.plant_model, x0, speed, dt, sys.stiffness, exc.time)
        outputs = np.array([sys.plant_model.outputs(x) for x in states.T]).T
    contact = first_contact(time, states[0], cfg.plant.stroke)
    return OpenLoopResult(time, states, outputs, speed, contact, diverged)


def _run_kernel(pm, x0, w, dt, st, t_end):
    # the block's samples (its sub-steps: st, simulation/stiffness.py) up to t_end
    n = int(round(t_end / dt))
    xs = [np.asarray(x0, float)]
    for k in range(n):
        xs.append(pm.step(k * dt, xs[-1], w, dt, st.substeps, substeps_stiff=st.substeps_stiff))
    return np.arange(len(xs)) * dt, np.array(xs).T
