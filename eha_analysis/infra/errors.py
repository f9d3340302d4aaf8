"""Exceptions with messages an engineer can act on.

Every error the workbench raises on bad input or a failed run derives from
:class:`EHAError`; the CLI turns it into one line on stderr and a non-zero
exit code instead of a traceback.
"""

from __future__ import annotations


class EHAError(Exception):
    """Base class of all errors the CLI reports as one line."""


class ParameterError(EHAError, ValueError):
    """A parameter set or file is invalid; the message names field, value and what is allowed."""


class SimulationDiverged(EHAError, RuntimeError):
    """A simulation left the physically meaningful region or produced non-finite numbers.

    Parameters
    ----------
    time : float
        Simulation time [s] of ``state``.
    state : array_like
        The state where the run stopped (the plant's state order): the one that left the
        limits, whose non-finite components the message names in words ("not a number",
        "+infinite"), not as ``nan``/``inf``.
    names : sequence of str
        Names of the state components (for the message).
    reason : str
        What went wrong.
    where : str
        Which run (controller name, study) diverged.
    """

    def __init__(self, time, state, names, reason, where="simulation"):
        self.time = float(time)
        self.state = tuple(float(v) for v in state)  # plain floats: no numpy needed here
        self.names = tuple(names)
        self.reason = reason
        self.where = where
        shown = ", ".join(f"{n}={_shown(v)}" for n, v in zip(self.names, self.state))
        super().__init__(f"{where} diverged at t = {self.time:.4f} s ({reason}); state: {shown}")


def _shown(v: float) -> str:
    """A state component in a message: 6 digits, or what a non-finite value is, in words."""
    if v != v:
        return "not a number"
    if v in (float("inf"), float("-inf")):
        return ("+" if v > 0 else "-") + "infinite"
    return f"{v:.6g}"
