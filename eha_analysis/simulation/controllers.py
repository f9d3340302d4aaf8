r"""Controllers C1 (ESO-based robust backstepping), C2 (classic backstepping), C4 (PID), C5 (ADRC).

Backstepping, eqs. (12)-(18), with the typos corrected as docs/paper-notes.md,
"Controllers" explains:

.. math::

   z_1 &= x_1 - x_{1d},\quad x_{2d} = \dot x_{1d} - k_1 z_1,\quad z_2 = x_2 - x_{2d} && (12)\\
   F_{Ld} &= \hat B_m x_2 + m_L(\dot x_{2d} + \hat x_4) - m_L k_2 z_2 - \frac{z_2}{4\varepsilon_2}
                                                                                   && (14)\\
   z_3 &= x_3 - F_{Ld},\quad
   w = \frac{1}{\hat\beta D_p}\Big(\hat\alpha x_2 + \dot F_{Ld} + \hat x_5 - k_3 z_3
        - \frac{z_3}{4\varepsilon_3}\Big)                                          && (17)

The robust terms keep the paper's literal form (:math:`-z_2/(4\varepsilon_2)` in
newtons, :math:`-z_3/(4\varepsilon_3)` in N/s); :math:`k_1`, :math:`k_2`, :math:`k_3` are
rates in 1/s.

C2, "the classic backstepping controller", is the same law without observer
compensation (:math:`\hat{x}_4 = \hat{x}_5 = 0`), robust terms kept. Section 3.1 lists
only :math:`k_1`, :math:`k_2`, :math:`k_3` for C2, and :math:`\varepsilon_2 =
\varepsilon_3 = 0.001` once for the backstepping design, so they stand for C2 too.
Measured on the paper preset (30 s): with the robust terms C2 gives
:math:`\|e\|_{\max}` = 1.81 mm and :math:`\|e\|_1` = 24.7 mm s (the paper: 1.8 mm and
25.2 mm s); without them 3.03 mm and 33.1 mm s (and, with the disturbances read from
:math:`t = 0`, 5.22 mm, reached at 0.26 s, before the move). The law without robust
terms is C2-plain.
"""

from __future__ import annotations

import math
from dataclasses import MISSING, dataclass, field

from eha_analysis.core.catalog import (  # noqa: F401
    ALL_CONTROLLERS,
    CONTROLLERS,
    EXTRA_CONTROLLERS,
    USER_CONTROLLER_FORMS,
)
from eha_analysis.core.fields import between, check_fields, document, flag, nonnegative, p
from eha_analysis.core.params import with_overrides
from eha_analysis.infra.errors import ParameterError
from eha_analysis.infra.units import GAIN_UNITS
from eha_analysis.infra.jit import njit
from eha_analysis.simulation import user
from eha_analysis.simulation.observers import ESOGains


#: Where the paper's gains come from, and why a gain must be positive.
PAPER_GAINS_SOURCE = "section 3.1 of the paper"
CHOSEN = "chosen (not given in the paper)"
UNSTABLE = "a non-positive gain makes the loop unstable"


def _gain(default, name, source, doc, allowed=None):
    """A paper controller's gain: :func:`eha_analysis.core.fields.p` with the unit of
    :data:`eha_analysis.infra.units.GAIN_UNITS` (a positive gain's error says why)."""
    return p(default, GAIN_UNITS[name], source, doc, allowed,
             why=None if allowed is not None else UNSTABLE)


@document
@dataclass(frozen=True)
class BacksteppingGains:
    """Gains of C1/C2: k1, k2, k3 [1/s]; eps2 [N m/s], eps3 [N^2/s]; observer gains.

    Examples
    --------
    >>> import eha_analysis as eha
    >>> eha.BacksteppingGains(k1=20.0).observer.alpha1
    10.8
    """

    k1: float = _gain(30.0, "k1", PAPER_GAINS_SOURCE, "Rate of the position error z1.")
    k2: float = _gain(80.0, "k2", PAPER_GAINS_SOURCE, "Rate of the velocity error z2.")
    k3: float = _gain(200.0, "k3", PAPER_GAINS_SOURCE, "Rate of the force error z3.")
    eps2: float = _gain(0.001, "eps2", PAPER_GAINS_SOURCE,
                        "Robust term -z2/(4 eps2) of eq. (14).")
    eps3: float = _gain(0.001, "eps3", PAPER_GAINS_SOURCE,
                        "Robust term -z3/(4 eps3) of eq. (17).")
    observer: ESOGains = field(default_factory=ESOGains)
    use_observers: bool = flag(True, "Compensate the ESOs' estimates x4, x5 (C1); off: C2.")
    robust: bool = flag(True, "Keep the robust terms of eqs. (14) and (17); off: C2-plain.")

    def __post_init__(self):
        check_fields(self, "controller")


