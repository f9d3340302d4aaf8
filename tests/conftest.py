"""Shared fixtures. Tests run the CLI in-process through ``eha_analysis.cli.main``."""

import os
import sys

import pytest

from eha_analysis.core.params import Config

#: Set EHA_FULL=1 to run slow studies at full size (CI runs a reduced version).
FULL = os.environ.get("EHA_FULL", "") not in ("", "0")


@pytest.fixture(autouse=True)
def _close_the_tests_figures():
    """Close the figures a test left open (matplotlib warns beyond 20). Those of module- and
    session-scoped fixtures, set up before this function-scoped one, stay open."""
    plt = sys.modules.get("matplotlib.pyplot")
    before = set(plt.get_fignums()) if plt else set()
    yield
    plt = sys.modules.get("matplotlib.pyplot")
    for num in set(plt.get_fignums()) - before if plt else ():
        plt.close(num)


@pytest.fixture
def cfg():
    return Config()


@pytest.fixture
def run_cli(capsys):
    """Run the CLI in-process; return (exit code, stdout, stderr)."""
    from eha_analysis.cli import main

    def run(*argv):
        code = main([str(a) for a in argv])
        out, err = capsys.readouterr()
        return code, out, err

    return run


@pytest.fixture
def toml_file(tmp_path):
    """Write a TOML parameter file and return its path."""
    def write(text, name="params.toml"):
        path = tmp_path / name
        path.write_text(text)
        return path

    return write


class QuickReport:
    """A --quick build of the whole report, with the style problems of every figure it saved
    (:func:`eha_analysis.infra.plotting.check_figure`, recorded before each figure is saved)."""

    def __init__(self, result, figure_problems):
        self.result = result
        self.figure_problems = figure_problems


@pytest.fixture(scope="session")
def quick_report(tmp_path_factory):
    """One --quick build of the whole report for every test module that reads it (~30 s)."""
    import sys

    from eha_analysis.infra import plotting
    from eha_analysis.report import build_report

    problems = {}
    originals = {name: getattr(plotting, name) for name in ("save_figure", "figure_files")}

    def checked(name):
        def save(fig, outdir, stem):
            problems[stem] = plotting.check_figure(fig)
            return originals[name](fig, outdir, stem)
        return save

    # every module's save_figure, and figure_files (plotting.save_figures renders through it)
    patched = [(m, name) for mod, m in list(sys.modules.items()) if mod.startswith("eha_analysis")
               for name, fn in originals.items() if getattr(m, name, None) is fn]
    for m, name in patched:
        setattr(m, name, checked(name))
    # one process: the sections the builder would run in its second process
    # (builder.build_sections) must save their figures through the patched function too
    serial = os.environ.get("EHA_REPORT_SERIAL")
    os.environ["EHA_REPORT_SERIAL"] = "1"
    try:
        out = tmp_path_factory.mktemp("quick_report")
        res = build_report(Config(), out, quick=True, progress=False)
    finally:
        for m, name in patched:
            setattr(m, name, originals[name])
        if serial is None:
            del os.environ["EHA_REPORT_SERIAL"]
        else:
            os.environ["EHA_REPORT_SERIAL"] = serial
    return QuickReport(res, problems)
