r"""The ESO error system (eq. 10, sign corrected), continuous and as implemented at 1 kHz: the maths
behind Theorem 1's bound (DC gain, L1 norms, transient times, when the formula is a bound).

Error system and sign convention
--------------------------------
Each ESO (:func:`eha_analysis.simulation.observers.eso_step`) estimates a measured state
``y`` (x2 or x3) and an extended state ``x`` (x4 or x5) that enters
``y' = R - x`` with a minus sign. With the paper's convention *truth minus
estimate* (eq. 10), ``e_y = y - y_hat`` and ``e_x = x - x_hat``,

.. math::

   \begin{pmatrix} e_y \\ e_x \end{pmatrix}' =
   \underbrace{\begin{pmatrix} -l_1 & -1 \\ l_2 & 0 \end{pmatrix}}_{A}
   \begin{pmatrix} e_y \\ e_x \end{pmatrix} + \begin{pmatrix} 0 \\ 1 \end{pmatrix} g(t),
   \qquad l_1 = \alpha_1/\varepsilon_1,\ l_2 = \alpha_2/\varepsilon_1^2,

which is :func:`~eha_analysis.simulation.observers.error_matrix`. Note that
:meth:`RunResult.estimation_errors` returns ``x - x_hat = e_x``, the paper's
sign; all sups here are of magnitudes, so the sign only matters in the ramp
test (a positive constant g gives ``e_x -> +alpha1 eps1 g / alpha2``, the
estimate lags).

From g to e_x the transfer function is :math:`(s + l_1)/(s^2 + l_1 s + l_2)`,
DC gain :math:`l_1/l_2 = \alpha_1\varepsilon_1/\alpha_2` -- Theorem 1's
factor. For a bounded g (|g| <= M) the rigorous asymptotic bound is
``||h||_1 M`` with ``||h||_1`` the L1 norm of the impulse response; it equals
the DC gain iff h does not change sign. For this system (shape depends on
alpha1, alpha2 only; eps1 scales time):

* real poles (alpha1^2 >= 4 alpha2, damping >= 1): h(t) = (r2 e^{-r1 t} -
  r1 e^{-r2 t})/(r2 - r1) > 0 (r1 < r2), so **Theorem 1's formula is a valid
  (and tight) bound**;
* complex poles (alpha1^2 < 4 alpha2): h oscillates, ||h||_1 > DC gain and
  **the formula is not a bound** (ratio :func:`l1_norm_continuous` / DC grows
  without limit as the damping goes to zero).

As implemented (forward Euler at dt, :func:`~eha_analysis.simulation.observers.eso_step`)
the error system is, *exactly* (no approximation; tests reproduce the run's
errors to round-off),

.. math::

   e_y[k+1] = (1 - dt\,l_1) e_y[k] - dt\,e_x[k] + dt\,\rho[k], \qquad
   e_x[k+1] = e_x[k] + dt\,l_2 e_y[k] + dt\,g_d[k],

with ``g_d[k] = (x[k+1] - x[k])/dt`` (the forward difference of the truth at
the sample rate) and ``rho[k] = (y[k+1] - y[k])/dt - (R[k] - x[k])`` the
one-step Euler residual of the measured state (zero only if y moves linearly
over the sample). Its g -> e_x transfer function is
dt (z - z0)/((z - lam1)(z - lam2)) with lam_i = 1 + dt p_i; the DC gain is the
same alpha1 eps1/alpha2, but the impulse response keeps its sign iff both
poles are real and |lam_fast| <= lam_slow, i.e.

    alpha1^2 >= 4 alpha2   and   dt alpha1 / eps1 <= 2.

The paper's gains (10.8, 20.8, 0.005) at 1 kHz give dt alpha1/eps1 = 2.16:
Theorem 1's formula holds for the continuous observer but is (by 2.5 %) *not*
a bound for the observer as implemented; the discrete bound below is.
Stability of the Euler observer needs |lam_i| < 1 (for real poles
dt p_fast > -2).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from eha_analysis.infra.errors import ParameterError
from eha_analysis.simulation.observers import ESOGains, error_matrix

B_G = np.array([0.0, 1.0])    # g enters the e_x equation


B_RHO = np.array([1.0, 0.0])  # the Euler residual enters the e_y equation


C_EX = np.array([0.0, 1.0])   # output: e_x


def theorem1_gain(g: ESOGains) -> float:
    """Theorem 1's factor alpha1 eps1/alpha2 (= DC gain l1/l2 from g to e_x) [s]."""
    return g.alpha1 * g.eps1 / g.alpha2


