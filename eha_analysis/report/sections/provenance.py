"""Section 'provenance': how to rebuild this report (command, commit, seeds, versions, machine).

The build's status (which sections were built, how long each took, the lint's findings) is not
part of the report's text: it is in the status file beside the report
(:data:`eha_analysis.report.builder.STATUS_NAME`).
"""

from __future__ import annotations

from eha_analysis.report import provenance
from eha_analysis.report.blocks import (
    Column,
    Pre,
    Table,
    Text,
)
from eha_analysis.report.context import section


def seeds() -> dict:
    """Every seed the report's random draws use (the runs are otherwise deterministic)."""
    from eha_analysis.analysis import table2
    from eha_analysis.report.sections import montecarlo

    return {"Monte Carlo (each run i draws from the stream [seed, i])": montecarlo.MC_SEED,
            "sensor noise of the Table 2 perturbations": list(table2.NOISE_SEEDS),
            "sensor noise of the noise diagnostic": table2.NOISE_CHECK["seed"]}


@section("provenance", "Reproducibility", last=True)
def build_provenance(ctx):
    prov = provenance.collect(ctx, seeds())
    ctx.save_json("provenance", prov)
    dirty = {True: "yes: the working tree had uncommitted changes, so the commit alone does "
                   "not rebuild this report",
             False: "no: the commit rebuilds this report", None: "unknown"}[prov["dirty"]]
    mode = ("full: every closed-loop run over the whole scenario" if not ctx.quick else
            f"quick: closed-loop runs of {ctx.duration:g} s only, not comparable with the "
            f"paper")
    params = ("the paper preset" if not prov["parameter_file"] else
              f"the paper preset with the overrides of {prov['parameter_file']}")
    m = prov["machine"]
    rows = [["commit", prov["commit"]], ["uncommitted changes", dirty],
            ["parameter set", params],
            ["parameter digest (SHA-256, first 16 hexadecimal digits)",
             prov["parameter_digest"]],
            ["closed-loop runs", mode], ["date (UTC)", prov["date_utc"]],
            ["machine", "in the block above"]]
    seed_rows = [[k, ", ".join(str(x) for x in v) if isinstance(v, list) else str(v)]
                 for k, v in prov["seeds"].items()]
    libs = [[k.replace("_", "-"), v] for k, v in prov["libraries"].items()]
    return [
        Text("This report was made by the command below, from the commit in the table; "
             "every run in it is deterministic but for the seeded draws listed, so the same "
             "command at the same commit and library versions rebuilds it number for number"
             + (" (here only with the working tree's uncommitted changes too: the table "
                "says so)" if prov["dirty"] else
                "" if prov["dirty"] is False else " (whether the tree was clean is unknown)")
             + ". "
             "Every number it shows is also in the results folder beside it (CSV and JSON, in "
             "SI units), the figures as SVG."),
        Pre(f"git checkout {prov['commit']}\nmake setup\n.venv/bin/{prov['command']}\n\n"
            f"# built on: {m['cpu']}, {m['cores']} cores; {m['system']}; Python "
            f"{m['python']}"),
        Table("provenance", "What this report was made from.",
              [Column("item"), Column("value")], rows),
        Table("seeds", "The seeds of the report's random draws.",
              [Column("draws"), Column("seed")], seed_rows),
        Table("library_versions", "Library versions.", [Column("library"), Column("version")],
              libs),
    ]
