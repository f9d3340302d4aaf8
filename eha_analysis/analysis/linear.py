r"""Linear analysis of the EHA: symbolic linearization, transfer functions, Bode, loop margins.

Everything here is derived from the one definition of the equations in
:mod:`eha_analysis.core.model` (``plant_equations()`` and
``control_model_equations()``) by ``sympy.Matrix.jacobian``; no equation is
typed a second time.

Two linear models
-----------------
``control``
    Eq. (6) in (x1, x2, x3) with inputs (w, F, gamma), leakage phi left out
    (as :func:`eha_analysis.core.model.control_model_equations` defines it). Its
    transfer functions have the closed form (derived symbolically by
    :func:`closed_form`, not typed)

    .. math::

       \frac{X_1}{W} = \frac{\beta(x_1) D_p}{s\,(m_L s^2 + B_m s + \alpha(x_1))},\qquad
       \omega_h = \sqrt{\alpha/m_L},\quad \zeta_h = \frac{B_m}{2\sqrt{\alpha m_L}},

    with the hydraulic stiffness :math:`K_h = \alpha(x_1)` [N/m]. gamma is an
    *input* of this model, so the motion direction does not change its
    transfer functions; the direction only selects gamma's branch, whose
    coefficient ``d gamma / d x_c'`` [N/m] is reported alongside.
``full``
    The 5-state simulation plant (x1, x2, P1, P2, xc; inputs w, F, d1, d2)
    including the pressure-operated valve, the compensator, the leakage and
    (inactive inside the stroke) the end stops and relief valves.

Operating points and the Piecewise branches
-------------------------------------------
An operating point is the piston **at rest** (x2 = 0, w = 0) at position
``x1`` holding a load force ``force`` [N] (F + d1), with the state of
:func:`eha_analysis.simulation.plant.equilibrium_state`: the chamber tied to the
compensator at the sea pressure (x_c = 0), the other carrying the load.
That is an exact equilibrium without leakage; with the default leakage the
pressures drift on a time scale of hours (the residual rate is reported in
:attr:`OperatingPoint.residual`) and the Jacobian is taken at that point
anyway (a frozen-time linearization).

The ``Piecewise`` expressions are resolved as follows:

* **Valve** (which chamber the compensator is tied to): the plant equations
  are built with the valve state held (``plant_equations(rod=1)``:
  ``direction='extend'``, rod side tied, the paper's eq. (3), s = 1; or
  ``rod=0``: ``'retract'``, head side tied, eq. (4), s = 0) *before*
  differentiating, so the Jacobian is that of one branch. Whether the
  plant's own valve rule picks the same branch at the operating point is
  reported (:attr:`OperatingPoint.valve_rule`: ``agrees``, ``boundary`` or
  ``disagrees``). With the default pressure-operated valve and zero load the
  two pressures are equal, i.e. the operating point lies *on* the switching
  surface: both branches are then one-sided linearizations, and we take the
  one the motion direction selects. A cross-check against simulation needs a
  loaded point (force > 0 for 'extend', < 0 for 'retract').
* **End stops and relief valves** stay symbolic in the Jacobian and are
  resolved by the numeric operating point (inside the stroke [0, stroke] and
  below the cracking pressure they contribute nothing; ``Heaviside`` of the
  relief valves is evaluated with H(0) = 1/2).

Units and scaling
-----------------
Matrices are in SI (states m, m/s, Pa, Pa, m). The A matrix then spans
about 20 decades; :meth:`LinearModel.ss` can return a state-scaled
realization (pressures in MPa) which is used for poles, zeros, frequency
responses and discretization. Transfer functions are built from poles,
zeros and one frequency-response value (``zpk``), not by ``ss2tf`` whose
round-off coefficients DESIGN.md warns about.

Limits
------
* At x1 = 0 or x1 = stroke the Jacobian is the one with the end stops
  inactive (a one-sided linearization).
* Modes slower than :data:`SLOW_MODE_RAD_S` (the leakage's pressure-level
  mode) are reported as computed but are round-off dominated; they are
  treated as at the origin for DC/velocity gains and skipped when picking the
  hydraulic mode.
"""

from __future__ import annotations

import dataclasses
import inspect
import math
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

import control as ct
import numpy as np
import sympy as sp

from eha_analysis.core import generated, model, variables
from eha_analysis.core.params import Config, PlantParams
from eha_analysis.core.validate import check_number, rebuilt, shown
from eha_analysis.infra import gencache
from eha_analysis.infra.errors import ParameterError
from eha_analysis.simulation.plant import equilibrium_state

DIRECTIONS = ("extend", "retract")


MODELS = ("control", "full")


#: Signals of the full model's outputs (as the plant block): x1, x2, x3, P1, P2, xc, xc_dot.
FULL_OUTPUTS = ("x1", "x2", "x3", "P1", "P2", "xc", "xc_dot")


