r"""The actuator as python-control blocks whose signals mean what they say.

For python-control users: every function returns a ``control`` system with named
signals, to wire with ``control.interconnect`` and simulate with
``control.input_output_response``, linearize with ``control.linearize``:

========================  ============================================================
:func:`plant_system`      the 5-state plant; inputs ``w, F, d1, d2`` are the plant's
                          whole inputs (nothing of the scenario is added inside);
                          continuous (``dt=0``) or sampled with RK4 sub-steps
:func:`scenario_system`   the paper scenario as a source block: load ``F``, mismatch
                          terms ``d1``, ``d2`` (the shock included in ``d2``) and the
                          reference ``x1d, v1d, a1d, j1d``
:func:`observer_system`   the two LESOs of eqs. (8)-(9), sampled
:func:`controller_system` a controller's law (paper names, user controllers, LTI systems)
:func:`closed_loop`       the sampled closed loop :func:`eha_analysis.simulation.run.simulate`
                          runs on its python-control path (bitwise the same run)
:func:`operating_point`   ``(xeq, ueq)`` at rest, off the valve's switching surface
========================  ============================================================

One source of truth: the plant blocks evaluate the right-hand side and the
outputs printed from :func:`eha_analysis.core.model.plant_equations`
(``plant_rhs``, ``plant_out``, the sample integrator ``plant_sample`` of
:mod:`eha_analysis.core.kernels`), as :mod:`eha_analysis.simulation.blocks` does.

Parameters
----------
The plant blocks declare every field of
:class:`~eha_analysis.core.params.PlantParams` as a python-control parameter with
the block's value, so ``params={"K_x": 1.0}`` given to
``control.input_output_response``, ``control.linearize`` or ``sys.dynamics``
overrides that field for the call (checked by the field's own rules). A name
that is neither a plant field nor a parameter another block of the same
interconnection declares is a one-line
:class:`~eha_analysis.infra.errors.ParameterError` naming it and listing the
allowed names (python-control itself would ignore it).

Linearization and the valve
---------------------------
``control.linearize`` of a continuous plant block uses the symbolic Jacobian
d rhs / d x of the valve branch the state selects (``plant_jacobian_mode``,
printed from the same equations), not python-control's one-sided difference,
whose 1e-6 step is 1e-12 of a pressure in Pa. The valve ties the compensator to
the rod side while g = P1 - P2 >= 0 (``valve_mode = 'pressure'``; g = x2 for
``'direction'``). On the switching surface g = 0 the plant is not
differentiable; the block then warns (:class:`SwitchingSurfaceWarning`) and
uses the branch the plant's own rule takes there, the rod side. At the
natural rest point (P1 = P2) a finite difference straddles both branches and
gives a hydraulic mode at 380 rad/s and a pole at +7.6e-3 rad/s instead of the
rod-side branch's 298 rad/s. :func:`operating_point` gives a rest point a
little off the surface on the side of the chosen motion direction.
"""

from __future__ import annotations

import dataclasses
import math
import sys
import warnings

import control as ct
import numpy as np

from eha_analysis.core import generated, variables
from eha_analysis.core.params import Config, PlantParams
from eha_analysis.core.scenario import (
    SCENARIO_FIELDS,
    d1,
    d2,
    load_force,
    reference,
    scenario_vector,
)
from eha_analysis.core.validate import DIRECTIONS, check_direction, check_position  # noqa: F401
from eha_analysis.infra.errors import ParameterError
from eha_analysis.simulation import stiffness
from eha_analysis.simulation.plant import (
    OUTPUT_NAMES,
    PlantModel,
    equilibrium_state,
    kernels,
    sane,
)

__all__ = ["PlantSystem", "SwitchingSurfaceWarning", "closed_loop", "controller_system",
           "observer_system", "operating_point", "plant_system", "scenario_system"]

