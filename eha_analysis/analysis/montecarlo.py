"""Monte Carlo robustness study: N seeded runs of one controller on uncertain plants.

Each run i draws its uncertain parameters from its own random stream
``numpy.random.default_rng([seed, i])``, so run i is the same whatever the
order, the chunking, the executor or an interruption; the same ``--seed``
gives the same plants (and sensor noise) for every controller, so studies of
different controllers are paired. A run is one fast-engine simulation
(:mod:`eha_analysis.simulation.engine`) of the paper scenario; its Table 2 metrics are
those of :func:`eha_analysis.simulation.results.tracking_metrics`.

Uncertain parameters (defaults: :data:`DEFAULT_DISTRIBUTIONS`) come from a
``[montecarlo]`` table in the ``--params`` TOML file, keyed by parameter path
(or a short alias, :data:`ALIASES`)::

    [montecarlo]
    beta_e = {dist = "uniform", low = 5.6e8, high = 8.4e8}      # Pa
    C_i = {dist = "uniform", low = 0.0, high = 2.4e-11}         # m^3/(s Pa)
    "scenario.load.amplitude" = {dist = "normal", mean = 200.0, std = 20.0}
    noise_P = {dist = "fixed", value = 500.0}                   # Pa
    # defaults = false            # drop the defaults not named here
    # controller_model = "scaled" # see below

Distributions: ``uniform`` (low, high), ``normal`` (mean, std, optional
low/high truncation by redrawing), ``loguniform`` (low > 0, high),
``fixed`` (value). Paths are ``plant.*``, ``mismatch.*``, ``scenario.*.*``
(applied with :meth:`Config.with_overrides`, whose errors name the field) or
``sensor.*`` (noise and quantization of :class:`~eha_analysis.simulation.sensors.SensorParams`).

``controller_model = "nominal"`` (default): the controller's and observers'
model copy keeps the preset's values (0.95 beta_e, 0.95 B_m of the nominal
plant) while the plant varies -- the robustness question. ``"scaled"``:
the model copy follows the sampled plant through ``[mismatch]``, as in
:attr:`Config.controller_model`.

Results are written incrementally into the output directory:

* ``study.json``, the study's identity (:meth:`StudySpec.identity`): controller,
  seed, distributions, sensor settings, gains, duration, the digest of the
  base parameters and the code version (:func:`code_version`: the package
  version, a SHA-256 over the source files of :data:`CODE_SOURCES` -- the ones
  that decide a run's numbers -- and the numpy and numba versions); plus n.
  Its hash, :func:`study_id`, tags every row.
* ``runs.jsonl``, one JSON row per finished run: complete lines appended with
  one ``write`` per task and fsynced, so a kill leaves at most a torn last line.
* ``summary.json`` at the end; ``study.lock`` while a process works on the
  directory (:class:`StudyLock`: a second run or resume is refused with the
  PID holding it; a lock whose process died is taken over).

With ``resume=True`` a study.json that is missing (beside rows), damaged or
different from this study (the error names each differing field with both
values; only n may grow) is refused. Every line of runs.jsonl is checked
(:func:`scan_runs`): a damaged one -- invalid JSON, a non-finite value, a
missing, out-of-range or duplicate index, another study's tag, a torn last
line -- is reported by line number and moved to ``runs.rejected``; the good
rows (also those after it) are kept and only the missing runs are run. Rows
prove themselves: each carries a digest of its content (:func:`row_digest`), and
on resume its parameters and sensor seed must be the draw its index gives
(:meth:`StudySpec.sample`); an edited value (valid JSON or not) or a changed draw
is reported by line and rerun like any damage. The summary is computed from the
rows sorted by run index, so a resumed study equals an uninterrupted one; a run
whose metrics exceed what the plant allows (:func:`physical_bounds`: an error
larger than the stroke) is a finding (``findings``), not a statistic.

Before the runs, one run (kept) measures the time per run and the plan is
printed: runs done and to run, workers, time per run, estimated total, disk and
memory (:class:`Plan`). A study whose estimate exceeds the machine (more than
:data:`MAX_STUDY_HOURS`, the free disk or the available memory) is refused with
the estimate unless ``allow_large=True`` (``--yes-large``).

Confidence intervals (95 %): for quantiles (median, 95th percentile)
distribution-free intervals from order statistics (exact binomial coverage
>= 95 %); for the mean a percentile bootstrap (2000 resamples, seeded by the
study seed, hence reproducible).

Executors: :class:`LocalExecutor` (local processes, the default) and
:class:`DaskExecutor` (a ``dask.distributed`` scheduler address); both map a
function over tasks and yield ``(key, result)`` as tasks finish.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
import math
import os
import pickle
import shutil
import socket
import sys
import tempfile
import time as _time
import uuid
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from eha_analysis import __version__
from eha_analysis.core.params import Config
from eha_analysis.core.validate import check_config
from eha_analysis.infra.budget import available_memory, fmt_bytes, fmt_seconds
from eha_analysis.infra.errors import ParameterError
from eha_analysis.infra.files import check_regular_file, read_limited, write_json
from eha_analysis.infra.parallel import LocalExecutor, progress_bar, run_tasks
from eha_analysis.infra.provenance import version
from eha_analysis.simulation import engine, user
from eha_analysis.simulation.controllers import ALL_CONTROLLERS, check_gains, paper_gains
from eha_analysis.simulation.results import gains_to_dict
from eha_analysis.simulation.sensors import SensorParams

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

#: Table 2 metrics summarised by the study (tracking_metrics keys).
METRICS = ("e_max_m", "e_1_m_s", "e_s_m")
METRIC_LABELS = {"e_max_m": "||e||_max [m]", "e_1_m_s": "||e||_1 [m s]", "e_s_m": "||e||_s [m]"}

_DISTS = {"uniform": ("low", "high"), "normal": ("mean", "std"), "loguniform": ("low", "high"),
          "fixed": ("value",)}
_OPTIONAL = {"normal": ("low", "high")}
_SENSOR_FIELDS = ("noise_x1", "noise_x2", "noise_P", "quant_x1", "quant_P")
_OPTIONS = ("defaults", "controller_model")
BOOTSTRAP_RESAMPLES = 2000
CONFIDENCE = 0.95


# ----------------------------------------------------------------------------- distributions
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


# ----------------------------------------------------------------------------- the study
@dataclass(frozen=True)
class StudySpec:
    """What a study runs: controller, N, seed, base parameters, gains, distributions.

    ``dists`` is empty by default (every run the nominal plant);
    :meth:`with_distributions` fills it from a ``[montecarlo]`` table or the
    defaults (:data:`DEFAULT_DISTRIBUTIONS`).

    Examples
    --------
    >>> import eha_analysis as eha
    >>> spec = eha.MonteCarloStudy.with_distributions("C4", n=4, seed=1)
    >>> cfg, sensor, params, seed = spec.build(0)
    >>> sorted(params)[:2]
    ['plant.B_m', 'plant.C_e']
    """

    controller: str
    n: int
    seed: int = 0
    base: Config = field(default_factory=Config)
    gains: object = None
    dists: tuple = ()
    controller_model: str = "nominal"
    sensor: SensorParams = SensorParams()
    duration: float | None = None

    def __post_init__(self):
        if self.controller not in ALL_CONTROLLERS and not user.is_spec(self.controller):
            raise ParameterError(f"--controller {self.controller!r}: unknown (allowed: "
                                 f"{', '.join(ALL_CONTROLLERS)})")
        if isinstance(self.n, bool) or not isinstance(self.n, (int, np.integer)) or self.n <= 0:
            raise ParameterError(f"--n {self.n!r}: the number of runs must be a whole number >= 1")
        if isinstance(self.seed, bool) or not isinstance(self.seed, (int, np.integer)) \
                or self.seed < 0:
            raise ParameterError(f"--seed {self.seed!r}: must be a whole number >= 0")
        check_config(self.base, "base")
        self.base.run_duration(self.duration, "--duration")
        if self.gains is None:
            object.__setattr__(self, "gains", paper_gains(self.controller))
        check_gains(self.controller, self.gains)

    @classmethod
    def with_distributions(cls, controller, n, seed=0, base=None, table=None, **kw):
        """A study whose uncertain parameters come from ``table`` (a ``[montecarlo]``
        table; None: the defaults), validated against ``base`` (default: the paper preset)."""
        base = Config() if base is None else base
        dists, cm = parse_distributions(table, base)
        return cls(controller=controller, n=n, seed=seed, base=base, dists=dists,
                   controller_model=cm, **kw)

    def definition(self) -> dict:
        """JSON-able definition (without n): what must match for ``--resume``."""

        return {"controller": self.controller, "seed": int(self.seed),
                "duration_s": self.duration, "controller_model": self.controller_model,
                "distributions": {d.path: d.to_dict() for d in self.dists},
                "sensor": dataclasses.asdict(self.sensor), "gains": gains_to_dict(self.gains),
                "parameter_digest": self.base.digest()}

    def identity(self) -> dict:
        """What study.json records and ``--resume`` compares: :meth:`definition` (plain
        JSON) plus the study file format and :func:`code_version`. Without n (a study
        may grow); :func:`study_id` of it tags every row."""
        return {"format": STUDY_FORMAT, **json.loads(json.dumps(self.definition())),
                "code": code_version()}

    # -------------------------------------------------------------- one run
    def sample(self, i: int):
        """Parameters ``{path: value}`` and the sensor seed of run ``i`` (deterministic)."""
        rng = np.random.default_rng([int(self.seed), int(i)])
        params = {d.path: d.sample(rng) for d in self.dists}
        return params, int(rng.integers(0, 2 ** 31 - 1))

    def build(self, i: int):
        """(Config, SensorParams, params, sensor seed) of run ``i``; errors name run and field."""
        params, sseed = self.sample(i)
        nested, sensor = {}, dataclasses.asdict(self.sensor)
        for path, v in params.items():
            parts = path.split(".")
            if parts[0] == "sensor":
                sensor[parts[1]] = v
                continue
            d = nested
            for part in parts[:-1]:
                d = d.setdefault(part, {})
            d[parts[-1]] = v
        sensor["seed"] = sseed
        try:
            cfg = self.base.with_overrides(nested)
            if self.controller_model == "nominal":
                cfg = _hold_model(cfg, self.base)
            sens = SensorParams(**sensor)
        except ParameterError as exc:
            raise ParameterError(f"montecarlo run {i}: {exc}") from None
        return cfg, sens, params, sseed

    def run(self, i: int) -> dict:
        """Run ``i``: one row (index, parameters, sensor seed, status, metrics)."""

        cfg, sensor, params, sseed = self.build(i)
        case = engine.prepare(cfg, self.controller, self.gains, sensor, None, self.duration)
        res = engine.run_metrics(case)
        res.pop("wall_s", None)
        row = {"i": int(i), "params": params, "sensor_seed": sseed, **res}
        if row["status"] != "ok":
            row.update({k: None for k in METRICS})
        return row


def _hold_model(cfg: Config, base: Config) -> Config:
    """Mismatch factors that keep the controller model's beta_e and B_m at the base values."""
    nom, pp = base.controller_model, cfg.plant
    for name in ("beta_e", "B_m"):
        if getattr(pp, name) == 0 and getattr(nom, name) != 0:
            raise ParameterError(f"plant.{name} = 0: cannot hold the controller model at its "
                                 f"nominal value; use controller_model = \"scaled\"")
    f_beta = nom.beta_e / pp.beta_e
    f_B = nom.B_m / pp.B_m if pp.B_m != 0 else 1.0
    return cfg.with_overrides({"mismatch": {"beta_e_factor": f_beta, "B_m_factor": f_B}})


