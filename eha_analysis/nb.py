"""Notebook helpers, ``eha.nb``: what the notebooks show besides the analysis itself.

========================  ============================================================
the model                 :func:`model_equations` (the equations as LaTeX rows),
                          :func:`parameter_rows` (every parameter with unit and source)
interaction               :func:`sliders` (widgets over a function's arguments), :func:`show`
tables                    :func:`table`, :func:`sweep_table`, :func:`sweep_summary`
a notebook's own figures  :func:`figure`, :func:`legend_above`, :func:`trace`,
                          :func:`figure_problems` (the package's figure checks)
========================  ============================================================

Like the top-level names, these load on first use::

    import eha_analysis as eha

    eha.nb.table([{"e_max [m]": 6.7211e-4}], digits=3)
"""

from importlib import import_module as _import_module

#: Name -> its module (the name is the one it is defined with there).
_HELPERS = {
    "model_equations": "eha_analysis.report.equations",
    "parameter_rows": "eha_analysis.report.assumptions",
    "sliders": "eha_analysis.report.interactive",
    "show": "eha_analysis.report.interactive",
    "table": "eha_analysis.report.interactive",
    "figure": "eha_analysis.report.interactive",
    "legend_above": "eha_analysis.report.interactive",
    "trace": "eha_analysis.report.interactive",
    "figure_problems": "eha_analysis.report.interactive",
    "sweep_table": "eha_analysis.report.interactive",
    "sweep_summary": "eha_analysis.report.interactive",
}

__all__ = list(_HELPERS)


def __getattr__(name):
    """Load a helper on first use (PEP 562)."""
    try:
        module = _HELPERS[name]
    except KeyError:
        raise AttributeError(f"module 'eha_analysis.nb' has no attribute {name!r}") from None
    value = getattr(_import_module(module), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(_HELPERS))
