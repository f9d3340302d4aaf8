"""The generated-module cache: write (once), import and compile code generated from the model.

A generated module is named after a hash of everything its code depends on
(the cache key, :func:`cache_key`): the text of the source files that define
it, the sympy version that printed it, and any further strings the caller
gives (e.g. the order of the parameter vector). It lives in a cache
directory, is imported from there, and every function it defines is compiled
with numba (``cache=True``, so a second process reuses the machine code), unless
the caller asks for plain Python (``jit=False``: the linear analysis's Jacobians,
:mod:`eha_analysis.analysis.linear.jacobians`). The code itself is made in one place,
:func:`eha_analysis.core.generated.assemble`; this module only stores and loads it. A
change of any input gives a new name, never a stale load. With numba switched
off (``EHA_NO_JIT=1``) the same functions run uncompiled.

This module does not import sympy: loading a module that exists costs a file
import, and ``build`` (which prints the code) runs only when it does not.

Security: a generated module is imported, i.e. run, and numba's cache beside it
is unpickled, so nobody else may write there. The cache folder is private
(mode 0o700, owned by this user, its parent not writable by others; see
:func:`cache_dir`: there is no shared fallback folder), and a module is
imported only if it is owned by this user, not writable by others and its bytes
match the SHA-256 recorded when it was written; otherwise it is regenerated.
"""

from __future__ import annotations

import hashlib
import importlib.util
import inspect
import os
import py_compile
import shutil
import stat
import sys
import tempfile
from pathlib import Path

from eha_analysis.infra.files import write_atomic
from eha_analysis.infra.jit import njit


#: Mode of the cache folders: the user's only (generated modules are imported as code).
PRIVATE_MODE = 0o700
_NOTED: dict = {}


class _NotPrivate(Exception):
    """A cache folder others could write to (or do not own us)."""


def _private_dir(path: Path) -> Path:
    """Create ``path`` (and missing parents) with mode 0o700 and check it is private:
    a real directory owned by this user, neither it nor its parent writable by others.

    An existing folder of ours that others could read is narrowed to 0o700; one that
    others could *write* to is emptied first (what is in it may be theirs). Another
    user's folder, or a symbolic link, raises :class:`_NotPrivate`.
    """
    uid = os.getuid() if hasattr(os, "getuid") else None
    path.mkdir(parents=True, exist_ok=True, mode=PRIVATE_MODE)
    for p in (path.parent, path):
        st = os.lstat(p)
        if stat.S_ISLNK(st.st_mode) or not stat.S_ISDIR(st.st_mode):
            raise _NotPrivate(f"{p} is not a directory (a link?)")
        if uid is not None and st.st_uid != uid:
            if p == path or st.st_mode & 0o022:
                raise _NotPrivate(f"{p} belongs to user id {st.st_uid}, not to this user "
                                  f"({uid})")
        elif p == path and st.st_mode & 0o777 != PRIVATE_MODE:
            if st.st_mode & 0o022:  # others could have put anything in it: start empty
                shutil.rmtree(path)
                path.mkdir(mode=PRIVATE_MODE)
            os.chmod(path, PRIVATE_MODE)
        elif p != path and st.st_mode & 0o022 and not st.st_mode & stat.S_ISVTX:
            raise _NotPrivate(f"{p} is writable by others (they could replace {path.name})")
    return path


def cache_dir() -> Path:
    """Directory of generated modules, private to this user (mode 0o700).

    ``$EHA_CACHE_DIR/codegen``, else ``~/.cache/eha_analysis/codegen`` (``$XDG_CACHE_HOME``);
    where that cannot be written or is not private (:func:`_private_dir`), the per-user
    ``eha_analysis-<uid>/codegen`` in the system's temporary folder, and where that is not
    private either (another user made it first), a fresh private folder for this process
    (its compiled code is then not reused by the next process; a note on stderr says so).
    """
    base = os.environ.get("EHA_CACHE_DIR") or os.path.join(
        os.environ.get("XDG_CACHE_HOME", os.path.expanduser("~/.cache")), "eha_analysis")
    uid = os.getuid() if hasattr(os, "getuid") else "user"
    tried = []
    for path in (Path(base) / "codegen",
                 Path(tempfile.gettempdir()) / f"eha_analysis-{uid}" / "codegen"):
        try:
            _private_dir(path)
            probe = path / ".probe"
            probe.write_text("")
            probe.unlink()
            return path
        except (OSError, _NotPrivate) as exc:
            tried.append(f"{path} ({getattr(exc, 'strerror', None) or exc})")
    if "own" not in _NOTED:
        _NOTED["own"] = Path(tempfile.mkdtemp(prefix="eha_analysis-codegen-"))  # 0o700
        print(f"eha_analysis: no private cache folder for generated code ({'; '.join(tried)}); "
              f"this process uses {_NOTED['own']}", file=sys.stderr)
    return _NOTED["own"]


