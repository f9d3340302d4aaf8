"""The README's speed section is the benchmarks' output, put between its two markers."""

import importlib.util
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


def _module():
    spec = importlib.util.spec_from_file_location("readme_speed",
                                                  ROOT / "benchmarks" / "readme_speed.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_only_the_part_between_the_markers_is_replaced():
    rs = _module()
    text = f"# head\n\n{rs.BEGIN}\nold numbers\n{rs.END}\n\n## after\n"
    new = f"{rs.BEGIN}\nnew numbers\n{rs.END}"
    assert rs.replace_section(text, new) == f"# head\n\n{new}\n\n## after\n"
    with pytest.raises(SystemExit, match="markers"):
        rs.replace_section("# no markers\n", new)


def test_the_readme_has_the_markers_and_every_benchmark_exists():
    rs = _module()
    text = (ROOT / "README.md").read_text()
    assert text.count(rs.BEGIN) == 1 and text.count(rs.END) == 1
    assert text.index(rs.BEGIN) < text.index(rs.END)
    for script, _, _ in rs.BENCHMARKS:
        assert (ROOT / "benchmarks" / script).is_file(), script
