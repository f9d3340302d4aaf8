r"""A python-control LTI system (``ct.StateSpace`` / ``ct.TransferFunction``) as a controller.

:func:`lti_controller` compiles an LTI controller into a
:class:`~eha_analysis.simulation.user.UserController` whose step is one matrix
update per sample::

    w_k     = C x_k + D v_k
    x_{k+1} = A x_k + B v_k

so every engine runs it through the user-controller mechanism: the fast engine in
its compiled loop, the python-control path in its controller block, both calling
the same compiled :func:`lti_step` on the same doubles (bitwise the same run).

Signals
-------
The controller's inputs ``v`` are taken by their python-control labels:

=========================  ==========================================================
``e``                      tracking error x_1d - y1 [m] (a SISO system with another
                           label, e.g. ``u[0]``, reads ``e`` too)
``y1 y2 y3 P1m P2m``       the measurements [m, m/s, N, Pa, Pa]
``x1d v1d a1d j1d``        the reference and its derivatives [m, m/s, m/s^2, m/s^3]
``x2h x4h x3h x5h``        the ESO estimates of eqs. (8)-(9) (the observers then run)
=========================  ==========================================================

It has one output, the pump speed ``w`` [rad/s] (held over the sample, clipped to
``w_max`` if one is given). A continuous system is discretised at the loop's sample
time by ``control.sample_system`` with ``method`` (default ``"zoh"``, python-control's
default; ``"tustin"``, ``"foh"``, ... as python-control allows); a discrete one must
have the loop's sample time (``dt=True``, unspecified, is taken as it). Its state
starts at zero. Poles outside the unit circle (after discretisation) are refused: such
a controller's state grows without bound whatever the plant does; an integrator's
z = 1 is allowed.
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
import re

import numpy as np

from eha_analysis.infra.errors import ParameterError
from eha_analysis.infra.jit import njit
from eha_analysis.simulation import user

#: Input labels an LTI controller may read, in the order of their codes in :func:`lti_step`.
INPUT_SIGNALS = ("e",) + user.MEAS_NAMES + ("x1d", "v1d", "a1d", "j1d") + user.EST_NAMES
#: The discretisation methods of ``control.sample_system`` accepted here.
METHODS = ("zoh", "foh", "tustin", "bilinear", "euler", "backward_diff", "impulse", "matched")
#: Poles with |z| above 1 + this are refused (round-off of an integrator's z = 1 passes).
UNSTABLE_TOL = 1e-9


@njit
def lti_step(state, meas, ref, est, params, dt):
    """One sample of the compiled LTI controller (layout of ``params``: :func:`pack`)."""
    n = int(params[0])
    m = int(params[1])
    a0 = 2
    b0 = a0 + n * n
    c0 = b0 + n * m
    d0 = c0 + n
    s0 = d0 + m
    v = np.empty(m)
    for j in range(m):
        code = int(params[s0 + j])
        if code == 0:
            v[j] = ref[0] - meas[0]
        elif code <= 5:
            v[j] = meas[code - 1]
        elif code <= 9:
            v[j] = ref[code - 6]
        else:
            v[j] = est[code - 10]
    w = 0.0
    for i in range(n):
        w += params[c0 + i] * state[i]
    for j in range(m):
        w += params[d0 + j] * v[j]
    new = np.empty(n)
    for i in range(n):
        acc = 0.0
        for k in range(n):
            acc += params[a0 + i * n + k] * state[k]
        for j in range(m):
            acc += params[b0 + i * m + j] * v[j]
        new[i] = acc
    return new, w


def pack(A, B, C, D, codes) -> np.ndarray:
    """The parameter vector of :func:`lti_step`: n, m, A, B (row-major), C, D, input codes."""
    n, m = B.shape
    return np.concatenate([[float(n), float(m)], A.reshape(-1), B.reshape(-1),
                           C.reshape(-1), D.reshape(-1), np.asarray(codes, dtype=float)])


def is_lti(obj) -> bool:
    """Whether ``obj`` is a python-control StateSpace or TransferFunction (without importing
    python-control when it is not loaded)."""
    import sys

    ct = sys.modules.get("control")
    return ct is not None and isinstance(obj, (ct.StateSpace, ct.TransferFunction))


def discrete(sys_, dt: float, method: str = "zoh"):
    """``sys_`` as a discrete StateSpace at ``dt`` [s] (checked; see the module docstring)."""
    import control as ct

    what = f"controller {getattr(sys_, 'name', '')!r}"
    if not is_lti(sys_):
        raise ParameterError(f"{what}: {type(sys_).__name__}: expected a control.StateSpace or "
                             "control.TransferFunction")
    if method not in METHODS:
        raise ParameterError(f"method = {method!r}: unknown (allowed: {', '.join(METHODS)})")
    if isinstance(sys_, ct.TransferFunction):
        for i in range(sys_.noutputs):
            for j in range(sys_.ninputs):
                num, den = np.trim_zeros(sys_.num[i][j]), np.trim_zeros(sys_.den[i][j], "f")
                if len(num) > len(den):
                    raise ParameterError(
                        f"{what}: transfer function {i},{j} is not proper (numerator degree "
                        f"{len(num) - 1} > denominator degree {len(den) - 1}): a sampled "
                        "controller needs degree(num) <= degree(den)")
        sys_ = ct.ss(sys_)
    if sys_.dt is None or sys_.isctime(strict=True):  # None: no timebase given, as continuous
        sys_ = ct.sample_system(sys_, dt, method=method)
    elif sys_.dt is not True and not math.isclose(float(sys_.dt), dt, rel_tol=1e-12):
        raise ParameterError(f"{what}: sample time dt = {sys_.dt!r} s: must be the loop's "
                             f"{dt:g} s (or continuous, dt = 0, to be discretised here)")
    return sys_


def input_codes(sys_) -> list:
    """Codes of ``sys_``'s inputs in :data:`INPUT_SIGNALS` (a SISO system reads ``e``)."""
    labels = list(sys_.input_labels)
    if len(labels) == 1 and labels[0] not in INPUT_SIGNALS:
        return [0]
    bad = [lab for lab in labels if lab not in INPUT_SIGNALS]
    if bad:
        raise ParameterError(
            f"controller {sys_.name!r}: input {bad[0]!r}: unknown signal (allowed: "
            f"{', '.join(INPUT_SIGNALS)}; a SISO system reads e = x1d - y1)")
    if len(set(labels)) != len(labels):
        raise ParameterError(f"controller {sys_.name!r}: inputs {labels}: each signal once")
    return [INPUT_SIGNALS.index(lab) for lab in labels]