FULL_OUTPUT_UNITS = ("m", "m/s", "N", "Pa", "Pa", "m", "m/s")


CONTROL_STATES = ("x1", "x2", "x3")


CONTROL_INPUTS = ("w", "F", "gamma")


CONTROL_UNITS = ("m", "m/s", "N")


#: Poles and zeros below this magnitude [rad/s] (time constants above ~3 h) count as at the
#: origin for DC and velocity gains. With leakage the full plant's pressure-level mode (the
#: compensator fixes the pressure level of the tied chamber) sits there; it is a near-double
#: eigenvalue at zero with the position integrator, so its computed value (1e-7..1e-5 rad/s)
#: is round-off dominated.
SLOW_MODE_RAD_S = 1.0e-4


#: State scaling used for numerics (x_SI = S x_scaled): pressures in MPa.
FULL_SCALE = np.array([1.0, 1.0, 1.0e6, 1.0e6, 1.0])


def check_position(position, plant: PlantParams, option="--position"):
    """Raise :class:`ParameterError` unless 0 <= position <= stroke [m]."""
    try:
        x = float(position)
    except (TypeError, ValueError):
        raise ParameterError(f"{option} {position!r}: not a number (a position in m)") from None
    if not (math.isfinite(x) and 0.0 <= x <= plant.stroke):
        raise ParameterError(f"{option} {position!r}: must be inside the stroke "
                             f"[0, {plant.stroke:g}] m")
    return x


def check_direction(direction, option="--direction"):
    """Raise :class:`ParameterError` unless direction is 'extend' or 'retract'."""
    if direction not in DIRECTIONS:
        raise ParameterError(f"{option} {direction!r}: unknown (allowed: {', '.join(DIRECTIONS)})")
    return direction


def check_force(force, plant: PlantParams, option="force") -> float:
    """The load force [N] held at a rest point: a finite number within the force the
    cylinder holds with the relief valves at their setting, +-dP_relief x max(A_1, A_2)
    (50 kN at the paper's values); beyond it there is no rest point (the relief valves
    open), and a force of 1e82 N left the full model's Jacobian non-finite (LinAlgError)."""
    f = check_number(force, option, unit="N")
    hold = plant.dP_relief * max(plant.A_1, plant.A_2)
    if abs(f) > hold:
        raise ParameterError(f"{shown(option, force)}: must be within +-{hold:.4g} N, the force the cylinder "
                             f"holds at rest with the relief valves at plant.dP_relief = "
                             f"{plant.dP_relief:g} Pa (beyond it the valves open: no rest point)")
    return f


def check_model(name, option="--model"):
    """Raise :class:`ParameterError` unless name is 'control' or 'full'."""
    if name not in MODELS:
        raise ParameterError(f"{option} {name!r}: unknown (allowed: {', '.join(MODELS)})")
    return name


def rod_side_of(direction) -> bool:
    """Valve branch of a motion direction: 'extend' -> rod side tied (s = 1), 'retract' -> head."""
    return check_direction(direction, "direction") == "extend"


@lru_cache(maxsize=None)
def full_jacobians(rod_side: bool):
    """Symbolic Jacobians of the simulation plant with the valve branch fixed.

    Parameters
    ----------
    rod_side : bool
        True: compensator tied to the rod side (s = 1); False: head side.

    Returns
    -------
    A, B, C, D : sympy.Matrix
        d rhs/d X (5x5), d rhs/d U (5x4), d y/d X (7x5), d y/d U (7x4), with
        y = (x1, x2, x3, P1, P2, xc, xc_dot). End-stop and relief terms remain
        as Piecewise/Heaviside of the state.
    """
    rhs, aux = model.plant_equations(rod=sp.Integer(1 if rod_side else 0))
    X, U = sp.Matrix(model.X), sp.Matrix(model.U)
    vbp = model.SYM["valve_by_pressure"]
    if rhs.has(vbp) or aux[:2, :].has(vbp):  # pragma: no cover - guards a model change
        raise RuntimeError("valve condition not found in plant_equations(); the branch "
                           "substitution of linear.full_jacobians needs updating")
    y = sp.Matrix([X[0], X[1], aux[0], X[2], X[3], X[4], aux[1]])
    return rhs.jacobian(X), rhs.jacobian(U), y.jacobian(X), y.jacobian(U)


def _lambdify_full(rod_side: bool):
    A, B, C, D = full_jacobians(rod_side)
    return sp.lambdify((model.X, model.U, model.P), [A, B, C, D], modules="numpy", cse=True)


def _lambdify_control():
    states, inputs, A, B = control_jacobians()
    return sp.lambdify((states, inputs, model.P), [A, B], modules="numpy", cse=True)


#: The namespace sympy's lambdify gives numpy code, as a module header.
_LAMBDIFY_HEADER = ("import numpy\nfrom numpy import *\nfrom numpy.linalg import *\n"
                    "from functools import reduce\n")
