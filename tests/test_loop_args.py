"""The compiled loop's arguments are one documented structure (simulation/loop_args.py) whose
fields are the loop's parameters, in order."""

import ast
from pathlib import Path

import numpy as np

from eha_analysis.core.params import Config
from eha_analysis.simulation import engine
from eha_analysis.simulation.loop_args import LaneArgs, LoopArgs

TEMPLATE = Path(engine.__file__).parent / "templates" / "closed_loop.py"


def _loop_parameters() -> list:
    tree = ast.parse(TEMPLATE.read_text())
    fn = next(n for n in tree.body if isinstance(n, ast.FunctionDef) and n.name == "closed_loop")
    return [a.arg for a in fn.args.args]


def test_the_structure_names_the_loop_parameters_in_order():
    assert list(LoopArgs._fields) + ["stop"] == _loop_parameters()
    doc = Path(engine.__file__).with_name("loop_args.py").read_text()
    for name in LoopArgs._fields:  # each field has its comment
        assert "#: " in doc.split(f"    {name}:")[0].rsplit("\n", 2)[-2], name


def test_the_engine_builds_it_from_a_case():
    case = engine.prepare(Config(), "C1-high", duration=0.01)
    z1 = np.empty(case.n + 1)
    args = engine._loop_args(case, np.zeros((case.n + 1, 4)), np.empty((0, 0)),
                             np.empty((0, 0)), z1, np.empty((0, 0)))
    assert isinstance(args, LoopArgs) and args.dt == case.dt and args.n == case.n
    assert args.p is case.pvec and args.kind == case.kind


def test_the_lock_step_structure_names_its_loop_parameters_in_order():
    tree = ast.parse(TEMPLATE.read_text())
    fn = next(n for n in tree.body
              if isinstance(n, ast.FunctionDef) and n.name == "closed_loop_lanes")
    assert list(LaneArgs._fields) + ["stop"] == [a.arg for a in fn.args.args]
    doc = Path(engine.__file__).with_name("loop_args.py").read_text().split("class LaneArgs")[1]
    for name in LaneArgs._fields:  # each field has its comment
        assert "#: " in doc.split(f"    {name}:")[0].rsplit("\n", 2)[-2], name