def error_ss(g: ESOGains, dt=None):
    """python-control StateSpace of the error system, inputs (g, rho), outputs (e_y, e_x).

    ``dt=None``: continuous (A, [B_rho B_g]); ``dt > 0``: the forward-Euler
    observer as implemented, (I + dt A, dt [B_rho B_g]).
    """
    import control as ct

    A = error_matrix(g)
    B = np.column_stack([B_RHO, B_G])
    if dt is None:
        return ct.ss(A, B, np.eye(2), 0, inputs=["rho", "g"], outputs=["e_y", "e_x"],
                     states=["e_y", "e_x"], name="eso_error")
    return ct.ss(np.eye(2) + dt * A, dt * B, np.eye(2), 0, dt=dt, inputs=["rho", "g"],
                 outputs=["e_y", "e_x"], states=["e_y", "e_x"], name="eso_error_d")


@dataclass(frozen=True)
class _SecondOrder:
    """y(t) = C e^{At} b for y'' + a y' + c y = 0 with y(0) = h0, y'(0) = h1 (closed form)."""

    a: float
    c: float
    h0: float
    h1: float

    @property
    def disc(self):
        return self.a * self.a - 4.0 * self.c

    def kind(self):
        d = self.disc
        if abs(d) <= 1e-12 * self.a * self.a:
            return "repeated"
        return "real" if d > 0 else "complex"

    def _coef(self):
        a, h0, h1 = self.a, self.h0, self.h1
        k = self.kind()
        if k == "real":
            sq = math.sqrt(self.disc)
            p1, p2 = (-a + sq) / 2.0, (-a - sq) / 2.0   # p1 slow, p2 fast
            c1 = (h1 - p2 * h0) / (p1 - p2)
            return k, (p1, p2, c1, h0 - c1)
        if k == "repeated":
            p = -a / 2.0
            return k, (p, h0, h1 - p * h0)
        sig, om = a / 2.0, math.sqrt(-self.disc) / 2.0
        return k, (sig, om, h0, (h1 + sig * h0) / om)

    def __call__(self, t):
        t = np.asarray(t, float)
        k, c = self._coef()
        if k == "real":
            p1, p2, c1, c2 = c
            return c1 * np.exp(p1 * t) + c2 * np.exp(p2 * t)
        if k == "repeated":
            p, c0, c1 = c
            return (c0 + c1 * t) * np.exp(p * t)
        sig, om, h0, cs = c
        return np.exp(-sig * t) * (h0 * np.cos(om * t) + cs * np.sin(om * t))

    def tail(self, t):
        """F(t) = integral of y from t to infinity."""
        k, c = self._coef()
        if k == "real":
            p1, p2, c1, c2 = c
            return -c1 / p1 * math.exp(p1 * t) - c2 / p2 * math.exp(p2 * t)
        if k == "repeated":
            p, c0, c1 = c
            return math.exp(p * t) * (-(c0 + c1 * t) / p + c1 / (p * p))
        sig, om, h0, cs = c
        lam = complex(-sig, om)
        K = complex(h0, -cs)
        return float((-K / lam * np.exp(lam * t)).real)

    def envelope(self, t):
        """A bound |y(s)| <= envelope(t) for all s >= t."""
        k, c = self._coef()
        if k == "real":
            p1, p2, c1, c2 = c
            return (abs(c1) + abs(c2)) * math.exp(p1 * t)
        if k == "repeated":
            p, c0, c1 = c
            # f(s) = (|c0| + |c1| s) e^{p s} rises until s* = 1/|p| - |c0|/|c1|, then falls
            s_star = 1.0 / abs(p) - abs(c0) / abs(c1) if c1 else 0.0
            s0 = max(t, s_star)
            return (abs(c0) + abs(c1) * s0) * math.exp(p * s0)
        sig, om, h0, cs = c
        return math.hypot(h0, cs) * math.exp(-sig * t)

    def zeros(self):
        """Positive zero crossings: list (real/repeated) or (t0, period/2) (complex)."""
        k, c = self._coef()
        if k == "real":
            p1, p2, c1, c2 = c
            if c1 == 0 or -c2 / c1 <= 0:
                return []
            t = math.log(-c2 / c1) / (p1 - p2)
            return [t] if t > 0 else []
        if k == "repeated":
            p, c0, c1 = c
            if c1 == 0:
                return []
            t = -c0 / c1
            return [t] if t > 0 else []
        sig, om, h0, cs = c
        phi = math.atan2(cs, h0)
        t0 = (phi + math.pi / 2.0) / om
        while t0 <= 0:
            t0 += math.pi / om
        while t0 - math.pi / om > 0:
            t0 -= math.pi / om
        return (t0, math.pi / om)

    def l1(self):
        """Integral of |y| over [0, inf), closed form from the zero crossings."""
        k = self.kind()
        z = self.zeros()
        if k != "complex":
            pts = [0.0] + list(z)
            total = sum(abs(self.tail(a) - self.tail(b)) for a, b in zip(pts, pts[1:]))
            return total + abs(self.tail(pts[-1]))
        t0, half = z
        sig = self.a / 2.0
        q = math.exp(-sig * half)
        F0 = self.tail(t0)
        return abs(self.tail(0.0) - F0) + abs(F0) * (1.0 + q) / (1.0 - q)


