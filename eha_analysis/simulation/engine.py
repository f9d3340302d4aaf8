"""Fast engine: the whole sampled-data closed loop in one compiled (numba) loop.

The python-control path (:func:`eha_analysis.simulation.closedloop.simulate`) is the
reference. This engine runs the same loop without python-control's per-step
overhead: one ``numba.njit`` function that **calls the same compiled
functions** the python-control blocks call -- the plant's RK4 sample
``plant.kernels()`` (``step``, ``outputs``) and :func:`eha_analysis.simulation.plant.sane`,
:func:`eha_analysis.simulation.sensors.measure`, :func:`eha_analysis.simulation.observers.eso_step`
(both observers through ``eso_pair_step``), the control laws of :mod:`eha_analysis.simulation.controllers`, the controller model's
``cm_alpha``/``cm_beta`` generated from :mod:`eha_analysis.core.model` and
:func:`eha_analysis.core.scenario.reference`. No equation is written twice.

Order of operations at each sample k, t = k dt (the python-control loop's)::

    plant outputs from x_k -> sensors (noise row k) -> controller output w_k
    (from the measurements and the ESO states for C1/C2, from the controller
    state for C4/C5, then the speed limit) -> record -> plant sample with w_k
    held (RK4 sub-steps; divergence check) -> ESOs (y_k, w_k) -> controller state

Like ``control.input_output_response`` the update is also evaluated at the
last sample, so a run diverging in its last step raises in both engines. The
same operations on the same doubles give bitwise identical signals (measured:
difference 0 for every signal of every controller over the 30 s scenario;
``tests/test_engine.py`` checks the issue's tolerances, 1e-9 m and 1e-6).

Speed: a run costs what the plant's sample integrator costs (2 RK4 sub-steps per sample,
:mod:`eha_analysis.core.kernels`), 8 to 10 ms CPU per 30 s run (``benchmarks/engines.py``);
the loop hands its vectors on as tuples (an array passed to an inlined function costs two
atomic reference-count updates) and reads the scenario's inputs at the stage times from a
table (:func:`input_table`, made once by the python-control block's functions).

Two entry points:

:func:`simulate`
    Same signature and :class:`~eha_analysis.simulation.results.RunResult` (every
    signal, reference, true x4/x5) as :func:`eha_analysis.simulation.closedloop.simulate`,
    with ``engine="fast"``.
:func:`prepare` / :func:`run_metrics` / :func:`batch_metrics`
    Many runs (parameter sets, seeds) returning only the metrics of
    :func:`eha_analysis.simulation.results.tracking_metrics`, serially or in parallel
    processes (or any executor of :mod:`eha_analysis.infra.parallel`).

User controllers
----------------
A :class:`~eha_analysis.simulation.user.UserController` (kind ``KIND_USER``) runs in the same
loop, ``closed_loop`` (:data:`LOOP_TEMPLATE`), with the same order of operations, the ESOs if the controller
asks for their estimates, and the user's compiled ``step`` in place of the paper's laws;
:func:`user_kernel` builds it once per controller and process. A step that raises or
returns a non-finite output stops the run with
:class:`~eha_analysis.simulation.user.ControllerError` naming the controller.

Compilation and caching
-----------------------
The plant kernels are closures built per process; numba's on-disk cache keys
a closure by its pickled closure variables, and a dispatcher pickles with a
per-process id, so those closures are recompiled in every process. The
loop is therefore compiled in a generated module: the template
``simulation/templates/closed_loop.py`` (:data:`LOOP_TEMPLATE`), which binds everything
the loop calls as module globals (the user's step, or :func:`no_user_step` for the paper's
controllers), assembled by :func:`eha_analysis.core.generated.assemble`. The module's name is a digest of the
generated model, of the source files whose compiled functions the loop inlines (and of
the file of the user's step), so numba's cache stores the loop with all callees linked in,
a fresh process loads it from disk without compiling anything, and editing any of those
files (or the model) changes the digest and forces a recompilation instead of a stale load.
"""

from __future__ import annotations

import hashlib
import inspect
import marshal
import math
import time as _time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from eha_analysis.core import generated, variables
from eha_analysis.core.params import Config
from eha_analysis.core.scenario import input_key
from eha_analysis.infra import jit as _jit
from eha_analysis.infra import stops
from eha_analysis.infra.errors import ParameterError
from eha_analysis.infra.parallel import default_workers, progress_bar, run_tasks
from eha_analysis.simulation import lockstep, stiffness, user
from eha_analysis.simulation.controllers import (TORQUE_OFF, ADRCGains, BacksteppingGains,
                                                 PIDGains, adrc_b0, paper_gains)
