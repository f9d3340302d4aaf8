r"""Observer-pole study of the two linear ESOs (eqs. 8-10, sign corrected as in observers.py).

Both LESOs share the gains (alpha1, alpha2, eps1), so one error system
describes both:

.. math::

   \dot e = \begin{bmatrix}-l_1 & -1\\ l_2 & 0\end{bmatrix} e + \begin{bmatrix}0\\1\end{bmatrix} g,
   \qquad l_1 = \alpha_1/\varepsilon_1,\; l_2 = \alpha_2/\varepsilon_1^2,

with continuous poles :math:`s = (-l_1 \pm \sqrt{l_1^2 - 4 l_2})/2`. As implemented
(forward Euler at dt = 1 ms, :func:`eha_analysis.simulation.observers.discrete_error_matrix`)
the error update is :math:`M = I + dt\,A`, with poles :math:`z = 1 + dt\,s` and the
characteristic polynomial :math:`z^2 - (2 - a) z + (1 - a + b)`, :math:`a = l_1 dt`,
:math:`b = l_2 dt^2`. Jury's test gives the discrete stability region

.. math::  0 < b < a,\qquad b > a - 2,\qquad b > 2a - 4,

(the last one is the pole crossing z = -1), against :math:`l_1, l_2 > 0` in
continuous time.

Bandwidth and noise (our definitions, the paper gives none)
-----------------------------------------------------------
* **Bandwidth**: the lowest frequency at which the transfer from the true
  extended state x_e (x4 or x5) to its estimate drops to 1/sqrt(2):
  H(s) = l2/(s^2 + l1 s + l2) in continuous time; for the implementation the
  same transfer of the forward-Euler loop driven by an Euler-sampled plant
  (state (e, x_e-hat), input x_e), evaluated on the unit circle up to the
  Nyquist frequency pi/dt.
* **Noise amplification**: white measurement noise of standard deviation
  sigma on the observed signal y (y2 or y3), entering through the innovation
  (the noise of the measured quantities inside R1, R2 is left out). The
  estimate's steady-state standard deviation per unit sigma follows from the
  discrete Lyapunov equation of (M, dt [l1, -l2]^T): ``noise_gain_ext`` for
  x_e-hat [1/s, e.g. (m/s^2)/(m/s)], ``noise_gain_state`` for the filtered
  measurement [-].
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from eha_analysis.infra.errors import ParameterError, SimulationDiverged
from eha_analysis.infra.parallel import progress_bar
from eha_analysis.simulation.closedloop import simulate as reference_simulate
from eha_analysis.simulation.controllers import BacksteppingGains, paper_gains
from eha_analysis.simulation.observers import (
    L1_RANGE,
    L2_RANGE,
    ESOGains,
    correction_gains,
    discrete_error_matrix,
    error_poles,
)

PAPER_GAINS = ESOGains()


@dataclass
class ObserverPoles:
    """Poles and derived numbers of one gain set.

    Attributes
    ----------
    alpha1, alpha2 : float [-]
    eps1 : float [s]
    dt : float [s]
        Sample time of the implementation.
    l1 : float [1/s]
    l2 : float [1/s^2]
    poles : list of complex
        Continuous error poles (``observers.error_poles``) [rad/s].
    closed_form_poles : list of complex
        (-l1 +- sqrt(l1^2 - 4 l2))/2 [rad/s].
    discrete_poles : list of complex
        Eigenvalues of the implemented update I + dt A [-].
    discrete_poles_as_s : list of complex
        log(z)/dt [rad/s] (the continuous equivalent; a negative real z gives
        imaginary part pi/dt).
    stable_continuous, stable_discrete : bool
    max_abs_z : float
        Spectral radius of the update.
    bandwidth_rad_s : float
        Continuous estimation bandwidth [rad/s].
    bandwidth_discrete_rad_s : float
        The implementation's bandwidth [rad/s] (nan if unstable, pi/dt if
        |H| stays above 1/sqrt(2) up to Nyquist).
    noise_gain_ext : float
        Std of x_e-hat per unit std of the measurement noise [1/s] (inf if unstable).
    noise_gain_state : float
        Std of the filtered measurement per unit noise std [-].
    dc_gain_e4 : float
        Theorem 1's steady error per unit constant g: alpha1 eps1 / alpha2 [s].
    """

    alpha1: float
    alpha2: float
    eps1: float
    dt: float
    l1: float
    l2: float
    poles: list
    closed_form_poles: list
    discrete_poles: list
    discrete_poles_as_s: list
    stable_continuous: bool
    stable_discrete: bool
    max_abs_z: float
    bandwidth_rad_s: float
    bandwidth_discrete_rad_s: float
    noise_gain_ext: float
    noise_gain_state: float
    dc_gain_e4: float

    def to_dict(self) -> dict:
        """Plain numbers (complex kept; the CLI prints them as [re, im])."""
        d = dataclasses.asdict(self)
        for k, v in d.items():
            if isinstance(v, float) and not math.isfinite(v):
                d[k] = None
        return d


def closed_form_poles(g: ESOGains) -> np.ndarray:
    """Roots (-l1 +- sqrt(l1^2 - 4 l2))/2 of s^2 + l1 s + l2 [rad/s], written out."""
    disc = complex(g.l1 ** 2 - 4.0 * g.l2)
    r = np.sqrt(disc)
    return np.array([(-g.l1 + r) / 2.0, (-g.l1 - r) / 2.0])


def discrete_stable_region(a, b):
    """Jury's conditions for the forward-Euler error update (a = l1 dt, b = l2 dt^2): bool array."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    return (b > 0) & (b < a) & (b > a - 2.0) & (b > 2.0 * a - 4.0)


