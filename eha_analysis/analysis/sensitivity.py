r"""Compensator-stiffness and depth sensitivity: sweeps of K_x, A_e, V_c0, P_s0 (depth).

For every value of one plant parameter a sweep reports

* **gamma's magnitude**: the coefficients d gamma / d x_c' of both branches
  (eq. 6 with the x_c' factor) at the study position and x_c = 0 [N/m]; the
  static estimate of gamma at the trajectory's peak extension speed v_pk,
  where the compensator supplies Q_c = (A_1 - A_2) v_pk, so
  x_c' = Q_c / (A_e - V_c K_x/(beta_e A_e)) [N/s]; and the peak |gamma(t)|
  of each closed-loop run, evaluated from the run's plant states with the
  model's own gamma and valve state [N/s];
* **the linear model**: hydraulic natural frequency and damping of the full
  plant (rod side tied, held load = the scenario's load amplitude) and of
  the control-oriented model (which does not contain the compensator);
* **closed-loop Table 2 metrics** of each controller (through
  :func:`eha_analysis.simulation.closedloop.simulate`, optionally shortened with
  ``duration``). A diverging run is recorded with its message.

Depth: ``depth`` [m] is accepted as a parameter name and mapped to the
absolute sea pressure P_s0 of TEOS-10 (:func:`depth_to_pressure`, through gsw; Table 1's
4.5 MPa is about 436 m). In
this model every pressure enters as a difference to P_s0 (forces, the
compensator, external leakage), so P_s0 changes nothing in the dynamics up to
round-off; the oil's pressure-dependent bulk modulus and viscosity (``plant.oil_model``,
:mod:`eha_analysis.analysis.depth`) do. The sweep shows this rather than assuming it.

:func:`tornado` varies each parameter from a low to a high value with the
others nominal and normalises the effect: relative change of a metric
(m - m_0)/m_0 at both ends, and the elasticity ln(m_hi/m_lo)/ln(p_hi/p_lo).
"""

from __future__ import annotations

import dataclasses
import math
from contextlib import contextmanager
from dataclasses import dataclass, field

import numpy as np

from eha_analysis.analysis.linear import check_position, linearize
from eha_analysis.core import environment as envmod
from eha_analysis.core import generated, model, variables
from eha_analysis.core.environment import EnvironmentParams
from eha_analysis.core.params import Config, PlantParams
from eha_analysis.core.scenario import reference_array, scenario_vector
from eha_analysis.infra.budget import SweepClock
from eha_analysis.infra.errors import ParameterError, SimulationDiverged
from eha_analysis.infra.parallel import progress_bar, run_tasks
from eha_analysis.simulation.closedloop import simulate as reference_simulate
from eha_analysis.simulation.controllers import paper_gains
from eha_analysis.simulation.run import simulator

P_ATM = 101325.0  # Pa
RHO_SEA = 1025.0  # kg/m^3 (the constant-density estimate TEOS-10 replaced)
G_ACC = 9.80665  # m/s^2
MAX_DEPTH = envmod.MAX_DEPTH  # m
#: The sea of the depth sweeps: TEOS-10 at 30 deg latitude, the default profile.
_SEA = EnvironmentParams()

#: Parameters of the default tornado and their (low, high) ranges: factors of the nominal
#: value for plant fields, metres for depth.
TORNADO_RANGES = {"K_x": (0.5, 2.0), "A_e": (0.5, 2.0), "V_c0": (0.5, 2.0),
                  "depth": (0.0, 6000.0)}


def depth_to_pressure(depth):
    """Absolute sea pressure [Pa] at ``depth`` [m]: TEOS-10 through gsw
    (:func:`eha_analysis.core.environment.sea_pressure`, latitude 30 deg), 2.7 % above
    P_atm + rho g depth (rho = 1025 kg/m^3) at 11,000 m."""
    return float(envmod.sea_pressure(_SEA, float(depth)))


def pressure_to_depth(P):
    """Depth [m] of the absolute sea pressure ``P`` [Pa] (TEOS-10, the inverse of
    :func:`depth_to_pressure`); nan outside the sea pressures of 0-11,000 m."""
    try:
        return envmod.depth_of_pressure(_SEA, P)
    except ParameterError:
        return math.nan


def sweepable() -> tuple:
    """Names accepted by :func:`sensitivity_sweep`: the numeric PlantParams fields and 'depth'."""
    names = [f.name for f in dataclasses.fields(PlantParams)
             if isinstance(f.default, float)]
    return tuple(names) + ("depth",)