@document
@dataclass(frozen=True)
class PIDGains:
    """C4: w = kP e + ki int(e) + kd de/dt with e = x_1d - x_1 [m] -> w [rad/s].

    Examples
    --------
    >>> import eha_analysis as eha
    >>> eha.PIDGains(kP=5000.0).ki
    100.0
    """

    kP: float = _gain(10000.0, "kP", PAPER_GAINS_SOURCE, "Proportional gain.")
    ki: float = _gain(100.0, "ki", PAPER_GAINS_SOURCE, "Integral gain.", nonnegative())
    kd: float = _gain(0.0, "kd", CHOSEN, "Derivative gain (the paper gives kP and ki only).",
                      nonnegative())

    def __post_init__(self):
        check_fields(self, "controller")


@document
@dataclass(frozen=True)
class ADRCGains:
    r"""C5, Han's ADRC (Han 2009, ref. [35]) for the first-order approximation x1' = b0 w + f.

    The pump-driven cylinder's velocity follows the pump flow (x1' ~ D_p w/A_1)
    below the hydraulic resonance, so a first-order ADRC is used: a tracking
    differentiator ``fhan`` on the reference (speed factor r, filter factor
    h0), a second-order nonlinear ESO with ``fal`` (gains beta1, beta2,
    exponents 0.5 and 0.25, linear zone delta), and a nonlinear state-error
    feedback u0 = kp fal(e, 0.5, delta) plus the TD's derivative.

    Interpretation of the paper's :math:`\delta = 0.5`, :math:`h = 0.1`: the sample
    time of a 1000 Hz loop cannot be 0.1 s, so :math:`h` is the filter factor
    :math:`h_0` of fhan and :math:`\delta` the linear-zone width of fal.
    :math:`\delta` is in metres here (500 mm is larger than the stroke, so fal is
    linear over every reachable error); both are kept as separate parameters from the
    sample time.

    Tuning rule (the paper gives no ESO or feedback gains): Gao's bandwidth
    parameterization (Gao 2003). In the linear zone of fal the ESO is linear, so
    :math:`\beta_1 = 2\omega_o` and :math:`\beta_2 = \omega_o^{2}\delta^{0.75}` place
    both observer poles at :math:`-\omega_o`, and :math:`k_p = \omega_c\delta^{0.5}`
    makes the feedback gain :math:`\omega_c`. The first-order model leaves out the
    hydraulic mode, so the observer must stay clear of it: :math:`\omega_o` = 50 rad/s,
    about a quarter of the lowest hydraulic natural frequency of the plant along the
    stroke (191.5 rad/s, the full plant retracting at the head end), and
    :math:`\omega_c = \omega_o/4` (Gao: :math:`\omega_o` 3 to 5 times :math:`\omega_c`).
    The linearized loop there has a gain margin of 3.1 and a sensitivity peak of 1.58.
    The gain study shows where the limit cycle of the retraction starts: its grid first
    shows it at :math:`\omega_o` = 125 to 150 rad/s (by :math:`\omega_c`; the grid point
    below is stable), where that gain margin falls to 1.

    (Found by the report's gain study, :mod:`eha_analysis.analysis.adrc_study`; an
    earlier guess, observer poles at -100 +- 82j, sat on that edge and oscillated.)

    Examples
    --------
    >>> import eha_analysis as eha
    >>> g = eha.ADRCGains()
    >>> g.beta1, round(g.kp, 4)
    (100.0, 8.8388)
    """

    r: float = _gain(50.0, "r", CHOSEN, "Speed factor of the tracking differentiator fhan.")
    h0: float = _gain(0.1, "h0", "section 3.1 of the paper (its h)",
                      "Filter factor of fhan.")
    delta: float = _gain(0.5, "delta", "section 3.1 of the paper (its delta)",
                         "Linear-zone width of fal.")
    omega_o: float = _gain(50.0, "omega_o", CHOSEN + ": Gao's bandwidth rule, a quarter of "
                           "the lowest hydraulic natural frequency", "Observer bandwidth.")
    omega_c: float = _gain(12.5, "omega_c", CHOSEN + ": omega_o/4",
                           "Feedback bandwidth.")

    def __post_init__(self):
        check_fields(self, "controller")

    @property
    def beta1(self) -> float:
        """First ESO gain 2 omega_o [1/s]."""
        return 2.0 * self.omega_o

    @property
    def beta2(self) -> float:
        """Second ESO gain omega_o^2 delta^0.75 [m^0.75/s^2] (fal(e, 0.25, delta) = e/delta^0.75)."""
        return self.omega_o ** 2 * self.delta ** 0.75

    @property
    def kp(self) -> float:
        """NLSEF gain omega_c delta^0.5 [m^0.5/s] (fal(e, 0.5, delta) = e/delta^0.5)."""
        return self.omega_c * self.delta ** 0.5


