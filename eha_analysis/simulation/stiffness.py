r"""The plant's stiffness and the RK4 sub-steps it needs; what failed when a run diverges.

The plant is integrated by classic RK4 with a fixed number of sub-steps per
sample (:mod:`eha_analysis.core.kernels`). RK4 is explicit: it is stable for a
mode :math:`\lambda` of the plant's Jacobian only while :math:`h\lambda` lies
in its stability region (:math:`|R(h\lambda)| \le 1`,
:math:`R(z) = 1 + z + z^2/2 + z^3/6 + z^4/24`), which reaches
:math:`|h\lambda| = 2.785` on the negative real axis and :math:`2\sqrt 2 = 2.828`
on the imaginary axis. Some parameter sets make the plant much faster than the
paper's: a pilot valve of ``G_v = 1e-8`` m^3/(s Pa) ties a chamber to the
compensator with the time constant :math:`V_2/(\beta_e G_v)` of about 0.09 ms
(7e4 1/s at the rod end), and the cross-port relief valves, once open, act
with :math:`\beta_e G_{relief}(1/V_1 + 1/V_2)` (1.25e4 1/s at the rod end for
the paper's parameters: 2 sub-steps of 0.5 ms put :math:`h\lambda` at -6.2,
which is why the plant pushed onto the rod-end stop used to rest in a false
state, 20.54 MPa with the relief valves shut instead of 21.08 MPa).

Method (explicit RK4 kept, sub-steps chosen per run)
------------------------------------------------------------------------------------
1. The Jacobian :math:`\partial f/\partial x` of the one sympy definition
   (:func:`eha_analysis.core.model.plant_jacobian`, printed and compiled as
   ``plant_jacobian_mode``) is evaluated at the states a run can reach: the
   piston at 7 positions over the stroke, the chambers at the sea pressure and
   either one up to the relief setting, both valve states; and, for the *stiff
   regime*, the piston in contact with either end stop (``k_stop``,
   ``c_stop``) and the pressure difference past the relief setting in either
   direction (``G_relief``), with and without contact. 90 samples, inputs zero
   (they enter the Jacobian only through the slow volume terms).
2. For every eigenvalue, the largest stable step :math:`h_{max} = r(\arg\lambda)/|\lambda|`,
   with :math:`r` the radius of RK4's stability region along the ray of
   :math:`\lambda` (:func:`rk4_radius`; modes with Re >= 0, the slow
   compensator level and the rigid-body mode, take the imaginary-axis limit).
3. The sub-step is :data:`SAFETY` (0.8) of the smallest :math:`h_{max}`, i.e.
   :math:`|R(h\lambda)| \le 0.44` on the real axis: the fast mode is damped,
   not just bounded. Sub-steps per sample: ``ceil(dt / (SAFETY h_max))``, never
   fewer than ``[simulation] substeps`` and at most :data:`MAX_SUBSTEPS`; one
   count for free motion (``substeps``) and one, at least as large, for the
   stiff regime (``substeps_stiff``), which the integrator takes only in the
   samples that start in or reach end-stop contact or an open relief valve.

The paper preset needs 2 sub-steps in free motion (its fastest mode, the
valve at the rod end, -3.9e3 1/s: :math:`h\lambda = -1.96`, limit 2.23) and 6
in the stiff regime; its closed-loop runs never reach a stop or a relief
valve, so they are bitwise the fixed-step runs (``tests/reference_closedloop.json``).
An implicit step would remove the stability limit but not the accuracy
limit of the stiff modes, and would change every regression value; the
sub-step choice keeps the integrator, its event location and both engines'
bitwise equality. Cost of an estimate: about 1 ms, cached per plant
parameter vector, sample time and configured sub-steps.

Divergence
----------
A run that still diverges is diagnosed by :func:`diverged`: the failing sample
is integrated again from its start with :data:`RECHECK` (4) times the
sub-steps. If that stays within the sanity limits and differs from the
coarse result, or the plant needed more than :data:`MAX_SUBSTEPS`, the
integrator failed (the message says so and what to change); otherwise the
sub-step was within RK4's stability limit and the finer one fails as well:
the closed loop (or, open loop, the plant's own motion) diverges.
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass

import numpy as np

from eha_analysis.core import generated, variables
from eha_analysis.infra.errors import SimulationDiverged
from eha_analysis.simulation.plant import MAX_PRESSURE, MAX_SPEED, PlantModel, sane

#: RK4's stability limit |h lambda| on the negative real axis and on the imaginary axis.
RK4_REAL_LIMIT = 2.785293563405282
RK4_IMAG_LIMIT = 2.0 * math.sqrt(2.0)
#: Fraction of the stability limit the sub-step may use (|R| <= 0.44 on the real axis).
SAFETY = 0.8
#: Most sub-steps per sample the automatic choice takes (the range of [simulation] substeps).
MAX_SUBSTEPS = 10000
#: The diagnosis of a divergence integrates the failing sample again with this many times
#: the sub-steps.
RECHECK = 4
#: Regimes of the plant's Jacobian samples.
FREE, CONTACT, RELIEF, CONTACT_RELIEF = 0, 1, 2, 3
REGIMES = ("free motion", "end-stop contact", "relief valve open",
           "end-stop contact with a relief valve open")
_IX = {n: i for i, n in enumerate(variables.PARAM_NAMES)}


def rk4_growth(z):
    """RK4's amplification factor R(z) = 1 + z + z^2/2 + z^3/6 + z^4/24 (z = h lambda)."""
    return 1.0 + z * (1.0 + z * (0.5 + z * (1.0 / 6.0 + z / 24.0)))


