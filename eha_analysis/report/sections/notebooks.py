"""Section 'notebooks': the notebooks executed headless and exported to offline HTML (with --notebooks).
"""

from __future__ import annotations

import dataclasses

from eha_analysis.report import notebooks
from eha_analysis.report.blocks import (
    Column,
    Section,
    Table,
    Text,
)
from eha_analysis.report.context import Unavailable, section


@section("notebooks", "Notebooks")
def build_notebooks(ctx):
    if not ctx.notebooks:
        raise Unavailable("Not executed in this build (`eha-analysis report --notebooks` "
                          "executes them and exports each to HTML under `notebooks/`).")
    runs = notebooks.run_all(ctx.out / "notebooks", quick=ctx.quick,
                             params_path=ctx.params_path, progress=ctx.progress,
                             directory=ctx.notebooks_dir or notebooks.NOTEBOOK_DIR)
    ctx.save_json("notebooks", [dataclasses.asdict(r) for r in runs])
    table = Table("notebooks", "The notebooks executed in this build, each exported to an "
                  "offline HTML page (equations as MathML) in the notebooks folder beside the "
                  "report.",
                  [Column("notebook"), Column("executed")],
                  [[_title(r.name), "without error" if r.status == "ok" else "with an error"]
                   for r in runs])
    failed = [r for r in runs if r.status != "ok"]
    if failed:
        return Section("notebooks", "Notebooks", [table], status="failed",
                       error="\n\n".join(f"{r.name}: {r.error}" for r in failed))
    return [Text("Five thin notebooks over the workbench's Python interface, to open in "
                 "JupyterLab; each can be rerun with other parameters."), table]


def _title(name: str) -> str:
    """A notebook's file name as a title: '02 Closed loop comparison'."""
    stem = name.rsplit(".", 1)[0]
    number, _, rest = stem.partition("_")
    return f"{number} {rest.replace('_', ' ').capitalize()}"
