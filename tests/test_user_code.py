"""A user's controller module is their code: what it may do to the command that imports it.

Each case runs the command line in a child process (a step that never returns leaves a
thread spinning in the process that ran it, which must not be the test session's), with
the controller written to a file and selected by path, as a user selects theirs.
"""

import os
import signal
import subprocess
import sys
import textwrap
import time

import pytest

HEADER = textwrap.dedent("""
    from dataclasses import dataclass
    import numpy as np
    from eha_analysis.infra.jit import njit
    from eha_analysis.simulation.user import UserController, check_gains, gain

    @dataclass(frozen=True)
    class G:
        kp: float = gain(2.0, "1/s", "position error to velocity")

        def __post_init__(self):
            check_gains(self)

    def params(cfg, g):
        return np.array([g.kp, cfg.controller_model.A_1 / cfg.controller_model.D_p])
""")

HANG = HEADER + textwrap.dedent("""
    @njit
    def hang_step(state, meas, ref, est, params, dt):
        w = params[1] * (ref[1] + params[0] * (ref[0] - meas[0]))
        if ref[1] > 0.0:  # once the move has begun (the check before the run passes)
            x = 0.0
            while x >= 0.0:  # never ends
                x = x + 1.0
        return state, w

    HANG = UserController(name="HANG", gains=G, step=hang_step, parameters=params)
""")


def _module(tmp_path, name, text):
    path = tmp_path / f"{name}.py"
    path.write_text(text)
    return path


@pytest.fixture(scope="module")
def hang(tmp_path_factory):
    """The hanging controller, one file for the module (its compiled loop is cached after
    the first test: the cache key covers the file)."""
    return _module(tmp_path_factory.mktemp("hang"), "hang", HANG)


def cli(argv, tmp_path, timeout=120, **kw):
    """(exit code, stdout, stderr, seconds) of the command line in a child process."""
    t0 = time.monotonic()
    proc = subprocess.run([sys.executable, "-c", "import sys; from eha_analysis.cli import main;"
                           " sys.exit(main(sys.argv[1:]))", *map(str, argv)], cwd=tmp_path,
                          capture_output=True, text=True, timeout=timeout, **kw)
    return proc.returncode, proc.stdout, proc.stderr, time.monotonic() - t0


def one_line(err):
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and "Traceback" not in err, err
    return lines[0]


@pytest.mark.parametrize("argv", [
    ["simulate", "--engine", "fast", "--duration", "1.2"],
    ["simulate", "--engine", "python-control", "--duration", "1.2"],
    ["montecarlo", "--n", "2", "--workers", "1", "--out", "mc", "--duration", "1.2",
     "--no-figures"],
], ids=["simulate-fast", "simulate-python-control", "montecarlo"])
def test_step_function_that_never_returns_hangs(tmp_path, hang, argv):
    # simulate and montecarlo hung for good: now the run ends at its time limit
    code, out, err, took = cli(argv + ["--controller", f"{hang}:HANG", "--step-timeout", "2"],
                               tmp_path)
    line = one_line(err)
    assert code == 2, err
    assert "controller HANG" in line and "did not finish within 2 s" in line, line
    assert "--step-timeout" in line
    assert took < 60.0  # the process ended: the stuck thread did not keep it alive
    if argv[0] == "montecarlo":
        assert not (tmp_path / "mc" / "study.lock").exists()


def _cpu_s(pid):
    with open(f"/proc/{pid}/stat") as fh:
        f = fh.read().rsplit(")", 1)[1].split()
    return (int(f[11]) + int(f[12])) / os.sysconf("SC_CLK_TCK")


@pytest.mark.skipif(not os.path.isdir("/proc"), reason="reads /proc")
def test_ctrl_c_to_the_process_group_does_not_stop_a_hanging_step(tmp_path, hang):
    argv = ["simulate", "--engine", "fast", "--duration", "2", "--controller", f"{hang}:HANG"]
    proc = subprocess.Popen([sys.executable, "-c", "import sys; from eha_analysis.cli import "
                             "main; sys.exit(main(sys.argv[1:]))", *argv], cwd=tmp_path,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    try:
        t0, last = time.monotonic(), 0.0
        while time.monotonic() - t0 < 120:  # until a core spins in the step (1 s of CPU a s)
            time.sleep(1.0)
            cpu = _cpu_s(proc.pid)
            if time.monotonic() - t0 > 3.0 and cpu - last > 0.8:
                break
            last = cpu
        time.sleep(1.0)
        t0 = time.monotonic()
        os.killpg(proc.pid, signal.SIGINT)  # Ctrl-C in a terminal: the whole group
        out, err = proc.communicate(timeout=30)
        assert proc.returncode == 130 and err == "error: interrupted\n", err
        assert time.monotonic() - t0 < 10.0
    finally:
        if proc.poll() is None:
            proc.kill()


@pytest.mark.parametrize("call, shown", [("sys.exit(3)", "sys.exit(3)"),
                                         ("os._exit(0)", "os._exit(0)")])
def test_controller_module_ending_the_process_at_import(tmp_path, call, shown):
    # the command ended silently (exit 3, or 0 with an empty --json output)
    path = _module(tmp_path, "quits", "import os, sys\n" + call + "\n")
    code, out, err, _ = cli(["simulate", "--engine", "fast", "--json", "--controller",
                             f"{path}:X"], tmp_path)
    line = one_line(err)
    assert code == 2 and out == ""
    assert f"importing {path}" in line and f"called {shown}" in line, line


def test_controller_parameters_calling_sys_exit(tmp_path):
    text = HEADER + textwrap.dedent("""
        import sys

        @njit
        def step(state, meas, ref, est, params, dt):
            return state, 0.0

        def quits(cfg, g):
            sys.exit("bye")

        Q = UserController(name="Q", gains=G, step=step, parameters=quits)
    """)
    path = _module(tmp_path, "quits2", text)
    code, out, err, _ = cli(["simulate", "--engine", "fast", "--controller", f"{path}:Q"],
                            tmp_path)
    line = one_line(err)
    assert code == 2 and "controller Q" in line and "called sys.exit('bye')" in line, line


def test_importing_a_users_module_runs_their_code_documented_nowhere():
    from pathlib import Path

    from eha_analysis.core.catalog import CONTROLLER_HELP
    from eha_analysis.simulation import user

    root = Path(__file__).resolve().parents[1]
    assert "selecting one imports its module, which runs its code" in CONTROLLER_HELP
    assert "Selecting a controller runs its code" in user.__doc__
    assert "imports it, and importing a Python module **runs the" in user.__doc__
    assert "**Selecting a controller runs its code**" in (root / "README.md").read_text()
    assert "--step-timeout" in user.__doc__
