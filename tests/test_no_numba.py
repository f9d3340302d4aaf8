"""The core without numba (the 'fast' extra): the fast engine runs the same arithmetic
uncompiled, says so once, and commands that need compiled speed name the extra."""

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from eha_analysis.core.params import Config
from eha_analysis.infra import jit
from eha_analysis.simulation.run import simulate

DURATION = 0.05  # s: uncompiled, a run of 50 samples takes well under a second

# a process where `import numba` fails, as after `pip install eha-analysis` alone
_NO_NUMBA = """
import sys
sys.modules["numba"] = None
import json
from eha_analysis.cli import extras
from eha_analysis.infra import jit
import eha_analysis as eha
runs = [eha.simulate(eha.Config(), "C1-high", duration={d}) for _ in range(2)]
print(json.dumps({{"installed": jit.installed(), "enabled": jit.enabled(),
                  "missing_fast": extras.missing("fast"),
                  "missing_report": extras.missing("report"),
                  "x1": runs[0].signals["x1"].tolist(), "w": runs[0].signals["w"].tolist(),
                  "same": bool((runs[0].signals["x1"] == runs[1].signals["x1"]).all())}}))
"""


@pytest.fixture(scope="module")
def uncompiled():
    env = {k: v for k, v in os.environ.items() if k != "EHA_NO_JIT"}
    p = subprocess.run([sys.executable, "-c", _NO_NUMBA.format(d=DURATION)],
                       capture_output=True, text=True, env=env, timeout=600)
    assert p.returncode == 0, p.stderr[-2000:]
    return p, json.loads(p.stdout.strip().splitlines()[-1])


def test_without_numba_the_fast_engine_runs_uncompiled_and_says_so_once(uncompiled):
    p, out = uncompiled
    assert not out["installed"] and not out["enabled"]
    assert p.stderr.count(jit.UNCOMPILED_NOTE) == 1  # two runs, one note
    assert "pip install 'eha-analysis[fast]'" in jit.UNCOMPILED_NOTE
    assert out["missing_fast"] == ["numba"] and "numba" in out["missing_report"]
    assert out["same"]


@pytest.mark.skipif(not jit.enabled(), reason="compares against the compiled engine")
def test_the_uncompiled_run_is_the_compiled_one(uncompiled):
    """The same arithmetic in Python and in machine code (no fastmath, no contraction):
    the same run bit for bit (measured over 1 s as well)."""
    _, out = uncompiled
    ref = simulate(Config(), "C1-high", duration=DURATION)
    for k in ("x1", "w"):
        assert np.array_equal(np.asarray(out[k]), ref.signals[k]), k


def test_no_note_where_numba_is_installed_or_turned_off_on_purpose(capsys, monkeypatch):
    monkeypatch.setattr(jit, "_NOTED", False)
    if jit.installed():
        assert jit.note_uncompiled() is False
    monkeypatch.setattr(jit, "_numba", None)
    monkeypatch.setattr(jit, "_DISABLED", True)  # EHA_NO_JIT=1: deliberate, no note
    assert jit.note_uncompiled() is False
    monkeypatch.setattr(jit, "_DISABLED", False)
    assert jit.note_uncompiled() is True and jit.note_uncompiled() is False
    assert capsys.readouterr().err.count(jit.UNCOMPILED_NOTE) == 1
