r"""The model equations, written once (paper section 2.1, eqs. (1)-(6)).

Everything that simulates, linearizes or compiles the EHA starts from the
sympy expressions built here. This module is sympy only: the numeric functions are
printed from these expressions and assembled by :mod:`eha_analysis.core.generated`.

Simulation plant (states ``x1, x2, P1, P2, xc``; inputs ``w, F, d1, d2``)
---------------------------------------------------------------------------
.. math::

   m_L \ddot x_L &= (P_1 - P_{s0})A_1 - (P_2 - P_{s0})A_2 - B_m \dot x_L - F - \tilde d_1
                   + F_{stop}                                           && (1)\\
   \frac{V_1}{\beta_e}\dot P_1 &= -A_1 \dot x_L + Q_p + (1-s) Q_c + L_1
                   + \frac{V_1}{\beta_e}\frac{\tilde d_2}{2A_1}          && (2)\\
   \frac{V_2}{\beta_e}\dot P_2 &=  A_2 \dot x_L - Q_p + s\,Q_c + L_2
                   - \frac{V_2}{\beta_e}\frac{\tilde d_2}{2A_2}          && (2)\\
   Q_p &= D_p w - L_p, \quad Q_c = G_v\,(P_c - P_{low})                  && (3)\text{-}(4)\\
   Q_c &= A_e \dot x_c - \frac{V_c}{\beta_e}\dot P_c,\quad
   P_c = P_{s0} + \Delta p_{c0} + \sigma\frac{K_x x_c}{A_e},\quad V_c = V_{c0} - A_e x_c
                                                                        && (5)

with :math:`V_1 = V_{01} + A_1 x_L`, :math:`V_2 = V_{02} - A_2 x_L`,
leakages :math:`L_1 = -C_i(P_1-P_2) - Q_r - C_e(P_1-P_{s0})`,
:math:`L_2 = C_i(P_1-P_2) + Q_r - C_e(P_2-P_{s0})`, :math:`L_p = C_p(P_1-P_2)`, where
:math:`Q_r` is the flow of the cross-port relief valves (zero below ``dP_relief``).

Conventions we chose where the paper is silent or inconsistent (the notes on the paper,
docs/paper-notes.md, "Plant equations"; the report's table of deviations reads these
bullets):

* :math:`x_c` is the diaphragm displacement that *expels* oil, so :math:`Q_c` is the
  flow from the compensator into the circuit: positive when extending (the rod side
  must be topped up by :math:`(A_1 - A_2)\dot{x}_L`), negative when retracting. With
  this sign the paper's eq. (5) is exact continuity and its :math:`\gamma` follows.
* The compensator is massless: the paper's static relation
  :math:`P_c A_e = P_{s0} A_e + K_x x_c` holds at all times, so eq. (5) gives
  :math:`\dot{x}_c = Q_c / (A_e - V_c K_x / (\beta_e A_e))`. With :math:`x_c`
  expelling oil this relation makes :math:`P_c` rise as the compensator empties; with
  leakage, the linearized plant then has a very slow, slightly unstable
  compensator-level mode (time constants of hours). The paper's runs keep the paper's
  relation, from which its :math:`\gamma` is derived (spring sign +1, no preload). The
  depth study uses the physical one, a spring that relaxes as the compensator empties
  from the overpressure its oil budget leaves (spring sign -1, a preload; the
  compensator budget evaluates this same relation).
* The pressure-operated valve of Figure 2 ties the compensator to the chamber of lower
  pressure (:math:`s = 1`, the rod side, when :math:`P_1 \geq P_2`); the valve mode
  "direction" follows the paper's eqs. (3)-(4) literally (the rod side when
  :math:`\dot{x}_L \geq 0`). Its flow is laminar with conductance :math:`G_v`.
* The valve switches instantly. Where both of its positions push :math:`P_1 - P_2`
  back to zero (tied to the lower chamber, the compensator raises it above the other),
  a real valve chatters; we take the limit of infinitely fast chattering, sliding
  (Filippov): :math:`P_1 = P_2` is held and the compensator flow is shared between the
  chambers so that it stays held. The plant's integrator locates each switch of the
  valve and the input jumps (the load step, the onset of :math:`\Delta\tilde{d}_2`)
  inside its RK4 sub-step, so the solution converges at fourth order in the step
  instead of first.
* External leakage leaves the circuit (to the sea); internal and pump leakage flow
  from chamber 1 to chamber 2.
* End stops at both ends of the stroke are a compression-only spring-damper
  :math:`F_s`; cross-port relief valves (not in the paper) cap the pressure difference
  when the pump drives the piston into a stop.

Code: :mod:`eha_analysis.core.kernels` (the RK4 integrator; ``tests/test_integrator.py``,
``benchmarks/accuracy.py``), ``spring_sign`` / ``dp_c0`` (the spring law),
``valve_mode``, :mod:`eha_analysis.analysis.compensator`.

Oil properties at depth (``plant.oil_model = 1``)
-------------------------------------------------
With ``oil_model = 0`` (the paper preset, and every preset shipped) the plant is the
paper's: beta_e, B_m, C_i, C_e, C_p and G_v are Table 1's constants. The switch
enters as ``c + oil_model (f - c)`` and ``1 + oil_model (r - 1)``, so with 0 every
expression evaluates to the constant exactly in floating point and every result is
bitwise unchanged (``tests/test_engine.py``, ``tests/test_closedloop.py``). With 1:

* **beta_e per chamber** from its absolute pressure, :func:`bulk_modulus`
  (:func:`oil_bulk_modulus`: the model of :mod:`eha_analysis.core.oil`, Hayward's
  secant modulus of the pure oil with free air compressed polytropically, the oil's
  modulus ``K_oil`` at the water temperature set by :mod:`eha_analysis.analysis.depth`,
  and the circuit's walls in series, ``1/beta = 1/beta_oil + c_mech``):
  ``V_j / beta_e(P_j) P_j' = ...`` in eq. (2) (the tangent modulus, which is what the
  continuity equation needs), and in eq. (5) the compensator's oil at ``beta_e(P_c)``.
  The pressures are absolute (P_s0 is the absolute sea pressure).
* **viscosity**: ``mu_ratio`` is the oil's dynamic viscosity at the operating
  conditions over that at the design point where Table 1's values hold (the paper's
  depth, :func:`eha_analysis.analysis.depth.design_point`; our choice). The laminar coefficients C_i, C_e, C_p and G_v
  are divided by it (laminar gap and valve flow ~ 1/mu); of B_m the fraction
  ``f_visc`` (0.5, our choice: the paper does not split its friction; half is taken
  as viscous shear in the seal and guide clearances, half as seal friction that does
  not scale with viscosity) is multiplied by it, :func:`friction`. The viscosity is
  evaluated at the water temperature and the sea pressure, not per chamber: the
  chambers' few MPa over the sea change it by exp(alpha_p dP) < 1.1 (Barus).
* The relief valves (orifice flow) and the end stops are not scaled.
* Eq. (6) below and the controllers' model copy keep a constant beta_e and B_m
  (:attr:`~eha_analysis.core.params.Config.controller_model` sets ``oil_model = 0``):
  Table 1's, or the oil's at the depth when the depth study schedules them.

Control-oriented model, eq. (6)
-------------------------------
With :math:`x_3 = (P_1-P_{s0})A_1 - (P_2-P_{s0})A_2`:

.. math::

   \dot x_3 = -\alpha(x_1) x_2 + \beta(x_1) D_p w - \gamma + \varphi (+\tilde d_2),\quad
   \alpha = \beta_e\Big(\frac{A_1^2}{V_1}+\frac{A_2^2}{V_2}\Big),\quad
   \beta = \beta_e\Big(\frac{A_1}{V_1}+\frac{A_2}{V_2}\Big)

   \gamma = \begin{cases}
     \big(\frac{\beta_e A_2 A_e}{V_2} - \frac{V_c A_2 K_x}{V_2 A_e}\big)\dot x_c & s = 1\\
     -\big(\frac{\beta_e A_1 A_e}{V_1} - \frac{V_c A_1 K_x}{V_1 A_e}\big)\dot x_c & s = 0
   \end{cases}

   \varphi = L_1\frac{\beta_e A_1}{V_1} - L_2\frac{\beta_e A_2}{V_2}
             - L_p\Big(\frac{\beta_e A_1}{V_1}+\frac{\beta_e A_2}{V_2}\Big)

The paper prints :math:`\gamma` without the factor :math:`\dot{x}_c` (dimensionally it
must be there; the notes on the paper, "Plant equations" M4) and selects the branch by the
sign of :math:`\dot{x}_L`; ours takes the branch :math:`s` explicitly, so it can be
evaluated with the plant's valve state or with the paper's direction rule.
"""

