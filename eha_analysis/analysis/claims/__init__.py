"""Every claim the workbench checks, with our number, the paper's and a verdict.

Two kinds of claims, counted apart:

``paper``
    a claim the paper makes, with where (``where``: table, figure, section,
    equation) and the number it prints (``paper``; None where it prints none).
    The "paper" column holds only numbers the paper prints, each one of
    :data:`eha_analysis.analysis.printed.PRINTED` (``tests/test_printed.py``). The
    criterion that decides a paper claim on our model (a factor, an event
    window) is ours and is stated in ``criterion``, never in ``paper``.
``ours``
    a check this workbench adds, with its criterion and threshold stated as ours
    and why that threshold (``criterion``).

Built only from result objects (Table 2's
:class:`~eha_analysis.analysis.table2.Assessment`, the Table 2 runs, the
Theorem 1 and Theorem 2 checks, the loop study of the linearized sampled-data
loops, the study of the scenario assumptions), so a changed result changes
its verdict.

Verdicts
--------
``holds``
    the claim is true of our model: a Table 2 cell within a factor 1.25, a
    property (a ranking that survives the perturbations, a bound, a stability
    statement) that is true, a magnitude stated as "about X" within a factor
    :data:`ABOUT` of X;
``fails``
    a property that is false for our model (a bound exceeded, a ranking that
    fails under every perturbation, a behaviour not seen);
``explained``
    a Table 2 cell off the paper's that one named change of one assumption
    brings within 1.25x together with the rest of its row;
``partly explained``
    a Table 2 cell that such a change brings within 1.25x while it leaves
    another cell of the row outside;
``inconclusive``
    a ranking that one perturbation flips, or an ||e||_s whose spread
    straddles 1.25x;
``open``
    a value off the paper's without a shown cause.

``robustness`` is the column of the study of the scenario assumptions
(:mod:`eha_analysis.analysis.robustness`): ``robust`` or ``depends on X`` (the
assumptions whose documented range changes the conclusion), empty where the
study does not cover the claim.

The package's modules, one job each: ``claim`` (:class:`Claim`, verdicts and counts),
``build`` (the claims, :func:`claims`) and ``text`` (the findings and the summary).
"""

from eha_analysis.analysis.claims.claim import (  # noqa: F401
    ABOUT,
    Claim,
    EULER_MARGIN,
    FIG5_QUOTE,
    KINDS,
    RANKING_QUOTE,
    SHOCK_WINDOW_S,
    VERDICTS,
    WILD_FACTOR,
    counts,
    headline,
    table2_word,
    verdict_of,
)
from eha_analysis.analysis.claims.build import (  # noqa: F401
    RESOLUTION_M,
    away_from_events,
    claims,
    figure_claims,
    loop_claims,
    ranking_claims,
    figure5_ratio,
    shock_response,
    without_shock,
    table2_claims,
    theorem_claims,
    x5_claim,
)
from eha_analysis.analysis.claims.text import (  # noqa: F401
    findings,
    summary,
)
