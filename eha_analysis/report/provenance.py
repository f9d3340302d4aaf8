"""Provenance of a report: the command, the commit, the seeds, the libraries and the machine."""

from __future__ import annotations

import os
import platform
import shlex
import sys
from pathlib import Path

from eha_analysis import __version__
from eha_analysis.infra import provenance as infra_provenance

#: Libraries whose versions the report states besides those every result records
#: (:data:`eha_analysis.infra.provenance.LIBRARIES`).
REPORT_LIBRARIES = ("matplotlib", "pandas", "xarray", "typst", "latex2mathml", "nbclient",
                    "nbconvert", "ipykernel", "pypdf")


def library_versions() -> dict:
    """Versions of Python and every library the analysis and the report depend on."""
    return infra_provenance.library_versions(extra=REPORT_LIBRARIES)


def command_line(ctx) -> str:
    """The command that built the report: this process's own when it is ``eha-analysis``,
    otherwise (a build from Python or the tests) the command that builds the same report."""
    if Path(sys.argv[0]).name == "eha-analysis":
        return shlex.join(["eha-analysis", *sys.argv[1:]])
    argv = ["eha-analysis", "report", "--out", str(getattr(ctx, "target", ctx.out))]
    if ctx.params_path:
        argv += ["--params", str(ctx.params_path)]
    if ctx.quick:
        argv.append("--quick")
    if ctx.notebooks:
        argv.append("--notebooks")
    for spec in ctx.controllers:
        argv += ["--controller", spec]
    return shlex.join(argv)


def cpu_model() -> str:
    """The processor's model name (Linux), or the platform's processor string."""
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as fh:
            for line in fh:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def collect(ctx, seeds: dict) -> dict:
    """The provenance record of a build (also written to ``results/provenance.json``), with
    ``seeds`` (every seed of the report's random draws, by what it draws)."""

    return {
        "package": "eha_analysis", "version": __version__, **infra_provenance.git_commit(),
        "command": command_line(ctx),
        "parameter_preset": "paper",
        "parameter_file": str(ctx.params_path) if ctx.params_path else None,
        "parameter_digest": ctx.cfg.digest(),
        "mode": "quick" if ctx.quick else "full",
        "closed_loop_duration_s": ctx.duration or ctx.cfg.simulation.duration,
        "date_utc": ctx.started_utc.isoformat(timespec="seconds"),
        "platform": platform.platform(),
        "machine": {"cpu": cpu_model(), "cores": os.cpu_count(),
                    "python": platform.python_version(), "system": platform.platform()},
        "seeds": dict(seeds),
        "libraries": library_versions(),
        "paper": "Nie, Liu, Lao, Chen, Electronics 2022, 11, 1286",
    }
