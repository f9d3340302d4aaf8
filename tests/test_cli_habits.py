"""The command line's habits: --version, python -m, an Examples block in every --help, --json
on every command (the result alone on stdout), --quiet and --progress, and the one-line error
of a command whose optional extra is not installed."""

import json
import os
import shlex
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import pytest

import eha_analysis
from eha_analysis import cli
from eha_analysis.cli import extras, paths
from eha_analysis.infra import parallel
from eha_analysis.infra.errors import ParameterError


def _commands():
    parser = cli.build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    return parser, sub.choices


COMMANDS = sorted(_commands()[1])


def test_every_command_is_listed():
    assert {"simulate", "table2", "linearize", "theorem1", "theorem2", "report", "figures",
            "montecarlo", "export-fmu", "paths", "depth", "params", "open-loop", "margins",
            "observer-poles", "sensitivity", "unknowns", "calibrate"} <= set(COMMANDS)


def test_version_names_ours_and_the_libraries(capsys):
    with pytest.raises(SystemExit) as exc:
        cli.main(["--version"])
    assert exc.value.code == 0
    out = capsys.readouterr().out
    assert out.count("\n") == 1
    assert out.startswith(f"eha-analysis {eha_analysis.__version__} (Python ")
    from importlib import metadata

    for lib in ("control", "numpy", "scipy", "sympy", "numba"):
        try:
            assert f"{lib} {metadata.version(lib)}" in out
        except metadata.PackageNotFoundError:  # numba: the 'fast' extra, not in the core
            assert lib == "numba" and "numba not installed" in out


def test_python_m_runs_the_command_line():
    env = {**os.environ, "PYTHONDONTWRITEBYTECODE": "1"}
    r = subprocess.run([sys.executable, "-m", "eha_analysis", "--version"], capture_output=True,
                       text=True, env=env, timeout=120)
    assert r.returncode == 0 and r.stdout.startswith("eha-analysis ") and r.stderr == ""
    r = subprocess.run([sys.executable, "-m", "eha_analysis", "--help"], capture_output=True,
                       text=True, env=env, timeout=120)
    assert r.returncode == 0
    for name in ("simulate", "table2", "linearize", "report", "paths", "examples:"):
        assert name in r.stdout
    r = subprocess.run([sys.executable, "-m", "eha_analysis", "simulate", "--engine", "x"],
                       capture_output=True, text=True, env=env, timeout=120)
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "--engine" in r.stderr


@pytest.mark.parametrize("name", COMMANDS)
def test_help_has_examples_that_parse(name):
    """Every command's --help ends in an examples block; each example is a valid command line
    of that command (argparse accepts it), so the examples cannot rot."""
    parser, choices = _commands()
    text = choices[name].format_help()
    assert "\nexamples:\n" in text
    lines = [ln.strip() for ln in text.split("\nexamples:\n", 1)[1].splitlines() if ln.strip()]
    assert len(lines) >= 2
    for line in lines:
        argv = shlex.split(line)
        assert argv[0] == "eha-analysis" and argv[1] == name, line
        args = parser.parse_args(argv[1:])
        assert args.command == name and callable(args.func)


@pytest.mark.parametrize("name", COMMANDS)
def test_every_command_has_json_quiet_and_progress(name):
    _, choices = _commands()
    opts = {s for a in choices[name]._actions for s in a.option_strings}
    assert {"--json", "--quiet", "-q", "--progress"} <= opts


def test_quiet_and_progress_exclude_each_other(capsys):
    with pytest.raises(SystemExit) as exc:
        cli.main(["params", "--quiet", "--progress"])
    out, err = capsys.readouterr()
    assert exc.value.code == 2 and out == "" and err.count("\n") == 1 and "--progress" in err


@pytest.mark.parametrize("argv", [
    ("params",),
    ("params", "--list-presets"),
    ("open-loop", "--speed", "100", "--duration", "0.5"),
    ("linearize", "--position", "0.15", "--model", "full"),
    ("observer-poles",),
    ("simulate", "--engine", "fast", "--duration", "1", "--controller", "C4"),
    ("theorem2", "--engine", "fast", "--duration", "2"),
    ("paths",),
])
def test_json_is_the_whole_stdout(run_cli, argv):
    code, out, _ = run_cli(*argv, "--json")
    assert code == 0
    doc = json.loads(out)  # nothing but the one object on stdout
    assert isinstance(doc, dict) and doc