def check_param(name, option="--param"):
    """Raise :class:`ParameterError` unless ``name`` is sweepable."""
    allowed = sweepable()
    if name not in allowed:
        import difflib

        hint = difflib.get_close_matches(str(name), allowed, n=1, cutoff=0.5)
        tip = f"; did you mean '{hint[0]}'?" if hint else ""
        raise ParameterError(f"{option} {name!r}: unknown parameter{tip} (allowed: "
                             f"{', '.join(allowed)})")
    return name


def parse_values(text, option="--values"):
    """Comma-separated numbers -> list of float; ParameterError for empty or non-numeric input."""
    if text is None or not str(text).strip():
        raise ParameterError(f"{option} {text!r}: empty; give comma-separated numbers, "
                             f"e.g. 1550,3100,31000")
    out = []
    for part in str(text).split(","):
        part = part.strip()
        try:
            v = float(part)
        except ValueError:
            raise ParameterError(f"{option} {text!r}: {part!r} is not a number (allowed: "
                                 f"comma-separated finite numbers)") from None
        if not math.isfinite(v):
            raise ParameterError(f"{option} {text!r}: {part!r} is not finite")
        out.append(v)
    return out


def apply_value(cfg: Config, param, value) -> Config:
    """Config with plant parameter ``param`` (or 'depth' [m] -> P_s0) set to ``value``.

    Invalid values raise :class:`ParameterError` naming ``--values``, the
    field and its allowed range.
    """
    check_param(param)
    if param == "depth":
        if not 0.0 <= value <= MAX_DEPTH:
            raise ParameterError(f"--values: depth = {value!r} m must be in [0, {MAX_DEPTH:g}] m")
        key, v = "P_s0", depth_to_pressure(value)
    else:
        key, v = param, float(value)
    try:
        return cfg.with_overrides({"plant": {key: v}})
    except ParameterError as exc:
        raise ParameterError(f"--values: {exc}") from None


def peak_reference_speed(cfg: Config) -> float:
    """Largest |x_1d'| of the scenario trajectory [m/s] (sampled at 1 ms)."""

    T = np.arange(0.0, cfg.simulation.duration, 1e-3)
    return float(np.max(np.abs(reference_array(T, scenario_vector(cfg.scenario))[1])))


def gamma_quantities(plant: PlantParams, position, v_peak) -> dict:
    """gamma coefficients [N/m], compensator factor [m^2], static gamma estimate [N/s] at v_peak."""
    fn = generated.compiled()
    p = variables.param_vector(plant)
    c_ext = float(fn.cm_gamma(position, 0.0, 1.0, 1.0, p)[0])
    c_ret = float(fn.cm_gamma(position, 0.0, 1.0, 0.0, p)[0])
    factor = float(model.compensator_factor(0.0, dataclasses.asdict(plant)))  # x_c = 0
    xcd = (plant.A_1 - plant.A_2) * v_peak / factor
    return {"gamma_coef_extend_N_m": c_ext, "gamma_coef_retract_N_m": c_ret,
            "compensator_factor_m2": factor, "xc_dot_peak_m_s": xcd,
            "gamma_peak_estimate_N_s": c_ext * xcd}


def gamma_series(plant: PlantParams, states) -> np.ndarray:
    """gamma(t) [N/s] along plant states (5, n), with the plant's x_c' and valve state."""
    fn = generated.compiled()
    p = variables.param_vector(plant)
    u = np.zeros(4)
    X = np.asarray(states, float)
    out = np.empty(X.shape[1])
    for k in range(X.shape[1]):
        x = X[:, k]
        aux = fn.plant_aux(x, u, p)
        out[k] = fn.cm_gamma(x[0], x[4], aux[1], aux[4], p)[0]
    return out


@dataclass
class SweepResult:
    """One-parameter sweep (see the module docstring for the quantities).

    Attributes
    ----------
    param : str
    values : list of float
        In the parameter's unit ('depth' in m).
    controllers : tuple of str
    duration : float or None [s]
    position : float [m]
    rows : list of dict
        Per value: value, P_s0_Pa, the gamma quantities, wn_full_rad_s,
        zeta_full, wn_control_rad_s, zeta_control, and ``runs``:
        {controller: {e_max_m, e_1_m_s, e_1_mm_s, e_s_m, gamma_max_N_s} or
        {error}}.
    unit : str
    """

    param: str
    values: list
    controllers: tuple
    duration: float | None
    position: float
    rows: list
    unit: str = ""

    def to_dict(self) -> dict:
        """Plain numbers for JSON."""
        return {"param": self.param, "unit": self.unit, "values": self.values,
                "controllers": list(self.controllers), "duration_s": self.duration,
                "position_m": self.position, "rows": self.rows}

    def series(self, key, controller=None):
        """Values of ``key`` per row (from ``runs[controller]`` if given), nan where missing."""
        out = []
        for r in self.rows:
            src = r["runs"].get(controller, {}) if controller else r
            v = src.get(key)
            out.append(np.nan if v is None else float(v))
        return np.array(out)