#: The Jacobians' functions in the cached module, by name.
_JACOBIANS = {"full_jacobians_rod": lambda: _lambdify_full(True),
              "full_jacobians_head": lambda: _lambdify_full(False),
              "control_jacobians": _lambdify_control}


def _jacobian_sources() -> list:
    """The lambdified Jacobians' source, each renamed, checked to resolve every global name
    to the object lambdify gave it (so the cached module computes bitwise the same)."""
    ns: dict = {}
    exec(_LAMBDIFY_HEADER, ns)  # noqa: S102 - our own constant header
    out = []
    for name, make in _JACOBIANS.items():
        fn = make()
        for g in fn.__code__.co_names:
            if g in fn.__globals__ and ns.get(g) is not fn.__globals__[g]:  # pragma: no cover
                raise RuntimeError(f"lambdify's {g!r} is not the header's; update "
                                   "linear._LAMBDIFY_HEADER")
        out.append(inspect.getsource(fn).replace("def _lambdifygenerated(", f"def {name}(", 1))
    return out


@lru_cache(maxsize=None)
def _jacobian_module():
    """The numeric Jacobians (sympy's lambdify of :func:`full_jacobians` and
    :func:`control_jacobians`) from the generated-module cache: the symbolic derivation
    runs once per cache key instead of once per process (three linearizations in a fresh
    process: 1.7-1.9 s with it, 0.46 s from the cache, measured). The key covers the model's
    files, this file and the parameter order, as the compiled model's does."""
    return gencache.compile_module("linear", _jacobian_sources,
                                   sources=(*generated.SOURCES, Path(__file__)),
                                   extra=variables.PARAM_NAMES, header=_LAMBDIFY_HEADER,
                                   jit=False)


def _full_jacobian_fn(rod_side: bool):
    return getattr(_jacobian_module(), "full_jacobians_rod" if rod_side
                   else "full_jacobians_head")


@lru_cache(maxsize=None)
def control_jacobians():
    """Symbolic Jacobians of eq. (6): A = d f/d (x1,x2,x3), B = d f/d (w,F,gamma).

    Returns
    -------
    states, inputs : tuple of sympy.Symbol
    A, B : sympy.Matrix (3x3, 3x3)
    """
    states, inputs, rhs = model.control_model_equations()
    return states, inputs, rhs.jacobian(sp.Matrix(states)), rhs.jacobian(sp.Matrix(inputs))


def _control_jacobian_fn():
    return _jacobian_module().control_jacobians


@dataclass(frozen=True)
class ClosedForm:
    """Closed-form linear quantities of eq. (6) as sympy expressions.

    Symbols: the parameters of :data:`eha_analysis.core.model.P`, the Laplace
    variable ``s``, the chamber volumes V_1, V_2 (:data:`V1_SYM`,
    :data:`V2_SYM`) and the diaphragm position ``xc``.

    Attributes
    ----------
    s : sympy.Symbol
        Laplace variable [1/s].
    tf_w_x1, tf_w_x3, tf_F_x1 : sympy.Expr
        Transfer functions w -> x1 [m/(rad/s)... i.e. m s/rad], w -> x3 [N s/rad], F -> x1 [m/N].
    stiffness : sympy.Expr
        Hydraulic stiffness K_h = alpha(x1) [N/m] (constant term of the pole polynomial).
    natural_frequency : sympy.Expr
        Hydraulic natural frequency omega_h [rad/s].
    damping : sympy.Expr
        Hydraulic damping ratio zeta_h [-].
    gamma_coefficient_extend, gamma_coefficient_retract : sympy.Expr
        d gamma/d x_c' [N/m] of each branch (eq. 6 with the x_c' factor), at x_c = xc.
    """

    s: sp.Symbol
    tf_w_x1: sp.Expr
    tf_w_x3: sp.Expr
    tf_F_x1: sp.Expr
    stiffness: sp.Expr
    natural_frequency: sp.Expr
    damping: sp.Expr
    gamma_coefficient_extend: sp.Expr
    gamma_coefficient_retract: sp.Expr

    def latex(self) -> dict:
        """LaTeX strings of every expression (keys as the attribute names)."""
        return {f.name: sp.latex(getattr(self, f.name)) for f in dataclasses.fields(self)
                if f.name != "s"}

    def evaluate(self, plant: PlantParams, x1: float, xc: float = 0.0) -> dict:
        """Numeric stiffness [N/m], natural frequency [rad/s], damping [-] and gamma
        coefficients [N/m] at position x1 [m] and diaphragm position xc [m]."""
        vals = _closed_form_fn()(plant.V1(x1), plant.V2(x1), x1, xc, variables.param_vector(plant))
        return dict(zip(_CF_KEYS, (float(v) for v in vals)))