def test_figures_json_lists_the_files(run_cli, tmp_path):
    code, out, _ = run_cli("figures", "--out", tmp_path, "--engine", "fast", "--duration", "1",
                           "--json")
    assert code == 0
    doc = json.loads(out)
    assert doc["engine"] == "fast" and len(doc["parameter_digest"]) >= 8
    files = [f for fs in doc["figures"].values() for f in fs]
    # Figures 3-8 and the chamber pressures, each as SVG and PNG
    assert sorted(doc["figures"]) == ["fig3_reference", "fig4_tracking_error",
                                      "fig5_pump_speed", "fig6_observers", "fig7_diaphragm",
                                      "fig8_volumes", "pressures"]
    assert len(files) == 14 and {f.rsplit(".", 1)[1] for f in files} == {"svg", "png"}
    assert all(os.path.getsize(f) > 1000 for f in files)


def test_montecarlo_plan_on_stderr_and_quiet_silences_it(run_cli, tmp_path):
    argv = ("montecarlo", "--controller", "C4", "--n", "2", "--duration", "0.5", "--workers",
            "1", "--no-figures", "--json")
    code, out, err = run_cli(*argv, "--out", tmp_path / "a")
    assert code == 0 and json.loads(out)["n_ok"] == 2
    # the plan line on stderr; no bar (stderr is not a terminal here)
    assert err.startswith("montecarlo C4: plan: 2 runs (0 done, 2 to run) on 1 worker;")
    assert err.count("\n") == 1 and "run/s" not in err
    code, out, err = run_cli(*argv, "--out", tmp_path / "b", "--quiet")
    assert code == 0 and json.loads(out)["n_ok"] == 2
    assert err == ""


def test_progress_environment_over_the_bars(monkeypatch, capsys):
    """--quiet turns every bar off (also one a caller asked for), --progress shows the
    terminal-only ones on a pipe; the environment variable reaches worker processes."""
    monkeypatch.delenv(parallel.PROGRESS_ENV, raising=False)
    assert [parallel.progress_mode(p) for p in (None, True, False)] == [None, True, False]
    monkeypatch.setenv(parallel.PROGRESS_ENV, "never")
    assert [parallel.progress_mode(p) for p in (None, True, False)] == [False, False, False]
    for _ in parallel.progress_bar(range(3), desc="quiet", progress=True):
        pass
    assert "quiet" not in capsys.readouterr().err
    monkeypatch.setenv(parallel.PROGRESS_ENV, "always")
    assert [parallel.progress_mode(p) for p in (None, True, False)] == [True, True, False]
    for _ in parallel.progress_bar(range(3), desc="shown", progress=None):
        pass
    err = capsys.readouterr().err
    assert "shown" in err and "3/3" in err


def test_cli_sets_and_restores_the_progress_environment(run_cli, monkeypatch):
    monkeypatch.delenv(parallel.PROGRESS_ENV, raising=False)
    seen = {}
    from eha_analysis.cli import foundation

    real = foundation.cmd_params

    def spy(args):
        seen["mode"] = os.environ.get(parallel.PROGRESS_ENV)
        return real(args)

    monkeypatch.setattr(foundation, "cmd_params", spy)
    parser = cli.build_parser()
    for flag, mode in (("--quiet", "never"), ("--progress", "always"), (None, None)):
        argv = ["params", "--json"] + ([flag] if flag else [])
        args = parser.parse_args(argv)
        assert args.func is spy
        code, out, _ = run_cli(*argv)
        assert code == 0 and json.loads(out)["plant"]
        assert seen["mode"] == mode
        assert parallel.PROGRESS_ENV not in os.environ  # restored after the command


# --------------------------------------------------------------------------- optional extras


@pytest.fixture
def without(monkeypatch):
    """Pretend the given top-level modules are not installed (for the extras' checks)."""
    import importlib.util

    real = importlib.util.find_spec

    def hide(*names):
        def find_spec(name, *a, **kw):
            return None if name.split(".")[0] in names else real(name, *a, **kw)

        monkeypatch.setattr(extras.importlib.util, "find_spec", find_spec)

    return hide


#: The report's own extra is checked first: without it (a core-only installation) the tests
#: of the report's options cannot reach them.
needs_report = pytest.mark.skipif(bool(extras.missing("report")),
                                  reason="the 'report' extra is not installed")


