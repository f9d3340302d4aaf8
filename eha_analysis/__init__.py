"""eha-analysis: workbench for the underwater electro-hydrostatic actuator of Nie et al. (2022).

The public Python API, for notebooks and scripts (python-control style: plain
functions on parameter objects, returning result objects)::

    import eha_analysis as eha

    cfg = eha.load()                            # the paper preset (or a preset name, a TOML file)
    run = eha.simulate(cfg, "C1-high")          # fast engine; engine="python-control" for the reference
    run.metrics()["e_max_m"]                    # Table 2's ||e||_max [m]
    t2 = eha.table2(cfg)                        # all five controllers, a verdict per cell
    lm = eha.linearize(cfg, 0.15)               # eq. (6) at x1 = 0.15 m
    lm.summary("w", "x1").natural_frequency_rad_s
    eha.theorem1(run).observers[0].holds        # Theorem 1's bounds checked on the run

========================  ============================================================
configuration             :func:`load`, :func:`presets`, :class:`Config`, :func:`gains`,
                          the gains classes, :class:`SensorParams`, :data:`CONTROLLERS`
simulation                :func:`simulate`, :func:`open_loop`, :class:`RunResult`
Table 2                   :func:`table2` (an :class:`Assessment`)
linear analysis           :func:`linearize`, :func:`closed_form`, :func:`stroke_study`,
                          :func:`bode_curve`, :func:`loop_analysis`
theorem checks            :func:`theorem1`, :func:`theorem2`, :func:`theorem1_gain_study`
studies                   :func:`observer_poles`, :func:`pole_sweep`, :func:`adrc_study`,
                          :func:`sensitivity_sweep`, :func:`sensitivity_at`, :func:`tornado`,
                          :func:`montecarlo` (a :class:`MonteCarloStudy`), :func:`calibrate`
the deep sea              :func:`depth_study`, :func:`design_point`, :func:`compensator_budget`,
                          :func:`beta_boundary`, :func:`chamber_pressures`
figures                   :func:`paper_figures` and the ``plot_*`` functions
notebook helpers          :func:`model_equations`, :func:`parameter_rows`, :func:`sliders`,
                          :func:`show`, :func:`table`, :func:`sweep_table`,
                          :func:`sweep_summary`; a notebook's own plots: :func:`figure`,
                          :func:`legend_above`, :func:`trace`, :func:`figure_problems`
========================  ============================================================

Names are loaded when first used, so ``import eha_analysis`` is cheap and a
command of the command line loads only what it runs. Every name has a
numpydoc docstring with an example (``help(eha.simulate)``).
"""

from importlib import import_module

__version__ = "0.1.0"