def _unit(param):
    if param == "depth":
        return "m"
    f = {f.name: f for f in dataclasses.fields(PlantParams)}[param]
    return f.metadata.get("unit", "")


#: The closed-loop rows made so far within :func:`remembered_rows` (None: outside), by
#: their arguments.
_ROWS = None


@contextmanager
def remembered_rows():
    """Within the block, a closed-loop row whose run this process has made already (each
    sweep's nominal value, the tornado's nominal, a value two sweeps share) is a copy of
    that row instead of the same run again: the runs are deterministic."""
    global _ROWS
    before, _ROWS = _ROWS, {}
    try:
        yield
    finally:
        _ROWS = before


def closed_loop_row(cfg: Config, controller, duration=None, simulate=None) -> dict:
    """The closed-loop part of a sweep row: one run's Table 2 metrics and peak |gamma(t)|.

    A diverging run gives ``{"error": message}``. ``simulate`` is the engine's
    module-level function (:func:`eha_analysis.simulation.run.simulator`), so the
    call can be shipped to another process or a Dask worker.
    """

    simulate = simulate or reference_simulate
    key = (cfg, controller, duration, simulate)
    if _ROWS is not None and key in _ROWS:
        return dict(_ROWS[key])
    try:
        res = simulate(cfg, controller, duration=duration)
    except SimulationDiverged as exc:
        row = {"error": str(exc)}
    else:
        m = res.metrics()
        row = {k: m[k] for k in ("e_max_m", "e_1_m_s", "e_1_mm_s", "e_s_m")}
        row["gamma_max_N_s"] = float(np.max(np.abs(gamma_series(cfg.plant, res.states))))
    if _ROWS is not None:
        _ROWS[key] = dict(row)
    return row


def _rows_chunk(jobs):
    return [closed_loop_row(*job) for job in jobs]


def run_closed_loop(jobs, executor=None, bar=None) -> list:
    """:func:`closed_loop_row` for every ``(cfg, controller, duration, simulate)`` job.

    Serially in this process without an ``executor``; else on it
    (:class:`~eha_analysis.infra.parallel.LocalExecutor` processes or a
    :class:`~eha_analysis.infra.parallel.DaskExecutor` cluster), one job per task.
    Results in the order of ``jobs``; ``bar`` (tqdm) advances per finished run.
    """
    jobs = list(jobs)
    out = [None] * len(jobs)
    tasks = {i: ([job],) for i, job in enumerate(jobs)}
    with run_tasks(_rows_chunk, tasks, executor) as results:
        for i, rows in results:
            out[i] = rows[0]
            if bar is not None:
                bar.update(1)
    return out


def sensitivity_at(cfg: Config, values: dict, controllers=("C1-high",), duration=None) -> dict:
    """The sweep quantities with several parameters set (``{"K_x": 6200, "depth": 1000}``).

    Parameters
    ----------
    cfg : Config
        Nominal parameter set.
    values : dict
        ``{name: value}``: names of :func:`sweepable`, values in their units.
    controllers : sequence of str
        Closed-loop runs on the fast engine (Table 2 metrics; default C1-high).
    duration : float, optional
        Shorter runs [s] (default the full scenario).

    Returns
    -------
    dict
        One row of a :class:`SweepResult`: gamma, the linear quantities and ``runs``.

    Examples
    --------
    >>> import eha_analysis as eha
    >>> row = eha.sensitivity_at(eha.load(), {"K_x": 6200.0}, duration=2.0)
    >>> round(row["wn_full_rad_s"]) > 0
    True
    """
    for param, value in values.items():
        cfg = apply_value(cfg, check_param(param, "values"), value)
    return evaluate(cfg, controllers, duration, simulate=fast_simulate())


def fast_simulate():
    """The fast engine's simulate (closed-loop runs of the studies)."""
    return simulator("fast")