def _bandwidth_continuous(g):
    # |H|^2 = l2^2 / ((l2 - w^2)^2 + l1^2 w^2) = 1/2  ->  quadratic in u = w^2
    l1, l2 = g.l1, g.l2
    # u^2 + (l1^2 - 2 l2) u + l2^2 - 2 l2^2 = 0
    bq = l1 ** 2 - 2 * l2
    u = (-bq + math.sqrt(bq ** 2 + 4 * l2 ** 2)) / 2.0
    return math.sqrt(u)


def _discrete_ext_system(g, dt):
    """(A, B, C) of the implemented loop with input x_e (true) and output x_e-hat."""
    A = np.array([[1.0 - dt * g.l1, dt], [-dt * g.l2, 1.0]])
    B = np.array([[-dt], [0.0]])
    C = np.array([[0.0, 1.0]])
    return A, B, C


def _bandwidth_discrete(g, dt, stable):
    if not stable:
        return math.nan
    A, B, C = _discrete_ext_system(g, dt)
    omega = np.linspace(0.0, math.pi / dt, 20001)[1:]
    z = np.exp(1j * omega * dt)
    # C (zI - A)^-1 B of the 2x2 system, vectorised: B = (b1, 0), C = (0, 1)
    det = (z - A[0, 0]) * (z - A[1, 1]) - A[0, 1] * A[1, 0]
    H = A[1, 0] * B[0, 0] / det
    below = np.nonzero(np.abs(H) <= 1 / math.sqrt(2))[0]
    if len(below) == 0:
        return math.pi / dt
    k = below[0]
    if k == 0:
        return float(omega[0])
    # linear interpolation of |H| between the two grid points
    h0, h1 = abs(H[k - 1]), abs(H[k])
    t = (h0 - 1 / math.sqrt(2)) / (h0 - h1)
    return float(omega[k - 1] + t * (omega[k] - omega[k - 1]))


def _noise_gains(g, dt, stable):
    if not stable:
        return math.inf, math.inf
    M = discrete_error_matrix(g, dt)
    Bv = np.array([[dt * g.l1], [-dt * g.l2]])
    Sig = scipy.linalg.solve_discrete_lyapunov(M, Bv @ Bv.T)
    return float(math.sqrt(Sig[1, 1])), float(math.sqrt(Sig[0, 0]))


#: Sample times [s] of the study: those simulation.dt allows (core/params.py).
DT_RANGE = (1e-7, 1.0)


