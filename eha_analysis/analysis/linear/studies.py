"""Studies over the linearization: Bode data at a point, omega_h and zeta_h along the stroke."""

from __future__ import annotations

from dataclasses import dataclass

import control as ct
import numpy as np

from eha_analysis.analysis.linear.jacobians import closed_form
from eha_analysis.analysis.linear.models import linearize
from eha_analysis.analysis.linear.points import DIRECTIONS, MODELS, check_model
from eha_analysis.core.params import Config

@dataclass
class BodeCurve:
    """Frequency response of one input -> output at one operating point.

    Attributes: position [m], model, direction, omega [rad/s], magnitude
    [output unit per input unit], phase [deg, unwrapped], natural_frequency_rad_s,
    damping.
    """

    position: float
    model: str
    direction: str
    input: str
    output: str
    omega: np.ndarray
    magnitude: np.ndarray
    phase_deg: np.ndarray
    natural_frequency_rad_s: float | None
    damping: float | None


def bode_curve(cfg, position, model_name="control", direction="extend", force=0.0, inp="w",
               out="x1", omega=None) -> BodeCurve:
    """Bode data of input -> output via ``control.frequency_response`` [rad/s, -, deg].

    Parameters
    ----------
    cfg : Config or PlantParams
        Parameters (``cfg.plant`` of a Config).
    position : float
        Piston position x1 [m] of the operating point, inside [0, stroke].
    model_name : str
        'control' (eq. 6, default) or 'full' (:func:`linearize`).
    direction : str
        'extend' (default) or 'retract': the valve branch.
    force : float
        Load force held at the operating point [N] (default 0).
    inp : str
        Input of the linear model (default ``w``, the pump speed; :attr:`LinearModel.inputs`).
    out : str
        Output of the linear model (default ``x1``; :attr:`LinearModel.outputs`).
    omega : array_like, optional
        Frequencies [rad/s] (default: 400 points from 1 to 1e4 rad/s, logarithmic).

    Returns
    -------
    BodeCurve
        Magnitude (scaled units of the linear model), phase [deg, unwrapped], and the
        hydraulic natural frequency and damping of input -> output.

    Examples
    --------
    >>> import eha_analysis as eha
    >>> c = eha.bode_curve(eha.load(), 0.15)
    >>> c.model, round(c.natural_frequency_rad_s, 1)
    ('control', 380.5)
    """
    lm = linearize(cfg, position, direction, model_name, force)
    if omega is None:
        omega = np.logspace(0, 4, 400)
    fr = ct.frequency_response(lm.ss(inp, out, scaled=True), omega)
    mag = np.asarray(fr.magnitude).reshape(-1)
    ph = np.degrees(np.unwrap(np.asarray(fr.phase).reshape(-1)))
    sm = lm.summary(inp, out)
    return BodeCurve(lm.position, model_name, direction, inp, out, np.asarray(omega), mag, ph,
                     sm.natural_frequency_rad_s, sm.damping)


@dataclass
class StrokeStudy:
    """Hydraulic natural frequency and damping versus position for both models and directions.

    Attributes
    ----------
    positions : numpy.ndarray [m]
    rows : list of dict
        position_m, model, direction, natural_frequency_rad_s, damping,
        stiffness_N_m (control model: alpha(x1)), velocity_gain_m_rad
        (w -> x1: steady speed per pump speed), poles (list of complex).
    """

    positions: np.ndarray
    rows: list

    def series(self, model_name, direction, key):
        """Values of ``key`` along the positions for one model and direction."""
        return np.array([r[key] if r[key] is not None else np.nan for r in self.rows
                         if r["model"] == model_name and r["direction"] == direction])


def stroke_study(cfg, positions=None, force=0.0, models=MODELS) -> StrokeStudy:
    """omega_h [rad/s], zeta_h [-], K_h [N/m] of w -> x1 along the stroke [m].

    The ``models`` (default both) and both directions, at rest holding ``force`` [N].

    Parameters
    ----------
    cfg : Config or PlantParams
        Parameters (``cfg.plant`` of a Config).
    positions : array_like, optional
        Piston positions [m] (default: 31 points from 0 to the stroke).
    force : float
        Load force held at every point [N] (default 0).
    models : sequence of str
        'control' (eq. 6) and/or 'full' (default both).

    Returns
    -------
    StrokeStudy

    Examples
    --------
    >>> import eha_analysis as eha
    >>> st = eha.stroke_study(eha.load())
    >>> len(st.positions)
    31
    """
    plant = cfg.plant if isinstance(cfg, Config) else cfg
    if positions is None:
        positions = np.linspace(0.0, plant.stroke, 31)
    models = tuple(check_model(m) for m in models)
    cf = closed_form() if "control" in models else None  # K_h is eq. (6)'s alone
    rows = []
    for mname in models:
        for d in DIRECTIONS:
            for x in positions:
                lm = linearize(plant, float(x), d, mname, force)
                sm = lm.summary("w", "x1")
                rows.append({"position_m": float(x), "model": mname, "direction": d,
                             "natural_frequency_rad_s": sm.natural_frequency_rad_s,
                             "damping": sm.damping,
                             "stiffness_N_m": cf.evaluate(plant, float(x))["stiffness"]
                             if mname == "control" else None,
                             "velocity_gain_m_rad": sm.velocity_gain, "poles": sm.poles})
    return StrokeStudy(np.asarray(positions, float), rows)
