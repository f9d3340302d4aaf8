"""User controllers: the description (:class:`UserController`), its gains, the checks of its
step and the time limit of a run (the package docstring, :mod:`eha_analysis.simulation.user`,
is the guide)."""

from __future__ import annotations

import dataclasses
import inspect
import math
import os
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Callable

import numpy as np

from eha_analysis.core.catalog import ALL_CONTROLLERS
from eha_analysis.core.fields import anything, between, check_fields, nonnegative, p, positive
from eha_analysis.core.params import Config, with_overrides
from eha_analysis.core.scenario import reference, scenario_vector
from eha_analysis.infra import jit as _jit
from eha_analysis.infra import stops
from eha_analysis.infra.errors import EHAError, ParameterError
from eha_analysis.simulation.observers import ESOGains

#: Entry-point group under which installed packages register controllers.
ENTRY_POINT_GROUP = "eha_analysis.controllers"
#: The step function's parameters, in order.
STEP_ARGS = ("state", "meas", "ref", "est", "params", "dt")
#: Measurement vector layout (``meas``) and ESO estimate layout (``est``).
MEAS_NAMES = ("y1", "y2", "y3", "P1m", "P2m")
EST_NAMES = ("x2h", "x4h", "x3h", "x5h")


class ControllerError(EHAError):
    """A user controller failed (import, signature, exception, non-finite output); one line."""


# ----------------------------------------------------------------------------- time limit
#: A run of a user controller is abandoned after STEP_TIMEOUT_BASE_S [s] plus
#: STEP_TIMEOUT_FACTOR times the run's estimated time (:mod:`eha_analysis.infra.budget`),
#: unless ``--step-timeout`` (:func:`set_step_timeout`) or ``step_timeout=`` sets it:
#: about 64 s for a 30 s run on the fast engine, 780 s on python-control's.
STEP_TIMEOUT_BASE_S, STEP_TIMEOUT_FACTOR = 60.0, 20.0
_STEP_TIMEOUT = {"s": None}


def check_step_timeout(seconds, option="--step-timeout"):
    """``seconds`` if it is a finite number > 0 or None (the default rule); else one line."""
    if seconds is None:
        return None
    if isinstance(seconds, bool) or not isinstance(seconds, (int, float)) \
            or not math.isfinite(seconds) or seconds <= 0:
        raise ParameterError(f"{option} {seconds!r}: must be a finite number > 0 [s] (the time "
                             "limit of one run of a user controller)")
    return float(seconds)


def set_step_timeout(seconds) -> None:
    """The time limit [s] of every user-controller run of this process from now on (None:
    the default rule, :data:`STEP_TIMEOUT_BASE_S`); worker processes forked later inherit it."""
    _STEP_TIMEOUT["s"] = check_step_timeout(seconds)


def time_limit(steps, substeps, engine="fast", step_timeout=None) -> float:
    """The time limit [s] of one run of ``steps`` samples: ``step_timeout``, else the
    process's (:func:`set_step_timeout`), else the default rule (:data:`STEP_TIMEOUT_BASE_S`)."""
    from eha_analysis.infra import budget

    given = check_step_timeout(step_timeout, "step_timeout")
    given = _STEP_TIMEOUT["s"] if given is None else given
    if given is not None:
        return given
    est = budget.estimate("run", steps, substeps, engine)
    return STEP_TIMEOUT_BASE_S + STEP_TIMEOUT_FACTOR * est.seconds


def time_limit_message(exc) -> str:
    """The one-line error of a run past its time limit."""
    return (f"{exc} (the time limit of a user controller's run): its step function may never "
            "return; fix it, or give a longer limit with --step-timeout S (step_timeout=S)")


# ----------------------------------------------------------------------------- gains
_ALLOWED = {"positive": positive, "nonnegative": nonnegative,
            "any": lambda: anything("any finite number")}
#: The source of a user's gain (the paper's fields name the paper's section).
USER_SOURCE = "the controller's gains class"