#: The plant's parameters by name (python-control ``params``): every PlantParams field.
PLANT_FIELDS = tuple(f.name for f in dataclasses.fields(PlantParams))
#: The scenario block's outputs and their units.
SCENARIO_OUTPUTS = ("F", "d1", "d2", "x1d", "v1d", "a1d", "j1d")
SCENARIO_UNITS = ("N", "N", "N/s", "m", "m/s", "m/s^2", "m/s^3")
#: Pressure difference [Pa] by which :func:`operating_point` keeps off the switching surface.
SURFACE_MARGIN_PA = 1000.0


class SwitchingSurfaceWarning(UserWarning):
    """A linearization on the valve's switching surface (P1 = P2): one branch was used."""


def _quiet_scenario(sv):
    """The scenario vector with every plant input of the scenario off: the onset and the load
    switch never come (``t >= inf`` is false) and the shock is disabled, so the sample
    integrator's inputs are the block's inputs alone (``0.0 + F`` is F exactly)."""
    sv = np.array(sv, dtype=float)
    idx = {f: i for i, f in enumerate(SCENARIO_FIELDS)}
    sv[idx[("onset", "time")]] = math.inf
    sv[idx[("load", "t_switch")]] = math.inf
    sv[idx[("shock", "enabled")]] = 0.0
    return sv


