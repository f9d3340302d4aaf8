"""Parameter sets: frozen dataclasses with unit, source and allowed range per field.

Every numeric field is made by :func:`eha_analysis.core.fields.p`: its metadata holds
``unit`` (SI), ``source`` (where the value comes from: *Table 1* of Nie et al. 2022,
*inferred* from the text, or *chosen* by us because the paper is silent) and
``allowed`` (a predicate with a human-readable description). The class docstrings'
attribute tables are generated from that metadata, so the documentation cannot drift
from the values.

Parameter files are TOML (:mod:`eha_analysis.core.paramfile` reads them). Each table
(``[plant]``, ``[mismatch]``, ``[scenario.trajectory]``, ``[scenario.load]``,
``[scenario.d1]``, ``[scenario.d2]``, ``[scenario.shock]``, ``[scenario.onset]``,
``[simulation]``) overrides the keys it names; keys not given keep the preset's value.
Keys are exactly those that ``eha-analysis params --json`` prints.
"""

from __future__ import annotations

import copy
import dataclasses
import difflib
import hashlib
import json
import math
from dataclasses import dataclass, field
from pathlib import Path

# The field factory and the file reading have their own modules; names stay importable here.
from eha_analysis.core.fields import (  # noqa: F401
    _Allowed, allows, anything, between, check_fields, document, merge_overrides, nonnegative,
    one_of, p, plausible, positive, with_overrides)
from eha_analysis.core.fields import check_fields as _check_fields  # noqa: F401
from eha_analysis.core.fields import document as _document  # noqa: F401
from eha_analysis.core.paramfile import (  # noqa: F401
    PRESET_DIR, _exists, _layer, _preset_data, _read_toml, _strip, preset_names, preset_path,
    read_text_file, resolve_file)
from eha_analysis.infra.errors import ParameterError


#: Paper's range for the leakage coefficients L_1, L_2, L_p (section 2.1.3) [m^3/(s Pa)].
PAPER_LEAKAGE_RANGE = (0.0, 2.4e-11)
#: The leakage coefficients' source: inside the paper's range (in the report's units).
LEAKAGE_SOURCE = (f", inside the paper's range, {PAPER_LEAKAGE_RANGE[0] * 1e12:g} to "
                  f"{PAPER_LEAKAGE_RANGE[1] * 1e12:g} cm³/(s MPa)")


T1 = "Table 1"
INF = ("inferred from section 2.1.3 (the range it gives for bulk modulus times area over "
       "volume, 2 to 14 GN/m³)")
CH = "chosen (not given in the paper)"