def _path(g: ESOGains, inp="g") -> _SecondOrder:
    A = error_matrix(g)
    b = B_G if inp == "g" else B_RHO
    return _SecondOrder(g.l1, g.l2, float(C_EX @ b), float(C_EX @ A @ b))


def impulse_response(g: ESOGains, t, inp="g") -> np.ndarray:
    """Continuous impulse response h(t) from ``inp`` ('g' or 'rho') to e_x (closed form)."""
    return _path(g, inp)(t)


def l1_norm_continuous(g: ESOGains, inp="g") -> float:
    """||h||_1 of the continuous error system from ``inp`` to e_x [s for 'g', - for 'rho'].

    Closed form: h solves h'' + l1 h' + l2 h = 0; the integral between
    consecutive zero crossings follows from the antiderivative, and for
    complex poles the crossings are spaced pi/omega with a geometric decay
    q = exp(-sigma pi/omega) of the lobes.
    """
    return _path(g, inp).l1()


def discrete_impulse_response(g: ESOGains, dt: float, n: int, inp="g") -> np.ndarray:
    """h_d[m] = C (I + dt A)^{m-1} dt b for m = 0..n-1 (h_d[0] = 0)."""
    Ad = np.eye(2) + dt * error_matrix(g)
    v = dt * (B_G if inp == "g" else B_RHO)
    out = np.zeros(n)
    for m in range(1, n):
        out[m] = v[1]
        v = Ad @ v
    return out


def discrete_spectral_radius(g: ESOGains, dt: float) -> float:
    """Largest |eigenvalue| of I + dt A (the Euler observer is stable iff < 1)."""
    return float(np.max(np.abs(np.linalg.eigvals(np.eye(2) + dt * error_matrix(g)))))


def _power_sum_bound(Ad, tol=0.5):
    """S >= sum_{j>=0} ||Ad^j||_2 (rigorous), from the first m with ||Ad^m|| <= tol."""
    P = np.eye(2)
    acc, th = 0.0, np.linalg.norm(P, 2)
    for _ in range(100000):
        acc += th  # ||Ad^j||, worked out once (as the previous power's next)
        P = P @ Ad
        th = np.linalg.norm(P, 2)
        if th <= tol:
            return acc / (1.0 - th)
    return math.inf