from eha_analysis.simulation.initial import (PLANT_STATES, check_run, controller_states,
                                             initial_states, state_vector)
from eha_analysis.simulation.loop_args import LoopArgs
from eha_analysis.simulation.plant import PlantModel
from eha_analysis.simulation.results import REFERENCE_NAMES, RunResult, assemble, tracking_metrics
from eha_analysis.simulation.sensors import SensorParams, ideal, noise_table

#: Controller families of the compiled loop (KIND_USER: a user's step, simulation.user), and
#: the length of a paper controller's gain vector in the loop's layout (:func:`_gain_vector`).
KIND_BACKSTEPPING, KIND_PID, KIND_ADRC, KIND_USER, N_GAINS = 0, 1, 2, 3, 12

#: Rows of the recorded signal table, in order (names as in closedloop.simulate).
RECORDED = ("x1", "x2", "x3", "P1", "P2", "xc", "xc_dot", "w", "y1", "y2", "y3", "P1m", "P2m",
            "x2h", "x4h", "x3h", "x5h", "ie", "adrc_v1", "adrc_v2", "adrc_z1", "adrc_z2",
            *REFERENCE_NAMES)
_ROW = {nm: k for k, nm in enumerate(RECORDED)}
_PLANT_SIGNALS = ("x1", "x2", "x3", "P1", "P2", "xc", "xc_dot", "w", "y1", "y2", "y3", "P1m",
                  "P2m")
_KIND_SIGNALS = {KIND_BACKSTEPPING: ("x2h", "x4h", "x3h", "x5h"), KIND_PID: ("ie",),
                 KIND_ADRC: ("adrc_v1", "adrc_v2", "adrc_z1", "adrc_z2")}
# Globals of the compiled loop, bound by _bind() before the first compilation
# (_USER_STEP: the user's step, bound in the assembled loop module, _loop_module).
_STEP = _PLANT_OUT = _CM_ALPHA = _CM_BETA = _USER_STEP = None


# ----------------------------------------------------------------------------- compiled loop
#: Rows of the record the loop writes, by name (:data:`RECORDED`): the first of the plant's
#: outputs, the pump speed, the measurements, the ESO states, C4's integral, C5's states
#: and the reference.
ROW_PLANT, ROW_W, ROW_Y1 = _ROW["x1"], _ROW["w"], _ROW["y1"]
ROW_ESO, ROW_IE, ROW_ADRC, ROW_REF = _ROW["x2h"], _ROW["ie"], _ROW["adrc_v1"], _ROW["x1d"]
assert RECORDED[ROW_PLANT:ROW_W] == ("x1", "x2", "x3", "P1", "P2", "xc", "xc_dot")
assert RECORDED[ROW_Y1:ROW_ESO] == ("y1", "y2", "y3", "P1m", "P2m")

#: How the loop ended (its second return value).
RUN_COMPLETED, RUN_DIVERGED, RUN_BAD_OUTPUT, RUN_BAD_STATE, RUN_STOPPED = 0, 1, 2, 3, 4


@_jit.njit
def record_plant(rec, k, yp, w, y1, y2, y3, P1m, P2m, ref):
    """Column k of the record, the rows every controller has (:data:`RECORDED`): the plant's
    outputs yp (x1, x2, x3, P1, P2, xc, xc_dot), the applied pump speed w, the measurements
    and the reference."""
    for i in range(7):
        rec[ROW_PLANT + i, k] = yp[i]
    rec[ROW_W, k] = w
    rec[ROW_Y1, k] = y1
    rec[ROW_Y1 + 1, k] = y2
    rec[ROW_Y1 + 2, k] = y3
    rec[ROW_Y1 + 3, k] = P1m
    rec[ROW_Y1 + 4, k] = P2m
    for i in range(4):
        rec[ROW_REF + i, k] = ref[i]


@_jit.njit
def no_user_step(c, meas, ref, est, g, dt):
    """The user step of the paper controllers' loop (never called: their ``kind`` is not
    KIND_USER); the signature of :class:`~eha_analysis.simulation.user.UserController`'s."""
    return c, 0.0


_LOOPS: dict = {}