_RADII = {}


def rk4_radius(lam) -> np.ndarray:
    """|h lambda| where the ray of each eigenvalue ``lam`` leaves RK4's stability region.

    For Re lambda < 0 the first radius (to 1e-3, rounded down) with |R| > 1 along
    the ray (2.785 on the real axis, about 2.6 to 2.9 in between); for
    Re lambda >= 0 the imaginary-axis limit 2 sqrt 2.
    """
    lam = np.atleast_1d(np.asarray(lam, complex))
    out = np.full(lam.shape, RK4_IMAG_LIMIT)
    left = lam.real < 0
    if np.any(left):
        # the angle from the negative real axis, 0..90 degrees, tabulated every 0.25 degree
        ang = np.degrees(np.arctan2(np.abs(lam[left].imag), -lam[left].real))
        tab = _radius_table()
        j = np.clip(ang / 0.25, 0, len(tab) - 1)
        lo = np.floor(j).astype(int)
        hi = np.minimum(lo + 1, len(tab) - 1)
        out[left] = np.minimum(tab[lo], tab[hi])  # the smaller neighbour: conservative
    return out


def _radius_table() -> np.ndarray:
    if "table" not in _RADII:
        theta = np.radians(np.arange(0.0, 90.0 + 1e-9, 0.25))
        r = np.arange(1, 3301) * 1e-3
        z = -np.cos(theta)[:, None] * r[None, :] + 1j * np.sin(theta)[:, None] * r[None, :]
        bad = np.abs(rk4_growth(z)) > 1.0 + 1e-12
        first = np.where(bad.any(axis=1), bad.argmax(axis=1), len(r))
        _RADII["table"] = np.where(first > 0, r[np.maximum(first - 1, 0)], 0.0)
    return _RADII["table"]


# ----------------------------------------------------------------------------- samples
def _samples(pvec):
    """States where the Jacobian is evaluated: (states (m, 5), rods (m,), regime (m,))."""
    p = lambda n: float(pvec[_IX[n]])  # noqa: E731
    L, Ps, dPr = p("stroke"), p("P_s0"), p("dP_relief")
    xs, rods, reg = [], [], []
    # inside the stroke; contact a penetration of 1e-6 of the stroke beyond a stop
    inside = np.linspace(0.0, L, 7)
    ends = (-1e-6 * L, L * (1.0 + 1e-6))
    closed = ((Ps, Ps), (Ps + 0.99 * dPr, Ps), (Ps, Ps + 0.99 * dPr))
    opened = ((Ps + 1.01 * dPr, Ps), (Ps, Ps + 1.01 * dPr))
    for positions, pressures, regime in ((inside, closed, FREE), (ends, closed, CONTACT),
                                         (inside, opened, RELIEF), (ends, opened,
                                                                    CONTACT_RELIEF)):
        for x1 in positions:
            for P1, P2 in pressures:
                for rod in (1.0, 0.0):
                    xs.append((x1, 0.0, P1, P2, 0.0))
                    rods.append(rod)
                    reg.append(regime)
    return np.array(xs), np.array(rods), np.array(reg)


