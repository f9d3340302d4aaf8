"""The one process lock and liveness check (infra/locks.py), as the Monte Carlo study and
the report's publish step use it: a dead PID's lock is taken over with a warning, a live
one refuses with one line naming the lock file and the PID (at once, or after waiting),
a reused PID is not its process, and the package asks the kernel in one place only."""

import errno
import json
import os
import re
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from eha_analysis.infra import locks
from eha_analysis.infra.errors import ParameterError
from eha_analysis.infra.locks import LockError, ProcessLock, owner_alive, pid_alive

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def dead_pid():
    child = subprocess.Popen([sys.executable, "-c", "pass"])
    child.wait()  # its PID is not running any more
    return child.pid


@pytest.fixture
def live_pid():
    child = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        yield child.pid
    finally:
        child.kill()
        child.wait()


def _note(path, pid, **extra):
    path.write_text(json.dumps({"pid": pid, "host": socket.gethostname(), "since": "then",
                                **extra}))


# ----------------------------------------------------------------------------- liveness
def test_liveness_of_pids(dead_pid, live_pid):
    assert pid_alive(os.getpid()) and pid_alive(live_pid) and pid_alive(str(live_pid))
    assert not pid_alive(dead_pid)
    # not a PID: no process (0 and -1 would address process groups in os.kill)
    for bad in (0, -1, True, False, None, "abc", "12a", 2 ** 40, 1.5, [1]):
        assert not pid_alive(bad), bad
    # a running PID with another start time is another process (the PID was reused)
    start = locks.process_start(live_pid)
    assert isinstance(start, int) and pid_alive(live_pid, start)
    assert pid_alive(live_pid, str(start))  # an earlier note's start written as text
    assert not pid_alive(live_pid, start + 1)


@pytest.mark.parametrize("exc, alive", [(ProcessLookupError(errno.ESRCH, "No such process"),
                                         False),
                                        (PermissionError(errno.EPERM, "not permitted"), True),
                                        (OSError(errno.EINVAL, "Invalid argument"), True)])
def test_only_no_such_process_means_gone(monkeypatch, exc, alive):
    # the stricter of the two former checks: what the kernel does not deny may run
    def kill(pid, sig):
        assert sig == 0
        raise exc

    monkeypatch.setattr(locks.os, "kill", kill)
    assert pid_alive(12345) is alive


def test_owner_notes(dead_pid):
    me = locks.owner_note()
    assert me["pid"] == os.getpid() and me["host"] == socket.gethostname()
    assert me["start"] == locks.process_start(os.getpid()) and len(me["token"]) == 32
    assert owner_alive(me)
    assert not owner_alive({"pid": dead_pid, "host": socket.gethostname()})
    assert owner_alive({"pid": dead_pid, "host": "elsewhere.example"})  # cannot be looked at
    assert not owner_alive({"pid": dead_pid})  # no host: judged on this one
    assert not owner_alive({"host": socket.gethostname()}) and not owner_alive(None)


def test_the_kernel_is_asked_in_one_place():
    calls = []
    for path in sorted((ROOT / "eha_analysis").rglob("*.py")):
        for n, line in enumerate(path.read_text().splitlines(), 1):
            if re.search(r"\bos\.kill\(", line.split("#", 1)[0]):
                calls.append(f"{path.relative_to(ROOT).as_posix()}:{n}")
    assert len(calls) == 1 and calls[0].startswith("eha_analysis/infra/locks.py:"), calls


# ----------------------------------------------------------------------------- the lock
def test_a_dead_pids_lock_is_taken_over_and_removed_at_release(tmp_path, dead_pid):
    path = tmp_path / "x.lock"
    _note(path, dead_pid)
    log = []
    with ProcessLock(path, what="the thing", log=log.append) as lock:
        assert lock.held
        held = json.loads(path.read_text())
        assert held["pid"] == os.getpid() and held["host"] == socket.gethostname()
    assert log == [f"warning: {path}: taking over a stale lock (PID {dead_pid} is not "
                   "running)"]
    assert not path.exists() and [p.name for p in tmp_path.iterdir()] == []


def test_a_reused_pids_lock_is_taken_over(tmp_path, live_pid):
    path = tmp_path / "x.lock"
    _note(path, live_pid, start=locks.process_start(live_pid) - 1)  # not that process
    log = []
    with ProcessLock(path, log=log.append):
        pass
    assert log == [f"warning: {path}: taking over a stale lock (PID {live_pid} is now another "
                   "process)"]


def test_a_live_pids_lock_refuses_with_one_line(tmp_path, live_pid):
    path = tmp_path / "x.lock"
    _note(path, live_pid)
    before = path.read_text()
    with pytest.raises(LockError) as exc:
        ProcessLock(path, what="the thing").acquire()
    msg = str(exc.value)
    assert isinstance(exc.value, ParameterError) and "\n" not in msg
    assert msg.startswith(f"{path}: the thing is in use by PID {live_pid} on host "
                          f"{socket.gethostname()} since then;")
    assert path.read_text() == before  # untouched