class PlantSystem(ct.NonlinearIOSystem):
    """The plant as a :class:`control.NonlinearIOSystem` (see :func:`plant_system`).

    Attributes
    ----------
    plant : PlantParams
        The block's parameters (the defaults of its ``params``).
    """

    def __init__(self, cfg: Config, plant: PlantParams | None = None, dt=0, name="plant"):
        pm = PlantModel.from_config(cfg, plant)
        self.plant = pm.plant
        self._vectors = {(): pm.pvec}
        self._pvec = pm.pvec
        fn = generated.compiled()
        rhs, out = fn.plant_rhs, kernels()[2]
        if dt == 0:
            def upd(t, x, u, params):
                return np.array(rhs(np.asarray(x, float), np.asarray(u, float), self._pvec))
        else:
            st = stiffness.for_config(cfg, pm)
            self.stiffness = st
            step = kernels()[0]
            quiet = _quiet_scenario(pm.svec)
            nsub, nstiff, h = st.substeps, st.substeps_stiff, float(dt)

            def upd(t, x, u, params):
                xn = step(np.asarray(x, float), float(u[0]), np.asarray(u[1:4], float),
                          float(t), h, nsub, nstiff, self._pvec, quiet)
                if not sane(xn):
                    raise stiffness.diverged(pm, st, t, x, u[0], u[1:4], xn, name, False)
                return xn

        def outfcn(t, x, u, params):
            return out(np.asarray(x, float), self._pvec)

        super().__init__(upd, outfcn, inputs=list(variables.INPUT_NAMES),
                         states=list(variables.STATE_NAMES), outputs=list(OUTPUT_NAMES),
                         params={f: getattr(pm.plant, f) for f in PLANT_FIELDS}, dt=dt,
                         name=name)
        self.direct_feedthrough = False  # outputs are functions of the state

    # ----------------------------------------------------------------- parameters
    def _update_params(self, params):
        super()._update_params(params)
        cur = self._current_params
        unknown = set(cur) - set(PLANT_FIELDS)
        if unknown:
            unknown -= _declared_by_other_blocks(self)
            if unknown:
                name = sorted(unknown)[0]
                raise ParameterError(
                    f"params[{name!r}]: not a parameter of the plant block {self.name!r} "
                    f"(allowed: {', '.join(PLANT_FIELDS)})")
        over = tuple((f, cur[f]) for f in PLANT_FIELDS if cur[f] is not self.params[f]
                     and cur[f] != self.params[f])
        vec = self._vectors.get(over)
        if vec is None:
            try:
                pp = dataclasses.replace(self.plant, **dict(over))
            except ParameterError as exc:
                raise ParameterError(f"params: {exc}") from None
            except (TypeError, ValueError) as exc:
                raise ParameterError(f"params {dict(over)!r}: {exc}") from None
            vec = self._vectors[over] = variables.param_vector(pp)
        self._pvec = vec

    def plant_params(self, params=None) -> PlantParams:
        """The PlantParams a call with ``params`` uses (validated)."""
        self._update_params(params)
        over = {f: self._current_params[f] for f in PLANT_FIELDS}
        return dataclasses.replace(self.plant, **over)

    # ----------------------------------------------------------------- linearization
    def linearize(self, x0, u0=None, t=0, params=None, eps=1e-6, copy_names=False, **kwargs):
        """The linearization at (x0, u0) as a StateSpace (:func:`control.linearize`).

        Continuous blocks: A is the symbolic Jacobian of the valve branch ``x0``
        selects (the module docstring; on the switching surface a
        :class:`SwitchingSurfaceWarning` names the branch used); B and C are exact
        differences of functions affine in u (B) and of the outputs (C). Sampled
        blocks: python-control's difference of the sample map (``eps``), with the same
        warning on the surface.
        """
        if isinstance(x0, ct.OperatingPoint):
            x0, u0 = x0.states, x0.inputs if u0 is None else u0
        x = np.array(x0, dtype=float).reshape(-1)
        u = np.zeros(4) if u0 is None else np.array(u0, dtype=float).reshape(-1)
        if x.shape != (5,) or u.shape != (4,):
            raise ParameterError(f"linearize: x0 of shape {x.shape} and u0 of shape {u.shape}: "
                                 "expected 5 states (x1, x2, P1, P2, xc) and 4 inputs (w, F, "
                                 "d1, d2)")
        self._update_params(params)
        p = self._pvec
        fn = generated.compiled()
        rod = _branch(fn, x, p, self.plant)
        if not self.isctime():
            return super().linearize(x, u, t=t, params=params, eps=eps, copy_names=copy_names,
                                     **kwargs)
        A = np.array(fn.plant_jacobian_mode(x, u, p, rod), dtype=float).reshape(5, 5)
        B = np.empty((5, 4))
        for j in range(4):  # the rates are affine in the inputs: the difference is exact
            up, um = u.copy(), u.copy()
            up[j] += 1.0
            um[j] -= 1.0
            B[:, j] = 0.5 * (np.array(fn.plant_rhs_mode(x, up, p, rod))
                             - np.array(fn.plant_rhs_mode(x, um, p, rod)))
        C = np.zeros((7, 5))
        for i, k in enumerate((0, 1, None, 2, 3, 4, None)):
            if k is not None:
                C[i, k] = 1.0
        for j, h in enumerate((1e-3, 1e-3, 1e3, 1e3, 1e-3)):  # x3 is linear in P1, P2
            xp, xm = x.copy(), x.copy()
            xp[j] += h
            xm[j] -= h
            C[2, j] = (fn.plant_out(xp, p)[0] - fn.plant_out(xm, p)[0]) / (2.0 * h)
        C[6] = A[4]  # xc_dot is the rate of the state xc
        lin = ct.StateSpace(A, B, C, np.zeros((7, 4)), self.dt, remove_useless_states=False)
        if copy_names:
            lin._copy_names(self, prefix_suffix_name="linearized")
        return ct.StateSpace(lin, **kwargs)


def _declared_by_other_blocks(sys_):
    """Parameter names other blocks of the interconnections that are now updating ``sys_``'s
    parameters declare (python-control hands every block the merged ``params``)."""
    names = set()
    frame = sys._getframe(2)
    while frame is not None:
        obj = frame.f_locals.get("self")
        if frame.f_code.co_name == "_update_params" and isinstance(obj, ct.InterconnectedSystem):
            names |= set(obj.params)
            for s in obj.syslist:
                if s is not sys_:
                    names |= set(s.params)
        frame = frame.f_back
    return names


