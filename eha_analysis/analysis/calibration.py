r"""Calibration: fit unknown parameters to the paper's Table 2 or to a measured series.

Method
------
The unknowns theta (``plant.D_p``, ``scenario.load.amplitude``, ``controller.kP``,
...; :func:`resolve_path`) are fitted by :func:`scipy.optimize.least_squares`
(trust-region reflective, bounds given per parameter) on the fast engine
(:mod:`eha_analysis.simulation.engine`, bitwise the python-control path). A parameter whose
bounds are both > 0 is fitted in log10 space, u = log10(theta), so that a
relative change is one step whatever the magnitude; otherwise linearly, u = theta.
The optimizer's variable scale is the width of the bounds in u.

Targets (the residual vector r, one entry per target value):

Table 2 (:class:`Table2Target`)
    r_i = w_i ln(ours_i / paper_i) for the chosen cells (controller x ||e||_max,
    ||e||_1, ||e||_s; the paper's ||e||_1 read as mm s, :func:`comparison.paper_row`
    gives SI). A log ratio treats a factor 2 too large like a factor 2 too small.
A measured series (:class:`SeriesTarget`)
    r = (sim(t_k) - meas(t_k)) / scale per compared signal and sample: the
    scenario run closed loop with the rig's controller (or, with ``input = "w"``,
    the plant alone driven by the measured pump speed held over each sample),
    the simulated signal interpolated linearly at the measured times. The
    default scale is the RMS of the measured signal about its mean, so signals
    of different units weigh alike; ``sigma`` sets it (e.g. the sensor's noise).

The Jacobian is a forward difference with the step h_j = :data:`FD_STEP` (1e-6)
times the width of the bounds in u (backward at the upper bound): large against
the rounding of a run (deterministic, and smooth in the parameters down to
1e-14 to 1e-12 relative, measured for D_p on C4 and G_v on C1-high, since the
integrator locates valve switches and input jumps instead of stepping over
them) and small against the curvature (a forward difference errs by order h;
at 3e-6 decades those derivatives agree with 10x smaller and larger steps to
1e-6 and 1e-4 relative). Its n columns are n independent runs, evaluated in
parallel on an executor of :mod:`eha_analysis.analysis.montecarlo` (local processes or
Dask; with one parameter there is one column, so more workers do not help).
The fast engine is deterministic, so the columns are bitwise those of a serial
evaluation.

Confidence intervals (approximate, 95 %)
----------------------------------------
From the linearization at the solution: cov(u) = s^2 (J^T J)^-1 with the
residual variance s^2 = SSR/(m - n) (m residuals, n parameters), and
u_j +- t_{0.975, m-n} sqrt(cov_jj), transformed back to theta (so a log-space
interval is asymmetric). This is valid if the model is close to linear over the
interval, the residuals are independent with one variance (after the weights
or scales), and the solution is not on a bound. It is not available when
m <= n (no residual degrees of freedom: s^2 is undefined; an exactly
determined fit says nothing about its uncertainty) or when J^T J is singular
(a parameter does not change the residuals, or a combination of them does not;
the output names it). With several parameters the correlation matrix (from
(J^T J)^-1) shows which are nearly confounded. For a measured series the residuals of
neighbouring samples are correlated when the model is wrong in shape, and the
interval is then too narrow; near the truth the sensor noise is white and it
holds. For Table 2 the "noise" is the model's misfit to the paper, pooled
over the chosen cells, so the interval says how well the cells agree on a
value, not a measurement error.

Outputs: :class:`Calibration` (``to_dict`` is what ``--json`` prints and
``calibration.json`` holds), :func:`format_text`, :func:`write_figure`,
:func:`preset_toml` / :func:`write_preset` (a parameter file that ``--params``
accepts, with a ``[calibration]`` metadata table). Every file is written
atomically (:func:`eha_analysis.infra.files.write_atomic`).
"""

from __future__ import annotations

import dataclasses
import datetime
import difflib
import math
import time as _time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from eha_analysis import __version__
from eha_analysis.analysis.printed import paper_row
from eha_analysis.core.params import Config, load_config
from eha_analysis.infra.errors import ParameterError, SimulationDiverged
from eha_analysis.infra.files import (
    DATA_MAX_BYTES,
    check_regular_file,
    check_writable,
    read_limited,
    toml_dumps,
    write_atomic,
)
from eha_analysis.infra.parallel import progress_bar, run_tasks
from eha_analysis.infra.provenance import git_commit
from eha_analysis.simulation import engine, user
from eha_analysis.simulation.controllers import ALL_CONTROLLERS, CONTROLLERS, controller_gains
from eha_analysis.simulation.plant import PlantModel, initial_state, sane

#: Forward-difference step of the Jacobian, as a fraction of each parameter's bound width
#: in the fitted coordinate (log10 or linear).
FD_STEP = 1e-6
#: Confidence level of the intervals.
CONFIDENCE = 0.95
#: Default limit of model evaluations by the optimizer (each is followed by a Jacobian
#: of n further runs, so at most DEFAULT_MAX_EVALS (n + 1) runs).
DEFAULT_MAX_EVALS = 30
#: Singular values of J below this fraction of the largest count as zero (J^T J singular).
RCOND = 1e-10
#: A fitted value within this fraction of its bounds' width (fitted coordinate) of a bound
#: ended at it: not identified (:meth:`Calibration.at_bounds`).
AT_BOUND = 1e-6

#: Table 2 metric names of --cells and their keys in the metrics (SI units).
METRICS = {"e_max": "e_max_m", "e_1": "e_1_m_s", "e_s": "e_s_m"}
METRIC_UNITS = {"e_max": "m", "e_1": "m s", "e_s": "m"}
#: Signals a measured series may hold (besides ``time`` [s]) and their units.
SERIES_SIGNALS = {"x1": "m", "x2": "m/s", "P1": "Pa", "P2": "Pa", "w": "rad/s"}
#: Signals that may drive the plant instead of a controller (``--input``).
INPUTS = ("w",)
#: Units of the controller gains (the dataclasses of :mod:`eha_analysis.simulation.controllers`).
GAIN_UNITS = {"k1": "1/s", "k2": "1/s", "k3": "1/s", "eps2": "N m/s", "eps3": "N^2/s",
              "observer.alpha1": "-", "observer.alpha2": "-", "observer.eps1": "s",
              "kP": "rad/(s m)", "ki": "rad/(s^2 m)", "kd": "rad/m", "r": "m/s^2", "h0": "s",
              "delta": "m", "omega_o": "rad/s", "omega_c": "rad/s"}
#: Keys of the [calibrate] table.
SETTINGS_KEYS = ("fit", "target", "cells", "weights", "data", "controller", "input", "signals",
                 "sigma", "max_evals", "duration", "note")