def test_waiting_for_a_live_lock_refuses_after_the_wait_or_takes_it_when_freed(tmp_path):
    path = tmp_path / "x.lock"
    first = ProcessLock(path).acquire()  # this process, another lock object (a thread)
    t0 = time.monotonic()
    with pytest.raises(LockError, match=rf"^{re.escape(str(path))}: the lock is in use by "
                                        rf"PID {os.getpid()} "):
        ProcessLock(path, wait=0.3).acquire()
    assert 0.3 <= time.monotonic() - t0 < 5.0
    timer = threading.Timer(0.3, first.release)
    timer.start()
    try:
        t0 = time.monotonic()
        second = ProcessLock(path, wait=10.0).acquire()
        assert 0.2 <= time.monotonic() - t0 < 5.0 and second.held
        second.release()
    finally:
        timer.cancel()
    assert not path.exists()


def test_an_empty_lock_file_is_held_while_young_and_stale_when_old(tmp_path):
    path = tmp_path / "x.lock"
    path.write_text("")
    with pytest.raises(LockError, match="the lock file is empty or unreadable"):
        ProcessLock(path).acquire()
    old = time.time() - 2 * locks.STALE_EMPTY_LOCK_S
    os.utime(path, (old, old))
    log = []
    with ProcessLock(path, log=log.append):
        pass
    assert len(log) == 1 and "taking over a stale lock (it is empty or unreadable" in log[0]


def test_release_leaves_a_lock_that_is_not_its_own(tmp_path, live_pid):
    path = tmp_path / "x.lock"
    lock = ProcessLock(path).acquire()
    _note(path, live_pid)  # taken over meanwhile (by hand): not ours to remove
    lock.release()
    assert json.loads(path.read_text())["pid"] == live_pid


def test_a_lock_file_that_cannot_be_written_is_one_line_and_leaves_nothing(tmp_path,
                                                                           monkeypatch):
    from eha_analysis.infra.files import OutputError, output_error

    real = os.fsync

    def full(fd):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(locks.os, "fsync", full)
    path = tmp_path / "x.lock"
    with pytest.raises(LockError, match=rf"^{re.escape(str(path))}: cannot write the lock "
                                        r"file \(No space left on device\); nothing was done$"):
        ProcessLock(path).acquire()
    with pytest.raises(OutputError, match=rf"^cannot write {re.escape(str(path))}: No space"):
        ProcessLock(path, io_error=output_error).acquire()  # the report's words
    assert list(tmp_path.iterdir()) == []
    monkeypatch.setattr(locks.os, "fsync", real)
    with pytest.raises(LockError, match="cannot create the lock file"):
        ProcessLock(tmp_path / "no-such-dir" / "x.lock").acquire()


# ----------------------------------------------------------------------------- its users
def test_the_publish_step_and_the_study_use_the_one_lock(tmp_path, live_pid, dead_pid):
    from eha_analysis.analysis import montecarlo as mc
    from eha_analysis.report import builder

    assert builder._alive is owner_alive and issubclass(mc.StudyLock, ProcessLock)
    out = tmp_path / "report"
    out.mkdir()
    lock = builder._publish_lock(out, wait=0.2)
    assert isinstance(lock, ProcessLock) and lock.path == out / ".publish.lock"
    _note(out / ".publish.lock", live_pid)
    with pytest.raises(LockError) as exc:
        with lock:
            pass
    assert str(exc.value).startswith(f"{out / '.publish.lock'}: the report folder {out} is "
                                     f"in use by PID {live_pid} ")
    _note(out / ".publish.lock", dead_pid)
    lock, log = builder._publish_lock(out), []
    lock.log = log.append
    with lock:
        assert json.loads((out / ".publish.lock").read_text())["pid"] == os.getpid()
    assert log == [f"warning: {out / '.publish.lock'}: taking over a stale lock (PID "
                   f"{dead_pid} is not running)"]
    assert not (out / ".publish.lock").exists()
    # the study: refused at once with the study's words, a dead PID's taken over
    study = tmp_path / "study"
    study.mkdir()
    _note(study / mc.LOCK_FILE, live_pid)
    with pytest.raises(ParameterError, match=rf"study.lock: the study is in use by PID "
                                             rf"{live_pid} "):
        mc.StudyLock(study).acquire()
    _note(study / mc.LOCK_FILE, dead_pid)
    log = []
    with mc.StudyLock(study, log=log.append):
        pass
    assert log == [f"warning: {study / mc.LOCK_FILE}: taking over a stale lock (PID "
                   f"{dead_pid} is not running)"]
    assert list(study.iterdir()) == []