# ----------------------------------------------------------------------------- laws
@njit
def backstepping_law(y1, y2, y3, x4h, x5h, ref, k1, k2, k3, eps2, eps3, robust,
                     m, Bm, alpha_, beta_, Dp):
    r"""Control input w [rad/s] of eqs. (12)-(17) (corrected); also returns z1, z2, z3.

    Corrections of the printed law (the notes on the paper, "Controllers" L1, L2):

    * eq. (14): the paper's :math:`\dot{x}_{2eq}` is the rate :math:`\dot{x}_{2d}` of the
      virtual control, and the load compensation :math:`m_L \hat{x}_4` belongs in the
      desired load force :math:`F_{Ld1}`; :math:`k_2` is a rate (the term
      :math:`m_L k_2 z_2`, Theorem 2's :math:`\lambda`).
    * eq. (17): the first term is :math:`\alpha x_2` (printed :math:`x_2`), and
      :math:`+\hat{x}_5`, missing from the printed law, compensates the compensator
      disturbance; the residual of eq. (16) is :math:`x_5 - \hat{x}_5` (printed
      :math:`x_4 - \hat{x}_4`).
    """
    x1d, v1d, a1d, j1d = ref
    z1 = y1 - x1d
    x2d = v1d - k1 * z1
    z2 = y2 - x2d
    x2d_dot = a1d - k1 * (y2 - v1d)
    rob2 = 1.0 / (4.0 * eps2) if robust else 0.0
    rob3 = 1.0 / (4.0 * eps3) if robust else 0.0
    # eq. (14) corrected (the docstring): x2d-dot, and m_L x4-hat in F_Ld1
    FLd = Bm * y2 + m * (x2d_dot + x4h) - m * k2 * z2 - rob2 * z2
    # F_Ld' by the chain rule through x2' (model estimate), paper eq. (16)
    x2_dot = (y3 - Bm * y2) / m - x4h
    x2d_ddot = j1d - k1 * (x2_dot - a1d)
    z2_dot = x2_dot - x2d_dot
    FLd_dot = Bm * x2_dot + m * x2d_ddot - (m * k2 + rob2) * z2_dot
    z3 = y3 - FLd
    # eq. (17) corrected (the docstring): alpha x2, and + x5-hat
    w = (alpha_ * y2 + FLd_dot + x5h - k3 * z3 - rob3 * z3) / (beta_ * Dp)
    return w, z1, z2, z3


@njit
def fal(e, a, delta):
    """Han's fal(e, a, delta): |e|^a sign(e) outside the linear zone |e| <= delta."""
    if abs(e) <= delta:
        return e / delta ** (1.0 - a)
    return abs(e) ** a * (1.0 if e > 0 else -1.0)


@njit
def fhan(x1, x2, r, h):
    """Han's time-optimal synthesis function fhan(x1, x2, r, h) (Han 2009, eq. 22)."""
    d = r * h
    d0 = h * d
    y = x1 + h * x2
    a0 = math.sqrt(d * d + 8.0 * r * abs(y))
    if abs(y) > d0:
        a = x2 + (a0 - d) / 2.0 * (1.0 if y > 0 else -1.0)
    else:
        a = x2 + y / h
    if abs(a) > d:
        return -r * (1.0 if a > 0 else -1.0)
    return -r * a / d


@njit
def saturate(w, w_max):
    """Motor speed limit: w clipped to [-w_max, w_max] (w_max = inf: off)."""
    return min(max(w, -w_max), w_max)


@njit
def pid_law(y1, y2, ie, ref, kP, ki, kd):
    """C4 output w [rad/s] and the error e = x_1d - y1 [m] that the integrator ie [m s] adds.

    The derivative acts on the measured velocity error (x_1d' - y2), so no
    derivative filter is needed. The integrator advances as ie += dt e.
    """
    e = ref[0] - y1
    return kP * e + ki * ie + kd * (ref[1] - y2), e


