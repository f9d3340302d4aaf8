r"""Margins of the linearized sampled-data loops (plant, ESOs, control law) at rest points.

Loop analysis
-------------
:func:`loop_analysis` linearizes the sampled-data loop **as implemented**:
the full plant discretized with a zero-order hold at the controller sample
time, the two forward-Euler LESOs and the control law taken from
:mod:`eha_analysis.simulation.closedloop` (``eso_blocks``, ``controller_block``) and
linearized with ``control.linearize`` at the operating point (the observer
updates are affine, so the one-sided difference is exact up to round-off;
the backstepping law is affine in its inputs except through alpha-hat(y1),
beta-hat(y1), which multiply terms that vanish at rest). The loop is broken
at the plant input w; L = -(w_controller / w_plant). Margins come from
``control.stability_margins`` on the loop's exact frequency response (the
discrete StateSpace evaluated on the unit circle) in the band
[:data:`MARGIN_OMEGA_MIN`, Nyquist]; python-control's polynomial method is
not used because the ~10th-order discrete loop's transfer-function
coefficients are ill-conditioned. The default operating point holds the
scenario's load amplitude (200 N), which keeps the pressure-operated valve
off its switching surface. A test checks the closed-loop poles against
``control.linearize`` of the nonlinear interconnection of
:func:`eha_analysis.simulation.closedloop.build_loop`.
"""

from __future__ import annotations

import math
from contextlib import contextmanager
from dataclasses import dataclass
from functools import lru_cache

import control as ct
import numpy as np

from eha_analysis.analysis.linear import (
    SLOW_MODE_RAD_S,
    check_position,
    frequency_response,
    linearize,
    numeric_subs,
)
from eha_analysis.core import model
from eha_analysis.core.params import Config
from eha_analysis.infra.budget import SweepClock
from eha_analysis.infra.errors import ParameterError
from eha_analysis.infra.parallel import progress_bar
from eha_analysis.simulation.blocks import controller_block, eso_blocks
from eha_analysis.simulation.controllers import (
    ADRCGains,
    BacksteppingGains,
    PIDGains,
    paper_gains,
)

#: Lowest frequency [rad/s] of the band in which loop margins are searched. Below it the loop
#: is dominated by the integrators and, with leakage, by the slow pressure-level mode (time
#: constants of hours), whose crossings say nothing about a 30 s positioning task.
MARGIN_OMEGA_MIN = 1.0e-2


@dataclass
class LoopResult:
    """Linearized sampled-data loop of one controller at one operating point.

    Margins are python-control's (``stability_margins`` with ``returnall``)
    on the loop's frequency response in [:data:`MARGIN_OMEGA_MIN`, 0.999
    pi/dt]. With several gain crossovers python-control reports the phase
    margin of smallest magnitude, with its sign: PM = (angle L mod 360) - 180,
    so PM < 0 at a crossing means L passes the unit circle beyond -180 deg; a
    stable loop can have that (e.g. when |L| > 1 again near the Nyquist
    frequency); the closed-loop poles decide stability, and the delay margin
    is the unambiguous robustness number.

    Attributes
    ----------
    controller : str
    position : float [m]
    force : float [N]
    dt : float [s]
        Sample time of the loop.
    L, S, T : control.StateSpace
        Loop gain at the plant input, sensitivity 1/(1+L), complementary
        sensitivity L/(1+L) (discrete, ``dt``).
    gain_margin_upper : float
        Smallest gain increase factor that destabilizes [-] (inf if none).
    gain_margin_lower : float
        Largest gain decrease factor (< 1) that destabilizes [-] (0 if none).
    phase_margin_deg : float
        python-control's phase margin (smallest |PM| over the crossovers).
    gain_crossover_rad_s : float
        Frequency of that crossover (nan if |L| never crosses 1).
    delay_margin_s : float
        Smallest extra input delay that destabilizes: min over crossovers of
        (phase lag to -180 deg)/omega_c [s].
    crossovers : list of (omega [rad/s], PM [deg])
    phase_crossovers : list of (omega [rad/s], GM [-])
    stability_margin : float
        min |1 + L| [-] = 1/Ms.
    Ms, Mt : float
        Peaks of |S| and |T| in the band.
    closed_loop_poles : numpy.ndarray
        z-plane poles of the closed loop.
    stable : bool
        All closed-loop poles inside the unit circle, except modes slower than
        :data:`SLOW_MODE_RAD_S` (the position integrator's pressure-level mode
        sits at z = 1), which may not grow faster than that rate.
    """

    controller: str
    position: float
    force: float
    dt: float
    L: ct.StateSpace
    S: ct.StateSpace
    T: ct.StateSpace
    gain_margin_upper: float
    gain_margin_lower: float
    phase_margin_deg: float
    gain_crossover_rad_s: float
    delay_margin_s: float
    crossovers: list
    phase_crossovers: list
    stability_margin: float
    Ms: float
    Mt: float
    closed_loop_poles: np.ndarray
    stable: bool

    def to_dict(self) -> dict:
        """Plain numbers for JSON (the systems are left out)."""
        gm = self.gain_margin_upper
        z = self.closed_loop_poles
        fast = z[np.abs(np.log(np.abs(z) + 0j)) / self.dt >= SLOW_MODE_RAD_S] if len(z) else z
        return {"controller": self.controller, "position_m": self.position,
                "force_N": self.force, "dt_s": self.dt,
                "gain_margin": gm if math.isfinite(gm) else None,
                "gain_margin_dB": 20 * math.log10(gm) if math.isfinite(gm) else None,
                "gain_margin_lower": self.gain_margin_lower,
                "phase_margin_deg": self.phase_margin_deg,
                "gain_crossover_rad_s": self.gain_crossover_rad_s,
                "delay_margin_s": self.delay_margin_s,
                "crossovers": [list(c) for c in self.crossovers],
                "phase_crossovers": [list(c) for c in self.phase_crossovers],
                "stability_margin": self.stability_margin, "Ms": self.Ms, "Mt": self.Mt,
                "max_closed_loop_pole_magnitude":
                    float(np.max(np.abs(fast))) if len(fast) else None,
                "stable": bool(self.stable)}


