"""One process lock and one liveness check, for every place where one process at a time
may work: a Monte Carlo study's directory (``study.lock``) and the report's publish step
(``.publish.lock``).

**Liveness** (:func:`pid_alive`, :func:`owner_alive`). A process is named by an *owner
note*, ``{"pid", "host", "start", "since", "token"}`` (:func:`owner_note`): its PID, the
host it runs on, its start time (clock ticks since boot, from ``/proc/<pid>/stat``, so that
a PID the kernel has since given to another process is not taken for it), when the note
was written and a random token. The process is taken for gone only when that is certain:

* a PID that is not a PID (not an integer or a string of digits, a bool, 0, negative, or
  above the kernel's largest, 2**22) names no process;
* signal 0 sent with ``os.kill`` (the one place the package asks the kernel) raising
  ``ProcessLookupError``: gone; ``PermissionError`` or any other ``OSError``: it may run
  (another user's process), so it is alive;
* a running PID whose start time differs from the note's is another process (gone);
  where either start time is unknown, the PID's process is taken for the note's;
* a note from another host is alive (its processes cannot be looked at from here); a
  note without a host was written on this host.

The two implementations this replaces differed: the report's took any ``OSError`` but
``PermissionError`` for "gone" and sent PIDs 0 and below to ``os.kill`` (where 0 means
"my process group" and succeeds), and a huge PID raised ``OverflowError`` in both; the
study lock's took a lock file without a host for another host's. The stricter rule is
kept where they differed (any ``OSError`` but ``ProcessLookupError`` is "may run"; a
PID outside 1..2**22 is none), except for a note without a host, which neither writer
writes: it is judged on this host, as the report's build folders have always been.

**The lock** (:class:`ProcessLock`). A lock file created with ``O_CREAT | O_EXCL`` that
holds its owner note, removed by its owner on release (also after an error or Ctrl-C; a
lock whose token is not its own, one taken over meanwhile, is left alone). A lock file
whose owner is gone (a dead PID, a reused one) is stale: it is taken over, with a warning
line naming it and why. An empty or unreadable lock file is taken for one being written
until it is :data:`STALE_EMPTY_LOCK_S` old, then is stale. A live owner's lock refuses
:meth:`ProcessLock.acquire` with one line naming the lock file, the PID and its host
(:class:`LockError`), at once or, with ``wait``, once that many seconds have passed
without the lock coming free. The report's publish step waits (publishing is a few
renames; a second build into the same folder publishes after the first); a study refuses
at once (a second run of a study would repeat the first one's runs). Where the lock file
cannot be created or written (a full disk) the error is one line too, in the caller's
words (``io_error``: the report's "cannot write PATH: ..."), and no lock file is left.
"""

from __future__ import annotations

import json
import os
import socket
import sys
import time
import uuid
from pathlib import Path

from eha_analysis.infra.errors import ParameterError
from eha_analysis.infra.files import read_limited

#: The largest PID of a Linux kernel (``/proc/sys/kernel/pid_max`` is at most this).
PID_MAX = 2 ** 22
#: An empty or unreadable lock file older than this [s] is stale (its writer died at once).
STALE_EMPTY_LOCK_S = 60.0
#: Largest lock file read [B].
LOCK_MAX_BYTES = 10_000_000
#: Poll interval while waiting for a lock [s].
POLL_S = 0.05


class LockError(ParameterError):
    """A lock that cannot be taken: held by a live process, or its file cannot be written."""


def as_pid(value) -> int | None:
    """``value`` as a PID (an int, or a string of decimal digits, from 1 to :data:`PID_MAX`);
    None where it is not one."""
    if isinstance(value, bool):
        return None
    if isinstance(value, str) and value.isascii() and value.isdigit():
        value = int(value)
    if isinstance(value, int) and 0 < value <= PID_MAX:
        return value
    return None


def process_start(pid) -> int | None:
    """Start time of process ``pid`` in clock ticks since boot (Linux), else None."""
    pid = as_pid(pid)
    if pid is None:
        return None
    try:
        data = Path(f"/proc/{pid}/stat").read_bytes()
        return int(data.rsplit(b")", 1)[1].split()[19])
    except (OSError, ValueError, IndexError):
        return None


def _start(value) -> int | None:
    """A recorded start time (an int, or the digits an earlier note wrote as text)."""
    if isinstance(value, bool):
        return None
    if isinstance(value, str) and value.isdigit():
        return int(value)
    return value if isinstance(value, int) else None


def pid_alive(pid, start=None) -> bool:
    """Whether process ``pid`` of this host runs, and is the one that started at ``start``
    (clock ticks since boot; None: any). The module docstring gives the rules."""
    pid = as_pid(pid)
    if pid is None:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:  # PermissionError: it exists, another user's; otherwise: cannot tell
        pass
    recorded, now = _start(start), process_start(pid)
    return recorded is None or now is None or recorded == now


def owner_note() -> dict:
    """The owner note of this process (module docstring)."""
    pid = os.getpid()
    return {"pid": pid, "host": socket.gethostname(), "start": process_start(pid),
            "since": time.strftime("%Y-%m-%dT%H:%M:%S%z"), "token": uuid.uuid4().hex}


def owner_alive(note) -> bool:
    """Whether the process an owner note names may still run: on another host, always;
    on this one (or without a host), :func:`pid_alive` of its PID and start time."""
    if not isinstance(note, dict):
        return False
    if note.get("host") not in (None, socket.gethostname()):
        return True  # cannot look at another host's processes
    return pid_alive(note.get("pid"), note.get("start"))