def _branch(fn, x, p, plant) -> float:
    """The valve branch (1.0 rod side, 0.0 head side) at state ``x``; a warning on the surface."""
    g = float(fn.valve_switch(x, p)[0])
    if g == 0.0:
        what = "P1 = P2" if plant.valve_mode == "pressure" else "x2 = 0"
        warnings.warn(
            f"linearizing the plant on the valve's switching surface ({what} at x1 = "
            f"{x[0]:g} m): used the rod-side branch (compensator tied to the rod side, the "
            "plant's rule at g = 0; eha.linearize(direction='extend')); "
            "eha.operating_point(cfg, x1, direction=...) gives a point off the surface",
            SwitchingSurfaceWarning, stacklevel=4)
    return 1.0 if g >= 0.0 else 0.0


def plant_system(cfg: Config, plant: PlantParams | None = None, dt=0, name="plant"):
    """The plant as a python-control system whose inputs are its whole inputs.

    Parameters
    ----------
    cfg : Config
        Parameter set (``cfg.plant``; the sampled block's sub-steps from
        ``cfg.simulation`` and the plant's stiffness, as the closed loop's).
    plant : PlantParams, optional
        Plant parameters instead of ``cfg.plant``.
    dt : float
        0 (default): continuous, ``updfcn`` returns dx/dt. A sample time [s]: the
        sampled-data block, one RK4-integrated sample per update with every input
        held over the sample (zero-order hold; :func:`eha_analysis.core.kernels.plant_sample`).
    name : str
        System name.

    Returns
    -------
    PlantSystem
        Inputs ``w`` [rad/s], ``F`` [N] (external load), ``d1`` [N], ``d2`` [N/s];
        states ``x1`` [m], ``x2`` [m/s], ``P1``, ``P2`` [Pa], ``xc`` [m]; outputs
        ``x1, x2, x3`` [N], ``P1, P2, xc, xc_dot`` [m/s]
        (:mod:`eha_analysis.simulation.plant`). ``params``: every PlantParams field.
        Nothing of the scenario is added inside: feed it from :func:`scenario_system`.

    Examples
    --------
    >>> import control as ct, numpy as np
    >>> import eha_analysis as eha
    >>> from eha_analysis.simulation.pcontrol import plant_system
    >>> cfg = eha.load()
    >>> sys = plant_system(cfg)
    >>> x0 = [0.05, 0.0, cfg.plant.P_s0, cfg.plant.P_s0, 0.0]
    >>> bool(sys.dynamics(2.5, x0, [0, 0, 0, 0])[1] == 0.0)   # no input, no force
    True
    """
    if not (isinstance(dt, (int, float)) and not isinstance(dt, bool) and math.isfinite(dt)
            and dt >= 0):
        raise ParameterError(f"dt = {dt!r}: must be 0 (continuous) or a sample time > 0 [s]")
    return PlantSystem(cfg, plant, dt, name)


def scenario_system(cfg: Config, dt=None, name="scenario"):
    """The paper scenario as a python-control source block (no inputs).

    Outputs ``F`` [N] (external load F(t)), ``d1`` [N] and ``d2`` [N/s] (the model
    mismatch terms Delta d~_1, Delta d~_2; ``d2`` includes the shock when
    ``scenario.shock.enabled``), and the reference ``x1d`` [m], ``v1d`` [m/s],
    ``a1d`` [m/s^2], ``j1d`` [m/s^3] (:mod:`eha_analysis.core.scenario`): connect
    ``F, d1, d2`` to :func:`plant_system`'s inputs of the same names.

    ``dt=None`` (default) is a static block that joins a continuous or a sampled loop.
    In a sampled loop the plant holds the scenario's values over each sample, whereas
    :func:`eha_analysis.simulation.run.simulate` evaluates them at the RK4 stage times
    and ends a sub-step at the onset and the load switch: the two runs differ by the
    hold (measured for a PI loop in ``examples/python_control_blocks.py``).

    Parameters
    ----------
    cfg : Config
        The scenario (``cfg.scenario``: load, mismatch terms, shock, trajectory).
    dt : float, optional
        Sample time of the block [s] (default None: a static block).
    name : str
        System name (default ``scenario``).

    Returns
    -------
    control.NonlinearIOSystem
        No inputs, no states; outputs ``F, d1, d2, x1d, v1d, a1d, j1d``.

    Examples
    --------
    >>> import eha_analysis as eha
    >>> from eha_analysis.simulation.pcontrol import scenario_system
    >>> sc = scenario_system(eha.load())
    >>> round(float(sc.output(2.5, [], [])[0]), 2)   # F(2.5 s) [N]
    57.29
    """
    sv = scenario_vector(cfg.scenario)

    def out(t, x, u, params):
        t = float(t)
        return np.array([load_force(t, sv), d1(t, sv), d2(t, sv), *reference(t, sv)])

    sys_ = ct.nlsys(None, out, inputs=0, outputs=list(SCENARIO_OUTPUTS), name=name, dt=dt)
    sys_.direct_feedthrough = False  # no inputs
    return sys_


