"""Clean stops (infra/stops.py, infra/parallel.py): Ctrl-C and SIGTERM inside compiled runs,
children that end with their parent, user code under a time limit.

The commands run in a child process through a small driver that loads the compiled loop,
then writes "run" on a pipe each time a compiled run starts (infra.stops.run_stoppable,
wrapped), so the signal is sent while the loop runs: 100 RK4 sub-steps per sample make a
30 s run last 0.7 s here. Calling the loop directly instead (as before the fix) the
simulate case ends in SIGSEGV (exit -11, measured twice): numba's boxing of the loop's
returned tuple interrupted by the KeyboardInterrupt; other commands printed
``SystemError: CPUDispatcher(...) returned a result with an exception set``.
"""

import json
import os
import select
import signal
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest

from eha_analysis.infra import stops

DRIVER = textwrap.dedent("""
    import os, sys
    from eha_analysis.infra import stops
    from eha_analysis.simulation import engine
    engine.warmup()  # the compiled loop loaded (or compiled) before the first mark
    real = stops.run_stoppable
    def marked(*a, **kw):
        os.write(int(os.environ["EHA_TEST_MARK_FD"]), b"run\\n")
        return real(*a, **kw)
    stops.run_stoppable = marked
    from eha_analysis.cli import main
    sys.exit(main(sys.argv[1:]))
""")

SLOW = "[simulation]\nsubsteps = 100\n"


