r"""The scenario's events and the one policy by which the observer and Lyapunov checks exclude them.

Three events of the paper's scenario break the premises of Theorems 1 and 2
(Assumption 1: bounded derivatives of the disturbances x4, x5):

* the **disturbance onset**, with the move (1 s): Delta d~_2 jumps from 0 to
  100 + 1000 sin(1) N/s (``scenario.onset``);
* the **load step** at ``scenario.load.t_switch`` (15 s): F(t) restarts from 0,
  so x4 jumps by F/m_L;
* the **shock** of section 3.2 (20 s): a half-sine pulse of
  ``scenario.shock.duration`` (50 ms, our size) in the x3' channel.

**The event policy** (:data:`SETTLE_S`, stated once; Figure 6's observer errors,
Theorem 1 and Theorem 2 all use it): each event is excluded from its start to
its end (the shock's pulse; the jumps are instants) plus :data:`SETTLE_S` =
0.1 s, the plant's own transient after a jump (during which g2 reaches ~7e7
N/s^2; the observers settle within 10-20 ms of it), and so is the start-up,
before the disturbances or the move begin (at rest: nothing to check). An event
at or before a run's first sample is not one (nothing jumps from an earlier
value). Theorem 1's segments are the intervals
between these windows, each restarting with the measured error as its initial
condition; Theorem 2's "outside the events" numbers are taken outside them;
Figure 6's "about X" compares the largest error outside them.

The tracking-error diagnostics of Table 2 (:func:`eha_analysis.analysis.table2.error_by_window`)
look at the same events with a longer window, :data:`TRACKING_SETTLE_S` = 1 s:
C1-low's position loop (k1 = 6 1/s) needs that long to return from the load
step, while the observers need 0.1 s.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Settle time [s] after each event in the observer and Lyapunov checks (module docstring).
SETTLE_S = 0.1
#: Settle time [s] after each event of the tracking-error diagnostics of Table 2.
TRACKING_SETTLE_S = 1.0

#: The policy in one sentence (report, JSON).
POLICY = (f"each event (the disturbance onset with the move, the load step, the shock "
          f"pulse) is excluded from its start to its end plus {SETTLE_S:g} s, and so is the "
          f"start-up at rest before the disturbances and the move begin; Figure 6, Theorem 1 "
          f"and Theorem 2 use the same windows")


@dataclass(frozen=True)
class Event:
    """One event: what, when it starts and ends [s] (equal for a jump)."""

    what: str
    start_s: float
    end_s: float


def scenario_events(cfg) -> list:
    """The scenario's events (module docstring), earliest first."""
    scn = cfg.scenario
    ev = [Event("disturbance onset", float(scn.onset.time), float(scn.onset.time)),
          Event("load step", float(scn.load.t_switch), float(scn.load.t_switch))]
    if scn.shock.enabled:
        ev.append(Event("shock", float(scn.shock.time),
                        float(scn.shock.time + scn.shock.duration)))
    return sorted(ev, key=lambda e: e.start_s)


def startup_end(cfg) -> float:
    """The end of the start-up [s]: the first of the disturbances' onset and the move."""
    return float(min(cfg.scenario.onset.time, cfg.scenario.trajectory.t_extend))


def windows(cfg, settle=SETTLE_S, t0=-np.inf) -> list:
    """``[(start, end, what), ...]`` [s]: each event after ``t0`` (a run's first sample) from
    its start to its end + ``settle``."""
    return [(e.start_s, e.end_s + settle, e.what) for e in scenario_events(cfg)
            if e.start_s > t0]


def inside(cfg, t, settle=SETTLE_S) -> np.ndarray:
    """True at the times ``t`` [s] inside an event window (events after ``t[0]``) or in the
    start-up (:func:`startup_end`)."""
    t = np.asarray(t, float)
    out = t < startup_end(cfg)
    for lo, hi, _ in windows(cfg, settle, t[0] if t.size else -np.inf):
        out |= (t >= lo) & (t < hi)
    return out


def largest_outside(cfg, t, signal, settle=SETTLE_S) -> tuple:
    """(max |signal|, the time [s] it is reached) outside the event windows; (nan, nan) if
    no sample is outside."""
    a = np.abs(np.asarray(signal, float))
    out = ~inside(cfg, t, settle)
    if not out.any():
        return float("nan"), float("nan")
    k = int(np.argmax(np.where(out, a, -1.0)))
    return float(a[k]), float(np.asarray(t, float)[k])