def l1_norm_discrete(g: ESOGains, dt: float, inp="g", rtol=1e-13) -> float:
    """sum_m |h_d[m]| of the forward-Euler error system from ``inp`` to e_x.

    Summed until a rigorous tail bound ||C|| ||v_m|| sum_j ||Ad^j|| is below
    ``rtol`` times the sum. ``inf`` if the Euler observer is unstable.
    """
    if discrete_spectral_radius(g, dt) >= 1.0:
        return math.inf
    Ad = np.eye(2) + dt * error_matrix(g)
    S = _power_sum_bound(Ad)
    a, b, c, d = Ad.ravel()
    v0, v1 = dt * (B_G if inp == "g" else B_RHO)
    total = 0.0
    for m in range(10_000_000):
        total += abs(v1)
        v0, v1 = a * v0 + b * v1, c * v0 + d * v1
        if m % 64 == 0 and math.hypot(v0, v1) * S <= rtol * total:
            break
    return float(total)


def transient_time_continuous(g: ESOGains, e0, threshold: float) -> float:
    """Time after which the zero-input e_x(t) = C e^{At} e0 stays below ``threshold`` [s].

    Closed form (same second-order solution as the impulse response with
    y(0) = e_x0, y'(0) = l2 e_y0); the last crossing is found on a fine grid
    up to where a rigorous envelope is below the threshold, refined by
    bisection.
    """
    ey0, ex0 = float(e0[0]), float(e0[1])
    if threshold <= 0:
        return math.inf
    y = _SecondOrder(g.l1, g.l2, ex0, g.l2 * ey0)
    if y.envelope(0.0) <= threshold:
        return 0.0
    r = np.abs(np.roots([1.0, g.l1, g.l2]))
    step = 0.02 / r.max()
    T = step
    while y.envelope(T) > threshold:
        T *= 2.0
    t = np.arange(0.0, T + step, step)
    above = np.nonzero(np.abs(y(t)) > threshold)[0]
    if above.size == 0:
        return 0.0
    lo, hi = t[above[-1]], t[above[-1]] + step
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if abs(float(y(mid))) > threshold:
            lo = mid
        else:
            hi = mid
    return float(hi)


def formula_validity(alpha1, alpha2, eps1=0.005, dt=None) -> dict:
    """Is alpha1 eps1/alpha2 a valid sup-norm bound factor? Analytic verdicts and ratios.

    Returns ``continuous_valid`` (alpha1^2 >= 4 alpha2), ``discrete_valid``
    (also dt alpha1/eps1 <= 2; only with ``dt``), ``discrete_stable``, the
    damping ``zeta = alpha1/(2 sqrt(alpha2))`` and the ratios L1/DC
    (continuous and, with ``dt``, discrete; > 1 means the formula is not a bound).
    Raises :class:`ParameterError` for non-positive gains.
    """
    g = ESOGains(alpha1, alpha2, eps1)
    dc = theorem1_gain(g)
    out = {"alpha1": alpha1, "alpha2": alpha2, "eps1": eps1,
           "zeta": alpha1 / (2.0 * math.sqrt(alpha2)),
           "continuous_valid": bool(alpha1 * alpha1 >= 4.0 * alpha2),
           "l1_over_dc_continuous": l1_norm_continuous(g) / dc,
           "condition_continuous": "alpha1^2 >= 4 alpha2"}
    if dt is not None:
        stable = discrete_spectral_radius(g, dt) < 1.0
        out.update({"dt": dt, "dt_alpha1_over_eps1": dt * alpha1 / eps1,
                    "discrete_stable": bool(stable),
                    "discrete_valid": bool(out["continuous_valid"] and dt * alpha1 / eps1 <= 2.0),
                    "l1_over_dc_discrete": (l1_norm_discrete(g, dt) / dc) if stable else math.inf,
                    "condition_discrete": "alpha1^2 >= 4 alpha2 and dt alpha1/eps1 <= 2"})
    return out