def observer_system(cfg: Config, gains=None, name="observers"):
    """The two linear ESOs of eqs. (8)-(9) as one sampled python-control system.

    Parameters
    ----------
    cfg : Config
        ``cfg.controller_model`` (the controller's copy of the plant) and the sample time.
    gains : ESOGains, optional
        Observer gains (default: the paper's, :class:`~eha_analysis.simulation.observers.ESOGains`).
    name : str
        System name (default ``observers``).

    Returns
    -------
    control.InterconnectedSystem
        Inputs ``y1`` [m], ``y2`` [m/s], ``y3`` [N], ``w`` [rad/s]; outputs (= states)
        ``x2h`` [m/s], ``x4h`` [N/kg], ``x3h`` [N], ``x5h`` [N/s]; ``dt = cfg.simulation.dt``.

    Examples
    --------
    >>> import eha_analysis as eha
    >>> from eha_analysis.simulation.pcontrol import observer_system
    >>> obs = observer_system(eha.load())
    >>> list(obs.input_labels), obs.nstates, obs.dt
    (['y1', 'y2', 'y3', 'w'], 4, 0.001)
    """
    from eha_analysis.simulation.blocks import eso_blocks
    from eha_analysis.simulation.observers import ESOGains

    g = ESOGains() if gains is None else gains
    if not isinstance(g, ESOGains):
        raise ParameterError(f"gains = {type(g).__name__}: expected ESOGains (or None)")
    load, comp = eso_blocks(cfg, g)
    sys_ = ct.interconnect([load, comp], inputs=["y1", "y2", "y3", "w"],
                           outputs=["x2h", "x4h", "x3h", "x5h"], name=name,
                           dt=cfg.simulation.dt)
    sys_.direct_feedthrough = False  # outputs are the observers' states
    return sys_


def controller_system(cfg: Config, controller="C1-high", gains=None, w_max=None):
    """A controller's law as a python-control system with output ``w`` [rad/s].

    Parameters
    ----------
    cfg : Config
        Controller model copy, scenario (its reference is generated from ``t``
        inside) and sample time.
    controller : str, control.StateSpace or control.TransferFunction
        A paper name (``"C1-high"``, ...), a user controller, or an LTI system
        (:func:`eha_analysis.simulation.lti.lti_controller`).
    gains : optional
        The controller's gains (default: the paper's / its defaults).
    w_max : float, optional
        Speed limit [rad/s] on the output.

    Returns
    -------
    control.NonlinearIOSystem
        Inputs: C1/C2 ``y1, y2, y3, x4h, x5h``; C4 ``y1, y2``; C5 ``y1``; user and
        LTI controllers ``y1, y2, y3, P1m, P2m`` (and ``x2h, x4h, x3h, x5h`` if they use
        the observers). Output ``w``.

    Examples
    --------
    >>> import eha_analysis as eha
    >>> from eha_analysis.simulation.pcontrol import controller_system
    >>> c4 = controller_system(eha.load(), "C4")
    >>> list(c4.input_labels), list(c4.output_labels)
    (['y1', 'y2'], ['w'])
    """
    from eha_analysis.simulation.blocks import controller_block
    from eha_analysis.simulation.controllers import check_gains, paper_gains

    name = _controller_name(cfg, controller)
    check_gains(name, gains)
    return controller_block(cfg, paper_gains(name) if gains is None else gains, w_max)