#: Public name -> (module, attribute).
_API = {
    # configuration
    "load": ("eha_analysis.core.params", "load"),
    "presets": ("eha_analysis.core.params", "preset_names"),
    "Config": ("eha_analysis.core.params", "Config"),
    "CONTROLLERS": ("eha_analysis.core.catalog", "CONTROLLERS"),
    "ALL_CONTROLLERS": ("eha_analysis.core.catalog", "ALL_CONTROLLERS"),
    "gains": ("eha_analysis.simulation.controllers", "controller_gains"),
    "BacksteppingGains": ("eha_analysis.simulation.controllers", "BacksteppingGains"),
    "PIDGains": ("eha_analysis.simulation.controllers", "PIDGains"),
    "ADRCGains": ("eha_analysis.simulation.controllers", "ADRCGains"),
    "ESOGains": ("eha_analysis.simulation.observers", "ESOGains"),
    "SensorParams": ("eha_analysis.simulation.sensors", "SensorParams"),
    # simulation
    "simulate": ("eha_analysis.simulation.run", "simulate"),
    "open_loop": ("eha_analysis.simulation.openloop", "open_loop"),
    "RunResult": ("eha_analysis.simulation.results", "RunResult"),
    # Table 2
    "table2": ("eha_analysis.analysis.table2", "run_table2"),
    "Assessment": ("eha_analysis.analysis.table2", "Assessment"),
    # linear analysis
    "linearize": ("eha_analysis.analysis.linear", "linearize"),
    "closed_form": ("eha_analysis.analysis.linear", "closed_form"),
    "stroke_study": ("eha_analysis.analysis.linear", "stroke_study"),
    "bode_curve": ("eha_analysis.analysis.linear", "bode_curve"),
    "loop_analysis": ("eha_analysis.analysis.margins", "loop_analysis"),
    # theorem checks
    "theorem1": ("eha_analysis.analysis.theorem1", "theorem1_check"),
    "theorem2": ("eha_analysis.analysis.theorem2", "theorem2_check"),
    "theorem1_gain_study": ("eha_analysis.analysis.theorem1", "gain_study"),
    # studies
    "observer_poles": ("eha_analysis.analysis.observer_study", "observer_poles"),
    "pole_sweep": ("eha_analysis.analysis.observer_study", "pole_sweep"),
    "adrc_study": ("eha_analysis.analysis.adrc_study", "adrc_study"),
    "sensitivity_sweep": ("eha_analysis.analysis.sensitivity", "sweep"),
    "sensitivity_at": ("eha_analysis.analysis.sensitivity", "at"),
    "tornado": ("eha_analysis.analysis.sensitivity", "tornado"),
    "montecarlo": ("eha_analysis.analysis.montecarlo", "run_study"),
    "MonteCarloStudy": ("eha_analysis.analysis.montecarlo", "StudySpec"),
    "calibrate": ("eha_analysis.analysis.calibration", "fit"),
    # the deep sea
    "depth_study": ("eha_analysis.analysis.depth", "depth_study"),
    "design_point": ("eha_analysis.analysis.depth", "design_point"),
    "compensator_budget": ("eha_analysis.analysis.compensator", "compensator_budget"),
    "beta_boundary": ("eha_analysis.analysis.beta_ratio", "beta_boundary"),
    "chamber_pressures": ("eha_analysis.analysis.ingress", "chamber_pressures"),
    # figures
    "paper_figures": ("eha_analysis.figures.paper", "paper_figures"),
    "plot_bode_family": ("eha_analysis.figures.linear", "plot_bode_family"),
    "plot_stroke": ("eha_analysis.figures.linear", "plot_stroke"),
    "plot_loops": ("eha_analysis.figures.linear", "plot_loops"),
    "plot_stability_region": ("eha_analysis.figures.studies", "plot_stability_region"),
    "plot_pole_sweeps": ("eha_analysis.figures.studies", "plot_pole_sweeps"),
    "plot_sweep": ("eha_analysis.figures.studies", "plot_sweep"),
    "plot_tornado": ("eha_analysis.figures.studies", "plot_tornado"),
    "plot_adrc_study": ("eha_analysis.figures.studies", "plot_adrc_study"),
    "plot_theorem1": ("eha_analysis.figures.theorems", "plot_theorem1"),
    "plot_theorem2": ("eha_analysis.figures.theorems", "plot_theorem2"),
    "plot_depth": ("eha_analysis.figures.depth", "plot_depth"),
    "plot_beta_boundary": ("eha_analysis.figures.depth", "plot_beta_boundary"),
    # notebook helpers
    "model_equations": ("eha_analysis.report.equations", "model_equations"),
    "parameter_rows": ("eha_analysis.report.assumptions", "parameter_rows"),
    "sliders": ("eha_analysis.report.interactive", "sliders"),
    "show": ("eha_analysis.report.interactive", "show"),
    "table": ("eha_analysis.report.interactive", "table"),
    "figure": ("eha_analysis.report.interactive", "figure"),
    "legend_above": ("eha_analysis.report.interactive", "legend_above"),
    "trace": ("eha_analysis.report.interactive", "trace"),
    "figure_problems": ("eha_analysis.report.interactive", "figure_problems"),
    "sweep_table": ("eha_analysis.report.interactive", "sweep_table"),
    "sweep_summary": ("eha_analysis.report.interactive", "sweep_summary"),
}

__all__ = ["__version__", *_API]


def __getattr__(name):
    """Load a public name on first use (PEP 562)."""
    try:
        module, attr = _API[name]
    except KeyError:
        raise AttributeError(f"module 'eha_analysis' has no attribute {name!r}") from None
    value = getattr(import_module(module), attr)
    globals()[name] = value  # later lookups skip this function
    return value


def __dir__():
    return sorted(set(globals()) | set(_API))
