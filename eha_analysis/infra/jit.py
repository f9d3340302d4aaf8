"""Compilation helpers: numba where available, plain Python otherwise.

``EHA_NO_JIT=1`` in the environment turns compilation off (useful for
debugging and coverage); everything still runs, only slower.
"""

from __future__ import annotations

import os

_DISABLED = os.environ.get("EHA_NO_JIT", "") not in ("", "0")

try:  # numba is a declared dependency; the fallback keeps debugging possible
    import numba as _numba
except ImportError:  # pragma: no cover
    _numba = None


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
