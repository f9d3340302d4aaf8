"""Monte Carlo robustness study: N seeded runs of one controller on uncertain plants.

Each run i draws its uncertain parameters from its own random stream
``numpy.random.default_rng([seed, i])``, so run i is the same whatever the
order, the chunking, the executor or an interruption; the same ``--seed``
gives the same plants (and sensor noise) for every controller, so studies of
different controllers are paired. A run is one fast-engine simulation
(:mod:`eha_analysis.simulation.engine`) of the paper scenario; its Table 2 metrics are
those of :func:`eha_analysis.simulation.results.tracking_metrics`.

Uncertain parameters (defaults: :data:`DEFAULT_DISTRIBUTIONS`) come from a
``[montecarlo]`` table in the ``--params`` TOML file, keyed by parameter path
(or a short alias, :data:`ALIASES`)::

    [montecarlo]
    beta_e = {dist = "uniform", low = 5.6e8, high = 8.4e8}      # Pa
    C_i = {dist = "uniform", low = 0.0, high = 2.4e-11}         # m^3/(s Pa)
    "scenario.load.amplitude" = {dist = "normal", mean = 200.0, std = 20.0}
    noise_P = {dist = "fixed", value = 500.0}                   # Pa
    # defaults = false            # drop the defaults not named here
    # controller_model = "scaled" # see below

Distributions: ``uniform`` (low, high), ``normal`` (mean, std, optional
low/high truncation by redrawing), ``loguniform`` (low > 0, high),
``fixed`` (value). Paths are ``plant.*``, ``mismatch.*``, ``scenario.*.*``
(applied with :meth:`Config.with_overrides`, whose errors name the field) or
``sensor.*`` (noise and quantization of :class:`~eha_analysis.simulation.sensors.SensorParams`).

``controller_model = "nominal"`` (default): the controller's and observers'
model copy keeps the preset's values (0.95 beta_e, 0.95 B_m of the nominal
plant) while the plant varies -- the robustness question. ``"scaled"``:
the model copy follows the sampled plant through ``[mismatch]``, as in
:attr:`Config.controller_model`.

Results are written incrementally into the output directory:

* ``study.json``, the study's identity (:meth:`MonteCarloStudy.identity`): controller,
  seed, distributions, sensor settings, gains, duration, the digest of the
  base parameters and the code version (:func:`code_version`: the package
  version, a SHA-256 over the source files of :data:`CODE_SOURCES` -- the ones
  that decide a run's numbers -- and the numpy and numba versions); plus n.
  Its hash, :func:`study_id`, tags every row.
* ``runs.jsonl``, one JSON row per finished run: complete lines appended with
  one ``write`` per task and fsynced, so a kill leaves at most a torn last line.
* ``summary.json`` at the end; ``study.lock`` while a process works on the
  directory (:class:`StudyLock`: a second run or resume is refused with the
  PID holding it; a lock whose process died is taken over).

With ``resume=True`` a study.json that is missing (beside rows), damaged or
different from this study (the error names each differing field with both
values; only n may grow) is refused. Every line of runs.jsonl is checked
(:func:`scan_runs`): a damaged one -- invalid JSON, a non-finite value, a
missing, out-of-range or duplicate index, another study's tag, a torn last
line -- is reported by line number and moved to ``runs.rejected``; the good
rows (also those after it) are kept and only the missing runs are run. Rows
prove themselves: each carries a digest of its content (:func:`row_digest`), and
on resume its parameters and sensor seed must be the draw its index gives
(:meth:`MonteCarloStudy.sample`); an edited value (valid JSON or not) or a changed draw
is reported by line and rerun like any damage. The summary is computed from the
rows sorted by run index, so a resumed study equals an uninterrupted one; a run
whose metrics exceed what the plant allows (:func:`physical_bounds`: an error
larger than the stroke) is a finding (``findings``), not a statistic.

Before the runs, one run (kept) measures the time per run and the plan is
printed: runs done and to run, workers, time per run, estimated total, disk and
memory (:class:`Plan`). A study whose estimate exceeds the machine (more than
:data:`MAX_STUDY_HOURS`, the free disk or the available memory) is refused with
the estimate unless ``allow_large=True`` (``--yes-large``).

Confidence intervals (95 %): for quantiles (median, 95th percentile)
distribution-free intervals from order statistics (exact binomial coverage
>= 95 %); for the mean a percentile bootstrap (2000 resamples, seeded by the
study seed, hence reproducible).

Executors: :class:`LocalExecutor` (local processes, the default) and
:class:`DaskExecutor` (a ``dask.distributed`` scheduler address); both map a
function over tasks and yield ``(key, result)`` as tasks finish.

The package's modules, one job each: ``distributions`` (the ``[montecarlo]`` table),
``spec`` (:class:`MonteCarloStudy`, one run), ``identity`` (code version,
``study.json``), ``runs`` (``runs.jsonl``: checks and repair), ``plan`` (the size
estimate), ``run`` (the study lock and :func:`montecarlo`, the run loop) and
``statistics`` (quantiles, bootstrap, the summary).
"""

from eha_analysis.analysis.montecarlo.distributions import (  # noqa: F401
    ALIASES,
    DEFAULT_DISTRIBUTIONS,
    Dist,
    parse_dist,
    parse_distributions,
)
from eha_analysis.analysis.montecarlo.spec import (  # noqa: F401
    MonteCarloStudy,
    StudySpec,
)
from eha_analysis.analysis.montecarlo.identity import (  # noqa: F401
    CODE_SOURCES,
    LOCK_FILE,
    REJECTED_FILE,
    RUNS_FILE,
    STUDY_FILE,
    STUDY_FORMAT,
    STUDY_MAX_BYTES,
    SUMMARY_FILE,
    code_version,
    study_id,
)
from eha_analysis.analysis.montecarlo.runs import (  # noqa: F401
    MAX_DAMAGE_LINES,
    ROW_MAX_BYTES,
    RunsScan,
    check_row,
    read_rows,
    row_digest,
    runs_limit,
    scan_runs,
)
from eha_analysis.analysis.montecarlo.plan import (  # noqa: F401
    MAX_STUDY_HOURS,
    Plan,
    _plan,
)
from eha_analysis.analysis.montecarlo.run import (  # noqa: F401
    MAX_TASKS,
    StudyLock,
    VALIDATE_UPFRONT_MAX,
    montecarlo,
    run_study,
)
from eha_analysis.analysis.montecarlo.statistics import (  # noqa: F401
    BOOTSTRAP_RESAMPLES,
    CONFIDENCE,
    METRIC_LABELS,
    METRICS,
    bootstrap_mean_ci,
    format_summary,
    physical_bounds,
    quantile_ci,
    summarize,
)
# the age an empty lock file may reach before it counts as stale
from eha_analysis.infra.locks import STALE_EMPTY_LOCK_S  # noqa: F401
