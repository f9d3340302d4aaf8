"""Figures of the studies: observer poles, sensitivity sweeps and tornado, C5's gain study,
Monte Carlo distributions and scatter, calibration residuals and series.

All in the one figure style (:mod:`eha_analysis.infra.plotting`): 6.8 in wide, legends above
the panels, mathtext labels with units in brackets, display units instead of axis
multipliers. A quantity that does not change is stated, not drawn: a sweep curve that
varies by less than :data:`FLAT_REL` is drawn at its value and marked "(constant)", a
panel whose every curve is constant states the values (:func:`state_constant`), and a
tornado bar whose effect is below :data:`NO_EFFECT_REL` is written "no effect" instead
of drawn.

The package's modules, one job each: ``axes`` (units, ticks and legends they share),
``observer``, ``sensitivity``, ``adrc``, ``montecarlo`` and ``calibration``.
"""

from eha_analysis.figures.studies.axes import (  # noqa: F401
    FLAT_REL,
    NO_EFFECT_REL,
    QUANTITIES,
    error_scale,
    param_unit,
    quantity_label,
)
from eha_analysis.figures.studies.observer import (  # noqa: F401
    plot_pole_sweeps,
    plot_stability_region,
    plot_tradeoff,
)
from eha_analysis.figures.studies.sensitivity import (  # noqa: F401
    plot_sweep,
    plot_tornado,
)
from eha_analysis.figures.studies.adrc import (  # noqa: F401
    plot_adrc_study,
)
from eha_analysis.figures.studies.montecarlo import (  # noqa: F401
    BAND_STEP_S,
    BAND_WINDOW_S,
    BANDS,
    band_series,
    mc_band_percentiles,
    plot_mc_bands,
    plot_mc_ecdf,
    plot_mc_sensitivity,
    write_montecarlo_figures,
)
from eha_analysis.figures.studies.calibration import (  # noqa: F401
    write_calibration_figure,
)
from eha_analysis.figures.studies.axes import _log_ticks  # noqa: F401 (figures.depth uses it)
