"""The generated-module cache: write (once), import and compile code generated from the model.

A generated module is named after a hash of everything its code depends on
(the cache key, :func:`cache_key`): the text of the source files that define
it, the sympy version that printed it, and any further strings the caller
gives (e.g. the order of the parameter vector). It lives in a cache
directory, is imported from there, and every function it defines is compiled
with numba (``cache=True``, so a second process reuses the machine code), unless
the caller asks for plain Python (``jit=False``: the linear analysis's numpy
Jacobians, :mod:`eha_analysis.analysis.linear`). A
change of any input gives a new name, never a stale load. With numba switched
off (``EHA_NO_JIT=1``) the same functions run uncompiled.

This module does not import sympy: loading a module that exists costs a file
import, and ``build`` (which prints the code) runs only when it does not.
"""

from __future__ import annotations

import hashlib
import importlib.util
import inspect
import os
import py_compile
import sys
import tempfile
from pathlib import Path

from eha_analysis.infra.files import write_atomic
from eha_analysis.infra.jit import njit


def cache_dir() -> Path:
    """Directory of generated modules: ``$EHA_CACHE_DIR`` or ``~/.cache/eha_analysis``."""
    base = os.environ.get("EHA_CACHE_DIR") or os.path.join(
        os.environ.get("XDG_CACHE_HOME", os.path.expanduser("~/.cache")), "eha_analysis")
    path = Path(base) / "codegen"
    try:
        path.mkdir(parents=True, exist_ok=True)
        probe = path / ".probe"
        probe.write_text("")
        probe.unlink()
    except OSError:
        path = Path(tempfile.gettempdir()) / "eha_analysis_codegen"
        path.mkdir(parents=True, exist_ok=True)
    return path


def _sympy_release() -> bytes:
    """The text of sympy's ``release.py`` (its version), read without importing sympy."""
    spec = importlib.util.find_spec("sympy")
    return (Path(spec.origin).parent / "release.py").read_bytes()


def cache_key(sources=(), extra=()) -> str:
    """16 hex digits of SHA-256 over sympy's version, this module and codegen's text,
    the ``sources`` files' bytes and the ``extra`` strings (in order)."""
    h = hashlib.sha256(_sympy_release())
    here = Path(__file__).parent
    for f in (__file__, here / "codegen.py", *sources):
        h.update(Path(f).read_bytes())
    for x in extra:
        h.update(b"\0" + str(x).encode())
    return h.hexdigest()[:16]


_loaded: dict[str, object] = {}


def compile_module(tag, build, sources=(), extra=(), *, header="import math\n", jit=True):
    """Write (once), import and compile a generated module.

    Parameters
    ----------
    tag : str
        Short name used in the file name.
    build : callable
        Returns the list of function sources (from :func:`function_source`);
        called only when no generated file for this key exists yet.
    sources : sequence of path
        Files whose text defines the generated code; part of the cache key, so
        editing them regenerates the code.
    extra : sequence of str
        Further inputs of the generated code (e.g. parameter names in vector
        order); part of the cache key.
    header : str
        The module's imports, written before the functions (part of the key).
    jit : bool
        Compile the functions with numba (False: plain Python, e.g. numpy code
        printed by ``sympy.lambdify``).

    Returns
    -------
    module
        With every function replaced by its compiled version (``jit``).
    """
    # a non-default header or jit is part of the key (the default keeps the model's key)
    more = () if (header, jit) == ("import math\n", True) else (header, str(jit))
    modname = f"_eha_gen_{tag}_{cache_key(sources, (*extra, *more))}"
    if modname in _loaded:
        return _loaded[modname]
    path = cache_dir() / f"{modname}.py"
    if not path.exists():
        src = f"# generated for eha_analysis ({tag}); do not edit\n"
        src += header + "\n\n" + "\n\n".join(build())
        write_atomic(path, src)
        # the bytecode too (written even where PYTHONDONTWRITEBYTECODE is set, so that a
        # fresh process imports the module without compiling it; harmless if it fails)
        try:
            py_compile.compile(str(path), doraise=True)
        except (OSError, py_compile.PyCompileError):
            pass
    spec = importlib.util.spec_from_file_location(modname, path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[modname] = mod
    spec.loader.exec_module(mod)
    # compile every function defined in the generated file (not the imported ones);
    # they call each other through module globals, so all must be dispatchers
    own = [n for n, f in vars(mod).items()
           if jit and inspect.isfunction(f) and f.__module__ == modname]
    inline = set(getattr(mod, "INLINE", ()))  # names the generated source asks to inline
    nogil = set(getattr(mod, "NOGIL", ()))  # ... to compile without the GIL (infra.stops)
    for fname in own:
        opts = {"inline": "always"} if fname in inline else {}
        if fname in nogil:
            opts["nogil"] = True
        setattr(mod, fname, njit(getattr(mod, fname), **opts))
    _loaded[modname] = mod
    return mod
