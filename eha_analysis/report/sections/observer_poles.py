"""Section 'observer_poles': the ESO error poles, the forward-Euler stability region and the
eps1 trade-off (:mod:`eha_analysis.analysis.observer_study`; runs on the fast engine).
"""

from __future__ import annotations

import math

from eha_analysis.analysis import observer_study as so
from eha_analysis.figures import studies as study_figures
from eha_analysis.report.blocks import (
    Column,
    Equation,
    Figure,
    Items,
    Table,
    Text,
    fmt_number,
)
from eha_analysis.infra.units import fmt_quantity
from eha_analysis.report.context import section
from eha_analysis.report.sections.common import EPS_VALUES, complex_list, complex_text, fast_runner
from eha_analysis.simulation.controllers import paper_gains
from eha_analysis.simulation.observers import ESOGains, discrete_error_matrix, error_matrix


def _eso_symbolic():
    """The ESO error matrices of :mod:`eha_analysis.simulation.observers` on sympy symbols.

    ``error_matrix`` and ``discrete_error_matrix`` only do arithmetic on
    ``g.l1``, ``g.l2`` and ``dt``, and ``ESOGains.l1``/``l2`` define the
    corrections from alpha1, alpha2, eps1; applied to symbols they give the
    matrices and characteristic polynomials without typing them.
    """
    from types import SimpleNamespace

    import sympy as sp

    a1, a2, e1, dt, s, z = sp.symbols("alpha_1 alpha_2 varepsilon_1 dt s z", positive=True)
    g = SimpleNamespace(alpha1=a1, alpha2=a2, eps1=e1)
    g.l1, g.l2 = ESOGains.l1.fget(g), ESOGains.l2.fget(g)
    A = sp.Matrix(error_matrix(g)).applyfunc(sp.nsimplify)
    M = sp.Matrix(discrete_error_matrix(g, dt)).applyfunc(sp.nsimplify)
    names = {dt: r"\Delta t"}

    def tex(e, **kw):
        return sp.latex(e, symbol_names=names, **kw)

    pc = A.charpoly(s).as_expr()
    cz = M.charpoly(z).all_coeffs()
    if len(cz) != 3 or cz[0] != 1:  # pragma: no cover - guards a change of observers.py
        raise RuntimeError("ESO error update is no longer 2x2 monic; update this section")
    c0 = tex(sp.expand(cz[2]), order="grlex")  # may start with a minus: one sign, not "+ -"
    pz = (tex(z ** 2) + r" + \left(" + tex(sp.expand(cz[1])) + r"\right) z "
          + (c0 if c0.startswith("-") else "+ " + c0))
    return {"A": tex(A), "M": tex(M), "char_s": tex(pc, order="grlex"), "char_z": pz,
            "l1": tex(g.l1), "l2": tex(g.l2)}


def divergence_text(error: str) -> str:
    """A run's divergence error in words: where it stopped and the quantity that left its
    range, without the solver's state dump ("the run diverged at t = 1.6960 s: a chamber
    pressure beyond 1.00 GPa")."""
    import re

    m = re.search(r"t = ([\d.]+) s", error)
    when = f" at $t$ = {m.group(1)} s" if m else ""
    g = re.search(r"beyond ([-+\d.eE]+) Pa", error)
    if g and "pressure" in error:
        what = f"a chamber pressure beyond {fmt_quantity(float(g.group(1)), 'Pa (modulus)')}"
    else:
        what = "a state beyond its range"
    return f"the run diverged{when}: {what}"


def _stability_limit(so, g, dt, lo=1e-5, hi=None):
    """Smallest eps1 [s] with a stable forward-Euler update (bisection on ``stable_discrete``)."""
    import warnings

    from scipy.linalg import LinAlgWarning

    def stable(eps):
        # near the boundary the noise-gain Lyapunov equation is ill-conditioned; only the
        # stability flag is used here
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", LinAlgWarning)
            return so.observer_poles(g.alpha1, g.alpha2, eps, dt).stable_discrete

    hi = g.eps1 if hi is None else hi
    if not stable(hi):
        return None
    for _ in range(60):
        m = math.sqrt(lo * hi)
        if stable(m):
            hi = m
        else:
            lo = m
    return hi


