r"""How far the plant's bulk modulus may stray from the controller's model: the beta ratio.

The controllers and observers carry a fixed model copy of the plant (section
3.1: 0.95 of Table 1's beta_e = 0.7 GPa, i.e. beta_ctrl = 0.665 GPa). A plant
whose effective bulk modulus differs from it (the oil at another depth or
temperature, more or less air) changes the loop gain of the hydraulic mode
that the law cancels. This module measures the range of the ratio

.. math:: r = \beta_{plant} / \beta_{ctrl}

over which each controller's loop works, two ways, with the oil models off
(a constant plant beta_e = r beta_ctrl, the controller's model held; the
paper's nominal mismatch is r = 1/0.95 = 1.053):

* **linear**: the sampled-data loop linearized as implemented
  (:func:`eha_analysis.analysis.margins.loop_analysis`, full plant with a
  zero-order hold, the forward-Euler ESOs and the law) at the positions
  :data:`POSITIONS` holding the load amplitude; the boundary is where a
  closed-loop pole leaves the unit circle at any of them (bisection in log r
  to :data:`RATIO_RTOL`); the gain margin (:func:`gain_margin`) of the least
  stable of those positions is reported against r;
* **simulated**: the 30 s paper scenario on the fast engine with the motor's
  speed and torque limits in the loop, each run classified
  (:func:`eha_analysis.simulation.classify.classify`); the boundary is where
  the class changes from ``stable`` to ``limit cycle`` (or ``diverged``),
  refined by bisection between the grid points :data:`SIM_GRID`.

The depth study maps the boundary to depths through the plant's modulus at
each depth (:mod:`eha_analysis.analysis.depth`).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field

import numpy as np

from eha_analysis.core.params import Config
from eha_analysis.infra.errors import ParameterError, SimulationDiverged
from eha_analysis.simulation import engine
from eha_analysis.simulation.classify import classify
from eha_analysis.simulation.controllers import TorqueLimit
from eha_analysis.simulation.energy import MotorParams, PumpParams

#: Positions of the linear check [m]: the reference's rest points and mid-stroke.
POSITIONS = (0.05, 0.15, 0.25)
#: Ratios of the gain-margin curve (mid-stroke) [-].
CURVE_GRID = (0.1, 0.2, 0.3, 0.5, 0.7, 1.0, 1.3, 1.6, 2.0, 3.0, 5.0)
#: Ratios simulated before the bisection refines a change of class [-].
SIM_GRID = (0.1, 0.14, 0.2, 0.3, 0.5, 0.75, 1.0, 1.3, 1.6, 2.0, 2.5, 3.0, 4.0, 5.0, 6.0)
#: Plant moduli with the paper's own 0.95 mismatch, searched for the softest plant a
#: controller's gains still work with [Pa].
MATCHED_GRID = (0.05e9, 0.1e9, 0.2e9, 0.3e9, 0.5e9)
#: Relative width to which a boundary is bisected [-].
RATIO_RTOL = 0.01
#: Controllers the linear analysis covers (C5's fal/fhan are not linearized).
LINEARIZED = ("C1-high", "C1-low", "C2", "C2-plain", "C4")


def ratio_config(cfg: Config, ratio) -> Config:
    """``cfg`` with a constant plant modulus ``ratio`` times the controller model's, the
    controller model held (its beta_e_factor adjusted) and the oil models off."""
    beta_ctrl = cfg.controller_model.beta_e
    beta = float(ratio) * beta_ctrl
    return cfg.with_overrides({"plant": {"beta_e": beta, "oil_model": 0.0},
                               "mismatch": {"beta_e_factor": beta_ctrl / beta}})


def gain_margin(L, dt, k_max=1.0e3) -> float:
    """Smallest factor k > 1 on the loop gain ``L`` (a discrete StateSpace, the loop broken
    at the plant input, negative feedback) at which the closed loop loses stability [-].

    From the closed-loop poles of ``A - k B (1 + k D)^-1 C`` (the stability rule of
    :func:`eha_analysis.analysis.margins.loop_analysis`), bisected in log k to 0.1 %:
    the upper gain margin without the frequency-response search. inf if the loop is
    still stable at ``k_max``.
    """
    from eha_analysis.analysis.margins import closed_loop_stable

    A, B, C, D = (np.asarray(M, float) for M in (L.A, L.B, L.C, L.D))

    def ok(k):
        return closed_loop_stable(np.linalg.eigvals(A - k * B @ np.linalg.solve(
            np.eye(D.shape[0]) + k * D, C)), dt)

    if not ok(1.0):
        return math.nan
    if ok(k_max):
        return math.inf
    lo, hi = 1.0, k_max
    while hi / lo > 1.001:
        mid = math.sqrt(lo * hi)
        lo, hi = (mid, hi) if ok(mid) else (lo, mid)
    return hi


def _loops(cfg, controller):
    """``loop(ratio, position)``: the linearized loop (margins off) at that ratio and position,
    each worked out once (the boundary's bisection and the margin curve share ratios)."""
    from eha_analysis.analysis.margins import loop_analysis

    made, configs = {}, {}

    def loop(ratio, x):
        if (ratio, x) not in made:
            if ratio not in configs:
                configs[ratio] = ratio_config(cfg, ratio)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                made[ratio, x] = loop_analysis(configs[ratio], controller, x, margins=False)
        return made[ratio, x]
    return loop


def _bisect(ok, good, bad):
    """Bisect in log ratio between a ``good`` (ok) and a ``bad`` (not ok) ratio; returns
    (last good, first bad)."""
    while abs(math.log(bad / good)) > RATIO_RTOL:
        mid = math.sqrt(good * bad)
        if ok(mid):
            good = mid
        else:
            bad = mid
    return good, bad


def _edges(ok, grid, nominal):
    """(lower, upper) boundary pairs (last good, first bad) around ``nominal`` on ``grid``,
    each None where no change of ``ok`` is found inside the grid."""
    if not ok(nominal):
        raise ParameterError(f"the loop is not stable at the nominal ratio {nominal:.4g}: no "
                             "boundary to look for")
    lo = [r for r in grid if r < nominal]
    hi = [r for r in grid if r > nominal]
    lower = upper = None
    good = nominal
    for r in reversed(lo):
        if not ok(r):
            lower = _bisect(ok, good, r)
            break
        good = r
    good = nominal
    for r in hi:
        if not ok(r):
            upper = _bisect(ok, good, r)
            break
        good = r
    return lower, upper


@dataclass(frozen=True)
class BetaBoundary:
    """Where one controller's loop stops working against the beta ratio (module docstring).

    Attributes
    ----------
    controller : str
    beta_ctrl_Pa : float
        The controller model's bulk modulus [Pa].
    nominal_ratio : float
        The paper's plant / model ratio (1 / mismatch.beta_e_factor) [-].
    linear_lower, linear_upper : tuple or None
        (last stable ratio, first unstable ratio) of the linearized loop below and above
        the nominal; None where the loop stays stable over the grid (nan for C5,
        which is not linearized).
    sim_lower, sim_upper : tuple or None
        (last ``stable`` ratio, first ``limit cycle`` or ``diverged`` ratio) of the runs.
    curve : list of dict
        Against the ratio: stable at every position of :data:`POSITIONS`, the smallest
        upper gain margin over them (:func:`gain_margin`) and where, and the largest
        closed-loop pole magnitude.
    runs : list of dict
        Each simulated ratio: class, its reasons, ||e||_max.
    grid : tuple
        The ratios searched.
    matched_softest : tuple or None
        (softest stable plant modulus, first not stable) [Pa] when the controller's model
        follows the plant with the paper's 0.95 mismatch (a soft circuit, not a mismatch),
        searched down from Table 1's over :data:`MATCHED_GRID`; None if stable over it.
    """

    controller: str
    beta_ctrl_Pa: float
    nominal_ratio: float
    linear_lower: tuple | None
    linear_upper: tuple | None
    sim_lower: tuple | None
    sim_upper: tuple | None
    curve: list = field(default_factory=list)
    runs: list = field(default_factory=list)
    grid: tuple = SIM_GRID
    linearized: bool = True
    matched_softest: tuple | None = None

    def to_dict(self) -> dict:
        """Plain values (JSON-able)."""
        def pair(p):
            return None if p is None else [float(p[0]), float(p[1])]
        return {"controller": self.controller, "beta_ctrl_Pa": self.beta_ctrl_Pa,
                "nominal_ratio": self.nominal_ratio, "linearized": self.linearized,
                "linear_lower": pair(self.linear_lower), "linear_upper": pair(self.linear_upper),
                "sim_lower": pair(self.sim_lower), "sim_upper": pair(self.sim_upper),
                "matched_softest_Pa": pair(self.matched_softest),
                "grid": list(self.grid), "curve": self.curve, "runs": self.runs}


def _sim_row(cfg, controller, ratio, motor, eta, duration, ratio_cfg=True):
    tl = TorqueLimit(T_peak=motor.T_peak, J=motor.J, B_v=motor.B_v, eta_mech=eta) \
        if motor.J > 0 else None
    try:
        run = engine.simulate(ratio_config(cfg, ratio) if ratio_cfg else cfg, controller,
                              duration=duration, w_max=motor.w_max, torque_limit=tl)
    except SimulationDiverged as exc:
        return {"ratio": float(ratio), "class": "diverged", "reasons": [str(exc)],
                "e_max_m": None}
    rc = classify(run)
    return {"ratio": float(ratio), "class": rc.kind, "reasons": list(rc.reasons),
            "e_max_m": float(run.metrics()["e_max_m"])}


def beta_boundary(cfg: Config | None = None, controller="C1-high",
                  motor: MotorParams | None = None, pump: PumpParams | None = None,
                  duration=None, linear=True) -> BetaBoundary:
    """The linear and the simulated boundaries of one controller (module docstring).

    Parameters
    ----------
    cfg : Config, optional
        The base parameter set (paper preset; its oil models are switched off).
    controller : str
        A paper controller (C5 is simulated only).
    motor, pump : optional
        The motor's limits act in the simulated runs (defaults: the 1 kW servo motor).
    duration : float, optional
        Length of each run [s] (default the whole scenario).
    linear : bool
        Also the linearized loop's boundary and margin curve.

    Examples
    --------
    >>> from eha_analysis.analysis.beta_ratio import beta_boundary
    >>> b = beta_boundary(controller="C1-high", duration=3.0, linear=False)
    >>> b.sim_upper is not None and 1.3 < b.sim_upper[0] < 2.5
    True
    """
    cfg = Config() if cfg is None else cfg
    motor = MotorParams() if motor is None else motor
    eta = (PumpParams() if pump is None else pump).eta_mech
    nominal = 1.0 / cfg.mismatch.beta_e_factor
    cache = {}
    classes = {}  # by the run's parameter set: a matched plant below may be one of these

    def sim(r):
        if r not in cache:
            c = ratio_config(cfg, r)
            cache[r] = _sim_row(c, controller, r, motor, eta, duration, ratio_cfg=False)
            classes[c] = cache[r]["class"]
        return cache[r]["class"] == "stable"

    s_lo, s_hi = _edges(sim, SIM_GRID, nominal)
    runs = [cache[r] for r in sorted(cache)]
    # the softest plant the gains work with when the model follows it (the 0.95 mismatch)
    matched = {}

    def soft_ok(beta):
        if beta not in matched:
            c = cfg.with_overrides({"plant": {"beta_e": float(beta), "oil_model": 0.0}})
            matched[beta] = classes.get(c) or _sim_row(c, controller, 1.0, motor, eta,
                                                        duration, ratio_cfg=False)["class"]
        return matched[beta] == "stable"

    soft = None
    if soft_ok(cfg.plant.beta_e):
        good = cfg.plant.beta_e
        for b in reversed(MATCHED_GRID):
            if b < good and not soft_ok(b):
                soft = _bisect(soft_ok, good, b)
                break
            good = min(good, b)
    lin_lo = lin_hi = None
    curve = []
    do_linear = linear and controller in LINEARIZED
    if do_linear:
        loop = _loops(cfg, controller)
        lin_lo, lin_hi = _edges(lambda r: all(loop(r, x).stable for x in POSITIONS),
                                SIM_GRID, nominal)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            for r in CURVE_GRID:
                loops = [loop(r, x) for x in POSITIONS]
                stable = all(lp.stable for lp in loops)
                gms = [gain_margin(lp.L, lp.dt) for lp in loops] if stable else [math.nan]
                k = int(np.argmin(gms)) if stable else 0
                curve.append({"ratio": r, "stable": stable,
                              "gain_margin": float(gms[k]) if stable and math.isfinite(gms[k])
                              else None,
                              "position_m": POSITIONS[k] if stable else None,
                              "max_pole": float(max(np.max(np.abs(lp.closed_loop_poles))
                                                    for lp in loops))})
    return BetaBoundary(controller=controller, beta_ctrl_Pa=float(cfg.controller_model.beta_e),
                        nominal_ratio=nominal, linear_lower=lin_lo, linear_upper=lin_hi,
                        sim_lower=s_lo, sim_upper=s_hi, curve=curve, runs=runs,
                        linearized=do_linear, matched_softest=soft)


def boundary_text(b: dict) -> str:
    """One line from :meth:`BetaBoundary.to_dict`: where the loop stops working, simulated
    and linear."""
    def side(p, word):  # p = (last good, first bad): the boundary lies between them
        return f"{word} {min(p):.3g}-{max(p):.3g}" if p is not None else None

    def both(lo, hi, none):
        parts = [x for x in (side(lo, "below"), side(hi, "above")) if x]
        return ", ".join(parts) if parts else none

    grid = f"{b['grid'][0]:g}-{b['grid'][-1]:g}"
    sim = both(b["sim_lower"], b["sim_upper"], f"stable over {grid}")
    where = "/".join(f"{x:g}" for x in POSITIONS)
    lin = both(b["linear_lower"], b["linear_upper"], f"stable over {grid}") \
        if b["linearized"] else "not linearized"
    return (f"{b['controller']}: its runs stop being stable {sim}; its linearized loop (at "
            f"x1 = {where} m) is unstable {lin}")
