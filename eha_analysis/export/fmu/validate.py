"""Checks of a built FMU before it replaces its target: the compiled library answers as an
FMI 2.0 model, and FMPy finds the archive valid."""

from __future__ import annotations

import ctypes
from pathlib import Path

from eha_analysis.infra.errors import EHAError


def check_library(so: Path) -> None:
    """Load the compiled model and ask it its FMI version (2.0, or a one-line error)."""
    try:
        lib = ctypes.CDLL(str(so))
    except OSError as exc:
        raise EHAError(f"export-fmu: the compiled library {Path(so).name} does not load: "
                       f"{exc}") from None
    lib.fmi2GetVersion.restype = ctypes.c_char_p
    if lib.fmi2GetVersion() != b"2.0":
        raise EHAError("export-fmu: the compiled library does not report FMI 2.0")


def validate_archive(path: Path) -> None:
    """FMPy's validation of the finished archive (a one-line error naming the first
    problem and how many more there are)."""
    from fmpy.validation import validate_fmu

    problems = validate_fmu(str(path))
    if problems:
        raise EHAError(f"export-fmu: FMPy finds the FMU invalid: {problems[0]}"
                       + (f" (and {len(problems) - 1} more)" if len(problems) > 1 else ""))


def held_input(w, dt: float):
    """FMPy's input signal for the FMU of a pump speed held over each sample: ``w[k]`` [rad/s]
    from ``k dt`` to ``(k + 1) dt`` [s] (a jump written as two rows at the same time, FMPy's
    input event), the load and mismatch inputs F, d1, d2 zero; a structured array with the
    FMU's input names."""
    import numpy as np

    n = len(w)
    rows = [(0.0, w[0])]
    for k in range(1, n):
        if w[k] != w[k - 1]:
            rows += [(k * dt, w[k - 1]), (k * dt, w[k])]
    rows.append((n * dt, w[-1]))
    return np.array([(t, v, 0.0, 0.0, 0.0) for t, v in rows],
                    dtype=[("time", float), ("w", float), ("F", float), ("d1", float),
                           ("d2", float)])