@pytest.mark.parametrize("argv, missing, extra, what", [
    (("report", "--out", "{tmp}/r"), "typst", "report", "report"),
    pytest.param(("report", "--out", "{tmp}/r", "--notebooks"), "nbclient", "notebooks",
                 "report --notebooks", marks=needs_report),
    (("simulate", "--out", "{tmp}/run.nc", "--engine", "fast"), "h5netcdf", "netcdf",
     "simulate --out"),
    (("table2", "--out", "{tmp}/t"), "xarray", "netcdf", "table2 --out"),
    (("export-fmu", "--out", "{tmp}/p.fmu"), "fmpy", "fmu", "export-fmu"),
    (("montecarlo", "--controller", "C4", "--n", "2", "--out", "{tmp}/mc",
      "--dask-scheduler", "tcp://127.0.0.1:1"), "distributed", "dask", "--dask-scheduler"),
    (("calibrate", "--data", "{tmp}/series.csv", "--controller", "C4", "--fit",
      "plant.G_v=1e-14:1e-10"), "pandas", "netcdf", "calibrate --data"),
])
def test_missing_extra_is_one_line_exit_2(run_cli, without, tmp_path, argv, missing, extra,
                                         what):
    (tmp_path / "series.csv").write_text("time,x1\n0,0.05\n0.1,0.05\n")
    # the error lists every module of the extra that is absent: the hidden one, and in a
    # core-only installation (CI's lowest-versions job) the others too
    before = extras.missing(extra)
    absent = [m for m in extras.MODULES[extra] if m == missing or m in before]
    without(missing)
    code, out, err = run_cli(*[a.replace("{tmp}", str(tmp_path)) for a in argv])
    assert code == 2 and out == ""
    assert err == (f"error: {what} needs the '{extra}' extra: pip install "
                   f"'eha-analysis[{extra}]' (missing: {', '.join(absent)})\n")
    assert missing in absent
    assert not any(p.name in ("r", "t", "mc", "run.nc", "p.fmu") for p in tmp_path.iterdir())


def test_every_extra_checked_is_declared():
    """The extras the CLI names are those of pyproject.toml, and each module listed is one
    the [all] lock installs."""
    import tomllib
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    declared = tomllib.loads((root / "pyproject.toml").read_text())["project"][
        "optional-dependencies"]
    assert set(extras.MODULES) <= set(declared)
    assert {"report", "notebooks", "dask", "fmu", "docs", "test", "all"} <= set(declared)
    if os.environ.get("EHA_CORE_TESTS"):  # CI's core-only job: the extras are absent
        assert extras.missing("report") and extras.missing("fmu")
        return
    for extra in extras.MODULES:  # the test environment is [all]
        assert extras.missing(extra) == []


def test_module_not_found_during_a_command_names_the_extra():
    exc = ModuleNotFoundError("No module named 'typst'", name="typst")
    assert extras.missing_line(exc, "report") == (
        "report needs the 'report' extra: pip install 'eha-analysis[report]' (missing: typst)")
    sub = ModuleNotFoundError("No module named 'distributed.comm'", name="distributed.comm")
    assert "'dask' extra" in extras.missing_line(sub, "sensitivity")
    assert extras.missing_line(ModuleNotFoundError("x", name="numpyy"), "simulate") is None


def test_module_not_found_inside_a_command_is_one_line(run_cli, monkeypatch):
    from eha_analysis.cli import foundation

    def needs_pypdf(args):
        raise ModuleNotFoundError("No module named 'pypdf'", name="pypdf")

    monkeypatch.setattr(foundation, "cmd_params", needs_pypdf)
    code, out, err = run_cli("params")
    assert code == 2 and out == ""
    assert err == ("error: params needs the 'report' extra: pip install "
                   "'eha-analysis[report]' (missing: pypdf)\n")


# --------------------------------------------------------------------------- report, paths