@dataclass(frozen=True)
class Mode:
    """The mode of the plant that limits RK4's step in one regime (at one sample state)."""

    eigenvalue: complex  # 1/s
    h_max: float  # s: the largest stable RK4 step for it (SAFETY not applied)
    regime: str
    x1: float  # m
    P1: float  # Pa
    P2: float  # Pa
    rod_side: bool  # valve tied to the rod side (s = 1)

    def describe(self) -> str:
        lam = self.eigenvalue
        ev = f"{lam.real:.4g} 1/s" if abs(lam.imag) < 1e-9 * abs(lam) else \
            f"{lam.real:.4g} {'+-'} {abs(lam.imag):.4g}j 1/s"
        return (f"lambda = {ev} ({self.regime}, x1 = {self.x1:.4g} m, "
                f"valve tied to the {'rod' if self.rod_side else 'head'} side)")


def _limiting(J, xs, rods, regimes, mask):
    """The Mode with the smallest stable step among the samples in ``mask``."""
    idx = np.nonzero(mask)[0]
    lam = np.linalg.eigvals(J[idx])
    mag = np.abs(lam)
    with np.errstate(divide="ignore"):
        h = np.where(mag > 0, rk4_radius(lam.ravel()).reshape(lam.shape) / mag, np.inf)
    i, j = np.unravel_index(np.argmin(h), h.shape)
    k = idx[i]
    return Mode(complex(lam[i, j]), float(h[i, j]), REGIMES[regimes[k]], float(xs[k, 0]),
                float(xs[k, 2]), float(xs[k, 3]), bool(rods[k] > 0.5))


def _modes(pvec):
    xs, rods, regimes = _samples(pvec)
    J = generated.compiled().plant_jacobians(xs, rods, np.asarray(pvec, float))
    return (_limiting(J, xs, rods, regimes, regimes == FREE),
            _limiting(J, xs, rods, regimes, regimes != FREE))


def needed_substeps(dt, h_max) -> int:
    """Sub-steps per sample of length dt for a step within SAFETY of the stable h_max."""
    if not math.isfinite(h_max):
        return 1
    return max(1, math.ceil(dt / (SAFETY * h_max) * (1.0 - 1e-12)))


@dataclass(frozen=True)
class Stiffness:
    """The plant's fastest modes and the RK4 sub-steps per sample a run takes.

    ``substeps`` in free motion (at least the configured count), ``substeps_stiff``
    where an end stop is in contact or a relief valve is open (at least ``substeps``);
    ``need``/``need_stiff`` are the counts the stability limit asks for (before the
    configured floor and the :data:`MAX_SUBSTEPS` cap).
    """

    dt: float
    configured: int
    free: Mode
    stiff: Mode
    need: int
    need_stiff: int
    substeps: int
    substeps_stiff: int

    @property
    def capped(self) -> bool:
        """True if the plant needs more sub-steps than :data:`MAX_SUBSTEPS` somewhere."""
        return max(self.need, self.need_stiff) > MAX_SUBSTEPS

    @property
    def automatic(self) -> bool:
        """True if the run takes more sub-steps than configured somewhere in free motion."""
        return self.substeps > self.configured

    def h_lambda(self, stiff=False) -> float:
        """|h lambda| of the limiting mode at the run's sub-step (free or stiff regime)."""
        m, n = (self.stiff, self.substeps_stiff) if stiff else (self.free, self.substeps)
        return self.dt / n * abs(m.eigenvalue)

    def summary(self) -> str:
        """One line: sub-steps per sample in both regimes and the modes that set them."""
        return (f"{self.substeps} RK4 sub-steps per {self.dt * 1e3:g} ms sample in free motion "
                f"(configured {self.configured}; fastest {self.free.describe()}), "
                f"{self.substeps_stiff} in end-stop contact or with a relief valve open "
                f"(fastest {self.stiff.describe()})")

    def as_dict(self) -> dict:
        """Plain values for run metadata."""
        return {"substeps": self.substeps, "substeps_stiff": self.substeps_stiff,
                "substeps_configured": self.configured, "need": self.need,
                "need_stiff": self.need_stiff,
                "fastest_mode_free_1_s": abs(self.free.eigenvalue),
                "fastest_mode_stiff_1_s": abs(self.stiff.eigenvalue)}


