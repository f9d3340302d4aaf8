"""Monte Carlo: the study spec (:class:`MonteCarloStudy`: base configuration, distributions,
seed, n) and one run of it.
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass, field

import numpy as np

from eha_analysis.analysis.montecarlo.distributions import parse_distributions
from eha_analysis.analysis.montecarlo.identity import STUDY_FORMAT, code_version
from eha_analysis.analysis.montecarlo.statistics import METRICS
from eha_analysis.core.params import Config
from eha_analysis.core.validate import check_config
from eha_analysis.infra.errors import ParameterError
from eha_analysis.simulation import engine, user
from eha_analysis.simulation.controllers import ALL_CONTROLLERS, check_gains, paper_gains
from eha_analysis.simulation.results import gains_to_dict
from eha_analysis.simulation.sensors import SensorParams


@dataclass(frozen=True)
class MonteCarloStudy:
    """What a study runs: controller, N, seed, base parameters, gains, distributions.

    ``dists`` is empty by default (every run the nominal plant);
    :meth:`with_distributions` fills it from a ``[montecarlo]`` table or the
    defaults (:data:`DEFAULT_DISTRIBUTIONS`).

    Parameters
    ----------
    controller : str, UserController or control.StateSpace / TransferFunction
        A name of :data:`~eha_analysis.core.catalog.ALL_CONTROLLERS`, a user
        controller's spec, a UserController, or an LTI system (discretised at the base
        preset's sample time, :func:`eha_analysis.simulation.lti.lti_controller`); the
        study keeps its name.
    n : int
        Number of runs (>= 1).
    seed : int
        Seed of the study (>= 0, default 0): run ``i`` draws from ``(seed, i)``.
    base : Config
        The nominal parameter set the distributions vary (default: the paper preset).
    gains : optional
        The controller's gains (default: the paper's / its defaults).
    dists : tuple of Distribution
        The uncertain parameters (default none: every run the nominal plant).
    controller_model : str
        ``"nominal"`` (default: the controller's model copy keeps the base values while
        the plant varies) or ``"scaled"`` (it follows the sampled plant through
        ``[mismatch]``).
    sensor : SensorParams
        Sensor noise and quantization (default: ideal sensors).
    duration : float, optional
        Run length [s] (default: the whole scenario).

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
        from eha_analysis.simulation import lti

        if lti.is_lti(self.controller) or isinstance(self.controller, user.UserController):
            # a ct.StateSpace / ct.TransferFunction (discretised at the base's sample time)
            # or a UserController: registered, the study keeps its name
            object.__setattr__(self, "controller",
                               lti.controller_name(self.controller, self.base.simulation.dt))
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
        table; None: the defaults), validated against ``base`` (default: the paper preset).

        Parameters
        ----------
        controller : str, UserController or control.StateSpace / TransferFunction
            The controller's name or spec, or the controller (as for the class).
        n : int
            Number of runs.
        seed : int
            Seed of the study (default 0).
        base : Config, optional
            Nominal parameter set (default: the paper preset).
        table : dict, optional
            A ``[montecarlo]`` table (distributions and ``controller_model``); None: the
            defaults, :data:`DEFAULT_DISTRIBUTIONS`.
        **kw
            Further fields of the study (``gains``, ``sensor``, ``duration``).

        Returns
        -------
        MonteCarloStudy
        """
        base = Config() if base is None else base
        dists, cm = parse_distributions(table, base)
        return cls(controller=controller, n=n, seed=seed, base=base, dists=dists,
                   controller_model=cm, **kw)

    def definition(self) -> dict:
        """JSON-able definition (without n): what must match for ``--resume``.

        An LTI controller adds the digest of its matrices (``controller_spec``, e.g.
        ``lti:1a2b3c4d``): its name alone does not tell two PI laws apart."""
        extra = {}
        if user.is_spec(self.controller):
            sp = user.resolve(self.controller).spec
            if sp.startswith("lti:"):
                extra = {"controller_spec": sp}
        return {"controller": self.controller, **extra, "seed": int(self.seed),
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
        """Parameters ``{path: value}`` and the sensor seed of run ``i`` (deterministic).

        Parameters
        ----------
        i : int
            Index of the run (0 to n - 1).

        Returns
        -------
        params : dict
            ``{path: value}`` of the uncertain parameters.
        sensor_seed : int
            Seed of the run's sensor noise.
        """
        rng = np.random.default_rng([int(self.seed), int(i)])
        params = {d.path: d.sample(rng) for d in self.dists}
        return params, int(rng.integers(0, 2 ** 31 - 1))

    def build(self, i: int):
        """(Config, SensorParams, params, sensor seed) of run ``i``; errors name run and field.

        Parameters
        ----------
        i : int
            Index of the run (0 to n - 1).

        Returns
        -------
        tuple
            The run's Config, SensorParams, ``{path: value}`` and sensor seed.
        """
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

    def case(self, i: int):
        """Run ``i``'s :class:`~eha_analysis.simulation.engine.Case`, its parameters and seed.

        Parameters
        ----------
        i : int
            Index of the run (0 to n - 1).

        Returns
        -------
        tuple
            (Case, the sampled parameters by path, the sensor seed).
        """
        cfg, sensor, params, sseed = self.build(i)
        return engine.prepare(cfg, self.controller, self.gains, sensor, None,
                              self.duration), params, sseed

    def run(self, i: int) -> dict:
        """Run ``i``: one row (index, parameters, sensor seed, status, metrics).

        Parameters
        ----------
        i : int
            Index of the run (0 to n - 1).

        Returns
        -------
        dict
            The row of runs.jsonl (the metrics None unless the status is ``ok``).
        """
        return self.runs([i])[0]

    def runs(self, indices) -> list:
        """Rows of the runs ``indices`` (:meth:`run`'s), their metrics from one lock-step
        batch in this process (:func:`eha_analysis.simulation.engine.batch_metrics`: each
        equal to its single run's).

        Parameters
        ----------
        indices : sequence of int
            Indices of the runs (each 0 to n - 1).

        Returns
        -------
        list of dict
            One row per index, in their order (as :meth:`run` returns).
        """
        built = [self.case(i) for i in indices]
        got = engine.batch_metrics([b[0] for b in built], workers=1)
        out = []
        for i, (_, params, sseed), res in zip(indices, built, got):
            res.pop("wall_s", None)
            row = {"i": int(i), "params": params, "sensor_seed": sseed, **res}
            if row["status"] != "ok":
                row.update({k: None for k in METRICS})
            out.append(row)
        return out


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


def _run_chunk(spec: MonteCarloStudy, indices) -> list:
    """Worker task: rows of the given run indices (one lock-step batch)."""
    return spec.runs(indices)


#: The former name of :class:`MonteCarloStudy` (the command line and the report use it).
StudySpec = MonteCarloStudy
