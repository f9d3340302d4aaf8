"""eha-analysis: workbench for the underwater electro-hydrostatic actuator of Nie et al. (2022).

The public Python API, for notebooks and scripts (python-control style: plain
functions on parameter objects, returning result objects)::

    import eha_analysis as eha

    cfg = eha.load()                            # the paper preset (or a preset name, a TOML file)
    run = eha.simulate(cfg, "C1-high")          # fast engine; engine="python-control" for the reference
    run.metrics()["e_max_m"]                    # Table 2's ||e||_max [m]
    t2 = eha.run_table2(cfg)                    # all five controllers, a verdict per cell
    lm = eha.linearize(cfg, 0.15)               # eq. (6) at x1 = 0.15 m
    lm.summary("w", "x1").natural_frequency_rad_s
    eha.theorem1_check(run).observers[0].holds  # Theorem 1's bounds checked on the run
    eha.nb.table([{"e_max [m]": run.metrics()["e_max_m"]}])   # notebook helpers: eha.nb

========================  ============================================================
configuration             :func:`load`, :func:`preset_names`, :class:`Config`,
                          :func:`controller_gains`, the gains classes,
                          :class:`SensorParams`, :data:`CONTROLLERS`
simulation                :func:`simulate`, :func:`open_loop`, :class:`RunResult`
python-control blocks     :func:`plant_system`, :func:`scenario_system`,
                          :func:`observer_system`, :func:`controller_system`,
                          :func:`closed_loop`, :func:`operating_point`,
                          :func:`lti_controller` (a ``ct.StateSpace`` or ``ct.tf`` as a
                          controller of the fast engine)
Table 2                   :func:`run_table2` (an :class:`Assessment`)
linear analysis           :func:`linearize`, :func:`closed_form`, :func:`stroke_study`,
                          :func:`bode_curve`, :func:`loop_analysis`
theorem checks            :func:`theorem1_check`, :func:`theorem2_check`,
                          :func:`theorem1_gain_study`
studies                   :func:`observer_poles`, :func:`pole_sweep`, :func:`adrc_study`,
                          :func:`sensitivity_sweep`, :func:`sensitivity_at`, :func:`tornado`,
                          :func:`montecarlo` (a :class:`MonteCarloStudy`), :func:`fit`
                          (calibration)
the deep sea              :func:`depth_study`, :func:`design_point`, :func:`compensator_budget`,
                          :func:`beta_boundary`, :func:`chamber_pressures`
figures                   :func:`paper_figures` and the ``plot_*`` functions
notebook helpers          the namespace :mod:`eha.nb <eha_analysis.nb>`: equations,
                          parameter rows, sliders, tables and a notebook's own figures
========================  ============================================================

Every name is exported under the name it is defined with, and every entry point takes
the configuration first (``cfg``), then what it acts on; the checks of a run
(:func:`theorem1_check`, :func:`theorem2_check`, :func:`chamber_pressures`) take the
run, and :func:`montecarlo` its study (which holds the configuration). Names are loaded
when first used, so ``import eha_analysis`` is cheap and a command of the command line
loads only what it runs. Every name has a numpydoc docstring with an example
(``help(eha.simulate)``).
"""

from importlib import import_module

#: The package's version (``eha-analysis --version`` prints it beside those of the libraries).
__version__ = "0.1.0"

