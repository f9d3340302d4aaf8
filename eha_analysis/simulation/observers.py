r"""The two low-order linear extended state observers, eqs. (8)-(9).

.. math::

   \dot{\hat x}_2 &= R_1 - \hat x_4 + \frac{\alpha_1}{\varepsilon_1}(y_2 - \hat x_2), &
   \dot{\hat x}_4 &= -\frac{\alpha_2}{\varepsilon_1^2}(y_2 - \hat x_2)             && (8)\\
   \dot{\hat x}_3 &= R_2 - \hat x_5 + \frac{\alpha_1}{\varepsilon_1}(y_3 - \hat x_3), &
   \dot{\hat x}_5 &= -\frac{\alpha_2}{\varepsilon_1^2}(y_3 - \hat x_3)             && (9)

with :math:`R_1 = y_3/m_L - \hat B_m y_2/m_L` and
:math:`R_2 = -\hat\alpha(y_1) y_2 + \hat\beta(y_1) D_p u`, evaluated with the
controller's model copy (0.95 beta_e, 0.95 B_m).

**Sign correction** (the notes on the paper, "Observers" O1): the paper prints
:math:`+\alpha_2/\varepsilon_1^{2}` in the equations of :math:`\hat{x}_4` and
:math:`\hat{x}_5`. Since :math:`x_4` and :math:`x_5` enter eq. (7) with a minus sign,
that gives the error polynomial
:math:`s^{2} + (\alpha_1/\varepsilon_1) s - \alpha_2/\varepsilon_1^{2}`, which is
unstable; we use the minus sign, giving
:math:`s^{2} + (\alpha_1/\varepsilon_1) s + \alpha_2/\varepsilon_1^{2}` (stable for any
positive gains).

Discretisation: forward Euler at the controller sample time (the paper's fixed 1 ms
step): each sample the observer state moves by :math:`dt` times its rate at the held
measurements and input.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from eha_analysis.core.fields import check_fields, document, p
from eha_analysis.infra.errors import ParameterError
from eha_analysis.infra.jit import njit
from eha_analysis.infra.units import GAIN_UNITS


#: Range of the ESO's correction gains l1 = alpha1/eps1 [1/s] and l2 = alpha2/eps1^2
#: [1/s^2]: poles from 1e-9 to 1e12 rad/s (the paper's: about 1080 rad/s; 1e12 rad/s is
#: 1e9 times the 1 kHz sample rate). Outside it the numbers overflow or underflow double
#: precision (eps1 = 1.3e154 overflowed eps1^2: an OverflowError).
L1_RANGE = (1e-9, 1e12)
L2_RANGE = (1e-18, 1e24)


def correction_gains(alpha1, alpha2, eps1):
    """(l1, l2) = (alpha1/eps1, alpha2/eps1^2), inf where they overflow (checked numbers)."""
    l1 = alpha1 / eps1
    try:
        l2 = alpha2 / eps1 ** 2
    except (OverflowError, ZeroDivisionError):
        l2 = math.inf if eps1 < 1.0 else 0.0
    return l1, l2


#: Where the observer's gains come from, and why they must be positive.
OBSERVER_SOURCE = "section 3.1 of the paper"
HURWITZ = "a non-positive gain makes the loop unstable"


@document
@dataclass(frozen=True)
class ESOGains:
    """Observer gains (section 3.1): alpha1 [-], alpha2 [-], eps1 [s].

    Examples
    --------
    >>> import eha_analysis as eha
    >>> round(eha.ESOGains().l1, 6)
    2160.0
    """

    alpha1: float = p(10.8, GAIN_UNITS["alpha1"], OBSERVER_SOURCE,
                      "First gain (of the output error over eps1).", why=HURWITZ)
    alpha2: float = p(20.8, GAIN_UNITS["alpha2"], OBSERVER_SOURCE,
                      "Second gain (of the output error over eps1^2).", why=HURWITZ)
    eps1: float = p(0.005, GAIN_UNITS["eps1"], OBSERVER_SOURCE,
                    "Small constant of the high-gain observer.", why=HURWITZ)

    def __post_init__(self):
        # the error dynamics are Hurwitz only for positive gains
        check_fields(self, "observer")
        l1, l2 = correction_gains(self.alpha1, self.alpha2, self.eps1)
        for what, v, (lo, hi) in (("l1 = alpha1/eps1", l1, L1_RANGE),
                                  ("l2 = alpha2/eps1^2", l2, L2_RANGE)):
            if not lo <= v <= hi:
                raise ParameterError(
                    f"observer.alpha1 = {self.alpha1!r}, observer.alpha2 = {self.alpha2!r}, "
                    f"observer.eps1 = {self.eps1!r}: the correction gain {what} = {v:.3g} is "
                    f"outside [{lo:g}, {hi:g}] (observer poles from {L1_RANGE[0]:g} to "
                    f"{L1_RANGE[1]:g} rad/s)")

    @property
    def l1(self):
        """First correction gain alpha1/eps1 [1/s]."""
        return self.alpha1 / self.eps1

    @property
    def l2(self):
        """Second correction gain alpha2/eps1^2 [1/s^2]."""
        return self.alpha2 / self.eps1 ** 2


def error_matrix(g: ESOGains) -> np.ndarray:
    """Continuous error dynamics (e_hat, e_ext)' = A (e_hat, e_ext) + (0, 1) g(t) (eq. 10, corrected)."""
    return np.array([[-g.l1, -1.0], [g.l2, 0.0]])


def error_poles(g: ESOGains) -> np.ndarray:
    """Continuous error poles: roots of s^2 + (alpha1/eps1) s + alpha2/eps1^2 [rad/s]."""
    return np.roots([1.0, g.l1, g.l2])


def discrete_error_matrix(g: ESOGains, dt: float) -> np.ndarray:
    """Error update matrix of the forward-Euler observer as implemented: I + dt A."""
    return np.eye(2) + dt * error_matrix(g)


@njit
def eso_step(xh, xe, y, R, l1, l2, dt):
    """One forward-Euler step of a 2-state LESO (eq. 8 or 9, corrected sign).

    ``xh`` estimates the measured state y, ``xe`` the extended state entering
    with a minus sign; ``R`` is the known part of y's derivative.
    """
    innov = y - xh
    return xh + dt * (R - xe + l1 * innov), xe - dt * l2 * innov


@njit
def eso_pair(e, y2, y3, R2, l1, l2, m, Bm, dt):
    """Both observers' step from ``e = (x2-hat, x4-hat, x3-hat, x5-hat)`` (a tuple or an
    array), returned as a tuple: the load observer (eq. 8) on y2 with R = (y3 - B_m y2)/m_L,
    the compensator observer (eq. 9) on y3 with the known part ``R2`` of x3's derivative
    (-alpha(y1) y2 + beta(y1) D_p w, from the controllers' model); both compiled loops of
    :mod:`eha_analysis.simulation.engine`."""
    a_load, b_load = eso_step(e[0], e[1], y2, (y3 - Bm * y2) / m, l1, l2, dt)
    a_comp, b_comp = eso_step(e[2], e[3], y3, R2, l1, l2, dt)
    return a_load, b_load, a_comp, b_comp


@njit
def eso_pair_step(e, y2, y3, R2, l1, l2, m, Bm, dt):
    """:func:`eso_pair` in place on the array ``e``."""
    e[0], e[1], e[2], e[3] = eso_pair(e, y2, y3, R2, l1, l2, m, Bm, dt)