TARGETS = ("table2", "data")
#: Command-line option of each setting (where it differs from --<key>).
OPTIONS = {"weights": "--weight", "max_evals": "--max-evals"}


# ============================================================================ parameters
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
    if gains is not None:
        for path, (v, _) in _numeric_fields(gains, "").items():
            out[f"controller.{path}"] = (v, GAIN_UNITS.get(path, "-"))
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


# ============================================================================ targets
@dataclass(frozen=True)
class Cell:
    """One Table 2 cell: controller, metric (e_max, e_1, e_s), the paper's value (SI), weight."""

    controller: str
    metric: str
    paper: float
    weight: float = 1.0

    @property
    def name(self) -> str:
        return f"{self.controller}.{self.metric}"

    @property
    def unit(self) -> str:
        return METRIC_UNITS[self.metric]


ALL_CELLS = tuple(f"{c}.{m}" for c in CONTROLLERS for m in METRICS)


def parse_cells(names, weights=None, where="--cells", wwhere="--weight") -> tuple:
    """:class:`Cell` objects for names ``CONTROLLER.METRIC`` (None: all 15) and weights."""
    names = list(ALL_CELLS if names is None else names)
    if not names:
        raise ParameterError(f"{where}: no cells given (e.g. C4.e_max,C4.e_1)")
    cells = []
    for name in names:
        ctrl, sep, metric = name.strip().rpartition(".")
        if not sep:
            raise ParameterError(f"{where} {name!r}: expected CONTROLLER.METRIC, e.g. C4.e_max")
        if ctrl not in CONTROLLERS:
            hint = difflib.get_close_matches(ctrl, CONTROLLERS, n=1, cutoff=0.5)
            tip = f"; did you mean '{hint[0]}'?" if hint else ""
            raise ParameterError(f"{where} {name}: unknown controller {ctrl!r}{tip} (allowed: "
                                 f"{', '.join(CONTROLLERS)})")
        if metric not in METRICS:
            hint = difflib.get_close_matches(metric, METRICS, n=1, cutoff=0.5)
            tip = f"; did you mean '{hint[0]}'?" if hint else ""
            raise ParameterError(f"{where} {name}: unknown metric {metric!r}{tip} (allowed: "
                                 f"{', '.join(METRICS)})")
        if any(c.name == f"{ctrl}.{metric}" for c in cells):
            raise ParameterError(f"{where} {name}: given twice")
        cells.append(Cell(ctrl, metric, float(paper_row(ctrl)[METRICS[metric]])))
    weights = dict(weights or {})
    for name, w in weights.items():
        if not any(c.name == name for c in cells):
            raise ParameterError(f"{wwhere} {name}={w!r}: not among the fitted cells "
                                 f"({', '.join(c.name for c in cells)})")
        if isinstance(w, bool) or not isinstance(w, (int, float)) or not math.isfinite(w) \
                or w <= 0:
            raise ParameterError(f"{wwhere} {name}={w!r}: a weight must be a finite number > 0")
    return tuple(dataclasses.replace(c, weight=float(weights.get(c.name, 1.0))) for c in cells)


def _diverged_error(params, values, reason) -> ParameterError:
    shown = ", ".join(f"{p.path} = {v:.6g}" for p, v in zip(params, values))
    return ParameterError(f"at {shown}: {reason}; narrow the --fit bounds")


@dataclass(frozen=True)
class Table2Target:
    """The paper's Table 2 cells; residual w ln(ours/paper) per cell.

    Only the controllers of the cells are run (paper gains, ideal sensors), for
    ``duration`` seconds (None: the whole scenario).
    """

    cells: tuple
    duration: float | None = None

    kind = "table2"

    @property
    def controllers(self) -> tuple:
        return tuple(c for c in CONTROLLERS if any(x.controller == c for x in self.cells))

    @property
    def names(self) -> list:
        return [c.name for c in self.cells]

    def describe(self) -> str:
        return (f"Table 2 cells {', '.join(self.names)} (residual = weight ln(ours/paper); "
                f"paper ||e||_1 read as mm s)")

    def evaluate(self, cfg: Config, gains, params, values):
        """(residuals, our value per cell) for one parameter set."""

        got = {}
        for name in self.controllers:
            m = engine.run_metrics(engine.prepare(cfg, name, duration=self.duration))
            if m["status"] != "ok":
                raise _diverged_error(params, values, m["reason"])
            got[name] = m
        ours = np.array([got[c.controller][METRICS[c.metric]] for c in self.cells])
        if np.any(ours <= 0):
            bad = [c.name for c, v in zip(self.cells, ours) if v <= 0]
            raise ParameterError(f"Table 2 cells {', '.join(bad)}: our value is 0, so "
                                 "ln(ours/paper) is undefined (a run too short?)")
        w = np.array([c.weight for c in self.cells])
        paper = np.array([c.paper for c in self.cells])
        return w * np.log(ours / paper), ours

    def rows(self, start_values, fitted_values, r0, r1) -> list:
        """Residual table: target, unit, reference (paper), start, fitted, weight, residual."""
        return [{"target": c.name, "unit": c.unit, "reference": c.paper,
                 "start": float(a), "fitted": float(b), "weight": c.weight,
                 "residual_start": float(x), "residual": float(y)}
                for c, a, b, x, y in zip(self.cells, start_values, fitted_values, r0, r1)]


# ---------------------------------------------------------------------------- series
def _load_table(path: Path) -> dict:
    """{column: float array} of a CSV (header line of names) or netCDF file."""
    suffix = path.suffix.lower()
    if not path.exists():
        raise ParameterError(f"--data {path}: file not found")
    if path.is_dir():
        raise ParameterError(f"--data {path}: is a directory, not a CSV or netCDF file")
    need = "a measured series is a CSV or netCDF file"
    if suffix == ".csv":
        import io

        import pandas as pd

        data = read_limited(path, "--data", DATA_MAX_BYTES, need)
        try:
            df = pd.read_csv(io.BytesIO(data), comment="#", skipinitialspace=True)
        except (ValueError, UnicodeDecodeError, pd.errors.ParserError) as exc:
            text = " ".join(str(exc).split())
            raise ParameterError(f"--data {path}: not a readable CSV file ({text})") from None
        cols = {}
        for name in df.columns:
            col = pd.to_numeric(df[name], errors="coerce")
            bad = col.isna() & df[name].notna()
            if bad.any():
                k = int(np.nonzero(bad.to_numpy())[0][0])
                raise ParameterError(f"--data {path}: column {str(name).strip()!r}, row {k + 1}: "
                                     f"{df[name].iloc[k]!r} is not a number")
            cols[str(name).strip()] = col.to_numpy(dtype=float)
        return cols
    if suffix in (".nc", ".nc4", ".netcdf"):
        import xarray as xr

        check_regular_file(path, "--data", DATA_MAX_BYTES, need)

        try:
            with xr.open_dataset(path, engine="h5netcdf", decode_times=False) as ds:
                cols = {}
                for name in list(ds.coords) + list(ds.data_vars):
                    v = ds[name]
                    if v.ndim != 1:
                        raise ParameterError(f"--data {path}: variable {name!r} has dimensions "
                                             f"{v.dims}; expected one (time)")
                    cols[str(name)] = np.asarray(v.values, dtype=float)
                return cols
        except ParameterError:
            raise
        except Exception as exc:  # noqa: BLE001  h5py/xarray raise many kinds
            text = " ".join(str(exc).split()) or type(exc).__name__
            raise ParameterError(f"--data {path}: not a readable netCDF file ({text})") from None
    raise ParameterError(f"--data {path}: unknown file type {path.suffix!r} (allowed: .csv, .nc)")


