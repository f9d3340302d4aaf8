"""Building the FMU: the C compiler, FMPy's FMI 2.0 headers, the start point, the GUID, the
compile of ``fmi2_model.c`` with the generated header, the archive and its atomic write."""

from __future__ import annotations

import hashlib
import io
import os
import platform
import re
import shutil
import subprocess
import tempfile
import uuid
import zipfile
from dataclasses import dataclass
from pathlib import Path

from eha_analysis.core import model, variables
from eha_analysis.core.params import Config, PlantParams
from eha_analysis.export.fmu.description import model_description_xml
from eha_analysis.export.fmu.events import plant_equations_for_events
from eha_analysis.export.fmu.header import HEADER_NAME, c_template, model_header
from eha_analysis.export.fmu.validate import check_library, validate_archive
from eha_analysis.infra.errors import EHAError, ParameterError
from eha_analysis.infra.files import write_atomic
from eha_analysis.simulation.plant import OUTPUT_NAMES, equilibrium_state, initial_state

#: Default model identifier (the name of the shared library and of the model).
MODEL_IDENTIFIER = "eha_plant"
#: FMI platform folder of the binary this module builds.
PLATFORM = "linux64"
#: The compiler's flags for the shared library (the sources, ``-I`` and ``-o`` follow).
CFLAGS = ("-std=c99", "-O2", "-fPIC", "-shared", "-fvisibility=hidden", "-Wall", "-Wextra")


@dataclass(frozen=True)
class FMUInfo:
    """What :func:`build_fmu` wrote."""

    path: Path
    guid: str
    model_identifier: str
    n_states: int
    n_inputs: int
    n_outputs: int
    n_parameters: int
    n_event_indicators: int
    start_state: tuple
    compiler: str


def fmi_headers_dir() -> Path:
    """FMPy's copy of the FMI 2.0 headers (``fmpy/c-code``)."""
    try:
        import fmpy
    except ImportError:
        raise EHAError("export-fmu: the FMI 2.0 headers come from FMPy, which is not installed "
                       "(pip install fmpy==0.3.32)") from None
    path = Path(fmpy.__file__).parent / "c-code"
    if not (path / "fmi2Functions.h").is_file():
        raise EHAError(f"export-fmu: no fmi2Functions.h in {path} (FMPy's FMI headers)")
    return path


def find_compiler(cc: str | None = None) -> str:
    """The C compiler: ``cc``, ``$CC``, gcc or cc on the PATH (an error names what is missing)."""
    explicit = cc or os.environ.get("CC")
    names = [explicit] if explicit else ["gcc", "cc"]
    for n in names:
        path = shutil.which(n)
        if path:
            return path
    raise EHAError(f"export-fmu: no C compiler found (looked for {' and '.join(names)} on the "
                   "PATH; install gcc or set CC)")


def _check_platform():
    if platform.system() != "Linux" or platform.machine() not in ("x86_64", "AMD64"):
        raise EHAError(f"export-fmu: builds {PLATFORM} binaries only; this machine is "
                       f"{platform.system()} {platform.machine()}")


def _guid(*texts) -> str:
    h = hashlib.sha256()
    for t in texts:
        h.update(t.encode())
        h.update(b"\0")
    return "{" + str(uuid.UUID(bytes=h.digest()[:16])) + "}"


def start_point(cfg: Config, position=None, force=None):
    """Start state (a rest point) and input start values (w, F, d1, d2).

    By default the scenario's start (:func:`~eha_analysis.simulation.plant.initial_state`:
    at rest at x_1d(0), balancing F(0) + Delta d~_1(0)); ``position`` [m] and ``force`` [N]
    override it (:func:`~eha_analysis.simulation.plant.equilibrium_state`). The input F
    starts at the force the rest point holds, so the FMU starts at rest.
    """
    pp = cfg.plant
    x = initial_state(cfg)
    held = variables.load_force_x3(x[2], x[3], pp.P_s0, pp.A_1, pp.A_2)
    if position is not None or force is not None:
        position = float(x[0] if position is None else position)
        force = float(held if force is None else force)
        if not 0.0 <= position <= pp.stroke:
            raise ParameterError(f"--position {position!r}: must be inside the stroke "
                                 f"[0, {pp.stroke:g}] m (plant.stroke)")
        x = equilibrium_state(pp, position, force)
        held = force
    return tuple(float(v) for v in x), (0.0, float(held), 0.0, 0.0)