#: Files whose compiled functions the loop links in besides the generated model (whose own
#: key covers the equations, the kernels and the scenario); with that key: the loop's salt.
_SOURCES = ("simulation/engine.py", "simulation/plant.py", "simulation/sensors.py",
            "simulation/observers.py", "simulation/controllers.py", "infra/jit.py")

#: The closed loop's template (simulation/templates/closed_loop.py).
LOOP_TEMPLATE = Path(__file__).parent / "templates" / "closed_loop.py"


def _loop_module(tag, what, user_step, sources, extra):
    """The compiled closed loop (:data:`LOOP_TEMPLATE`) with ``_USER_STEP`` the step of the
    user's controller ``user_step`` (a spec for :func:`~eha_analysis.simulation.user.resolve`)
    or, with "", :func:`no_user_step`."""
    _jit.note_uncompiled()  # once per process, where numba (the 'fast' extra) is missing
    fn = _bind()
    mod = generated.assemble(tag, templates=(LOOP_TEMPLATE,),
                             values={"LOOP_OF": what, "USER_STEP": user_step},
                             sources=[Path(__file__), *sources], extra=(_salt(fn), *extra))
    return mod


def user_kernel(uc):
    """The compiled loop of a :class:`~eha_analysis.simulation.user.UserController` (once per
    process; from numba's on-disk cache when a process compiled it before)."""
    key = id(uc.step)
    hit = _LOOPS.get(key)
    if hit is not None:
        return hit[1]
    py = getattr(uc.step, "py_func", uc.step)
    src_file = inspect.getsourcefile(py) if inspect.isfunction(py) else None
    sources = [Path(src_file)] if src_file and Path(src_file).is_file() else []
    code = marshal.dumps(py.__code__) if inspect.isfunction(py) else repr(py).encode()
    loop = _loop_module("userloop", f"user controller {uc.label}", uc.spec or uc.name, sources,
                        (uc.spec or uc.name, hashlib.sha256(code).hexdigest())).closed_loop
    _LOOPS[key] = (uc.step, loop)  # keeps step alive: its id stays unique
    return loop


def _salt(fn) -> int:
    h = hashlib.sha256(fn.__name__.encode())
    h.update(generated.key().encode())
    here = Path(__file__).parent.parent
    for name in _SOURCES:
        h.update((here / name).read_bytes())
    h.update(_jit.version().encode())
    return int(h.hexdigest()[:15], 16)


def _bind():
    global _STEP, _PLANT_OUT, _CM_ALPHA, _CM_BETA
    fn = generated.compiled()
    # the tuple versions of the plant block's kernels (same arithmetic, no arrays)
    _STEP, _PLANT_OUT = fn.plant_step_tuples, fn.plant_output_values
    _CM_ALPHA, _CM_BETA = fn.cm_alpha, fn.cm_beta
    return fn


def kernel():
    """The compiled loop of the paper's controllers (built once per process; machine code
    from numba's cache if present)."""
    if "paper" not in _LOOPS:
        _LOOPS["paper"] = _loop_module("loop", "the paper's controllers", "", (), ("paper",))
    return _LOOPS["paper"].closed_loop


def lanes_kernel():
    """The compiled lock-step loop of the paper's controllers (simulation.lockstep)."""
    kernel()
    return _LOOPS["paper"].closed_loop_lanes


def warmup() -> float:
    """Compile (or load from numba's cache) the loop and the lock-step loop; returns seconds."""
    t0 = _time.perf_counter()
    case = prepare(Config(), "C4", duration=0.002)
    _run(case, record=False)
    lockstep_metrics([case])
    return _time.perf_counter() - t0