def load_series(path) -> tuple:
    """A measured series: (time [s], {signal: values}) from a CSV or netCDF file.

    The file has a ``time`` column [s], strictly increasing, and any of
    :data:`SERIES_SIGNALS` (x1 [m], x2 [m/s], P1, P2 [Pa], w [rad/s]); every value
    finite. Errors name the file and the column.
    """
    path = Path(path)
    cols = _load_table(path)
    if "time" not in cols:
        raise ParameterError(f"--data {path}: no 'time' column [s] (columns: "
                             f"{', '.join(cols) or 'none'})")
    for name in cols:
        if name != "time" and name not in SERIES_SIGNALS:
            raise ParameterError(f"--data {path}: unknown column {name!r} (allowed: time, "
                                 f"{', '.join(f'{k} [{u}]' for k, u in SERIES_SIGNALS.items())})")
    for name, v in cols.items():
        bad = np.nonzero(~np.isfinite(v))[0]
        if len(bad):
            raise ParameterError(f"--data {path}: column {name!r}, row {bad[0] + 1}: "
                                 f"{float(v[bad[0]])!r}; every value must be a finite number")
    t = cols.pop("time")
    if len(t) < 2:
        raise ParameterError(f"--data {path}: {len(t)} rows; a series needs at least 2")
    step = np.diff(t)
    if np.any(step <= 0):
        k = int(np.nonzero(step <= 0)[0][0])
        raise ParameterError(f"--data {path}: time is not strictly increasing at row {k + 2} "
                             f"({float(t[k])!r} s then {float(t[k + 1])!r} s)")
    if t[0] < 0:
        raise ParameterError(f"--data {path}: time starts at {float(t[0])!r} s; the scenario "
                             "starts at 0 s")
    if not cols:
        raise ParameterError(f"--data {path}: no signal columns (allowed: "
                             f"{', '.join(SERIES_SIGNALS)})")
    return t, cols


#: Other units a column of a measured series may have been written in, by quantity:
#: (name, factor to SI). The checks below name the one that puts the values in range.
_UNIT_GUESSES = {"m": (("millimetres", 1e-3), ("centimetres", 1e-2)),
                 "m/s": (("mm/s", 1e-3), ("cm/s", 1e-2)),
                 "Pa": (("bar", 1e5), ("MPa", 1e6), ("kPa", 1e3), ("psi", 6894.757))}
#: Fastest piston a measured series may report [m/s] (far above any EHA: the paper's peak
#: is 0.05 m/s).
MAX_PISTON_SPEED = 10.0


def _in_range(v, lo, hi) -> bool:
    return bool(np.all((v >= lo) & (v <= hi)))


def _likely_unit(v, unit, fits) -> str:
    for name, factor in _UNIT_GUESSES.get(unit, ()):
        if fits(v * factor):
            return (f"; the values look like {name} (x {factor:g} puts them in range): "
                    f"convert the column to {unit}")
    return ""


def check_series_units(path, measured: dict, plant) -> None:
    """Every column of a measured series within the plant's ranges, in SI units; else one
    line naming the column, its range, the plant's and the likely unit.

    x1 [m] inside the stroke (5 % over for the end stops); x2 [m/s] within
    :data:`MAX_PISTON_SPEED`; P1, P2 [Pa] between 0 and the sea pressure plus the relief
    setting (10 % over), their median at least half the sea pressure (the compensator
    holds the low chamber at it: pressures in bar are 1e5 times too small); w [rad/s]
    within the open loop's +-1e5.
    """
    from eha_analysis.simulation.openloop import MAX_SPEED

    st, ps, relief = plant.stroke, plant.P_s0, plant.dP_relief
    rules = {
        "x1": (lambda v: _in_range(v, -0.05 * st, 1.05 * st),
               f"inside the stroke [0, {st:g}] m (plant.stroke)"),
        "x2": (lambda v: _in_range(v, -MAX_PISTON_SPEED, MAX_PISTON_SPEED),
               f"within +-{MAX_PISTON_SPEED:g} m/s"),
        "P1": (lambda v: _in_range(v, 0.0, 1.1 * (ps + relief)) and np.median(v) >= 0.5 * ps,
               f"in [0, {ps + relief:.3g}] Pa (plant.P_s0 + plant.dP_relief) and about the "
               f"sea pressure plant.P_s0 = {ps:.3g} Pa, around which the compensator holds the "
               "chambers"),
        "w": (lambda v: _in_range(v, -MAX_SPEED, MAX_SPEED), f"within +-{MAX_SPEED:g} rad/s"),
    }
    rules["P2"] = rules["P1"]
    for name, v in measured.items():
        fits, allowed = rules[name]
        if not fits(v):
            unit = SERIES_SIGNALS[name]
            raise ParameterError(f"--data {path}: column {name!r} [{unit}] holds {v.min():.4g} "
                                 f"to {v.max():.4g} (median {np.median(v):.4g}): it must be "
                                 f"{allowed}{_likely_unit(v, unit, fits)}")


def _rms_about_mean(v) -> float:
    return float(np.sqrt(np.mean((v - np.mean(v)) ** 2)))


