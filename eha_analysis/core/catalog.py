"""The names the paper's items go by: its controllers and the further named laws.

Plain constants, so the command line can offer them as choices without
loading the compiled control laws (:mod:`eha_analysis.simulation.controllers`).
"""

#: The controllers of the paper's Table 2, in its order.
CONTROLLERS = ("C1-high", "C1-low", "C2", "C4", "C5")
#: Further named laws (diagnostics): C2 without its robust terms.
EXTRA_CONTROLLERS = ("C2-plain",)
#: Every name ``--controller`` accepts.
ALL_CONTROLLERS = CONTROLLERS + EXTRA_CONTROLLERS
#: Controllers that run the two ESOs of eqs. (8)-(9) (C2 runs them without using them).
ESO_CONTROLLERS = ("C1-high", "C1-low", "C2", "C2-plain")

#: What ``--controller`` accepts besides the paper's names (:mod:`eha_analysis.simulation.user`).
USER_CONTROLLER_FORMS = ("package.module:NAME", "path/file.py:NAME",
                         "an entry point of group eha_analysis.controllers")
#: The ``--controller`` help of the commands that run one controller.
CONTROLLER_HELP = ("controller: one of " + ", ".join(ALL_CONTROLLERS) + " (paper gains), or a "
                   "user controller as " + ", ".join(USER_CONTROLLER_FORMS)
                   + " (selecting one imports its module, which runs its code; see "
                     "eha_analysis.simulation.user)")


def controller_option(text: str) -> str:
    """``--controller`` value check without importing anything: a paper name, a
    ``module:NAME`` / ``file.py:NAME`` spec or an entry-point name (resolved later,
    with one-line errors, by :func:`eha_analysis.simulation.user.resolve`)."""
    import argparse

    if not isinstance(text, str) or not text.strip():
        raise argparse.ArgumentTypeError(
            f"{text!r}: expected one of {', '.join(ALL_CONTROLLERS)} or "
            + ", ".join(USER_CONTROLLER_FORMS))
    return text