def loop_analysis(cfg: Config, controller="C1-high", position=0.15, force=None,
                  direction="extend", gains=None, margins=True) -> LoopResult:
    """Loop gain, S, T, margins of the linearized sampled-data loop (plant input broken).

    Parameters
    ----------
    cfg : Config
        Plant, controller model copy, scenario (the load amplitude) and sample time.
    controller : str
        'C1-high', 'C1-low', 'C2' or 'C4' (C5's fal/fhan are not linearized).
    position : float
        Operating position [m]; the reference rests there (x_start = position,
        linearized at t = 0, before the move starts).
    force : float, optional
        Held load [N]; default the scenario's load amplitude (200 N), which
        keeps the pressure-operated valve on the rod side (at zero load the
        point lies on the valve's switching surface). The ESO extended states
        take their consistent values (x4-hat = force/m_L, x5-hat = 0).
    direction : str
        Valve branch of the plant linearization.
    gains : optional
        The controller's gains (default: the paper's, :func:`paper_gains`).
    margins : bool
        False: the closed-loop poles and ``stable`` only (the margins nan, the
        crossover lists empty), without the frequency-response search that costs
        nine tenths of the analysis.

    Examples
    --------
    >>> import eha_analysis as eha
    >>> lp = eha.loop_analysis(eha.load(), "C4", 0.15)
    >>> lp.stable
    True
    """
    import warnings

    plant = cfg.plant
    x1 = check_position(position, plant)
    if force is None:
        force = float(cfg.scenario.load.amplitude)
    if gains is None:
        gains = paper_gains(controller)
    if cfg.scenario.trajectory.t_extend <= 0:
        raise ParameterError("scenario.trajectory.t_extend must be > 0 for the loop analysis "
                             "(the reference must rest at t = 0)")
    ccfg = cfg.with_overrides({"scenario": {"trajectory": {"x_start": x1}}})
    dt = cfg.simulation.dt
    lm, Pd = _sampled_plant(plant, x1, direction, float(force), dt)
    cm = cfg.controller_model
    y3 = float(model.load_force_x3(lm.op.state[2], lm.op.state[3], numeric_subs(plant)))
    syslist = [Pd]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        if isinstance(gains, BacksteppingGains):
            ctrl = controller_block(ccfg, gains)
            x4h = y3 / cm.m_L if gains.use_observers else 0.0
            c_lin = ct.linearize(ctrl, [], [x1, 0.0, y3, x4h, 0.0], t=0.0, copy_names=True)
            syslist.append(_rename(c_lin, "ctrl_lin", None))
            if gains.use_observers:
                load, comp = eso_blocks(ccfg, gains.observer)
                l_lin = ct.linearize(load, [0.0, x4h], [0.0, y3], t=0.0, copy_names=True)
                c2 = ct.linearize(comp, [y3, 0.0], [x1, 0.0, y3, 0.0], t=0.0, copy_names=True)
                syslist += [_rename(l_lin, "eso_load_lin", dt), _rename(c2, "eso_comp_lin", dt)]
        elif isinstance(gains, PIDGains):
            ctrl = controller_block(ccfg, gains)
            c_lin = ct.linearize(ctrl, np.zeros(ctrl.nstates), [x1, 0.0], t=0.0,
                                 copy_names=True)
            syslist.append(_rename(c_lin, "ctrl_lin", dt))
        elif isinstance(gains, ADRCGains):
            # the TD (v1, v2) sees only the reference; the ESO and the NLSEF are linear
            # in fal's linear zone |e| <= delta, where a rest point's errors lie
            ctrl = controller_block(ccfg, gains)
            c_lin = ct.linearize(ctrl, [x1, 0.0, x1, 0.0], [x1], t=0.0, copy_names=True)
            syslist.append(_rename(c_lin, "ctrl_lin", dt))
        else:
            raise ParameterError(f"controller gains {type(gains).__name__}: not linearized")
        Topen = ct.interconnect(syslist, inputs=["u"], outputs=["w"], check_unused=False,
                                dt=dt, name="open_loop")
    Topen = ct.ss(Topen.A, Topen.B, Topen.C, Topen.D, dt)
    L = -Topen
    one = ct.ss([], [], [], [[1.0]], dt)
    S = ct.feedback(one, L)
    T = ct.feedback(L, one)
    if not margins:
        cl = np.linalg.eigvals(T.A)
        nan = math.nan
        return LoopResult(controller, x1, float(force), dt, L, S, T, nan, nan, nan, nan, nan,
                          [], [], nan, nan, nan, cl, closed_loop_stable(cl, dt))
    omega = np.logspace(math.log10(MARGIN_OMEGA_MIN), math.log10(0.999 * math.pi / dt), 3000)
    Lw = frequency_response(L, omega)
    with warnings.catch_warnings(), _vectorized_frd_eval():
        warnings.simplefilter("ignore")
        fr = ct.frd(Lw, omega, dt=dt)
        gms, pms, sms, wpcs, wgcs, wmss = ct.stability_margins(fr, returnall=True)
    gms, pms, wpcs, wgcs = (np.atleast_1d(np.asarray(v, float)) for v in (gms, pms, wpcs, wgcs))
    crossovers = [(float(w), float(p)) for w, p in zip(wgcs, pms)]
    phase_x = [(float(w), float(g)) for w, g in zip(wpcs, gms)]
    ups = [g for _, g in phase_x if g > 1]
    los = [g for _, g in phase_x if g < 1]
    if crossovers:
        k = int(np.argmin(np.abs(pms)))
        pm, wgc = float(pms[k]), float(wgcs[k])
        # phase lag still available at each crossover: (PM mod 360) in (0, 360]
        lags = [((p % 360.0) or 360.0) for p in pms]
        delay = float(min(math.radians(lag) / w for lag, w in zip(lags, wgcs)))
    else:
        pm, wgc, delay = math.inf, math.nan, math.inf
    S_w = 1.0 / (1.0 + Lw)
    Ms = float(np.max(np.abs(S_w)))
    Mt = float(np.max(np.abs(Lw * S_w)))
    cl = np.linalg.eigvals(T.A)
    return LoopResult(controller, x1, float(force), dt, L, S, T,
                      float(min(ups)) if ups else math.inf, float(max(los)) if los else 0.0,
                      pm, wgc, delay, crossovers, phase_x, float(1.0 / Ms), Ms, Mt, cl,
                      closed_loop_stable(cl, dt))