def gain(default, unit, doc, allowed="positive"):
    """A gains field with its unit, meaning and allowed values: the field factory of the
    plant's parameters and the paper's gains (:func:`eha_analysis.core.fields.p`).

    ``allowed``: ``"positive"`` (default), ``"nonnegative"``, ``"any"`` or a
    ``(low, high)`` closed interval. A ``bool`` default makes a flag.
    """
    if isinstance(allowed, tuple):
        rule = between(*allowed)
    elif isinstance(allowed, str) and allowed in _ALLOWED:
        rule = _ALLOWED[allowed]()
    else:
        raise ParameterError(f"gain allowed = {allowed!r}: expected one of "
                             f"{', '.join(_ALLOWED)} or a (low, high) pair")
    return p(default, unit, USER_SOURCE, doc, rule)


def check_gains(obj, prefix="controller"):
    """Validate every :func:`gain` field of a gains dataclass (call it in ``__post_init__``).

    The parameter files' check (:func:`eha_analysis.core.fields.check_fields`): numbers
    must be finite and allowed (ints become floats); flags must be bools. Raises
    :class:`~eha_analysis.infra.errors.ParameterError` naming field, value, unit and
    what is allowed.
    """
    check_fields(obj, prefix)


def gains_table(gains) -> list[dict]:
    """The gains as rows ``{name, value, unit, doc}`` (observer gains included)."""
    rows = []
    for f in dataclasses.fields(gains):
        v = getattr(gains, f.name)
        if dataclasses.is_dataclass(v):
            rows += [{**r, "name": f"{f.name}.{r['name']}"} for r in _plain_rows(v)]
        else:
            rows.append({"name": f.name, "value": v, "unit": f.metadata.get("unit", ""),
                         "doc": f.metadata.get("doc", "")})
    return rows


def _plain_rows(obj):
    return [{"name": f.name, "value": getattr(obj, f.name), "unit": "", "doc": ""}
            for f in dataclasses.fields(obj)]


# ----------------------------------------------------------------------------- controller
def _zeros(cfg, gains, n):
    return np.zeros(n)


