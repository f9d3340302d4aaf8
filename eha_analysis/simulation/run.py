"""Run the closed loop on either engine: the python-control reference or the compiled loop.

Both take the same arguments and return the same
:class:`~eha_analysis.simulation.results.RunResult`, bitwise equal
(``tests/test_engine.py``): ``python-control``
(:func:`eha_analysis.simulation.closedloop.simulate`, the blocks interconnected
by python-control, about 1 s per 30 s run) and ``fast``
(:func:`eha_analysis.simulation.engine.simulate`, one compiled loop over the
same functions, about 25 ms per run).
"""

from __future__ import annotations

from eha_analysis.infra.errors import ParameterError

#: Simulation engines: the python-control reference and the compiled loop of engine.py.
ENGINES = ("python-control", "fast")


def simulator(engine="python-control"):
    """The ``simulate`` function of an engine (same arguments, same RunResult).

    Each engine is imported when asked for: python-control costs about 2 s to
    import, the compiled loop needs numba.
    """
    if engine == "python-control":
        from eha_analysis.simulation.closedloop import simulate  # deferred: python-control
        return simulate
    if engine == "fast":
        from eha_analysis.simulation.engine import simulate  # deferred: numba
        return simulate
    raise ParameterError(f"--engine {engine!r}: unknown (allowed: {', '.join(ENGINES)})")


def simulate(cfg, controller="C1-high", engine="fast", **kw):
    """One closed-loop run of the paper scenario on ``engine``.

    Parameters
    ----------
    cfg : Config
        Plant, controller model copy, scenario and sample time / sub-steps.
    controller : str, UserController, control.StateSpace or control.TransferFunction
        A name of :data:`eha_analysis.core.catalog.ALL_CONTROLLERS` (paper gains), a
        user controller, or an LTI controller (continuous ones discretised at
        ``cfg.simulation.dt`` by zero-order hold; inputs by label, one output w:
        :mod:`eha_analysis.simulation.lti`); on ``engine="python-control"`` also a
        ``control.NonlinearIOSystem`` with inputs by label and an output ``w``
        (:func:`eha_analysis.simulation.nlcontrol.nonlinear_loop`).
    engine : str
        ``"fast"`` (default, the compiled loop) or ``"python-control"`` (the
        reference); bitwise the same result.
    **kw
        ``gains``, ``sensor``, ``w_max`` [rad/s], ``duration`` [s]: see
        :func:`eha_analysis.simulation.closedloop.simulate`.

    Returns
    -------
    RunResult

    Examples
    --------
    >>> import eha_analysis as eha
    >>> run = eha.simulate(eha.load(), "C2", duration=3.0)
    >>> f"{run.metrics()['e_max_m']:.3e}"
    '6.721e-04'
    """
    if not isinstance(controller, str):  # a python-control system or a UserController object
        from eha_analysis.simulation.lti import controller_name, is_lti

        if not is_lti(controller) and hasattr(controller, "input_labels"):  # NonlinearIOSystem
            from eha_analysis.simulation.nlcontrol import simulate_nonlinear

            return simulate_nonlinear(cfg, controller, engine, **kw)
        controller = controller_name(controller, cfg.simulation.dt)
    return simulator(engine)(cfg, controller, **kw)
