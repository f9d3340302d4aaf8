"""Table 2: the assessment, the ranking and the variants as text tables."""

from __future__ import annotations

from eha_analysis.analysis.table2.metrics import FACTOR, KEYS
from eha_analysis.analysis.table2.verdicts import Assessment


def format_table(a: Assessment) -> str:
    """The CLI's Table 2: ours, paper, ratio and verdict per cell; then the pre-move and
    retraction columns and the ranking."""
    sym = {"matches": "=", "explained": "e", "partly explained": "p", "inconclusive": "~",
           "open": "?"}
    lines = [f"{'controller':<9} {'e_max [m]':>10} {'paper':>8} {'ratio':>6}   "
             f"{'e_1 [mm s]':>10} {'paper':>8} {'ratio':>6}   {'e_s [m]':>9} {'paper':>8} "
             f"{'ratio':>8}   {'e_F [m]':>9}"]
    for r in a.rows:
        p, q, v = r["paper"], r["ratio"], r["verdict"]
        lines.append(
            f"{r['controller']:<9} {r['e_max_m']:>10.3e} {p['e_max_m']:>8.2g} "
            f"{q['e_max_m']:>5.3g}{sym[v['e_max_m']]}   {r['e_1_mm_s']:>10.4g} "
            f"{p['e_1_as_printed']:>8.5g} {q['e_1_m_s']:>5.3g}{sym[v['e_1_m_s']]}   "
            f"{r['e_s_m']:>9.3e} {p['e_s_m']:>8.2g} {q['e_s_m']:>7.3g}{sym[v['e_s_m']]}   "
            f"{r['e_F_m']:>9.3e}")
    for r in a.extra:  # controllers not in the paper: ours only
        lines.append(
            f"{r['controller']:<9} {r['e_max_m']:>10.3e} {'-':>8} {'':>6}   "
            f"{r['e_1_mm_s']:>10.4g} {'-':>8} {'':>6}   {r['e_s_m']:>9.3e} {'-':>8} "
            f"{'':>8}   {r['e_F_m']:>9.3e}   (not in the paper)")
    c = a.counts()
    lines.append(f"verdicts: = matches (within {FACTOR:g}x) {c['matches']}, e explained "
                 f"{c['explained']}, p partly explained {c['partly explained']}, ~ inconclusive "
                 f"{c['inconclusive']}, ? open {c['open']}")
    lines.append("")
    lines.append(f"before the move (t < {a.move_s:g} s; disturbances from {a.onset_s:g} s, "
                 f"'literal': from t = 0) and in the retraction:")
    lines.append(f"{'controller':<9} {'max|z1| [m]':>11} {'w [rad/s]':>15}   "
                 f"{'literal: max|z1|':>16} {'w [rad/s]':>15}   {'retraction osc.':>15}")
    for r in a.rows:
        pm, pl, rt = r["pre_move"], r["pre_move_literal"], r["retraction"]
        lines.append(
            f"{r['controller']:<9} {pm['z1_max_m']:>11.3g} "
            f"{_range(pm):>15}   {pl['z1_max_m']:>16.3g} {_range(pl):>15}   "
            f"{rt['index_rad_s']:>8.3g} rad/s{' CYCLE' if rt['limit_cycle'] else ''}")
    for r in a.extra:
        pm, rt = r["pre_move"], r["retraction"]
        lines.append(
            f"{r['controller']:<9} {pm['z1_max_m']:>11.3g} {_range(pm):>15}   {'-':>16} "
            f"{'-':>15}   {rt['index_rad_s']:>8.3g} rad/s{' CYCLE' if rt['limit_cycle'] else ''}")
    return "\n".join(lines)


def _range(pm):
    return f"[{pm['w_min_rad_s']:.4g}, {pm['w_max_rad_s']:.4g}]"


def format_ranking(rank: dict) -> str:
    rb = rank.get("robust", {})

    def robust(rid):
        x = rb.get(rid)
        if x is None:
            return ""
        return f"; under the perturbations: {x['verdict']}" + (
            f" (flipped by {x['flipped_by']})" if x["flipped_by"] else "")

    out = []
    for key in KEYS + ("e_F_m",):
        rk = rank[key]
        out.append(f"ranking {key:<8}: {' < '.join(rk['order'])}"
                   f"  (C1-high best: {'yes' if rk['C1_high_best'] else 'NO'}"
                   f"{robust(f'C1_high_best.{key}')}; "
                   f"C1-low second: {'yes' if rk['C1_low_second'] else 'NO'})")
    out.append(f"C4 worst on e_max: {'yes' if rank['C4_worst_e_max'] else 'NO'}"
               f"{robust('C4_worst.e_max_m')}")
    return "\n".join(out)


def format_variants(a: Assessment) -> str:
    out = ["C2 with and without its robust terms (C2-plain), on our reading and the literal:"]
    for v in a.variants:
        out.append(f"  {v['controller']:<8} {v['reading']:<7}: ||e||_max {v['e_max_m']:.3e} m at "
                   f"{v['e_max_at_s']:.3g} s (after the move {v['e_max_after_move_m']:.3e} m), "
                   f"||e||_1 {v['e_1_mm_s']:.4g} mm s; before the move max|z1| "
                   f"{v['pre_move']['z1_max_m']:.3g} m, w {_range(v['pre_move'])} rad/s")
    return "\n".join(out)