def _run_chunk(spec: StudySpec, indices) -> list:
    """Worker task: rows of the given run indices."""
    return [spec.run(i) for i in indices]


# ----------------------------------------------------------------------------- files
STUDY_FILE, RUNS_FILE, SUMMARY_FILE = "study.json", "runs.jsonl", "summary.json"
LOCK_FILE, REJECTED_FILE = "study.lock", "runs.rejected"
#: Version of the study.json layout (part of a study's identity); 3: rows carry a digest.
STUDY_FORMAT = 3

#: Source files (relative to the package) whose bytes make up a study's code version:
#: the ones that decide a run's numbers. With the package version and numpy/numba versions.
CODE_SOURCES = ("core/*.py", "simulation/*.py", "infra/jit.py", "infra/codegen.py",
                "infra/gencache.py", "infra/units.py", "analysis/montecarlo.py")

#: Estimated wall time above which a study needs ``allow_large`` (``--yes-large``).
MAX_STUDY_HOURS = 24.0
#: Parameter sets checked before any run when at most this many runs are to go
#: (about 0.2 ms each); larger studies check each set as it runs.
VALIDATE_UPFRONT_MAX = 5000
#: Tasks per study at most (bigger chunks beyond), bounding the executor's queue.
MAX_TASKS = 20000
#: An empty or unreadable lock file older than this [s] is stale (its writer died at once).
STALE_EMPTY_LOCK_S = 60.0
#: Warning lines about damaged rows printed one by one (the rest in the summary line).
MAX_DAMAGE_LINES = 20
#: Largest study.json or lock file read [B].
STUDY_MAX_BYTES = 10_000_000
#: Largest row of runs.jsonl a study may hold [B] (a row of the defaults is about 700 B).
ROW_MAX_BYTES = 64_000
_RUNS_NEED = f"{RUNS_FILE} holds one JSON row per run"