# ----------------------------------------------------------------------------- cases
@dataclass(frozen=True)
class Case:
    """Everything one compiled run needs, as plain numbers and arrays (picklable, small).

    Built by :func:`prepare` from a :class:`~eha_analysis.core.params.Config`,
    gains and sensor settings; the noise table is drawn where the run
    executes (from ``sensor.seed``), not stored.
    """

    controller: str
    kind: int
    x0: np.ndarray
    c0: np.ndarray
    pvec: np.ndarray
    svec: np.ndarray
    cmvec: np.ndarray
    sens: np.ndarray
    gvec: np.ndarray
    w_max: float
    dt: float
    substeps: int
    n: int
    sensor: SensorParams
    n_noise: int
    substeps_stiff: int
    substeps_configured: int
    #: A user controller (kind KIND_USER): its spec for :func:`eha_analysis.simulation.user.resolve`
    #: (so a worker process finds it), the ESO states and gains, the user state's length.
    user_spec: str = ""
    e0: np.ndarray | None = None
    eso_g: np.ndarray | None = None
    uses_eso: bool = False
    #: The motor's torque limit (:meth:`~eha_analysis.simulation.controllers.TorqueLimit.vector`;
    #: None: no limit).
    tvec: np.ndarray | None = None
    #: A user controller's run is abandoned after this time [s] (:func:`~eha_analysis.
    #: simulation.user.time_limit`); None for the paper's controllers.
    time_limit_s: float | None = None

    @property
    def time(self) -> np.ndarray:
        """Sample times [s], exactly as closedloop.simulate builds them."""
        return np.arange(self.n + 1) * self.dt

    def noise(self, loop=False) -> np.ndarray:
        """The python-control path's noise table (same seed, size); ``loop``: the compiled
        loop's, rows 0..n, none for an ideal sensor (0 rows: the loop adds zeros)."""
        if ideal(self.sensor):
            return _NO_NOISE if loop else np.zeros((self.n + 1, 4))
        return noise_table(self.sensor, self.n + 1 if loop else self.n_noise)


def _kind(gains) -> int:
    for cls, kind in ((BacksteppingGains, KIND_BACKSTEPPING), (PIDGains, KIND_PID),
                      (ADRCGains, KIND_ADRC)):
        if isinstance(gains, cls):
            return kind
    raise ParameterError(f"controller gains of type {type(gains).__name__}: not supported")


def _gain_vector(cfg: Config, gains, kind) -> np.ndarray:
    """Gains in the loop's layout (values computed as closedloop's blocks compute them)."""
    cm = cfg.controller_model
    g = np.zeros(N_GAINS)
    if kind == KIND_BACKSTEPPING:
        o = gains.observer
        g[:] = (gains.k1, gains.k2, gains.k3, gains.eps2, gains.eps3, float(bool(gains.robust)),
                float(bool(gains.use_observers)), o.l1, o.l2, cm.m_L, cm.B_m, cm.D_p)
    elif kind == KIND_PID:
        g[:3] = (gains.kP, gains.ki, gains.kd)
    else:
        g[:7] = (adrc_b0(cm), gains.kp, gains.delta, gains.r, gains.h0, gains.beta1,
                 gains.beta2)
    return g


def prepare(cfg: Config, controller="C1-high", gains=None, sensor=SensorParams(), w_max=None,
            duration=None, torque_limit=None, step_timeout=None) -> Case:
    """Numeric description of one run (arguments as :func:`simulate`, checked:
    :func:`eha_analysis.simulation.initial.check_run`)."""
    check_run(cfg, controller, gains, sensor, w_max, torque_limit)
    if gains is None:
        gains = paper_gains(controller)
    uc = user.for_gains(gains)
    if uc is not None:
        if torque_limit is not None:
            raise ParameterError(f"{controller}: a torque limit is available for the paper's "
                                 "controllers only (not for user controllers)")
        return _prepare_user(cfg, uc, controller, gains, sensor, w_max, duration, step_timeout)
    kind = _kind(gains)
    dur = cfg.run_duration(duration)
    dt = cfg.simulation.dt
    pm = PlantModel.from_config(cfg)
    # the initial state of both engines (by the python-control loop's state labels)
    states = initial_states(cfg, gains)
    labels = controller_states(gains)
    c0 = np.zeros(4)
    c0[:len(labels)] = state_vector(states, labels)
    pp = cfg.plant
    st = stiffness.for_config(cfg, pm)
    return Case(controller=controller, kind=kind, x0=state_vector(states, PLANT_STATES), c0=c0,
                pvec=pm.pvec, svec=pm.svec, cmvec=variables.param_vector(cfg.controller_model),
                sens=np.array([sensor.quant_x1, sensor.quant_P, pp.P_s0, pp.A_1, pp.A_2],
                              dtype=float),
                gvec=_gain_vector(cfg, gains, kind),
                w_max=math.inf if w_max is None else float(w_max), dt=float(dt),
                substeps=st.substeps, n=int(round(dur / dt)), sensor=sensor,
                n_noise=int(round(cfg.simulation.duration / dt)) + 2,
                substeps_stiff=st.substeps_stiff, substeps_configured=st.configured,
                tvec=None if torque_limit is None else torque_limit.vector(pp.D_p))