@needs_report
def test_report_json_and_notebooks_dir(run_cli, monkeypatch, tmp_path):
    """report --json prints the build's sections and files; --notebooks-dir is the folder the
    notebooks section executes (a setting of the build, so both build processes see it)."""
    import eha_analysis.report as report

    nb = tmp_path / "nbs"
    nb.mkdir()
    (nb / "01_first.ipynb").write_text("{}")
    seen = {}

    def fake_build(cfg, out, **kw):
        seen["kw"] = kw
        sec = SimpleNamespace(id="model", status="ok", elapsed_s=1.5, verdict="holds",
                              error="")
        return SimpleNamespace(ok=True, out=out, target=out, elapsed_s=2.0, sections=[sec],
                               failed=[], files={"html": out / "eha_report.html",
                                                 "pdf": out / "eha_report.pdf",
                                                 "results": out / "results"})

    monkeypatch.setattr(report, "build_report", fake_build)
    code, out, err = run_cli("report", "--out", tmp_path / "r", "--quick", "--notebooks",
                             "--notebooks-dir", nb, "--json", "--quiet")
    assert code == 0, err
    doc = json.loads(out)
    assert doc["ok"] is True and doc["sections"] == [
        {"id": "model", "status": "ok", "elapsed_s": 1.5, "verdict": "holds", "error": None}]
    assert doc["files"]["pdf"].endswith("eha_report.pdf")
    assert Path(seen["kw"]["notebooks_dir"]) == nb and seen["kw"]["progress"] is False
    assert seen["kw"]["notebooks"] is True and seen["kw"]["quick"] is True


@needs_report
def test_report_notebooks_dir_errors(run_cli, tmp_path):
    code, out, err = run_cli("report", "--out", tmp_path / "r", "--notebooks-dir", tmp_path)
    assert code == 2 and err.count("\n") == 1 and "only with --notebooks" in err
    code, out, err = run_cli("report", "--out", tmp_path / "r", "--notebooks",
                             "--notebooks-dir", tmp_path)
    assert code == 2 and err.count("\n") == 1 and "NN_*.ipynb" in err
    assert not (tmp_path / "r").exists()


def test_paths_of_this_installation(run_cli):
    """A checkout (editable install) shows its own folders; an installed wheel (CI's
    lowest-versions job) the data files under share/eha-analysis/."""
    code, out, _ = run_cli("paths", "--json")
    assert code == 0
    doc = json.loads(out)
    root = paths.CHECKOUT
    if (root / "pyproject.toml").is_file():
        assert doc["notebooks"] == str(root / "notebooks")
        assert doc["examples"] == str(root / "examples")
    else:
        for kind in ("notebooks", "examples"):
            assert doc[kind].endswith(os.path.join("share", "eha-analysis", kind))
    assert os.path.isfile(os.path.join(doc["examples"], "lqr_controller.py"))
    code, out, _ = run_cli("paths", "--notebooks")
    assert code == 0 and out == f"{doc['notebooks']}\n"
    assert len(paths.notebook_files(doc["notebooks"])) == 5


def test_paths_finds_the_installed_data_files(monkeypatch, tmp_path):
    """A wheel's data files: found through the distribution's file record, wherever the
    scheme put them (here a fake prefix)."""
    from importlib import metadata

    prefix = tmp_path / "prefix"
    site = prefix / "lib" / "python3.11" / "site-packages"
    share = prefix / "share" / "eha-analysis" / "notebooks"
    share.mkdir(parents=True)
    (share / "01_model.ipynb").write_text("{}")
    site.mkdir(parents=True)

    class File(str):
        def locate(self):
            return site / self

    dist = SimpleNamespace(files=[File("eha_analysis/__init__.py"),
                                  File("../../../share/eha-analysis/notebooks/01_model.ipynb")])
    monkeypatch.setattr(metadata, "distribution", lambda name: dist)
    monkeypatch.setattr(paths, "CHECKOUT", tmp_path / "no-checkout")
    assert paths.data_dir("notebooks") == share.resolve()
    assert paths.data_dir("examples") is None
    assert paths.notebooks_dir() == share.resolve()
    with pytest.raises(ParameterError, match="--notebooks-dir"):
        paths.notebooks_dir(tmp_path)


def test_one_default_engine_for_the_cli_and_the_api():
    import inspect

    import eha_analysis as eha
    from eha_analysis.cli import build_parser

    # the API's simulate and every command with --engine default to the fast engine
    assert inspect.signature(eha.simulate).parameters["engine"].default == "fast"
    parser = build_parser()
    for argv in (["simulate", "--controller", "C1-high"], ["table2"],
                 ["figures", "--out", "x"]):
        assert parser.parse_args(argv).engine == "fast", argv