from __future__ import annotations

import sympy as sp

from eha_analysis.core import variables
from eha_analysis.core.params import PlantParams
from eha_analysis.core.variables import (  # noqa: F401
    AUX_DOCS,
    AUX_NAMES,
    AUX_UNITS,
    INPUT_DOCS,
    INPUT_NAMES,
    INPUT_UNITS,
    PARAM_NAMES,
    STATE_DOCS,
    STATE_NAMES,
    STATE_UNITS,
    param_vector,
)

# ----------------------------------------------------------------------------- symbols
X = sp.symbols(STATE_NAMES, real=True)
U = sp.symbols(INPUT_NAMES, real=True)
P = sp.symbols(PARAM_NAMES, real=True)
SYM = dict(zip(STATE_NAMES + INPUT_NAMES + PARAM_NAMES, X + U + P))


def param_subs(pp: PlantParams) -> dict:
    """Substitution dict symbol -> value for a parameter set."""
    return dict(zip(P, param_vector(pp)))


# ----------------------------------------------------------------------------- pieces
def volumes(x1, s=SYM):
    """Chamber volumes V_1, V_2 [m^3]."""
    return s["V_01"] + s["A_1"] * x1, s["V_02"] - s["A_2"] * x1


def load_force_x3(P1, P2, s=SYM):
    """x_3 = (P_1 - P_s0) A_1 - (P_2 - P_s0) A_2 [N] (:func:`variables.load_force_x3`)."""
    return variables.load_force_x3(P1, P2, s["P_s0"], s["A_1"], s["A_2"])