def _controller_name(cfg, controller):
    """A controller argument as a name ``simulate`` knows (an LTI system is registered)."""
    from eha_analysis.simulation import lti

    if lti.is_lti(controller):
        return lti.lti_controller(controller, cfg.simulation.dt).name
    return controller


def closed_loop(cfg: Config, controller="C1-high", gains=None, sensor=None, w_max=None,
                torque_limit=None):
    """The sampled closed loop that :func:`~eha_analysis.simulation.run.simulate` runs on its
    python-control path, as one ``control`` system.

    Plant (RK4 sub-steps, the scenario's load and mismatch terms evaluated at the stage
    times inside it, as the fast engine does), sensor, observers (C1/C2 and user
    controllers that use them) and controller; dt = ``cfg.simulation.dt``.

    Parameters
    ----------
    cfg : Config
        Plant, controller model copy, scenario and sample time / sub-steps.
    controller : str, UserController, control.StateSpace or control.TransferFunction
        A paper name (default ``C1-high``), a user controller or an LTI controller (as
        :func:`eha_analysis.simulation.run.simulate` takes them).
    gains : optional
        The controller's gains (default: the paper's / its defaults).
    sensor : SensorParams, optional
        Noise, quantization and seed (default: ideal sensors).
    w_max : float, optional
        Motor speed limit [rad/s] (default: none, as in the paper).
    torque_limit : TorqueLimit, optional
        The motor's peak torque and inertia between the controller and the plant
        (default: none).

    Returns
    -------
    control.InterconnectedSystem
        Inputs ``F_extra`` [N], ``d1_extra`` [N], ``d2_extra`` [N/s]: added to the
        scenario's load and mismatch terms (zero for the paper's run). Outputs: the plant's,
        ``w``, the measurements ``y1, y2, y3, P1m, P2m`` and the ESO estimates. Attribute
        ``x0``: the state at t = 0. ``control.input_output_response(loop, T, 0, loop.x0,
        t_eval=T)`` over ``T = arange(n + 1) * dt`` gives the samples of ``simulate(cfg,
        controller, engine="python-control")`` bitwise.

    Examples
    --------
    >>> import control as ct, numpy as np, eha_analysis as eha
    >>> from eha_analysis.simulation.pcontrol import closed_loop
    >>> cfg = eha.load()
    >>> loop = closed_loop(cfg, "C2")
    >>> T = np.arange(101) * cfg.simulation.dt
    >>> resp = ct.input_output_response(loop, T, 0, loop.x0, t_eval=T)
    >>> run = eha.simulate(cfg, "C2", duration=0.1)
    >>> bool(np.array_equal(resp.outputs[0], run.signals["x1"]))
    True
    """
    from eha_analysis.simulation.closedloop import build_loop, initial_loop_state
    from eha_analysis.simulation.controllers import paper_gains
    from eha_analysis.simulation.initial import check_run
    from eha_analysis.simulation.sensors import SensorParams

    name = _controller_name(cfg, controller)
    sensor = SensorParams() if sensor is None else sensor
    check_run(cfg, name, gains, sensor, w_max, torque_limit)
    g = paper_gains(name) if gains is None else gains
    loop = build_loop(cfg, g, sensor, w_max, name, torque_limit=torque_limit)
    loop.set_inputs(["F_extra", "d1_extra", "d2_extra"])
    loop.x0 = initial_loop_state(cfg, loop, g)
    return loop


class OperatingPoint(tuple):
    """``(xeq, ueq)`` for ``control.linearize(sys, *op)``, with what it means.

    Attributes
    ----------
    states, inputs : numpy.ndarray
        xeq (x1 [m], x2 [m/s], P1, P2 [Pa], xc [m]) and ueq (w [rad/s], F [N], d1 [N],
        d2 [N/s]).
    direction : str
        'extend' (rod-side branch) or 'retract' (head-side branch).
    force : float
        The load force held [N].
    """

    def __new__(cls, states, inputs, direction, force):
        obj = super().__new__(cls, (states, inputs))
        obj.states, obj.inputs, obj.direction, obj.force = states, inputs, direction, force
        return obj


