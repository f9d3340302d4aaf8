"""The compiled closed loop's arguments as one documented structure.

:class:`LoopArgs` names, in the loop's order, what the fast engine hands to the loop of
``simulation/templates/closed_loop.py`` (:func:`eha_analysis.simulation.engine._loop_args`
builds it from a :class:`~eha_analysis.simulation.engine.Case`); the loop receives its
fields as positional arguments (numba compiles plain arrays and numbers), followed by the
stop flag of :func:`eha_analysis.infra.stops.run_stoppable`. A test keeps the names equal to
the loop's parameters.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np


class LoopArgs(NamedTuple):
    """The closed loop's inputs and output buffers, in the loop's order (SI units)."""

    #: (5,) plant state at t = 0: x1 [m], x2 [m/s], P1, P2 [Pa], xc [m].
    x0: np.ndarray
    #: The controller's state at t = 0: C1/C2 the ESO states x2h, x4h, x3h, x5h; C4 the
    #: integral ie; C5 v1, v2, z1, z2; a user controller its own (n_u,).
    c0: np.ndarray
    #: (4,) a user controller's ESO states x2h, x4h, x3h, x5h (zeros otherwise).
    e0: np.ndarray
    #: The plant's parameter vector (core.variables.param_vector).
    p: np.ndarray
    #: The scenario vector (core.scenario.scenario_vector).
    sv: np.ndarray
    #: The controller model's parameter vector (the model copy with the mismatch).
    cmp: np.ndarray
    #: (>= n + 1, 4) sensor noise per sample (drawn from the sensor's seed), or (0, 4): an
    #: ideal sensor (zeros added).
    noise: np.ndarray
    #: (q_x1 [m], q_P [Pa], P_s0 [Pa], A_1, A_2 [m^2]): quantization and the load force.
    sens: np.ndarray
    #: Sample time [s].
    dt: float
    #: RK4 sub-steps per sample in free motion.
    nsub: int
    #: RK4 sub-steps per sample in end-stop contact or with a relief valve open.
    nstiff: int
    #: Samples to run (0..n); -1: the user controller's compile-only call.
    n: int
    #: The controller's kind (engine.KIND_*).
    kind: int
    #: The gains (engine._gain_vector) or a user controller's parameter vector.
    g: np.ndarray
    #: (5,) a user controller's ESO gains and model: l1, l2, m_L, B_m, D_p.
    eg: np.ndarray
    #: Whether a user controller's ESOs are advanced.
    eso: bool
    #: The pump-speed limit [rad/s] (inf: none).
    wm: float
    #: The motor's torque limit (controllers.TorqueLimit.vector, or engine's TORQUE_OFF).
    tl: np.ndarray
    #: (len(RECORDED), n + 1) record of the signals, or 0 columns to record nothing.
    rec: np.ndarray
    #: (n_u, n + 1) record of a user controller's state, or 0 columns.
    urec: np.ndarray
    #: (n + 1,) receives the tracking error x1 - x1d [m].
    z1: np.ndarray
    #: The scenario's inputs at the plant's stage times (plant_input_table, n + 1 samples).
    tab: np.ndarray


class LaneArgs(NamedTuple):
    """The lock-step loop's inputs and outputs (``closed_loop_lanes`` of the template), in
    its order: m cases of the paper's controllers on one sample clock, row i case i's
    :class:`LoopArgs` field (SI units; simulation/lockstep.py builds it)."""

    #: (m, 5) plant states at t = 0.
    x0: np.ndarray
    #: (m, 4) controller states at t = 0 (as LoopArgs.c0).
    c0: np.ndarray
    #: (m, len(PARAM_NAMES)) the plants' parameter vectors.
    p: np.ndarray
    #: (m, len(scenario vector)) the scenario vectors (one input table: same but amplitude).
    sv: np.ndarray
    #: (m, len(PARAM_NAMES)) the controller models' parameter vectors.
    cmp: np.ndarray
    #: (tables, n + 1, 4) sensor noise tables; table 0 all zeros.
    noise: np.ndarray
    #: (m,) case i's noise table: noise[nidx[i]].
    nidx: np.ndarray
    #: (m, 5) quantization and load-force constants (as LoopArgs.sens).
    sens: np.ndarray
    #: Sample time [s], shared.
    dt: float
    #: RK4 sub-steps per sample in free motion, shared.
    nsub: int
    #: RK4 sub-steps in end-stop contact or with a relief valve open, shared.
    nstiff: int
    #: Samples to run (0..n), shared.
    n: int
    #: (m,) the controllers' kinds (engine.KIND_BACKSTEPPING, KIND_PID, KIND_ADRC).
    kind: np.ndarray
    #: (m, 12) the gains (engine._gain_vector).
    g: np.ndarray
    #: (m,) the pump-speed limits [rad/s] (inf: none).
    wm: np.ndarray
    #: (m, 6) the torque limits (controllers.TorqueLimit.vector or TORQUE_OFF).
    tl: np.ndarray
    #: (m, n + 1) receives each case's tracking error x1 - x1d [m].
    z1: np.ndarray
    #: The scenario's inputs at the plant's stage times (plant_input_table), shared.
    tab: np.ndarray
    #: (m,) receives the sample where a case ended (-1: it completed).
    k_end: np.ndarray
    #: (m,) receives how each case ended (engine.RUN_COMPLETED, RUN_DIVERGED, RUN_STOPPED).
    code: np.ndarray
    #: (m, 5) receives each case's final state (diverged: what the plant returned).
    state: np.ndarray
    #: (m, 6) receives a diverged case's state before the failed sample and its w.
    last: np.ndarray