def relief_flow(P1, P2, s=SYM):
    """Cross-port relief valve flow from chamber 1 to 2 [m^3/s] (zero below cracking)."""
    dP = P1 - P2
    return s["G_relief"] * (sp.Max(0, dP - s["dP_relief"]) - sp.Max(0, -dP - s["dP_relief"]))


def leakages(P1, P2, s=SYM):
    """Chamber leakages L_1, L_2 (into the chamber), pump leakage L_p, external total [m^3/s].

    L_1 and L_2 include the cross-port relief flow, so eq. (6)'s phi covers it. The
    laminar coefficients C_i, C_e, C_p are divided by :func:`viscosity_factor` (exactly 1
    with the property models off).
    """
    vf = viscosity_factor(s)
    Li = s["C_i"] / vf * (P1 - P2) + relief_flow(P1, P2, s)
    Le1 = s["C_e"] / vf * (P1 - s["P_s0"])
    Le2 = s["C_e"] / vf * (P2 - s["P_s0"])
    return -Li - Le1, Li - Le2, s["C_p"] / vf * (P1 - P2), Le1 + Le2


# ----------------------------------------------------------------------------- oil properties
#: Lowest absolute pressure [Pa] at which the oil model is evaluated (a chamber that
#: cavitates in a transient would give the free air an infinite compliance at P <= 0).
P_OIL_FLOOR = 1.0e3


def oil_bulk_modulus(P, s=SYM):
    """Effective tangent bulk modulus of the oil with free air at absolute pressure P [Pa].

    The model of :func:`eha_analysis.core.oil.effective_bulk_modulus` written in sympy
    (Hayward's linear secant modulus K_s = K_oil + m_K dP, its exact tangent
    K_t = (K_oil + (m_K - 1) dP)(K_oil + m_K dP)/K_oil, free air X_air at P_atm
    compressed polytropically, 1/beta = (1 - phi)/K_t + phi/(n_air P)), dP = P - P_atm,
    P held at least :data:`P_OIL_FLOOR`. ``K_oil`` is the pure oil's modulus at the oil's
    temperature (the depth study sets it, :func:`eha_analysis.core.oil.K0`).
    """
    K0, m, X, n, Pa = s["K_oil"], s["m_K"], s["X_air"], s["n_air"], s["P_atm"]
    # floats stay floats (a dict of plain numbers for ``s``, as analysis.sensitivity passes)
    P = sp.Max(P, P_OIL_FLOOR) if isinstance(P, sp.Basic) else max(P, P_OIL_FLOOR)
    dP = P - Pa
    Kt = (K0 + (m - 1) * dP) * (K0 + m * dP) / K0
    r_oil = (1 - X) * (1 - dP / (K0 + m * dP))
    r_air = X * (Pa / P) ** (1 / n)
    phi = r_air / (r_oil + r_air)
    # the circuit's walls in series with the oil (c_mech: compliance per unit volume)
    return 1 / ((1 - phi) / Kt + phi / (n * P) + s["c_mech"])