def _prepare_user(cfg, uc, controller, gains, sensor, w_max, duration, step_timeout) -> Case:
    """:func:`prepare` for a user controller: its parameter vector checked by one Python
    call of its step (:func:`eha_analysis.simulation.user.check`)."""
    dur = cfg.run_duration(duration)
    dt = cfg.simulation.dt
    pm = PlantModel.from_config(cfg)
    states = initial_states(cfg, gains)
    labels = controller_states(gains)
    eso_labels = labels[:4] if uc.uses_observers else ()
    pvec_u = uc.parameter_vector(cfg, gains)
    st = stiffness.for_config(cfg, pm)
    limit = user.time_limit(dur / dt, st.substeps, "fast", step_timeout)
    user.check(uc, cfg, gains, pvec_u, timeout=limit)
    cm = cfg.controller_model
    o = uc.observer_gains(gains)
    pp = cfg.plant
    e0 = state_vector(states, eso_labels) if eso_labels else np.zeros(4)
    return Case(controller=controller, kind=KIND_USER, x0=state_vector(states, PLANT_STATES),
                c0=state_vector(states, uc.state_labels()), pvec=pm.pvec, svec=pm.svec,
                cmvec=variables.param_vector(cm),
                sens=np.array([sensor.quant_x1, sensor.quant_P, pp.P_s0, pp.A_1, pp.A_2],
                              dtype=float),
                gvec=pvec_u, w_max=math.inf if w_max is None else float(w_max), dt=float(dt),
                substeps=st.substeps, n=int(round(dur / dt)), sensor=sensor,
                n_noise=int(round(cfg.simulation.duration / dt)) + 2,
                substeps_stiff=st.substeps_stiff, substeps_configured=st.configured,
                user_spec=uc.spec or uc.name, e0=e0,
                eso_g=np.array([o.l1, o.l2, cm.m_L, cm.B_m, cm.D_p], dtype=float),
                uses_eso=bool(uc.uses_observers), time_limit_s=limit)


_NO_NOISE = np.zeros((0, 4))  # the compiled loop's noise table of an ideal sensor

#: The compiled loop's torque-limit argument without a limit.
_TORQUE_OFF = np.array(TORQUE_OFF)

_TABLES: dict = {}


def input_table(case: Case) -> np.ndarray:
    """The scenario's inputs at every stage time of the plant's integrator for ``case``.

    ``plant_input_table`` of :mod:`eha_analysis.core.generated`: the load shape (F / amplitude), Delta d~_1 and
    Delta d~_2 at the times where the plant block evaluates them, computed by
    the same functions, so the runs are bitwise those of the python-control path.
    They do not depend on the state, the controller or the load amplitude, so one
    table serves every run of a study (kept per process, the last four).
    """
    key = (case.dt, case.substeps, case.n, input_key(case.svec))
    tab = _TABLES.get(key)
    if tab is None:
        if len(_TABLES) >= 4:
            _TABLES.pop(next(iter(_TABLES)))
        tab = _TABLES[key] = generated.compiled().plant_input_table(case.n + 1, case.dt,
                                                                case.substeps, case.svec)
    return tab


#: The loop's arguments of the paper's controllers for a user controller's ESO (none).
_NO_ESO, _NO_ESO_GAINS = np.zeros(4), np.zeros(5)


def _loop_args(case: Case, noise, rec, urec, z1, tab, n=None) -> LoopArgs:
    """The compiled loop's arguments for ``case`` (n: its samples, default all)."""
    user_ = case.kind == KIND_USER
    return LoopArgs(
        x0=case.x0, c0=case.c0, e0=case.e0 if user_ else _NO_ESO, p=case.pvec, sv=case.svec,
        cmp=case.cmvec, noise=noise, sens=case.sens, dt=case.dt, nsub=case.substeps,
        nstiff=case.substeps_stiff, n=case.n if n is None else n, kind=case.kind, g=case.gvec,
        eg=case.eso_g if user_ else _NO_ESO_GAINS, eso=bool(case.uses_eso), wm=case.w_max,
        tl=_TORQUE_OFF if case.tvec is None else case.tvec, rec=rec, urec=urec, z1=z1, tab=tab)