@dataclass(frozen=True)
class TorqueLimit:
    """The motor's peak torque enforced in the loop, with its inertia.

    The motor must supply ``T_em = J (w_k - w_{k-1})/dt + B_v w_k + T_pump`` with the
    pump's shaft torque ``T_pump = D_p (P_1 - P_2) / eta_mech`` when pumping
    (``eta_mech`` times it when generating; the quadrant of the previous speed) from the
    plant's true pressures; the speed the pump gets is the commanded one clipped so that
    ``|T_em| <= T_peak`` (:func:`limit_torque`). The controllers and their observers keep
    the commanded speed (they do not measure the motor's); the recorded ``w`` is the
    applied one. Units: N m, kg m^2, N m s/rad, -.

    The limit is a sampled one: it holds with the pressures at each sample's start and
    the quadrant of the previous speed, while the speed is held over the sample and
    P_1 - P_2 moves. The torque the energy balance reads
    (:mod:`eha_analysis.simulation.energy`) can therefore exceed ``T_peak`` a little:
    measured for C1-high at 11 000 m (the depth study), 9.57 N m at the samples' starts
    and 9.67 N m at their ends against T_peak = 9.55 N m (+0.19 %, +1.3 %).
    """

    T_peak: float = p(MISSING, "N m", "the motor's (simulation.energy.MotorParams)",
                      "Peak torque.")
    J: float = p(MISSING, "kg m^2", "the motor's and the pump's", "Inertia on the shaft.")
    B_v: float = p(0.0, "N m s/rad", "the motor's", "Viscous loss.", nonnegative())
    eta_mech: float = p(0.9, "-", "the pump's", "Mechanical efficiency of the pump.",
                        between(0.0, 1.0, open_lo=True))

    def __post_init__(self):
        check_fields(self, "torque_limit")

    def vector(self, D_p):
        """(1, T_peak, J, B_v, D_p, eta_mech): the compiled loop's argument."""
        import numpy as np

        return np.array([1.0, self.T_peak, self.J, self.B_v, float(D_p), self.eta_mech])


#: :meth:`TorqueLimit.vector` of no limit (the paper's runs).
TORQUE_OFF = (0.0, 0.0, 0.0, 0.0, 0.0, 1.0)


@njit
def limit_torque(w, w_prev, dP, tl, dt):
    """The pump speed [rad/s] the motor reaches from ``w_prev`` when ``w`` is commanded,
    its torque within ``tl`` = :meth:`TorqueLimit.vector` (``tl[0] = 0``: ``w`` itself).

    Solves ``|J (w - w_prev)/dt + B_v w + T_pump| <= T_peak`` for the clipping interval
    (``dP`` = P_1 - P_2 [Pa]).
    """
    if tl[0] < 0.5:
        return w
    lo, hi = torque_bounds(w_prev, dP, tl, dt)
    return min(max(w, lo), hi)


@njit
def torque_bounds(w_prev, dP, tl, dt):
    """(lowest, highest) pump speed [rad/s] the motor can reach from ``w_prev`` in one
    sample within ``tl`` = :meth:`TorqueLimit.vector` (:func:`limit_torque`'s interval)."""
    Tp = tl[4] * dP / tl[5] if dP * w_prev >= 0.0 else tl[4] * dP * tl[5]
    a = tl[2] / dt + tl[3]
    base = tl[2] * w_prev / dt - Tp
    return (base - tl[1]) / a, (base + tl[1]) / a


@njit
def pid_integrate(ie, e, w, w_max, dt):
    """C4's integrator after one sample, with anti-windup at the motor speed limit [m s].

    ``ie + dt e`` (e = x_1d - y1 of :func:`pid_law`), except while the unsaturated
    output ``w`` lies beyond ``w_max`` and the error would drive it further out
    (conditional integration, the clamping form of anti-windup; e.g. Astrom & Hagglund,
    Advanced PID Control, 2006, section 3.5): then the integrator holds. Without a
    limit (w_max = inf, the paper's runs) it is ``ie + dt e`` exactly.
    """
    if abs(w) > w_max and e * w > 0.0:
        return ie
    return ie + dt * e


def adrc_b0(cm) -> float:
    """C5's input gain b0 = D_p / A_1 [m/rad] of x1' = b0 w + f (controller model ``cm``)."""
    return cm.D_p / cm.A_1