@dataclass(frozen=True)
class SeriesTarget:
    """A measured series: residual (sim - meas)/scale per compared signal and sample.

    ``controller`` runs the scenario closed loop (paper gains with the fitted
    ``controller.*`` values); with ``input = "w"`` the plant alone is driven by
    the measured pump speed held over each sample (``controller`` is None).
    """

    path: str
    time: np.ndarray
    measured: dict  # {signal: values at time}
    signals: tuple  # compared signals
    scale: dict  # {signal: scale in its unit}
    scale_source: dict  # {signal: "sigma" | "RMS about the mean"}
    controller: str | None = None
    input: str | None = None

    kind = "data"

    @property
    def names(self) -> list:
        return [f"{s}[{k}]" for s in self.signals for k in range(len(self.time))]

    def describe(self) -> str:
        how = (f"closed loop with {self.controller}" if self.input is None
               else f"open loop driven by the measured {self.input}")
        return (f"measured series {self.path} ({len(self.time)} samples, "
                f"{self.time[0]:g} to {self.time[-1]:g} s; {how}); signals "
                f"{', '.join(self.signals)}, residual = (sim - meas)/scale")

    def simulated(self, cfg: Config, gains, params, values) -> dict:
        """{signal: simulated values at the measured times} for one parameter set."""
        dt = cfg.simulation.dt
        t_end = min(math.ceil(self.time[-1] / dt - 1e-9) * dt, cfg.simulation.duration)
        if self.input is None:
            try:
                run = engine.simulate(cfg, self.controller, gains=gains, duration=t_end)
            except SimulationDiverged as exc:
                raise _diverged_error(params, values, str(exc)) from None
            T, sig = run.time, run.signals
        else:
            T, sig = open_loop_series(cfg, self.time, self.measured[self.input], t_end)
            if "diverged" in sig:
                raise _diverged_error(params, values, sig["diverged"])
        return {s: np.interp(self.time, T, sig[s]) for s in self.signals}

    def evaluate(self, cfg: Config, gains, params, values):
        sim = self.simulated(cfg, gains, params, values)
        r = np.concatenate([(sim[s] - self.measured[s]) / self.scale[s] for s in self.signals])
        return r, sim

    def rows(self, start_values, fitted_values, r0, r1) -> list:
        """Per signal: scale (reference), RMS of sim - meas at the start and fitted, and the
        RMS of the scaled residual (fitted)."""
        out = []
        for s in self.signals:
            m = self.measured[s]
            a = float(np.sqrt(np.mean((start_values[s] - m) ** 2)))
            b = float(np.sqrt(np.mean((fitted_values[s] - m) ** 2)))
            out.append({"target": f"{s} (RMS of sim - meas, {len(m)} samples)",
                        "signal": s, "unit": SERIES_SIGNALS[s], "reference": self.scale[s],
                        "reference_is": f"scale ({self.scale_source[s]})", "start": a,
                        "fitted": b, "weight": 1.0 / self.scale[s],
                        "residual_start": a / self.scale[s], "residual": b / self.scale[s]})
        return out


def open_loop_series(cfg: Config, time, w_meas, t_end):
    """The plant alone from the scenario's initial state, driven by a measured pump speed.

    The speed at sample k (t_k = k dt) is the last measured value at or before t_k
    (before the first: the first), held over the sample, as the closed loop holds
    its controller output; each sample is the plant's RK4 kernel
    (:meth:`eha_analysis.simulation.plant.PlantModel.step`, as ``openloop.open_loop``'s kernel
    path). Returns (sample times [s], {x1, x2, P1, P2, w}); on divergence the
    dict has ``diverged`` (the reason) instead.
    """

    dt, nsub = cfg.simulation.dt, cfg.simulation.substeps
    n = int(round(t_end / dt))
    T = np.arange(n + 1) * dt
    idx = np.clip(np.searchsorted(time, T + 1e-9 * dt, side="right") - 1, 0, len(time) - 1)
    w = np.asarray(w_meas, float)[idx]
    pm = PlantModel.from_config(cfg)
    X = np.empty((5, n + 1))
    x = np.asarray(initial_state(cfg), float)
    X[:, 0] = x
    for k in range(n):
        x = pm.step(k * dt, x, w[k], dt, nsub)
        if not sane(x):
            try:
                pm.check((k + 1) * dt, x, "open-loop run")
            except SimulationDiverged as exc:
                return T, {"diverged": str(exc)}
            return T, {"diverged": f"open-loop run: state at a sanity limit at t = "
                                   f"{(k + 1) * dt:.4f} s"}
        X[:, k + 1] = x
    return T, {"x1": X[0], "x2": X[1], "P1": X[2], "P2": X[3], "w": w}


def series_target(path, cfg: Config, controller=None, input=None, signals=None, sigma=None,
                  where=None) -> SeriesTarget:
    """Load and check a measured series against the parameter set; the scales per signal.

    ``where`` maps a setting to the label errors use (``--signals`` or
    ``[calibrate] signals``).
    """
    lab = {k: f"--{k}" for k in ("controller", "input", "signals", "sigma")}
    lab.update(where or {})
    time, measured = load_series(path)
    check_series_units(path, measured, cfg.plant)
    if time[-1] > cfg.simulation.duration + 1e-9:
        raise ParameterError(f"--data {path}: the series ends at {time[-1]:g} s, after the "
                             f"scenario (simulation.duration = {cfg.simulation.duration:g} s)")
    if input is not None:
        if input not in INPUTS:
            raise ParameterError(f"{lab['input']} {input!r}: unknown (allowed: "
                                 f"{', '.join(INPUTS)})")
        if input not in measured:
            raise ParameterError(f"{lab['input']} {input}: the series {path} has no {input!r} "
                                 f"column (columns: {', '.join(measured)})")
        if controller is not None:
            raise ParameterError(f"{lab['controller']} {controller}: not used with "
                                 f"{lab['input']} {input} (the measured pump speed drives the "
                                 "plant, open loop)")
        if time[0] >= cfg.simulation.dt:
            raise ParameterError(f"{lab['input']} {input}: the series {path} starts at "
                                 f"{time[0]:g} s; an open-loop replay starts from the "
                                 "scenario's initial state at t = 0, so it must start at 0")
    elif controller is None:
        raise ParameterError(f"--data {path}: give {lab['controller']} C, the controller that "
                             f"ran the rig (allowed: {', '.join(ALL_CONTROLLERS)}), or "
                             f"{lab['input']} w for an open-loop replay")
    elif controller not in ALL_CONTROLLERS and not user.is_spec(controller):
        raise ParameterError(f"{lab['controller']} {controller!r}: unknown (allowed: "
                             f"{', '.join(ALL_CONTROLLERS)})")
    present = [s for s in SERIES_SIGNALS if s in measured and s != input]
    if signals is None:
        signals = present
    signals = [s.strip() for s in signals]
    for s in signals:
        if s not in SERIES_SIGNALS:
            raise ParameterError(f"{lab['signals']} {s!r}: unknown signal (allowed: "
                                 f"{', '.join(SERIES_SIGNALS)})")
        if s == input:
            raise ParameterError(f"{lab['signals']} {s}: drives the plant ({lab['input']} "
                                 f"{input}), so it cannot also be compared")
        if s not in measured:
            raise ParameterError(f"{lab['signals']} {s}: not in the series {path} (columns: "
                                 f"{', '.join(measured)})")
    if not signals:
        raise ParameterError(f"--data {path}: no signal left to compare (columns: "
                             f"{', '.join(measured)}; {input} drives the plant)")
    if len(set(signals)) != len(signals):
        raise ParameterError(f"{lab['signals']} {','.join(signals)}: a signal is given twice")
    sigma = dict(sigma or {})
    scale, source = {}, {}
    for s, v in sigma.items():
        if s not in signals:
            raise ParameterError(f"{lab['sigma']} {s}={v!r}: {s!r} is not a compared signal "
                                 f"({', '.join(signals)})")
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) \
                or v <= 0:
            raise ParameterError(f"{lab['sigma']} {s}={v!r}: must be a finite number > 0 "
                                 f"[{SERIES_SIGNALS[s]}]")
    for s in signals:
        if s in sigma:
            scale[s], source[s] = float(sigma[s]), "sigma"
        else:
            v = _rms_about_mean(measured[s])
            if v == 0:
                raise ParameterError(f"--data {path}: signal {s} is constant, so its RMS about "
                                     f"the mean is 0; give {lab['sigma']} {s}=VALUE "
                                     f"[{SERIES_SIGNALS[s]}]")
            scale[s], source[s] = v, "RMS of the measured signal about its mean"
    return SeriesTarget(str(path), time, measured, tuple(signals), scale, source,
                        controller=controller, input=input)