def _grid_l1_discrete(l1, l2, dt, rtol=1e-10, n_max=4000):
    """Vectorised sum |h_d| over arrays of (l1, l2), for maps.

    Points with an unstable Euler observer get ``inf``. Stops when every tail
    estimate |v_m|/(1 - rho) is below ``rtol`` times the sum, or after
    ``n_max`` terms (then the value is a lower bound of the L1 norm, which
    only happens next to the stability border). Single points use the
    rigorous :func:`l1_norm_discrete`.
    """
    l1 = np.asarray(l1, float)
    l2 = np.asarray(l2, float)
    sq = np.sqrt((l1 * l1 - 4.0 * l2).astype(complex))
    rad = np.maximum(np.abs(1.0 + dt * (-l1 + sq) / 2.0), np.abs(1.0 + dt * (-l1 - sq) / 2.0))
    stable = rad < 1.0
    a, b, c, d = 1.0 - dt * l1, -dt, dt * l2, 1.0
    v0 = np.zeros_like(l1)
    v1 = np.full_like(l1, dt)
    tot = np.zeros_like(l1)
    fac = np.where(stable, 1.0 / np.maximum(1.0 - rad, 1e-300), np.inf)
    for m in range(n_max):
        tot += np.abs(v1)
        v0, v1 = a * v0 + b * v1, c * v0 + d * v1
        if m % 64 == 0:
            v0 = np.where(stable, v0, 0.0)
            v1 = np.where(stable, v1, 0.0)
            if np.all(np.hypot(v0, v1) * np.where(stable, fac, 0.0) <= rtol * tot):
                break
    return np.where(stable, tot, np.inf), stable


def validity_map(alpha1s, alpha2s, eps1, dt) -> dict:
    """Analytic verdict over a grid (cheap, vectorised): arrays indexed [i_alpha2, i_alpha1].

    ``code``: 0 formula valid (continuous and discrete), 1 valid for the
    continuous observer only, 2 not valid, 3 discrete observer unstable.
    ``ratio_d``: L1/DC of the discrete system (:func:`_grid_l1_discrete`).
    """
    a1 = np.asarray(alpha1s, float)
    a2 = np.asarray(alpha2s, float)
    A1, A2 = np.meshgrid(a1, a2)
    if np.any(A1 <= 0) or np.any(A2 <= 0) or not eps1 > 0:
        raise ParameterError("validity_map: alpha1, alpha2 and eps1 must be > 0")
    l1, l2 = A1 / eps1, A2 / eps1 ** 2
    cont = A1 * A1 >= 4.0 * A2
    disc = cont & (dt * A1 / eps1 <= 2.0)
    # where the impulse response keeps its sign (disc), sum |h_d| = DC gain exactly
    ratio = np.ones_like(l1)
    todo = ~disc
    L1d, stable_t = _grid_l1_discrete(l1[todo], l2[todo], dt)
    ratio[todo] = L1d / (l1[todo] / l2[todo])
    stable = np.ones_like(cont)
    stable[todo] = stable_t
    code = np.where(~stable, 3, np.where(disc, 0, np.where(cont, 1, 2)))
    return {"alpha1": a1, "alpha2": a2, "eps1": eps1, "dt": dt, "code": code,
            "ratio_d": ratio}


def euler_limits(g: ESOGains, dt: float) -> dict:
    """How far eps1 is from the forward-Euler observer's limits at the sample time ``dt`` [s].

    The continuous error poles are c_i / eps1 with c_i the roots of
    s^2 + alpha1 s + alpha2 (shape fixed by alpha1, alpha2). The Euler observer
    is stable iff |1 + dt c_i/eps1| < 1 for both, i.e. eps1 > dt max |c_i|^2 /
    (2 |Re c_i|) (= dt |c_fast|/2 for real poles): ``eps1_stable_min_s``. Its
    error keeps its sign (Theorem 1's formula a bound at ``dt``) iff also
    dt alpha1/eps1 <= 2: ``eps1_sign_min_s`` = dt alpha1/2 (real poles only).
    ``stability_margin`` = eps1 / eps1_stable_min_s (> 1: stable).
    """
    c = np.roots([1.0, g.alpha1, g.alpha2])
    stable_min = float(max(dt * abs(z) ** 2 / (2.0 * abs(z.real)) for z in c))
    real = bool(g.alpha1 * g.alpha1 >= 4.0 * g.alpha2)
    return {"eps1_s": g.eps1, "dt_s": dt, "eps1_stable_min_s": stable_min,
            "stability_margin": g.eps1 / stable_min,
            "eps1_sign_min_s": dt * g.alpha1 / 2.0 if real else math.inf,
            "sign_margin": g.eps1 / (dt * g.alpha1 / 2.0) if real else 0.0,
            "spectral_radius": discrete_spectral_radius(g, dt)}