class ProcessLock:
    """The lock file ``path``: one process at a time (module docstring).

    Parameters
    ----------
    path : path
        The lock file (its directory must exist).
    what : str
        What the lock keeps to one process, for the refusal (``"the study"``:
        ``"...: the study is in use by PID ..."``).
    wait : float
        Seconds to wait for a live owner's lock to come free before refusing (0: refuse
        at once).
    log : callable, optional
        Where the warning of a stale lock's take-over goes (default: standard error).
    io_error : callable, optional
        ``io_error(path, exc)``: the exception to raise where the lock file cannot be
        created or written (``exc`` the OSError; e.g. the report's
        :func:`~eha_analysis.infra.files.output_error`, its one line for a file it cannot
        write). Default: a
        :class:`LockError` ``"PATH: cannot create|write the lock file (REASON)"``.

    Use as a context manager, or :meth:`acquire` and :meth:`release`.
    """

    def __init__(self, path, what: str = "the lock", wait: float = 0.0, log=None,
                 io_error=None):
        self.path = Path(path)
        self.what = what
        self.wait = float(wait)
        self.log = log or _stderr
        self.io_error = io_error
        self.held = False
        self._token = None

    def __enter__(self):
        return self.acquire()

    def __exit__(self, *exc):
        self.release()

    def acquire(self):
        """Take the lock (a stale one is taken over); a live owner's refuses with
        :class:`LockError`, at once or after :attr:`wait` seconds."""
        if self.held:
            return self
        deadline = time.monotonic() + self.wait
        me = owner_note()
        takeovers = 0
        while True:
            try:
                fd = os.open(self.path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
            except FileExistsError:
                holder = self._holder()
                why = self._stale(holder)
                if why is not None:
                    takeovers += 1
                    if takeovers > 5:
                        raise LockError(f"{self.path}: could not take the lock (other "
                                        "processes keep taking it)") from None
                    self._take_over(holder, why)
                    continue
                if time.monotonic() < deadline:
                    time.sleep(POLL_S)
                    continue
                raise LockError(self._held_message(holder)) from None
            except OSError as exc:
                if self.io_error is not None:
                    raise self.io_error(self.path, exc) from None
                raise LockError(f"{self.path}: cannot create the lock file "
                                f"({exc.strerror or exc})") from None
            try:
                os.write(fd, (json.dumps(me) + "\n").encode())
                os.fsync(fd)
            except OSError as exc:  # e.g. a full disk: no empty lock left to refuse reruns
                os.close(fd)
                self.path.unlink(missing_ok=True)
                if self.io_error is not None:
                    raise self.io_error(self.path, exc) from None
                raise LockError(f"{self.path}: cannot write the lock file "
                                f"({exc.strerror or exc}); nothing was done") from None
            os.close(fd)
            self.held, self._token = True, me["token"]
            return self

    def release(self):
        """Remove the lock file if it is still this lock's (its token)."""
        if not self.held:
            return
        self.held = False
        try:
            info = json.loads(self.path.read_text())
        except (OSError, ValueError):
            info = None
        if isinstance(info, dict) and info.get("token") == self._token:
            self.path.unlink(missing_ok=True)

    def _holder(self):
        """(content dict or {}, age in s) of the existing lock file; None if it is gone."""
        try:
            age = time.time() - self.path.stat().st_mtime
        except FileNotFoundError:
            return None
        try:  # refuses a FIFO or device in its place (reading it would block)
            info = json.loads(read_limited(self.path, "lock file", LOCK_MAX_BYTES,
                                           f"remove it if no process uses {self.path.parent}"))
        except ParameterError:
            if not os.path.lexists(self.path):
                return None
            if not self.path.is_file():
                raise
            return {}, age
        except ValueError:
            return {}, age
        return (info if isinstance(info, dict) else {}), age

    @staticmethod
    def _stale(holder):
        """Why the lock is stale, or None if it is (or may be) held."""
        if holder is None:
            return "it is gone"
        info, age = holder
        pid = as_pid(info.get("pid"))
        if not info or pid is None:
            return (f"it is empty or unreadable and {age:.0f} s old"
                    if age > STALE_EMPTY_LOCK_S else None)
        if owner_alive(info):
            return None
        if pid_alive(pid):
            return f"PID {pid} is now another process"
        return f"PID {pid} is not running"

    def _held_message(self, holder):
        info = holder[0] if holder else {}
        if not info or as_pid(info.get("pid")) is None:
            return (f"{self.path}: the lock file is empty or unreadable (being written by another "
                    f"process?); if no other process uses {self.path.parent}, remove it")
        host = info.get("host") or socket.gethostname()
        where = ("" if host == socket.gethostname() else
                 " (another host: cannot check whether it still runs)")
        return (f"{self.path}: {self.what} is in use by PID {info['pid']} on host "
                f"{host}{where} since {info.get('since', '?')}; wait for it to "
                "finish, or remove the lock file if that process is gone")

    def _take_over(self, holder, why):
        if holder is None:
            return
        aside = self.path.with_name(f"{self.path.name}.stale-{os.getpid()}")
        try:
            os.replace(self.path, aside)
        except FileNotFoundError:
            return  # another process removed it first
        try:
            moved = json.loads(aside.read_text())
        except (OSError, ValueError):
            moved = {}
        if holder[0] and moved.get("token") != holder[0].get("token"):
            try:  # a fresh lock taken meanwhile by another process: put it back
                os.link(aside, self.path)
            except OSError:
                pass
        else:
            self.log(f"warning: {self.path}: taking over a stale lock ({why})")
        aside.unlink(missing_ok=True)


def _stderr(line: str):
    print(line, file=sys.stderr, flush=True)
