"""Clean stops: Ctrl-C (SIGINT) and SIGTERM end a command in one line, also inside compiled code.

Why compiled runs need care
---------------------------
Python runs a signal's handler between bytecodes of the main thread. A compiled
(numba) loop runs no bytecode, so a Ctrl-C during it is only *pending* until the
loop returns -- and then runs while numba converts the loop's return value to
Python objects. ``KeyboardInterrupt`` raised there interrupts the boxing of an
array inside the returned tuple: the tuple comes back with an empty slot and an
exception set, which crashed the commands with a segmentation fault (unpacking
the tuple; ``simulate``, ``table2``, ``sensitivity``) or ``SystemError: ...
returned a result with an exception set`` (``calibrate``, ``montecarlo``)
(measured: a loop returning ``(int, array, array)``, interrupted, gives both;
one returning a float or a single array raises a clean ``KeyboardInterrupt``).

:func:`run_stoppable` therefore runs a compiled loop (compiled with ``nogil=True``)
in a helper thread that blocks SIGINT and SIGTERM, while the main thread waits
and handles the signals: the loop's results are boxed in the helper thread, where
no signal handler ever runs, and on a signal the main thread sets the loop's
``stop`` flag (a one-element array the loop reads between samples), waits for
the loop to return (within a sample) and raises the interruption. The loop's
arithmetic is unchanged, so its results are bitwise those of a direct call
(``tests/test_engine.py``; the cost was measured with ``benchmarks/engines.py``).

The same helper gives user code a time limit (``timeout``): a run that does not
finish in time is abandoned with :class:`TimeLimitExceeded`; a compiled function
that never returns cannot be stopped inside a process, so its thread is left
running (a daemon thread: it ends with the process, which the command line ends
at once with the error; in a notebook it keeps one core busy until the kernel
restarts).

SIGTERM: :func:`terminate_as_interrupt` (installed by the command line) turns it
into :class:`Terminated`, a ``KeyboardInterrupt``, so every ``finally`` and
``except KeyboardInterrupt`` that cleans up after Ctrl-C (build folders,
temporary files, locks, worker processes) runs for it too, and the command ends
with ``error: interrupted`` and exit code 143 (130 for Ctrl-C).
"""

from __future__ import annotations

import signal
import threading
import time
from contextlib import contextmanager

from eha_analysis.infra.errors import EHAError

#: Exit codes of a command ended by SIGINT (Ctrl-C) and SIGTERM (128 + the signal number).
EXIT_SIGINT, EXIT_SIGTERM = 130, 143
#: How often the waiting main thread wakes to run signal handlers and check the time [s]
#: (the wait returns at once when the run ends).
POLL_S = 0.05
#: How long an interrupted run may take to stop [s]: a loop notices its flag within a sample
#: (microseconds), Python code the raised exception at its next bytecode; a run stuck in
#: compiled user code is abandoned after this.
STOP_WAIT_S = 1.0
_SIGNALS = tuple(s for s in (getattr(signal, "SIGINT", None), getattr(signal, "SIGTERM", None))
                 if s is not None)


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised like Ctrl-C's KeyboardInterrupt (the same cleanup runs)."""


class TimeLimitExceeded(EHAError):
    """User code did not finish within its time limit (one line, exit code 2)."""


def _raise_terminated(signum, frame):
    raise Terminated()


@contextmanager
def terminate_as_interrupt():
    """SIGTERM raises :class:`Terminated` inside the block (main thread only; restored after)."""
    if threading.current_thread() is not threading.main_thread() or \
            not hasattr(signal, "SIGTERM"):
        yield
        return
    previous = signal.signal(signal.SIGTERM, _raise_terminated)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