def runs_limit(n) -> int:
    """Largest runs.jsonl read for a study of ``n`` runs [B] (None: any study, 10 GB)."""
    return 10_000_000_000 if n is None else max(STUDY_MAX_BYTES, int(n) * ROW_MAX_BYTES)


def _stderr(line: str):
    print(line, file=sys.stderr, flush=True)


@functools.lru_cache(maxsize=None)
def code_version() -> dict:
    """The code a study's rows come from: package version, a SHA-256 over the bytes of
    :data:`CODE_SOURCES` (path order; first 16 hex digits) and the numpy and numba versions.
    A study is resumed only by the same code (``--resume`` compares it)."""
    root = Path(__file__).resolve().parents[1]
    h = hashlib.sha256()
    for p in sorted({p for pat in CODE_SOURCES for p in root.glob(pat)}):
        h.update(p.relative_to(root).as_posix().encode() + b"\0" + p.read_bytes() + b"\0")
    return {"eha_analysis": __version__, "source_sha256": h.hexdigest()[:16],
            "numpy": np.__version__, "numba": version("numba")}


def study_id(identity: dict) -> str:
    """Short hash of a study's identity (without n): the tag of each of its rows."""
    text = json.dumps(identity, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


# ----------------------------------------------------------------------------- the lock
def _proc_start(pid: int):
    """Start time of process ``pid`` (clock ticks since boot; Linux), else None."""
    try:
        data = Path(f"/proc/{pid}/stat").read_bytes()
        return int(data.rsplit(b")", 1)[1].split()[19])
    except (OSError, ValueError, IndexError):
        return None


def _pid_alive(pid) -> bool:
    if isinstance(pid, bool) or not isinstance(pid, int) or pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:  # e.g. PermissionError: it exists, owned by another user
        return True
    return True


class StudyLock:
    """``DIR/study.lock``: one process at a time runs or resumes the study in ``DIR``.

    Created with ``O_CREAT | O_EXCL`` and holding the PID, host, process start time and a
    random token; removed on exit (also after an error or Ctrl-C). A lock whose PID is
    not running on this host (or is now another process, by its start time) is stale and
    taken over with a warning; a live one, or one from another host, makes :meth:`acquire`
    raise a one-line :class:`ParameterError` naming the lock file and the PID. Creates
    ``DIR``; a directory it created is removed again if it is empty at release (a
    refused study leaves nothing behind).
    """

    def __init__(self, out, log=None):
        self.dir = Path(out)
        self.path = self.dir / LOCK_FILE
        self.log = log or _stderr
        self.held = False
        self.created_dir = False
        self._token = None

    def __enter__(self):
        return self.acquire()

    def __exit__(self, *exc):
        self.release()

    def acquire(self):
        if self.held:
            return self
        try:
            self.created_dir = not self.dir.exists()
            self.dir.mkdir(parents=True, exist_ok=True)
        except FileExistsError:
            raise ParameterError(f"--out {self.dir}: exists and is not a directory") from None
        except OSError as exc:
            raise ParameterError(f"--out {self.dir}: cannot create the directory "
                                 f"({exc.strerror or exc})") from None
        me = {"pid": os.getpid(), "host": socket.gethostname(), "start": _proc_start(os.getpid()),
              "since": _time.strftime("%Y-%m-%dT%H:%M:%S%z"), "token": uuid.uuid4().hex}
        for _ in range(5):
            try:
                fd = os.open(self.path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
            except FileExistsError:
                holder = self._holder()
                why = self._stale(holder)
                if why is None:
                    raise ParameterError(self._held_message(holder)) from None
                self._take_over(holder, why)
                continue
            except OSError as exc:
                raise ParameterError(f"{self.path}: cannot create the lock file "
                                     f"({exc.strerror or exc})") from None
            try:
                os.write(fd, (json.dumps(me) + "\n").encode())
                os.fsync(fd)
            except OSError as exc:  # e.g. a full disk: no empty lock left to refuse reruns
                os.close(fd)
                self.path.unlink(missing_ok=True)
                raise ParameterError(f"{self.path}: cannot write the lock file "
                                     f"({exc.strerror or exc}); nothing was run") from None
            os.close(fd)
            self.held, self._token = True, me["token"]
            return self
        raise ParameterError(f"{self.path}: could not take the lock (other processes keep "
                             "taking it)")

    def _holder(self):
        """(content dict or None, age in s) of the existing lock file; None if it is gone."""
        try:
            age = _time.time() - self.path.stat().st_mtime
        except FileNotFoundError:
            return None
        try:  # refuses a FIFO or device in its place (reading it would block)
            info = json.loads(read_limited(self.path, "lock file", STUDY_MAX_BYTES,
                                           f"remove it if no process uses {self.dir}"))
        except ParameterError:
            if not os.path.lexists(self.path):
                return None
            if not self.path.is_file():
                raise
            return {}, age
        except ValueError:
            return {}, age
        return (info if isinstance(info, dict) else {}), age

    def _stale(self, holder):
        """Why the lock is stale, or None if it is (or may be) held."""
        if holder is None:
            return "it is gone"
        info, age = holder
        pid = info.get("pid")
        if not info or not isinstance(pid, int):
            return (f"it is empty or unreadable and {age:.0f} s old"
                    if age > STALE_EMPTY_LOCK_S else None)
        if info.get("host") != socket.gethostname():
            return None  # cannot look at another host's processes
        if not _pid_alive(pid):
            return f"PID {pid} is not running"
        start = _proc_start(pid)
        if info.get("start") is not None and start is not None and start != info["start"]:
            return f"PID {pid} is now another process"
        return None

    def _held_message(self, holder):
        info = holder[0] if holder else {}
        if not info or not isinstance(info.get("pid"), int):
            return (f"{self.path}: the lock file is empty or unreadable (being written by another "
                    f"process?); if no other process uses {self.dir}, remove it")
        where = ("" if info.get("host") == socket.gethostname() else
                 " (another host: cannot check whether it still runs)")
        return (f"{self.path}: the study is in use by PID {info['pid']} on host "
                f"{info.get('host')}{where} since {info.get('since', '?')}; wait for it to "
                "finish, or remove the lock file if that process is gone")

    def _take_over(self, holder, why):
        if holder is None:
            return
        aside = self.path.with_name(f"{LOCK_FILE}.stale-{os.getpid()}")
        try:
            os.replace(self.path, aside)
        except FileNotFoundError:
            return  # another process removed it first
        try:
            moved = json.loads(aside.read_text())
        except (OSError, ValueError):
            moved = {}
        if holder[0] and moved.get("token") != holder[0].get("token"):
            try:  # a fresh lock taken meanwhile by another process: put it back
                os.link(aside, self.path)
            except OSError:
                pass
        else:
            self.log(f"warning: {self.path}: taking over a stale lock ({why})")
        aside.unlink(missing_ok=True)

    def release(self):
        if not self.held:
            return
        self.held = False
        try:
            info = json.loads(self.path.read_text())
        except (OSError, ValueError):
            info = None
        if isinstance(info, dict) and info.get("token") == self._token:
            self.path.unlink(missing_ok=True)
        if self.created_dir:
            try:
                self.dir.rmdir()  # only if empty
            except OSError:
                pass


# ----------------------------------------------------------------------------- study.json
def _read_study(path: Path) -> dict:
    """study.json, checked; a damaged file raises a one-line ParameterError."""
    fix = (f"restore it, or remove {path.parent} (or its {RUNS_FILE}) to start the study "
           "again")
    try:
        text = read_limited(path, "study file", STUDY_MAX_BYTES, fix).decode()
    except UnicodeDecodeError:
        raise ParameterError(f"{path}: not UTF-8 text (damaged); {fix}") from None
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as exc:
        what = "empty" if not text.strip() else (f"invalid JSON ({exc.msg} at line {exc.lineno} "
                                                  f"column {exc.colno})")
        raise ParameterError(f"{path}: {what}: truncated or damaged; {fix}") from None
    if not isinstance(doc, dict):
        raise ParameterError(f"{path}: not a JSON object (damaged); {fix}")
    if "identity" not in doc and "definition" in doc:
        raise ParameterError(f"{path}: written by an older eha-analysis (no study identity or "
                             "code version), so its rows cannot be checked; remove "
                             f"{path.parent} or choose another --out")
    for key, typ in (("identity", dict), ("study_id", str), ("n", int)):
        if not isinstance(doc.get(key), typ) or isinstance(doc.get(key), bool):
            got = "missing" if key not in doc else f"{doc[key]!r}"
            raise ParameterError(f"{path}: field {key!r} is {got} (damaged); {fix}")
    if doc["n"] < 1:
        raise ParameterError(f"{path}: field 'n' is {doc['n']!r} (damaged); {fix}")
    if study_id(doc["identity"]) != doc["study_id"]:
        raise ParameterError(f"{path}: its study_id {doc['study_id']} does not match its "
                             "identity (the file was edited or damaged); " + fix)
    return doc


_MISSING = object()


def _differences(old, new, prefix=""):
    """[(dotted path, old, new)] where two JSON values differ."""
    if isinstance(old, dict) and isinstance(new, dict):
        out = []
        for k in list(old) + [k for k in new if k not in old]:
            out += _differences(old.get(k, _MISSING), new.get(k, _MISSING), f"{prefix}{k}.")
        return out
    return [] if old == new else [(prefix.rstrip("."), old, new)]


def _shown(v, width=60):
    text = "missing" if v is _MISSING else json.dumps(v)
    return text if len(text) <= width else text[:width - 3] + "..."


def _check_identity(doc, identity, n, study_path):
    diff = _differences(doc["identity"], identity)
    if diff:
        shown = "; ".join(f"{p} (study.json: {_shown(a)}, this run: {_shown(b)})"
                          for p, a, b in diff[:4])
        more = f"; and {len(diff) - 4} more" if len(diff) > 4 else ""
        raise ParameterError(f"--resume: {study_path.parent} holds a different study: {shown}"
                             f"{more}; resume it with its own settings or use another --out")
    if n < doc["n"]:
        raise ParameterError(f"--resume: --n {n} is smaller than the study's n = {doc['n']} "
                             f"({study_path}); a study can grow, not shrink (n: study.json: "
                             f"{doc['n']}, this run: {n})")


# ----------------------------------------------------------------------------- runs.jsonl
class _NonFinite(ValueError):
    pass


def _reject_constant(name):
    raise _NonFinite(name)


def _finite(v) -> bool:
    return (isinstance(v, (int, float)) and not isinstance(v, bool)
            and math.isfinite(v))


def row_digest(row: dict, sid: str) -> str:
    """SHA-256 (32 hex digits) of a row's content without its ``digest``, with the study's
    tag: written into each row, checked on resume (an edited value, valid JSON or not,
    no longer matches; a deliberate forger can recompute it, damage and edits cannot)."""
    body = {k: v for k, v in row.items() if k != "digest"}
    text = json.dumps(body, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(f"{sid}\0{text}".encode()).hexdigest()[:32]


def _draw_problem(row, draw) -> str | None:
    """Why the row's parameters and sensor seed are not run i's draw (``draw(i)``), or None."""
    params, sseed = draw(row["i"])
    for k, v in params.items():
        got = row["params"].get(k)
        if got != v:
            return (f"params.{k} = {_shown(got)} is not run {row['i']}'s draw ({v!r}, which "
                    "the seed and the index determine)")
    if row["sensor_seed"] != sseed:
        return (f"sensor_seed = {row['sensor_seed']} is not run {row['i']}'s draw ({sseed}, "
                "which the seed and the index determine)")
    return None


def check_row(row, n: int, sid: str, paths, draw=None) -> str | None:
    """Why ``row`` is not a valid row of the study (``n`` runs, tag ``sid``, parameter
    ``paths``, ``draw(i)``: run i's parameters and sensor seed), or None. Rows hold finite
    numbers; an ok run has every metric; the parameters are the run's draw; the digest
    (:func:`row_digest`) matches."""
    if not isinstance(row, dict):
        return f"not a JSON object but {type(row).__name__}"
    if "i" not in row:
        return "no run index 'i'"
    i = row["i"]
    if isinstance(i, bool) or not isinstance(i, int):
        return f"run index {_shown(i)} is not a whole number"
    if not 0 <= i < n:
        return f"run index {i} out of range 0..{n - 1}"
    tag = row.get("study")
    if tag != sid:
        return ("no study tag (not written by this study)" if tag is None
                else f"a row of another study ({_shown(tag)}; this study is {sid})")
    status = row.get("status")
    if status not in ("ok", "diverged"):
        return f"status {_shown(status)} (expected \"ok\" or \"diverged\")"
    params = row.get("params")
    if not isinstance(params, dict) or sorted(params) != sorted(paths):
        return "its parameters are not the study's uncertain parameters"
    for k, v in params.items():
        if not _finite(v):
            return f"params.{k} = {_shown(v)}: not a finite number"
    if isinstance(row.get("sensor_seed"), bool) or not isinstance(row.get("sensor_seed"), int):
        return f"sensor_seed = {_shown(row.get('sensor_seed', _MISSING))}: not a whole number"
    need = METRICS if status == "ok" else ("t_diverged_s",)
    for k in need:
        if not _finite(row.get(k)):
            return f"{k} = {_shown(row.get(k, _MISSING))}: a finite number is needed ({status} run)"
    if draw is not None:
        why = _draw_problem(row, draw)
        if why is not None:
            return why
    if "digest" not in row:
        return "no digest (rows carry one since study format 3)"
    if row["digest"] != row_digest(row, sid):
        return ("its digest does not match its content (a value was edited or damaged after "
                "the run wrote it)")
    return None


@dataclass
class RunsScan:
    """What :func:`scan_runs` found in runs.jsonl."""

    rows: dict  # run index -> row (valid, unique)
    lines: dict  # run index -> its line number
    damaged: list  # [(line number, run index or None, reason)]
    torn: bool  # the last line is incomplete (an interrupted write)
    total_lines: int


def scan_runs(path: Path, n: int, sid: str, paths, draw=None) -> RunsScan:
    """Check every line of ``runs.jsonl``: damaged lines (invalid JSON, non-finite values,
    missing or out-of-range index, another study's row, parameters that are not the run's
    draw (``draw``, :meth:`StudySpec.sample`), a digest that does not match, a duplicate
    index, a torn last line) are listed by line number; the good rows after them are kept."""
    rows, lines, damaged, torn = {}, {}, [], False
    dups = {}
    lineno = 0
    if path.exists():
        check_regular_file(path, "runs file", runs_limit(n), _RUNS_NEED)
        with open(path, "rb") as fh:
            for lineno, raw in enumerate(fh, 1):
                if not raw.endswith(b"\n"):
                    torn = True
                    damaged.append((lineno, None, "incomplete last line (a write interrupted "
                                                  "by a kill or a full disk)"))
                    break
                try:
                    row = json.loads(raw, parse_constant=_reject_constant)
                except _NonFinite as exc:
                    damaged.append((lineno, None, f"non-finite value {exc} (rows hold finite "
                                                  "numbers or null)"))
                    continue
                except UnicodeDecodeError:
                    damaged.append((lineno, None, "not UTF-8 text"))
                    continue
                except json.JSONDecodeError as exc:
                    what = ("an empty line" if not raw.strip()
                            else f"invalid JSON ({exc.msg} at character {exc.pos + 1})")
                    damaged.append((lineno, None, what))
                    continue
                why = check_row(row, n, sid, paths, draw)
                if why is not None:
                    i = row.get("i") if isinstance(row, dict) else None
                    ok_i = isinstance(i, int) and not isinstance(i, bool) and 0 <= i < n
                    damaged.append((lineno, i if ok_i else None, why))
                    continue
                i = row["i"]
                if i in rows or i in dups:
                    dups.setdefault(i, [lines.pop(i)] if i in lines else []).append(lineno)
                    rows.pop(i, None)
                    continue
                rows[i], lines[i] = row, lineno
    for i, where in dups.items():
        for ln in where:
            damaged.append((ln, i, f"duplicate run index {i} (lines "
                                   f"{', '.join(map(str, where))})"))
    damaged.sort(key=lambda d: d[0])
    return RunsScan(rows, lines, damaged, torn, lineno)


def _report_damage(path, scan: RunsScan, log):
    for ln, i, why in scan.damaged[:MAX_DAMAGE_LINES]:
        rerun = ("its run is rerun" if i is None
                 else f"run {i} is kept from line {scan.lines[i]}" if i in scan.rows
                 else f"run {i} is rerun")
        log(f"warning: {path} line {ln}: {why}; set aside, {rerun}")
    nums = [str(ln) for ln, _, _ in scan.damaged]
    shown = ", ".join(nums[:50]) + (f", ... ({len(nums) - 50} more)" if len(nums) > 50 else "")
    log(f"warning: {path}: {len(nums)} damaged line{'s' if len(nums) != 1 else ''} "
        f"(line{'s' if len(nums) != 1 else ''} {shown}) moved to {path.parent / REJECTED_FILE}; "
        f"{len(scan.rows)} good rows kept")


def _repair_runs(path: Path, scan: RunsScan):
    """Move the damaged lines of runs.jsonl to runs.rejected and keep the good ones (a torn
    last line only: truncate; else an atomic rewrite)."""
    keep = set(scan.lines.values())
    rejected = path.parent / REJECTED_FILE
    bad = []
    if all(ln == scan.total_lines for ln, _, _ in scan.damaged) and scan.torn:
        with open(path, "r+b") as fh:  # only the torn last line: cut it off
            data_end = 0
            for raw in fh:
                if not raw.endswith(b"\n"):
                    bad.append(raw + b"\n")
                    break
                data_end += len(raw)
            fh.truncate(data_end)
            fh.flush()
            os.fsync(fh.fileno())
    else:
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
        try:
            with os.fdopen(fd, "wb") as dst, open(path, "rb") as src:
                for ln, raw in enumerate(src, 1):
                    if ln in keep:
                        dst.write(raw)
                    else:
                        bad.append(raw if raw.endswith(b"\n") else raw + b"\n")
                dst.flush()
                os.fsync(dst.fileno())
            os.replace(tmp, path)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
    with open(rejected, "ab") as fh:
        fh.writelines(bad)
        fh.flush()
        os.fsync(fh.fileno())


def read_rows(path: Path) -> dict:
    """Rows of ``runs.jsonl`` by run index, leniently (for reading a finished study):
    lines that are not complete JSON objects with a whole-number ``i`` are skipped, the
    first row of an index wins. :func:`run_study` checks the file strictly
    (:func:`scan_runs`) and repairs it before it continues a study."""
    rows = {}
    if not Path(path).exists():
        return rows
    check_regular_file(path, "runs file", runs_limit(None), _RUNS_NEED)
    with open(path, "rb") as fh:
        for raw in fh:
            if not raw.endswith(b"\n"):
                break
            try:
                row = json.loads(raw)
            except ValueError:
                continue
            i = row.get("i") if isinstance(row, dict) else None
            if isinstance(i, int) and not isinstance(i, bool):
                rows.setdefault(i, row)
    return rows


def _row_line(row: dict, sid: str, n: int, paths) -> bytes:
    """One complete line of runs.jsonl (the row tagged with the study id), checked."""
    tagged = {"i": row["i"], "study": sid, **row}
    tagged["digest"] = row_digest(tagged, sid)
    why = check_row(tagged, n, sid, paths)
    if why is not None:
        raise ParameterError(f"montecarlo run {row.get('i')}: its result is not a valid row "
                             f"({why})")
    return (json.dumps(tagged, allow_nan=False) + "\n").encode()


def _append(fd, path, data: bytes):
    """Append complete lines to runs.jsonl and fsync (a kill leaves at most a torn last
    line, which the next resume detects)."""
    try:
        view = memoryview(data)
        while view:
            view = view[os.write(fd, view):]
        os.fsync(fd)
    except OSError as exc:
        raise ParameterError(f"{path}: cannot write ({exc.strerror or exc}); the rows written "
                             "so far are kept, --resume continues the study") from None


# ----------------------------------------------------------------------------- size estimate
def _deep_size(obj) -> int:
    n = sys.getsizeof(obj)
    if isinstance(obj, dict):
        n += sum(_deep_size(k) + _deep_size(v) for k, v in obj.items())
    elif isinstance(obj, (list, tuple)):
        n += sum(_deep_size(v) for v in obj)
    return n


@dataclass(frozen=True)
class Plan:
    """What a (resumed) study is about to do, and its estimated cost."""

    controller: str
    n: int
    done: int
    todo: int
    workers: int
    run_s: float  # measured time of one run
    total_s: float
    disk_bytes: int
    memory_bytes: int
    disk_free: int | None
    memory_available: int | None

    def exceeds(self) -> list:
        """The machine limits this plan exceeds (empty: it fits)."""
        out = []
        if self.total_s > MAX_STUDY_HOURS * 3600:
            out.append(f"time {fmt_seconds(self.total_s)} > {MAX_STUDY_HOURS:g} h")
        if self.disk_free is not None and self.disk_bytes > self.disk_free:
            out.append(f"disk {fmt_bytes(self.disk_bytes)} > {fmt_bytes(self.disk_free)} free")
        if self.memory_available is not None and self.memory_bytes > self.memory_available:
            out.append(f"memory {fmt_bytes(self.memory_bytes)} > "
                       f"{fmt_bytes(self.memory_available)} available")
        return out

    def text(self) -> str:
        w = f"{self.workers} worker{'s' if self.workers != 1 else ''}"
        return (f"montecarlo {self.controller}: plan: {self.n} runs ({self.done} done, "
                f"{self.todo} to run) on {w}; {fmt_seconds(self.run_s)} per run (measured), "
                f"about {fmt_seconds(self.total_s)} in total, {fmt_bytes(self.disk_bytes)} on "
                f"disk, {fmt_bytes(self.memory_bytes)} of memory")


def _plan(spec, n_done, n_todo, workers, run_s, line: bytes, task_bytes, n_tasks, out) -> Plan:
    row_mem = _deep_size(json.loads(line)) + 100  # + its slot in the rows dict
    try:
        free = shutil.disk_usage(out).free
    except OSError:
        free = None
    return Plan(controller=spec.controller, n=spec.n, done=n_done, todo=n_todo,
                workers=workers, run_s=run_s, total_s=run_s * (1 + (n_todo - 1) / workers),
                disk_bytes=n_todo * len(line),
                memory_bytes=spec.n * row_mem + n_tasks * task_bytes,
                disk_free=free, memory_available=available_memory())


def _write_checked(path, doc):
    try:
        write_json(path, doc)
    except OSError as exc:
        raise ParameterError(f"{path}: cannot write ({exc.strerror or exc})") from None


# ----------------------------------------------------------------------------- run a study
def run_study(spec: StudySpec, out, executor=None, workers=None, resume=False, progress=True,
              chunk=None, on_chunk=None, allow_large=False, lock=None, log=None) -> dict:
    """Run (or continue) a study into directory ``out``; return the summary dict.

    Parameters
    ----------
    spec : StudySpec
    out : path
        Output directory (created). Holds study.json (the study's identity: its
        definition, the seed and :func:`code_version`; n), runs.jsonl (one row per run,
        tagged with :func:`study_id`), summary.json and, while it runs, study.lock (the
        figures: :func:`eha_analysis.figures.studies.write_montecarlo_figures`).
    executor : LocalExecutor | DaskExecutor, optional
        Default: ``LocalExecutor(workers)``; closed at the end if created here.
    resume : bool
        Keep the rows already in ``out`` and run the rest. The study's identity must
        equal study.json's (else a one-line error names the differing fields and both
        values); n may grow. Damaged rows of runs.jsonl are reported by line number,
        moved to runs.rejected and only their runs rerun.
    progress : bool
        The plan line (runs, workers, measured time per run, estimated total, disk and
        memory) before the runs, and a tqdm progress bar, on stderr.
    chunk : int, optional
        Runs per task (default: about four tasks per worker, at most 8 unless the study
        has more than :data:`MAX_TASKS` tasks).
    on_chunk : callable, optional
        Called with the number of rows on disk after each task is written (tests use it
        to interrupt a study).
    allow_large : bool
        Run a study whose estimate exceeds the machine (time > :data:`MAX_STUDY_HOURS`,
        disk beyond the free space, memory beyond the available); without it such a
        study is refused with the estimate (CLI: ``--yes-large``).
    lock : StudyLock, optional
        A lock of ``out`` the caller holds (the CLI holds it over the figures too);
        default: taken here for the call.
    log : callable, optional
        Receives the plan and warning lines (default: stderr; the plan only with
        ``progress``).

    Examples
    --------
    >>> import tempfile, eha_analysis as eha
    >>> spec = eha.MonteCarloStudy.with_distributions("C4", n=4, seed=1, duration=2.0)
    >>> summary = eha.montecarlo(spec, tempfile.mkdtemp(), workers=1, progress=False)
    >>> summary["n_ok"]
    4
    """
    out = Path(out)
    if lock is None:
        with StudyLock(out, log=log) as own:
            return _run_locked(spec, out, executor, workers, resume, progress, chunk, on_chunk,
                               allow_large, own, log)
    if not lock.held or lock.dir.resolve() != out.resolve():
        raise ParameterError(f"run_study: the lock given is not a held lock of {out}")
    return _run_locked(spec, out, executor, workers, resume, progress, chunk, on_chunk,
                       allow_large, lock, log)


def _run_locked(spec, out, executor, workers, resume, progress, chunk, on_chunk, allow_large,
                lock, log):
    say = log or _stderr
    plan_say = say if (log is not None or progress) else (lambda line: None)
    study_path, runs_path = out / STUDY_FILE, out / RUNS_FILE
    identity = spec.identity()
    sid = study_id(identity)
    paths = [d.path for d in spec.dists]
    has_rows = runs_path.exists() and runs_path.stat().st_size > 0
    scan = None
    if study_path.exists() or has_rows:
        if not resume:
            raise ParameterError(f"--out {out}: already holds a study "
                                 f"({len(read_rows(runs_path))} runs); pass --resume to "
                                 "continue it or choose another directory")
        if not study_path.exists():
            raise ParameterError(f"--resume: {runs_path} holds {len(read_rows(runs_path))} "
                                 f"rows but {study_path} is missing, so the study they belong "
                                 "to (seed, distributions, code) is unknown; remove "
                                 f"{runs_path} to start again, or choose another --out")
        doc = _read_study(study_path)
        _check_identity(doc, identity, spec.n, study_path)
        scan = scan_runs(runs_path, spec.n, sid, paths, draw=spec.sample)
    rows = dict(scan.rows) if scan else {}
    n_todo = spec.n - len(rows)
    own = executor is None
    if own and n_todo:
        executor = LocalExecutor(workers, warmup=engine.warmup, allow_large=allow_large)
    t0 = _time.perf_counter()
    setup = 0.0
    try:
        first_line = None
        if n_todo:
            todo = range(spec.n) if not rows else [i for i in range(spec.n) if i not in rows]
            # the plan: one run (kept) measures the time per run
            engine.warmup()
            t_run = _time.perf_counter()
            first = spec.run(todo[0])
            t_run = _time.perf_counter() - t_run
            first_line = _row_line(first, sid, spec.n, paths)
            rest = todo[1:]
            if hasattr(executor, "limit"):  # no more processes than runs
                executor.limit(max(1, len(rest)))
            if chunk is None:
                chunk = max(1, min(len(rest) // (4 * executor.workers) or 1,
                                   max(8, -(-len(rest) // MAX_TASKS))))
            n_tasks = -(-len(rest) // chunk)
            task_bytes = len(pickle.dumps((spec, rest[:chunk]))) if n_tasks else 0
            plan = _plan(spec, len(rows), n_todo, executor.workers, t_run, first_line,
                         task_bytes, n_tasks, out)
            over = plan.exceeds()
            if over and not allow_large:
                raise ParameterError(
                    f"montecarlo {spec.controller} --n {spec.n}: too large for this machine "
                    f"({'; '.join(over)}): estimated {fmt_seconds(plan.total_s)} for "
                    f"{n_todo} runs on {plan.workers} workers at {fmt_seconds(t_run)} per run "
                    f"(measured), {fmt_bytes(plan.disk_bytes)} on disk, "
                    f"{fmt_bytes(plan.memory_bytes)} of memory; pass --yes-large "
                    "(allow_large=True) to run it anyway, or a smaller --n")
        if scan is not None and scan.damaged:
            _report_damage(runs_path, scan, say)
        if n_todo:
            plan_say(plan.text())
            if len(rest) <= VALIDATE_UPFRONT_MAX:
                for i in rest:  # every parameter set is valid before the runs
                    spec.build(i)
        else:
            plan_say(f"montecarlo {spec.controller}: plan: all {spec.n} runs done; "
                     "summarising")
        _write_checked(study_path, {
            "format": STUDY_FORMAT, "study_id": sid, "n": spec.n, "identity": identity,
            "code_version": {"what": "identity.code: the package version, a SHA-256 over the "
                                     "sources below (path order) and the numpy and numba "
                                     "versions", "sources": list(CODE_SOURCES)},
            "files": {"runs": RUNS_FILE, "summary": SUMMARY_FILE, "rejected": REJECTED_FILE,
                      "lock": LOCK_FILE}})
        if scan is not None and scan.damaged:
            try:
                _repair_runs(runs_path, scan)
            except OSError as exc:
                raise ParameterError(f"{runs_path}: cannot set the damaged lines aside "
                                     f"({exc.strerror or exc})") from None
        if n_todo:
            fd = os.open(runs_path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
            try:
                _append(fd, runs_path, first_line)
                rows[first["i"]] = json.loads(first_line)
                if on_chunk is not None:
                    on_chunk(len(rows))
                if rest:
                    if hasattr(executor, "start"):  # processes, imports and compiled code
                        t1 = _time.perf_counter()
                        executor.start()
                        setup = _time.perf_counter() - t1
                    tasks = {j: (spec, rest[j:j + chunk]) for j in range(0, len(rest), chunk)}
                    bar = progress_bar(total=spec.n, initial=len(rows), unit="run",
                                       desc=f"montecarlo {spec.controller}", progress=progress)
                    with bar, run_tasks(_run_chunk, tasks, executor) as results:
                        for _, new in results:
                            data = [_row_line(r, sid, spec.n, paths) for r in new]
                            _append(fd, runs_path, b"".join(data))
                            for line in data:
                                row = json.loads(line)
                                rows[row["i"]] = row
                            bar.update(len(new))
                            if on_chunk is not None:
                                on_chunk(len(rows))
            finally:
                os.close(fd)
    finally:
        if own and executor is not None:
            executor.close()
    wall = _time.perf_counter() - t0
    ordered = [rows[i] for i in range(spec.n) if i in rows]
    summary = summarize(ordered, spec)
    summary["study_id"] = sid
    runs_wall = wall - setup
    summary["timing"] = {"runs_this_call": n_todo, "wall_s": wall, "setup_s": setup,
                         "runs_per_s": n_todo / runs_wall if n_todo and runs_wall > 0 else None}
    _write_checked(out / SUMMARY_FILE, summary)
    return summary


# ----------------------------------------------------------------------------- statistics
def quantile_ci(x_sorted, q: float, conf: float = CONFIDENCE):
    """Distribution-free CI of the q-quantile from order statistics.

    Returns (lower, upper, coverage): [X_(l), X_(u)] with
    P(X_(l) <= xi_q <= X_(u)) = B(u-1) - B(l-1) >= conf for B the Bin(n, q) cdf;
    a bound that needs more runs is None.
    """
    from scipy.stats import binom

    n = len(x_sorted)
    a = (1.0 - conf) / 2.0
    cdf = binom.cdf(np.arange(n + 1), n, q)  # cdf[k] = P(K <= k)
    lo_ok = np.nonzero(cdf <= a)[0]  # candidates for l - 1
    hi_ok = np.nonzero(cdf >= 1.0 - a)[0]  # candidates for u - 1
    l = int(lo_ok[-1]) + 1 if len(lo_ok) else None
    u = int(hi_ok[0]) + 1 if len(hi_ok) else None
    if u is not None and u > n:
        u = None
    cov = (cdf[u - 1] if u else 1.0) - (cdf[l - 1] if l else 0.0)
    return (float(x_sorted[l - 1]) if l else None, float(x_sorted[u - 1]) if u else None,
            float(cov))


def bootstrap_mean_ci(x, seed, resamples=BOOTSTRAP_RESAMPLES, conf=CONFIDENCE):
    """Percentile-bootstrap CI of the mean (seeded: reproducible)."""
    x = np.asarray(x, float)
    n = len(x)
    if n < 2:
        return None, None
    rng = np.random.default_rng([int(seed), 0xB007])
    means = np.empty(resamples)
    block = max(1, 2_000_000 // n)
    for s in range(0, resamples, block):
        m = min(block, resamples - s)
        means[s:s + m] = x[rng.integers(0, n, (m, n))].mean(axis=1)
    a = (1.0 - conf) / 2.0
    lo, hi = np.quantile(means, [a, 1.0 - a])
    return float(lo), float(hi)


def _spearman(a, b):
    from scipy.stats import rankdata

    ra, rb = rankdata(a), rankdata(b)
    if np.std(ra) == 0 or np.std(rb) == 0:
        return None
    return float(np.corrcoef(ra, rb)[0, 1])


def physical_bounds(row: dict, spec: StudySpec) -> dict:
    """Largest values the metrics of a run can take: a position error cannot exceed the
    stroke (x1 and x1d both lie in it) [m], its integral the stroke times the run [m s]."""
    stroke = float(row["params"].get("plant.stroke", spec.base.plant.stroke))
    length = spec.base.run_duration(spec.duration)
    return {"e_max_m": stroke, "e_1_m_s": stroke * length, "e_s_m": stroke}


def _outside_bounds(rows, spec) -> list:
    out = []
    for r in rows:
        for key, bound in physical_bounds(r, spec).items():
            if r[key] > bound * (1.0 + 1e-9):
                what = "the stroke times the run" if key == "e_1_m_s" else "the stroke"
                out.append({"i": r["i"], "metric": key, "value": r[key], "bound": bound,
                            "finding": f"run {r['i']}: {key} = {r[key]:.4g} exceeds {bound:.4g} "
                                       f"({what}): not a tracking error the plant can have "
                                       "(a damaged row or a defect); left out of the "
                                       "statistics"})
    return out


def summarize(rows, spec: StudySpec) -> dict:
    """Distribution of the Table 2 metrics, CIs, worst cases and rank correlations.

    A run whose metrics lie outside :func:`physical_bounds` (an error larger than the
    stroke) is a finding, listed under ``findings`` and left out of the statistics."""
    ok = [r for r in rows if r["status"] == "ok"]
    bad = [r for r in rows if r["status"] != "ok"]
    findings = _outside_bounds(ok, spec)
    odd = {f["i"] for f in findings}
    ok = [r for r in ok if r["i"] not in odd]
    out = {"controller": spec.controller, "n": spec.n, "n_done": len(rows), "n_ok": len(ok),
           "n_diverged": len(bad), "seed": int(spec.seed), "duration_s": spec.duration,
           "controller_model": spec.controller_model,
           "ci_method": {"quantiles": "order statistics (distribution-free, exact binomial "
                                      f"coverage >= {CONFIDENCE:.0%})",
                         "mean": f"percentile bootstrap, {BOOTSTRAP_RESAMPLES} resamples, "
                                 "seeded by the study seed"},
           "metrics": {}, "worst": {}, "sensitivity_spearman": {},
           "diverged": [{"i": r["i"], "t_diverged_s": r["t_diverged_s"], "params": r["params"],
                         "sensor_seed": r["sensor_seed"]} for r in bad],
           "findings": findings, "n_outside_bounds": len(odd)}
    paths = [d.path for d in spec.dists]
    for key in METRICS:
        if not ok:
            break
        x = np.array([r[key] for r in ok], float)
        xs = np.sort(x)
        med = quantile_ci(xs, 0.5)
        p95 = quantile_ci(xs, 0.95)
        mlo, mhi = bootstrap_mean_ci(x, spec.seed)
        out["metrics"][key] = {
            "unit": METRIC_LABELS[key].split("[")[1].rstrip("]"),
            "mean": float(x.mean()), "mean_ci95": [mlo, mhi],
            "std": float(x.std(ddof=1)) if len(x) > 1 else None,
            "min": float(xs[0]), "median": float(np.median(x)), "median_ci95": list(med[:2]),
            "p95": float(np.quantile(x, 0.95)), "p95_ci95": list(p95[:2]),
            "max": float(xs[-1])}
        w = max(ok, key=lambda r: (r[key], -r["i"]))
        out["worst"][key] = {"i": w["i"], "value": w[key], "params": w["params"],
                             "sensor_seed": w["sensor_seed"]}
        out["sensitivity_spearman"][key] = {
            p: _spearman([r["params"][p] for r in ok], x) for p in paths} if len(ok) > 2 else {}
    return out


def format_summary(s: dict) -> str:
    """Human-readable summary (the CLI's text output)."""
    lines = [f"Monte Carlo {s['controller']}: {s['n_done']}/{s['n']} runs, {s['n_ok']} ok, "
             f"{s['n_diverged']} diverged (seed {s['seed']}, controller model "
             f"{s['controller_model']})"]
    lines += [f"finding: {f['finding']}" for f in s.get("findings", [])[:10]]
    if s["metrics"]:
        lines.append(f"{'metric':<14} {'median':>10} {'95% CI':>23} {'p95':>10} {'95% CI':>23} "
                     f"{'max':>10} {'mean':>10}")

        def f(v):
            return "n/a" if v is None else f"{v:.3e}"
        for key, m in s["metrics"].items():
            lines.append(f"{METRIC_LABELS[key]:<14} {m['median']:>10.3e} "
                         f"{'[' + f(m['median_ci95'][0]) + ', ' + f(m['median_ci95'][1]) + ']':>23}"
                         f" {m['p95']:>10.3e} "
                         f"{'[' + f(m['p95_ci95'][0]) + ', ' + f(m['p95_ci95'][1]) + ']':>23}"
                         f" {m['max']:>10.3e} {m['mean']:>10.3e}")
        lines.append(f"CIs: quantiles {s['ci_method']['quantiles']}; mean "
                     f"{s['ci_method']['mean']}.")
        for key, w in s["worst"].items():
            ps = ", ".join(f"{k}={v:.4g}" for k, v in w["params"].items())
            lines.append(f"worst {key}: run {w['i']} = {w['value']:.3e} ({ps}; sensor seed "
                         f"{w['sensor_seed']})")
        sens = s["sensitivity_spearman"].get("e_max_m") or {}
        top = sorted(((abs(v), k, v) for k, v in sens.items() if v is not None), reverse=True)[:3]
        if top:
            lines.append("largest rank correlations with e_max: "
                         + ", ".join(f"{k} {v:+.2f}" for _, k, v in top))
    for d in s["diverged"][:10]:
        lines.append(f"diverged: run {d['i']} at t = {d['t_diverged_s']:.4f} s")
    for p in s.get("figures", []):
        lines.append(f"figure: {p}")
    return "\n".join(lines)