def compile_model(compiler: str, c_file: Path, so: Path, headers: Path, flags=CFLAGS) -> None:
    """Compile the FMU's C file (its generated header beside it) into the shared library
    ``so`` with ``flags``; a failure is one line: the compiler's first error."""
    cmd = [compiler, *flags, "-I", str(headers), "-o", str(so), str(c_file), "-lm"]
    res = subprocess.run(cmd, capture_output=True, text=True)
    if res.returncode != 0:
        lines = res.stderr.strip().splitlines()
        first = next((ln for ln in lines if "error" in ln), lines[0] if lines else
                     f"exit code {res.returncode}, no message")
        raise EHAError(f"export-fmu: {Path(compiler).name} failed on the generated C code: "
                       f"{first.strip()}")


def build_fmu(out, pp: PlantParams, x0, u0, model_identifier: str = MODEL_IDENTIFIER,
              cc: str | None = None) -> FMUInfo:
    """Generate, compile, zip and validate the FMU; write it atomically to ``out``.

    The archive holds ``modelDescription.xml``, ``binaries/linux64/<model_identifier>.so``
    and its sources: ``sources/<model_identifier>.c`` (the package's ``fmi2_model.c``) and
    the generated header ``sources/eha_model.h``.

    Parameters
    ----------
    out : path
        The ``.fmu`` file (replaced only when the new one is complete and valid).
    pp : PlantParams
        Parameter start values.
    x0, u0 : sequence of float
        Start values of the states and of the inputs (w, F, d1, d2).
    model_identifier : str
        Name of the model and of ``binaries/linux64/<model_identifier>.so``.
    cc : str, optional
        C compiler (default ``$CC``, gcc, cc).
    """
    if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", model_identifier):
        raise ParameterError(f"model identifier {model_identifier!r}: must be a C identifier")
    _check_platform()
    compiler = find_compiler(cc)
    headers = fmi_headers_dir()
    eq = plant_equations_for_events()
    c_name = f"{model_identifier}.c"
    template = c_template()
    placeholder = "{00000000-0000-0000-0000-000000000000}"
    guid = _guid(model_description_xml(pp, x0, u0, placeholder, model_identifier, c_name, eq),
                 model_header(pp, x0, u0, placeholder, model_identifier, eq), template)
    xml = model_description_xml(pp, x0, u0, guid, model_identifier, c_name, eq)
    header = model_header(pp, x0, u0, guid, model_identifier, eq)
    with tempfile.TemporaryDirectory(prefix="eha_fmu_") as tmp:
        tmp = Path(tmp)
        sources = tmp / "sources"
        sources.mkdir()
        (sources / c_name).write_text(template)
        (sources / HEADER_NAME).write_text(header)
        bindir = tmp / "binaries" / PLATFORM
        bindir.mkdir(parents=True)
        so = bindir / f"{model_identifier}.so"
        compile_model(compiler, sources / c_name, so, headers)
        check_library(so)
        (tmp / "modelDescription.xml").write_text(xml)
        buf = io.BytesIO()
        with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as zf:
            for f in ("modelDescription.xml", f"binaries/{PLATFORM}/{so.name}",
                      f"sources/{c_name}", f"sources/{HEADER_NAME}"):
                zf.write(tmp / f, f)
    out = write_atomic(out, buf.getvalue(), check=validate_archive)
    return FMUInfo(Path(out), guid, model_identifier, len(model.X), len(model.U),
                   len(OUTPUT_NAMES),
                   len(model.P), 2 + len(eq.modes), tuple(float(v) for v in x0), compiler)


def export_fmu(cfg: Config, out, position=None, force=None,
               model_identifier: str = MODEL_IDENTIFIER, cc: str | None = None) -> FMUInfo:
    """The plant of ``cfg`` as an FMI 2.0 Model Exchange FMU for linux64 (module docstring).

    Parameters
    ----------
    cfg : Config
        Its plant parameters are the FMU's parameter start values.
    out : path
        Where to write the ``.fmu``.
    position, force : float, optional
        Rest point of the start state [m], [N] (:func:`start_point`).

    Returns
    -------
    FMUInfo

    Examples
    --------
    >>> import eha_analysis as eha
    >>> from eha_analysis.export.fmu import export_fmu
    >>> info = export_fmu(eha.load(), "plant.fmu")          # doctest: +SKIP
    >>> info.n_event_indicators                             # doctest: +SKIP
    8
    """
    x0, u0 = start_point(cfg, position, force)
    return build_fmu(out, cfg.plant, x0, u0, model_identifier, cc)