@document
@dataclass(frozen=True)
class PlantParams:
    """Physical parameters of the underwater EHA (simulation plant, paper section 2.1).

    The piston position x_L is measured from the head end (x_L = 0: fully
    retracted), so V_1 = V_01 + A_1 x_L and V_2 = V_02 - A_2 x_L.
    """

    m_L: float = p(100.0, "kg", T1, "Load inertia.",
                  plausible(0.1, 1e5, "0.1 kg, a bare piston and rod, to 100 t, a heavy press"))
    B_m: float = p(2000.0, "N s/m", T1, "Viscous friction coefficient.",
                  plausible(0.0, 1e6, "0, frictionless, to 500x Table 1's 2000 N s/m"))
    A_1: float = p(2.3758e-3, "m^2", T1, "Head-side piston area.",
                  plausible(1e-6, 1.0, "bores of 1.1 mm to 1.1 m"))
    A_2: float = p(1.76e-3, "m^2", T1, "Rod-side piston area.",
                  plausible(1e-6, 1.0, "annuli of a 1.1 mm to 1.1 m bore"))
    A_e: float = p(14.314e-3, "m^2", T1, "Effective area of the rolling diaphragm.",
                  plausible(1e-5, 10.0, "diaphragms of 3.6 mm to 3.6 m diameter"))
    beta_e: float = p(7.0e8, "Pa", T1, "Effective bulk modulus of the oil.",
                     plausible(1e7, 5e9, "10 MPa, heavily aerated oil, to 5 GPa, above "
                               "de-aerated mineral oil (1.5-2 GPa) and water (2.2 GPa)"))
    P_s0: float = p(4.5e6, "Pa", T1, "Sea (ambient) pressure; 4.5 MPa is about 450 m depth.",
                  plausible(1e4, 1.2e8, "absolute; 0.1 bar to beyond the deepest ocean, 11 km "
                                   "= 1.11e8 Pa (analysis/sensitivity.py MAX_DEPTH)"))
    V_c0: float = p(0.0716, "m^3", T1 + " (the printed value; 71.6 L is large for this "
                    "compensator, see the notes on the paper)",
                    "Compensator oil volume at x_c = 0.",
                  plausible(1e-6, 1.0, "1 mL to 1 m^3 of oil"))
    K_x: float = p(3100.0, "N/m", T1 + " (3.1 N/mm)", "Compensator spring stiffness.",
                 plausible(1.0, 1e7, "1 N/m to 10 kN/mm; Table 1: 3.1 N/mm"))
    D_p: float = p(1.6e-7, "m^3/rad", CH + ": a micro piston pump of about 1 cm³/rev",
                   "Pump displacement (flow per motor angle).",
                   plausible(1e-9, 1e-4, "0.006 to 630 cm^3/rev, micro pumps to large "
                                   "industrial ones; calibrate fits within [1e-8, 1e-5]"))
    V_01: float = p(1.1879e-4, "m^3", INF + ": the head side at the upper end of that range "
                    "when fully retracted",
                    "Head-side chamber volume at x_L = 0 (dead volume incl. lines).",
                    plausible(1e-7, 1.0, "0.1 mL to 1 m^3"))
    V_02: float = p(6.16e-4, "m^3", INF + ": the rod side at the lower end of that range "
                    "when fully retracted",
                    "Rod-side chamber volume at x_L = 0.",
                    plausible(1e-7, 1.0, "0.1 mL to 1 m^3"))
    stroke: float = p(0.3, "m", INF + ": both chambers' ranges span 300 mm of stroke",
                    "Cylinder stroke.",
                    plausible(1e-3, 10.0, "1 mm to 10 m"))
    C_i: float = p(1.0e-13, "m^3/(s Pa)", CH + LEAKAGE_SOURCE,
                   "Internal (cross-piston) leakage coefficient, flow C_i (P_1 - P_2) from 1 to 2.",
                   plausible(0.0, 1e-9, "up to 40x the paper's 2.4e-11"))
    C_e: float = p(1.0e-14, "m^3/(s Pa)", CH + LEAKAGE_SOURCE,
                   "External leakage coefficient of each chamber to the sea, C_e (P_j - P_s0).",
                   plausible(0.0, 1e-9, "up to 40x the paper's 2.4e-11"))
    C_p: float = p(1.0e-13, "m^3/(s Pa)", CH + LEAKAGE_SOURCE,
                   "Pump internal leakage coefficient, L_p = C_p (P_1 - P_2).",
                   plausible(0.0, 1e-9, "up to 40x the paper's 2.4e-11"))
    G_v: float = p(5.0e-10, "m^3/(s Pa)", CH + ": 500 cm³/(s MPa), an open pilot-operated "
                   "valve",
                   "Conductance of the pressure-operated valve between compensator and "
                   "the connected chamber (laminar: Q_c = G_v (P_c - P_low)).",
                   plausible(1e-14, 1e-4, "a nearly closed pilot, 1e-14, to 1e-4 (10 m^3/s "
                                    "per bar), 1e4 to 1e5x the default each way"))
    valve_mode: str = p("pressure", "-", CH + " (Figure 2: valve opened by differential pressure)",
                        "Which chamber the compensator is tied to: 'pressure' = the chamber "
                        "with the lower pressure (rod side when P_1 >= P_2); 'direction' = "
                        "the paper's eqs. (3)-(4) literally (rod side when x_L-dot >= 0).",
                        one_of("pressure", "direction"))
    dP_relief: float = p(2.1e7, "Pa", CH + ": 21 MPa cross-port relief valves",
                         "Cracking pressure difference of the cross-port relief valves.",
                         plausible(1e4, 1e8, "0.1 bar to 1000 bar"))
    G_relief: float = p(1.0e-9, "m^3/(s Pa)", CH,
                        "Relief valve conductance beyond cracking, Q_r = G_relief (|dP| - dP_relief).",
                        plausible(1e-14, 1e-4, "as G_v"))
    k_stop: float = p(1.0e8, "N/m", CH, "End-stop contact stiffness at x_L = 0 and x_L = stroke.",
                      plausible(1e3, 1e12, "1 N/mm, a rubber bumper, to 1e12 N/m, steel on "
                                "steel"))
    c_stop: float = p(1.0e5, "N s/m", CH, "End-stop contact damping (compression only).",
                      plausible(0.0, 1e9, "0 to 1e4x the default"))
    # ---- deep-sea property models (core/model.py "Oil properties"). Off in the
    # paper preset: beta_e, B_m, C_i, C_e, C_p and G_v are then Table 1's constants.
    oil_model: float = p(0.0, "-", CH + ": off, the paper's constant bulk modulus and viscous "
                         "terms",
                         "1: beta_e of each chamber and of the compensator from the oil model "
                         "at its absolute pressure, B_m's viscous part and the laminar leakages "
                         "scaled with the oil's viscosity (mu_ratio); 0: Table 1's constants.",
                         one_of(0.0, 1.0))
    K_oil: float = p(1.6e9, "Pa", "the oil model: the default ISO VG 32 oil at 40 °C (the depth "
                     "study sets it at the water temperature)",
                     "Isothermal secant bulk modulus of the pure oil at atmospheric pressure "
                     "and the oil's temperature (used when oil_model = 1).",
                     between(5.0e8, 5.0e9))
    m_K: float = p(5.6, "-", "Hayward (1967)", "Pressure coefficient of the oil's "
                   "secant bulk modulus K_s = K_oil + m_K (P - P_atm) (oil_model = 1).",
                   between(0.0, 20.0))
    X_air: float = p(0.001, "-", "the oil model's default: 0.1 % free air at atmospheric "
                     "pressure",
                     "Entrained (free) air volume fraction at atmospheric pressure "
                     "(oil_model = 1).", between(0.0, 0.2))
    n_air: float = p(1.0, "-", "the oil model's default: isothermal", "Polytropic exponent of "
                     "the "
                     "free air (oil_model = 1).", between(1.0, 1.4))
    P_atm: float = p(101325.0, "Pa", "ISO 2533 standard atmosphere", "Atmospheric pressure at "
                     "which X_air is given (oil_model = 1).")
    mu_ratio: float = p(1.0, "-", CH + ": 1, the oil at the design point (the paper's depth), "
                        "where Table 1's friction and leakage coefficients hold",
                        "Oil viscosity at the operating conditions / at the design point "
                        "(oil_model = 1): the laminar coefficients C_i, C_e, C_p, G_v are divided "
                        "by it, B_m's viscous part multiplied.", between(1e-3, 1e4))
    f_visc: float = p(0.5, "-", CH + ": half of Table 1's friction is taken as viscous shear in the "
                      "seal and guide clearances, half as seal friction that does not scale "
                      "with viscosity (the paper does not split it)",
                      "Viscous fraction of B_m: B_m (1 - f_visc + f_visc mu_ratio) when "
                      "oil_model = 1.", between(0.0, 1.0))
    c_mech: float = p(0.0, "1/Pa", CH + ": 0, rigid; the depth study sets it so that the "
                      "circuit's effective bulk modulus is Table 1's at the paper's design "
                      "point",
                      "Mechanical compliance of the circuit (hoses, housings, seals) per unit "
                      "volume, in series with the oil's: 1/beta = 1/beta_oil + c_mech "
                      "(oil_model = 1). It sees the pressure difference across the walls, "
                      "which the sea pressure does not change.", between(0.0, 1.0e-8))
    # ---- the compensator's spring law (core/model.py "Compensator"). The paper preset keeps
    # the paper's static relation P_c = P_s0 + K_x x_c / A_e.
    spring_sign: float = p(1.0, "-", CH + ": +1, the paper's static relation of the "
                           "compensator (its overpressure grows as it empties)",
                           "Sign of the spring term of the compensator's static relation "
                           "P_c = P_s0 + dp_c0 + spring_sign K_x x_c / A_e, x_c expelling oil: "
                           "+1 the paper's (the overpressure rises as the compensator empties, "
                           "a negative stiffness); -1 a spring that relaxes as it empties "
                           "(physical; the depth study's).", one_of(1.0, -1.0))
    dp_c0: float = p(0.0, "Pa", CH + ": 0, the paper's compensator at the sea pressure when "
                     "full",
                     "Compensator overpressure over the sea at x_c = 0 (the spring's force on "
                     "the diaphragm there over A_e).", plausible(0.0, 1e6, "up to 10 bar"))

    def __post_init__(self):
        check_fields(self, "plant")
        if self.A_2 >= self.A_1:
            raise ParameterError(f"plant.A_2 = {self.A_2!r}: must be smaller than plant.A_1 = "
                                 f"{self.A_1!r} (single-rod cylinder, m^2)")
        v2_end = self.V_02 - self.A_2 * self.stroke
        if v2_end <= 0:
            raise ParameterError(
                f"plant.V_02 = {self.V_02!r}: the rod-side volume V_02 - A_2*stroke = {v2_end:.4g} "
                f"m^3 must stay > 0 over the stroke (m^3)")

    def V1(self, x1):
        """Head-side volume V_1 = V_01 + A_1 x_1 [m^3]."""
        return self.V_01 + self.A_1 * x1

    def V2(self, x1):
        """Rod-side volume V_2 = V_02 - A_2 x_1 [m^3]."""
        return self.V_02 - self.A_2 * x1


