"""Calibration: the parameters a fit may change, named by path (``plant.D_p``,
``controller.kP``, ...), their bounds and how a value is set in a configuration.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
from dataclasses import dataclass

import numpy as np

from eha_analysis.core.params import Config
from eha_analysis.infra.errors import ParameterError
from eha_analysis.simulation.controllers import controller_gains


def _numeric_fields(obj, prefix) -> dict:
    """{dotted path: (value, unit)} of the numeric fields of a (nested) dataclass."""
    out = {}
    for f in dataclasses.fields(obj):
        v = getattr(obj, f.name)
        path = f"{prefix}.{f.name}" if prefix else f.name
        if dataclasses.is_dataclass(v):
            out.update(_numeric_fields(v, path))
        elif isinstance(v, (int, float)) and not isinstance(v, bool):
            out[path] = (float(v), f.metadata.get("unit", "-"))
    return out


def fittable(cfg: Config, gains=None) -> dict:
    """Every path ``--fit`` accepts: {path: (current value, unit)}.

    ``plant.*``, ``mismatch.*``, ``scenario.<table>.*`` and, given the gains of
    the one controller of a measured series, ``controller.*``. Simulation
    settings (dt, substeps, duration) are not model parameters.
    """
    out = {}
    for table in ("plant", "mismatch", "scenario"):
        out.update(_numeric_fields(getattr(cfg, table), table))
    if gains is not None:  # each gain's unit is its field's (core.fields)
        out.update(_numeric_fields(gains, "controller"))
    return out


def resolve_path(key: str, cfg: Config, gains=None, where="--fit") -> str:
    """The canonical dotted path of ``key`` (a bare plant field ``D_p`` means ``plant.D_p``).

    Raises
    ------
    ParameterError
        Unknown name (with a close match, difflib), a non-numeric field, a
        simulation setting, or a controller gain without a measured series.
    """
    paths = fittable(cfg, gains)
    path = key if "." in key else f"plant.{key}"
    if path in paths:
        return path
    if path.split(".")[0] == "controller" and gains is None:
        raise ParameterError(f"{where} {key}: controller gains can be fitted only to a measured "
                             "series (--data FILE with one --controller)")
    if path.split(".")[0] == "simulation":
        raise ParameterError(f"{where} {key}: simulation settings (dt, substeps, duration) "
                             "cannot be fitted")
    table = path.rsplit(".", 1)[0]
    obj = {"controller": gains}.get(path.split(".")[0], cfg)
    parts = path.split(".")[1:] if path.startswith("controller.") else path.split(".")
    for part in parts:
        obj = getattr(obj, part, None) if dataclasses.is_dataclass(obj) else None
    if obj is not None and not dataclasses.is_dataclass(obj):
        raise ParameterError(f"{where} {key}: {path} = {obj!r} is not a numeric parameter")
    if obj is not None:
        fields = sorted(p.rsplit(".", 1)[1] for p in paths if p.rsplit(".", 1)[0] == path)
        raise ParameterError(f"{where} {key}: {path} is a table; name one of its parameters "
                             f"({', '.join(fields) or 'none numeric'})")
    here = sorted(p.rsplit(".", 1)[1] for p in paths if p.rsplit(".", 1)[0] == table)
    candidates = list(paths) + [p.split(".", 1)[1] for p in paths if p.startswith("plant.")]
    hint = difflib.get_close_matches(key, candidates, n=1, cutoff=0.6)
    tip = f"; did you mean '{hint[0]}'?" if hint else ""
    if here:
        allowed = f"allowed in {table}: {', '.join(here)}"
    else:
        tables = sorted({p.rsplit(".", 1)[0] for p in paths})
        allowed = f"allowed: a numeric field of {', '.join(tables)}"
    raise ParameterError(f"{where} {key}: unknown parameter{tip} ({allowed})")


@dataclass(frozen=True)
class FitParam:
    """One fitted parameter: path, bounds [lo, hi] and starting value (all in its unit)."""

    path: str
    lo: float
    hi: float
    initial: float  # value of the parameter set
    unit: str

    @property
    def log(self) -> bool:
        """Fitted in log10 space (both bounds > 0)."""
        return self.lo > 0 and self.hi > 0

    @property
    def space(self) -> str:
        return "log10" if self.log else "linear"

    @property
    def start(self) -> float:
        """The initial value clipped into the bounds."""
        return min(max(self.initial, self.lo), self.hi)

    @property
    def clipped(self) -> bool:
        return self.start != self.initial

    @property
    def name(self) -> str:
        """Short display name (``D_p`` for ``plant.D_p``)."""
        return self.path.split(".", 1)[1] if self.path.startswith("plant.") else self.path

    def to_u(self, v):
        """Fitted coordinate of a value (log10 or the value)."""
        return np.log10(v) if self.log else v

    def from_u(self, u):
        """Value of a fitted coordinate."""
        return 10.0 ** u if self.log else u


def _nest(path: str, value) -> dict:
    out = d = {}
    *tables, last = path.split(".")
    for t in tables:
        d = d.setdefault(t, {})
    d[last] = value
    return out


def _merge(a: dict, b: dict) -> dict:
    out = dict(a)
    for k, v in b.items():
        out[k] = _merge(out.get(k, {}), v) if isinstance(v, dict) else v
    return out


def apply_values(cfg: Config, controller, params, values):
    """(Config, gains) with the fitted values set (validated: errors name the field).

    ``controller`` is None for Table 2 (paper gains per controller) or the name of
    the one controller of a measured series.
    """
    plant_ov, gain_ov = {}, {}
    for p, v in zip(params, values):
        if p.path.startswith("controller."):
            gain_ov = _merge(gain_ov, _nest(p.path.split(".", 1)[1], float(v)))
        else:
            plant_ov = _merge(plant_ov, _nest(p.path, float(v)))
    new = cfg.with_overrides(plant_ov) if plant_ov else cfg
    gains = controller_gains(controller, gain_ov or None) if controller else None
    return new, gains


def parse_fit(text: str):
    """``KEY=LO:HI`` -> (key, lo, hi); errors name the option."""
    key, sep, rng = text.partition("=")
    lo_s, sep2, hi_s = rng.partition(":")
    if not sep or not sep2 or not key.strip():
        raise ParameterError(f"--fit {text!r}: expected KEY=LO:HI, e.g. plant.D_p=1e-8:1e-5")
    try:
        lo, hi = float(lo_s), float(hi_s)
    except ValueError:
        raise ParameterError(f"--fit {text!r}: LO and HI must be numbers") from None
    return key.strip(), lo, hi


def fit_params(spec, cfg: Config, controller=None, gains=None, where="--fit") -> tuple:
    """:class:`FitParam` for each (key, lo, hi), the bounds checked against the parameter set.

    Errors: unknown name, the same parameter twice, lo >= hi or non-finite
    bounds, or a bound the parameter's own range rejects (naming it).
    """
    out = []
    for key, lo, hi in spec:
        path = resolve_path(key, cfg, gains, where)
        if any(p.path == path for p in out):
            raise ParameterError(f"{where} {key}: {path} is given twice")
        if not (math.isfinite(lo) and math.isfinite(hi)):
            raise ParameterError(f"{where} {path}: bounds {lo!r}:{hi!r} must be finite numbers")
        if lo >= hi:
            raise ParameterError(f"{where} {path}: the lower bound {lo!r} must be below the upper "
                                 f"bound {hi!r}")
        value, unit = fittable(cfg, gains)[path]
        p = FitParam(path, float(lo), float(hi), value, unit)
        for label, v in (("lower", lo), ("upper", hi)):
            try:
                apply_values(cfg, controller, [p], [v])
            except ParameterError as exc:
                raise ParameterError(f"{where} {path}: the {label} bound is outside the "
                                     f"parameter's range: {exc}") from None
        out.append(p)
    return tuple(out)