#: Public name -> its module (the name is the one it is defined with there).
_API = {
    # configuration
    "load": "eha_analysis.core.params",
    "preset_names": "eha_analysis.core.params",
    "Config": "eha_analysis.core.params",
    "CONTROLLERS": "eha_analysis.core.catalog",
    "ALL_CONTROLLERS": "eha_analysis.core.catalog",
    "controller_gains": "eha_analysis.simulation.controllers",
    "BacksteppingGains": "eha_analysis.simulation.controllers",
    "PIDGains": "eha_analysis.simulation.controllers",
    "ADRCGains": "eha_analysis.simulation.controllers",
    "ESOGains": "eha_analysis.simulation.observers",
    "SensorParams": "eha_analysis.simulation.sensors",
    # simulation
    "simulate": "eha_analysis.simulation.run",
    "open_loop": "eha_analysis.simulation.openloop",
    "RunResult": "eha_analysis.simulation.results",
    # python-control blocks
    "plant_system": "eha_analysis.simulation.pcontrol",
    "scenario_system": "eha_analysis.simulation.pcontrol",
    "observer_system": "eha_analysis.simulation.pcontrol",
    "controller_system": "eha_analysis.simulation.pcontrol",
    "closed_loop": "eha_analysis.simulation.pcontrol",
    "operating_point": "eha_analysis.simulation.pcontrol",
    "lti_controller": "eha_analysis.simulation.lti",
    # Table 2
    "run_table2": "eha_analysis.analysis.table2",
    "Assessment": "eha_analysis.analysis.table2",
    # linear analysis
    "linearize": "eha_analysis.analysis.linear",
    "closed_form": "eha_analysis.analysis.linear",
    "stroke_study": "eha_analysis.analysis.linear",
    "bode_curve": "eha_analysis.analysis.linear",
    "loop_analysis": "eha_analysis.analysis.margins",
    # theorem checks
    "theorem1_check": "eha_analysis.analysis.theorem1",
    "theorem2_check": "eha_analysis.analysis.theorem2",
    "theorem1_gain_study": "eha_analysis.analysis.theorem1",
    # studies
    "observer_poles": "eha_analysis.analysis.observer_study",
    "pole_sweep": "eha_analysis.analysis.observer_study",
    "adrc_study": "eha_analysis.analysis.adrc_study",
    "sensitivity_sweep": "eha_analysis.analysis.sensitivity",
    "sensitivity_at": "eha_analysis.analysis.sensitivity",
    "tornado": "eha_analysis.analysis.sensitivity",
    "montecarlo": "eha_analysis.analysis.montecarlo",
    "MonteCarloStudy": "eha_analysis.analysis.montecarlo",
    "fit": "eha_analysis.analysis.calibration",
    # the deep sea
    "depth_study": "eha_analysis.analysis.depth",
    "design_point": "eha_analysis.analysis.depth",
    "compensator_budget": "eha_analysis.analysis.compensator",
    "beta_boundary": "eha_analysis.analysis.beta_ratio",
    "chamber_pressures": "eha_analysis.analysis.ingress",
    # figures
    "paper_figures": "eha_analysis.figures.paper",
    "plot_bode_family": "eha_analysis.figures.linear",
    "plot_stroke": "eha_analysis.figures.linear",
    "plot_loops": "eha_analysis.figures.linear",
    "plot_stability_region": "eha_analysis.figures.studies",
    "plot_pole_sweeps": "eha_analysis.figures.studies",
    "plot_sweep": "eha_analysis.figures.studies",
    "plot_tornado": "eha_analysis.figures.studies",
    "plot_adrc_study": "eha_analysis.figures.studies",
    "plot_theorem1": "eha_analysis.figures.theorems",
    "plot_theorem2": "eha_analysis.figures.theorems",
    "plot_depth": "eha_analysis.figures.depth",
    "plot_beta_boundary": "eha_analysis.figures.depth",
}

#: Names of earlier versions of this API -> the public name now (``eha.gains`` is
#: ``eha.controller_gains``; the notebook helpers moved to :mod:`eha_analysis.nb`). They
#: still resolve, for scripts written against them, but are not part of ``__all__``.
_FORMER = {
    "presets": "preset_names", "gains": "controller_gains", "table2": "run_table2",
    "theorem1": "theorem1_check", "theorem2": "theorem2_check", "calibrate": "fit",
    **{n: f"nb.{n}" for n in ("model_equations", "parameter_rows", "sliders", "show", "table",
                              "figure", "legend_above", "trace", "figure_problems",
                              "sweep_table", "sweep_summary")},
}

__all__ = ["__version__", "nb", *_API]


def __getattr__(name):
    """Load a public name on first use (PEP 562)."""
    if name == "nb":
        value = import_module("eha_analysis.nb")
    elif name in _API:
        value = getattr(import_module(_API[name]), name)
    elif name in _FORMER:
        space, _, new = _FORMER[name].rpartition(".")
        return getattr(__getattr__(space), new) if space else __getattr__(new)
    else:
        raise AttributeError(f"module 'eha_analysis' has no attribute {name!r}")
    globals()[name] = value  # later lookups skip this function
    return value


def __dir__():
    return sorted(set(globals()) | set(_API) | {"nb"})