# ============================================================================ the problem
@dataclass(frozen=True)
class Problem:
    """What is fitted (parameters), to what (target), starting from which parameter set."""

    base: Config
    params: tuple
    target: object  # Table2Target | SeriesTarget
    controller: str | None = None  # the series' controller (gains fitted); None for Table 2

    @property
    def n(self) -> int:
        return len(self.params)

    def bounds_u(self):
        lo = np.array([p.to_u(p.lo) for p in self.params], float)
        hi = np.array([p.to_u(p.hi) for p in self.params], float)
        return lo, hi

    def start_u(self) -> np.ndarray:
        return np.array([p.to_u(p.start) for p in self.params], float)

    def values(self, u) -> list:
        return [float(p.from_u(x)) for p, x in zip(self.params, u)]

    def evaluate(self, u):
        """(residual vector, model values) at fitted coordinates ``u``."""
        values = self.values(u)
        cfg, gains = apply_values(self.base, self.controller, self.params, values)
        return self.target.evaluate(cfg, gains, self.params, values)

    def config(self, u) -> Config:
        """The parameter set at ``u`` (fitted controller gains are not part of it)."""
        return apply_values(self.base, self.controller, self.params, self.values(u))[0]


def residual_task(problem: Problem, u) -> np.ndarray:
    """Worker task: the residual vector at ``u`` (a Jacobian column's run)."""
    return problem.evaluate(np.asarray(u, float))[0]


def fd_steps(problem: Problem, u) -> np.ndarray:
    """Forward-difference steps: FD_STEP x bound width, backward where u + h passes the bound."""
    lo, hi = problem.bounds_u()
    h = FD_STEP * (hi - lo)
    return np.where(u + h > hi, -h, h)


def jacobian(problem: Problem, u, f0, executor=None, tick=None) -> np.ndarray:
    """Forward-difference Jacobian d r / d u (m x n), one column per task on ``executor``.

    Without an executor the columns run in this process, in order. ``tick`` is
    called once per finished column (the progress bar).
    """
    u = np.asarray(u, float)
    h = fd_steps(problem, u)
    tasks = {}
    for j in range(problem.n):
        uj = u.copy()
        uj[j] += h[j]
        tasks[j] = (problem, uj)
    J = np.empty((len(f0), problem.n))
    with run_tasks(residual_task, tasks, executor) as results:
        for j, fj in results:
            J[:, j] = (fj - f0) / h[j]
            if tick is not None:
                tick()
    return J


# ============================================================================ statistics
def confidence(problem: Problem, u, r, J) -> dict:
    """Approximate 95 % intervals, covariance and correlation at the solution.

    Returns ``{"intervals": [per parameter: ci95 (or None), std_u, note],
    "correlation": matrix or None, "s2", "dof", "singular_values", "note"}``
    (see the module docstring for what the interval means and when it is not valid).
    """
    from scipy.stats import t as student_t

    m, n = J.shape
    dof = m - n
    names = [p.path for p in problem.params]
    _, sv, Vt = np.linalg.svd(J, full_matrices=False)
    small = [k for k in range(n) if k >= len(sv) or sv[k] <= RCOND * (sv[0] if len(sv) else 0)]
    note = None
    cov_unit = corr = None
    if small:
        zero = [nm for j, nm in enumerate(names) if not np.any(J[:, j])]
        if m < n:
            note = (f"{m} residual(s) for {n} parameters: J^T J is singular, the targets "
                    "cannot determine all parameters")
        elif zero:
            note = (f"J^T J is singular: {', '.join(zero)} does not change the residuals "
                    "(not identifiable from these targets)")
        else:
            v = Vt[small[-1]]
            combo = " ".join(f"{c:+.2f} {nm}" for c, nm in zip(v, names) if abs(c) >= 0.05)
            note = (f"J^T J is singular (singular values of J below {RCOND:g} x the largest): "
                    f"the combination {combo} (fitted coordinates) does not change the "
                    "residuals, so these parameters are not separately identifiable from "
                    "these targets")
    else:
        cov_unit = (Vt.T / sv ** 2) @ Vt  # (J^T J)^-1
        d = np.sqrt(np.diag(cov_unit))
        corr = cov_unit / np.outer(d, d)
    ssr = float(r @ r)
    s2 = ssr / dof if dof > 0 else None
    if dof <= 0 and note is None:
        note = (f"{m} residual(s) for {n} parameter(s): no residual degrees of freedom, so "
                "s^2 = SSR/(m - n) and the interval are undefined (an exactly determined fit)")
    tq = float(student_t.ppf(0.5 + CONFIDENCE / 2, dof)) if dof > 0 else None
    lo_u, hi_u = problem.bounds_u()
    intervals = []
    for j, p in enumerate(problem.params):
        item = {"ci95": None, "std_u": None, "note": None}
        if cov_unit is not None and s2 is not None:
            sd = math.sqrt(s2 * cov_unit[j, j])
            with np.errstate(over="ignore"):
                a, b = float(p.from_u(u[j] - tq * sd)), float(p.from_u(u[j] + tq * sd))
            if not (math.isfinite(a) and math.isfinite(b)):
                item.update(std_u=sd, note="the interval exceeds the floating-point range "
                                           "(the parameter is not identified)")
                intervals.append(item)
                continue
            item.update(ci95=[a, b], std_u=sd, note=None)
            at = abs(u[j] - lo_u[j]) <= AT_BOUND * (hi_u[j] - lo_u[j]) or \
                abs(u[j] - hi_u[j]) <= AT_BOUND * (hi_u[j] - lo_u[j])
            if at:
                item["note"] = "at a bound: the interval assumes an interior optimum"
        intervals.append(item)
    return {"intervals": intervals, "correlation": corr, "s2": s2, "dof": dof,
            "t_quantile": tq, "singular_values": sv, "note": note}


