"""Export commands: ``export-fmu`` (the plant as an FMI 2.0 Model Exchange FMU).

The command imports what it runs (sympy, the C build) inside its function, so that
``eha-analysis --help`` stays quick.
"""

from __future__ import annotations

import math
from pathlib import Path

from eha_analysis.cli import add_params_option, print_json
from eha_analysis.infra.errors import ParameterError


def add_commands(sub):
    p = sub.add_parser(
        "export-fmu", help="write the plant as an FMI 2.0 Model Exchange FMU (linux64)",
        description="Needs the 'fmu' extra (pip install 'eha-analysis[fmu]'). Write the "
                    "simulation plant (states x1, x2, P1, P2, xc; inputs w [rad/s], "
                    "F [N], d1 [N], d2 [N/s]; outputs x1, x2, x3, P1, P2, xc, xc_dot) as an FMI "
                    "2.0 Model Exchange FMU for linux64: C code printed from the sympy "
                    "equations and compiled with the system C compiler ($CC, gcc or cc), the "
                    "FMI headers from FMPy. The valve, the end stops and the relief valves are "
                    "state events; where both valve positions push P1 - P2 back to zero the "
                    "FMU slides on P1 = P2 as the project's integrator does (Filippov). "
                    "Parameters start at the values of --params; the states start at rest. "
                    "The file is validated with FMPy and replaced only when complete.")
    p.add_argument("--out", required=True, metavar="FILE.fmu", help="the FMU to write (*.fmu)")
    add_params_option(p)
    p.add_argument("--position", default=None, metavar="X",
                   help="rest position of the start state x1 [m] (default: the scenario's start, "
                        "x_1d(0) = scenario.trajectory.x_start)")
    p.add_argument("--force", default=None, metavar="F",
                   help="force the start state holds [N]; the input F starts at it (default: "
                        "the scenario's F(0) + Delta d~_1(0))")
    p.add_argument("--model-identifier", default=None, metavar="NAME",
                   help="model identifier, the name of binaries/linux64/NAME.so (default "
                        "eha_plant)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=cmd_export_fmu)


def _number(text, option):
    if text is None:
        return None
    try:
        v = float(text)
    except ValueError:
        raise ParameterError(f"{option} {text!r}: not a number") from None
    if not math.isfinite(v):
        raise ParameterError(f"{option} {text!r}: must be a finite number")
    return v


def cmd_export_fmu(args):
    from eha_analysis.cli import extras
    from eha_analysis.core.params import load_config
    from eha_analysis.infra.files import check_writable

    extras.require("fmu", "export-fmu")  # FMPy: the FMI headers and the validation
    out = Path(args.out)
    if out.suffix.lower() != ".fmu":
        raise ParameterError(f"--out {out}: must end in .fmu (an FMU is a zip archive named "
                             "*.fmu)")
    position = _number(args.position, "--position")
    force = _number(args.force, "--force")
    cfg, _ = load_config(args.params)
    check_writable(out, "--out")

    from eha_analysis.export.fmu import MODEL_IDENTIFIER, export_fmu  # sympy, the C build

    info = export_fmu(cfg, out, position=position, force=force,
                      model_identifier=args.model_identifier or MODEL_IDENTIFIER)
    if args.json:
        print_json({"path": str(info.path), "guid": info.guid,
                    "model_identifier": info.model_identifier, "fmi_version": "2.0",
                    "fmi_type": "ModelExchange", "platform": "linux64",
                    "states": info.n_states, "inputs": info.n_inputs, "outputs": info.n_outputs,
                    "parameters": info.n_parameters,
                    "event_indicators": info.n_event_indicators,
                    "start_state": list(info.start_state), "compiler": info.compiler})
        return 0
    print(f"wrote {info.path} (FMI 2.0 Model Exchange, linux64, {info.model_identifier}.so; "
          f"GUID {info.guid})")
    print(f"  {info.n_states} states, {info.n_inputs} inputs, {info.n_outputs} outputs, "
          f"{info.n_parameters} parameters, {info.n_event_indicators} event indicators")
    x = info.start_state
    print(f"  start at rest: x1 = {x[0]:.6g} m, P1 = {x[2]:.6g} Pa, P2 = {x[3]:.6g} Pa")
    return 0