_CF_KEYS = ("stiffness", "natural_frequency", "damping", "gamma_coefficient_extend",
            "gamma_coefficient_retract")


@lru_cache(maxsize=None)
def _closed_form_fn():
    cf = closed_form()
    args = (V1_SYM, V2_SYM, sp.Symbol("x1", real=True), sp.Symbol("xc", real=True), model.P)
    return sp.lambdify(args, [getattr(cf, k) for k in _CF_KEYS], modules="math")


#: Chamber-volume symbols used to present the closed forms:
#: V_1 = V_01 + A_1 x_1, V_2 = V_02 - A_2 x_1 [m^3].
V1_SYM, V2_SYM = sp.symbols("V_1 V_2", positive=True)


def volume_subs(x1=None):
    """Substitution {V_1: V_01 + A_1 x1, V_2: V_02 - A_2 x1} (x1 a symbol or a number [m])."""
    x1 = sp.Symbol("x1", real=True) if x1 is None else x1
    V1, V2 = model.volumes(x1)
    return {V1_SYM: V1, V2_SYM: V2}


@lru_cache(maxsize=None)
def closed_form() -> ClosedForm:
    """Derive the closed-form transfer functions, stiffness, omega_h and zeta_h of eq. (6).

    The transfer functions are C (sI - A)^-1 B of the symbolic Jacobians of
    :func:`eha_analysis.core.model.control_model_equations` at rest (x2 = 0, w = 0),
    written with the chamber volumes V_1, V_2 (:data:`V1_SYM`, :data:`V2_SYM`;
    :func:`volume_subs` maps them back to x1). omega_h and zeta_h come from the
    monic quadratic factor s^2 + c1 s + c0 of the F -> x1 pole polynomial
    (omega_h = sqrt(c0), zeta_h = c1 / (2 sqrt(c0))); K_h = m_L c0.

    Examples
    --------
    >>> import eha_analysis as eha
    >>> cf = eha.closed_form()
    >>> round(cf.evaluate(eha.load().plant, 0.15)["natural_frequency"], 1)
    380.5
    """
    states, inputs, A, B = control_jacobians()
    x1, x2, x3 = states
    w, F, g = inputs
    S = model.SYM
    to_vol = {S["V_01"]: V1_SYM - S["A_1"] * x1, S["V_02"]: V2_SYM + S["A_2"] * x1}
    at_rest = {x2: 0, w: 0}
    A0 = A.subs(at_rest).subs(to_vol).applyfunc(sp.cancel)
    B0 = B.subs(at_rest).subs(to_vol).applyfunc(sp.cancel)
    s = sp.Symbol("s")
    G = (s * sp.eye(3) - A0).LUsolve(B0)
    tf_w_x1 = sp.factor(sp.cancel(G[0, 0]))
    tf_w_x3 = sp.factor(sp.cancel(G[2, 0]))
    tf_F_x1 = sp.factor(sp.cancel(G[0, 1]))
    den = sp.Poly(sp.denom(sp.cancel(G[0, 1])), s)
    if den.degree() != 2:  # pragma: no cover - guards a model change
        raise RuntimeError(f"F -> x1 denominator of degree {den.degree()}, expected 2")
    a2, a1, a0 = den.all_coeffs()
    c1, c0 = sp.cancel(a1 / a2), sp.cancel(a0 / a2)
    stiffness = sp.factor(S["m_L"] * c0)
    wn = sp.sqrt(c0)
    zeta = sp.simplify(c1 / (2 * sp.sqrt(c0)))
    xc = sp.Symbol("xc", real=True)
    g_ext = sp.simplify(model.gamma(x1, xc, 1, 1).subs(to_vol))
    g_ret = sp.simplify(model.gamma(x1, xc, 1, 0).subs(to_vol))
    return ClosedForm(s, tf_w_x1, tf_w_x3, tf_F_x1, stiffness, wn, zeta, g_ext, g_ret)


@dataclass(frozen=True)
class OperatingPoint:
    """Rest operating point of the full plant.

    Attributes
    ----------
    position : float
        Piston position x1 [m].
    direction : str
        'extend' or 'retract': selects the valve branch (and gamma's branch).
    force : float
        Load force held, F + d1 [N].
    state : numpy.ndarray
        (x1 [m], x2 [m/s], P1 [Pa], P2 [Pa], xc [m]).
    inputs : numpy.ndarray
        (w [rad/s], F [N], d1 [N], d2 [N/s]) = (0, force, 0, 0).
    rod_side : bool
        Branch used: compensator tied to the rod side.
    valve_rule : str
        'agrees', 'boundary' (the plant's rule is exactly on its switching
        surface, e.g. P1 = P2) or 'disagrees' with the branch used.
    residual : numpy.ndarray
        d state/dt at the point [SI] (zero without leakage).
    """

    position: float
    direction: str
    force: float
    state: np.ndarray
    inputs: np.ndarray
    rod_side: bool
    valve_rule: str
    residual: np.ndarray


