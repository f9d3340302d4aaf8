"""Calibration target: a measured series (CSV), its units checked, compared with the
simulated signals sample by sample.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from eha_analysis.analysis.calibration.targets import _diverged_error
from eha_analysis.core.params import Config
from eha_analysis.infra.errors import ParameterError, SimulationDiverged
from eha_analysis.infra.files import DATA_MAX_BYTES, check_regular_file, read_limited
from eha_analysis.infra.units import SIGNAL_UNITS
from eha_analysis.simulation import engine, user
from eha_analysis.simulation.controllers import ALL_CONTROLLERS
from eha_analysis.simulation.plant import PlantModel, initial_state, sane


#: Signals a measured series may hold (besides ``time`` [s]) and their units.
SERIES_SIGNALS = {n: SIGNAL_UNITS[n] for n in ("x1", "x2", "P1", "P2", "w")}
#: Signals that may drive the plant instead of a controller (``--input``).
INPUTS = ("w",)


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
