"""Arguments of the public API, checked by the command line's rules (one exception type).

Every entry point that takes a parameter set checks it with :func:`check_config`
(the tables' own validation, run again), so a value set on a copy past the
validation -- ``object.__setattr__(cfg.plant, "m_L", -100.0)`` -- is refused like
the same value in a parameter file, not simulated. Each error is a
:class:`~eha_analysis.infra.errors.ParameterError` naming the argument, the value
and what is allowed; the command line prints it as one line (exit code 2).
"""

from __future__ import annotations

import dataclasses
import math
import numbers

from eha_analysis.core.params import Config
from eha_analysis.infra.errors import ParameterError


def rebuilt(obj):
    """A copy of a parameter dataclass made through its constructor: every table's
    ``__post_init__`` (its field checks) runs again on the values it holds now."""
    changes = {f.name: rebuilt(getattr(obj, f.name)) for f in dataclasses.fields(obj)
               if dataclasses.is_dataclass(getattr(obj, f.name))}
    return dataclasses.replace(obj, **changes)


def check_config(cfg, name="cfg") -> Config:
    """``cfg`` if it is a :class:`~eha_analysis.core.params.Config` whose every value
    passes the parameter files' checks now; else a one-line ParameterError."""
    if not isinstance(cfg, Config):
        raise ParameterError(f"{name} = {type(cfg).__name__}: expected a Config "
                             "(eha.load(), eha.Config())")
    rebuilt(cfg)
    return cfg


def shown(option, value) -> str:
    """How an error names an argument: ``--opt VALUE`` (command line) or ``name = VALUE``."""
    return f"{option} {value!r}" if option.startswith("--") else f"{option} = {value!r}"


def check_w_max(w_max, option="w_max"):
    """The motor speed limit: a finite number > 0 [rad/s], or None for no limit."""
    if w_max is None:
        return None
    if isinstance(w_max, bool) or not isinstance(w_max, numbers.Real) \
            or not math.isfinite(w_max) or w_max <= 0:
        raise ParameterError(f"{shown(option, w_max)}: the motor speed limit must be a finite number > 0 "
                             "[rad/s] (leave it out, None, for no limit)")
    return float(w_max)


def check_number(value, option, *, positive=False, limit=None, unit=""):
    """``value`` as a float if it is a finite number (``positive``: > 0; ``limit``:
    |value| <= limit); else a one-line ParameterError naming ``option``."""
    what = shown(option, value)
    unit = f" [{unit}]" if unit else ""
    if isinstance(value, bool) or not isinstance(value, numbers.Real) \
            or not math.isfinite(value):
        raise ParameterError(f"{what}: must be a finite number{unit}")
    if positive and value <= 0:
        raise ParameterError(f"{what}: must be a finite number > 0{unit}")
    if limit is not None and abs(value) > limit:
        raise ParameterError(f"{what}: must be within +-{limit:g}{unit}")
    return float(value)


#: The valve branches a linearization or an operating point takes (motion direction).
DIRECTIONS = ("extend", "retract")


def check_position(position, plant, option="--position"):
    """Raise :class:`ParameterError` unless 0 <= position <= stroke [m]."""
    try:
        x = float(position)
    except (TypeError, ValueError):
        raise ParameterError(f"{option} {position!r}: not a number (a position in m)") from None
    if not (math.isfinite(x) and 0.0 <= x <= plant.stroke):
        raise ParameterError(f"{option} {position!r}: must be inside the stroke "
                             f"[0, {plant.stroke:g}] m")
    return x


def check_direction(direction, option="--direction"):
    """Raise :class:`ParameterError` unless direction is 'extend' or 'retract'."""
    if direction not in DIRECTIONS:
        raise ParameterError(f"{option} {direction!r}: unknown (allowed: {', '.join(DIRECTIONS)})")
    return direction