def operating_point(plant: PlantParams, position: float, direction: str = "extend",
                    force: float = 0.0) -> OperatingPoint:
    """Rest state at ``position`` [m] holding ``force`` [N], valve branch of ``direction``."""

    rebuilt(plant)  # every value valid now (core.validate: also one set past the checks)
    x1 = check_position(position, plant)
    force = check_force(force, plant)
    rod = rod_side_of(direction)
    x = np.asarray(equilibrium_state(plant, x1, float(force)), float)
    u = np.array([0.0, float(force), 0.0, 0.0])
    if plant.valve_mode == "pressure":
        d = x[2] - x[3]
    else:
        d = x[1]
    rule = "boundary" if d == 0 else ("agrees" if (d > 0) == rod else "disagrees")
    res = np.array(generated.compiled().plant_rhs(x, u, variables.param_vector(plant)), float)
    return OperatingPoint(x1, direction, float(force), x, u, rod, rule, res)


@dataclass(frozen=True)
class TFSummary:
    """One SISO transfer function in numbers.

    ``num``/``den`` are coefficients in descending powers of s, ``den`` monic;
    G(s) = gain * prod(s - zeros) / prod(s - poles).

    Attributes
    ----------
    input, output : str
        Signal names (units in :attr:`units`).
    num, den : list of float
    poles, zeros : list of complex [rad/s]
    gain : float
        zpk gain (leading numerator coefficient with monic denominator).
    dc_gain : float or None
        Low-frequency gain G(0) with the poles and zeros below
        :data:`SLOW_MODE_RAD_S` taken as at the origin (cancelling pairwise);
        None if a pole at the origin remains.
    velocity_gain : float or None
        lim s->0 of s G(s) in the same sense, for a G with one net pole at the
        origin (w -> x1: [m/rad], the steady speed per pump speed), else None.
    natural_frequency_rad_s, damping : float or None
        Of the lowest-frequency complex pole pair (None if there is none).
    units : str
        Unit of G (output unit per input unit).
    """

    input: str
    output: str
    num: list
    den: list
    poles: list
    zeros: list
    gain: float
    dc_gain: float | None
    velocity_gain: float | None
    natural_frequency_rad_s: float | None
    damping: float | None
    units: str

    def to_dict(self) -> dict:
        """Plain numbers (complex stay complex; the CLI prints them as [re, im])."""
        return dataclasses.asdict(self)


@dataclass
class LinearModel:
    """A linearization at one operating point (SI matrices; see module docstring).

    Attributes
    ----------
    model : str
        'control' (eq. 6, states x1, x2, x3; inputs w, F, gamma) or 'full'
        (states x1, x2, P1, P2, xc; inputs w, F, d1, d2).
    op : OperatingPoint
    A, B, C, D : numpy.ndarray
    states, inputs, outputs : tuple of str
    state_units, output_units, input_units : tuple of str
    scale : numpy.ndarray
        State scaling x_SI = scale * x_scaled used by the numerics.
    plant : PlantParams
    """

    model: str
    op: OperatingPoint
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    states: tuple
    inputs: tuple
    outputs: tuple
    state_units: tuple
    input_units: tuple
    output_units: tuple
    scale: np.ndarray
    plant: PlantParams
    _cache: dict = field(default_factory=dict, repr=False)

    @property
    def position(self):
        """Operating position x1 [m]."""
        return self.op.position

    def ss(self, inputs=None, outputs=None, scaled=False, name=None) -> ct.StateSpace:
        """python-control StateSpace with named signals (a subset of inputs/outputs if given).

        With ``scaled=True`` the states are scaled by :attr:`scale` (pressures
        in MPa); inputs and outputs keep their SI units either way.
        """
        ins = list(self.inputs) if inputs is None else [inputs] if isinstance(inputs, str) \
            else list(inputs)
        outs = list(self.outputs) if outputs is None else [outputs] if isinstance(outputs, str) \
            else list(outputs)
        for n in ins:
            if n not in self.inputs:
                raise ParameterError(f"input {n!r}: unknown (allowed: {', '.join(self.inputs)})")
        for n in outs:
            if n not in self.outputs:
                raise ParameterError(f"output {n!r}: unknown (allowed: {', '.join(self.outputs)})")
        iu = [self.inputs.index(n) for n in ins]
        io = [self.outputs.index(n) for n in outs]
        A, B, C, D = self.A, self.B[:, iu], self.C[io, :], self.D[np.ix_(io, iu)]
        states = list(self.states)
        if scaled:
            S = self.scale
            A = A * S[None, :] / S[:, None]
            B = B / S[:, None]
            C = C * S[None, :]
            states = [f"{n}_scaled" for n in states]
        nm = name or f"{self.model}_{self.op.direction}_{self.op.position:.4g}".replace(".", "p")
        return ct.ss(A, B, C, D, inputs=ins, outputs=outs, states=states,
                     name=nm.replace("-", "_"))

    def response(self, inp, out, omega) -> np.ndarray:
        """Complex frequency response G(j omega) of input -> output at omega [rad/s]."""
        return frequency_response(self.ss(inp, out, scaled=True), np.atleast_1d(omega))

    def poles(self) -> np.ndarray:
        """Eigenvalues of A [rad/s]."""
        return np.linalg.eigvals(self.ss(scaled=True).A)

    def summary(self, inp="w", out="x1") -> TFSummary:
        """Poles, zeros, gain, coefficients, omega_n and zeta of one input -> output."""
        key = (inp, out)
        if key not in self._cache:
            self._cache[key] = _summarize(self.ss(inp, out, scaled=True), inp, out,
                                          self._unit(inp, out))
        return self._cache[key]

    def tf(self, inp="w", out="x1") -> ct.TransferFunction:
        """python-control TransferFunction of input -> output (built from zpk, not ss2tf)."""
        sm = self.summary(inp, out)
        return ct.tf(sm.num, sm.den, inputs=[inp], outputs=[out])

    def hydraulic_mode(self):
        """(omega_n [rad/s], zeta [-]) of the lowest complex pole pair of A, or (None, None)."""
        return _complex_mode(self.poles())

    def _unit(self, inp, out):
        return f"{self.output_units[self.outputs.index(out)]}/" \
               f"({self.input_units[self.inputs.index(inp)]})"