def _run(case: Case, record: bool):
    """Run a case; returns (k_fail, state, last, rec, z1, wall seconds of the compiled loop)
    with k_fail >= 0 where the plant diverged; a user controller's ``rec`` is the pair
    (rec, its states' record) and its failures are raised
    (:class:`~eha_analysis.simulation.user.ControllerError`)."""
    if case.kind == KIND_USER:
        return _run_user(case, record)
    loop = kernel()
    noise = case.noise(loop=True)
    tab = input_table(case)
    rec = np.empty((len(RECORDED), case.n + 1 if record else 0))
    z1 = np.empty(case.n + 1)
    t0 = _time.perf_counter()
    k_fail, code, state, last = stops.run_stoppable(
        loop, _loop_args(case, noise, rec, np.empty((0, 0)), z1, tab))
    wall = _time.perf_counter() - t0
    return _k_fail(k_fail, code), state, last, rec, z1, wall


def _k_fail(k, code) -> int:
    """The sample where the plant diverged, or -1 (a stopped run's stop is raised by
    infra.stops.run_stoppable; one that returned anyway is not taken for complete)."""
    if code == RUN_STOPPED:
        raise KeyboardInterrupt
    return int(k) if code == RUN_DIVERGED else -1


def _run_user(case: Case, record: bool):
    """:func:`_run` of a user controller."""
    uc = user.resolve(case.user_spec)
    loop = user_kernel(uc)
    noise = case.noise(loop=True)
    tab = input_table(case)
    n1 = case.n + 1 if record else 0
    rec = np.empty((len(RECORDED), n1))
    urec = np.empty((uc.n_states, n1))
    z1 = np.empty(case.n + 1)

    t0 = _time.perf_counter()
    try:
        # compiled (or loaded from numba's cache) by a run of no sample, Ctrl-C-able and
        # outside the time limit of the run, which is the user's step's
        stops.run_stoppable(loop, _loop_args(case, noise, rec, urec, z1, tab, n=-1))
        t0 = _time.perf_counter()
        k_fail, code, state, last = stops.run_stoppable(
            loop, _loop_args(case, noise, rec, urec, z1, tab), timeout=case.time_limit_s,
            what=f"controller {uc.label}: the run of {case.n * case.dt:g} s")
    except stops.TimeLimitExceeded as exc:
        raise user.ControllerError(user.time_limit_message(exc)) from None
    except user.ControllerError:
        raise
    except Exception as exc:  # the user's step raised, or numba could not compile it
        raise user.ControllerError(f"controller {uc.label}: step failed in the compiled loop: "
                                   f"{user._exc_text(exc).splitlines()[0][:300]}") from None
    wall = _time.perf_counter() - t0
    t = int(k_fail) * case.dt
    if code == RUN_BAD_OUTPUT:
        raise user.ControllerError(user.nonfinite_message(uc.label, "w", float(last[5]), t))
    if code == RUN_BAD_STATE:
        raise user.ControllerError(user.nonfinite_message(uc.label, "state", state.tolist(), t))
    return _k_fail(k_fail, code), state, last, (rec, urec), z1, wall


def _diverged(case: Case, k_fail, state, last, where):
    """The exception the plant block raises: time t_k + dt, the failed state, what failed.

    :func:`eha_analysis.simulation.stiffness.diverged` with the same numbers as the
    python-control block (the last valid state and w, no extra inputs), so the same text.
    """
    pm = PlantModel(None, case.pvec, case.svec)
    st = stiffness.estimate(case.pvec, case.dt, case.substeps_configured)
    return stiffness.diverged(pm, st, k_fail * case.dt, last[:5], last[5], np.zeros(3), state,
                              where, closed_loop=True)


