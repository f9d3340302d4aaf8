"""Calibration settings: the ``[calibrate]`` table of a TOML file and the command
line's options, resolved into a :class:`Settings`; :func:`fit`, the entry point.
"""

from __future__ import annotations

import difflib
from dataclasses import dataclass, field
from pathlib import Path

from eha_analysis.analysis.calibration.paths import fit_params
from eha_analysis.analysis.calibration.problem import Problem
from eha_analysis.analysis.calibration.series import series_target
from eha_analysis.analysis.calibration.solve import (
    Calibration,
    DEFAULT_MAX_EVALS,
    calibrate,
    check_max_evals,
)
from eha_analysis.analysis.calibration.targets import Table2Target, parse_cells
from eha_analysis.core.params import Config
from eha_analysis.infra.errors import ParameterError
from eha_analysis.simulation.controllers import controller_gains


#: Keys of the [calibrate] table.
SETTINGS_KEYS = ("fit", "target", "cells", "weights", "data", "controller", "input", "signals",
                 "sigma", "max_evals", "duration", "note")
TARGETS = ("table2", "data")
#: Command-line option of each setting (where it differs from --<key>).
OPTIONS = {"weights": "--weight", "max_evals": "--max-evals"}


@dataclass(frozen=True)
class Settings:
    """What to fit and to which target: the [calibrate] table overridden by the options.

    ``origin`` maps each setting to the label its errors use (``--cells`` or
    ``[calibrate] cells``).
    """

    fit: tuple = ()  # ((key, lo, hi), ...)
    target: str = "table2"
    cells: tuple | None = None
    weights: dict = field(default_factory=dict)
    data: str | None = None
    controller: str | None = None
    input: str | None = None
    signals: tuple | None = None
    sigma: dict = field(default_factory=dict)
    max_evals: int = DEFAULT_MAX_EVALS
    duration: float | None = None
    note: str | None = None
    origin: dict = field(default_factory=dict)

    def label(self, key) -> str:
        return self.origin.get(key, OPTIONS.get(key, f"--{key}"))

    def to_dict(self) -> dict:
        d = {k: getattr(self, k) for k in SETTINGS_KEYS}
        d["fit"] = {k: [lo, hi] for k, lo, hi in self.fit}
        return d


def _as_list(value, where):
    if isinstance(value, str):
        return tuple(s.strip() for s in value.split(",") if s.strip())
    if isinstance(value, (list, tuple)) and all(isinstance(s, str) for s in value):
        return tuple(s.strip() for s in value)
    raise ParameterError(f"{where} = {value!r}: expected a list of names or a comma-separated "
                         "string")


def _as_table(value, where, what):
    if not isinstance(value, dict):
        raise ParameterError(f"{where} = {value!r}: expected a table {what}")
    for k, v in value.items():
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise ParameterError(f"{where}.{k} = {v!r}: expected a number")
    return {str(k): float(v) for k, v in value.items()}


def _flat_fit(table, prefix=""):
    out = []
    for k, v in table.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            out += _flat_fit(v, key + ".")
        else:
            out.append((key, v))
    return out


def settings_from_table(table) -> tuple:
    """Settings and their error labels from a ``[calibrate]`` table (validated types)."""
    if table is None:
        return {}, {}
    if not isinstance(table, dict):
        raise ParameterError(f"[calibrate] = {table!r}: expected a table")
    out, origin = {}, {}
    for key, v in table.items():
        where = f"[calibrate] {key}"
        if key not in SETTINGS_KEYS:
            hint = difflib.get_close_matches(key, SETTINGS_KEYS, n=1, cutoff=0.5)
            tip = f"; did you mean '{hint[0]}'?" if hint else ""
            raise ParameterError(f"[calibrate] {key}: unknown key{tip} (allowed: "
                                 f"{', '.join(SETTINGS_KEYS)})")
        origin[key] = where
        if key == "fit":
            if not isinstance(v, dict):
                raise ParameterError(f"{where} = {v!r}: expected a table like "
                                     "{D_p = [1e-8, 1e-5]}")
            fit = []
            for name, b in _flat_fit(v):
                if not (isinstance(b, list) and len(b) == 2 and all(
                        isinstance(x, (int, float)) and not isinstance(x, bool) for x in b)):
                    raise ParameterError(f"{where}.{name} = {b!r}: expected [LO, HI] (two "
                                         "numbers in the parameter's unit)")
                fit.append((name, float(b[0]), float(b[1])))
            out[key] = tuple(fit)
        elif key in ("cells", "signals"):
            out[key] = _as_list(v, where)
        elif key in ("weights", "sigma"):
            out[key] = _as_table(v, where, "of numbers, e.g. {\"C4.e_s\" = 0.5}"
                                 if key == "weights" else "of numbers, e.g. {x1 = 1e-6}")
        elif key == "max_evals":
            check_max_evals(v, f"{where} =")
            out[key] = v
        elif key == "duration":
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise ParameterError(f"{where} = {v!r}: expected a number of seconds")
            out[key] = float(v)
        else:
            if not isinstance(v, str):
                raise ParameterError(f"{where} = {v!r}: expected a string")
            out[key] = v
    return out, origin