# ============================================================================ the fit
@dataclass
class Calibration:
    """The result of :func:`calibrate` (``to_dict``: the JSON document)."""

    problem: Problem
    u_start: np.ndarray
    u: np.ndarray
    r_start: np.ndarray
    r: np.ndarray
    values_start: object
    values_fit: object
    J: np.ndarray
    stats: dict
    evaluations: int
    nfev: int
    njev: int
    status: int
    message: str
    wall_s: float
    settings: dict = field(default_factory=dict)

    @property
    def cost_start(self) -> float:
        """0.5 sum r^2 at the start (scipy's cost)."""
        return 0.5 * float(self.r_start @ self.r_start)

    @property
    def cost(self) -> float:
        return 0.5 * float(self.r @ self.r)

    @property
    def fitted(self) -> list:
        return self.problem.values(self.u)

    def parameters(self) -> list:
        out = []
        for j, (p, v) in enumerate(zip(self.problem.params, self.fitted)):
            iv = self.stats["intervals"][j]
            out.append({"name": p.path, "unit": p.unit, "space": p.space,
                        "bounds": [p.lo, p.hi], "initial": p.initial, "start": p.start,
                        "start_clipped": p.clipped, "value": v, "ci95": iv["ci95"],
                        "std_fitted_coordinate": iv["std_u"],
                        "ci95_note": iv["note"] or (None if iv["ci95"] else self.stats["note"])})
        return out

    def residual_rows(self) -> list:
        return self.problem.target.rows(self.values_start, self.values_fit, self.r_start, self.r)

    def at_bounds(self) -> list:
        """The fitted parameters that ended at a bound, ``[(name, "lower" or "upper",
        bound)]``: not identified by the targets (the optimum lies beyond the range, or the
        targets do not fix the parameter; data in the wrong units end there too)."""
        lo, hi = self.problem.bounds_u()
        out = []
        for j, p in enumerate(self.problem.params):
            tol = AT_BOUND * (hi[j] - lo[j])
            if self.u[j] - lo[j] <= tol:
                out.append((p.path, "lower", p.lo))
            elif hi[j] - self.u[j] <= tol:
                out.append((p.path, "upper", p.hi))
        return out

    @property
    def identified(self) -> bool:
        """No fitted parameter ended at a bound (:meth:`at_bounds`)."""
        return not self.at_bounds()

    def not_identified_text(self) -> str:
        """One line on the parameters that ended at a bound ('' if none)."""
        shown = ", ".join(f"{n} = {b:.4g} (its {side} bound)" for n, side, b in self.at_bounds())
        return (f"not identified: {shown}: the fit ended at the bound, so the targets do not "
                "determine the value inside the range (widen it, add targets, or check the "
                "data's units)") if shown else ""

    def verdict(self) -> str:
        if not self.identified:
            return f"{self.not_identified_text()}; cost {self.cost_start:.3g} -> {self.cost:.3g}"
        parts = []
        for p in self.parameters():
            v, iv = format_value(p["value"], p["ci95"])
            iv = f" {iv} (95 %)" if iv else " (95 % interval not available)"
            name = p["name"].split(".", 1)[1] if p["name"].startswith("plant.") else p["name"]
            parts.append(f"{name} = {v} {p['unit']}{iv}")
        return f"fitted {', '.join(parts)}, cost {self.cost_start:.3g} -> {self.cost:.3g}"

    def to_dict(self) -> dict:
        names = [p.path for p in self.problem.params]
        t = self.problem.target
        corr = self.stats["correlation"]
        return {
            "verdict": self.verdict(),
            "identified": self.identified,
            "at_bounds": [{"name": n, "bound": side, "value": b} for n, side, b in
                          self.at_bounds()],
            "target": {"kind": t.kind, "description": t.describe(),
                       **({"cells": [dataclasses.asdict(c) for c in t.cells],
                           "duration_s": t.duration} if t.kind == "table2" else
                          {"file": t.path, "controller": t.controller, "input": t.input,
                           "signals": list(t.signals), "scale": t.scale,
                           "scale_source": t.scale_source, "samples": len(t.time)})},
            "parameters": self.parameters(),
            "residuals": self.residual_rows(),
            "correlation": {"names": names, "matrix": corr,
                            "note": None if corr is not None else self.stats["note"]},
            "cost_start": self.cost_start, "cost": self.cost,
            "cost_definition": "0.5 sum r^2 (scipy.optimize.least_squares)",
            "m": int(len(self.r)), "n": self.problem.n, "dof": self.stats["dof"],
            "s2": self.stats["s2"], "t_quantile": self.stats["t_quantile"],
            "singular_values": self.stats["singular_values"],
            "jacobian": {"columns": names, "rows": t.names if len(self.r) <= 100 else None,
                         "matrix": self.J if len(self.r) <= 100 else None,
                         "column_norms": np.linalg.norm(self.J, axis=0),
                         "fd_step": f"{FD_STEP:g} x bound width in the fitted coordinate"},
            "confidence_method": (
                f"cov = s^2 (J^T J)^-1 in the fitted (log10 or linear) coordinates, "
                f"s^2 = SSR/(m - n); interval u +- t_{{{0.5 + CONFIDENCE / 2:g}, m-n}} sd, "
                "transformed back (log10 intervals are asymmetric); approximate: linearized "
                "at the solution"),
            "evaluations": self.evaluations, "nfev": self.nfev, "njev": self.njev,
            "optimizer_status": self.status, "optimizer_message": self.message,
            "wall_s": self.wall_s,
            "parameter_digest_start": self.problem.config(self.u_start).digest(),
            "parameter_digest": self.problem.config(self.u).digest(),
            "settings": self.settings,
        }


def check_max_evals(n, label="--max-evals"):
    """Raise :class:`ParameterError` unless ``n`` is a whole number >= 1."""
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise ParameterError(f"{label} {n!r}: must be a whole number >= 1")


class _Evaluator:
    """Residuals and Jacobians for least_squares, remembered per point, with a run counter."""

    def __init__(self, problem, executor, bar):
        self.problem, self.executor, self.bar = problem, executor, bar
        self.memo, self.jmemo = {}, {}
        self.evaluations = 0

    def tick(self):
        self.evaluations += 1
        if self.bar is not None:
            self.bar.update(1)

    def point(self, u):
        key = np.asarray(u, float).tobytes()
        if key not in self.memo:
            if len(self.memo) > 8:
                self.memo.pop(next(iter(self.memo)))
            self.memo[key] = self.problem.evaluate(np.asarray(u, float))
            self.tick()
        return self.memo[key]

    def fun(self, u):
        return self.point(u)[0]

    def jac(self, u):
        key = np.asarray(u, float).tobytes()
        if key not in self.jmemo:
            self.jmemo = {key: jacobian(self.problem, u, self.fun(u), self.executor, self.tick)}
        return self.jmemo[key]


