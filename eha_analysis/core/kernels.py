"""The plant's sample integrator: RK4 sub-steps with valve switches, sliding and input jumps located.

The integrator's code is the template ``core/templates/integrator.py``:
:mod:`eha_analysis.core.generated` assembles it into the generated model module after
the functions printed from the sympy equations (``plant_rhs``, ``plant_rhs_mode``,
``valve_switch``, ``plant_out``, ...), which it calls as module globals, and numba
compiles it there. That is what lets numba's on-disk cache keep it across processes
(closures over dispatchers are recompiled in every process), and the generated module's
name hashes the template, so editing it regenerates the code instead of loading stale
machine code. This module gives the integrator's functions by name, compiled
(``kernels.plant_step(x, w, extra, t, dt, nsub, p, sv)``, ...; :func:`names`).

One sample: the pump speed is held; the scenario's inputs are evaluated at
the stage times (or read from the batch engine's table of the same numbers).
Valve switches are located on the cubic Hermite interpolant of the switching
function g and the step is split there; where both valve states push g back
to zero the plant slides on g = 0 (Filippov); a sub-step that contains an
input jump (the disturbances' onset, the load switch) ends at it. Without
these, each switch or jump costs an O(h) error (``tests/test_integrator.py``).

The sub-step counts: ``nsub`` where the plant moves freely, ``nstiff`` where
an end stop is in contact or a relief valve is open (``stiff_regime`` > 0,
printed from :func:`eha_analysis.core.model.stiff_regime`), both chosen per run
from the plant's stiffness so that RK4 stays stable
(:mod:`eha_analysis.simulation.stiffness`). A sample that starts in the stiff
regime, or whose sub-steps end in it, is integrated (again, from its start)
with ``nstiff``; a run that never gets there is bitwise the run with ``nsub``.
"""

from __future__ import annotations

import ast
from functools import lru_cache

from eha_analysis.core import generated

#: The integrator's template (its body is the code of this module's functions).
TEMPLATE = generated.TEMPLATES / "integrator.py"


@lru_cache(maxsize=None)
def names() -> tuple:
    """The functions the integrator's template defines (``plant_step``, ``plant_sample``, ...)."""
    tree = ast.parse(generated.template(TEMPLATE))
    return tuple(n.name for n in tree.body if isinstance(n, ast.FunctionDef))


def __getattr__(name):
    """``kernels.plant_step`` etc.: the integrator's function, compiled in the model module."""
    if name.startswith("__") or name not in names():
        raise AttributeError(f"module {__name__!r} has no attribute {name!r} (the "
                             f"integrator's functions: {', '.join(names())})")
    return getattr(generated.compiled(), name)
