"""Compilation helpers: numba where available, plain Python otherwise.

numba comes with the ``fast`` extra (``pip install 'eha-analysis[fast]'``; ``[all]``,
``[report]`` and ``[dask]`` include it). Without it every compiled function runs as plain
Python: the same arithmetic, much slower (a 30 s run of the paper scenario about 7 s
instead of about 15 ms), and :func:`note_uncompiled` says so once per process.
``EHA_NO_JIT=1`` in the environment turns compilation off on purpose (debugging,
coverage), without the note.
"""

from __future__ import annotations

import os
import sys

_DISABLED = os.environ.get("EHA_NO_JIT", "") not in ("", "0")

try:  # the 'fast' extra
    import numba as _numba
except ImportError:
    _numba = None

#: The one line :func:`note_uncompiled` prints when numba is not installed.
UNCOMPILED_NOTE = ("note: numba is not installed, so the fast engine runs uncompiled (a 30 s "
                   "run takes about 7 s instead of about 15 ms); pip install "
                   "'eha-analysis[fast]' compiles it")
_NOTED = False


def njit(fn=None, **kw):
    """``numba.njit(cache=True)`` or the identity when compilation is off."""
    def wrap(f):
        if _numba is None or _DISABLED:
            return f
        return _numba.njit(cache=kw.pop("cache", True), **kw)(f)
    return wrap(fn) if fn is not None else wrap


def njit_nocache(fn):
    """Compile without the on-disk cache (for generated functions without a stable file)."""
    if _numba is None or _DISABLED:
        return fn
    return _numba.njit(cache=False)(fn)


def enabled() -> bool:
    """Whether numba compilation is active."""
    return _numba is not None and not _DISABLED


def installed() -> bool:
    """Whether numba is installed (the ``fast`` extra), whether or not it is turned off."""
    return _numba is not None


def version() -> str:
    """numba's version, or ``"none"`` where it is not installed (part of the compiled
    loop's cache key)."""
    return _numba.__version__ if _numba is not None else "none"


def note_uncompiled(stream=None) -> bool:
    """Print :data:`UNCOMPILED_NOTE` to stderr once per process if numba is not installed
    (not when ``EHA_NO_JIT`` turned it off on purpose); returns whether it printed."""
    global _NOTED
    if _numba is not None or _DISABLED or _NOTED:
        return False
    _NOTED = True
    print(UNCOMPILED_NOTE, file=stream or sys.stderr, flush=True)
    return True


def as_tuple(a, n):
    """The first ``n`` entries of the 1-D array ``a`` as a tuple of floats (a tuple: itself).

    Compiled (numba), ``n`` a constant: the array's ``n`` numbers as a ``UniTuple`` -- a value
    passed on without the two atomic reference-count updates an array costs at every inlined
    call it is handed to -- after a check of its length (ValueError). In plain Python
    (``EHA_NO_JIT=1``, ``jit=False`` modules) the same numbers as a Python tuple.
    """
    if isinstance(a, tuple):
        return a
    if len(a) != n:
        raise ValueError(f"as_tuple: an array of {len(a)} numbers, expected {n}")
    return tuple(float(v) for v in a)


if _numba is not None:
    from numba.core import errors as _errors
    from numba.core import types as _types
    from numba.np.unsafe.ndarray import to_fixed_tuple as _to_fixed_tuple

    @_numba.extending.overload(as_tuple, inline="always")
    def _as_tuple_compiled(a, n):
        if not isinstance(n, _types.IntegerLiteral):
            raise _errors.RequireLiteralValue("as_tuple: the length must be a constant")
        size = n.literal_value
        if isinstance(a, _types.BaseTuple):
            return lambda a, n: a

        def impl(a, n):
            if a.shape[0] != size:
                raise ValueError("as_tuple: an array of the wrong length")
            return _to_fixed_tuple(a, size)
        return impl