@dataclass(frozen=True)
class UserController:
    """A user's control law (see the module docstring for the step function's contract).

    Parameters
    ----------
    name : str
        Label of the runs, Table 2's extra row and the errors (not a paper name).
    gains : type
        Frozen dataclass of the gains (fields from :func:`gain`), defaults = the design.
    step : callable
        ``step(state, meas, ref, est, params, dt) -> (new_state, w)``; compiled
        with numba here if it is not already (``numba.njit``).
    parameters : callable
        ``parameters(cfg, gains) -> 1-D float array`` passed as ``params``;
        computed once per run in Python (it may design the law, e.g. solve a
        Riccati equation on the controller model ``cfg.controller_model``).
    n_states : int
        Length of the controller's state.
    state_names : tuple of str
        Names of the state components (recorded as signals ``u_<name>``);
        default ``s0, s1, ...``.
    state_units : tuple of str
        Their units (default empty).
    initial_state : callable, optional
        ``initial_state(cfg, gains) -> (n,) array`` at t = 0 (default zeros).
    uses_observers : bool
        Run the two ESOs of eqs. (8)-(9) (gains from ``gains.observer`` if the
        gains have that field, else the paper's) and pass their estimates.
    description : str
        One line for tables and ``--help``-like listings.
    """

    name: str
    gains: type
    step: Callable
    parameters: Callable
    n_states: int = 0
    state_names: tuple = ()
    state_units: tuple = ()
    initial_state: Callable | None = None
    uses_observers: bool = False
    description: str = ""
    spec: str = ""  # how it was found (set by resolve): module:NAME, /abs/file.py:NAME, entry

    def __post_init__(self):
        where = f"controller {self.name!r}"
        if not isinstance(self.name, str) or not self.name or any(c.isspace() for c in self.name):
            raise ControllerError(f"{where}: the name must be a non-empty string without spaces")
        if self.name in ALL_CONTROLLERS:
            raise ControllerError(f"{where}: a paper controller's name; choose another")
        if not (isinstance(self.gains, type) and dataclasses.is_dataclass(self.gains)
                and self.gains.__dataclass_params__.frozen):
            raise ControllerError(f"{where}: gains = {self.gains!r}: must be a frozen dataclass "
                                  "class (@dataclass(frozen=True))")
        for f in dataclasses.fields(self.gains):
            if "unit" not in f.metadata and not (f.name == "observer"):
                raise ControllerError(f"{where}: gains field {self.gains.__name__}.{f.name} has "
                                      "no unit: declare it with eha_analysis.simulation.user.gain")
        if isinstance(self.n_states, bool) or not isinstance(self.n_states, int) \
                or self.n_states < 0:
            raise ControllerError(f"{where}: n_states = {self.n_states!r}: must be a whole "
                                  "number >= 0")
        names = tuple(self.state_names) or tuple(f"s{i}" for i in range(self.n_states))
        if len(names) != self.n_states or len(set(names)) != len(names):
            raise ControllerError(f"{where}: state_names = {self.state_names!r}: need "
                                  f"{self.n_states} distinct names")
        object.__setattr__(self, "state_names", names)
        units = tuple(self.state_units) or ("",) * self.n_states
        if len(units) != self.n_states:
            raise ControllerError(f"{where}: state_units = {self.state_units!r}: need "
                                  f"{self.n_states} units")
        object.__setattr__(self, "state_units", units)
        if not callable(self.parameters):
            raise ControllerError(f"{where}: parameters = {self.parameters!r}: must be a "
                                  "function (cfg, gains) -> array")
        _check_signature(self.name, self.step)
        if _jit.enabled() and not hasattr(self.step, "py_func"):
            import numba  # a plain function: compile it here (both engines call this object)

            object.__setattr__(self, "step", numba.njit(self.step))

    # ---- gains and numbers of a run
    @property
    def label(self) -> str:
        """``NAME (spec)`` for messages."""
        return f"{self.name} ({self.spec})" if self.spec and self.spec != self.name else self.name

    def default_gains(self):
        """The gains dataclass with its defaults (validated)."""
        try:
            return self.gains()
        except ParameterError as exc:
            raise ParameterError(f"{self.name}: {exc}") from None

    def make_gains(self, overrides=None):
        """The default gains with a nested ``{field: value}`` mapping applied (validated)."""
        return with_overrides(self.name, self.default_gains(), overrides, "controller")

    def observer_gains(self, gains) -> ESOGains:
        """The ESOs' gains: ``gains.observer`` if present, else the paper's."""
        o = getattr(gains, "observer", None)
        return o if isinstance(o, ESOGains) else ESOGains()

    def parameter_vector(self, cfg: Config, gains) -> np.ndarray:
        """``parameters(cfg, gains)`` as a finite 1-D float64 array (errors name the controller)."""
        try:
            with running_user_code(f"controller {self.label}: parameters(cfg, gains)"):
                p = self.parameters(cfg, gains)
        except EHAError:
            raise
        except Exception as exc:  # the user's code
            raise ControllerError(f"controller {self.label}: parameters(cfg, gains) raised "
                                  f"{_exc_text(exc)}") from None
        try:
            p = np.ascontiguousarray(p, dtype=float)
        except (TypeError, ValueError):
            raise ControllerError(f"controller {self.label}: parameters(cfg, gains) returned "
                                  f"{type(p).__name__}: expected a 1-D array of numbers") from None
        if p.ndim != 1:
            raise ControllerError(f"controller {self.label}: parameters(cfg, gains) must be a "
                                  f"1-D array of numbers, got shape {p.shape}")
        if not np.all(np.isfinite(p)):
            bad = [i for i, v in enumerate(p) if not math.isfinite(v)]
            raise ControllerError(f"controller {self.label}: parameters(cfg, gains) has "
                                  f"non-finite entries at {bad}: {p[bad].tolist()}")
        if p.size == 0:
            p = np.zeros(1)  # numba needs a typed array; an unused entry
        return p

    def initial(self, cfg: Config, gains) -> np.ndarray:
        """The controller's state at t = 0, checked."""
        fn = self.initial_state or (lambda c, g: _zeros(c, g, self.n_states))
        try:
            with running_user_code(f"controller {self.label}: initial_state(cfg, gains)"):
                x = np.array(fn(cfg, gains), dtype=float).reshape(-1)
        except EHAError:
            raise
        except Exception as exc:
            raise ControllerError(f"controller {self.label}: initial_state(cfg, gains) raised "
                                  f"{_exc_text(exc)}") from None
        if x.shape != (self.n_states,) or not np.all(np.isfinite(x)):
            raise ControllerError(f"controller {self.label}: initial_state must return "
                                  f"{self.n_states} finite numbers, got {x.tolist()}")
        return x

    def state_labels(self) -> tuple:
        """The python-control block's state labels (``ctrl_u_<name>``)."""
        return tuple(f"ctrl_u_{n}" for n in self.state_names)

    def signal_names(self) -> tuple:
        """Names of the recorded controller states in a RunResult (``u_<name>``)."""
        return tuple(f"u_{n}" for n in self.state_names)