def check_gains(alpha1, alpha2, eps1, dt=None, names=("--alpha1", "--alpha2", "--eps", "--dt")):
    """The :class:`ESOGains` of ``(alpha1, alpha2, eps1)``, validated for the pole study.

    Each value must be a finite number > 0 (else no Hurwitz error dynamics), and the
    correction gains l1, l2 inside :data:`L1_RANGE`, :data:`L2_RANGE`; a
    :class:`ParameterError` names the option (``names``), the value and the range.
    """
    for opt, v in zip(names, (alpha1, alpha2, eps1, dt)):
        if v is None and opt == names[3]:
            continue
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) \
                or v <= 0:
            raise ParameterError(f"{opt} {v!r}: must be a number > 0 (a non-positive observer "
                                 f"gain or sample time gives no Hurwitz error dynamics)")
    if dt is not None and not (DT_RANGE[0] <= dt <= DT_RANGE[1]):
        raise ParameterError(f"{names[3]} {dt!r}: the sample time must be in [{DT_RANGE[0]:g}, "
                             f"{DT_RANGE[1]:g}] s (as simulation.dt; the paper's: 1 ms)")
    a1, a2, e = float(alpha1), float(alpha2), float(eps1)
    l1, l2 = correction_gains(a1, a2, e)  # the simulation's observer's own ranges
    for what, v, (lo, hi) in (("l1 = alpha1/eps1", l1, L1_RANGE),
                              ("l2 = alpha2/eps1^2", l2, L2_RANGE)):
        if not (lo <= v <= hi):
            raise ParameterError(
                f"{names[0]} {alpha1!r} {names[1]} {alpha2!r} {names[2]} {eps1!r}: the observer "
                f"gain {what} = {v:.3g} is outside [{lo:g}, {hi:g}] (poles from {L1_RANGE[0]:g} "
                f"to {L1_RANGE[1]:g} rad/s; simulation/observers.py L1_RANGE, L2_RANGE)")
    return ESOGains(a1, a2, e)


def observer_poles(alpha1=PAPER_GAINS.alpha1, alpha2=PAPER_GAINS.alpha2,
                   eps1=PAPER_GAINS.eps1, dt=1.0e-3) -> ObserverPoles:
    """Continuous and implemented (forward Euler at ``dt`` [s]) ESO error poles and derived numbers.

    Raises :class:`ParameterError` (naming ``--alpha1``/``--alpha2``/``--eps``
    /``--dt``) for non-positive or non-finite values.

    Parameters
    ----------
    alpha1 : float
        First observer gain [-] (default: the paper's, 10.8).
    alpha2 : float
        Second observer gain [-] (default: the paper's, 20.8).
    eps1 : float
        Small constant of the high-gain observer [s] (default: the paper's, 0.005).
    dt : float
        Sample time of the implemented (forward Euler) observer [s] (default 1 ms).

    Returns
    -------
    ObserverPoles
        The continuous and discrete error poles, stability, spectral radius, bandwidths,
        noise gains and Theorem 1's factor alpha1 eps1 / alpha2.

    Examples
    --------
    >>> import eha_analysis as eha
    >>> eha.observer_poles(10.8, 20.8, 0.005).stable_discrete
    True
    """
    g = check_gains(alpha1, alpha2, eps1, dt)
    p = np.asarray(error_poles(g), complex)
    cf = closed_form_poles(g)
    z = np.linalg.eigvals(discrete_error_matrix(g, dt)).astype(complex)
    zs = np.log(z) / dt
    st_c = bool(np.all(p.real < 0))
    rho = float(np.max(np.abs(z)))
    st_d = rho < 1.0
    ng_e, ng_s = _noise_gains(g, dt, st_d)
    srt = lambda v: sorted(v, key=lambda c: (abs(c), c.imag))  # noqa: E731
    return ObserverPoles(g.alpha1, g.alpha2, g.eps1, float(dt), g.l1, g.l2, srt(p), srt(cf),
                         srt(z), srt(zs), st_c, st_d, rho, _bandwidth_continuous(g),
                         _bandwidth_discrete(g, dt, st_d), ng_e, ng_s,
                         g.alpha1 * g.eps1 / g.alpha2)