def linearize(cfg: Config | PlantParams, position: float, direction: str = "extend",
              model_name: str = "control", force: float = 0.0) -> LinearModel:
    """Linearize the control-oriented model (eq. 6) or the full plant at a rest point.

    Parameters
    ----------
    cfg : Config or PlantParams
        Parameters (``cfg.plant`` of a Config).
    position : float
        Piston position x1 [m], inside [0, stroke].
    direction : str
        'extend' or 'retract' (valve branch; gamma branch for 'control').
    model_name : str
        'control' or 'full'.
    force : float
        Load force held at the operating point [N] (positive resists extension).

    Returns
    -------
    LinearModel

    Examples
    --------
    >>> import eha_analysis as eha
    >>> lm = eha.linearize(eha.load(), 0.15)
    >>> round(lm.summary("w", "x1").natural_frequency_rad_s, 1)
    380.5
    """
    plant = cfg.plant if isinstance(cfg, Config) else cfg
    check_model(model_name, "model")
    op = operating_point(plant, position, direction, force)
    pv = variables.param_vector(plant)
    if model_name == "full":
        A, B, C, D = (np.array(M, dtype=float) for M in
                      _full_jacobian_fn(op.rod_side)(op.state, op.inputs, pv))
        return LinearModel("full", op, A, B, C, D, tuple(variables.STATE_NAMES),
                           tuple(variables.INPUT_NAMES), FULL_OUTPUTS, tuple(variables.STATE_UNITS),
                           tuple(variables.INPUT_UNITS), FULL_OUTPUT_UNITS, FULL_SCALE.copy(), plant)
    x3 = model.load_force_x3(op.state[2], op.state[3], numeric_subs(plant))
    xs = np.array([op.position, 0.0, float(x3)])
    us = np.array([0.0, op.force, 0.0])
    A, B = (np.array(M, dtype=float) for M in _control_jacobian_fn()(xs, us, pv))
    return LinearModel("control", op, A, B, np.eye(3), np.zeros((3, 3)), CONTROL_STATES,
                       CONTROL_INPUTS, CONTROL_STATES, CONTROL_UNITS, ("rad/s", "N", "N/s"),
                       CONTROL_UNITS, np.ones(3), plant)


def linearization_summary(cfg, position, direction="extend", model_name="control", force=0.0):
    """The linearization at one point and its numbers (``linearize --json``, the report).

    Returns the :class:`LinearModel` and a dict: w -> x1 (coefficients, poles,
    zeros, gain, speed gain, hydraulic mode), eq. (6)'s closed form at the point,
    and the w -> x3 and F -> x1 transfer functions.
    """
    lm = linearize(cfg, position, direction, model_name, force)
    sm = lm.summary("w", "x1")
    cf = closed_form().evaluate(cfg.plant, lm.position)
    out = {"model": model_name, "position_m": lm.position, "direction": direction,
           "force_N": lm.op.force, "valve_branch": "rod side" if lm.op.rod_side else "head side",
           "valve_rule": lm.op.valve_rule, "input": "w", "output": "x1", "units": sm.units,
           "num": sm.num, "den": sm.den, "poles": sm.poles, "zeros": sm.zeros, "gain": sm.gain,
           "velocity_gain_m_rad": sm.velocity_gain,
           "natural_frequency_rad_s": sm.natural_frequency_rad_s, "damping": sm.damping,
           "closed_form": {"hydraulic_stiffness_N_m": cf["stiffness"],
                           "natural_frequency_rad_s": cf["natural_frequency"],
                           "damping": cf["damping"],
                           "gamma_coefficient_N_m": cf["gamma_coefficient_extend"
                                                       if direction == "extend"
                                                       else "gamma_coefficient_retract"]},
           "transfer_functions": {}}
    for inp, outp in (("w", "x3"), ("F", "x1")):
        s2 = lm.summary(inp, outp)
        out["transfer_functions"][f"{inp}->{outp}"] = {
            k: getattr(s2, k) for k in ("num", "den", "poles", "zeros", "gain", "dc_gain",
                                        "units")}
    _require_finite(out, f"linearize --model {model_name} at x1 = {lm.position:g} m")
    return lm, out


