r"""The report's notation: every symbol and term it uses, with its meaning and display unit.

One list for the glossary section and for the symbols of the parameter table, so that the
report defines each symbol once. The report lint (:mod:`eha_analysis.report.lint`) checks that
every symbol of the report's math and every acronym, controller name and term of art it uses
has an entry here; a new symbol in a section's text fails the build until it is added.

Symbols are LaTeX in the subset of :mod:`eha_analysis.report.latex`; units are the display
units (:mod:`eha_analysis.infra.units`); "–" for a pure number.
"""

from __future__ import annotations

#: (symbol in LaTeX, meaning, unit), grouped by where the report uses them.
SYMBOLS = {
    "the plant (paper section 2.1)": [
        (r"x_{1}, x_{L}", "piston (load) position, from the head end", "mm"),
        (r"x_{2}, \dot{x}_{1}, \dot{x}_{L}, \ddot{x}_{L}", "piston velocity (and "
                                                          "acceleration)", "mm/s, mm/s²"),
        (r"P_{1}, P_{2}, \dot{P}_{1}, \dot{P}_{2}", "head-side and rod-side chamber "
                                                   "pressures (absolute) and their rates",
         "MPa, MPa/s"),
        (r"x_{c}, \dot{x}_{c}", "rolling-diaphragm displacement (positive: oil expelled into "
                                "the circuit) and its velocity", "mm, mm/s"),
        (r"w", "pump (motor) speed, the control input", "rad/s"),
        (r"F, F(t)", "external load force (paper section 3.1)", "N"),
        (r"\Delta\tilde{d}_{1}, \tilde{d}_{1}", "mismatch force of eq. (1)", "N"),
        (r"\Delta\tilde{d}_{2}, \tilde{d}_{2}", "mismatch load-force rate (with the shock at "
                                                "20 s)", "N/s"),
        (r"x_{3}, \dot{x}_{3}", "load force of the control model, "
                   r"$(P_{1} - P_{s0}) A_{1} - (P_{2} - P_{s0}) A_{2}$", "N"),
        (r"x_{4}, x_{5}, \dot{x}_{4}, \dot{x}_{5}", "the lumped disturbances the ESOs "
                                                   "estimate, load (per unit mass) and "
                                                   "compensator, and their rates",
         "N/kg, N/s"),
        (r"x, \dot{x}", "either disturbance and its rate (Theorem 1)", "N/kg, N/s"),
        (r"V_{1}, V_{2}", "chamber volumes", "L"),
        (r"V_{c}, V_{c0}", "compressible volume on the compensator side, eq. (5) (Table "
                           "1), and at $x_{c} = 0$; not the oil fill", "L"),
        (r"V_{01}, V_{02}", "chamber dead volumes at $x_{1} = 0$", "L"),
        (r"P_{c}", "compensator pressure", "MPa"),
        (r"P_{s0}", "sea pressure at the paper's design point (Table 1)", "MPa"),
        (r"P_{sea}", "sea pressure at a depth of the depth study", "MPa"),
        (r"\Delta p_{c0}", "compensator overpressure over the sea at $x_{c} = 0$", "kPa"),
        (r"Q_{c}", "flow from the compensator into the chamber it is tied to", "cm³/s"),
        (r"Q_{r}", "flow through the cross-port relief valves", "cm³/s"),
        (r"L_{1}, L_{2}, L_{p}", "leakage flows of the chambers and of the pump", "cm³/s"),
        (r"A_{1}, A_{2}", "head-side and rod-side piston areas", "cm²"),
        (r"A_{e}", "effective area of the rolling diaphragm", "cm²"),
        (r"m_{L}", "load mass", "kg"),
        (r"B_{m}", "viscous friction coefficient", "N s/m"),
        (r"\beta_{e}", "effective bulk modulus of the oil", "GPa"),
        (r"\beta_{plant}, \beta_{ctrl}", "bulk modulus of the plant and of the controllers' "
                                         "model copy (depth study)", "GPa"),
        (r"C_{i}, C_{e}, C_{p}", "internal, external and pump leakage coefficients",
         "cm³/(s MPa)"),
        (r"G_{v}", "conductance of the pressure-operated valve", "cm³/(s MPa)"),
        (r"G_{r}, \Delta P_{r}, \Delta P_{relief}", "conductance and cracking pressure "
                                                     "difference of the relief valves",
         "cm³/(s MPa), MPa"),
        (r"K_{x}", "compensator spring stiffness", "N/m"),
        (r"T_{em}", "the motor's electromagnetic torque (the pump's, the rotor's "
                    "acceleration and the viscous loss): $T_{em} w$ is its mechanical power",
         "N m"),
        (r"\sigma_{K}", "sign of the spring term of the compensator's static relation", "–"),
        (r"D_{p}", "pump displacement", "cm³/rev"),
        (r"F_{s}, k_{s}, c_{s}", "end-stop force, stiffness and damping", "N, N/m, N s/m"),
        (r"x_{\max}", "stroke", "mm"),
        (r"s", "1 when the compensator is tied to the rod side, 0 to the head side; in a "
               "transfer function, the Laplace variable", "–, 1/s"),
        (r"\mu", "oil viscosity relative to the design point", "–"),
    ],
    "the control model and the controllers (paper sections 2.2-3.1)": [
        (r"\alpha, \alpha(x_{1}), \beta, \beta(x_{1}), \gamma, \varphi",
         "coefficients of the control model, eq. (6)", "–"),
        (r"x_{1d}, \dot{x}_{1d}", "reference position and velocity (Figure 3)", "mm, mm/s"),
        (r"z_{1}, z_{2}, z_{3}, z_{i}, z, \dot{z}_{2}",
         r"backstepping errors; $z_{1} = x_{1} - x_{1d}$ is the tracking error", "mm, mm/s, N"),
        (r"k_{1}, k_{2}, k_{3}", "backstepping gains", "1/s"),
        (r"\dot{x}_{2d}, \dot{x}_{2eq}", "rate of the virtual control (ours, and the "
                                          "paper's name for it)", "mm/s²"),
        (r"F_{Ld1}", "desired load force of the backstepping design", "N"),
        (r"\varepsilon_{2}, \varepsilon_{3}, \varepsilon", "gains of the robust terms, and "
                                                           "their sum in Theorem 2", "–"),
        (r"\hat{x}_{4}, \hat{x}_{5}", "ESO estimates of $x_{4}$, $x_{5}$", "N/kg, N/s"),
        (r"e_{4}, e_{5}, e_{x}", "ESO estimation errors, $x_{4} - \\hat{x}_{4}$ and "
                                 "$x_{5} - \\hat{x}_{5}$", "N/kg, N/s"),
        (r"\alpha_{1}, \alpha_{2}, \varepsilon_{1}", "ESO gains (eqs. 8-9)", "–, –, ms"),
        (r"\zeta", "damping ratio of the ESO error dynamics", "–"),
        (r"k_{P}, k_{i}, k_{d}", "gains of the PID C4", "–"),
        (r"r, h, h_{0}, \delta", "C5 (ADRC): tracking-differentiator speed and filter "
                                 "factor (the paper's $h$, our $h_{0}$), linear-zone width of "
                                 "fal", "–, s, s, mm"),
        (r"\omega_{o}, \omega_{c}", "C5's observer and controller bandwidths", "rad/s"),
        (r"\beta_{1}, \beta_{2}, k_{p}", "C5's observer and feedback gains from its "
                                         "bandwidths", "–"),
        (r"v, \dot{v}", "C5's tracking-differentiator output", "mm, mm/s"),
        (r"dt, \Delta t", "sample time of the controllers and observers", "ms"),
        (r"t, t_{f}, T", "time, the run's final time, a duration", "s"),
    ],
    "Table 2 and the checks": [
        (r"\|e\|_{\max}", "largest tracking error, $\\max |z_{1}|$", "mm"),
        (r"\|e\|_{1}", r"integral of $|z_{1}|$ over the run", "mm s"),
        (r"\|e\|_{s}", r"final tracking error, $|z_{1}(t_{f})|$ (one sample)", "mm"),
        (r"e_{F}", r"largest $|z_{1}|$ over the last 2 s (ours: less sensitive to the instant "
                   r"than $\|e\|_{s}$)", "mm"),
        (r"M, M_{1}, M_{2}", "Theorem 1's bound on the rate of the estimated disturbance",
         "N/(kg s), N/s²"),
        (r"g, g_{d}", "the disturbance rate that drives the ESO error, and its sample-rate "
                      "form", "N/(kg s), N/s²"),
        (r"\rho", "one-step residual of the forward-Euler observer", "N/kg, N/s"),
        (r"h_{d}, h_{d,g}, h_{d,\rho}, \|h\|_{1}", "impulse responses of the sampled ESO "
                                                   "error system and their L1 norms", "s, –"),
        (r"V_{3}, \dot{V}_{3}", "Lyapunov function of Theorem 2, "
                                r"$(z_{1}^{2} + z_{2}^{2} + z_{3}^{2})/2$, and its rate", "–"),
        (r"\lambda", "Theorem 2's decay rate, "
                     r"$\min\{k_{1}, B_{m}/m_{L} + k_{2}, k_{3}\}$", "1/s"),
        (r"\Delta, \Delta_{2}, \Delta_{3}", "residuals the robust terms act against in the "
                                            "second and third channel", "mm/s², N/s"),
        (r"\varepsilon_{eff}", "the envelope's constant that the robust terms guarantee, "
                               r"$\varepsilon_{2} m_{L} \Delta_{2}^{2} + \varepsilon_{3} "
                               r"\Delta_{3}^{2}$", "–"),
        (r"f", r"fraction of $\hat{x}_{5}$ compensated in C1's law (the x5 lead)", "–"),
        (r"\eta_{mech}", "mechanical efficiency of the pump", "–"),
    ],
    "linear analysis": [
        (r"G(s), k, p_{i}", "transfer function, its gain and poles", "–"),
        (r"L, S, T", "loop gain, sensitivity and complementary sensitivity of a loop "
                     "broken at the pump speed", "–"),
        (r"M_{s}", "peak of the sensitivity $|S|$", "–"),
        (r"\omega, \omega_{h}, \zeta_{h}", "frequency; hydraulic natural frequency and "
                                           "damping ratio", "rad/s, rad/s, –"),
        (r"K_{h}", "hydraulic stiffness of the two chambers", "N/m"),
        (r"A, M, I, l_{1}, l_{2}", "ESO error-system matrix, its forward-Euler update, the "
                                   "identity and the observer gains in matrix form", "–"),
        (r"\pi", "pi", "–"),
    ],
}

