r"""Sensor model: seeded Gaussian noise and quantization of x1, x2, P1, P2.

The measured load force is computed from the measured pressures,
:math:`(P_1 - P_{s0}) A_1 - (P_2 - P_{s0}) A_2` with the measured :math:`P_1`,
:math:`P_2`, as a controller with two pressure transducers would. The noise of each
sample is drawn once from the run's seed, so a run is a pure function of its seed and
two runs with one seed are identical.

(The noise of sample k is row k of a table drawn from ``numpy.random.default_rng(seed)``.)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from eha_analysis.core.fields import check_fields, document, integer_at_least, p, plausible
from eha_analysis.core.params import merge_overrides
from eha_analysis.core.variables import load_force_x3
from eha_analysis.infra.errors import ParameterError
from eha_analysis.infra.units import SIGNAL_UNITS
from eha_analysis.infra.jit import njit

#: Measured signals, in the order :func:`measure` returns them.
MEASURED = ("y1", "y2", "y3", "P1m", "P2m")


#: Largest noise standard deviation and quantization step of each signal: the longest
#: stroke a parameter set allows (10 m), 100 m/s, the plant's pressure limit (1e9 Pa).
LIMITS = {"noise_x1": 10.0, "quant_x1": 10.0, "noise_x2": 100.0, "noise_P": 1e9,
          "quant_P": 1e9}
LIMITS_WHY = "a sensor whose noise or step exceeds the whole range measures nothing"


CHOSEN = "chosen (the paper's sensors are ideal): 0 = off"


def _sensor(name, signal, doc):
    """A noise or step field [unit of ``signal``] >= 0, at most :data:`LIMITS`."""
    unit = SIGNAL_UNITS[signal]
    return p(0.0, unit, CHOSEN, doc, plausible(0.0, LIMITS[name]), why=f"{unit}; {LIMITS_WHY}")


@document
@dataclass(frozen=True)
class SensorParams:
    """Noise standard deviations and quantization steps (0 = off), and the seed.

    Examples
    --------
    >>> import eha_analysis as eha
    >>> eha.SensorParams(noise_x1=1e-6, seed=3).seed
    3
    """

    noise_x1: float = _sensor("noise_x1", "x1", "Noise standard deviation of the position.")
    noise_x2: float = _sensor("noise_x2", "x2", "Noise standard deviation of the velocity.")
    noise_P: float = _sensor("noise_P", "P1", "Noise standard deviation of each pressure.")
    quant_x1: float = _sensor("quant_x1", "x1", "Quantization step of the position.")
    quant_P: float = _sensor("quant_P", "P1", "Quantization step of each pressure.")
    seed: int = p(0, "-", "chosen", "Seed of the noise.", integer_at_least(0), integer=True)

    def __post_init__(self):
        # the upper limits: a noise of 1e300 overflowed the noise table
        check_fields(self, "sensor")

    @classmethod
    def from_table(cls, table, seed_allowed=True) -> "SensorParams":
        """A ``[sensor]`` table of a parameter file, validated (unknown keys with a hint).

        Parameters
        ----------
        table : dict or None
            The ``[sensor]`` table (None: the defaults, ideal sensors).
        seed_allowed : bool
            False where the seed comes from elsewhere (Monte Carlo draws one per run
            from ``--seed``): a ``seed`` key is then an error.

        Returns
        -------
        SensorParams
        """
        table = {} if table is None else table
        if isinstance(table, dict) and not seed_allowed and "seed" in table:
            raise ParameterError("sensor.seed: not allowed here (each run draws its own noise "
                                 "seed from --seed)")
        return merge_overrides(cls(), table, "sensor")


def noise_table(sensor: SensorParams, n_samples: int, out=None) -> np.ndarray:
    """(n_samples, 4) noise for x1 [m], x2 [m/s], P1, P2 [Pa], one row per sample.

    ``out``: an (n_samples, 4) float array to fill (and return) instead of a new one. The
    first rows of a longer table are the rows of a shorter one (the generator draws row by
    row), so a run of fewer samples draws only its own rows.
    """
    rng = np.random.default_rng(sensor.seed)
    scale = np.array([sensor.noise_x1, sensor.noise_x2, sensor.noise_P, sensor.noise_P])
    out = np.empty((n_samples, 4)) if out is None else out
    rng.standard_normal(out.shape, out=out)
    out *= scale  # the numbers of standard_normal(...) * scale, without a second table
    return out


def ideal(sensor: SensorParams) -> bool:
    """Whether ``sensor`` adds no noise (its table would be zeros)."""
    return sensor.noise_x1 == 0 and sensor.noise_x2 == 0 and sensor.noise_P == 0


_load_force_x3 = njit(load_force_x3)


@njit
def _quantize(v, step):
    return step * np.round(v / step) if step > 0 else v


@njit
def measure(x1, x2, P1, P2, noise, q_x1, q_P, Ps, A1, A2):
    """Measured (y1 [m], y2 [m/s], y3 [N], P1m [Pa], P2m [Pa]) from the true signals."""
    y1 = _quantize(x1 + noise[0], q_x1)
    y2 = x2 + noise[1]
    P1m = _quantize(P1 + noise[2], q_P)
    P2m = _quantize(P2 + noise[3], q_P)
    return y1, y2, _load_force_x3(P1m, P2m, Ps, A1, A2), P1m, P2m