@document
@dataclass(frozen=True)
class MismatchParams:
    """How the controller's and observers' model copy differs from the plant (section 3.1)."""

    beta_e_factor: float = p(0.95, "-", "section 3.1", "Model bulk modulus / plant bulk modulus.",
                             plausible(0.1, 10.0, "a model 10x off either way"))
    B_m_factor: float = p(0.95, "-", "section 3.1", "Model friction / plant friction.",
                          plausible(0.0, 10.0, "0, no friction modelled, to 10x"))

    def __post_init__(self):
        check_fields(self, "mismatch")


#: Why a move lasts at least 1 ms: the reference's jerk divides by T^3 (1e-300 s gave 0).
MOVE = "a move of at least one 1 ms sample, at most about 11 days"


@document
@dataclass(frozen=True)
class TrajectoryParams:
    r"""Desired trajectory: rest, smooth extension, rest, smooth retraction (Figure 3).

    Each move is a 7th-order polynomial with zero velocity, acceleration and
    jerk at both ends, so :math:`x_{1d}` has continuous derivatives up to the third
    (backstepping needs its third derivative).
    """

    x_start: float = p(0.05, "m", CH + " (Figure 3 only described)",
                       "Position at rest before the extension and after the retraction.",
                       nonnegative())
    x_end: float = p(0.25, "m", CH, "Position reached by the extension.", nonnegative())
    t_extend: float = p(1.0, "s", CH, "Start time of the extension.", nonnegative())
    T_extend: float = p(12.0, "s", CH + " (extension ends before the load switch at 15 s)",
                        "Duration of the extension.", plausible(1e-3, 1e6, MOVE))
    t_retract: float = p(16.0, "s", CH, "Start time of the retraction.", nonnegative())
    T_retract: float = p(12.0, "s", CH, "Duration of the retraction.",
                         plausible(1e-3, 1e6, MOVE))

    def __post_init__(self):
        check_fields(self, "scenario.trajectory")
        if self.t_retract < self.t_extend + self.T_extend:
            raise ParameterError(
                f"scenario.trajectory.t_retract = {self.t_retract!r}: must be >= t_extend + "
                f"T_extend = {self.t_extend + self.T_extend:g} (s); the moves may not overlap")


