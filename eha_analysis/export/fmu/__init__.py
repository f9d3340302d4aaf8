r"""The plant as an FMI 2.0 Model Exchange FMU (``eha-analysis export-fmu``).

The FMU's equations are printed as C from the one sympy definition
(:func:`eha_analysis.core.model.plant_equations`), with sympy's C99 printer and
common subexpressions, and compiled with the system C compiler into
``binaries/linux64/<modelIdentifier>.so``; the FMI 2.0 headers come from the
installed FMPy package (``fmpy/c-code``) at build time. The FMI calls around the
equations (instance, modes, value references) are a real C file of this package,
``fmi2_model.c``, that includes the generated header ``eha_model.h`` (the printed
equations, the sizes, value references and start values).

Modules: :mod:`.events` (the switches frozen as modes), :mod:`.cprint` (the C printer),
:mod:`.description` (modelDescription.xml), :mod:`.header` (the generated header),
:mod:`.build` (compile, zip, write) and :mod:`.validate` (the library and FMPy's checks);
the units' dimensions come from :mod:`eha_analysis.infra.units`.

Discontinuities are events, so that the integrator of the importing tool sees
a smooth right-hand side between them:

* **Valve** (state event on the switching function ``g`` of
  :func:`~eha_analysis.core.model.valve_switch`: ``P1 - P2``, or ``x2`` in
  ``'direction'`` mode). The valve state is a discrete variable ``valve`` held
  between events: 1 tied to the rod side, 0 to the head side, 2 sliding. The
  derivatives of both positions are ``plant_equations(rod=ROD)`` with ``rod`` 1
  and 0. Where both positions push ``g`` back to zero (``a0 > 0 > a1``, ``a``
  the rate of ``g`` in each position) the FMU slides on ``g = 0`` exactly as the
  project's integrator does (:func:`eha_analysis.core.kernels.sliding_rate`,
  Filippov): the rate is ``lam f1 + (1 - lam) f0`` with ``lam = a0/(a0 - a1)``
  (the compensator flow shared between the chambers so that ``g`` stays 0),
  and it leaves the surface when ``a0`` or ``a1`` reaches zero (event
  indicators ``a0`` and ``-a1`` while sliding). The choice at a crossing is
  that of :func:`eha_analysis.core.kernels.valve_switch_substep`, made from the
  rates ``a1``, ``a0`` rather than from the sign of a ``g`` that is zero to
  within rounding (which would flip the valve back and forth without end).
* **Every other switch in the equations**: each relation of the state or the
  inputs inside a ``Piecewise`` (the end stops ``x1 < 0``, ``x1 > stroke``) and
  each ``Max``/``Min`` of them (written as a ``Piecewise``: the compression-only
  end-stop force, the cross-port relief valves) becomes a Boolean ``mode_k``,
  frozen between events, with the event indicator ``rhs - lhs`` of its relation
  (``-x1`` and ``x1 - stroke`` for the stops: > 0 where the relation holds). At
  an event each is set from the sign of its indicator (at an exact zero, from
  the sign of its rate), so between events the FMU integrates the branch the
  project's plant evaluates there. The relations are found in the sympy
  expressions, not listed here: a new switch in ``model.py`` becomes a new
  event indicator.

An indicator that is exactly zero is reported as +-1e-200 on the side of the
mode the FMU is in: an integrator that ignores a root function starting at zero
(CVode does) then still sees it leave zero for the other side.

Variables: the states (outputs, start values a rest point,
:func:`eha_analysis.simulation.plant.equilibrium_state`), their derivatives,
the inputs ``w, F, d1, d2``, the outputs ``x3, xc_dot`` and the other auxiliary
quantities (:data:`eha_analysis.core.variables.AUX_NAMES`), every numeric
:class:`~eha_analysis.core.params.PlantParams` field as a parameter (unit and
description from its metadata, start value from the parameter set), and
``valve_by_pressure`` (``valve_mode``) as a Boolean. The model structure's
dependencies are read from the sympy expressions. The GUID is derived from
the model description and the C source.
"""

from eha_analysis.export.fmu.build import (
    CFLAGS,
    MODEL_IDENTIFIER,
    PLATFORM,
    FMUInfo,
    build_fmu,
    compile_model,
    export_fmu,
    find_compiler,
    fmi_headers_dir,
    start_point,
)
from eha_analysis.export.fmu.cprint import c_function, equations_c_source
from eha_analysis.export.fmu.description import (
    FIXED_PARAMETERS,
    model_description_xml,
    model_variables,
)
from eha_analysis.export.fmu.events import PlantEquations, plant_equations_for_events
from eha_analysis.export.fmu.header import C_FILE_NAME, HEADER_NAME, c_template, model_header

__all__ = ["CFLAGS", "C_FILE_NAME", "FIXED_PARAMETERS", "HEADER_NAME", "MODEL_IDENTIFIER",
           "PLATFORM", "FMUInfo", "PlantEquations", "build_fmu", "c_function", "c_template",
           "compile_model", "equations_c_source", "export_fmu", "find_compiler",
           "fmi_headers_dir", "model_description_xml", "model_header", "model_variables",
           "plant_equations_for_events", "start_point"]