def calibrate(problem: Problem, executor=None, max_evals=DEFAULT_MAX_EVALS, progress=None,
              settings=None) -> Calibration:
    """Fit ``problem`` with ``scipy.optimize.least_squares`` (TRF, bounds).

    Parameters
    ----------
    problem : Problem
    executor : optional
        Executor of :mod:`eha_analysis.analysis.montecarlo` for the Jacobian's columns
        (default: this process).
    max_evals : int
        ``max_nfev`` of least_squares: model evaluations by the optimizer, each
        followed by a Jacobian of n runs.
    progress : bool or None
        tqdm bar on stderr, one tick per run (None: on a terminal only).
    settings : dict, optional
        Recorded in the result (what was asked for).
    """
    from scipy.optimize import least_squares


    check_max_evals(max_evals)
    t0 = _time.perf_counter()
    bar = progress_bar(desc="calibrate", unit="run", progress=progress)
    ev = _Evaluator(problem, executor, bar)
    try:
        u0 = problem.start_u()
        r0, v0 = ev.point(u0)
        lo, hi = problem.bounds_u()
        res = least_squares(ev.fun, u0, jac=ev.jac, bounds=(lo, hi), method="trf",
                            x_scale=hi - lo, max_nfev=int(max_evals))
        u = np.asarray(res.x, float)
        r, v = ev.point(u)
        J = ev.jac(u)
    finally:
        bar.close()
    stats = confidence(problem, u, r, J)
    return Calibration(problem, u0, u, r0, r, v0, v, J, stats, ev.evaluations, int(res.nfev),
                       int(res.njev or 0), int(res.status), str(res.message),
                       _time.perf_counter() - t0, dict(settings or {}))


# ============================================================================ settings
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


# ============================================================================ text
def _g(v, digits=4) -> str:
    return "n/a" if v is None else f"{v:.{digits}g}"


def _digits(value, ci, least=3) -> int:
    """Significant digits that tell the value and the interval's ends apart."""
    if not ci:
        return least
    width = min(abs(value - ci[0]), abs(ci[1] - value))
    if width <= 0 or value == 0:
        return least
    return int(min(12, max(least, math.ceil(math.log10(abs(value) / width)) + 2)))


def format_value(value, ci=None, least=3) -> tuple:
    """(value, "[lo, hi]" or None) with as many digits as the interval needs."""
    d = _digits(value, ci, least)
    return f"{value:.{d}g}", (f"[{ci[0]:.{d}g}, {ci[1]:.{d}g}]" if ci else None)


def format_text(cal: Calibration) -> str:
    """The CLI's text: verdict, target, parameters with intervals, residuals, correlation,
    cost, evaluations, wall time."""
    d = cal.to_dict()
    lines = [d["verdict"], f"target: {d['target']['description']}"]
    if cal.problem.target.kind == "data":
        t = cal.problem.target
        lines.append("scales: " + ", ".join(
            f"{s} {t.scale[s]:.4g} {SERIES_SIGNALS[s]} ({t.scale_source[s]})" for s in t.signals))
    lines.append(f"parameters ({len(d['parameters'])}; log10 space where both bounds are > 0, "
                 "else linear):")
    w = max(9, *(len(p["name"]) for p in d["parameters"]))
    lines.append(f"  {'name':<{w}} {'unit':<11} {'space':<6} {'bounds':<21} {'start':>11} "
                 f"{'fitted':>11}  95 % interval")
    for p in d["parameters"]:
        v, iv = format_value(p["value"], p["ci95"], least=5)
        b = f"[{p['bounds'][0]:.3g}, {p['bounds'][1]:.3g}]"
        lines.append(f"  {p['name']:<{w}} {p['unit']:<11} {p['space']:<6} {b:<21} "
                     f"{p['start']:>11.4g} {v:>11}  {iv or 'not available'}")
        if p["start_clipped"]:
            lines.append(f"    start clipped into the bounds: the parameter set has "
                         f"{p['initial']:.4g}")
        if p["ci95_note"] and p["ci95_note"] != cal.stats["note"]:
            lines.append(f"    interval: {p['ci95_note']}")
    if cal.stats["note"]:
        lines.append(f"  95 % intervals not available: {cal.stats['note']}")
    lines.append("residuals:" if cal.problem.target.kind == "table2" else
                 "residuals per signal (reference = the scale; start, fitted = RMS of sim - "
                 "meas; residual = fitted / scale):")
    tw = max(6, *(len(r["target"]) for r in d["residuals"]))
    lines.append(f"  {'target':<{tw}} {'unit':<6} {'reference':>11} {'start':>11} "
                 f"{'fitted':>11} {'weight':>8} {'residual':>10}")
    for r in d["residuals"]:
        lines.append(f"  {r['target']:<{tw}} {r['unit']:<6} {r['reference']:>11.4g} "
                     f"{r['start']:>11.4g} {r['fitted']:>11.4g} {r['weight']:>8.3g} "
                     f"{r['residual']:>+10.4f}")
    c = d["correlation"]
    if c["matrix"] is None and len(c["names"]) > 1:
        lines.append("correlation: not available (J^T J is singular, above)")
    elif c["matrix"] is not None and len(c["names"]) > 1:
        lines.append("correlation of the fitted parameters (fitted coordinates):")
        nw = max(len(n) for n in c["names"]) + 5
        lines.append(f"  {'':<{nw}} " + " ".join(f"{f'[{i + 1}]':>7}"
                                                  for i in range(len(c["names"]))))
        for i, (n, row) in enumerate(zip(c["names"], c["matrix"])):
            lines.append(f"  {f'[{i + 1}] {n}':<{nw}} " + " ".join(f"{v:>+7.3f}" for v in row))
    lines.append(f"cost (0.5 sum r^2): {d['cost_start']:.4g} -> {d['cost']:.4g}; m = {d['m']} "
                 f"residuals, n = {d['n']}, s^2 = {_g(d['s2'])}")
    lines.append(f"{d['evaluations']} runs ({d['nfev']} optimizer evaluations, {d['njev']} "
                 f"Jacobians of {d['n']} column(s)), {d['wall_s']:.1f} s wall; optimizer: "
                 f"{d['optimizer_message']}")
    return "\n".join(lines)


# ============================================================================ files


# ---------------------------------------------------------------------------- TOML
def _git_state() -> dict:
    """The checkout's commit and whether it has uncommitted changes ({} outside git)."""
    g = git_commit()
    return {} if g["commit"] == "unknown" else {"git_commit": g["commit"], "git_dirty": g["dirty"]}


