r"""The depth study: the actuator from the surface to full ocean depth with the oil's physics.

Sea pressure alone changes nothing in the paper's model: every pressure enters
relative to P_s0 and beta_e, B_m and the leakage coefficients are constants, so
raising P_s0 shifts both chambers and the compensator together
(``tests/test_depth.py`` checks it). What depth does goes through the oil, the
compensator and the controller's model of them, which this study puts in.

The design point: Table 1 is the oil at the paper's depth
----------------------------------------------------------
Table 1's :math:`P_{s0}` = 4.5 MPa is read as the absolute sea pressure; TEOS-10 puts
it at the paper's depth (436 m with the default latitude and profile), where the soaked
oil is at the water's temperature (9.3 °C). Table 1's values are taken to hold there:

* :math:`\beta_e` = 0.70 GPa is the circuit's effective bulk modulus at that pressure and
  temperature: the oil model (with its 0.1 % of free air) gives 1.89 GPa there, so the
  rest of the compliance is put in the circuit's walls (hoses, housings, seals) in
  series with the oil, walls of 1.11 GPa. The walls see the pressure difference across
  them, which the sea pressure does not change, so their compliance is the same at every
  depth; the oil's own modulus rises with the pressure and falls with the temperature.
  (The alternative attributes the whole gap to 15 % of free air at atmospheric
  pressure, which the sea pressure squeezes out: 2.7 to 4.7 times Table 1's modulus at
  depth.)
* :math:`B_m`, :math:`C_i`, :math:`C_e`, :math:`C_p` and :math:`G_v` hold at the oil's
  viscosity there: at another depth the viscous part of :math:`B_m` and the laminar
  coefficients scale with the oil's viscosity over the design point's.

Code: :func:`design_point`, :func:`~eha_analysis.core.oil_anchor.anchor_oil` (``oil.anchor =
"compliance"``, the default, or ``"air"``), ``plant.c_mech``, ``plant.mu_ratio``.

So the depth row at z* is the paper preset, up to the oil's small pressure
dependence within a run and the compensator's spring (below): its Table 2
cells agree with the paper preset's within 2 % (``tests/test_depth.py``).

At each depth
-------------
* the sea's absolute pressure and the water's temperature come from TEOS-10
  and the temperature profile (:mod:`eha_analysis.core.environment`); the
  actuator has soaked, so the oil is at the water's temperature;
* the plant runs with the property models on (``plant.oil_model = 1``,
  :mod:`eha_analysis.core.model`): beta_e of each chamber and of the compensator
  at its absolute pressure, the viscous terms scaled by ``mu_ratio``;
* the compensator's spring relaxes as it empties (``spring_sign = -1``) from the
  overpressure its oil budget leaves after the dive
  (:mod:`eha_analysis.analysis.compensator`: the budget and the plant read x_c and
  the overpressure the same way; ``dp_c0``), so the run starts from the
  compensator's state at that depth;
* the motor's speed and torque limits act in the loop
  (:class:`~eha_analysis.simulation.controllers.TorqueLimit`).

Two controller policies (:data:`POLICIES`):

* fixed: the controllers keep their model of the design point (0.95 times 0.70 GPa,
  0.95 times Table 1's :math:`B_m`), a robustness question; the ratio of the plant's
  bulk modulus to the model's at each depth is compared with the boundary of the
  model-mismatch study;
* scheduled: the controllers' :math:`\beta_e` and :math:`B_m` are the circuit's at that
  depth and temperature (at the chambers' rest pressure), with the paper's 0.95
  mismatch, what a designer would deploy. (The control laws use no leakage coefficient:
  their observers estimate it with the rest of :math:`x_5`.)

Code: :data:`POLICIES`, :attr:`~eha_analysis.core.params.Config.controller_model`,
:mod:`eha_analysis.analysis.beta_ratio`.

Every run is classified (:mod:`eha_analysis.simulation.classify`): motor demand
(energy, power, torques against the ratings) is read only from ``stable`` runs;
a ``limit cycle`` or ``saturated`` run is reported as a finding with its evidence.
Each run's lowest chamber pressures are checked against the sea and the oil's
air-release pressure (:mod:`eha_analysis.analysis.ingress`).

The package's modules, one job each: ``inputs`` (defaults and the checks of the
options), ``design`` (the design point, the plant at a depth), ``result``
(:class:`DepthStudy`), ``rows`` (the pieces: rows, runs, variants, the fixed-ratio
depths) and ``study`` (:func:`depth_study`, the summary).
"""

from eha_analysis.analysis.depth.inputs import (  # noqa: F401
    DEFAULT_CONTROLLERS,
    DEFAULT_DEPTHS,
    LINEAR_POSITION,
    POLICIES,
    RATIO_DEPTH_STEP,
    check_controllers,
    check_depths,
    check_policies,
)
from eha_analysis.analysis.depth.design import (  # noqa: F401
    DesignPoint,
    VALVES,
    config_at_depth,
    design_point,
    friction,
    plant_at_depth,
    rest_modulus,
)
from eha_analysis.analysis.depth.result import (  # noqa: F401
    DepthStudy,
)
from eha_analysis.analysis.depth.rows import (  # noqa: F401
    MOTOR_KEYS,
    VARIANT_DEPTHS,
    depth_row,
    diagnosis_changes,
    fixed_ratio_depths,
    run_row,
    variant_summary,
    variants,
)
from eha_analysis.analysis.depth.study import (  # noqa: F401
    depth_study,
    summary,
)