# ----------------------------------------------------------------------------- one run
def simulate(cfg: Config, controller="C1-high", gains=None, sensor=SensorParams(), w_max=None,
             duration=None, torque_limit=None, step_timeout=None) -> RunResult:
    """One closed-loop run in the compiled loop; drop-in for :func:`closedloop.simulate`.

    Parameters and result as :func:`eha_analysis.simulation.closedloop.simulate`; the
    result has ``engine="fast"``. ``wall_time_s`` is the time of the compiled
    loop (python-control's: of ``input_output_response``), without the truth
    x4/x5, which both engines compute afterwards with
    :func:`eha_analysis.simulation.truth.lumped_disturbances`.

    Raises
    ------
    SimulationDiverged
        As the plant block does: ``controller NAME diverged at t = ...``.
    """
    if gains is None:
        gains = paper_gains(controller)
    case = prepare(cfg, controller, gains, sensor, w_max, duration, torque_limit, step_timeout)
    k_fail, state, last, rec, _, wall = _run(case, record=True)
    if k_fail >= 0:
        raise _diverged(case, k_fail, state, last, f"controller {controller}")
    T = case.time
    urec = None
    if case.kind == KIND_USER:
        rec, urec = rec
        kind_signals = _KIND_SIGNALS[KIND_BACKSTEPPING] if case.uses_eso else ()
    else:
        kind_signals = _KIND_SIGNALS[case.kind]
    names = _PLANT_SIGNALS + kind_signals + REFERENCE_NAMES
    signals = {nm: rec[_ROW[nm]].copy() for nm in names}
    if urec is not None:
        uc = user.resolve(case.user_spec)
        signals.update((nm, urec[i].copy()) for i, nm in enumerate(uc.signal_names()))
    run = assemble(cfg, controller, gains, sensor, w_max, T, signals, wall, "fast")
    run.meta["plant_substeps"] = stiffness.for_config(cfg).as_dict()
    if torque_limit is not None:
        run.meta["torque_limit"] = asdict(torque_limit)
    return run


# ----------------------------------------------------------------------------- batches
def run_metrics(case: Case) -> dict:
    """Metrics of one case without building a RunResult.

    Returns :func:`~eha_analysis.simulation.results.tracking_metrics` of z1 (the same
    function and arrays as ``RunResult.metrics()``, so the values are equal)
    plus ``status`` (``"ok"`` or ``"diverged"``), ``wall_s``; a diverged run
    has ``t_diverged_s`` and ``reason`` (the exception message) instead of metrics.
    """
    k_fail, state, last, _, z1, wall = _run(case, record=False)
    return outcome(case, k_fail, state, last, z1, wall)


def outcome(case: Case, k_fail, state, last, z1, wall) -> dict:
    """:func:`run_metrics`'s dict from how a run of ``case`` ended (k_fail >= 0: the plant
    diverged at sample k_fail, with ``state`` and ``last`` as :func:`_run` gives them)."""
    if k_fail >= 0:
        exc = _diverged(case, k_fail, state, last, f"controller {case.controller}")
        return {"status": "diverged", "t_diverged_s": exc.time, "reason": str(exc),
                "wall_s": wall}
    return {"status": "ok", **tracking_metrics(case.time, z1), "wall_s": wall}


def lockstep_metrics(cases) -> list:
    """:func:`run_metrics` of each case (bitwise) from one lock-step loop (cases of one shape:
    :func:`eha_analysis.simulation.lockstep.run`), or of a user controller's one case."""
    if len(cases) == 1 and cases[0].kind == KIND_USER:
        return [run_metrics(cases[0])]
    a, wall = lockstep.run(cases, lanes_kernel(), input_table(cases[0]))
    return [outcome(c, _k_fail(a.k_end[i], a.code[i]), a.state[i].copy(), a.last[i].copy(),
                    a.z1[i], wall) for i, c in enumerate(cases)]


def batch_metrics(cases, workers=None, executor=None, chunk=None, progress=False) -> list:
    """Metrics of many cases (each :func:`run_metrics`'s, bitwise) in the order of ``cases``:
    lock-step chunks (:mod:`eha_analysis.simulation.lockstep`) in parallel processes.

    Parameters
    ----------
    cases : sequence of Case
        From :func:`prepare`; checked first (lockstep.check: one line naming the field).
    workers : int, optional
        Local processes (default: all cores); 1 runs in this process.
    executor : optional
        An executor of :mod:`eha_analysis.infra.parallel`; overrides ``workers``.
    chunk : int, optional
        Cases per lock-step loop (default lockstep.chunk_size: what fits the L1 data
        cache, and at least one chunk per worker).
    progress : bool or None
        A tqdm progress bar on stderr (None: on a terminal only).
    """
    cases = list(cases)
    if not cases:
        return []
    lockstep.check(cases)
    nw = executor.workers if executor is not None else workers or default_workers()
    plan = lockstep.plan(cases, nw, chunk)
    tasks = {j: [cases[i] for i in idx] for j, idx in enumerate(plan)}
    out = [None] * len(cases)  # in the order of cases
    bar = progress_bar(total=len(cases), unit="run", desc="runs", progress=progress)
    with bar, run_tasks(lockstep_metrics, tasks, executor, nw, warmup=warmup) as results:
        for j, res in results:
            for i, r in zip(plan[j], res):
                out[i] = r
            bar.update(len(res))
    return out
