"""Linear models at an operating point: state space, transfer functions (zpk), frequency response.

:func:`linearize` evaluates the Jacobians (:mod:`eha_analysis.analysis.linear.jacobians`)
at a rest point (:mod:`eha_analysis.analysis.linear.points`); :class:`LinearModel` gives
python-control systems with named signals, poles, zeros and summaries.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import control as ct
import numpy as np

from eha_analysis.analysis.linear import jacobians
from eha_analysis.analysis.linear.jacobians import closed_form
from eha_analysis.analysis.linear.points import (
    CONTROL_INPUTS,
    CONTROL_STATES,
    CONTROL_UNITS,
    FULL_OUTPUT_UNITS,
    FULL_OUTPUTS,
    FULL_SCALE,
    SLOW_MODE_RAD_S,
    OperatingPoint,
    check_model,
    numeric_subs,
    operating_point,
)
from eha_analysis.core import model, variables
from eha_analysis.core.params import Config, PlantParams
from eha_analysis.infra.errors import ParameterError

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
        A, B, C, D = jacobians.full_matrices(op.rod_side, op.state, op.inputs, pv)
        return LinearModel("full", op, A, B, C, D, tuple(variables.STATE_NAMES),
                           tuple(variables.INPUT_NAMES), FULL_OUTPUTS, tuple(variables.STATE_UNITS),
                           tuple(variables.INPUT_UNITS), FULL_OUTPUT_UNITS, FULL_SCALE.copy(), plant)
    x3 = model.load_force_x3(op.state[2], op.state[3], numeric_subs(plant))
    xs = np.array([op.position, 0.0, float(x3)])
    us = np.array([0.0, op.force, 0.0])
    A, B = jacobians.control_matrices(xs, us, pv)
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
