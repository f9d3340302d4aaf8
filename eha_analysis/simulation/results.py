"""Closed-loop run results: time series, truth, estimates, metadata; netCDF files; tables.

A :class:`RunResult` holds every signal of one run as a named array over the
samples (units in :data:`SIGNALS`), the parameter set, the gains, the sensor
seed and the library versions. It converts to an :class:`xarray.Dataset`
(:meth:`RunResult.to_xarray`) or a :class:`pandas.DataFrame`
(:meth:`RunResult.to_pandas`) and saves to / loads from netCDF-4
(``.nc``, through xarray and h5netcdf; readable by any netCDF tool), with the
metadata as JSON attributes.
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from eha_analysis.core.params import Config, merge_overrides
from eha_analysis.core.variables import STATE_NAMES
from eha_analysis.infra.errors import ParameterError
from eha_analysis.infra.files import check_output, check_regular_file, output_error, write_atomic
from eha_analysis.infra.provenance import library_versions
from eha_analysis.simulation import controllers
from eha_analysis.simulation.truth import lumped_disturbances

#: Signal name -> (unit, meaning). Runs hold the subset their loop produces.
SIGNALS = {
    "x1": ("m", "piston position"), "x2": ("m/s", "piston velocity"),
    "P1": ("Pa", "head-side pressure"), "P2": ("Pa", "rod-side pressure"),
    "xc": ("m", "diaphragm displacement"), "x3": ("N", "load force (P1-Ps)A1-(P2-Ps)A2"),
    "xc_dot": ("m/s", "diaphragm velocity"), "w": ("rad/s", "pump speed (control input)"),
    "y1": ("m", "measured position"), "y2": ("m/s", "measured velocity"),
    "y3": ("N", "load force from the measured pressures"),
    "P1m": ("Pa", "measured P1"), "P2m": ("Pa", "measured P2"),
    "x2h": ("m/s", "ESO estimate of x2"), "x4h": ("N/kg", "ESO estimate of x4"),
    "x3h": ("N", "ESO estimate of x3"), "x5h": ("N/s", "ESO estimate of x5"),
    "x4": ("N/kg", "true lumped disturbance of the load ESO (truth.py)"),
    "x5": ("N/s", "true lumped disturbance of the compensator ESO (truth.py)"),
    "x1d": ("m", "reference position"), "v1d": ("m/s", "reference velocity"),
    "a1d": ("m/s^2", "reference acceleration"), "j1d": ("m/s^3", "reference jerk"),
    "ie": ("m s", "C4 integrator state"),
    "adrc_v1": ("m", "C5 TD position"), "adrc_v2": ("m/s", "C5 TD velocity"),
    "adrc_z1": ("m", "C5 ESO position"), "adrc_z2": ("m/s", "C5 ESO total disturbance"),
}
REFERENCE_NAMES = ("x1d", "v1d", "a1d", "j1d")


#: Largest run file :meth:`RunResult.load` reads [B] (a 30 s run is about 10 MB).
RUN_MAX_BYTES = 10_000_000_000


def gains_to_dict(gains) -> dict:
    """Gains dataclass as ``{"type": class name, field: value, ...}`` (nested observers too)."""
    return {"type": type(gains).__name__, **dataclasses.asdict(gains)}


def gains_from_dict(d: dict):
    """Inverse of :func:`gains_to_dict`."""

    d = dict(d)
    kind = d.pop("type", None)
    cls = getattr(controllers, str(kind), None)
    if not (isinstance(cls, type) and dataclasses.is_dataclass(cls)):
        raise ParameterError(f"gains.type = {kind!r}: not a controller gains class")
    return merge_overrides(cls(), d, "gains")


#: Window of the alternative final-error index e_F [s] (see :func:`tracking_metrics`).
FINAL_WINDOW_S = 2.0


def tracking_metrics(time, z1) -> dict:
    """Section 3.2 metrics of the tracking error z1 [m].

    ``e_max_m``
        ||e||_max = max |z1| [m].
    ``e_1_m_s``, ``e_1_mm_s``
        ||e||_1 = integral of |z1| dt (trapezoidal rule) [m s] and [mm s]. The
        paper's column (0.538 to 125, printed in m s) is too large to be in m s for
        errors of 0.01 mm to 10 mm over 30 s; it is most likely in mm s, so both are
        given.
    ``e_s_m``
        ||e||_s = |z1(t_f)|, the literal "final error" of section 3.2 [m].
    ``e_F_m``
        max |z1| over the last :data:`FINAL_WINDOW_S` seconds [m]: the
        final-error index Yao's group (the authors of the paper's ref. [27])
        usually reports. Less sensitive to where an oscillating error happens
        to be at t_f; reported beside e_s, not instead of it.
    """
    a = np.abs(np.asarray(z1, float))
    t = np.asarray(time, float)
    e1 = float(np.sum(0.5 * (a[1:] + a[:-1]) * np.diff(t)))
    final = a[t >= t[-1] - FINAL_WINDOW_S - 1e-12]
    return {"e_max_m": float(a.max()), "e_1_m_s": e1, "e_1_mm_s": 1e3 * e1,
            "e_s_m": float(a[-1]), "e_F_m": float(final.max())}


def assemble(cfg: Config, controller, gains, sensor, w_max, time, signals, wall_time_s,
             engine) -> "RunResult":
    """A :class:`RunResult` from an engine's recorded signals (both engines use this).

    Adds the true lumped disturbances x4, x5 (:mod:`eha_analysis.simulation.truth`) and the
    metadata (sensor, speed limit, sample time, sub-steps; the library versions are
    added by :meth:`RunResult.attrs`, when the run is saved or shown).
    """

    plant_states = np.array([signals[nm] for nm in STATE_NAMES])
    truth = lumped_disturbances(cfg, time, plant_states, signals["w"])
    signals["x4"], signals["x5"] = truth["x4"], truth["x5"]
    meta = {"sensor": dataclasses.asdict(sensor), "w_max_rad_s": w_max,
            "dt_s": cfg.simulation.dt, "substeps": cfg.simulation.substeps}
    return RunResult(controller, time, signals, cfg, gains, seed=sensor.seed,
                     wall_time_s=wall_time_s, engine=engine, meta=meta)


@dataclass
class RunResult:
    """One closed-loop run. ``signals[name]`` is an (n,) array over ``time`` [s].

    Made by :func:`~eha_analysis.simulation.run.simulate` (or :meth:`load`); its fields:

    Parameters
    ----------
    controller : str
        The controller's label (``C1-high``, a user controller's name, ...).
    time : numpy.ndarray
        Sample times [s], (n,).
    signals : dict
        ``{name: (n,) array}``: plant states and outputs, reference, pump speed,
        measurements, estimates and the true x4/x5, in SI units.
    config : Config
        The parameter set of the run.
    gains : object
        The controller's gains.
    seed : int
        Seed of the sensor noise (default 0).
    wall_time_s : float
        Wall-clock time of the run [s] (nan if not measured).
    engine : str
        ``"python-control"`` (default) or ``"fast"``.
    meta : dict
        Further metadata: sensor, w_max, library versions, ...

    Examples
    --------
    >>> import eha_analysis as eha
    >>> run = eha.simulate(eha.load(), "C4", duration=2.0)
    >>> sorted(run.metrics())
    ['e_1_m_s', 'e_1_mm_s', 'e_F_m', 'e_max_m', 'e_s_m']
    >>> float(run.to_pandas()["x1"].iloc[0])
    0.05
    """

    controller: str
    time: np.ndarray
    signals: dict
    config: Config
    gains: object
    seed: int = 0
    wall_time_s: float = float("nan")
    engine: str = "python-control"
    meta: dict = field(default_factory=dict)  # sensor, w_max, versions, ...

    # --------------------------------------------------------------- views
    @property
    def states(self) -> np.ndarray:
        """Plant states (5, n): x1 [m], x2 [m/s], P1, P2 [Pa], xc [m]."""
        return np.array([self.signals[k] for k in STATE_NAMES])

    @property
    def reference(self) -> np.ndarray:
        """Reference (4, n): x1d [m] and its first three derivatives."""
        return np.array([self.signals[k] for k in REFERENCE_NAMES])

    @property
    def outputs(self) -> dict:
        """All signals by name (alias of ``signals``)."""
        return self.signals

    @property
    def z1(self) -> np.ndarray:
        """Tracking error x1 - x1d [m]."""
        return self.signals["x1"] - self.signals["x1d"]

    def estimation_errors(self) -> dict:
        """ESO errors in the paper's sign (eq. 10): e4 = x4 - x4h [N/kg] and e5 = x5 - x5h
        [N/s], truth minus estimate (empty if the run has no ESOs)."""
        s = self.signals
        if "x4h" not in s:
            return {}
        return {"e4": s["x4"] - s["x4h"], "e5": s["x5"] - s["x5h"]}

    def metrics(self) -> dict:
        """Section 3.2 metrics of z1 (see :func:`tracking_metrics`)."""
        return tracking_metrics(self.time, self.z1)

    def run_class(self):
        """``stable``, ``limit cycle`` or (never for a finished run) ``diverged``, with the
        evidence: :func:`eha_analysis.simulation.classify.classify`."""
        from eha_analysis.simulation.classify import classify

        return classify(self)

    def energy(self, motor=None, pump=None, regeneration=True):
        """Energy per cycle, peak mechanical and electrical power, RMS and peak torque and the
        energy balance of the run: :func:`eha_analysis.simulation.energy.run_energy` (default
        motor: a typical 1 kW servo motor; read its figures as demand only for a ``stable``
        run, :meth:`run_class`).

        Parameters
        ----------
        motor : MotorParams, optional
            Default: a typical 1 kW servo motor.
        pump : PumpParams, optional
            Default: eta_mech = 0.9.
        regeneration : bool
            True (default): generated power returns to the supply; False: a brake
            resistor burns it.

        Returns
        -------
        RunEnergy
        """
        from eha_analysis.simulation.energy import run_energy

        return run_energy(self, motor, pump, regeneration)

    def motor_summary(self, motor=None, pump=None) -> dict:
        """The run's class and, for a ``stable`` run, its motor figures (plain values).

        Parameters
        ----------
        motor : MotorParams, optional
            Default: a typical 1 kW servo motor (:meth:`energy`).
        pump : PumpParams, optional
            Default: eta_mech = 0.9.

        Returns
        -------
        dict
            ``class``, ``class_reasons`` and the motor figures (None for a run that is not
            ``stable``, with a ``note``).

        Examples
        --------
        >>> import eha_analysis as eha
        >>> s = eha.simulate(eha.load(), "C2").motor_summary()
        >>> s["class"], round(s["energy_J"]), round(s["torque_rms_Nm"], 3)
        ('stable', 158, 0.071)
        """
        rc = self.run_class()
        out = {"class": rc.kind, "class_reasons": list(rc.reasons)}
        if rc.stable:
            return {**out, **self.energy(motor, pump).figures()}
        from eha_analysis.simulation.energy import FIGURE_KEYS

        return {**out, **{k: None for k in FIGURE_KEYS},
                "note": "a limit cycle: its motor figures describe the chattering, not the task"}

    # --------------------------------------------------------------- tables
    def attrs(self) -> dict:
        """Metadata as plain JSON-able values."""
        return {"controller": self.controller, "engine": self.engine, "seed": int(self.seed),
                "wall_time_s": float(self.wall_time_s),
                "parameter_digest": self.config.digest(),
                "config": self.config.to_dict(), "gains": gains_to_dict(self.gains),
                "versions": library_versions(), **self.meta}

    def to_xarray(self):
        """:class:`xarray.Dataset` with coordinate ``time`` [s], units in each variable's attrs."""
        import xarray as xr

        data = {k: ("time", np.asarray(v), {"units": SIGNALS.get(k, ("", ""))[0],
                                             "long_name": SIGNALS.get(k, ("", k))[1]})
                for k, v in self.signals.items()}
        ds = xr.Dataset(data, coords={"time": ("time", self.time, {"units": "s"})})
        ds["z1"] = ("time", self.z1, {"units": "m", "long_name": "tracking error x1 - x1d"})
        ds.attrs = {k: json.dumps(v) for k, v in self.attrs().items()}
        return ds

    def to_timeresponse(self):
        """The run as a :class:`control.TimeResponseData` (``.plot()``, ``to_pandas()``, ...).

        ``states``: the plant's (x1, x2, P1, P2, xc), then the ESO estimates and the
        controller's own states the run has (``ie``, ``adrc_*``, ``u_*``); ``inputs``: the
        plant's inputs, the pump speed ``w`` and the scenario's ``F`` [N], ``d1`` [N],
        ``d2`` [N/s] at the samples (:func:`eha_analysis.core.scenario.disturbance_arrays`);
        ``outputs``: every recorded signal (units in :data:`SIGNALS`) and ``z1`` [m].
        The arrays are the run's own values; ``sysname`` is the controller, ``params``
        the run's metadata (:meth:`attrs`, without the versions).
        """
        import control as ct

        from eha_analysis.core.scenario import disturbance_arrays, scenario_vector

        s = self.signals
        extra = [k for k in ("x2h", "x4h", "x3h", "x5h") if k in s]
        extra += [k for k in s if k == "ie" or k.startswith(("adrc_", "u_"))]
        state_labels = list(STATE_NAMES) + extra
        dist = disturbance_arrays(self.time, scenario_vector(self.config.scenario))
        output_labels = list(s) + ["z1"]
        outputs = np.array([np.asarray(s[k], float) for k in s] + [self.z1])
        meta = {k: v for k, v in self.attrs().items() if k != "versions"}
        return ct.TimeResponseData(
            np.asarray(self.time, float), outputs,
            np.array([np.asarray(s[k], float) for k in state_labels]),
            np.vstack([np.asarray(s["w"], float)[None, :], dist]),
            output_labels=output_labels, state_labels=state_labels,
            input_labels=["w", "F", "d1", "d2"], title=f"{self.controller} ({self.engine})",
            sysname=self.controller, params=meta, issiso=False)

    def to_pandas(self):
        """:class:`pandas.DataFrame` indexed by time [s], one column per signal (plus z1)."""
        return self.to_xarray().to_dataframe()

    def save(self, path, dataset=None) -> Path:
        """Write the run to a netCDF-4 file (``.nc``) atomically; returns the path.

        The file is made in memory (h5netcdf into bytes: h5py never touches the disk,
        so a full disk cannot fail inside the HDF5 library) and then written with
        :func:`eha_analysis.infra.files.write_atomic`: beside ``path`` under a temporary
        name, fsynced, then replacing it. A failed write (a full disk, a read-only
        directory) is one :class:`~eha_analysis.infra.files.OutputError` and leaves the
        earlier file as it was, never a torn or empty one.

        Parameters
        ----------
        path : path
            The file to write (``.nc``).
        dataset : xarray.Dataset, optional
            This run's :meth:`to_xarray`, where the caller has made it already.

        Returns
        -------
        pathlib.Path
        """
        path = Path(path)
        if path.suffix != ".nc":
            raise ParameterError(f"--out {path}: the run file must end in .nc (netCDF-4)")
        check_output(path, "file")
        try:
            ds = self.to_xarray() if dataset is None else dataset
            data = ds.to_netcdf(engine="h5netcdf")
        except OSError as exc:  # h5py reports its failures as OSError
            raise output_error(path, exc) from None
        return write_atomic(path, data)

    @classmethod
    def load(cls, path) -> "RunResult":
        """Read a run written by :meth:`save`.

        Parameters
        ----------
        path : path
            A netCDF-4 file written by :meth:`save`.

        Returns
        -------
        RunResult
        """
        import xarray as xr

        path = Path(path)
        if not path.exists():
            raise ParameterError(f"{path}: file not found")
        check_regular_file(path, "run file", RUN_MAX_BYTES, "a run file is netCDF-4 written "
                           "by RunResult.save")
        with xr.open_dataset(path, engine="h5netcdf") as ds:
            attrs = {k: json.loads(v) for k, v in ds.attrs.items()}
            signals = {k: ds[k].values.copy() for k in ds.data_vars if k != "z1"}
            time = ds["time"].values.copy()
        cfg_dict = {k: v for k, v in attrs.pop("config").items() if k != "controller_model"}
        config = Config().with_overrides(cfg_dict)
        gains = gains_from_dict(attrs.pop("gains"))
        attrs.pop("parameter_digest", None)
        return cls(attrs.pop("controller"), time, signals, config, gains,
                   seed=attrs.pop("seed"), wall_time_s=attrs.pop("wall_time_s"),
                   engine=attrs.pop("engine"), meta=attrs)