#: (term, meaning): acronyms, controller names and terms of art.
TERMS = [
    ("EHA", "electro-hydrostatic actuator: a motor-driven pump moving a cylinder without "
            "valves between them"),
    ("ESO, LESO", "(linear) extended state observer: estimates a lumped disturbance as an "
                  "extra state"),
    ("ADRC", "active disturbance rejection control (C5)"),
    ("PID", "proportional-integral-derivative controller (C4)"),
    ("TD", "tracking differentiator of the ADRC: a filter that smooths the reference"),
    ("RMS", "root mean square"),
    ("TEOS-10", "the thermodynamic equation of seawater 2010, used for the sea pressure at "
                "a depth"),
    ("ISO, VG", "ISO viscosity grade of a hydraulic oil (VG 32: 32 mm²/s at 40 °C)"),
    ("SI", "the international system of units; the results files are in SI units"),
    ("CSV, JSON, SVG, HTML, PDF", "file formats of the results folder and of the report"),
    ("DC", "the zero-frequency (static) gain of a transfer function"),
    ("GM, PM", "gain margin and phase margin of a loop"),
    ("RK4", "the fourth-order Runge-Kutta method that integrates the plant"),
    ("AC", "alternating current"),
    ("UTC", "coordinated universal time"),
    ("SHA-256", "a cryptographic hash; its first digits identify a parameter set"),
    ("C1-high, C1-low", "the proposed backstepping controller with both ESOs, with the "
                        "paper's high and low gains"),
    ("C2", "the classic backstepping controller: C1's law with its robust terms and no "
           "observer compensation"),
    ("C2-plain", "C2 without its robust terms"),
    ("C4", "the PID controller"),
    ("C5", "the ADRC"),
    ("holds", "verdict: the claim is true of our model"),
    ("fails", "verdict: the claim is false of our model"),
    ("explained", "verdict on a Table 2 cell: one change of one assumption brings its whole "
                  "row within 1.25× of the paper's"),
    ("partly explained", "verdict on a Table 2 cell: such a change, not fitted to the cell, "
                         "brings it within 1.25× but leaves another cell of its row outside"),
    ("lead", "a change whose parameter was fitted to a Table 2 cell: it reproduces that cell "
             "by construction, so it is named but never counts as its explanation"),
    ("inconclusive", "verdict: one perturbation flips the claim, or an $\\|e\\|_{s}$ whose "
                     "spread straddles 1.25×"),
    ("open", "verdict: off the paper's value with no cause shown (a lead may be named)"),
    ("robust", "a conclusion that no level of any scenario assumption of ours changes"),
    ("perturbation", "a one-sample time shift of the run either way, or sensor noise with a "
                     "seed: what a ranking must survive"),
    ("spread", "the range of a metric over the perturbations"),
    ("row diagnostic", "a run of a whole Table 2 row with one named change of one assumption"),
    ("event window", "an interval excluded from a bound's check: from the start of an event "
                     "(the disturbances' onset, the load step, the shock) to 0.1 s after its "
                     "end"),
    ("literal reading", "the scenario's load and mismatch terms read as printed, acting from "
                        "t = 0 (ours: from the move at 1 s)"),
    ("preset", "a named parameter set: the paper preset (Table 1 and our documented "
               "choices) and the calibrated preset (the paper preset with the pump "
               "displacement fitted to Table 2)"),
    ("calibrated preset", "the paper preset with the pump displacement fitted to C4's "
                          "Table 2 cells"),
    ("model copy", "the controllers' and observers' copy of the plant parameters, with the "
                   "paper's mismatch in bulk modulus and friction"),
    ("feedforward", "the part of a control law computed from the reference alone"),
    ("zero-order hold", "a sampled input held constant over each sample"),
    ("forward Euler", "the one-step discretisation of the observers the loop runs"),
    ("fast engine", "the compiled closed-loop simulator, which gives the same numbers bit for "
                    "bit as the python-control reference engine"),
    ("reference engine", "the closed loop made of python-control blocks"),
    ("limit cycle", "a run whose pump speed keeps oscillating (speed reversals or ripple "
                    "above the loop's bandwidth): its energy and torque are not a demand"),
    ("saturated", "a run that sits at the motor's torque or speed limit for more than 1 % "
                  "of its samples without oscillating (e.g. after a disturbance larger than "
                  "the motor can answer): its energy and torque are not a demand met"),
    ("chatter", "fast switching of the valve or of the pump speed at a limit"),
    ("scheduled model", "depth study: the controllers' bulk modulus and friction from the oil "
                        "at the depth"),
    ("fixed model", "depth study: the controllers keep Table 1's values at every depth"),
    ("ingress", "sea water entering through the rod seal where a chamber falls below the sea"),
    ("tornado", "a chart of the range of a result over each parameter's range, widest first"),
]




