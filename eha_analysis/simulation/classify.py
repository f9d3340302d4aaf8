r"""What kind of run a run is: ``stable``, ``limit cycle``, ``saturated`` or ``diverged``.

A loop that chatters still finishes its 30 s and gives tracking errors, torques and
energies; those numbers describe the chattering, not what the task asks of the
actuator. Every run is therefore classified from its applied pump speed ``w``
before its motor figures are read (:func:`classify`). A run is a
``limit cycle`` when any of three symptoms exceeds its threshold:

* **Speed reversals**: sign changes of ``w`` across a band of
  +-:data:`REVERSAL_BAND_RAD_S` (a hysteresis, so that a speed resting near zero does
  not count), per second of the run, above :data:`MAX_REVERSAL_RATE_HZ`.
* **Samples at the motor's limits**: the share of samples whose applied speed sits
  on the torque limit's interval (:func:`~eha_analysis.simulation.controllers.torque_bounds`:
  the motor at its peak torque) or at the speed limit ``w_max``, above
  :data:`MAX_LIMIT_SHARE`.
* **Ripple above the loop's bandwidth**: the RMS of what a centred moving average
  over :data:`HF_WINDOW_S` does not follow (a high-pass whose gain is 1/sqrt(2) at
  0.443 / HF_WINDOW_S = 8.9 Hz, above every loop's bandwidth here; the trajectory's
  content lies below 1 Hz), above :data:`MAX_HF_RMS_RAD_S`; the frequency of its
  strongest spectral line is reported with it. The edges of the run are left out,
  so a short run is measured like a long one.

A run whose only symptom is its time at the motor's limits (no speed reversals, no
ripple above the threshold) is ``saturated``, not a limit cycle: the motor sat at its
peak torque or speed (e.g. recovering from a disturbance larger than it can answer)
without a self-sustained oscillation. Its motor figures describe the saturation, not the
task, so it is not ``stable`` either.

``diverged`` is a run the plant stopped (:class:`~eha_analysis.infra.errors.SimulationDiverged`;
:func:`diverged`).

The thresholds are ours, set between runs known to be stable and runs known to
chatter, measured without sensor noise on the paper scenario with the motor's limits
in the loop:

============================  ==================  ==============================
symptom                       44 stable runs      11 chattering runs
============================  ==================  ==============================
reversals per second          0-0.37              0.1-215
share of samples at a limit   0-0.06 %            2.0-81 %
ripple above 8.9 Hz [rad/s]   0.0004-4.6          6.9-46
============================  ==================  ==============================

(the motor of :class:`~eha_analysis.simulation.energy.MotorParams`; the paper preset's
five controllers in runs of 2, 3 and 30 s; C1-high and C2 at the
depth study's six depths under both policies; C1-high and C2 with the plant's beta_e
0.14 to 4 times the controller's; ``tests/test_classify.py`` pins some of each). Every
chattering run exceeds at least one threshold, no stable run any. Sensor noise is not
told apart from a limit cycle: a high-gain controller that amplifies noise until the
motor saturates is classed ``limit cycle`` too (its motor figures describe the noise,
not the task either).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from eha_analysis.infra.jit import njit
from eha_analysis.simulation.controllers import TorqueLimit, torque_bounds

#: Half-width of the hysteresis band across which a sign change of w counts [rad/s].
REVERSAL_BAND_RAD_S = 2.0
#: Speed reversals per second above which a run is a limit cycle [1/s].
MAX_REVERSAL_RATE_HZ = 5.0
#: Share of samples at the torque or speed limit above which a run is a limit cycle [-].
MAX_LIMIT_SHARE = 0.01
#: Window of the moving average whose residual is the ripple [s] (a high-pass at 8.9 Hz).
HF_WINDOW_S = 0.05
#: RMS of the ripple above which a run is a limit cycle [rad/s].
MAX_HF_RMS_RAD_S = 8.0
#: The run classes.
KINDS = ("stable", "limit cycle", "saturated", "diverged")


@dataclass(frozen=True)
class RunClass:
    """The class of one run and its evidence (:func:`classify`).

    Attributes
    ----------
    kind : str
        ``stable``, ``limit cycle``, ``saturated`` (only the time at the motor's limits
        exceeds its threshold) or ``diverged``.
    reversals : int
        Sign changes of w across the +-:data:`REVERSAL_BAND_RAD_S` band.
    reversal_rate_hz : float
        ``reversals`` per second of the run [1/s].
    torque_limit_share, speed_limit_share : float
        Share of samples at the torque limit, at the speed limit [-] (0 without one).
    hf_rms_rad_s : float
        RMS of w's ripple above the loop's bandwidth (module docstring) [rad/s].
    peak_hz : float
        Frequency of the ripple's strongest spectral line [Hz].
    limit_window_s : tuple of float
        (first, last) time a sample sits at a limit [s] (nan, nan if none).
    reasons : tuple of str
        The thresholds exceeded (empty for a stable run), or why the run diverged.
    t_diverged_s : float
        Time the plant stopped [s] (nan unless diverged).
    """

    kind: str
    reversals: int = 0
    reversal_rate_hz: float = 0.0
    torque_limit_share: float = 0.0
    speed_limit_share: float = 0.0
    hf_rms_rad_s: float = 0.0
    peak_hz: float = math.nan
    limit_window_s: tuple = (math.nan, math.nan)
    reasons: tuple = field(default_factory=tuple)
    t_diverged_s: float = math.nan

    @property
    def stable(self) -> bool:
        """Whether the run is ``stable`` (its motor figures are a demand of the task)."""
        return self.kind == "stable"

    def to_dict(self) -> dict:
        """Plain values (JSON-able; nan as None)."""
        def num(v):
            return None if isinstance(v, float) and not math.isfinite(v) else v
        return {"class": self.kind, "reversals": int(self.reversals),
                "reversal_rate_hz": self.reversal_rate_hz,
                "torque_limit_share": self.torque_limit_share,
                "speed_limit_share": self.speed_limit_share,
                "hf_rms_rad_s": self.hf_rms_rad_s,
                "peak_hz": num(self.peak_hz),
                "limit_window_s": [num(float(v)) for v in self.limit_window_s],
                "reasons": list(self.reasons),
                "t_diverged_s": num(self.t_diverged_s)}


@njit
def _reversals(w, band):
    """Sign changes of ``w`` across +-``band`` (hysteresis)."""
    sign, n = 0, 0
    for v in w:
        if v > band:
            if sign < 0:
                n += 1
            sign = 1
        elif v < -band:
            if sign > 0:
                n += 1
            sign = -1
    return n


@njit
def _at_torque_limit(w, dP, tl, dt):
    """Whether each applied speed ``w[k]`` sits on the torque limit's interval from
    ``w[k-1]`` (the motor at rest before the run) with ``dP[k]`` = P_1 - P_2 [Pa] at the
    sample's start; relative tolerance 1e-9."""
    out = np.zeros(len(w), dtype=np.bool_)
    w_prev = 0.0
    for k in range(len(w)):
        lo, hi = torque_bounds(w_prev, dP[k], tl, dt)
        tol = 1e-9 * max(abs(lo), abs(hi), 1.0)
        out[k] = abs(w[k] - lo) <= tol or abs(w[k] - hi) <= tol
        w_prev = w[k]
    return out