def resolve_settings(table=None, options=None, base_dir=None) -> Settings:
    """The [calibrate] ``table`` with the command-line ``options`` over it.

    ``options`` holds only what was given on the command line (an option
    replaces the table's key). ``data`` in the table is relative to
    ``base_dir`` (the --params file's directory). ``target`` is ``data`` when a
    series is given (an explicit ``table2`` beside a series from the same
    source is an error).
    """
    tab, origin = settings_from_table(table)
    if "data" in tab and base_dir is not None and not Path(tab["data"]).is_absolute():
        tab["data"] = str(Path(base_dir) / tab["data"])
    options = {k: v for k, v in (options or {}).items() if v is not None}
    for key in options:
        origin[key] = OPTIONS.get(key, f"--{key}")
    merged = {**tab, **options}
    target = options.get("target")
    if target is None:
        target = "data" if "data" in options else tab.get(
            "target", "data" if "data" in tab else "table2")
    if target not in TARGETS:
        raise ParameterError(f"{origin.get('target', '--target')} {target!r}: unknown (allowed: "
                             f"{', '.join(TARGETS)})")
    if target == "table2" and "data" in options:
        raise ParameterError(f"--data {options['data']}: given with --target table2; choose one")
    if target == "data" and not merged.get("data"):
        raise ParameterError("--target data: give the series with --data FILE (CSV or .nc)")
    wrong = (("cells", "weights", "duration") if target == "data" else
             ("controller", "input", "signals", "sigma"))
    for key in wrong:
        if key in options:
            raise ParameterError(f"{origin[key]}: only for --target "
                                 f"{'table2' if target == 'data' else 'data'}, not {target}")
        merged.pop(key, None)
    if target == "table2":
        merged.pop("data", None)
    merged["target"] = target
    check_max_evals(merged.get("max_evals", DEFAULT_MAX_EVALS),
                    origin.get("max_evals", "--max-evals"))
    return Settings(**merged, origin=origin)


def build_problem(s: Settings, cfg: Config) -> Problem:
    """The :class:`Problem` of validated settings on the parameter set ``cfg``."""
    if not s.fit:
        raise ParameterError("nothing to fit: give --fit KEY=LO:HI (e.g. plant.D_p=1e-8:1e-5) "
                             "or a [calibrate] fit table")
    if s.target == "table2":
        cfg.run_duration(s.duration, s.label("duration"))
        target = Table2Target(parse_cells(s.cells, s.weights, s.label("cells"),
                                          s.label("weights")), s.duration)
        params = fit_params(s.fit, cfg, where=s.label("fit"))
        return Problem(cfg, params, target)
    where = {k: s.label(k) for k in ("controller", "input", "signals", "sigma")}
    target = series_target(s.data, cfg, s.controller, s.input, s.signals, s.sigma, where)
    gains = controller_gains(target.controller) if target.controller else None
    params = fit_params(s.fit, cfg, target.controller, gains, where=s.label("fit"))
    return Problem(cfg, params, target, controller=target.controller)


def command_line(s: Settings, params_arg=None) -> str:
    """The ``eha-analysis calibrate`` command that repeats these settings."""
    parts = ["eha-analysis calibrate"]
    if params_arg:
        parts.append(f"--params {params_arg}")
    parts += [f"--fit {k}={lo!r}:{hi!r}" for k, lo, hi in s.fit]
    if s.target == "table2":
        if s.cells is not None:
            parts.append(f"--cells {','.join(s.cells)}")
        parts += [f"--weight {k}={v!r}" for k, v in s.weights.items()]
        if s.duration is not None:
            parts.append(f"--duration {s.duration!r}")
    else:
        parts.append(f"--data {s.data}")
        for key in ("controller", "input"):
            if getattr(s, key):
                parts.append(f"--{key} {getattr(s, key)}")
        if s.signals:
            parts.append(f"--signals {','.join(s.signals)}")
        parts += [f"--sigma {k}={v!r}" for k, v in s.sigma.items()]
    parts.append(f"--max-evals {s.max_evals}")
    return " ".join(parts)


def fit(cfg: Config, parameters: dict, executor=None, progress=False, **options) -> Calibration:
    """Calibrate ``cfg``: fit ``parameters`` (``{"plant.D_p": (1e-8, 1e-5)}``: bounds) to a target.

    Parameters
    ----------
    cfg : Config
        The parameter set to calibrate (the start point of the fit).
    parameters : dict
        ``{"table.field": (low, high)}``: the parameters to fit and their bounds, in the
        parameters' units.
    executor : LocalExecutor or DaskExecutor, optional
        Runs the Jacobian's columns in parallel (default: this process).
    progress : bool, optional
        tqdm bar on stderr, one tick per run (default False; None: on a terminal only).
    **options
        Those of ``eha-analysis calibrate`` (``target``, ``cells``, ``weights``,
        ``data``, ``controller``, ``input``, ``signals``, ``sigma``, ``max_evals``,
        ``duration``); the default target is the paper's Table 2.

    Returns
    -------
    Calibration
        The fitted values (``fitted``), their confidence intervals and the residuals.

    Examples
    --------
    >>> import eha_analysis as eha
    >>> cal = eha.fit(eha.load(), {"plant.D_p": (1e-8, 1e-5)}, cells=["C4.e_max"])
    >>> f"{cal.fitted[0]:.3g}"
    '1.24e-06'
    """
    spec = tuple((k, float(lo), float(hi)) for k, (lo, hi) in parameters.items())
    s = resolve_settings(None, {"fit": spec, **options})
    return calibrate(build_problem(s, cfg), executor=executor, max_evals=s.max_evals,
                     progress=progress, settings=s.to_dict())