def _start(argv, tmp_path):
    r, w = os.pipe()
    env = {**os.environ, "EHA_TEST_MARK_FD": str(w)}
    proc = subprocess.Popen([sys.executable, "-c", DRIVER, *map(str, argv)], cwd=tmp_path,
                            env=env, pass_fds=(w,), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    os.close(w)
    return proc, r


def _wait_for_run(r, proc, timeout=120.0):
    """Block until the child starts a compiled run (its mark), or fail."""
    t_end = time.monotonic() + timeout
    while time.monotonic() < t_end:
        ready, _, _ = select.select([r], [], [], 0.5)
        if ready:
            if os.read(r, 64):
                return
            break  # the child closed the pipe: it ended
        if proc.poll() is not None:
            break
    out, err = proc.communicate(timeout=30)
    pytest.fail(f"no compiled run started (rc {proc.returncode}): {err[-2000:]}")


def interrupted(argv, tmp_path, sig=signal.SIGINT, after=0.3):
    """Run ``eha-analysis argv``, send ``sig`` ``after`` s into its first compiled run;
    return (exit code, stdout, stderr, seconds from the signal to the exit)."""
    proc, r = _start(argv, tmp_path)
    try:
        _wait_for_run(r, proc)
        time.sleep(after)
        t0 = time.monotonic()
        proc.send_signal(sig)
        out, err = proc.communicate(timeout=60)
        return proc.returncode, out, err, time.monotonic() - t0
    finally:
        os.close(r)
        if proc.poll() is None:
            proc.kill()


@pytest.fixture
def slow(tmp_path):
    path = tmp_path / "slow.toml"
    path.write_text(SLOW)
    return path


COMMANDS = {
    "simulate": ["simulate", "--engine", "fast", "--json"],
    "table2": ["table2", "--engine", "fast", "--json"],
    "sensitivity": ["sensitivity", "--engine", "fast", "--workers", "1", "--param", "K_x",
                    "--values", "3100,6200", "--json"],
    "calibrate": ["calibrate", "--fit", "D_p=1e-8:1e-5", "--cells", "C4.e_max", "--workers",
                  "1", "--json"],
    "montecarlo": ["montecarlo", "--controller", "C4", "--n", "3", "--workers", "1", "--out",
                   "mc", "--json"],
}


@pytest.mark.parametrize("command", sorted(COMMANDS))
def test_sigint_during_a_compiled_run_segfault_or_systemerror(tmp_path, slow, command):
    # simulate, table2, sensitivity died with SIGSEGV (5 of 5 tries); calibrate and
    # montecarlo printed a traceback ending in SystemError: CPUDispatcher(...) returned a
    # result with an exception set
    code, out, err, took = interrupted(COMMANDS[command] + ["--params", slow], tmp_path)
    assert code == 130, (code, err[-2000:])
    assert err == "error: interrupted\n", err[-2000:]
    assert out == ""
    assert took < 10.0  # the loop stopped at its flag, not at the end of the runs
    if command == "montecarlo":  # nothing half written: every row line complete
        runs = tmp_path / "mc" / "runs.jsonl"
        if runs.exists():
            data = runs.read_bytes()
            assert not data or data.endswith(b"\n")
            for line in data.splitlines():
                json.loads(line)
        assert not (tmp_path / "mc" / "study.lock").exists()


def test_sigterm_during_a_compiled_run_ends_with_143(tmp_path, slow):
    code, out, err, took = interrupted(COMMANDS["simulate"] + ["--params", slow, "--out",
                                                               "run.nc"], tmp_path,
                                       sig=signal.SIGTERM)
    assert (code, err, out) == (143, "error: interrupted\n", "")
    assert took < 10.0
    assert sorted(os.listdir(tmp_path)) == ["slow.toml"]  # no run file, no temporary file


def test_stopped_loop_ends_within_a_sample_and_a_direct_run_is_bitwise_the_same():
    from eha_analysis.core.params import Config
    from eha_analysis.simulation import engine

    cfg = Config()
    case = engine.prepare(cfg, "C1-high", duration=2.0)
    loop = engine.kernel()
    rec = np.empty((len(engine.RECORDED), case.n + 1))
    args = engine._loop_args(case, case.noise(), rec, np.empty((0, 0)), np.empty(case.n + 1),
                             engine.input_table(case))
    stop = stops.stop_flag()
    stop[0] = 1
    k, code, state, _ = loop(*args, stop)
    assert (k, code) == (0, engine.RUN_STOPPED)  # stopped before its first sample
    assert np.array_equal(state, case.x0)
    direct = loop(*args, stops.stop_flag())
    rec_direct = rec.copy()
    helper = stops.run_stoppable(loop, args)
    assert direct[:2] == helper[:2] == (-1, engine.RUN_COMPLETED)
    # bitwise, NaN-safe: the rows a controller does not record stay as the memory had them
    # (np.empty; NaN left there by an earlier test made array_equal False under the suite)
    assert direct[2].tobytes() == helper[2].tobytes() and rec_direct.tobytes() == rec.tobytes()


def test_time_limit_abandons_a_run_and_names_it():
    def spin(stop):
        while not stop[0]:
            time.sleep(0.01)
        return "stopped"

    t0 = time.monotonic()
    with pytest.raises(stops.TimeLimitExceeded, match=r"the spin did not finish within 0.2 s"):
        stops.run_stoppable(spin, (), timeout=0.2, what="the spin")
    assert time.monotonic() - t0 < 2.0


def test_deferred_signals_raise_after_the_block():
    got = []
    with pytest.raises(KeyboardInterrupt):
        with stops.deferred_signals():
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(0.05)
            got.append("block finished")
    assert got == ["block finished"]


def _children(pid):
    """PIDs of the live child processes of ``pid`` (Linux /proc)."""
    out = set()
    try:
        for tid in os.listdir(f"/proc/{pid}/task"):
            with open(f"/proc/{pid}/task/{tid}/children") as fh:
                out.update(int(c) for c in fh.read().split())
    except OSError:
        pass
    return out


def _alive(pid):
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def _gone(kids, within=15.0):
    """The processes of ``kids`` still alive after waiting up to ``within`` seconds."""
    t_end = time.monotonic() + within
    while time.monotonic() < t_end and any(_alive(k) for k in kids):
        time.sleep(0.2)
    return [k for k in kids if _alive(k)]


def _report_with_its_second_process(tmp_path):
    proc, r = _start(["report", "--quick", "--out", "rep"], tmp_path)
    _wait_for_run(r, proc, timeout=180)
    t_end = time.monotonic() + 60
    kids = set()
    # the second process (forked; where it is spawned, a resource tracker too)
    while time.monotonic() < t_end and not kids:
        kids = _children(proc.pid)
        time.sleep(0.2)
    assert kids, "the report started no second process"
    return proc, r, kids


@pytest.mark.skipif(not os.path.isdir("/proc"), reason="reads /proc")
def test_kill_9_of_report_leaves_its_second_process_and_resource_tracker(tmp_path):
    # they stayed alive for at least 30 minutes (363 MB), holding the dead parent's pipes
    proc, r, kids = _report_with_its_second_process(tmp_path)
    try:
        proc.kill()
        proc.wait(30)
        assert not _gone(kids)
    finally:
        os.close(r)
        for k in kids:
            if _alive(k):
                os.kill(k, signal.SIGKILL)


@pytest.mark.skipif(not os.path.isdir("/proc"), reason="reads /proc")
def test_sigterm_to_report_leaves_a_build_folder(tmp_path):
    proc, r, kids = _report_with_its_second_process(tmp_path)
    try:
        proc.send_signal(signal.SIGTERM)
        out, err = proc.communicate(timeout=60)
        assert proc.returncode == 143, err[-2000:]
        assert err.splitlines()[-1] == "error: interrupted" and "Traceback" not in err
        rep = tmp_path / "rep"
        assert [p.name for p in rep.iterdir() if p.name.startswith((".build-", ".old-"))] == []
        assert not (rep / "eha_report.html").exists()
        assert not _gone(kids)
    finally:
        os.close(r)
        if proc.poll() is None:
            proc.kill()