def _digest(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def _trusted(path: Path) -> bool:
    """Whether the generated module ``path`` may be imported: a regular file owned by this
    user, not writable by others, whose bytes match the digest recorded beside it
    (``<name>.py.sha256``, written with it and checked the same way)."""
    uid = os.getuid() if hasattr(os, "getuid") else None
    note = path.with_name(path.name + ".sha256")
    try:
        for p in (path, note):
            st = os.lstat(p)
            if not stat.S_ISREG(st.st_mode) or st.st_mode & 0o022 or \
                    (uid is not None and st.st_uid != uid):
                return False
        return note.read_text(encoding="ascii").strip() == _digest(path.read_bytes())
    except (OSError, UnicodeDecodeError):
        return False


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


def _inline_into(callers):
    """numba's inlining decision for a function inlined into the functions ``callers`` only:
    numba asks it at each call site with the function being compiled (the caller whose
    code the call ends up in, after the inlining of the functions between them)."""
    def decide(expr, caller_info, callee_info):
        return caller_info.func_id.func_name in callers
    return decide

#: A generated module's imports unless the caller gives others.
DEFAULT_HEADER = "import math\n"


def module_name(tag, sources=(), extra=(), header=DEFAULT_HEADER, jit=True) -> str:
    """The name (and file stem) of the generated module of :func:`compile_module`'s arguments."""
    # a non-default header or jit is part of the key (the default keeps the model's key)
    more = () if (header, jit) == (DEFAULT_HEADER, True) else (header, str(jit))
    return f"_eha_gen_{tag}_{cache_key(sources, (*extra, *more))}"


def compile_module(tag, build, sources=(), extra=(), *, header=DEFAULT_HEADER, jit=True):
    """Write (once), import and compile a generated module (the cache of
    :func:`eha_analysis.core.generated.assemble`, which makes the code).

    Parameters
    ----------
    tag : str
        Short name used in the file name.
    build : callable
        Returns the list of the module's parts (constants, printed functions, template
        bodies: :func:`eha_analysis.core.generated.assemble`); called only when no
        generated file for this key exists yet.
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
    modname = module_name(tag, sources, extra, header, jit)
    if modname in _loaded:
        return _loaded[modname]
    path = cache_dir() / f"{modname}.py"
    if not _trusted(path):  # missing, not ours, writable by others or changed: (re)write it
        src = f"# generated for eha_analysis ({tag}); do not edit\n"
        src += header + "\n\n" + "\n\n".join(build())
        note = path.with_name(path.name + ".sha256")
        for old in (importlib.util.cache_from_source(str(path)), note, path):
            Path(old).unlink(missing_ok=True)  # never a file (or its bytecode) we did not write
        for target, data in ((note, _digest(src.encode()) + "\n"), (path, src)):
            write_atomic(target, data)
            os.chmod(target, 0o600)  # whatever the umask: _trusted refuses group-writable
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
    # ... to inline into the named callers only (the hot loops; elsewhere a call)
    inline_into = dict(getattr(mod, "INLINE_INTO", {}))
    nogil = set(getattr(mod, "NOGIL", ()))  # ... to compile without the GIL (infra.stops)
    for fname in own:
        opts = {"inline": "always"} if fname in inline else {}
        if fname in inline_into:
            opts["inline"] = _inline_into(frozenset(inline_into[fname]))
        if fname in nogil:
            opts["nogil"] = True
        setattr(mod, fname, njit(getattr(mod, fname), **opts))
    _loaded[modname] = mod
    return mod
