"""The package's layers point down only and have no cycles (import-linter contracts), and the
generated model's cache key covers what its code depends on."""

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
LINT = Path(sys.executable).with_name("lint-imports")


def _lint(cwd):
    return subprocess.run([str(LINT)], cwd=cwd, capture_output=True, text=True, timeout=120)


@pytest.fixture(scope="module")
def copy(tmp_path_factory):
    """A copy of the package and its contracts, to plant violations in."""
    dst = tmp_path_factory.mktemp("arch")
    shutil.copytree(ROOT / "eha_analysis", dst / "eha_analysis",
                    ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copy(ROOT / "pyproject.toml", dst / "pyproject.toml")
    return dst


def test_contracts_hold_on_the_package():
    res = _lint(ROOT)
    assert res.returncode == 0, res.stdout[-3000:]
    assert "Contracts: 2 kept, 0 broken." in res.stdout


@pytest.mark.parametrize("module, line, broken", [
    # an upward import: the core may not know the analyses
    ("core/params.py", "from eha_analysis.analysis import table2  # planted\n", "Layers point down"),
    # a cycle inside a layer: sensors <-> observers
    ("simulation/sensors.py", "from eha_analysis.simulation import observers  # planted\n",
     "No import cycles"),
])
def test_a_planted_violation_breaks_a_contract(copy, module, line, broken):
    path = copy / "eha_analysis" / module
    original = path.read_text()
    try:
        path.write_text(original + "\n" + line)
        if "observers" in line:  # close the cycle from the other side too
            obs = copy / "eha_analysis/simulation/observers.py"
            obs.write_text(obs.read_text() + "\nfrom eha_analysis.simulation import sensors\n")
        res = _lint(copy)
        assert res.returncode != 0
        assert f"{broken}" in res.stdout and "BROKEN" in res.stdout, res.stdout[-2000:]
    finally:
        path.write_text(original)
        shutil.copy(ROOT / "eha_analysis/simulation/observers.py",
                    copy / "eha_analysis/simulation/observers.py")


def test_generated_model_key_covers_the_parameter_field_order(monkeypatch):
    from eha_analysis.core import generated, variables
    from eha_analysis.infra import gencache

    key = generated.key()
    assert key == gencache.cache_key(generated.SOURCES, variables.PARAM_NAMES)
    names = list(variables.PARAM_NAMES)
    names[0], names[1] = names[1], names[0]  # a reordered PlantParams field list
    assert gencache.cache_key(generated.SOURCES, names) != key
    assert gencache.cache_key(generated.SOURCES, variables.PARAM_NAMES + ("new_field",)) != key
    # every file the generated code is made from is in the key
    assert {p.name for p in generated.SOURCES} == {"model.py", "scenario.py", "params.py",
                                                   "variables.py", "integrator.py",
                                                   "oil_dispatch.py"}


def test_every_data_file_of_the_package_is_package_data():
    """A file of the package that is not Python (the presets, the FMU's C file) is listed in
    pyproject.toml's package-data, so that a wheel carries it."""
    import fnmatch
    import tomllib

    globs = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"][
        "package-data"]["eha_analysis"]
    data = [p.relative_to(ROOT / "eha_analysis").as_posix()
            for p in (ROOT / "eha_analysis").rglob("*")
            if p.is_file() and p.suffix not in (".py", ".pyc") and "__pycache__" not in p.parts]
    assert "export/fmu/fmi2_model.c" in data and "presets/paper-calibrated.toml" in data
    missing = [d for d in data if not any(fnmatch.fnmatch(d, g) for g in globs)]
    assert missing == []


#: Modules over the size limit (templates and the generated module aside): none.
OVER_600: dict = {}


def test_no_module_grows_over_600_lines():
    sizes = {p.relative_to(ROOT / "eha_analysis").as_posix(): len(p.read_text().splitlines())
             for p in (ROOT / "eha_analysis").rglob("*.py") if p.name != "generated.py"}
    over = {m: n for m, n in sizes.items() if n > 600}
    assert set(over) <= set(OVER_600), sorted(set(over) - set(OVER_600))
    assert all(n <= OVER_600[m] for m, n in over.items()), over
