"""The notebooks: stored without outputs, a tagged parameters cell, and every one executes
headless with reduced parameters and exports to offline HTML (as ``report --notebooks``)."""

import json

import nbformat
import pytest

from eha_analysis.report import notebooks

PATHS = notebooks.notebook_paths()


def test_the_five_notebooks_exist():
    assert [p.name[:2] for p in PATHS] == ["01", "02", "03", "04", "05"]


@pytest.mark.parametrize("path", PATHS, ids=lambda p: p.stem)
def test_notebook_is_stored_clean_with_a_parameters_cell(path):
    nb = nbformat.read(path, as_version=4)
    nbformat.validate(nb)
    code = [c for c in nb.cells if c.cell_type == "code"]
    assert all(c.outputs == [] and c.execution_count is None for c in code), \
        f"{path.name}: clear the outputs before committing"
    tagged = [c for c in code if "parameters" in c.metadata.get("tags", [])]
    assert len(tagged) == 1
    for name in ("QUICK", "DURATION", "INTERACTIVE", "PARAMS_FILE"):
        assert f"{name} =" in tagged[0].source
    assert "eha_analysis" in "".join(c.source for c in code)


def test_inject_parameters_follows_papermill():
    nb = nbformat.read(PATHS[0], as_version=4)
    notebooks.inject_parameters(nb, {"QUICK": True})
    notebooks.inject_parameters(nb, {"QUICK": False})  # replaces, never stacks
    tags = [c.metadata.get("tags", []) for c in nb.cells]
    i = tags.index(["parameters"])
    assert tags[i + 1] == ["injected-parameters"] and sum("injected-parameters" in t
                                                          for t in tags) == 1
    assert "QUICK = False" in nb.cells[i + 1].source


def test_every_notebook_executes_headless_and_exports_offline_html(tmp_path):
    runs = notebooks.run_all(tmp_path, quick=True, progress=False)
    assert [r.name for r in runs] == [p.name for p in PATHS]
    failed = {r.name: r.error[-2000:] for r in runs if r.status != "ok"}
    assert not failed, failed
    for r in runs:
        page = (tmp_path / r.html).read_text(encoding="utf-8")
        assert "http://" not in page and "https://" not in page, r.name
        assert "<script" not in page.lower(), r.name
        assert "data:image/png;base64" in page, f"{r.name}: no figure output"
        executed = json.loads((tmp_path / r.name).read_text())
        assert any(c.get("outputs") for c in executed["cells"] if c["cell_type"] == "code")
    assert "<math" in (tmp_path / "01_model_and_parameters.html").read_text()