@section("observer_poles", "Observer-pole study")
def build_observer_poles(ctx):
    cfg = ctx.cfg
    dt = cfg.simulation.dt
    g = paper_gains("C1-high").observer
    res = so.observer_poles(g.alpha1, g.alpha2, g.eps1, dt)
    sym = _eso_symbolic()
    eps_min = _stability_limit(so, g, dt)
    sweeps = [so.pole_sweep(p, base=g, dt=dt) for p in ("alpha1", "alpha2", "eps1")]
    tracking = so.tracking_tradeoff(cfg, EPS_VALUES, "C1-high", ctx.duration, dt=dt,
                                    progress=ctx.bars(), simulate=fast_runner())
    T = ctx.duration if ctx.duration is not None else cfg.simulation.duration
    ctx.save_json("observer_poles", {
        "paper_gains": res.to_dict(), "eps1_min_stable_s": eps_min, "latex": sym,
        "sweeps": {sw.param: {"values": sw.values, "rows": sw.rows} for sw in sweeps},
        "tracking": {"controller": tracking.controller, "duration_s": T,
                     "rows": tracking.rows}})

    blocks = [
        Text("Both linear ESOs (eqs. 8-9, sign corrected) share the gains "
             "$(\\alpha_{1}, \\alpha_{2}, \\varepsilon_{1})$, so one error system describes "
             "both. Its matrix $A$ and the forward-Euler update $M = I + \\Delta t A$ that "
             "the loop runs are derived symbolically from the same update the simulations run, "
             "so they are the implemented ones."),
        Equation(r"A = " + sym["A"] + r",\qquad M = I + \Delta t\, A = " + sym["M"],
                 "eso-matrices", "error dynamics"),
        Equation(r"\det(sI - A) = " + sym["char_s"], "eso-char-s", "continuous"),
        Equation(r"\det(zI - M) = " + sym["char_z"], "eso-char-z",
                 "implemented, forward Euler"),
    ]
    pole_rows = []
    for name, vals in (("continuous $s$ (eigenvalues of $A$)", res.poles),
                       ("continuous $s$ (closed form)", res.closed_form_poles),
                       ("implemented $z$ (eigenvalues of $M$)", res.discrete_poles),
                       ("implemented, $\\ln z / \\Delta t$", res.discrete_poles_as_s)):
        for k, v in enumerate(vals, 1):
            v = complex(v)
            pole_rows.append([name, k, v.real, v.imag])
    blocks.append(Table("observer_poles", f"ESO error poles at the paper's gains "
                        f"($\\alpha_{{1}}$ = {g.alpha1:g}, $\\alpha_{{2}}$ = {g.alpha2:g}, "
                        f"$\\varepsilon_{{1}}$ = {fmt_quantity(g.eps1, 's')}, $\\Delta t$ = "
                        f"{fmt_quantity(dt, 's')}); $s$ in rad/s, $z$ dimensionless.",
                        [Column("pole"), Column("k"), Column("real part", "", 6),
                         Column("imaginary part", "", 6)], pole_rows))
    num_rows = [
        ["$l_{1} = " + sym["l1"] + "$", "1/s", res.l1],
        ["$l_{2} = " + sym["l2"] + "$", "1/s^2", res.l2],
        ["continuous error dynamics stable", "", res.stable_continuous],
        ["implemented update stable", "", res.stable_discrete],
        ["spectral radius max $|z|$", "", res.max_abs_z],
        ["estimation bandwidth, continuous", "rad/s", res.bandwidth_rad_s],
        ["estimation bandwidth, implemented", "rad/s", res.bandwidth_discrete_rad_s],
        ["noise gain of the extended-state estimate", "1/s", res.noise_gain_ext],
        ["noise gain of the filtered measurement", "", res.noise_gain_state],
        ["steady $e_{4}$ per unit constant $g$ ($\\alpha_{1}\\varepsilon_{1}/\\alpha_{2}$)",
         "s", res.dc_gain_e4],
        ["smallest $\\varepsilon_{1}$ with a stable implemented update", "ms", 1e3 * eps_min],
    ]
    blocks.append(Table("observer_numbers", "Derived numbers at the paper's gains "
                        "(bandwidth: -3 dB of the true-to-estimated extended state; noise "
                        "gain: the steady standard deviation of the estimate per unit "
                        "standard deviation of white measurement noise).",
                        [Column("quantity"), Column("unit"), Column("value", "", 5)], num_rows))
    zr = min(res.discrete_poles, key=lambda v: complex(v).real)
    margin = g.eps1 / eps_min if eps_min else float("nan")
    blocks.append(Text(
        f"At the paper's gains the continuous poles are real, "
        f"{complex_list(res.poles, 5)} rad/s. Forward Euler maps them to $z = 1 + \\Delta t\\, s$: "
        f"{complex_list(res.discrete_poles, 4)}, the second one on the negative real axis "
        f"($z = {complex_text(zr, 4)}$, an oscillation at the Nyquist frequency, seen as C1's loop-gain "
        f"rise near Nyquist in the linear analysis). The implemented update "
        f"is stable down to $\\varepsilon_{{1}}$ = {fmt_quantity(eps_min, 's', 4)}, a factor "
        f"{fmt_number(margin, 3)} below the paper's value; the continuous error dynamics are "
        f"stable for any positive gains."))
    blocks.append(Figure(ctx.save_figure(study_figures.plot_pole_sweeps(sweeps, g), "observer_pole_sweeps"),
                         "ESO poles versus each gain, the other two at the paper's values "
                         "(dashed line): continuous $|\\mathrm{Re}\\, s|$ and the implemented "
                         "$|z|$ (unstable above 1)."))
    blocks.append(Figure(ctx.save_figure(study_figures.plot_stability_region(dt, g),
                                         "observer_stability_region"),
                         "Stability region of the implemented (forward-Euler, "
                         f"$\\Delta t$ = {fmt_quantity(dt, 's')}) ESO in $(l_{{1}}, l_{{2}}) = "
                         "(\\alpha_{1}/\\varepsilon_{1}, \\alpha_{2}/\\varepsilon_{1}^{2})$; "
                         "the paper's gains marked, the dotted line varies $\\varepsilon_{1}$."))

    trows, diverged = [], []
    for r in tracking.rows:
        ok = "e_max_m" in r
        trows.append([1e3 * r["eps1"], r["max_abs_z"], r["stable_discrete"],
                      r["bandwidth_rad_s"],
                      r["bandwidth_discrete_rad_s"], r["noise_gain_ext"],
                      r["e_max_m"] if ok else "diverged", r["e_1_mm_s"] if ok else None,
                      r["e_s_m"] if ok else None])
        if not ok:
            diverged.append(f"$\\varepsilon_{{1}}$ = {fmt_quantity(r['eps1'], 's')}: "
                            f"{divergence_text(r['error'])}")
    blocks.append(Text(
        f"Tracking error of C1-high on the paper scenario ({T:g} s runs"
        f"{', quick build' if ctx.quick else ''}) with $\\varepsilon_{{1}}$ varied and "
        f"$\\alpha_{{1}}, \\alpha_{{2}}$ at the paper's values. A smaller "
        f"$\\varepsilon_{{1}}$ widens the "
        f"estimation bandwidth and amplifies measurement noise (ideal sensors here, so only "
        f"the bandwidth shows in the errors)."))
    blocks.append(Table("observer_tracking", "Bandwidth, noise gain and C1-high tracking error "
                        "versus $\\varepsilon_{1}$.",
                        [Column("$\\varepsilon_{1}$", "ms", 3), Column("max $|z|$", "", 3),
                         Column("stable"), Column("bandwidth cont.", "rad/s", 4),
                         Column("bandwidth impl.", "rad/s", 4),
                         Column("noise gain", "1/s", 4),
                         Column("$\\|e\\|_{\\max}$", "m", 3), Column("$\\|e\\|_{1}$", "mm s", 3),
                         Column("$\\|e\\|_{s}$", "m", 3)], trows))
    if diverged:
        blocks.append(Items(diverged))
    blocks.append(Figure(ctx.save_figure(study_figures.plot_tradeoff(sweeps[2], tracking, g),
                                         "observer_bandwidth_noise"),
                         "Noise amplification versus implemented bandwidth along the "
                         "$\\varepsilon_{1}$ sweep (paper's gains starred) and C1-high's "
                         "$\\|e\\|_{\\max}$ versus $\\varepsilon_{1}$ (diverged runs dotted)."))
    return blocks
