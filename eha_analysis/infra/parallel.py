"""Parallel runs and progress: local processes or a Dask cluster, one task loop, one progress bar.

Executors map a function over tasks and yield ``(key, result)`` as tasks
finish: :class:`LocalExecutor` (local processes, fork where available; one
worker runs in this process, in order) and :class:`DaskExecutor` (a
``dask.distributed`` scheduler address). :func:`run_tasks` is the one loop
that every study uses on them: it submits, collects and, if the consumer stops
early, tells the executor to stop at once; an executor it creates itself it
also closes. :func:`progress_bar` is the one progress-bar convention.

A ``warmup`` callable (e.g. the fast engine's, which loads its compiled code)
runs once in this process before workers fork, so they inherit its result,
and in each worker's initializer otherwise.
"""

from __future__ import annotations

import os
import signal
import sys
from contextlib import contextmanager

import numpy as np

from eha_analysis.infra.errors import ParameterError

#: Seconds to wait for a Dask scheduler before giving up.
DASK_CONNECT_TIMEOUT_S = 3.0


def default_workers() -> int:
    """Cores available to this process."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover
        return max(1, os.cpu_count() or 1)


#: How often a worker process checks that its parent still runs [s] (:func:`watch_parent`).
PARENT_CHECK_S = 0.5
_EXIT = os._exit  # bound now: user code may have os._exit replaced while it runs


def watch_parent(parent: int) -> None:
    """End this (child) process when process ``parent`` ends, ``kill -9`` included.

    Linux ends it at once (``PR_SET_PDEATHSIG``, SIGKILL); everywhere a daemon thread
    checks every :data:`PARENT_CHECK_S` whether this process was handed to another
    parent (the parent died), which also covers a parent gone before the call and the
    case where the thread that started this process ended while its process runs on.
    Without it a killed parent left its workers running (the report's second process
    held 363 MB for more than 30 minutes, waiting on the dead parent's pipes).
    """
    import threading
    import time

    try:
        import ctypes

        ctypes.CDLL(None).prctl(1, int(signal.SIGKILL))  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):  # pragma: no cover  other systems
        pass
    if os.getppid() != parent:
        _EXIT(1)

    def watch():
        while os.getppid() == parent:
            time.sleep(PARENT_CHECK_S)
        _EXIT(1)

    threading.Thread(target=watch, name="eha-watch-parent", daemon=True).start()


def worker_init(warmup=None, parent=None):
    """Initializer of every worker process: Ctrl-C ignored (the parent handles it and ends
    the workers), SIGTERM ends it at once, it ends with its parent (:func:`watch_parent`;
    ``parent``: the parent's PID, default the current parent), then ``warmup()``."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent handles Ctrl-C
    signal.signal(signal.SIGTERM, signal.SIG_DFL)  # terminate() ends a worker at once
    watch_parent(os.getppid() if parent is None else parent)
    if warmup is not None:
        warmup()


def stop_pool(pool) -> None:
    """End a :class:`concurrent.futures.ProcessPoolExecutor`'s processes at once (on an
    error or an interruption; ``shutdown`` alone waits for the running tasks)."""
    for proc in list((getattr(pool, "_processes", None) or {}).values()):
        try:
            proc.kill()
        except (OSError, ValueError, AttributeError):
            pass
    # the executor's thread sees the process gone, fails its futures and closes its queues
    # (their semaphores released, so the resource tracker has nothing to warn about)
    pool.shutdown(wait=True, cancel_futures=True)


def check_workers(workers, allow_large=False, option="--workers") -> int:
    """``workers`` as an int: a whole number >= 1, and at most the cores available
    (:func:`default_workers`) unless ``allow_large`` (``--yes-large``): a process per worker
    each loads numpy and the compiled model (about 200 MB), so 100000 of them never fit."""
    if isinstance(workers, bool) or not isinstance(workers, (int, np.integer)) or workers < 1:
        raise ParameterError(f"{option} {workers!r}: must be a whole number >= 1")
    cores = default_workers()
    if workers > cores and not allow_large:
        raise ParameterError(f"{option} {workers}: more worker processes than the {cores} "
                             f"cores available to this process (each is about 200 MB and they "
                             "share the cores); give at most {cores}, or pass --yes-large "
                             "(allow_large=True) to start that many (never more than the "
                             "tasks)")
    return int(workers)


class LocalExecutor:
    """Local processes (fork where available); ``workers=1`` runs in this process.

    If the consumer stops early (an error, Ctrl-C), :meth:`close` terminates
    the workers at once instead of letting them finish their tasks; workers
    also end if this process dies. ``workers`` is checked by :func:`check_workers`
    (more than the cores needs ``allow_large``) and the pool never has more
    processes than tasks (:meth:`limit`).
    """

    def __init__(self, workers: int | None = None, warmup=None, allow_large=False):
        workers = default_workers() if workers is None else workers
        self.workers = check_workers(workers, allow_large)
        self.warmup = warmup
        self._pool = None
        self._abort = False
        self._warm = False

    def limit(self, tasks: int):
        """No more worker processes than ``tasks`` (before they start; at least 1)."""
        if self._pool is None:
            self.workers = max(1, min(self.workers, int(tasks)))
        return self

    def start(self):
        """Start the worker processes now (``warmup`` run first, here)."""
        self._warmup()
        self._ensure()

    def _warmup(self):
        if self.warmup is not None and not self._warm:
            self.warmup()  # compiled code loaded here once; forked workers inherit it
            self._warm = True

    def _ensure(self):
        if self._pool is None and self.workers > 1:
            import multiprocessing as mp

            self._warmup()
            method = "fork" if "fork" in mp.get_all_start_methods() else None
            self._pool = mp.get_context(method).Pool(self.workers, initializer=worker_init,
                                                     initargs=(self.warmup, os.getpid()))
        return self._pool

    def map_unordered(self, fn, tasks: dict):
        """Iterator of ``(key, fn(*args))`` for ``tasks = {key: args tuple or single arg}``,
        in completion order. The pool starts and the tasks are submitted before this returns.
        """
        self.limit(len(tasks))
        pool = self._ensure()
        if pool is None:
            return ((key, fn(*_args(arg))) for key, arg in tasks.items())
        import queue

        q = queue.SimpleQueue()
        for key, arg in tasks.items():
            pool.apply_async(fn, _args(arg), callback=lambda r, k=key: q.put((k, r, None)),
                             error_callback=lambda e, k=key: q.put((k, None, e)))
        return self._collect(q, len(tasks))

    def _collect(self, q, n):
        import queue

        done = False
        try:
            for _ in range(n):
                while True:
                    try:
                        key, res, err = q.get(timeout=0.2)
                        break
                    except queue.Empty:
                        continue
                if err is not None:
                    raise err
                yield key, res
            done = True
        finally:
            if not done:
                self._abort = True

    def close(self):
        """Wait for the workers to end (terminate them if the consumer stopped early)."""
        if self._pool is not None:
            if self._abort:
                self._pool.terminate()
            else:
                self._pool.close()
            self._pool.join()
            self._pool = None
        self._abort = False

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def _check_dask_address(address: str, timeout: float) -> None:
    """Refuse, before any :class:`distributed.Client` exists, an address that is malformed,
    where nothing listens, or where something answers that is not a Dask scheduler.

    A ``Client`` whose connection fails is left half-built, and its ``__del__`` then waits
    twice the timeout and prints a traceback; so the address is checked first: its form
    (``distributed.comm.parse_address``), a TCP connection (refused at once rather than
    retried until the timeout) and Dask's comm handshake, each within ``timeout``.
    """
    import asyncio
    import socket

    from distributed.comm import connect
    from distributed.comm.addressing import parse_address, parse_host_port

    def fail(problem):
        raise ParameterError(f"--dask-scheduler {address}: {problem}")

    try:
        scheme, loc = parse_address(address)
        if scheme in ("tcp", "tls"):
            host, port = parse_host_port(loc)
            if not host:
                raise ValueError("no host")
            if not 0 < int(port) < 65536:
                raise ValueError(f"port {port} outside 1-65535")
    except (ValueError, TypeError) as exc:
        fail(f"not a scheduler address ({' '.join(str(exc).split())}); expected "
             "tcp://HOST:PORT, e.g. tcp://127.0.0.1:8786")
    if scheme not in ("tcp", "tls"):
        return  # inproc://, ucx://: left to distributed
    try:
        with socket.create_connection((host, int(port)), timeout=timeout):
            pass
    except ConnectionRefusedError:
        fail(f"connection refused (no scheduler listening on {host}:{port})")
    except socket.timeout:
        fail(f"no answer within {timeout:g} s")
    except OSError as exc:
        fail(f"cannot connect ({exc.strerror or exc})")

    async def handshake():
        comm = await connect(address, timeout=timeout)
        await comm.close()

    if scheme != "tcp":
        return  # tls:// needs the cluster's security settings: left to distributed
    try:
        asyncio.get_running_loop()
    except RuntimeError:  # no loop running here (the command line): check the handshake
        try:
            asyncio.run(asyncio.wait_for(handshake(), timeout + 1.0))
        except Exception as exc:  # noqa: BLE001  anything that is not a Dask scheduler
            text = " ".join(str(exc).split()) or type(exc).__name__
            fail(f"does not answer as a Dask scheduler within {timeout:g} s ({text})")


def _discard(client) -> None:
    """Make a half-built Client's ``__del__`` a no-op (no 2x timeout wait, no traceback)."""
    try:
        client.status = "closed"
        client._loop_runner.stop()
    except Exception:  # noqa: BLE001  best effort on a broken object
        pass


class DaskExecutor:
    """Tasks on a ``dask.distributed`` cluster given by its scheduler address.

    A malformed address, one where nothing listens or one that is not a Dask scheduler
    is a one-line :class:`~eha_analysis.infra.errors.ParameterError` within ``timeout``
    [s] (:func:`_check_dask_address`), with nothing printed after it.
    """

    def __init__(self, address: str, timeout: float = DASK_CONNECT_TIMEOUT_S):
        try:
            from distributed import Client
        except ImportError:  # pragma: no cover
            raise ParameterError("--dask-scheduler: the 'distributed' package is not "
                                 "installed (pip install 'dask[distributed]')") from None
        self.address = address
        _check_dask_address(address, timeout)
        client = Client.__new__(Client)
        try:
            client.__init__(address, timeout=timeout, set_as_default=False)
        except Exception as exc:  # noqa: BLE001  connection errors of many kinds
            _discard(client)
            text = " ".join(str(exc).split()) or type(exc).__name__
            raise ParameterError(f"--dask-scheduler {address}: cannot connect within "
                                 f"{timeout:g} s ({text})") from None
        self.client = client
        self.workers = max(1, sum(self.client.nthreads().values()))

    def map_unordered(self, fn, tasks: dict):
        """Iterator of ``(key, fn(*args))`` in completion order (tasks submitted at once)."""
        futs = {self.client.submit(fn, *_args(arg), pure=False): key
                for key, arg in tasks.items()}
        return self._collect(futs)

    def _collect(self, futs):
        from distributed import as_completed

        try:
            for fut in as_completed(list(futs), loop=self.client.loop):
                yield futs[fut], fut.result()
        finally:
            self.client.cancel([f for f in futs if not f.done()])

    def close(self):
        self.client.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def _args(arg):
    return arg if isinstance(arg, tuple) else (arg,)


def make_executor(workers=None, dask_scheduler=None, warmup=None, allow_large=False):
    """:class:`DaskExecutor` if an address is given, else :class:`LocalExecutor`
    (``allow_large``: more workers than cores, :func:`check_workers`)."""
    if dask_scheduler:
        return DaskExecutor(dask_scheduler)
    return LocalExecutor(workers, warmup=warmup, allow_large=allow_large)


@contextmanager
def run_tasks(fn, tasks: dict, executor=None, workers=1, warmup=None):
    """Context manager yielding an iterator of ``(key, fn(*args))`` in completion order.

    ``tasks = {key: args tuple or single arg}``. Without an ``executor`` a
    :class:`LocalExecutor` of ``workers`` processes is made for the loop and
    closed after it (``workers=1``: in this process, in order). On leaving the
    block early (an exception, Ctrl-C) the iteration is closed, which makes the
    executor stop its remaining tasks at once.

    Example
    -------
    >>> with run_tasks(pow, {k: (k, 2) for k in range(3)}) as results:
    ...     sorted(results)
    [(0, 0), (1, 1), (2, 4)]
    """
    own = executor is None
    ex = LocalExecutor(workers, warmup=warmup) if own else executor
    it = None
    try:
        it = ex.map_unordered(fn, tasks)
        yield it
    finally:
        if hasattr(it, "close"):
            it.close()
        if own:
            ex.close()


#: Environment variable over every bar of the process and its workers (the command line's
#: ``--quiet`` sets "never", ``--progress`` "always"): "never" turns every bar off, "always"
#: shows a bar asked for with ``progress=None`` also when stderr is not a terminal.
PROGRESS_ENV = "EHA_PROGRESS"


def progress_mode(progress=None):
    """``progress`` as :envvar:`EHA_PROGRESS` (:data:`PROGRESS_ENV`) leaves it: None (a bar
    on a terminal only), True (always) or False (never)."""
    mode = os.environ.get(PROGRESS_ENV, "")
    if mode == "never":
        return False
    if mode == "always" and progress is None:
        return True
    return progress


def progress_bar(iterable=None, *, desc=None, unit="it", total=None, progress=None, **kw):
    """tqdm bar on stderr. ``progress``: None = on a terminal only, True = always, False =
    never; :data:`PROGRESS_ENV` may turn it off or on (:func:`progress_mode`)."""
    from tqdm import tqdm

    progress = progress_mode(progress)
    return tqdm(iterable, total=total, desc=desc, unit=unit, file=sys.stderr,
                disable=None if progress is None else not progress, **kw)