def speed_features(time, w, dP=None, w_max=None, torque_limit: TorqueLimit | None = None,
                   D_p=None) -> dict:
    """The three symptoms of the module docstring for an applied speed series ``w`` [rad/s].

    ``dP`` [Pa] (P_1 - P_2 at each sample) and ``D_p`` [m^3/rad] are needed with a
    ``torque_limit``; ``w_max`` [rad/s] or None (no speed limit).
    """
    t = np.asarray(time, float)
    w = np.ascontiguousarray(w, float)
    dt = float(t[1] - t[0]) if len(t) > 1 else 1.0
    span = max(float(t[-1] - t[0]), dt)
    n_rev = int(_reversals(w, REVERSAL_BAND_RAD_S))
    on_T = np.zeros(len(w), bool)
    if torque_limit is not None and len(w):
        tl = torque_limit.vector(D_p)
        on_T = _at_torque_limit(w, np.ascontiguousarray(dP, float), tl, dt)
    on_w = np.zeros(len(w), bool)
    if w_max is not None and math.isfinite(w_max) and len(w):
        on_w = np.abs(w) >= w_max * (1.0 - 1e-9)
    at_T = float(np.mean(on_T)) if len(w) else 0.0
    at_w = float(np.mean(on_w)) if len(w) else 0.0
    k = np.nonzero(on_T | on_w)[0]
    window = (float(t[k[0]]), float(t[k[-1]])) if len(k) else (math.nan, math.nan)
    hf, peak = 0.0, math.nan
    n = max(int(round(HF_WINDOW_S / dt)), 1)
    if len(w) > 2 * n:
        avg = np.convolve(w, np.ones(n) / n, mode="valid")
        ripple = w[n // 2:n // 2 + len(avg)] - avg
        hf = float(np.sqrt(np.mean(ripple * ripple)))
        P = np.abs(np.fft.rfft(ripple * np.hanning(len(ripple)))) ** 2
        if P[1:].max() > 0.0:
            peak = float(np.fft.rfftfreq(len(ripple), dt)[1 + np.argmax(P[1:])])
    return {"reversals": n_rev, "reversal_rate_hz": n_rev / span, "torque_limit_share": at_T,
            "speed_limit_share": at_w, "hf_rms_rad_s": hf, "peak_hz": peak,
            "limit_window_s": window}


def classify(run) -> RunClass:
    """The class of a finished run (module docstring), from its applied speed ``w``.

    The limits are the run's own (``run.meta``: ``w_max_rad_s`` and ``torque_limit`` as the
    engine applied them).

    Examples
    --------
    >>> import eha_analysis as eha
    >>> from eha_analysis.simulation.classify import classify
    >>> classify(eha.simulate(eha.load(), "C1-high", duration=3.0)).kind
    'stable'
    """
    s = run.signals
    w_max = run.meta.get("w_max_rad_s")
    tl = run.meta.get("torque_limit")
    tl = TorqueLimit(**tl) if isinstance(tl, dict) else tl
    feats = speed_features(run.time, s["w"], np.asarray(s["P1"]) - np.asarray(s["P2"]),
                           w_max, tl, run.config.plant.D_p)
    reasons, oscillating = [], False
    if feats["reversal_rate_hz"] > MAX_REVERSAL_RATE_HZ:
        oscillating = True
        reasons.append(f"{feats['reversal_rate_hz']:.3g} speed reversals per second > "
                       f"{MAX_REVERSAL_RATE_HZ:g}")
    limit = max(feats["torque_limit_share"], feats["speed_limit_share"])
    if limit > MAX_LIMIT_SHARE:
        which = "torque" if feats["torque_limit_share"] >= feats["speed_limit_share"] else "speed"
        t0, t1 = feats["limit_window_s"]
        reasons.append(f"{100 * limit:.3g} % of the samples at the motor's {which} limit "
                       f"(between {t0:.4g} and {t1:.4g} s) > {100 * MAX_LIMIT_SHARE:g} %")
    if feats["hf_rms_rad_s"] > MAX_HF_RMS_RAD_S:
        oscillating = True
        reasons.append(f"{feats['hf_rms_rad_s']:.3g} rad/s RMS of speed ripple above the "
                       f"loop's bandwidth (peak at {feats['peak_hz']:.4g} Hz) > "
                       f"{MAX_HF_RMS_RAD_S:g} rad/s")
    kind = "limit cycle" if oscillating else "saturated" if reasons else "stable"
    return RunClass(kind=kind, reasons=tuple(reasons),
                    **feats)


def diverged(exc) -> RunClass:
    """The class of a run the plant stopped
    (a :class:`~eha_analysis.infra.errors.SimulationDiverged`)."""
    return RunClass(kind="diverged", reasons=(str(exc),),
                    t_diverged_s=float(getattr(exc, "time", math.nan)))