_CACHE: dict = {}


def estimate(pvec, dt, configured) -> Stiffness:
    """The :class:`Stiffness` of plant parameter vector ``pvec`` for sample time dt [s].

    Cached per process by a digest of (pvec, dt, configured); about 1 ms when new.
    """
    pvec = np.ascontiguousarray(pvec, dtype=float)
    key = hashlib.sha256(pvec.tobytes() + np.array([dt, configured], float).tobytes()).digest()
    st = _CACHE.get(key)
    if st is None:
        free, stiff = _modes(pvec)
        need, need_stiff = needed_substeps(dt, free.h_max), needed_substeps(dt, stiff.h_max)
        n = min(max(int(configured), need), max(MAX_SUBSTEPS, int(configured)))
        ns = min(max(n, need_stiff), max(MAX_SUBSTEPS, n))
        st = Stiffness(float(dt), int(configured), free, stiff, need, need_stiff, n, ns)
        if len(_CACHE) > 256:
            _CACHE.clear()
        _CACHE[key] = st
    return st


def for_config(cfg, pm: PlantModel | None = None) -> Stiffness:
    """:func:`estimate` for a :class:`~eha_analysis.core.params.Config` (its plant, dt, sub-steps)."""
    pvec = variables.param_vector(cfg.plant) if pm is None else pm.pvec
    return estimate(pvec, cfg.simulation.dt, cfg.simulation.substeps)


# ----------------------------------------------------------------------------- divergence
#: Parameters whose effect on the limiting mode a failure message reports.
_SUSPECTS = ("G_v", "G_relief", "k_stop", "c_stop", "beta_e", "V_01", "V_02", "m_L", "C_i",
             "C_p", "C_e")


def _exponents(pvec, stiff) -> list:
    """(name, d ln |lambda| / d ln param) of the limiting mode, largest first."""
    base = _modes(pvec)[1 if stiff else 0].h_max
    out = []
    for name in _SUSPECTS:
        q = np.array(pvec, float)
        if q[_IX[name]] == 0:
            continue
        q[_IX[name]] *= 1.01
        h = _modes(q)[1 if stiff else 0].h_max
        out.append((name, -math.log(h / base) / math.log(1.01)))
    return sorted(out, key=lambda e: -abs(e[1]))


def _local_h_max(pvec, x) -> float:
    """RK4's stable step [s] for the modes at state x (both valve states); inf if x is
    non-finite or outside the stroke (where the chamber volumes are not physical)."""
    x = np.asarray(x, float)
    L = float(pvec[_IX["stroke"]])
    if not np.all(np.isfinite(x)) or not -0.01 * L <= x[0] <= 1.01 * L:
        return math.inf
    xs = np.array([x, x])
    rods = np.array([1.0, 0.0])
    J = generated.compiled().plant_jacobians(xs, rods, np.asarray(pvec, float))
    if not np.all(np.isfinite(J)):
        return math.inf
    return _limiting(J, xs, rods, np.zeros(2, int), np.ones(2, bool)).h_max


def _basic_reason(x) -> str:
    x = np.asarray(x, float)
    if not np.all(np.isfinite(x)):
        return "non-finite state"
    if abs(x[2]) >= MAX_PRESSURE or abs(x[3]) >= MAX_PRESSURE:
        return f"pressure beyond {MAX_PRESSURE:.0e} Pa"
    if abs(x[1]) >= MAX_SPEED:
        return f"piston speed beyond {MAX_SPEED:g} m/s"
    return "state at a sanity limit"


