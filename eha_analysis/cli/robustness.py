"""The ``unknowns`` command: every Table 2 cell and ranking over the scenario assumptions
(:mod:`eha_analysis.analysis.robustness`)."""

from __future__ import annotations

from pathlib import Path

from eha_analysis import cli
from eha_analysis.cli.foundation import add_yes_large_option, check_work
from eha_analysis.infra.files import write_json


def add_commands(sub):
    p = sub.add_parser(
        "unknowns", help="which Table 2 cells and rankings survive the scenario assumptions",
        description="Run the five controllers at every level of every assumption the paper "
                    "leaves to us (trajectory duration and end position, load amplitude and "
                    "onset, shock amplitude, the disturbances' scales, the pump displacement "
                    "D_p; ranges in eha_analysis.analysis.robustness.ASSUMPTIONS), one at a "
                    "time, on the fast engine, and mark each Table 2 cell (within 1.25x of the "
                    "paper's value, below or above) and each ranking claim 'robust' or "
                    "'depends on' the assumptions that change it.")
    cli.add_params_option(p)
    cli.add_duration_option(p, "each run")
    cli.add_executor_options(p)
    cli.add_out_json_options(p, "the tornado figure (SVG + PNG) and robustness.json")
    add_yes_large_option(p)
    p.set_defaults(func=cmd_unknowns)


def cmd_unknowns(args):
    cfg = cli.checked_config(args)
    from eha_analysis.analysis import robustness

    n = sum(len(a.levels) for a in robustness.ASSUMPTIONS) + 1
    check_work(args, cfg, "unknowns", args.duration, runs=5 * n, engine="fast")
    st = robustness.study(cfg, duration=args.duration, executor=cli.executor_from(args),
                          progress=None)
    doc = st.to_dict()
    if args.out:
        from eha_analysis.figures.robustness import plot_tornado

        doc["figures"] = plot_tornado(st, args.out)
        doc["json_file"] = str(write_json(Path(args.out) / "robustness.json", doc))
    if args.json:
        cli.print_json(doc)
        return 0
    c = st.counts()
    print(f"{st.runs} runs in {st.wall_s:.3g} s on {st.workers} worker(s): {c['robust']} "
          f"conclusions robust, {c['depends']} depend on an assumption")
    for a in st.assumptions:
        print(f"  {a.label:<26} ours {a.nominal:g} {a.unit}, tried "
              f"{', '.join(f'{v:g}' for v in a.levels)} ({a.why})")
    for cid in st.conclusions:
        print(f"  {cid:<34} {st.conclusion(cid)}")
    if args.out:
        print("  figures: " + ", ".join(doc["figures"]))
    return 0
