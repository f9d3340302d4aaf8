"""Templates of generated code: Python files that are text, not modules.

Each file here is read by :mod:`eha_analysis.core.generated` (the one assembler of
generated code) and its body -- everything below the line
:data:`eha_analysis.core.generated.BODY` -- is written into a generated module beside the
functions printed from the sympy equations, which the body calls as module globals.
Importing a template as a module fails at once with a one-line ``ImportError`` that says
where its code runs instead: a template's names are defined only in the assembled module
(``kernels.plant_step`` would otherwise raise ``NameError`` on ``valve_switch``).

``integrator.py``
    The plant's sample integrator (RK4 sub-steps, valve switches, sliding, input jumps)
    and the series loops over it: :mod:`eha_analysis.core.kernels` describes it.
``oil_dispatch.py``
    The functions that choose between the paper's equations and those with the oil's
    property models (both printed from :func:`eha_analysis.core.model.plant_equations`).

The header of a template (above the body line) holds its docstring, the guard and, under
``TYPE_CHECKING``, imports of the names the assembled module gives it, for readers and
linters; it is not assembled.
"""