@document
@dataclass(frozen=True)
class LoadParams:
    """External load F(t) of section 3.1, entering the force balance eq. (1) as -F(t).

    F(t) = amplitude (1 - exp(-rate (t - t_on)^3)) for t < t_switch and
    amplitude (1 - exp(-rate (t - t_switch)^3)) after; F jumps at t_switch.
    """

    amplitude: float = p(200.0, "N", "section 3.1", "Load amplitude (0 switches the load off).",
                         anything())
    rate: float = p(0.1, "1/s^3", "section 3.1", "Rise coefficient of the cubic exponent.",
                    nonnegative())
    t_on: float = p(1.0, "s", "section 3.1", "Time shift of the first segment.", anything())
    t_switch: float = p(15.0, "s", "section 3.1", "Time of the jump to the second segment.",
                        nonnegative())

    def __post_init__(self):
        check_fields(self, "scenario.load")


@document
@dataclass(frozen=True)
class D1Params:
    r"""Model-mismatch force Delta d~_1 = amplitude sin(omega (t - t0)) (section 3.1).

    Our choice (the paper does not say where it enters): an additional force in
    the force balance, :math:`m_L \ddot{x}_L = x_3 - B_m \dot{x}_L - F(t) -
    \Delta\tilde{d}_1(t)`.
    """

    amplitude: float = p(20.0, "N", "section 3.1", "Amplitude (0 switches it off).", anything())
    omega: float = p(1.0, "rad/s", "section 3.1", "Angular frequency.", nonnegative())
    t0: float = p(1.0, "s", "section 3.1", "Time shift.", anything())

    def __post_init__(self):
        check_fields(self, "scenario.d1")