def operating_point(cfg: Config, x1: float, direction: str = "extend", force=None,
                    margin_Pa: float = SURFACE_MARGIN_PA) -> OperatingPoint:
    """A rest point of the plant off the valve's switching surface, for ``control.linearize``.

    Parameters
    ----------
    cfg : Config or PlantParams
        Parameter set.
    x1 : float
        Piston position [m], inside [0, stroke].
    direction : str
        'extend' (default: the compensator tied to the rod side, P1 > P2) or 'retract'
        (head side, P2 > P1): the valve branch eha.linearize's ``direction`` selects.
    force : float, optional
        The load force held [N] (F of ``ueq``). Default: the small force that puts the
        pressure difference ``margin_Pa`` on the ``direction`` side of the surface
        (2.38 N for the paper preset at 1 kPa), so that the poles are those of
        :func:`eha_analysis.analysis.linear.linearize` at zero load to about 1e-9
        relative. Given, it must put the point on ``direction``'s side.
    margin_Pa : float
        Distance from the surface [Pa] of the default point (> 0).

    Returns
    -------
    OperatingPoint
        A pair ``(xeq, ueq)``: at rest (x2 = 0, w = 0), the chamber tied to the
        compensator at its pressure (``equilibrium_state``).

    Examples
    --------
    >>> import control as ct, numpy as np, eha_analysis as eha
    >>> from eha_analysis.simulation.pcontrol import operating_point, plant_system
    >>> cfg = eha.load()
    >>> lin = ct.linearize(plant_system(cfg), *operating_point(cfg, x1=0.15))
    >>> round(float(max(abs(lin.poles().imag))), 2)
    294.85
    """
    plant = cfg.plant if isinstance(cfg, Config) else cfg
    if not isinstance(plant, PlantParams):
        raise ParameterError(f"cfg = {type(cfg).__name__}: expected a Config or PlantParams")
    pos = check_position(x1, plant, "x1 =")
    check_direction(direction, "direction =")
    if not (isinstance(margin_Pa, (int, float)) and math.isfinite(margin_Pa) and margin_Pa > 0):
        raise ParameterError(f"margin_Pa = {margin_Pa!r}: must be a finite number > 0 [Pa]")
    ext = direction == "extend"
    dp, A1, A2 = plant.dp_c0, plant.A_1, plant.A_2
    if force is None:
        # equilibrium_state: P1 - P2 = F/A1 - dp (A1 - A2)/A1 (rod side tied), and
        # P2 - P1 = (dp (A1 - A2) - F)/A2 (head side tied)
        f = A1 * margin_Pa + dp * (A1 - A2) if ext else dp * (A1 - A2) - A2 * margin_Pa
    else:
        try:
            f = float(force)
        except (TypeError, ValueError):
            raise ParameterError(f"force = {force!r}: not a number (a force in N)") from None
        if not math.isfinite(f):
            raise ParameterError(f"force = {force!r}: must be a finite number [N]")
    x = np.asarray(equilibrium_state(plant, pos, f), dtype=float)
    if plant.valve_mode == "direction":
        # the valve follows the motion: a rest point is on its surface x2 = 0; a creep
        # of 1e-9 m/s selects the branch
        x[1] = 1e-9 if ext else -1e-9
    g = x[2] - x[3] if plant.valve_mode == "pressure" else x[1]
    if (g > 0) != ext or g == 0:
        raise ParameterError(f"force = {force!r} N at x1 = {pos:g} m puts P1 - P2 = {g:.6g} Pa: "
                             f"not on the {direction} side of the valve's switching surface "
                             f"(allowed: a force with P1 {'>' if ext else '<'} P2, or None)")
    return OperatingPoint(x, np.array([0.0, f, 0.0, 0.0]), direction, f)
