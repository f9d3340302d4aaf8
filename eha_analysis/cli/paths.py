"""The ``paths`` command, and where the notebooks and examples are in an installation.

In a checkout of the repository (and an editable install) they are its ``notebooks/`` and
``examples/``. A wheel installs them as data files under ``<prefix>/share/eha-analysis/``
(pyproject.toml, ``[tool.setuptools.data-files]``); they are found there through the
distribution's record of its files (:mod:`importlib.metadata`), so a ``--user`` or other
install scheme is found as well.
"""

from __future__ import annotations

from pathlib import Path

from eha_analysis.infra.errors import ParameterError

#: The distribution's name (its metadata lists the installed data files).
DISTRIBUTION = "eha-analysis"
#: The folder of the data files under the installation prefix.
SHARE = ("share", "eha-analysis")
#: Where a checkout keeps them: the folder above the package.
CHECKOUT = Path(__file__).resolve().parents[2]


def _installed(kind: str) -> Path | None:
    """The installed data folder ``share/eha-analysis/<kind>`` (None if not installed)."""
    from importlib import metadata

    try:
        files = metadata.distribution(DISTRIBUTION).files or ()
    except metadata.PackageNotFoundError:
        return None
    for f in files:
        parts = Path(str(f)).parts
        for i in range(len(parts) - 2):
            if parts[i:i + 3] == (*SHARE, kind):
                folder = Path(f.locate()).resolve()
                for _ in range(len(parts) - i - 3):
                    folder = folder.parent
                return folder
    return None


def data_dir(kind: str) -> Path | None:
    """The folder of ``kind`` ("notebooks" or "examples"): the checkout's if this package runs
    from one, else the installed data files' (None if neither exists)."""
    local = CHECKOUT / kind
    if local.is_dir() and (CHECKOUT / "pyproject.toml").is_file():
        return local
    return _installed(kind)


def notebook_files(folder) -> list[Path]:
    """The notebooks ``NN_*.ipynb`` in ``folder``, in order (as the report runs them)."""
    return sorted(Path(folder).glob("[0-9][0-9]_*.ipynb"))


def notebooks_dir(given=None) -> Path:
    """The notebooks for ``report --notebooks``: ``given`` (``--notebooks-dir``) or
    :func:`data_dir`; a folder without notebooks ``NN_*.ipynb`` is a one-line error."""
    folder = Path(given) if given is not None else data_dir("notebooks")
    if folder is None:
        raise ParameterError("--notebooks: no notebooks found (neither a checkout's notebooks/ "
                             "nor the installed share/eha-analysis/notebooks); give the "
                             "folder with --notebooks-dir DIR")
    if not folder.is_dir() or not notebook_files(folder):
        raise ParameterError(f"--notebooks-dir {folder}: not a folder of notebooks "
                             "NN_*.ipynb (e.g. 01_model_and_parameters.ipynb)")
    return folder


def add_commands(sub):
    p = sub.add_parser(
        "paths", help="where the notebooks, examples and presets of this installation are",
        description="Print the folders of the notebooks (for JupyterLab and 'report "
                    "--notebooks'), the examples (e.g. the LQR controller for --controller "
                    "DIR/lqr_controller.py:LQR) and the parameter presets (for --params NAME) "
                    "of this installation: a checkout's own folders, or the data files a "
                    "plain 'pip install' puts under <prefix>/share/eha-analysis/.")
    which = p.add_mutually_exclusive_group()
    for kind in ("notebooks", "examples", "presets"):
        which.add_argument(f"--{kind}", action="store_true",
                           help=f"print only the {kind} folder (for use in a shell: "
                                f"\"$(eha-analysis paths --{kind})\")")
    p.set_defaults(func=cmd_paths)


def cmd_paths(args):
    from eha_analysis.cli import print_json
    from eha_analysis.core.params import PRESET_DIR

    found = {"notebooks": data_dir("notebooks"), "examples": data_dir("examples"),
             "presets": PRESET_DIR if PRESET_DIR.is_dir() else None}
    only = [k for k in found if getattr(args, k)]
    if only:
        k = only[0]
        if found[k] is None:
            raise ParameterError(f"--{k}: this installation has no {k} folder (a checkout's "
                                 f"{k}/ or share/eha-analysis/{k})")
        print(found[k])
        return 0
    if args.json:
        print_json({k: None if v is None else str(v) for k, v in found.items()})
        return 0
    for k, v in found.items():
        print(f"{k:<10} {v if v is not None else '(not installed)'}")
    return 0