@contextmanager
def running_user_code(what: str):
    """Run a user's code (its module's import, ``parameters``, ``initial_state``, a step in
    Python) so that ``sys.exit(...)`` or ``os._exit(...)`` in it is a one-line
    :class:`ControllerError` naming ``what`` instead of the end of the command."""
    real_exit = os._exit

    def refuse(code=0, *args):
        raise _Exited(f"{what} called os._exit({code!r})")

    os._exit = refuse
    try:
        yield
    except _Exited as exc:
        raise ControllerError(f"{exc}; a controller's code must not end the process") from None
    except SystemExit as exc:
        raise ControllerError(f"{what} called sys.exit({exc.code!r}); a controller's code "
                              "must not end the process") from None
    finally:
        os._exit = real_exit


class _Exited(BaseException):
    """os._exit called by user code (a BaseException: the user's ``except Exception`` keeps
    out of its way, as it would for the real exit)."""


def _exc_text(exc) -> str:
    msg = " ".join(str(exc).split())
    return f"{type(exc).__name__}: {msg}" if msg else type(exc).__name__


def _check_signature(name, step):
    fn = getattr(step, "py_func", step)
    if not callable(fn):
        raise ControllerError(f"controller {name!r}: step = {step!r} is not a function")
    try:
        sig = inspect.signature(fn)
    except (TypeError, ValueError):
        return
    params = [p for p in sig.parameters.values()
              if p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD)]
    other = [p for p in sig.parameters.values() if p not in params]
    if len(params) != len(STEP_ARGS) or other:
        raise ControllerError(
            f"controller {name!r}: step{sig} has the wrong signature: expected "
            f"step({', '.join(STEP_ARGS)}) -> (new_state, w), 6 positional arguments")


# ----------------------------------------------------------------------------- checks
def check(ctrl: UserController, cfg: Config, gains, params=None, timeout=None) -> None:
    """Run the step once in plain Python on the run's first inputs; one-line errors.

    Catches an exception, a wrong return (not ``(array of n_states, number)``) or a
    non-finite output before the run, with the controller's name; a step that does not
    return within ``timeout`` [s] (default: :func:`time_limit` of one sample) too. The
    engines check every later sample themselves.
    """
    p = ctrl.parameter_vector(cfg, gains) if params is None else params
    c0 = ctrl.initial(cfg, gains)
    ref = np.array(reference(0.0, scenario_vector(cfg.scenario)), dtype=float)
    x1 = ref[0]
    meas = np.array([x1, 0.0, 0.0, cfg.plant.P_s0, cfg.plant.P_s0])
    limit = time_limit(1, 1) if timeout is None else timeout
    def once(stop):
        with running_user_code(f"controller {ctrl.label}: its step"):
            call_step(ctrl, ctrl_py(ctrl), c0, meas, ref, np.zeros(4), p, cfg.simulation.dt, 0.0)

    try:
        stops.run_stoppable(once, (), timeout=limit, python=True,
                            what=f"controller {ctrl.label}: its step in plain Python (the check "
                                 "before the run)")
    except stops.TimeLimitExceeded as exc:
        raise ControllerError(time_limit_message(exc)) from None