def _require_finite(out, what):
    """A linear model's numbers must be finite: a NaN or inf coefficient is a parameter set
    beyond double precision, reported in one line instead of printed."""
    tfs = [out] + list(out["transfer_functions"].values())
    for tf in tfs:
        vals = [complex(v) for key in ("num", "den", "poles", "zeros") for v in tf[key]]
        vals.append(complex(tf["gain"]))
        if not all(math.isfinite(v.real) and math.isfinite(v.imag) for v in vals):
            raise ParameterError(f"{what}: the linear model has non-finite coefficients (a "
                                 "parameter set beyond double precision; check the [plant] "
                                 "values against their ranges, 'params')")


def numeric_subs(plant):
    return {name: getattr(plant, name) for name in variables.PARAM_NAMES if hasattr(plant, name)}


def frequency_response(sys, omega):
    """Complex response of a SISO StateSpace at omega [rad/s] (continuous or discrete)."""
    A, B, C, D = sys.A, sys.B, sys.C, sys.D
    omega = np.asarray(omega, float)
    n = A.shape[0]
    if not n:
        return np.full(len(omega), D[0, 0], complex)
    s = np.exp(1j * omega * sys.dt) if sys.isdtime(strict=True) else 1j * omega
    # all frequencies in one batched solve of (s I - A) X = B
    X = np.linalg.solve(s[:, None, None] * np.eye(n) - A, np.broadcast_to(B, (len(s), n, 1)))
    return np.einsum("j,kj->k", C[0], X[:, :, 0]) + D[0, 0]


def _complex_mode(poles):
    """(omega_n, zeta) of the lowest-|p| complex pair among ``poles`` or (None, None).

    Pairs slower than :data:`SLOW_MODE_RAD_S` (the leakage's pressure-level
    mode can become a slow complex pair) are not a hydraulic mode and are skipped.
    """
    cands = [p for p in poles if p.imag > 1e-9 * max(1.0, abs(p)) and abs(p) >= SLOW_MODE_RAD_S]
    if not cands:
        return None, None
    p = min(cands, key=abs)
    wn = abs(p)
    return float(wn), float(-p.real / wn)


def _real_poly(roots):
    c = np.poly(roots) if len(roots) else np.array([1.0])
    return np.real_if_close(c, tol=1e6).real


def _summarize(sys: ct.StateSpace, inp, out, units) -> TFSummary:
    """zpk summary of a SISO StateSpace (poles from eig, zeros by QZ, gain from one response).

    Pole-zero pairs equal to 1e-9 (relative) are cancelled, so the summary is
    the minimal transfer function when a mode is structurally uncontrollable
    or unobservable from this input/output pair.
    """
    poles = np.linalg.eigvals(sys.A) if sys.nstates else np.array([])
    zeros = np.asarray(sys.zeros(), complex) if sys.nstates else np.array([])
    zeros = zeros[np.isfinite(zeros)]
    poles, zeros = _cancel_exact(poles, zeros)
    # evaluate the gain where nothing resonates: the geometric mean of the pole magnitudes
    mags = np.abs(np.concatenate([poles, zeros]))
    mags = mags[mags > 1e-9]
    w0 = float(np.exp(np.mean(np.log(mags)))) if len(mags) else 1.0
    ks = []
    for wk in (w0, 3.7 * w0):
        s0 = 1j * wk
        G = frequency_response(sys, np.array([wk]))[0]
        ks.append(G * np.prod(s0 - poles) / np.prod(s0 - zeros))
    k = complex(np.mean(ks))
    gain = float(k.real)
    den = _real_poly(poles)
    num = gain * _real_poly(zeros)
    at_zero = [p for p in poles if abs(p) < SLOW_MODE_RAD_S]
    zeros_at_zero = [z for z in zeros if abs(z) < SLOW_MODE_RAD_S]
    n_int = len(at_zero) - len(zeros_at_zero)
    nz = [p for p in poles if abs(p) >= SLOW_MODE_RAD_S]
    nzz = [z for z in zeros if abs(z) >= SLOW_MODE_RAD_S]
    core = float(np.real(gain * np.prod([-z for z in nzz]) / np.prod([-p for p in nz])))
    dc = core if n_int == 0 else (0.0 if n_int < 0 else None)
    vel = core if n_int == 1 else None
    wn, zeta = _complex_mode(poles)
    return TFSummary(inp, out, [float(c) for c in num], [float(c) for c in den],
                     [complex(p) for p in _sorted(poles)], [complex(z) for z in _sorted(zeros)],
                     gain, dc, vel, wn, zeta, units)


