r"""Sea-water ingress and air release: the lowest pressure of each chamber in a run.

The compensator holds the oil near the sea pressure at rest, but in motion the
chamber it is tied to is fed through the pressure-operated valve, whose
pressure drop Q_c / G_v pulls that chamber *below* the compensator while oil
flows into it (with Table 1's rod and the default G_v = 5e-10 m^3/(s Pa),
extending at 30 mm/s needs 18 mL/s and 37 kPa of drop). Two things can then go
wrong, and this module checks both on a run's recorded pressures (absolute, as
the plant's P_s0 is the absolute sea pressure):

* **Sea-water ingress**: a chamber below the sea pressure loads the rod seal
  from the sea side: an ingress risk when the lowest pressure of a chamber falls
  below :math:`P_{sea}` less the seal's reverse margin (0 by default: a lip seal
  seals from the oil side only).
* **Air release**: below the oil's air-release pressure (atmospheric by default: the
  oil was saturated with air at the surface fill) dissolved air comes out of
  solution, which softens the oil and can erode the valve. Only near the surface
  can a chamber get there.

(The margins: :attr:`~eha_analysis.analysis.compensator.CompensatorParams.seal_margin`,
:attr:`~eha_analysis.core.oil.OilParams.P_air_release`.)

Both verdicts are ours (the paper does not look at either); the margins are
reported in Pa so that another seal rating or release pressure can be applied.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from eha_analysis.core.oil import OilParams

#: Chambers checked: (signal, name).
CHAMBERS = (("P1", "head side"), ("P2", "rod side"))


@dataclass(frozen=True)
class PressureCheck:
    """Lowest chamber pressures of one run against the sea and the air-release pressure.

    Attributes
    ----------
    sea_pressure_Pa : float
        Absolute sea pressure [Pa] (the run's P_s0).
    seal_margin_Pa, air_release_Pa : float
        The thresholds [Pa] (module docstring).
    chambers : dict
        Per chamber (``P1``, ``P2``): ``min_Pa`` (absolute), ``t_min_s``,
        ``below_sea_Pa`` (P_sea - min, positive when below the sea) and
        ``above_release_Pa`` (min - P_air_release).
    ingress : str
        ``sealed`` or ``ingress risk``.
    air : str
        ``no air release`` or ``air release``.
    """

    sea_pressure_Pa: float
    seal_margin_Pa: float
    air_release_Pa: float
    chambers: dict
    ingress: str
    air: str

    @property
    def worst_below_sea_Pa(self) -> float:
        """The deepest dip of any chamber below the sea pressure [Pa] (negative: above)."""
        return max(c["below_sea_Pa"] for c in self.chambers.values())

    @property
    def lowest_Pa(self) -> float:
        """The lowest absolute pressure of any chamber [Pa]."""
        return min(c["min_Pa"] for c in self.chambers.values())

    def to_dict(self) -> dict:
        """Plain values (JSON-able)."""
        return {"sea_pressure_Pa": self.sea_pressure_Pa, "seal_margin_Pa": self.seal_margin_Pa,
                "air_release_Pa": self.air_release_Pa, "chambers": self.chambers,
                "worst_below_sea_Pa": self.worst_below_sea_Pa, "lowest_Pa": self.lowest_Pa,
                "ingress": self.ingress, "air": self.air}


def chamber_pressures(run, seal_margin=0.0, air_release=None) -> PressureCheck:
    """The check of the module docstring on a run (either engine).

    Parameters
    ----------
    run : RunResult
        Its ``P1``, ``P2`` [Pa, absolute] and its plant's ``P_s0`` (the sea pressure).
    seal_margin : float
        Reverse pressure difference the rod seal holds [Pa] (default 0).
    air_release : float, optional
        Air-release pressure [Pa, absolute]; default :class:`OilParams`'s (atmospheric).

    Examples
    --------
    >>> import eha_analysis as eha
    >>> from eha_analysis.analysis.ingress import chamber_pressures
    >>> chk = chamber_pressures(eha.simulate(eha.load(), "C1-high"))
    >>> f"{chk.worst_below_sea_Pa / 1e3:.1f} kPa below the sea: {chk.ingress}"
    '44.0 kPa below the sea: ingress risk'
    """
    P_sea = float(run.config.plant.P_s0)
    release = OilParams().P_air_release if air_release is None else float(air_release)
    t = np.asarray(run.time, float)
    chambers = {}
    for sig, _ in CHAMBERS:
        P = np.asarray(run.signals[sig], float)
        k = int(np.argmin(P))
        chambers[sig] = {"min_Pa": float(P[k]), "t_min_s": float(t[k]),
                         "below_sea_Pa": P_sea - float(P[k]),
                         "above_release_Pa": float(P[k]) - release}
    worst = max(c["below_sea_Pa"] for c in chambers.values())
    lowest = min(c["min_Pa"] for c in chambers.values())
    return PressureCheck(sea_pressure_Pa=P_sea, seal_margin_Pa=float(seal_margin),
                         air_release_Pa=release, chambers=chambers,
                         ingress="ingress risk" if worst > seal_margin else "sealed",
                         air="air release" if lowest < release else "no air release")