def _agree(a, b) -> bool:
    """Whether two end-of-sample states agree to 10 % (pressures, speed; position 1e-3 m)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    if not (np.all(np.isfinite(a)) and np.all(np.isfinite(b))):
        return False
    scale = np.array([1e-3, 0.01, 1e5, 1e5, 1e-3]) + 0.1 * np.maximum(np.abs(a), np.abs(b))
    return bool(np.all(np.abs(a - b) <= scale))


def diverged(pm: PlantModel, st: Stiffness, t, x_prev, w, extra, x_new, where,
             closed_loop=True) -> SimulationDiverged:
    """The error for a sample that left the sanity limits, saying what failed.

    Parameters
    ----------
    pm : PlantModel
    st : Stiffness
        The run's sub-steps (:func:`estimate`).
    t : float
        Start of the failing sample [s]; the error's time is ``t + dt`` (the failed state).
    x_prev, w, extra
        The last valid state, the pump speed [rad/s] held over the sample and the extra
        inputs (F, d1, d2).
    x_new : array_like
        The state the integrator returned (beyond a limit or non-finite).
    where : str
        Which run (e.g. ``controller C2``, ``open-loop run``).
    closed_loop : bool
        Whether a controller closes the loop (wording of the verdict).

    The same numbers give the same message in both engines: the check integrates
    the sample again with the direct inputs (:func:`PlantModel.step`).
    """
    dt = st.dt
    k = int(round(t / dt))
    h, hs = dt / st.substeps, dt / st.substeps_stiff
    # beyond RK4's stability limit for the fastest mode of the estimate (a capped count)
    over = h > st.free.h_max or hs > st.stiff.h_max
    # the same sample again, finer: RECHECK x the sub-steps, and enough for the modes at the
    # last valid state (it may lie outside the estimate's samples, e.g. far beyond P_s0)
    local = _local_h_max(pm.pvec, x_prev)
    n_fine = RECHECK * st.substeps
    if math.isfinite(local):
        n_fine = max(n_fine, math.ceil(dt / (0.5 * local)))
    n_fine = min(n_fine, RECHECK * max(MAX_SUBSTEPS, st.substeps))
    fine = pm.step(t, x_prev, w, dt, n_fine, extra,
                   substeps_stiff=max(n_fine, RECHECK * st.substeps_stiff))
    fine_ok = bool(sane(fine)) and not _agree(fine, x_new)
    steps = f"sample {k} from t = {t:.4f} s, {st.substeps} RK4 sub-steps of {h:.3g} s"
    if st.substeps_stiff > st.substeps:
        steps += f" ({st.substeps_stiff} of {hs:.3g} s in end-stop contact or relief)"
    basic = _basic_reason(x_new)
    if st.capped or over or fine_ok:
        stiff = hs > st.stiff.h_max and h <= st.free.h_max
        mode, hm = (st.stiff, hs) if stiff else (st.free, h)
        if st.capped:
            exps = ", ".join(f"{n}^{e:+.2f}" for n, e in _exponents(pm.pvec, stiff)[:3]
                             if abs(e) > 0.2)
            cause = (f"the plant's fastest mode, {mode.describe()}, needs "
                     f"{max(st.need, st.need_stiff)} sub-steps per sample for RK4's stability, "
                     f"more than the {MAX_SUBSTEPS} allowed (its rate scales as {exps}): "
                     f"this parameter set is too stiff for the explicit integrator")
        elif over:
            n = max(n_fine, math.ceil(dt / mode.h_max))
            cause = (f"the sub-step {hm:.3g} s exceeds RK4's stability limit "
                     f"{mode.h_max:.3g} s for the plant's fastest mode, {mode.describe()}: "
                     f"set [simulation] substeps = {n} (--substeps {n}) or more")
        else:
            cause = (f"with {n_fine} sub-steps the same sample stays finite (P1 = "
                     f"{fine[2]:.4g} Pa, P2 = {fine[3]:.4g} Pa, x2 = {fine[1]:.4g} m/s), so "
                     f"the stiffness estimate ({mode.describe()}) missed this state: set "
                     f"[simulation] substeps = {n_fine} (--substeps {n_fine})")
        reason = f"{basic} in {steps}; the integrator failed, not the " \
                 f"{'controller' if closed_loop else 'plant'}: {cause}"
        return SimulationDiverged(t + dt, x_new, variables.STATE_NAMES, reason,
                                  f"{where}: the plant integrator")
    who = ("the closed loop is unstable, not the integrator" if closed_loop
           else "the plant's own motion leaves the limits, not the integrator")
    reason = (f"{basic} in {steps}; {who}: the sub-steps are within RK4's stability limit for "
              f"the plant's fastest modes ({st.free.h_max:.3g} s in free motion, "
              f"{st.stiff.h_max:.3g} s in contact or relief) and {n_fine} sub-steps leave "
              f"the limits as well")
    return SimulationDiverged(t + dt, x_new, variables.STATE_NAMES, reason, where)
