"""Table 2: all five controllers on the paper scenario, beside the paper's values, with verdicts.

:func:`run_all` runs the controllers, :func:`table2` builds the rows (our
metrics, the paper's, the ratio ours/paper), :func:`ranking` checks the
ranking the paper claims, and :func:`assess` gives every cell a verdict from
measured diagnostics:

``matches``
    ours is within a factor :data:`FACTOR` (1.25) of the paper's (for ||e||_s,
    one sample, its whole spread over :data:`PERTURBATIONS` is);
``explained``
    one named change of one assumption (a *row diagnostic*: a run of the
    whole row with that change) brings every cell of the row within that
    factor together;
``partly explained``
    a row diagnostic brings this cell within the factor but leaves another
    cell of the row outside it (both numbers are given);
``inconclusive``
    ||e||_s only: its spread over the perturbations straddles the factor;
``open``
    none of these; the evidence gathered is given with the verdict.

A cause that predicts *our* value (the ADRC's tracking-differentiator lag
predicts C5's ||e||_max within 0.14 %) says why our cell is where it is, not
why the paper's is elsewhere: it is evidence, not a verdict. A diagnostic that
shows a cause the paper's own data implies would explain a cell; none of ours
does (C4's D_p is implied by the paper's ||e||_max but fixes that cell only).

Rankings (:func:`robust_claim`) are claims about the order of the rows: one
holds only if it holds under every perturbation of :data:`PERTURBATIONS` (a
one-sample time shift either way, sensor noise with two seeds) and with each
cell moved to the end of its spread that works against it; it fails only if
it fails under all of them and with each cell moved in its favour; otherwise
it is ``inconclusive``, with the perturbation that flips it.

:func:`assess` also measures what happens before the move (the pre-move
maximum of |z1| and the pump-speed swing of every controller, on our reading
of the scenario and on the literal one, :class:`~eha_analysis.core.params.OnsetParams`),
C2 without its robust terms (``C2-plain``), and whether any controller's pump
speed oscillates in the retraction (a limit cycle, :func:`oscillation`).
Diagnostic runs use the fast engine (:mod:`eha_analysis.simulation.engine`), which is
bitwise equal to the python-control path.

The package's modules, one job each: ``metrics`` (the runs, the rows beside the paper's,
rankings and perturbations), ``signals`` (what the verdicts read in a run), ``verdicts``
(:func:`assess`, :func:`run_table2`) and ``text`` (the tables as text).
"""

from eha_analysis.analysis.table2.metrics import (  # noqa: F401
    FACTOR,
    KEYS,
    NOISE_SEEDS,
    PAPER_TABLE2,
    PERTURBATIONS,
    VERDICTS,
    energy_columns,
    extra_rows,
    fast_run,
    perturbed_metrics,
    ranking,
    robust_claim,
    row,
    run_all,
    run_extra,
    shifted_metrics,
    spread,
    table2,
    within,
)
from eha_analysis.analysis.table2.signals import (  # noqa: F401
    LIMIT_CYCLE_FRACTION,
    error_by_window,
    event_mask,
    event_windows,
    feedforward_speed,
    oscillation,
    pre_move,
)
from eha_analysis.analysis.table2.verdicts import (  # noqa: F401
    Assessment,
    CellVerdict,
    Diagnostic,
    DP_DIAGNOSTIC,
    LABEL,
    NOISE_CHECK,
    assess,
    literal,
    run_table2,
)
from eha_analysis.analysis.table2.text import (  # noqa: F401
    format_ranking,
    format_table,
    format_variants,
)
# imported from here by analysis.robustness and cli.closedloop
from eha_analysis.analysis.printed import paper_row  # noqa: F401
from eha_analysis.simulation.controllers import CONTROLLERS  # noqa: F401
