"""Monte Carlo: the distributions of the uncertain parameters (the ``[montecarlo]``
table), parsed and checked against the configuration's fields.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

from eha_analysis.core.params import Config
from eha_analysis.infra.errors import ParameterError


#: Short names accepted in the [montecarlo] table.
ALIASES = {
    "beta_e": "plant.beta_e", "B_m": "plant.B_m", "C_i": "plant.C_i", "C_e": "plant.C_e",
    "C_p": "plant.C_p", "P_s0": "plant.P_s0", "load_amplitude": "scenario.load.amplitude",
    "noise_x1": "sensor.noise_x1", "noise_x2": "sensor.noise_x2", "noise_P": "sensor.noise_P",
    "quant_x1": "sensor.quant_x1", "quant_P": "sensor.quant_P",
}

#: Default uncertainty (our choice; the paper gives ranges only for the leakages).
DEFAULT_DISTRIBUTIONS = {
    "plant.beta_e": {"dist": "uniform", "low": 5.6e8, "high": 8.4e8},  # Pa, +-20 %
    "plant.B_m": {"dist": "uniform", "low": 1600.0, "high": 2400.0},  # N s/m, +-20 %
    "plant.C_i": {"dist": "uniform", "low": 0.0, "high": 2.4e-11},  # m^3/(s Pa), paper range
    "plant.C_e": {"dist": "uniform", "low": 0.0, "high": 2.4e-11},
    "plant.C_p": {"dist": "uniform", "low": 0.0, "high": 2.4e-11},
    "plant.P_s0": {"dist": "uniform", "low": 1.0e6, "high": 6.0e6},  # Pa, 100 .. 600 m depth
    "scenario.load.amplitude": {"dist": "uniform", "low": 150.0, "high": 250.0},  # N, +-25 %
    "sensor.noise_x1": {"dist": "uniform", "low": 0.0, "high": 1.0e-6},  # m
    "sensor.noise_x2": {"dist": "uniform", "low": 0.0, "high": 1.0e-4},  # m/s
    "sensor.noise_P": {"dist": "uniform", "low": 0.0, "high": 500.0},  # Pa
}


_DISTS = {"uniform": ("low", "high"), "normal": ("mean", "std"), "loguniform": ("low", "high"),
          "fixed": ("value",)}
_OPTIONAL = {"normal": ("low", "high")}
_SENSOR_FIELDS = ("noise_x1", "noise_x2", "noise_P", "quant_x1", "quant_P")
_OPTIONS = ("defaults", "controller_model")


@dataclass(frozen=True)
class Dist:
    """One uncertain parameter: ``path`` (e.g. ``plant.beta_e``), distribution and arguments."""

    path: str
    kind: str
    args: tuple  # ((name, value), ...) in the order of _DISTS / _OPTIONAL

    @property
    def a(self) -> dict:
        return dict(self.args)

    def sample(self, rng) -> float:
        a = self.a
        if self.kind == "uniform":
            return float(rng.uniform(a["low"], a["high"]))
        if self.kind == "loguniform":
            return float(math.exp(rng.uniform(math.log(a["low"]), math.log(a["high"]))))
        if self.kind == "fixed":
            return float(a["value"])
        lo, hi = a.get("low", -math.inf), a.get("high", math.inf)
        for _ in range(10000):  # truncated normal by redrawing
            v = float(rng.normal(a["mean"], a["std"]))
            if lo <= v <= hi:
                return v
        raise ParameterError(f"montecarlo.{self.path}: normal(mean={a['mean']:g}, "
                             f"std={a['std']:g}) almost never falls in [{lo:g}, {hi:g}]")

    def to_dict(self) -> dict:
        return {"dist": self.kind, **self.a}


def _number(where, key, v):
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise ParameterError(f"{where}: {key} = {v!r}: expected a finite number")
    return float(v)


def parse_dist(path: str, spec) -> Dist:
    """Validate one distribution spec (a table with ``dist``, or a plain number = fixed)."""
    where = f"montecarlo.{path}"
    if isinstance(spec, (int, float)) and not isinstance(spec, bool):
        spec = {"dist": "fixed", "value": spec}
    if not isinstance(spec, dict):
        raise ParameterError(f"{where} = {spec!r}: expected a table like "
                             "{dist = \"uniform\", low = ..., high = ...} or a number")
    kind = spec.get("dist")
    if kind not in _DISTS:
        raise ParameterError(f"{where}: dist = {kind!r}: unknown or missing (allowed: "
                             f"{', '.join(_DISTS)})")
    need, opt = _DISTS[kind], _OPTIONAL.get(kind, ())
    for key in spec:
        if key != "dist" and key not in need + opt:
            raise ParameterError(f"{where}: unknown key {key!r} for dist = {kind!r} (allowed: "
                                 f"{', '.join(need + opt)})")
    for key in need:
        if key not in spec:
            raise ParameterError(f"{where}: dist = {kind!r} needs {', '.join(need)}; "
                                 f"{key!r} is missing")
    args = tuple((k, _number(where, k, spec[k])) for k in need + opt if k in spec)
    a = dict(args)
    if "low" in a and "high" in a and not a["low"] <= a["high"]:
        raise ParameterError(f"{where}: low = {a['low']!r} > high = {a['high']!r}")
    if kind == "normal" and a["std"] < 0:
        raise ParameterError(f"{where}: std = {a['std']!r}: must be >= 0")
    if kind == "loguniform" and a["low"] <= 0:
        raise ParameterError(f"{where}: low = {a['low']!r}: loguniform needs low > 0")
    return Dist(path, kind, args)


def _flatten(table, prefix=""):
    """{path: spec} from a nested [montecarlo] table (a leaf is a number or has ``dist``)."""
    out = {}
    for key, v in table.items():
        path = f"{prefix}{key}"
        if isinstance(v, dict) and "dist" not in v:
            out.update(_flatten(v, path + "."))
        else:
            out[path] = v
    return out


def _check_path(path: str, base: Config):
    parts = path.split(".")
    if parts[0] == "sensor":
        if len(parts) != 2 or parts[1] not in _SENSOR_FIELDS:
            raise ParameterError(f"montecarlo.{path}: unknown sensor field (allowed: "
                                 f"{', '.join('sensor.' + f for f in _SENSOR_FIELDS)})")
        return
    if parts[0] == "simulation":
        raise ParameterError(f"montecarlo.{path}: simulation settings cannot be uncertain")
    if parts[0] == "controller_model":
        raise ParameterError(f"montecarlo.{path}: the controller model follows from [plant] and "
                             "[mismatch] (see controller_model = \"nominal\" | \"scaled\")")
    obj = base
    for k, part in enumerate(parts):
        names = [f.name for f in dataclasses.fields(obj)] if dataclasses.is_dataclass(obj) else []
        if part not in names:
            import difflib

            hint = difflib.get_close_matches(part, names, n=1, cutoff=0.5)
            tip = f"; did you mean '{hint[0]}'?" if hint else ""
            shown = ".".join(parts[:k + 1])
            raise ParameterError(f"montecarlo.{path}: unknown parameter {shown!r}{tip} "
                                 f"(allowed here: {', '.join(names) or 'none'})")
        obj = getattr(obj, part)
    if dataclasses.is_dataclass(obj) or isinstance(obj, (str, bool)):
        raise ParameterError(f"montecarlo.{path}: not a numeric parameter")


def parse_distributions(table: dict | None, base: Config = Config()):
    """Distributions and options from a ``[montecarlo]`` table merged over the defaults.

    Returns
    -------
    dists : tuple of Dist, sorted by path (the order in which runs draw them)
    controller_model : str, ``"nominal"`` or ``"scaled"``
    """
    table = dict(table or {})
    defaults = table.pop("defaults", True)
    if not isinstance(defaults, bool):
        raise ParameterError(f"montecarlo.defaults = {defaults!r}: expected true or false")
    cm = table.pop("controller_model", "nominal")
    if cm not in ("nominal", "scaled"):
        raise ParameterError(f"montecarlo.controller_model = {cm!r}: expected \"nominal\" "
                             "or \"scaled\"")
    specs = dict(DEFAULT_DISTRIBUTIONS) if defaults else {}
    for path, spec in _flatten(table).items():
        specs[ALIASES.get(path, path)] = spec
    dists = []
    for path in sorted(specs):
        _check_path(path, base)
        dists.append(parse_dist(path, specs[path]))
    if cm == "nominal" and any(d.path.startswith("mismatch.") for d in dists):
        raise ParameterError("montecarlo: mismatch.* is uncertain but controller_model = "
                             "\"nominal\" fixes the model copy; set controller_model = \"scaled\"")
    return tuple(dists), cm