@document
@dataclass(frozen=True)
class D2Params:
    r"""Model-mismatch load-force rate Delta d~_2 (section 3.1).

    Delta d~_2 = offset + amplitude exp(-decay (t - t0)) sin(omega t). Our choice:
    it enters the load-pressure dynamics so that :math:`\dot{x}_3` gains exactly
    :math:`\Delta\tilde{d}_2`, split equally between the chambers: :math:`\dot{P}_1`
    gains :math:`\Delta\tilde{d}_2/(2 A_1)` and :math:`\dot{P}_2` loses
    :math:`\Delta\tilde{d}_2/(2 A_2)`.
    """

    offset: float = p(100.0, "N/s", "section 3.1", "Constant part.", anything())
    amplitude: float = p(1000.0, "N/s", "section 3.1", "Amplitude of the decaying sine.",
                         anything())
    decay: float = p(0.1, "1/s", "section 3.1", "Decay rate.", nonnegative())
    t0: float = p(1.0, "s", "section 3.1", "Time shift of the decay.", anything())
    omega: float = p(1.0, "rad/s", "section 3.1", "Angular frequency.", nonnegative())

    def __post_init__(self):
        check_fields(self, "scenario.d2")


@document
@dataclass(frozen=True)
class ShockParams:
    r"""Shock disturbance at 20 s (section 3.2, Figure 5), added to Delta d~_2.

    A half-sine pulse of the load-force rate (the channel of :math:`\dot{x}_3`) over
    its duration. Its size is not given in the paper; ours changes the load force by
    :math:`2/\pi` times its amplitude times its duration (about 640 N) if nothing
    counteracts it.
    """

    enabled: bool = p(True, "-", "section 3.2", "Whether the shock is applied.", one_of(True, False))
    time: float = p(20.0, "s", "section 3.2", "Start of the pulse.", nonnegative())
    amplitude: float = p(2.0e4, "N/s", CH, "Peak of the pulse.", anything())
    duration: float = p(0.05, "s", CH, "Length of the pulse.")

    def __post_init__(self):
        check_fields(self, "scenario.shock")


@document
@dataclass(frozen=True)
class OnsetParams:
    r"""When the load F(t) and the mismatch terms Delta d~_1, Delta d~_2 begin (section 3.1).

    Our choice: they begin with the move, at 1 s, and are zero before. The paper
    writes all three with a shift :math:`(t - 1)`, as functions that start at 1 s: its
    load :math:`200 (1 - e^{-0.1 (t - 1)^{3}})` is zero at 1 s with zero slope and
    curvature, and its second segment restarts the same way at the step time
    :math:`(t - 15)`; :math:`\Delta\tilde{d}_1 = 20 \sin(t - 1)` is zero at 1 s.
    Read literally from :math:`t = 0` the load is -21 N at rest and pulls the plant
    towards zero load before the trajectory moves, where the pressure-operated valve
    moves the compensator flow from side to side: C2 without its robust terms then
    sets its largest error at 0.26 s, before the move (measured). With this choice the
    plant starts at rest with :math:`P_1 = P_2 = P_{s0}` and every controller stays
    exactly at :math:`z_1 = 0` until the move. :math:`\Delta\tilde{d}_2` jumps from 0
    to :math:`100 + 1000 \sin 1` = 941 N/s at the onset (a step in the load-force
    rate, not in the force); the plant's integrator locates it like the load step.

    (``time = 0`` reads the formulas literally; ``table2 --explain`` measures both,
    ``tests/test_scenario.py`` pins the rest before the move.)
    """

    time: float = p(1.0, "s", CH + " (the paper's shifts by one second; 0 reads the formulas "
                    "from the start of the run)",
                    "Time before which F, Delta d~_1 and Delta d~_2 are zero (the shock at "
                    "20 s is not affected).", nonnegative())

    def __post_init__(self):
        check_fields(self, "scenario.onset")