def lti_controller(sys_, dt: float, method: str = "zoh", name=None) -> user.UserController:
    """The LTI system ``sys_`` as a registered user controller at sample time ``dt`` [s].

    Parameters
    ----------
    sys_ : control.StateSpace or control.TransferFunction
        Inputs by label (module docstring), one output ``w`` [rad/s].
    dt : float
        The loop's sample time [s] (``cfg.simulation.dt``).
    method : str
        Discretisation of a continuous system (``control.sample_system``), default ``zoh``.
    name : str, optional
        The runs' label (default: the system's name, or ``LTI``, with a digest of its
        matrices when another controller has that name).

    Returns
    -------
    UserController
        Registered: its name works wherever a controller name does (``simulate``,
        ``montecarlo``, ``controller_system``).

    Examples
    --------
    >>> import control as ct
    >>> from eha_analysis.simulation.lti import lti_controller
    >>> pi = ct.sample_system(ct.tf([2000.0, 2.0e4], [1.0, 0.0]), 0.001, name="PI")
    >>> uc = lti_controller(pi, 0.001)
    >>> uc.name, uc.n_states
    ('PI', 1)
    """
    d = discrete(sys_, float(dt), method)
    if d.noutputs != 1:
        raise ParameterError(f"controller {sys_.name!r}: {d.noutputs} outputs "
                             f"{list(d.output_labels)}: a controller has one output, the "
                             "pump speed w [rad/s]")
    codes = input_codes(d if d.input_labels == sys_.input_labels else sys_)
    A, B = np.asarray(d.A, float), np.asarray(d.B, float)
    C, D = np.asarray(d.C, float), np.asarray(d.D, float)
    for nm, M in (("A", A), ("B", B), ("C", C), ("D", D)):
        if not np.all(np.isfinite(M)):
            raise ParameterError(f"controller {sys_.name!r}: its {nm} matrix has non-finite "
                                 "entries")
    if A.size:
        z = np.linalg.eigvals(A)
        worst = z[np.argmax(np.abs(z))]
        if abs(worst) > 1.0 + UNSTABLE_TOL:
            raise ParameterError(
                f"controller {sys_.name!r}: unstable, a pole at z = {worst:.6g} (|z| = "
                f"{abs(worst):.6g} at dt = {dt:g} s): allowed are poles with |z| <= 1 (an "
                "integrator's z = 1 included)")
    params = pack(A, B, C, D, codes)
    digest = hashlib.sha256(params.tobytes()).hexdigest()[:8]
    base = name or _name_of(sys_)
    label = base
    old = user._BY_NAME.get(base)
    if old is not None and getattr(old, "spec", "") != f"lti:{digest}":
        label = f"{base}-{digest}"
    return _compiled(label, base, params, float(dt))