@contextmanager
def _vectorized_frd_eval():
    """Within the block, python-control's interpolating FRD evaluates its spline at all
    frequencies of a call at once (one ``scipy.interpolate.splev`` per call, not one per
    frequency).

    ``stability_margins`` evaluates the loop's smoothed FRD on its whole 3000-point grid a
    few times per search and at single points in its root searches; python-control's
    ``FRD.eval`` calls ``splev`` once per frequency (145 000 calls for the report's loops,
    a quarter of the linear section). FITPACK evaluates each point on its own (it finds
    the knot interval of each point from the previous one, in either direction), so the
    values, and the margins, are the same to the bit (``tests/test_margins.py``).
    """
    from control import frdata
    from scipy.interpolate import splev

    before = frdata.FRD.eval
    # the spline python-control keeps (``_ifunc``, 0.10.2) and its output step; a version
    # without them evaluates as it always does
    process = getattr(frdata, "_process_frequency_response", None)

    def eval(self, omega, squeeze=None):  # noqa: A001 - python-control's name
        if getattr(self, "_ifunc", None) is None or process is None:
            return before(self, omega, squeeze=squeeze)
        w = np.array(omega, ndmin=1)
        if w.ndim > 1:
            raise ValueError("input list must be 1D")
        if any(w.imag > 0):
            raise ValueError("eval can only accept real-valued frequencies")
        out = np.empty((self.noutputs, self.ninputs, len(w)), dtype=complex)
        for i in range(self.noutputs):
            for j in range(self.ninputs):
                re, im = splev(w.real, self._ifunc[i, j], der=0)
                out[i, j, :] = re + 1.0j * im
        return process(self, omega, out, squeeze=squeeze)

    frdata.FRD.eval = eval
    try:
        yield
    finally:
        frdata.FRD.eval = before