def bulk_modulus(P, s=SYM):
    """beta_e at absolute pressure P [Pa]: Table 1's constant, or the oil model's if on.

    ``beta_e + oil_model (oil_bulk_modulus(P) - beta_e)``: with ``oil_model = 0`` (the
    paper preset) this is beta_e exactly in floating point (0 times a finite number added),
    so every result of the paper preset is bitwise unchanged.
    """
    return s["beta_e"] + s["oil_model"] * (oil_bulk_modulus(P, s) - s["beta_e"])


def viscosity_factor(s=SYM):
    """mu / mu_ref [-]: ``1 + oil_model (mu_ratio - 1)``, exactly 1 with the models off."""
    return 1 + s["oil_model"] * (s["mu_ratio"] - 1)


def friction(s=SYM):
    """Viscous friction coefficient [N s/m]: B_m (1 + oil_model f_visc (mu_ratio - 1)).

    The viscous fraction ``f_visc`` of Table 1's B_m scales with the oil's viscosity,
    the rest (seal friction) does not; exactly B_m with the models off.
    """
    return s["B_m"] * (1 + s["oil_model"] * s["f_visc"] * (s["mu_ratio"] - 1))


def compensator_volume(xc, s=SYM):
    """Compensator oil volume V_c = V_c0 - A_e x_c [m^3]."""
    return s["V_c0"] - s["A_e"] * xc


def compensator_pressure(xc, s=SYM):
    """Compensator pressure P_c = P_s0 + dp_c0 + spring_sign K_x x_c / A_e [Pa] (static relation).

    The paper's ``P_s0 + K_x x_c / A_e`` with ``dp_c0 = 0``, ``spring_sign = +1`` (the
    paper preset); ``spring_sign = -1`` is a spring that relaxes as the compensator
    expels oil, ``dp_c0`` its overpressure at x_c = 0 (module docstring, "Compensator").
    """
    return s["P_s0"] + s["dp_c0"] + s["spring_sign"] * s["K_x"] * xc / s["A_e"]


def compensator_factor(xc, s=SYM):
    """A_e - spring_sign V_c K_x/(beta_e A_e) [m^2]: Q_c = factor * x_c' (eq. 5).

    beta_e is :func:`bulk_modulus` at the compensator's pressure P_c.
    """
    be = bulk_modulus(compensator_pressure(xc, s), s)
    return s["A_e"] - compensator_volume(xc, s) * s["spring_sign"] * s["K_x"] / (be * s["A_e"])


def valve_switch(x2, P1, P2, s=SYM):
    """Switching function g of the compensator valve: rod side (s = 1) while g >= 0.

    g = P_1 - P_2 [Pa] for the pressure-operated valve, g = x_L' [m/s] for
    ``valve_mode = 'direction'``. The integrator locates the zero crossings
    of g (see :mod:`eha_analysis.core.kernels`).
    """
    return sp.Piecewise((P1 - P2, s["valve_by_pressure"] > sp.Rational(1, 2)), (x2, True))


def valve_rod_side(x2, P1, P2, s=SYM):
    """Condition 'compensator tied to the rod side (s = 1)' as a sympy boolean: g >= 0.

    Written branch by branch (``ITE(pressure-operated, P1 - P2 >= 0, x2 >= 0)``),
    the form sympy gives ``valve_switch(...) >= 0`` inside a Piecewise, so that
    the report can find it in the plant equations.
    """
    (g_pressure, by_pressure), (g_direction, _) = valve_switch(x2, P1, P2, s).args
    return sp.ITE(by_pressure, g_pressure >= 0, g_direction >= 0)