#: How the report names each parameter (its path in the parameter set, as in the results
#: files): the symbol of :data:`SYMBOLS` where it has one, words where it has none.
PARAMETERS = {
    "plant.m_L": "$m_{L}$", "plant.B_m": "$B_{m}$", "plant.A_1": "$A_{1}$",
    "plant.A_2": "$A_{2}$", "plant.A_e": "$A_{e}$", "plant.beta_e": r"$\beta_{e}$",
    "plant.P_s0": "$P_{s0}$", "plant.V_c0": "$V_{c0}$", "plant.K_x": "$K_{x}$",
    "plant.D_p": "$D_{p}$", "plant.V_01": "$V_{01}$", "plant.V_02": "$V_{02}$",
    "plant.stroke": r"stroke $x_{\max}$", "plant.C_i": "$C_{i}$", "plant.C_e": "$C_{e}$",
    "plant.C_p": "$C_{p}$", "plant.G_v": "$G_{v}$",
    "plant.valve_mode": "valve operation",
    "plant.dP_relief": r"relief setting $\Delta P_{r}$", "plant.G_relief": "$G_{r}$",
    "plant.k_stop": "$k_{s}$", "plant.c_stop": "$c_{s}$",
    "plant.oil_model": "oil property models", "plant.K_oil": "bulk modulus of the pure oil",
    "plant.m_K": "pressure coefficient of the oil's bulk modulus",
    "plant.X_air": "free air fraction", "plant.n_air": "polytropic exponent of the air",
    "plant.P_atm": "atmospheric pressure", "plant.mu_ratio": r"viscosity ratio $\mu$",
    "plant.f_visc": "viscous share of the friction",
    "plant.c_mech": "mechanical compliance of the circuit",
    "plant.spring_sign": r"spring sign $\sigma_{K}$",
    "plant.dp_c0": r"compensator preload $\Delta p_{c0}$",
    "mismatch.beta_e_factor": r"model copy's $\beta_{e}$ factor",
    "mismatch.B_m_factor": r"model copy's $B_{m}$ factor",
    "scenario.trajectory.x_start": "start position", "scenario.trajectory.x_end": "end position",
    "scenario.trajectory.t_extend": "start of the extension",
    "scenario.trajectory.T_extend": "duration of the extension",
    "scenario.trajectory.t_retract": "start of the retraction",
    "scenario.trajectory.T_retract": "duration of the retraction",
    "scenario.load.amplitude": "load amplitude", "scenario.load.rate": "load rise coefficient",
    "scenario.load.t_on": "load time shift", "scenario.load.t_switch": "load step time",
    "scenario.d1.amplitude": r"$\Delta\tilde{d}_{1}$ amplitude",
    "scenario.d1.omega": r"$\Delta\tilde{d}_{1}$ angular frequency",
    "scenario.d1.t0": r"$\Delta\tilde{d}_{1}$ time shift",
    "scenario.d2.offset": r"$\Delta\tilde{d}_{2}$ offset",
    "scenario.d2.amplitude": r"$\Delta\tilde{d}_{2}$ amplitude",
    "scenario.d2.decay": r"$\Delta\tilde{d}_{2}$ decay rate",
    "scenario.d2.t0": r"$\Delta\tilde{d}_{2}$ time shift",
    "scenario.d2.omega": r"$\Delta\tilde{d}_{2}$ angular frequency",
    "scenario.shock.enabled": "shock on", "scenario.shock.time": "shock start",
    "scenario.shock.amplitude": "shock amplitude", "scenario.shock.duration": "shock duration",
    "scenario.onset.time": "onset of the load and mismatch terms",
    "simulation.dt": "sample time $dt$", "simulation.substeps": "integrator sub-steps",
    "simulation.duration": "run length",
    "sensor.noise_x1": "noise of the $x_{1}$ sensor", "sensor.noise_x2": "noise of the "
                                                                         "$x_{2}$ sensor",
    "sensor.noise_P": "noise of the pressure sensors",
    "sensor.quant_x1": "quantum of the $x_{1}$ sensor",
    "sensor.quant_P": "quantum of the pressure sensors",
}


def parameter(path: str) -> str:
    """The report's name of a parameter (:data:`PARAMETERS`; a path not listed as words)."""
    if path in PARAMETERS:
        return PARAMETERS[path]
    return path.rsplit(".", 1)[-1].replace("_", " ")