def _compiled(label: str, base: str, params: np.ndarray, dt: float) -> user.UserController:
    """The registered UserController of the packed LTI controller ``params`` (:func:`pack`).

    Its gains class pickles as the recipe ``(label, base, params, dt)``: unpickled in another
    process (a Dask worker, a spawned pool), a gains instance compiles and registers the same
    controller there first (:func:`_rebuilt_gains`), so a Monte Carlo study of an LTI
    controller runs wherever its tasks go."""
    digest = hashlib.sha256(params.tobytes()).hexdigest()[:8]
    old = user._BY_NAME.get(label)
    if old is not None and old.spec == f"lti:{digest}":
        return old
    recipe = (label, base, params, dt)
    gains_cls = dataclasses.make_dataclass(
        f"LTIGains_{digest}", [], frozen=True,
        namespace={"__module__": __name__,
                   "__reduce__": lambda self, r=recipe: (_rebuilt_gains, r)})
    n, m = int(params[0]), int(params[1])
    codes = [int(c) for c in params[params.size - m:]]
    est = any(c >= 10 for c in codes)
    labels = [INPUT_SIGNALS[c] for c in codes]
    uc = user.UserController(
        name=label, gains=gains_cls, step=lti_step,
        parameters=lambda cfg, g, p=params: p, n_states=n,
        state_names=tuple(f"lti{i}" for i in range(n)), uses_observers=est,
        description=f"LTI controller {base}: {n} states, inputs {', '.join(labels)}, "
                    f"dt = {dt:g} s", spec=f"lti:{digest}")
    return user.register(uc)


def _rebuilt_gains(label, base, params, dt):
    """A pickled LTI gains instance in a new process: its controller compiled, registered."""
    return _compiled(label, base, np.asarray(params, dtype=float), float(dt)).gains()


def _name_of(sys_) -> str:
    """The system's name if the user gave one (python-control's ``sys[3]`` is not), else LTI."""
    nm = str(getattr(sys_, "name", "") or "")
    if not nm or re.fullmatch(r"sys\[\d+\].*", nm):
        return "LTI"
    nm = re.sub(r"[^A-Za-z0-9_.-]+", "_", nm)
    return nm or "LTI"


def controller_name(controller, dt: float) -> str:
    """A controller argument as the name ``simulate`` resolves: LTI systems are compiled and
    registered (:func:`lti_controller`), a UserController registered; names pass."""
    if isinstance(controller, str):
        return controller
    if isinstance(controller, user.UserController):
        return user.register(controller).name
    if is_lti(controller):
        return lti_controller(controller, dt).name
    raise ParameterError(f"controller = {type(controller).__name__}: expected a controller "
                         "name, a UserController, or a control.StateSpace / "
                         "control.TransferFunction")


def __getattr__(name):
    """A registered LTI controller's gains class by its name (``LTIGains_<digest>``), so that
    its gains pickle (a Monte Carlo study's tasks) and a saved run's gains read back once
    the controller is registered in the process."""
    for cls in user._BY_GAINS:
        if cls.__name__ == name and cls.__module__ == __name__:
            return cls
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