#: Symbol of the valve state (1: rod side, 0: head side) in the mode-frozen plant.
ROD = sp.Symbol("rod", real=True)


def plant_equations(rod=None, oil_properties=True):
    """Symbolic right-hand side of the simulation plant and its auxiliary outputs.

    Parameters
    ----------
    rod : sympy expression, optional
        The valve state s (1: compensator tied to the rod side, 0: head side).
        By default it is the valve's own condition on the state
        (:func:`valve_rod_side`); the integrator passes the symbol :data:`ROD`
        to hold it over a sub-step while it locates the switching instant.
    oil_properties : bool
        False: the same equations with ``oil_model = 0`` substituted, i.e. the paper's
        plant with constant beta_e, B_m and leakage coefficients, for consumers that
        need only it (a smaller expression to simplify or print); the numbers are those
        of the full definition with ``oil_model = 0``.

    Returns
    -------
    rhs : sympy.Matrix
        d/dt of (x1, x2, P1, P2, xc) in m/s, m/s^2, Pa/s, Pa/s, m/s.
    aux : sympy.Matrix
        The quantities of :data:`AUX_NAMES`.
    """
    x1, x2, P1, P2, xc = X
    w, F, d1, d2 = U
    s = SYM
    V1, V2 = volumes(x1)
    L1, L2, Lp, Lext = leakages(P1, P2)
    Pc = compensator_pressure(xc)
    rod = valve_rod_side(x2, P1, P2) if rod is None else rod > sp.Rational(1, 2)
    Gv = s["G_v"] / viscosity_factor()  # laminar valve: conductance ~ 1/mu
    Qc = sp.Piecewise((Gv * (Pc - P2), rod), (Gv * (Pc - P1), True))
    Qc1 = sp.Piecewise((0, rod), (Qc, True))
    Qc2 = sp.Piecewise((Qc, rod), (0, True))
    Qp = s["D_p"] * w - Lp
    be1, be2 = bulk_modulus(P1), bulk_modulus(P2)
    dP1 = be1 / V1 * (-s["A_1"] * x2 + Qp + Qc1 + L1) + d2 / (2 * s["A_1"])
    dP2 = be2 / V2 * (s["A_2"] * x2 - Qp + Qc2 + L2) - d2 / (2 * s["A_2"])
    x3 = load_force_x3(P1, P2)
    k, c, L = s["k_stop"], s["c_stop"], s["stroke"]
    Fstop = sp.Piecewise((sp.Max(0, -k * x1 - c * x2), x1 < 0),
                         (sp.Min(0, -k * (x1 - L) - c * x2), x1 > L), (0, True))
    dx2 = (x3 - friction() * x2 - F - d1 + Fstop) / s["m_L"]
    dxc = Qc / compensator_factor(xc)
    rhs = sp.Matrix([x2, dx2, dP1, dP2, dxc])
    aux = sp.Matrix([x3, dxc, Qc, Pc, sp.Piecewise((1, rod), (0, True)), V1, V2, Lext])
    if not oil_properties:
        off = {s["oil_model"]: sp.Integer(0)}
        return rhs.xreplace(off), aux.xreplace(off)
    return rhs, aux


def plant_jacobian(rod=ROD):
    """d(rhs)/d(state) of :func:`plant_equations` with the valve state ``rod`` held [5 x 5].

    Differentiated symbolically (the end stops' and relief valves' ``Max`` become
    step functions); the integrator's stiffness estimate evaluates it numerically
    (:mod:`eha_analysis.simulation.stiffness`).
    """
    return plant_equations(rod=rod)[0].jacobian(X)


def stiff_regime(x1, P1, P2, s=SYM):
    """Positive where an end stop is in contact or a relief valve is open, else <= 0 [m or Pa].

    ``Max(-x_L, x_L - stroke, |P_1 - P_2| - dP_relief)``: the conditions under which
    ``F_stop`` and ``Q_r`` of :func:`plant_equations` act. There the plant is stiffer
    than in free motion (k_stop, G_relief), and the integrator takes finer sub-steps
    (:mod:`eha_analysis.core.kernels`).
    """
    dP = P1 - P2
    return sp.Max(-x1, x1 - s["stroke"], dP - s["dP_relief"], -dP - s["dP_relief"])