def nogil_step(ctrl: UserController, example=None):
    """The step compiled to release the GIL while it runs (the python-control block's:
    its run goes on in a helper thread, :func:`eha_analysis.infra.stops.run_stoppable`,
    which the main thread can abandon at the time limit). The user's options stay
    (``fastmath`` and the like), so the arithmetic, and the run, are bitwise the same.
    ``example``: arguments of a call, whose types it is compiled for at once (without
    running it), so that the compilation is not part of a run's time."""
    step = ctrl.step
    if not hasattr(step, "py_func") or step.targetoptions.get("nogil"):
        return step
    hit = _NOGIL.get(id(step))
    if hit is None or hit[0] is not step:
        import numba

        opts = {k: v for k, v in step.targetoptions.items() if k not in ("nopython", "cache")}
        # not cached on disk: numba's cache index does not tell nogil twins apart
        hit = _NOGIL[id(step)] = (step, numba.njit(**opts, nogil=True, cache=False)(step.py_func))
    if example is not None:
        import numba

        try:
            hit[1].compile(tuple(numba.typeof(a) for a in example))
        except Exception as exc:  # noqa: BLE001  numba cannot compile the user's code
            raise ControllerError(f"controller {ctrl.label}: step cannot be compiled: "
                                  f"{_exc_text(exc).splitlines()[0][:300]}") from None
    return hit[1]


_NOGIL: dict = {}


def ctrl_py(ctrl):
    """The step as plain Python (numba's ``py_func``), for :func:`check`."""
    return getattr(ctrl.step, "py_func", ctrl.step)


def call_step(ctrl, fn, state, meas, ref, est, params, dt, t):
    """``fn(state, meas, ref, est, params, dt)`` with every failure as a ControllerError.

    Returns (new_state float array, w float); used by :func:`check` and the
    python-control block, so both report the same text as the fast engine.
    """
    try:
        out = fn(state.copy(), meas, ref, est, params, dt)
    except EHAError:
        raise
    except Exception as exc:
        raise ControllerError(f"controller {ctrl.label}: step raised {_exc_text(exc)} at t = "
                              f"{t:.4f} s") from None
    if not (isinstance(out, tuple) and len(out) == 2):
        raise ControllerError(f"controller {ctrl.label}: step returned {type(out).__name__}: "
                              "expected the pair (new_state, w)")
    ns, w = out
    try:
        ns = np.asarray(ns, dtype=float)
        w = float(w)
    except (TypeError, ValueError):
        raise ControllerError(f"controller {ctrl.label}: step returned ({type(ns).__name__}, "
                              f"{type(w).__name__}): expected (array of {ctrl.n_states} numbers, "
                              "number)") from None
    if ns.shape != (ctrl.n_states,) or not isinstance(out[0], np.ndarray):
        raise ControllerError(f"controller {ctrl.label}: step returned a state of shape "
                              f"{np.shape(out[0])}: expected a float array of shape "
                              f"({ctrl.n_states},)")
    if not math.isfinite(w):
        raise ControllerError(nonfinite_message(ctrl.label, "w", w, t))
    if not np.all(np.isfinite(ns)):
        raise ControllerError(nonfinite_message(ctrl.label, "state", ns.tolist(), t))
    return ns, w


def nonfinite_message(label, what, value, t) -> str:
    """The one-line error of a non-finite output (both engines)."""
    if what == "w":
        return (f"controller {label}: step returned w = {value} at t = {t:.4f} s: the pump "
                "speed must be a finite number [rad/s]")
    return (f"controller {label}: step returned a non-finite state {value} at t = {t:.4f} s")
