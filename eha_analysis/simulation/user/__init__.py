r"""User controllers: bring your own control law to the paper's scenario, checks and report.

A controller is written once, as a **pure step function** that numba can
compile, and described by a :class:`UserController`. Both engines call that
one function: the fast engine links it into a compiled closed loop of its
own (:func:`eha_analysis.simulation.engine.simulate`), the python-control
reference wraps the same compiled function in its controller block
(:func:`eha_analysis.simulation.blocks.controller_block`), so the two give
bitwise the same run, as for the paper's controllers.

The step function
-----------------
::

    step(state, meas, ref, est, params, dt) -> (new_state, w)

``state``   (n,) float array, the controller's own state at sample k (a copy);
``meas``    (5,) the measurements y1 [m], y2 [m/s], y3 [N] (load force from the
            measured pressures), P1m, P2m [Pa] of sample k;
``ref``     (4,) x_1d [m] and its derivatives [m/s, m/s^2, m/s^3] at t_k;
``est``     (4,) the ESO estimates x2-hat [m/s], x4-hat [N/kg], x3-hat [N],
            x5-hat [N/s] of eqs. (8)-(9) when ``uses_observers`` is true, zeros
            otherwise;
``params``  (m,) float array from :attr:`UserController.parameters` (gains and
            model values, computed once per run);
``dt``      the sample time [s].

It returns the state of sample k+1 (an (n,) float array) and the pump speed
w_k [rad/s], which is held over the sample (zero-order hold) and clipped to
``--w-max`` if one is given. The function must not keep hidden state (numba
globals are constants) and should not allocate much: it runs 30 000 times per
30 s run. A step that raises, returns a non-finite w or state, or has the
wrong signature stops the run with one line naming the controller (exit code
2 on the command line); :func:`check` runs it once in plain Python before a
run, so most mistakes are reported before anything is compiled.

Gains
-----
The gains are a frozen dataclass with a unit and an allowed range per field
(:func:`gain`), validated in ``__post_init__`` by :func:`check_gains` like the
paper's gains (``error: LQR-I: controller.r_w = -1.0: must be a number > 0
(rad/s)``). ``--gain NAME=VALUE`` and a ``[controller]`` table of ``--params``
override them. A field ``observer`` holding
:class:`~eha_analysis.simulation.observers.ESOGains` sets the ESOs' gains
(default: the paper's).

Selecting a controller
----------------------
``--controller`` takes, besides the paper's names,

* ``package.module:NAME`` -- an importable module (the working directory is
  tried too) and the :class:`UserController` object ``NAME`` in it;
* ``path/to/file.py:NAME`` -- a file, imported by path;
* a name registered by an installed package under the entry-point group
  ``eha_analysis.controllers`` (:data:`ENTRY_POINT_GROUP`), e.g. in its
  ``pyproject.toml``::

      [project.entry-points."eha_analysis.controllers"]
      LQR-I = "mypkg.lqr:LQR"

Then ``simulate``, ``table2 --controller`` (an extra row beside the paper's),
``montecarlo``, ``sensitivity`` and the Python API run it.

Selecting a controller runs its code
------------------------------------
Naming a module or a file imports it, and importing a Python module **runs the
code in it**, with your rights, as ``python file.py`` would; so do its
``parameters`` and ``initial_state`` functions and its step. Only name modules
you trust. Code that ends the process while it runs -- ``sys.exit(3)`` or
``os._exit(0)`` at import, in ``parameters()``, ``initial_state`` or the step's
plain-Python check -- is stopped with one line naming the controller instead
of ending the command silently (:func:`running_user_code`); code that ends it
otherwise (``os.kill``, a C extension) cannot be stopped from inside the process.

Time limit
----------
Each run of a user controller has a time limit (:func:`time_limit`: 60 s plus 20
times the run's estimated time, about 64 s for a 30 s run on the fast engine and
13 minutes on python-control's; ``--step-timeout S`` or ``step_timeout=S`` sets
it): a step that never returns ends the run with one line naming the controller
and the limit, and Ctrl-C stops such a run too. The run happens in a helper
thread (:func:`eha_analysis.infra.stops.run_stoppable`; the python-control block
calls the step compiled to release the GIL, :func:`nogil_step`); a step stuck in
compiled code cannot be stopped inside the process, so its thread is left
running until the process ends -- at once on the command line; in a notebook,
restart the kernel.

Worked example
--------------
A proportional-derivative law with velocity feedforward (the shipped
example, ``examples/lqr_controller.py``, is an LQR with integral action)::

    from dataclasses import dataclass
    import numpy as np
    from eha_analysis.infra.jit import njit
    from eha_analysis.simulation.user import UserController, check_gains, gain

    @dataclass(frozen=True)
    class PDGains:
        kp: float = gain(3000.0, "rad/(s m)", "position error gain")
        kv: float = gain(10.0, "rad/m", "velocity error gain", allowed="nonnegative")

        def __post_init__(self):
            check_gains(self)

    @njit
    def pd_step(state, meas, ref, est, params, dt):
        kp, kv, ff = params[0], params[1], params[2]
        w = ff * ref[1] + kp * (ref[0] - meas[0]) + kv * (ref[1] - meas[1])
        return state, w

    PD = UserController(
        name="PD", gains=PDGains, step=pd_step,
        parameters=lambda cfg, g: np.array(
            [g.kp, g.kv, cfg.controller_model.A_1 / cfg.controller_model.D_p]))

``eha-analysis simulate --controller mymodule:PD --gain kp=5000`` runs it;
``eha.simulate(cfg, "PD")`` too once :func:`resolve` has seen it
(``resolve("mymodule:PD")``).
"""

# the package: the controller's description, its checks and its time limit (controller), and
# the registry that finds a controller by its name or spec (registry)
from eha_analysis.simulation.user.controller import (  # noqa: F401
    _ALLOWED,
    _NOGIL,
    _STEP_TIMEOUT,
    ENTRY_POINT_GROUP,
    EST_NAMES,
    MEAS_NAMES,
    STEP_ARGS,
    USER_SOURCE,
    ControllerError,
    UserController,
    _check_signature,
    _exc_text,
    _Exited,
    _plain_rows,
    _zeros,
    call_step,
    check,
    check_gains,
    check_step_timeout,
    ctrl_py,
    gain,
    gains_table,
    nogil_step,
    nonfinite_message,
    running_user_code,
    set_step_timeout,
    time_limit,
    time_limit_message,
)
from eha_analysis.simulation.user.registry import (  # noqa: F401
    _BY_GAINS,
    _BY_NAME,
    _import_file,
    _import_module,
    entry_points,
    for_gains,
    is_spec,
    register,
    resolve,
)
