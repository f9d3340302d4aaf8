"""Calibration: fit unknown parameters to the paper's Table 2 or to a measured series.

Method
------
The unknowns theta (``plant.D_p``, ``scenario.load.amplitude``, ``controller.kP``,
...; :func:`resolve_path`) are fitted by :func:`scipy.optimize.least_squares`
(trust-region reflective, bounds given per parameter) on the fast engine
(:mod:`eha_analysis.simulation.engine`, bitwise the python-control path). A parameter whose
bounds are both > 0 is fitted in log10 space, u = log10(theta), so that a
relative change is one step whatever the magnitude; otherwise linearly, u = theta.
The optimizer's variable scale is the width of the bounds in u.

Targets (the residual vector r, one entry per target value):

Table 2 (:class:`Table2Target`)
    r_i = w_i ln(ours_i / paper_i) for the chosen cells (controller x ||e||_max,
    ||e||_1, ||e||_s; the paper's ||e||_1 read as mm s, :func:`comparison.paper_row`
    gives SI). A log ratio treats a factor 2 too large like a factor 2 too small.
A measured series (:class:`SeriesTarget`)
    r = (sim(t_k) - meas(t_k)) / scale per compared signal and sample: the
    scenario run closed loop with the rig's controller (or, with ``input = "w"``,
    the plant alone driven by the measured pump speed held over each sample),
    the simulated signal interpolated linearly at the measured times. The
    default scale is the RMS of the measured signal about its mean, so signals
    of different units weigh alike; ``sigma`` sets it (e.g. the sensor's noise).

The Jacobian is a forward difference with the step h_j = :data:`FD_STEP` (1e-6)
times the width of the bounds in u (backward at the upper bound): large against
the rounding of a run (deterministic, and smooth in the parameters down to
1e-14 to 1e-12 relative, measured for D_p on C4 and G_v on C1-high, since the
integrator locates valve switches and input jumps instead of stepping over
them) and small against the curvature (a forward difference errs by order h;
at 3e-6 decades those derivatives agree with 10x smaller and larger steps to
1e-6 and 1e-4 relative). Its n columns are n independent runs, evaluated in
parallel on an executor of :mod:`eha_analysis.analysis.montecarlo` (local processes or
Dask; with one parameter there is one column, so more workers do not help).
The fast engine is deterministic, so the columns are bitwise those of a serial
evaluation.

Confidence intervals (approximate, 95 %)
----------------------------------------
From the linearization at the solution: cov(u) = s^2 (J^T J)^-1 with the
residual variance s^2 = SSR/(m - n) (m residuals, n parameters), and
u_j +- t_{0.975, m-n} sqrt(cov_jj), transformed back to theta (so a log-space
interval is asymmetric). This is valid if the model is close to linear over the
interval, the residuals are independent with one variance (after the weights
or scales), and the solution is not on a bound. It is not available when
m <= n (no residual degrees of freedom: s^2 is undefined; an exactly
determined fit says nothing about its uncertainty) or when J^T J is singular
(a parameter does not change the residuals, or a combination of them does not;
the output names it). With several parameters the correlation matrix (from
(J^T J)^-1) shows which are nearly confounded. For a measured series the residuals of
neighbouring samples are correlated when the model is wrong in shape, and the
interval is then too narrow; near the truth the sensor noise is white and it
holds. For Table 2 the "noise" is the model's misfit to the paper, pooled
over the chosen cells, so the interval says how well the cells agree on a
value, not a measurement error.

Outputs: :class:`Calibration` (``to_dict`` is what ``--json`` prints and
``calibration.json`` holds), :func:`format_text`, :func:`write_figure`,
:func:`preset_toml` / :func:`write_preset` (a parameter file that ``--params``
accepts, with a ``[calibration]`` metadata table). Every file is written
atomically (:func:`eha_analysis.infra.files.write_atomic`).

The package's modules, one job each: ``paths`` (the parameters a fit may change),
``targets`` (Table 2's cells), ``series`` (a measured CSV series), ``problem`` (the
residual, its Jacobian, the intervals), ``solve`` (the least-squares loop,
:class:`Calibration`), ``settings`` (the ``[calibrate]`` table, the options,
:func:`fit`), ``text`` (the text output) and ``preset`` (the parameter file written).
"""

from eha_analysis.analysis.calibration.paths import (  # noqa: F401
    FitParam,
    apply_values,
    fit_params,
    fittable,
    parse_fit,
    resolve_path,
)
from eha_analysis.analysis.calibration.targets import (  # noqa: F401
    ALL_CELLS,
    Cell,
    METRIC_UNITS,
    METRICS,
    Table2Target,
    parse_cells,
)
from eha_analysis.analysis.calibration.series import (  # noqa: F401
    INPUTS,
    MAX_PISTON_SPEED,
    SERIES_SIGNALS,
    SeriesTarget,
    check_series_units,
    load_series,
    open_loop_series,
    series_target,
)
from eha_analysis.analysis.calibration.problem import (  # noqa: F401
    AT_BOUND,
    CONFIDENCE,
    FD_STEP,
    Problem,
    RCOND,
    confidence,
    fd_steps,
    jacobian,
    residual_task,
)
from eha_analysis.analysis.calibration.solve import (  # noqa: F401
    Calibration,
    DEFAULT_MAX_EVALS,
    calibrate,
    check_max_evals,
)
from eha_analysis.analysis.calibration.text import (  # noqa: F401
    format_text,
    format_value,
)
from eha_analysis.analysis.calibration.preset import (  # noqa: F401
    check_preset_path,
    preset_document,
    preset_toml,
    summary_note,
    write_preset,
)
from eha_analysis.analysis.calibration.settings import (  # noqa: F401
    OPTIONS,
    Settings,
    SETTINGS_KEYS,
    TARGETS,
    build_problem,
    command_line,
    fit,
    resolve_settings,
    settings_from_table,
)
