"""Theorem 1 checked on a run, as stated (continuous time) and as implemented (forward Euler, 1 kHz).

The error system and its norms are in :mod:`eha_analysis.analysis.eso_error`; here the
truth is taken from a run, cut into segments by the event policy
(:mod:`eha_analysis.analysis.events`), and compared, each measurement with the bound of
its own segment.

Two readings, two verdicts per observer
---------------------------------------
* **The theorem as stated** (``verdicts["theorem"]``): the observers of eqs. (8)-(9)
  in continuous time. Their error obeys e' = A e + (0, 1) x' exactly, so it is
  the response of the continuous error system to the true disturbance x(t)
  (:func:`continuous_errors`): each 1 ms sample of the run is re-integrated from
  its recorded plant state with the held pump speed at :data:`FINE_STEPS`
  points, x4, x5 evaluated there, and the error system's exact response to x
  linear between the points is taken (matrix exponential). Halving the fine
  step must change each segment's sup|e| by less than :data:`HALVING_TOL`
  (1 %; ``halving_change``, measured). M is sup|x'| inside the samples. Under
  the zero-order hold x5 also jumps at every sample (the pump speed steps);
  those jumps (``sample_jump_max``) are not in M: the continuous error jumps
  with x there and its measured sup includes their effect.
* **The 1 kHz implementation** (``verdicts["implementation"]``): the
  observer the paper simulated and the loop runs, forward Euler at dt, whose
  error at the samples is the run's. M is the sup of the sample-rate
  derivative g_d (the slope of the linear interpolant of the samples), which
  is exactly the input of the implemented error system. Its formula check is
  Theorem 1's formula applied to it; the rigorous bound of the implemented
  error system (``discrete_bound``) is checked beside it. The formula is a
  bound of the Euler observer only if also dt alpha1/eps1 <= 2
  (:func:`~eha_analysis.analysis.eso_error.formula_validity`); how far eps1 is from the
  Euler observer's stability limit is ``euler`` (:func:`~eha_analysis.analysis.eso_error.euler_limits`).

Modelling choices (also in the functions' docstrings)
-----------------------------------------------------
* **Truth.** x4, x5 are :mod:`eha_analysis.simulation.truth`'s, defined at the samples
  with the pump speed held from the sample on (they contain the load, the
  Delta d~ terms, the 0.95 beta_e / B_m mismatch, the valve switching).
* **The Euler residual rho.** The implemented ESO holds its known part R
  over the sample; the resulting rho is a second input of the exact
  discrete error system. Theorem 1 has no counterpart for it
  (``measured_parts`` splits the measured error into its zero-input,
  g-driven and rho-driven parts).
* **Events (Assumption 1 fails).** The disturbance onset and the load step
  are input jumps, the shock a 50 ms pulse: :mod:`eha_analysis.analysis.events`
  excludes each to 0.1 s after its end (the same windows as Figure 6 and
  Theorem 2). Each segment after a window restarts with the *measured* error
  state there as its initial condition; the excluded windows are reported
  (``excluded``: peak errors, sup|g|). Each segment's window starts when the
  zero-input part of the error system has decayed below ``window_tol`` (1 %)
  of that segment's bound; the check is ``measured <= bound + sup|zero-input|
  in the window``.
* **Bounds.** ``theorem1_bound = alpha1 eps1 M/alpha2``;
  ``rigorous_bound = ||h||_1 M`` (continuous L1 norm, closed form);
  ``discrete_bound = ||h_d,g||_1 M + ||h_d,rho||_1 sup|rho|`` (the implemented
  error system, both inputs).

Engines: every study takes a run (:class:`~eha_analysis.simulation.results.RunResult`)
or a ``runner(cfg, controller, gains=..., duration=...) -> RunResult`` callable
(default :func:`eha_analysis.simulation.closedloop.simulate`), so a faster engine can
be swapped in.

The package's modules, one job each: ``series`` (the observers' error series on a run),
``continuous`` (the continuous-time observer on a fine grid), ``check`` (segments,
bounds, :func:`theorem1_check`) and ``gains`` (:func:`theorem1_gain_study`).
"""

from eha_analysis.analysis.theorem1.series import (  # noqa: F401
    OBSERVERS,
    ObserverSeries,
    derivative_bounds,
    dt_of_grid,
    held_input_split,
    input_jumps,
    observer_series,
    truth_derivatives,
)
from eha_analysis.analysis.theorem1.continuous import (  # noqa: F401
    FINE_STEPS,
    HALVING_TOL,
    _hold_coefficients,
    _observe,
    _zero_input_fine,
    continuous_errors,
    fine_truth,
)
from eha_analysis.analysis.theorem1.check import (  # noqa: F401
    Theorem1Observer,
    Theorem1Result,
    Theorem1Segment,
    segments,
    theorem1_check,
)
from eha_analysis.analysis.theorem1.gains import (  # noqa: F401
    GainStudy,
    default_runner,
    gain_study,
    theorem1_gain_study,
)