# ----------------------------------------------------------------------------- eq. (6)
def alpha(x1, s=SYM):
    """alpha(x1) = beta_e (A_1^2/V_1 + A_2^2/V_2) [N/m] (eq. 6)."""
    V1, V2 = volumes(x1, s)
    return s["beta_e"] * (s["A_1"] ** 2 / V1 + s["A_2"] ** 2 / V2)


def beta(x1, s=SYM):
    """beta(x1) = beta_e (A_1/V_1 + A_2/V_2) [N/m^3] (eq. 6)."""
    V1, V2 = volumes(x1, s)
    return s["beta_e"] * (s["A_1"] / V1 + s["A_2"] / V2)


def gamma(x1, xc, xc_dot, rod_side, s=SYM):
    """Compensator disturbance gamma [N/s] (eq. 6, with the x_c' factor the paper dropped).

    ``rod_side`` is 1 (compensator tied to the rod side; the paper's
    extension branch) or 0 (head side; retraction branch).
    """
    V1, V2 = volumes(x1, s)
    Vc = compensator_volume(xc, s)
    Kx = s["spring_sign"] * s["K_x"]  # the paper's +K_x (compensator_pressure)
    g_ext = (s["beta_e"] * s["A_2"] * s["A_e"] / V2 - Vc * s["A_2"] * Kx / (V2 * s["A_e"]))
    g_ret = -(s["beta_e"] * s["A_1"] * s["A_e"] / V1 - Vc * s["A_1"] * Kx / (V1 * s["A_e"]))
    return (rod_side * g_ext + (1 - rod_side) * g_ret) * xc_dot


def phi(x1, P1, P2, s=SYM):
    """Total leakage term phi [N/s] (eq. 6)."""
    V1, V2 = volumes(x1, s)
    L1, L2, Lp, _ = leakages(P1, P2, s)
    b1, b2 = s["beta_e"] * s["A_1"] / V1, s["beta_e"] * s["A_2"] / V2
    return L1 * b1 - L2 * b2 - Lp * (b1 + b2)


def control_model_x3_rate(x1, x2, P1, P2, xc, xc_dot, rod_side, w, d2=0, s=SYM):
    """x_3' of eq. (6): -alpha x2 + beta D_p w - gamma + phi (+ Delta d~_2) [N/s]."""
    return (-alpha(x1, s) * x2 + beta(x1, s) * s["D_p"] * w
            - gamma(x1, xc, xc_dot, rod_side, s) + phi(x1, P1, P2, s) + d2)


def control_model_equations():
    """Eq. (6) as a 3-state system in (x1, x2, x3) with inputs (w, F, gamma).

    Leakage phi is left out (the paper neglects it against gamma; its
    magnitude is reported separately). Used by the linear analysis.

    Returns
    -------
    states, inputs : tuple of sympy.Symbol
    rhs : sympy.Matrix
    """
    x1, x2, x3 = sp.symbols("x1 x2 x3", real=True)
    w, F, g = sp.symbols("w F gamma", real=True)
    s = SYM
    rhs = sp.Matrix([x2,
                     x3 / s["m_L"] - s["B_m"] / s["m_L"] * x2 - F / s["m_L"],
                     -alpha(x1) * x2 + beta(x1) * s["D_p"] * w - g])
    return (x1, x2, x3), (w, F, g), rhs


# ----------------------------------------------------------------------------- variants
def paper_variant(exprs) -> list:
    """``exprs`` with ``oil_model = 0`` substituted: the paper's equations, as the numeric
    model evaluates them when the oil's property models are off.

    The values are those of the full definition with ``oil_model = 0`` (``beta_e + 0
    (...)`` is beta_e exactly), i.e. bitwise the paper's; an entry that becomes a number is
    a Float wherever the full one is not a number, so both variants return the same element
    types (numba unifies the two returns of the dispatch, ``core/templates/oil_dispatch.py``).
    """
    off = {SYM["oil_model"]: sp.Integer(0)}
    paper = [e.xreplace(off) for e in exprs]
    return [sp.Float(a) if a.is_Number and not b.is_Number else a
            for a, b in zip(paper, exprs)]