def evaluate(cfg: Config, controllers=("C1-high",), duration=None, position=0.15,
             v_peak=None, run=True, simulate=None, runs=None) -> dict:
    """All sweep quantities for one parameter set (one row of a :class:`SweepResult`).

    ``simulate``: the closed-loop engine (default :func:`eha_analysis.simulation.closedloop.simulate`;
    e.g. ``run.simulator("fast")``). ``runs``: the closed-loop rows
    ``{controller: closed_loop_row(...)}`` if already computed (by an executor).
    """

    pp = cfg.plant
    if v_peak is None:
        v_peak = peak_reference_speed(cfg)
    row = {"P_s0_Pa": pp.P_s0, "depth_m": pressure_to_depth(pp.P_s0)}
    row.update(gamma_quantities(pp, position, v_peak))
    force = abs(cfg.scenario.load.amplitude) or 200.0
    full = linearize(pp, position, "extend", "full", force).summary("w", "x1")
    ctl = linearize(pp, position, "extend", "control", 0.0).summary("w", "x1")
    row.update({"wn_full_rad_s": full.natural_frequency_rad_s, "zeta_full": full.damping,
                "wn_control_rad_s": ctl.natural_frequency_rad_s, "zeta_control": ctl.damping,
                "velocity_gain_full_m_rad": full.velocity_gain})
    if runs is None:
        runs = {c: closed_loop_row(cfg, c, duration, simulate) for c in controllers} if run \
            else {}
    row["runs"] = dict(runs)
    return row


def sensitivity_sweep(cfg: Config, param, values, controllers=("C1-high",), duration=None,
                      position=0.15, progress=None, run=True, simulate=None, executor=None,
                      plan=None) -> SweepResult:
    """Sweep one plant parameter (or 'depth' [m]) over ``values``; tqdm bar on stderr.

    Parameters
    ----------
    cfg : Config
        Nominal parameter set.
    param : str
        A name of :func:`sweepable`.
    values : sequence of float
        At least one value, in the parameter's unit.
    controllers : sequence of str
        Closed-loop runs per value (Table 2 metrics).
    duration : float, optional
        Shorter runs [s] (default the full scenario).
    position : float
        Position [m] of the gamma coefficients and the linear model.
    progress : bool, optional
        tqdm bar on stderr: None (default) on a terminal only, True always, False never.
    run : bool
        False skips the closed-loop runs (gamma and linear quantities only).
    simulate : callable, optional
        The engine's simulate function (default python-control's).
    executor : optional
        Runs the closed-loop runs in parallel (:func:`run_closed_loop`); the
        rows are the same as without one.
    plan : callable, optional
        ``plan(seconds per value, values)`` once the second value's gamma and linear
        quantities are done (measured; :func:`eha_analysis.infra.budget.plan_sweep`).

    Examples
    --------
    >>> import eha_analysis as eha
    >>> res = eha.sensitivity_sweep(eha.load(), "K_x", [3100.0, 6200.0], duration=2.0,
    ...                             progress=False, simulate=eha.simulate)
    >>> len(res.rows)
    2
    """

    check_param(param)
    values = [float(v) for v in values]
    if not values:
        raise ParameterError("--values: empty list; give at least one number")
    check_position(position, cfg.plant)
    for c in controllers:
        paper_gains(c)  # validates the name
    cfgs = [apply_value(cfg, param, v) for v in values]  # validate all before running
    v_peak = peak_reference_speed(cfg)
    done = iter(())
    if run:
        jobs = [(c, name, duration, simulate) for c in cfgs for name in controllers]
        bar = progress_bar(total=len(jobs), desc=f"sweep {param}", unit="run",
                           progress=progress)
        done = iter(run_closed_loop(jobs, executor, bar))
        bar.close()
    rows = []
    clock = SweepClock(len(values), plan)
    for v, c in progress_bar(list(zip(values, cfgs)), desc=f"sweep {param}: gamma, linear",
                             unit="value", progress=progress):
        runs = {name: next(done) for name in controllers} if run else {}
        rows.append({"value": v, **evaluate(c, controllers, duration, position, v_peak,
                                            runs=runs)})
        clock.tick()
    return SweepResult(param, values, tuple(controllers), duration, float(position), rows,
                       _unit(param))


@dataclass
class TornadoResult:
    """Normalised one-at-a-time sensitivities.

    Attributes
    ----------
    controller : str
    metric : str
        Key of the closed-loop metric (e.g. e_max_m) or of a row quantity.
    nominal : dict
        The nominal row.
    entries : list of dict
        param, low, high (values in the parameter's unit), metric_low,
        metric_high, metric_nominal, rel_low, rel_high ((m - m0)/m0), elasticity
        (ln(m_hi/m_lo)/ln(p_hi/p_lo), with p = P_s0 for depth), plus the same
        for gamma_peak_estimate_N_s and wn_full_rad_s.
    """

    controller: str
    metric: str
    duration: float | None
    nominal: dict
    entries: list = field(default_factory=list)

    def to_dict(self) -> dict:
        return {"controller": self.controller, "metric": self.metric,
                "duration_s": self.duration, "nominal": self.nominal, "entries": self.entries}