def _diff(a: dict, b: dict) -> dict:
    """Keys of nested dict ``a`` whose values differ from ``b``'s."""
    out = {}
    for k, v in a.items():
        if isinstance(v, dict):
            sub = _diff(v, b.get(k, {}))
            if sub:
                out[k] = sub
        elif b.get(k) != v:
            out[k] = v
    return out


def summary_note(cal: Calibration) -> str:
    """The measured numbers of a fit in one sentence (recorded in the preset's note)."""
    parts = []
    for p in cal.parameters():
        v, iv = format_value(p["value"], p["ci95"], least=4)
        iv = f"95 % interval {iv}" if iv else f"95 % interval not available: {p['ci95_note']}"
        parts.append(f"{p['name']} = {v} {p['unit']} ({iv}; start {p['start']:.4g}, "
                     f"{p['space']} space)")
    if cal.problem.target.kind == "table2":
        res = "ours (start -> fitted, paper) " + ", ".join(
            f"{r['target']} {r['start']:.4g} -> {r['fitted']:.4g} {r['unit']} "
            f"({r['reference']:.4g})" for r in cal.residual_rows())
    else:
        res = "RMS of sim - meas (start -> fitted, scale) " + ", ".join(
            f"{r['signal']} {r['start']:.4g} -> {r['fitted']:.4g} {r['unit']} "
            f"({r['reference']:.4g})" for r in cal.residual_rows())
    corr = cal.stats["correlation"]
    cs = ""
    if corr is not None and cal.problem.n > 1:
        names = [p.path for p in cal.problem.params]
        cs = "; correlations " + ", ".join(
            f"{names[i]}/{names[j]} {corr[i, j]:+.3f}" for i in range(len(names))
            for j in range(i + 1, len(names)))
    return (f"Measured: {'; '.join(parts)}; cost {cal.cost_start:.4g} -> {cal.cost:.4g} "
            f"({cal.evaluations} runs); {res}{cs}.")


def preset_document(cal: Calibration, note=None, command=None) -> tuple:
    """(document dict, comments) of the preset: the parameter tables that differ from the
    paper preset (the fitted values and whatever the starting set changed) and the
    ``[calibration]`` metadata table."""

    fitted_cfg = cal.problem.config(cal.u)
    params = {k: v for k, v in fitted_cfg.to_dict().items() if k != "controller_model"}
    paper = {k: v for k, v in Config().to_dict().items() if k != "controller_model"}
    doc = _diff(params, paper)
    comments = {}
    for p in cal.problem.params:
        if p.path.startswith("controller."):
            continue
        *tables, key = p.path.split(".")
        d = doc
        for t in tables:
            d = d.setdefault(t, {})
        d[key] = float(p.from_u(cal.u[cal.problem.params.index(p)]))
        comments[(tuple(tables), key)] = f"{p.unit}, fitted by eha-analysis calibrate"
    auto = summary_note(cal)
    fitted = {}
    for p in cal.parameters():
        item = {"value": p["value"], "unit": p["unit"], "start": p["initial"],
                "bounds": p["bounds"], "space": p["space"]}
        if p["ci95"] is not None:
            item["ci95"] = p["ci95"]
        else:
            item["ci95_note"] = p["ci95_note"]
        if p["start_clipped"]:
            item["start_clipped_to"] = p["start"]
        if p["name"].startswith("controller."):
            item["applies"] = ("a controller gain: not a parameter of this file; pass it with "
                               f"--gain {p['name'].split('.', 1)[1]}={p['value']!r}")
        fitted[p["name"]] = item
    residuals = {}
    for r in cal.residual_rows():
        key = r.get("signal", r["target"])
        residuals[key] = {"reference": r["reference"], "start": r["start"],
                          "fitted": r["fitted"], "weight": r["weight"],
                          "residual": r["residual"], "unit": r["unit"]}
    t = cal.problem.target
    meta = {"targets": t.describe(), "note": f"{note} {auto}" if note else auto,
            "command": command, "cost_start": cal.cost_start, "cost": cal.cost,
            "evaluations": cal.evaluations, "m": len(cal.r), "n": cal.problem.n,
            "date_utc": datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%dT%H:%M:%SZ"),
            "eha_analysis_version": __version__, **_git_state(),
            "engine": "fast", "parameter_digest": fitted_cfg.digest(),
            "fitted": fitted, "residuals": residuals}
    if t.kind == "table2":
        meta["cells"] = t.names
        meta["duration_s"] = t.duration if t.duration is not None else \
            fitted_cfg.simulation.duration
    doc["calibration"] = meta
    return doc, comments


def check_preset_path(path) -> Path:
    """A ``--preset-out`` path: ends in ``.toml`` and its directory is writable."""
    path = Path(path)
    if path.suffix != ".toml":
        raise ParameterError(f"--preset-out {path}: the preset file must end in .toml")
    return check_writable(path, "--preset-out")


def preset_toml(cal: Calibration, note=None, command=None) -> str:
    """The preset file's text (see :func:`preset_document`)."""
    doc, comments = preset_document(cal, note, command)
    header = ("Parameter set written by `eha-analysis calibrate`; use it with --params FILE.\n"
              "Tables override the paper preset; [calibration] describes the fit and is not "
              "read as parameters.")
    return toml_dumps(doc, comments, header)


def write_preset(path, cal: Calibration, note=None, command=None) -> Path:
    """Write the preset atomically, after checking that the complete file loads with
    ``--params`` as the fitted parameter set."""

    path = check_preset_path(path)
    want = cal.problem.config(cal.u).digest()

    def check(tmp):
        if load_config(tmp)[0].digest() != want:  # pragma: no cover  a writer bug
            raise ParameterError(f"--preset-out {path}: the file does not read back as the "
                                 "fitted parameter set")

    return write_atomic(path, preset_toml(cal, note, command), check)


def fit(cfg: Config, parameters: dict, executor=None, progress=False, **options) -> Calibration:
    """Calibrate ``cfg``: fit ``parameters`` (``{"plant.D_p": (1e-8, 1e-5)}``: bounds) to a target.

    ``options`` are those of ``eha-analysis calibrate`` (``target``, ``cells``,
    ``weights``, ``data``, ``controller``, ``input``, ``signals``, ``sigma``,
    ``max_evals``, ``duration``); the default target is the paper's Table 2.

    Examples
    --------
    >>> import eha_analysis as eha
    >>> cal = eha.calibrate(eha.load(), {"plant.D_p": (1e-8, 1e-5)}, cells=["C4.e_max"])
    >>> f"{cal.fitted[0]:.3g}"
    '1.24e-06'
    """
    spec = tuple((k, float(lo), float(hi)) for k, (lo, hi) in parameters.items())
    s = resolve_settings(None, {"fit": spec, **options})
    return calibrate(build_problem(s, cfg), executor=executor, max_evals=s.max_evals,
                     progress=progress, settings=s.to_dict())