@njit
def adrc_output(z, b0, kp, delta):
    """C5 output w [rad/s] from the ADRC state z = (v1, v2, z1, z2) (NLSEF, eq. of Han 2009)."""
    u0 = kp * fal(z[0] - z[2], 0.5, delta) + z[1]
    return (u0 - z[3]) / b0


@njit
def adrc_update(z, y1, x1d, w, b0, r, h0, delta, beta1, beta2, dt):
    """One 1 kHz step of the TD (fhan) and the fal-ESO of C5; w is the held output.

    Returns the next (v1, v2, z1, z2) as a tuple.
    """
    v1, v2, z1, z2 = z[0], z[1], z[2], z[3]
    fh = fhan(v1 - x1d, v2, r, h0)
    e = z1 - y1
    return (v1 + dt * v2, v2 + dt * fh, z1 + dt * (z2 - beta1 * e + b0 * w),
            z2 - dt * beta2 * fal(e, 0.25, delta))




def controller_gains(name, overrides=None):
    """The paper's gains for ``name`` with a (nested) ``{field: value}`` mapping applied.

    Errors name the controller, the field, the value and what is allowed, e.g.
    ``C1-high: controller.k1 = -1.0: must be a number > 0``.

    Parameters
    ----------
    name : str
        A name of :data:`~eha_analysis.core.catalog.ALL_CONTROLLERS`, or a user
        controller's spec (then the defaults of its gains class).
    overrides : dict, optional
        ``{field: value}`` (nested for the observer: ``{"observer": {"eps1": 0.01}}``).

    Returns
    -------
    BacksteppingGains, PIDGains, ADRCGains or a user controller's gains

    Examples
    --------
    >>> import eha_analysis as eha
    >>> eha.controller_gains("C1-high", {"k1": 20.0}).k1
    20.0
    """

    if user.is_spec(name):  # a user controller: its own gains class and validation
        return user.resolve(name).make_gains(overrides)
    return with_overrides(name, paper_gains(name), overrides, "controller")


def controller_name(text) -> str:
    """The label of the runs of ``--controller text``: the text for a paper controller,
    the :class:`~eha_analysis.simulation.user.UserController`'s name for a user one."""
    if text in ALL_CONTROLLERS or not user.is_spec(text):
        return text
    return user.resolve(text).name


def check_gains(controller, gains):
    """``gains`` if they are of ``controller``'s type (or None: its defaults); else a
    one-line ParameterError: ``simulate(cfg, "C1-high", gains=eha.controller_gains("C4"))`` would run
    C4's PID labelled C1-high."""
    if gains is None:
        return None
    want = type(paper_gains(controller))
    if isinstance(gains, want):
        return gains
    uc = user.for_gains(gains)
    if uc is not None:
        owner = f"user controller {uc.name}"
    else:
        owner = " / ".join(n for n in ALL_CONTROLLERS if isinstance(gains, type(paper_gains(n))))
        owner = owner or "no controller"
    raise ParameterError(f"gains = {type(gains).__name__}(...): the gains of {owner}, not of "
                         f"{controller} (which takes {want.__name__}); pass "
                         f"gains=eha.controller_gains({controller!r}, {{...}}) or leave gains out")


def paper_gains(name):
    """The paper's gains for a controller name of :data:`ALL_CONTROLLERS`.

    A user controller's name or spec (:func:`eha_analysis.simulation.user.resolve`) gives
    the defaults of its gains class.
    """
    if name not in ALL_CONTROLLERS and user.is_spec(name):
        return user.resolve(name).default_gains()
    if name == "C1-high":
        return BacksteppingGains()
    if name == "C1-low":
        return BacksteppingGains(k1=6.0, k2=16.0, k3=40.0)
    if name == "C2":
        return BacksteppingGains(use_observers=False)
    if name == "C2-plain":
        return BacksteppingGains(use_observers=False, robust=False)
    if name == "C4":
        return PIDGains()
    if name == "C5":
        return ADRCGains()
    raise ParameterError(f"--controller {name!r}: unknown (allowed: {', '.join(ALL_CONTROLLERS)}, "
                         f"{', '.join(USER_CONTROLLER_FORMS)})")


def __getattr__(name):
    """A registered user controller's gains class by its class name (so that
    :func:`eha_analysis.simulation.results.gains_from_dict` reads the gains of a saved run
    of a user controller once that controller is resolved in the process)."""
    for cls in user._BY_GAINS:
        if cls.__name__ == name:
            return cls
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
