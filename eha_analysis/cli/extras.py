"""The optional extras of the installation and the one-line error of a command that needs one.

A plain ``pip install eha-analysis`` is the core (python-control, numpy, scipy, sympy,
matplotlib, tqdm, gsw): ``simulate``, ``table2``, ``linearize``, ``margins``, the theorem
checks, ``montecarlo``, ``depth`` and the Python API. The ``fast`` extra adds numba, which
compiles the fast engine (without it the engine runs uncompiled, about 400 times slower,
and says so once: :func:`eha_analysis.infra.jit.note_uncompiled`); ``report``, ``dask`` and
``all`` include it. The rest comes with an extra
(pyproject.toml, ``[project.optional-dependencies]``); a command that needs one checks before
any work and stops with, e.g.::

    error: report needs the 'report' extra: pip install 'eha-analysis[report]' (missing: typst)

and exit code 2. The check looks the modules up (:func:`importlib.util.find_spec`) without
importing them.
"""

from __future__ import annotations

import importlib.util

from eha_analysis.infra.errors import EHAError

#: The modules each extra provides (import names), in the order they are checked.
MODULES = {
    "fast": ("numba",),
    "netcdf": ("xarray", "h5netcdf", "h5py", "pandas"),
    # the report runs some thousand simulations: uncompiled they would take hours
    "report": ("typst", "latex2mathml", "pypdf", "xarray", "h5netcdf", "h5py", "pandas",
               "numba"),
    "notebooks": ("nbformat", "nbclient", "nbconvert", "ipykernel", "ipywidgets"),
    "dask": ("dask", "distributed"),
    "fmu": ("fmpy",),
}


class MissingExtra(EHAError):
    """A command needs an optional extra that is not installed (CLI: one line, exit 2)."""


def missing(extra: str) -> list[str]:
    """The modules of ``extra`` that are not installed (in :data:`MODULES` order)."""
    out = []
    for name in MODULES[extra]:
        try:
            found = importlib.util.find_spec(name) is not None
        except (ImportError, ValueError):  # a broken or half-removed installation
            found = False
        if not found:
            out.append(name)
    return out


def message(what: str, extra: str, absent) -> str:
    """The one line: ``WHAT needs the 'EXTRA' extra: pip install ... (missing: ...)``."""
    return (f"{what} needs the '{extra}' extra: pip install 'eha-analysis[{extra}]' "
            f"(missing: {', '.join(absent)})")


def require(extra: str, what: str) -> None:
    """Raise :class:`MissingExtra` naming ``what`` (a command or an option) if a module of
    ``extra`` is not installed."""
    absent = missing(extra)
    if absent:
        raise MissingExtra(message(what, extra, absent))


def extra_of(module: str) -> str | None:
    """The extra that provides the top-level module ``module`` (None: none of ours)."""
    top = (module or "").split(".")[0]
    for extra, names in MODULES.items():
        if top in names:
            return extra
    return None


def missing_line(exc: ModuleNotFoundError, command) -> str | None:
    """The one line for an optional module found missing while a command ran (the checks
    before the work name the extra first; this covers a path they do not foresee), or None
    if the module is no extra's (a real error, left as it is)."""
    extra = extra_of(getattr(exc, "name", None) or "")
    if extra is None:
        return None
    return message(command or "this command", extra, [exc.name.split(".")[0]])