def closed_loop_stable(cl, dt) -> bool:
    """All closed-loop z-plane poles ``cl`` inside the unit circle, except modes slower than
    :data:`SLOW_MODE_RAD_S`, which may not grow faster than that rate (:class:`LoopResult`)."""
    rate = np.log(np.abs(cl) + 1e-300) / dt
    slow = np.abs(np.log(cl + 0j)) / dt < SLOW_MODE_RAD_S
    return bool(np.all(np.where(slow, rate < SLOW_MODE_RAD_S, np.abs(cl) < 1.0)))


@lru_cache(maxsize=64)
def _sampled_plant(plant, x1, direction, force, dt):
    """(the full plant's linearization, its zero-order-hold discretization w -> y1, y2, y3) at
    one operating point: shared by the loops of every controller and gain set there (the C5
    gain study analyses 28 gain sets at one point)."""
    lm = linearize(plant, x1, direction, "full", force)
    Pd = ct.c2d(lm.ss("w", ["x1", "x2", "x3"], scaled=True), dt, "zoh")
    return lm, ct.ss(Pd.A, Pd.B, Pd.C, Pd.D, dt, inputs=["u"], outputs=["y1", "y2", "y3"],
                     name="plant_lin")


def _rename(sys, name, dt):
    """A StateSpace copy with a new system name (and timebase), keeping the signal names."""
    return ct.ss(sys.A, sys.B, sys.C, sys.D, dt if dt is not None else sys.dt,
                 inputs=sys.input_labels, outputs=sys.output_labels, name=name)


@dataclass
class LoopStudy:
    """Loop analyses of several controllers at several positions (``rows``: LoopResult.to_dict)."""

    results: list

    @property
    def rows(self):
        return [r.to_dict() for r in self.results]


def loop_study(cfg, controllers=("C1-high", "C2", "C4"), positions=(0.05, 0.15, 0.25),
               force=None, progress=None, plan=None) -> LoopStudy:
    """:func:`loop_analysis` for every controller and position (progress bar on stderr).

    ``plan(seconds per loop, loops)`` runs once the second loop is done (measured; e.g.
    :func:`eha_analysis.infra.budget.plan_sweep`, which refuses a sweep of hours)."""

    jobs = [(c, p) for c in controllers for p in positions]
    clock = SweepClock(len(jobs), plan)
    res = []
    for c, p in progress_bar(jobs, desc="margins", unit="loop", progress=progress):
        res.append(_checked_loop(cfg, c, p, force))
        clock.tick()
    return LoopStudy(res)


def _checked_loop(cfg, controller, position, force):
    """:func:`loop_analysis`, a numerical failure (a singular or overflowing loop of a
    parameter set beyond double precision) turned into one line naming the loop."""
    try:
        return loop_analysis(cfg, controller, position, force)
    except ParameterError:
        raise
    except (np.linalg.LinAlgError, ZeroDivisionError, OverflowError, FloatingPointError,
            ValueError) as exc:
        raise ParameterError(f"margins {controller} at x1 = {position:g} m: the loop cannot "
                             f"be analysed numerically ({type(exc).__name__}: "
                             f"{str(exc).splitlines()[0] if str(exc) else ''}); check the "
                             "[plant] values against their ranges ('params')") from None