@dataclass
class PoleSweep:
    """Observer numbers versus one gain (``param`` in alpha1, alpha2, eps1; others at ``base``)."""

    param: str
    values: np.ndarray
    base: ESOGains
    dt: float
    results: list

    @property
    def rows(self):
        return [r.to_dict() for r in self.results]


def pole_sweep(param="eps1", values=None, base: ESOGains = PAPER_GAINS, dt=1.0e-3) -> PoleSweep:
    """:func:`observer_poles` along one gain, the other two fixed at ``base``.

    Parameters
    ----------
    param : str
        The gain swept: 'alpha1', 'alpha2' or 'eps1' (default).
    values : array_like, optional
        Its values (default: 41 points from 10^-0.7 to 10^0.7 times ``base``'s value,
        logarithmic).
    base : ESOGains
        The gains held fixed (default: the paper's).
    dt : float
        Sample time of the implemented observer [s] (default 1 ms).

    Returns
    -------
    PoleSweep
        One :func:`observer_poles` result per value.

    Examples
    --------
    >>> import eha_analysis as eha
    >>> len(eha.pole_sweep("eps1", [0.004, 0.005]).rows)
    2
    """
    if param not in ("alpha1", "alpha2", "eps1"):
        raise ParameterError(f"param {param!r}: unknown (allowed: alpha1, alpha2, eps1)")
    if values is None:
        v0 = getattr(base, param)
        values = v0 * np.logspace(-0.7, 0.7, 41)
    res = []
    for v in values:
        kw = {"alpha1": base.alpha1, "alpha2": base.alpha2, "eps1": base.eps1, param: float(v)}
        res.append(observer_poles(dt=dt, **kw))
    return PoleSweep(param, np.asarray(values, float), base, dt, res)


@dataclass
class TrackingTradeoff:
    """Closed-loop tracking error of C1 versus eps1 (alpha1, alpha2 fixed).

    ``rows``: eps1 [s], bandwidth_discrete_rad_s, noise_gain_ext [1/s],
    stable_discrete, and the Table 2 metrics (e_max_m, e_1_mm_s, e_s_m) or
    ``error`` (text) when the run diverged.
    """

    controller: str
    duration: float | None
    rows: list


def tracking_tradeoff(cfg, eps_values, controller="C1-high", duration=None, sensor=None,
                      dt=None, progress=None, simulate=None) -> TrackingTradeoff:
    """Run closed loops with C1's observer eps1 varied; collect metrics per eps1 [s].

    ``simulate``: the engine (default :func:`eha_analysis.simulation.closedloop.simulate`).
    ``progress``: None = a bar on a terminal, True = always, False = never.
    Diverging runs are recorded with their error message, not raised.
    """

    simulate = simulate or reference_simulate

    base = paper_gains(controller)
    if not isinstance(base, BacksteppingGains) or not base.use_observers:
        raise ParameterError(f"--controller {controller!r}: the tradeoff needs a controller "
                             f"with observers (C1-high, C1-low)")
    dt = cfg.simulation.dt if dt is None else dt
    rows = []
    kw = {} if sensor is None else {"sensor": sensor}
    for eps in progress_bar(list(eps_values), desc="observer eps1", unit="run",
                            progress=progress):
        ob = observer_poles(base.observer.alpha1, base.observer.alpha2, float(eps), dt)
        row = {"eps1": float(eps), "bandwidth_discrete_rad_s": ob.bandwidth_discrete_rad_s,
               "bandwidth_rad_s": ob.bandwidth_rad_s, "noise_gain_ext": ob.noise_gain_ext,
               "stable_discrete": ob.stable_discrete, "max_abs_z": ob.max_abs_z}
        gains = dataclasses.replace(base, observer=ESOGains(base.observer.alpha1,
                                                            base.observer.alpha2, float(eps)))
        try:
            m = simulate(cfg, controller, gains=gains, duration=duration, **kw).metrics()
            row.update({k: m[k] for k in ("e_max_m", "e_1_m_s", "e_1_mm_s", "e_s_m")})
        except SimulationDiverged as exc:
            row["error"] = str(exc)
        rows.append(row)
    return TrackingTradeoff(controller, duration, rows)


# ----------------------------------------------------------------------------- figures