def _metric(row, controller, key):
    if key in row:
        return row[key]
    return row["runs"].get(controller, {}).get(key)


def _elasticity(m_lo, m_hi, p_lo, p_hi):
    try:
        if m_lo is None or m_hi is None or m_lo <= 0 or m_hi <= 0 or p_lo <= 0 or p_hi <= 0:
            return None
        return math.log(m_hi / m_lo) / math.log(p_hi / p_lo)
    except (ValueError, ZeroDivisionError):
        return None


def tornado(cfg: Config, params=None, controller="C1-high", metric="e_max_m", duration=None,
            position=0.15, progress=None, simulate=None, executor=None) -> TornadoResult:
    """One-at-a-time low/high variation of each parameter; relative effects and elasticities.

    Parameters
    ----------
    cfg : Config
        Nominal parameter set.
    params : dict, optional
        ``{name: (low, high)}``, default :data:`TORNADO_RANGES` (factors of the nominal
        value for plant fields, metres for depth).
    controller : str
        The controller run (default C1-high).
    metric : str
        Key of the closed-loop metric (default ``e_max_m``) or of a row quantity whose
        change is reported.
    duration : float, optional
        Shorter runs [s] (default the full scenario).
    position : float
        Position [m] of the gamma coefficients and the linear model (default 0.15).
    progress : bool, optional
        tqdm bar on stderr: None (default) on a terminal only, True always, False never.
    simulate : callable, optional
        The engine's simulate function (as :func:`sensitivity_sweep`).
    executor : optional
        Runs the closed-loop runs in parallel (as :func:`sensitivity_sweep`).

    Returns
    -------
    TornadoResult
        Per parameter: the metric, gamma's peak estimate and omega_h at the nominal,
        low and high values, their relative changes and elasticities.

    Examples
    --------
    >>> import eha_analysis as eha
    >>> tor = eha.tornado(eha.load(), {"K_x": (0.5, 2.0)}, duration=1.5, progress=False,
    ...                  simulate=eha.simulate)
    >>> [e["param"] for e in tor.to_dict()["entries"]]
    ['K_x']
    """
    ranges = dict(TORNADO_RANGES if params is None else params)
    for name in ranges:
        check_param(name)
    jobs = []
    for name, (lo, hi) in ranges.items():
        if name == "depth":
            vals = (float(lo), float(hi))
        else:
            v0 = getattr(cfg.plant, name)
            vals = (v0 * lo, v0 * hi)
        jobs.append((name, vals, [apply_value(cfg, name, v) for v in vals]))
    v_peak = peak_reference_speed(cfg)
    all_cfgs = [cfg] + [c for _, _, cfgs in jobs for c in cfgs]
    bar = progress_bar(total=len(all_cfgs), desc="tornado", unit="run", progress=progress)
    done = iter(run_closed_loop([(c, controller, duration, simulate) for c in all_cfgs],
                                executor, bar))
    bar.close()
    nominal = evaluate(cfg, (controller,), duration, position, v_peak,
                       runs={controller: next(done)})
    keys = (metric, "gamma_peak_estimate_N_s", "wn_full_rad_s")
    entries = []
    for name, vals, cfgs in jobs:
        rows = [evaluate(c, (controller,), duration, position, v_peak,
                         runs={controller: next(done)}) for c in cfgs]
        if name == "depth":
            p_lo, p_hi = depth_to_pressure(vals[0]), depth_to_pressure(vals[1])
        else:
            p_lo, p_hi = vals
        e = {"param": name, "low": vals[0], "high": vals[1], "unit": _unit(name)}
        for key in keys:
            m0, mlo, mhi = (_metric(r, controller, key) for r in (nominal, *rows))
            e[f"{key}_nominal"], e[f"{key}_low"], e[f"{key}_high"] = m0, mlo, mhi
            ok = m0 not in (None, 0) and mlo is not None and mhi is not None
            e[f"{key}_rel_low"] = (mlo - m0) / m0 if ok else None
            e[f"{key}_rel_high"] = (mhi - m0) / m0 if ok else None
            e[f"{key}_elasticity"] = _elasticity(mlo, mhi, p_lo, p_hi)
        entries.append(e)
    return TornadoResult(controller, metric, duration, nominal, entries)


# ----------------------------------------------------------------------------- figures


#: The former names of :func:`sensitivity_sweep` and :func:`sensitivity_at` (the command
#: line and the report use them).
sweep, at = sensitivity_sweep, sensitivity_at
