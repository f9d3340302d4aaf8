"""Templates of generated code of the simulation layer: Python files that are text, not modules.

Read by :mod:`eha_analysis.core.generated` (the one assembler of generated code), like the
model's templates in ``eha_analysis/core/templates/``; importing one fails with a one-line
``ImportError``.

``closed_loop.py``
    The fast engine's sampled-data closed loop (:mod:`eha_analysis.simulation.engine`).
"""