@dataclass(frozen=True)
class ScenarioParams:
    """The paper's scenario: trajectory, load, model-mismatch terms and shock."""

    trajectory: TrajectoryParams = field(default_factory=TrajectoryParams)
    load: LoadParams = field(default_factory=LoadParams)
    d1: D1Params = field(default_factory=D1Params)
    d2: D2Params = field(default_factory=D2Params)
    shock: ShockParams = field(default_factory=ShockParams)
    onset: OnsetParams = field(default_factory=OnsetParams)


@document
@dataclass(frozen=True)
class SimulationParams:
    """Sampled-data simulation settings (section 3.1: fixed step 1 ms)."""

    dt: float = p(1.0e-3, "s", "section 3.1", "Controller/observer sample time (zero-order hold).",
                  plausible(1e-7, 1.0, "10 MHz to 1 Hz sampling; the work a run needs is "
                            "estimated before it starts, infra/budget.py"))
    substeps: float = p(2, "-", CH + ": the Table 2 metrics within 0.004 % of those with 160 "
                        "sub-steps (C1-high)",
                        "RK4 sub-steps of the plant per sample (valve switches and the load "
                        "jump are located inside them).", between(1, 10000))
    duration: float = p(30.0, "s", "section 3.1", "Length of a run.")

    def __post_init__(self):
        check_fields(self, "simulation")
        if self.substeps != int(self.substeps):
            raise ParameterError(f"simulation.substeps = {self.substeps!r}: must be a whole number")
        object.__setattr__(self, "substeps", int(self.substeps))