@contextmanager
def deferred_signals():
    """Ctrl-C and SIGTERM inside the block take effect at its end (main thread only).

    For short compiled calls that return a tuple of arrays (boxed while a pending
    handler could run, see the module docstring): the handlers are replaced by ones
    that only record the signal, and the previous handler runs for it after the block.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    got = []
    previous = {sig: signal.signal(sig, lambda signum, frame: got.append(signum))
                for sig in _SIGNALS}
    try:
        yield
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    for signum in got[:1]:
        handler = previous[signum]
        if callable(handler):
            handler(signum, None)
        elif handler == signal.SIG_DFL:
            signal.raise_signal(signum)  # the default action (SIGTERM: end the process)


def exit_code(exc: BaseException) -> int:
    """The exit code of a command ended by ``exc`` (a KeyboardInterrupt or Terminated)."""
    return EXIT_SIGTERM if isinstance(exc, Terminated) else EXIT_SIGINT


def stop_flag():
    """A fresh stop flag for a compiled loop: one int64, 0 (run on), 1 (stop)."""
    import numpy as np

    return np.zeros(1, dtype=np.int64)


def run_stoppable(fn, args, stop=None, timeout=None, what="the run", python=False):
    """``fn(*args, stop)`` in a helper thread, the signals handled here (module docstring).

    Parameters
    ----------
    fn : callable
        A compiled loop with ``nogil=True`` whose last argument is the stop flag, or
        Python code (stopped by an exception raised in its thread; compiled functions it
        calls must release the GIL for the wait to go on, ``nogil=True``).
    args : tuple
        Its arguments before the flag.
    stop : ndarray, optional
        The flag (:func:`stop_flag`; default: a fresh one).
    timeout : float, optional
        Seconds after which the run is abandoned with :class:`TimeLimitExceeded`
        (``what`` names it); None: no limit.
    python : bool
        ``fn`` runs Python code: it is stopped by raising the interruption in its thread
        (a compiled loop reads its flag instead: an exception raised into numba's compiler
        would land in one of its callbacks).

    Returns
    -------
    What ``fn`` returns; an exception it raises is raised here. A Ctrl-C or SIGTERM
    while it runs sets the flag, waits for ``fn`` to return and is raised here.
    """
    stop = stop_flag() if stop is None else stop
    box = {}

    def target():
        try:
            if hasattr(signal, "pthread_sigmask"):  # the main thread gets the signals
                signal.pthread_sigmask(signal.SIG_BLOCK, _SIGNALS)
            box["result"] = fn(*args, stop)
        except BaseException as exc:  # noqa: BLE001 - handed to the caller
            box["error"] = exc

    worker = threading.Thread(target=target, name="eha-compiled-run", daemon=True)
    deadline = None if timeout is None else time.monotonic() + float(timeout)
    worker.start()
    late = False
    try:
        while worker.is_alive():
            left = None if deadline is None else deadline - time.monotonic()
            if left is not None and left <= 0:
                late = True
                break
            worker.join(POLL_S if left is None else min(POLL_S, left))
    except BaseException as exc:  # Ctrl-C, SIGTERM: stop the run, then raise it
        _halt(worker, stop, type(exc) if isinstance(exc, KeyboardInterrupt) else
              KeyboardInterrupt, STOP_WAIT_S, python)
        raise
    if late:  # a loop between samples ends at once; one stuck in compiled user code does not
        _halt(worker, stop, TimeLimitExceeded, 0.5, python)
        raise TimeLimitExceeded(f"{what} did not finish within {float(timeout):g} s")
    if "error" in box:
        raise box["error"]
    return box["result"]


def _halt(worker, stop, exc_type, wait_s, python):
    """Stop the helper thread: the compiled loop's flag, and for Python code ``exc_type``
    raised in it (``PyThreadState_SetAsyncExc``); wait for it up to ``wait_s``."""
    stop[0] = 1
    if python and worker.ident is not None and worker.is_alive():
        import ctypes

        ctypes.pythonapi.PyThreadState_SetAsyncExc(ctypes.c_ulong(worker.ident),
                                                   ctypes.py_object(exc_type))
    worker.join(wait_s)
