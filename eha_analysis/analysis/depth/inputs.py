"""Depth study: its defaults and the checks of the depths, controllers and policies
it is asked for (one-line errors naming the option).
"""

from __future__ import annotations

import math

from eha_analysis.core import environment as envmod
from eha_analysis.core.catalog import ALL_CONTROLLERS as CONTROLLERS
from eha_analysis.infra.errors import ParameterError
from eha_analysis.simulation import user


#: The depths of the study by default [m] (the design depth z* is added to them).
DEFAULT_DEPTHS = (0.0, 1000.0, 3000.0, 6000.0, 11000.0)
#: Controllers of the study by default.
DEFAULT_CONTROLLERS = ("C1-high", "C2")
#: The controller policies (module docstring).
POLICIES = ("fixed", "scheduled")
#: Operating point of the linearization: mid-stroke, extension branch [m].
LINEAR_POSITION = 0.15
#: Depth grid on which the fixed policy's beta ratio is mapped to depths [m].
RATIO_DEPTH_STEP = 10.0


def check_depths(depths, option="--depths") -> tuple:
    """Depths [m] as a tuple of floats, each in [0, 11000] m, at least one, no repeats."""
    try:
        vals = [float(d) for d in depths]
    except (TypeError, ValueError):
        raise ParameterError(f"{option} {depths!r}: expected numbers in m") from None
    if not vals:
        raise ParameterError(f"{option}: at least one depth is needed (m)")
    for d in vals:
        if not math.isfinite(d) or not 0.0 <= d <= envmod.MAX_DEPTH:
            raise ParameterError(f"{option}: depth {d:g} m must be in [0, "
                                 f"{envmod.MAX_DEPTH:g}] m (sea surface to full ocean depth)")
    if len(set(vals)) != len(vals):
        listed = ", ".join(f"{d:g}" for d in vals)
        raise ParameterError(f"{option}: depth listed twice ({listed} m)")
    return tuple(sorted(vals))


def check_controllers(controllers, option="--controllers") -> tuple:
    """Controller names as a tuple; each one of :data:`CONTROLLERS` or a user controller's
    spec (``module:NAME``, ``file.py:NAME``, an entry point; :mod:`eha_analysis.simulation.user`,
    resolved here so that a broken one is a one-line error before any run)."""
    out = tuple(controllers)
    if not out:
        raise ParameterError(f"{option}: at least one controller is needed (allowed: "
                             f"{', '.join(CONTROLLERS)})")
    for c in out:
        if user.is_spec(c):
            user.resolve(c)
        elif c not in CONTROLLERS:
            raise ParameterError(f"{option}: {c!r} is not a controller (allowed: "
                                 f"{', '.join(CONTROLLERS)})")
    return out


def check_policies(policies, option="--policy") -> tuple:
    """Controller policies as a tuple, each of :data:`POLICIES`, no repeats."""
    out = tuple(policies)
    bad = [p for p in out if p not in POLICIES]
    if not out or bad:
        raise ParameterError(f"{option} {','.join(map(str, out)) or repr('')}: expected "
                             f"{' or '.join(POLICIES)} (or both, comma-separated)")
    if len(set(out)) != len(out):
        raise ParameterError(f"{option}: a policy listed twice ({', '.join(out)})")
    return out