@dataclass(frozen=True)
class Config:
    """A complete, validated parameter set: plant, model mismatch, scenario, simulation.

    Parameters
    ----------
    plant : PlantParams
        The plant (Table 1 and the values the paper omits; default: the paper preset's).
    mismatch : MismatchParams
        The controller model copy's factors on beta_e and B_m (section 3.1).
    scenario : ScenarioParams
        Trajectory, load, mismatch terms, shock and onset (section 3.1).
    simulation : SimulationParams
        Sample time, duration and the plant's RK4 sub-steps.

    Examples
    --------
    >>> import eha_analysis as eha
    >>> cfg = eha.Config()
    >>> cfg.with_overrides({"plant": {"K_x": 6200.0}}).plant.K_x
    6200.0
    """

    plant: PlantParams = field(default_factory=PlantParams)
    mismatch: MismatchParams = field(default_factory=MismatchParams)
    scenario: ScenarioParams = field(default_factory=ScenarioParams)
    simulation: SimulationParams = field(default_factory=SimulationParams)

    def __post_init__(self):
        tr, st = self.scenario.trajectory, self.plant.stroke
        for key in ("x_start", "x_end"):
            v = getattr(tr, key)
            if not 0.0 <= v <= st:
                raise ParameterError(
                    f"scenario.trajectory.{key} = {v!r}: the trajectory must stay inside the "
                    f"stroke [0, {st:g}] m (plant.stroke)")
        end = tr.t_retract + tr.T_retract
        if end > self.simulation.duration:
            raise ParameterError(
                f"scenario.trajectory.T_retract = {tr.T_retract!r}: the retraction ends at "
                f"{end:g} s, after simulation.duration = {self.simulation.duration:g} s")

    def run_duration(self, duration=None, option="duration") -> float:
        """Length [s] of a run: ``duration`` checked, or the whole scenario if None.

        A run covers at least one sample (simulation.dt) and at most
        simulation.duration; the error names ``option`` and the allowed range.

        Parameters
        ----------
        duration : float, optional
            Run length [s] (None: ``simulation.duration``).
        option : str
            How the error names the value (``duration``, ``--duration``).
        """
        dt, T = self.simulation.dt, self.simulation.duration
        if duration is None:
            return T
        shown = f"{option} {duration!r}" if option.startswith("--") else f"{option} = {duration!r}"
        if isinstance(duration, bool) or not isinstance(duration, (int, float)) \
                or not math.isfinite(duration) or not (dt <= duration <= T):
            raise ParameterError(f"{shown}: must be in [{dt:g}, {T:g}] s (at least one sample "
                                 f"of simulation.dt, at most simulation.duration)")
        return float(duration)

    @property
    def controller_model(self) -> PlantParams:
        """The controller's and observers' model copy: beta_e and B_m scaled (section 3.1)."""
        # oil_model = 0: the copy keeps constant beta_e and B_m at any depth (the depth study
        # schedules them through the mismatch factors)
        # a derived copy, not a parameter set: the plant's ranges do not apply to it (a
        # plant at the bottom of beta_e's range gets a model copy 5 % below it)
        cm = copy.copy(self.plant)
        for key, value in (("beta_e", self.plant.beta_e * self.mismatch.beta_e_factor),
                           ("B_m", self.plant.B_m * self.mismatch.B_m_factor),
                           ("oil_model", 0.0)):
            object.__setattr__(cm, key, value)
        return cm

    def to_dict(self) -> dict:
        """Plain nested dict with the TOML/JSON keys (plus ``controller_model``)."""
        d = {"plant": dataclasses.asdict(self.plant),
             "controller_model": dataclasses.asdict(self.controller_model),
             "mismatch": dataclasses.asdict(self.mismatch),
             "scenario": dataclasses.asdict(self.scenario),
             "simulation": dataclasses.asdict(self.simulation)}
        return d

    def digest(self) -> str:
        """Short SHA-256 of the parameter set (for provenance)."""
        text = json.dumps(self.to_dict(), sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    def replace(self, **tables) -> "Config":
        """New config with whole tables replaced, e.g. ``cfg.replace(plant=new_plant)``.

        Parameters
        ----------
        **tables
            ``plant``, ``mismatch``, ``scenario`` or ``simulation``: the new table.
        """
        return dataclasses.replace(self, **tables)

    def with_overrides(self, overrides: dict) -> "Config":
        """New config with a nested ``{table: {key: value}}`` mapping applied (validated).

        Parameters
        ----------
        overrides : dict
            ``{table: {key: value}}`` with the TOML/JSON keys (``params --json``); errors
            name the field, the value and what is allowed.
        """
        return _apply(self, overrides)


def _apply(cfg: Config, overrides: dict) -> Config:
    if not isinstance(overrides, dict):
        raise ParameterError(f"parameter overrides must be a table, got {overrides!r}")
    changes = {}
    tables = [f.name for f in dataclasses.fields(cfg)]
    for table, value in overrides.items():
        if table == "controller_model":
            raise ParameterError("controller_model: derived from [plant] and [mismatch]; set "
                                 "mismatch.beta_e_factor / mismatch.B_m_factor instead")
        if table not in tables:
            hint = difflib.get_close_matches(table, tables, n=1, cutoff=0.5)
            tip = f"; did you mean '[{hint[0]}]'?" if hint else ""
            raise ParameterError(f"[{table}]: unknown table{tip} (allowed: {', '.join(tables)})")
        changes[table] = merge_overrides(getattr(cfg, table), value, table)
    return dataclasses.replace(cfg, **changes)


def load_config(path: str | Path | None = None, preset: str = "paper",
                extra_tables: tuple[str, ...] = ()) -> tuple[Config, dict]:
    """Resolve a parameter set: a preset, then the TOML file's overrides.

    Parameters
    ----------
    path : str or Path, optional
        TOML file with any of the tables listed in the module docstring, or
        the name of a preset (:func:`preset_names`, e.g. ``paper-calibrated``)
        when no file of that name exists. A file may start from a preset with
        a top-level ``preset = "NAME"`` key. A ``[calibration]`` table
        (written by ``eha-analysis calibrate``) describes the file and is not
        read as parameters.
    preset : str
        Name of the preset to start from (``paper``).
    extra_tables : tuple of str
        Further top-level tables a caller (a study) reads itself; they are
        returned untouched instead of being rejected as unknown.

    Returns
    -------
    config : Config
    extra : dict
        The raw contents of ``extra_tables`` found in the file.
    """
    data, extra = resolve_file(path, preset, extra_tables)
    return _apply(Config(), data), extra


def load(source=None) -> Config:
    """The parameter set of a preset name or a TOML file (default: the paper preset).

    Parameters
    ----------
    source : str or Path, optional
        A preset shipped with the package (:func:`preset_names`: ``"paper"``,
        ``"paper-calibrated"``) or a TOML file of overrides (tables ``[plant]``,
        ``[mismatch]``, ``[scenario.*]``, ``[simulation]``).

    Returns
    -------
    Config
        Validated; an error names the field, the value and what is allowed.

    Examples
    --------
    >>> import eha_analysis as eha
    >>> cfg = eha.load("paper-calibrated")
    >>> f"{cfg.plant.D_p:.3g}"
    '9.81e-07'
    """
    return load_config(source)[0]


def paper_config() -> Config:
    """The paper preset (Table 1 plus our documented choices)."""
    return Config()