def _cancel_exact(poles, zeros, rtol=1e-9):
    """Drop pole-zero pairs that coincide to ``rtol`` (structural cancellations, e.g. the
    position integrator in F -> x1 of eq. 6); near-cancellations are kept."""
    poles, zeros = list(poles), list(zeros)
    keep = []
    for z in zeros:
        d = [abs(p - z) for p in poles]
        k = int(np.argmin(d)) if d else -1
        if k >= 0 and d[k] <= rtol * max(1.0, abs(z)):
            poles.pop(k)
        else:
            keep.append(z)
    return np.array(poles, complex), np.array(keep, complex)


def _sorted(v):
    return sorted(np.asarray(v, complex), key=lambda c: (abs(c), c.imag))


@dataclass
class BodeCurve:
    """Frequency response of one input -> output at one operating point.

    Attributes: position [m], model, direction, omega [rad/s], magnitude
    [output unit per input unit], phase [deg, unwrapped], natural_frequency_rad_s,
    damping.
    """

    position: float
    model: str
    direction: str
    input: str
    output: str
    omega: np.ndarray
    magnitude: np.ndarray
    phase_deg: np.ndarray
    natural_frequency_rad_s: float | None
    damping: float | None


def bode_curve(cfg, position, model_name="control", direction="extend", force=0.0, inp="w",
               out="x1", omega=None) -> BodeCurve:
    """Bode data of input -> output via ``control.frequency_response`` [rad/s, -, deg].

    Examples
    --------
    >>> import eha_analysis as eha
    >>> c = eha.bode_curve(eha.load(), 0.15)
    >>> c.model, round(c.natural_frequency_rad_s, 1)
    ('control', 380.5)
    """
    lm = linearize(cfg, position, direction, model_name, force)
    if omega is None:
        omega = np.logspace(0, 4, 400)
    fr = ct.frequency_response(lm.ss(inp, out, scaled=True), omega)
    mag = np.asarray(fr.magnitude).reshape(-1)
    ph = np.degrees(np.unwrap(np.asarray(fr.phase).reshape(-1)))
    sm = lm.summary(inp, out)
    return BodeCurve(lm.position, model_name, direction, inp, out, np.asarray(omega), mag, ph,
                     sm.natural_frequency_rad_s, sm.damping)


@dataclass
class StrokeStudy:
    """Hydraulic natural frequency and damping versus position for both models and directions.

    Attributes
    ----------
    positions : numpy.ndarray [m]
    rows : list of dict
        position_m, model, direction, natural_frequency_rad_s, damping,
        stiffness_N_m (control model: alpha(x1)), velocity_gain_m_rad
        (w -> x1: steady speed per pump speed), poles (list of complex).
    """

    positions: np.ndarray
    rows: list

    def series(self, model_name, direction, key):
        """Values of ``key`` along the positions for one model and direction."""
        return np.array([r[key] if r[key] is not None else np.nan for r in self.rows
                         if r["model"] == model_name and r["direction"] == direction])


def stroke_study(cfg, positions=None, force=0.0, models=MODELS) -> StrokeStudy:
    """omega_h [rad/s], zeta_h [-], K_h [N/m] of w -> x1 along the stroke [m].

    The ``models`` (default both) and both directions, at rest holding ``force`` [N].

    Examples
    --------
    >>> import eha_analysis as eha
    >>> st = eha.stroke_study(eha.load())
    >>> len(st.positions)
    31
    """
    plant = cfg.plant if isinstance(cfg, Config) else cfg
    if positions is None:
        positions = np.linspace(0.0, plant.stroke, 31)
    models = tuple(check_model(m) for m in models)
    cf = closed_form() if "control" in models else None  # K_h is eq. (6)'s alone
    rows = []
    for mname in models:
        for d in DIRECTIONS:
            for x in positions:
                lm = linearize(plant, float(x), d, mname, force)
                sm = lm.summary("w", "x1")
                rows.append({"position_m": float(x), "model": mname, "direction": d,
                             "natural_frequency_rad_s": sm.natural_frequency_rad_s,
                             "damping": sm.damping,
                             "stiffness_N_m": cf.evaluate(plant, float(x))["stiffness"]
                             if mname == "control" else None,
                             "velocity_gain_m_rad": sm.velocity_gain, "poles": sm.poles})
    return StrokeStudy(np.asarray(positions, float), rows)
