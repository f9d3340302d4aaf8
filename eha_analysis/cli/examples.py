"""The Examples block of every command's ``--help`` (tests parse each line as a command).

A command whose parser sets its own ``epilog`` (``depth``) keeps it; every other command
takes its lines from :data:`EXAMPLES`.
"""

from __future__ import annotations

#: Command name -> example command lines, most common first.
EXAMPLES = {
    "params": [
        "eha-analysis params",
        "eha-analysis params --params my_plant.toml --json",
        "eha-analysis params --list-presets",
    ],
    "open-loop": [
        "eha-analysis open-loop --speed 200 --duration 1",
        "eha-analysis open-loop --speed -400 --duration 3 --no-load --json",
    ],
    "report": [
        "eha-analysis report --out reports",
        "eha-analysis report --out /tmp/quick --quick",
        "eha-analysis report --out reports --notebooks",
        "eha-analysis report --out reports --controller my_controller.py:PI --json",
    ],
    "simulate": [
        "eha-analysis simulate",
        "eha-analysis simulate --controller C2 --engine fast --json",
        "eha-analysis simulate --controller C1-high --gain k1=20 --duration 10",
        "eha-analysis simulate --controller C4 --w-max 300 --out run_C4.nc",
    ],
    "table2": [
        "eha-analysis table2",
        "eha-analysis table2 --engine fast --explain",
        "eha-analysis table2 --json --out results/table2",
    ],
    "figures": [
        "eha-analysis figures --out figures",
        "eha-analysis figures --out figures --engine fast --duration 10",
    ],
    "montecarlo": [
        "eha-analysis montecarlo --controller C1-high --n 200 --out mc",
        "eha-analysis montecarlo --controller C4 --n 1000 --out mc --resume --workers 2",
        "eha-analysis montecarlo --controller C2 --n 50 --out mc --quiet --json",
    ],
    "linearize": [
        "eha-analysis linearize --position 0.15",
        "eha-analysis linearize --position 0.05 --model full --direction retract --json",
        "eha-analysis linearize --position 0.15 --force 200 --out linear",
    ],
    "margins": [
        "eha-analysis margins",
        "eha-analysis margins --controllers C1-high,C4 --positions 0.1,0.2 --json",
    ],
    "observer-poles": [
        "eha-analysis observer-poles",
        "eha-analysis observer-poles --eps 0.01 --dt 0.0005 --json",
        "eha-analysis observer-poles --tracking --duration 5 --out observers",
    ],
    "sensitivity": [
        "eha-analysis sensitivity --param K_x --values 1550,3100,6200",
        "eha-analysis sensitivity --param depth --values 0,3000,6000 --controller C1-high,C2",
        "eha-analysis sensitivity --tornado --metric e_1_mm_s --engine fast --json",
    ],
    "theorem1": [
        "eha-analysis theorem1",
        "eha-analysis theorem1 --controller C2 --eps 0.01 --engine fast --json",
        "eha-analysis theorem1 --study --out theorem1",
    ],
    "theorem2": [
        "eha-analysis theorem2",
        "eha-analysis theorem2 --engine fast --json --out theorem2",
    ],
    "unknowns": [
        "eha-analysis unknowns",
        "eha-analysis unknowns --duration 10 --workers 2 --out unknowns --json",
    ],
    "calibrate": [
        "eha-analysis calibrate --fit plant.D_p=1e-8:1e-5",
        "eha-analysis calibrate --fit plant.D_p=1e-8:1e-5 --cells C4.e_max,C4.e_1 --json",
        "eha-analysis calibrate --data measured.csv --controller C4 --fit plant.G_v=1e-14:1e-10",
    ],
    "export-fmu": [
        "eha-analysis export-fmu --out eha_plant.fmu",
        "eha-analysis export-fmu --out plant.fmu --position 0.15 --force 200 --json",
    ],
    "paths": [
        "eha-analysis paths",
        "eha-analysis paths --examples",
        "eha-analysis paths --json",
    ],
}


def epilog(lines) -> str:
    """The ``examples:`` block of a ``--help`` (kept as written by the CLI's formatter)."""
    return "examples:\n" + "".join(f"  {line}\n" for line in lines)
