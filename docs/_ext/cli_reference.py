"""The command line's parser for sphinx-argparse (docs/cli.rst), its text made literal reST.

sphinx-argparse reads ``eha_analysis.cli.build_parser()`` and renders every description,
help string and epilog as reST, where the command line's plain text (``|z1|``, ``x_``,
``*.fmu``) would be markup. :func:`parser` returns the same parser with that text escaped,
and the epilogs' ``examples:`` blocks as shell code blocks, so the page says what ``--help``
says, with no change to the command line itself.
"""

import argparse
import re

from eha_analysis.cli import build_parser

#: reST's inline markup characters, escaped with a backslash (renders as the character).
_MARKUP = re.compile(r"([\\*`|_\[\]<>])")


def escape(text):
    """``text`` with every reST inline markup character backslash-escaped (None stays None)."""
    return None if text is None else _MARKUP.sub(r"\\\1", text)


def epilog(text):
    """An epilog as reST: an ``examples:`` block as a shell code block, other text escaped."""
    if text is None or not text.startswith("examples:"):
        return escape(text)
    head, _, body = text.partition("\n")
    return head + "\n\n.. code-block:: shell\n\n" + "\n".join(
        "    " + line.strip() for line in body.splitlines() if line.strip())


def _escape_parser(p):
    p.description = escape(p.description)
    p.epilog = epilog(p.epilog)
    for action in p._actions:
        if action.help not in (None, argparse.SUPPRESS):
            action.help = escape(action.help)
        if isinstance(action, argparse._SubParsersAction):
            for choice in action._choices_actions:
                choice.help = escape(choice.help)
            for sub in action.choices.values():
                _escape_parser(sub)
    return p


def parser():
    """``eha-analysis``'s parser, its text escaped for reST (module docstring)."""
    return _escape_parser(build_parser())
