"""Files: plain-JSON conversion, atomic writes, a small TOML writer, and output checks.

Every file the workbench writes goes through :func:`write_atomic` (directly or
via :func:`write_json` / :func:`write_text`): the data goes to a temporary file
in the target's directory, is flushed and fsynced, and then replaces the
target with :func:`os.replace`. A kill or a full disk therefore leaves either
the previous file or the complete new one, never a torn or empty file.

JSON is strict (no NaN or Infinity, which JSON does not have): :func:`to_jsonable`
turns numpy scalars and arrays into Python numbers and lists, complex numbers
into ``[re, im]`` and non-finite floats into ``null``.
"""

from __future__ import annotations

import json
import math
import os
import stat
import sys
import tempfile
from pathlib import Path

from eha_analysis.infra.errors import EHAError, ParameterError


def _numpy():
    """numpy if it is loaded (objects of numpy types exist only then); else None.

    So that the command line can print JSON without loading numpy.
    """
    return sys.modules.get("numpy")


def to_jsonable(obj):
    """Plain JSON values: numpy scalars/arrays converted, complex as [re, im], nan/inf as None."""
    np = _numpy()
    if isinstance(obj, dict):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(v) for v in obj]
    if np is not None:
        if isinstance(obj, np.ndarray):
            return to_jsonable(obj.tolist())
        if isinstance(obj, np.generic):
            obj = obj.item()
    if isinstance(obj, complex):
        return [to_jsonable(obj.real), to_jsonable(obj.imag)]
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    return obj


def json_dumps(obj, indent=2) -> str:
    """``obj`` as strict JSON text (:func:`to_jsonable` first)."""
    return json.dumps(to_jsonable(obj), indent=indent, allow_nan=False)


class OutputError(EHAError, OSError):
    """A file could not be written (full disk, permissions, ...): one line, the path and why.

    An :class:`OSError` too (``errno`` is the original one), so callers that catch
    ``OSError`` keep working; an :class:`~eha_analysis.infra.errors.EHAError`, so the
    command line prints it as one line with exit code 2.
    """

    def __str__(self):
        return str(self.args[0]) if self.args else ""


def _reason(exc: OSError) -> str:
    return exc.strerror or str(exc) or type(exc).__name__


def output_error(path, exc: OSError, keeps=True) -> OutputError:
    """:class:`OutputError` for a failed write of ``path`` (``keeps``: the old file is intact)."""
    tail = " (the previous file, if any, is unchanged)" if keeps else ""
    err = OutputError(f"cannot write {path}: {_reason(exc)}{tail}")
    err.errno, err.strerror, err.filename = exc.errno, _reason(exc), str(path)
    return err


def _fsync_dir(directory: Path) -> None:
    """fsync a directory, so that a rename in it survives a power loss (best effort)."""
    try:
        fd = os.open(directory, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def _umask() -> int:
    """The process's umask (from /proc on Linux; else set and restored)."""
    try:
        with open("/proc/self/status", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError):
        pass
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _new_file_mode(path: Path) -> int:
    """The mode the written file gets: the replaced file's, else what ``open`` would give
    (0o666 less the umask; a temporary file alone would be 0o600)."""
    try:
        return path.stat().st_mode & 0o7777
    except OSError:
        return 0o666 & ~_umask()


def write_atomic(path, data, check=None) -> Path:
    """Write text or bytes to ``path`` atomically (module docstring).

    ``check(tmp_path)``, if given, runs on the complete temporary file before it
    replaces ``path``; an exception leaves ``path`` untouched. A failed write (a full
    disk, a read-only directory, ...) raises :class:`OutputError` and leaves ``path``
    as it was and no temporary file behind.
    """
    path = Path(path)
    raw = data.encode() if isinstance(data, str) else bytes(data)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    except OSError as exc:
        raise output_error(path, exc) from None
    try:
        try:
            with os.fdopen(fd, "wb") as fh:
                try:
                    os.fchmod(fh.fileno(), _new_file_mode(path))
                except OSError:
                    pass  # e.g. a file system without modes: the data matter
                fh.write(raw)
                fh.flush()
                os.fsync(fh.fileno())
        except OSError as exc:
            raise output_error(path, exc) from None
        if check is not None:
            check(Path(tmp))
        try:
            os.replace(tmp, path)
        except OSError as exc:
            raise output_error(path, exc) from None
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    _fsync_dir(path.parent)
    return path


def write_many(items: dict) -> list[Path]:
    """Write several files atomically *as a set*: every one goes to a temporary file beside
    its target first (fsynced), and only when all are complete do they replace their
    targets (``os.replace``, which needs no space). A full disk while writing leaves every
    previous file as it was and no temporary file (``figures`` left a mix of new and old
    figures); returns the paths in the order given."""
    tmps = []
    try:
        for path, data in items.items():
            path = Path(path)
            raw = data.encode() if isinstance(data, str) else bytes(data)
            try:
                path.parent.mkdir(parents=True, exist_ok=True)
                fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp",
                                           dir=path.parent)
            except OSError as exc:
                raise output_error(path, exc) from None
            tmps.append((tmp, path))
            try:
                with os.fdopen(fd, "wb") as fh:
                    try:
                        os.fchmod(fh.fileno(), _new_file_mode(path))
                    except OSError:
                        pass
                    fh.write(raw)
                    fh.flush()
                    os.fsync(fh.fileno())
            except OSError as exc:
                raise output_error(path, exc) from None
        for tmp, path in tmps:
            try:
                os.replace(tmp, path)
            except OSError as exc:
                raise output_error(path, exc, keeps=False) from None
    except BaseException:
        for tmp, _ in tmps:
            Path(tmp).unlink(missing_ok=True)
        raise
    for directory in {path.parent for _, path in tmps}:
        _fsync_dir(directory)
    return [path for _, path in tmps]


def write_text(path, text: str) -> Path:
    """Text file, written atomically."""
    return write_atomic(path, text)


def write_json(path, obj) -> Path:
    """``obj`` as strict JSON (:func:`json_dumps`) with a final newline, written atomically."""
    return write_atomic(path, json_dumps(obj) + "\n")


def csv_text(header, rows) -> str:
    """A CSV table (header row, then ``rows``) as text, for :func:`write_text`."""
    import csv
    import io

    buf = io.StringIO(newline="")
    w = csv.writer(buf)
    w.writerow(header)
    w.writerows(rows)
    return buf.getvalue()


def _probe(directory: Path):
    """Create and remove a file in ``directory``; the OSError if that fails, else None.

    Tried rather than :func:`os.access`, which says yes to root in a read-only directory
    and knows nothing of read-only file systems.
    """
    try:
        fd, tmp = tempfile.mkstemp(prefix=".probe-", suffix=".tmp", dir=directory)
    except OSError as exc:
        return exc
    os.close(fd)
    try:
        os.unlink(tmp)
    except OSError:
        pass
    return None


def _nearest_existing(path: Path):
    """The deepest existing ancestor of ``path`` (or ``path`` itself)."""
    p = path
    while not os.path.lexists(p) and p != p.parent:
        p = p.parent
    return p


def check_output(path, kind="file", option="--out", names=()) -> Path:
    """Check, before any work starts, that ``path`` can be written; return it as a Path.

    ``kind`` is ``"file"`` (``path`` is the file to write) or ``"dir"`` (files go into
    ``path``, which is created when written; ``names`` are files the command writes in it).
    Refused, with :class:`~eha_analysis.infra.errors.ParameterError` naming the option, the
    path and the problem: an empty path; for a file, an existing directory or special file
    of that name or a read-only file; for a directory, an existing file of that name or a
    directory in place of one of ``names``; an ancestor that is a file; a directory where
    no file can be created (read-only, no permission, read-only file system). Nothing is
    created.
    """
    if kind not in ("file", "dir"):
        raise ValueError(f"check_output: kind must be 'file' or 'dir', not {kind!r}")
    if path is None or str(path).strip() == "":
        raise ParameterError(f"{option} {str(path or '')!r}: empty path (give a "
                             f"{'file name' if kind == 'file' else 'directory'})")
    path = Path(path)

    def fail(problem):
        raise ParameterError(f"{option} {path}: {problem}")

    if kind == "file":
        if path.is_dir():
            fail("is a directory (a file is needed; remove the directory or choose "
                 "another name)")
        if os.path.lexists(path) and not path.is_file():
            fail("exists and is not a regular file")
        if path.is_file() and not os.access(path, os.W_OK):
            fail("the existing file is read-only")
        start = path.parent
    else:
        if os.path.lexists(path) and not path.is_dir():
            fail("is a file, not a directory (a directory is needed)")
        for name in names:
            item = path / name
            if item.is_dir():
                fail(f"{item} is a directory where the command writes a file")
        start = path
    base = _nearest_existing(start)
    if not base.is_dir():
        fail(f"{base} is a file, not a directory")
    exc = _probe(base)
    if exc is not None:
        fail(f"cannot create files in {base} ({_reason(exc)})")
    return path


def check_writable(path, option) -> Path:
    """Create the directory of ``path`` and check that the file ``path`` can be written there.

    :func:`check_output` (kind ``"file"``), then the directory is created. Called before
    long work, so that it does not end in an error.
    """
    path = check_output(path, "file", option)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ParameterError(f"{option} {path}: cannot create {path.parent} "
                             f"({_reason(exc)})") from None
    return path


# ---------------------------------------------------------------------------- reading
#: Largest parameter file read [B] (presets and parameter files are a few kB).
PARAMS_MAX_BYTES = 1_000_000
#: Largest measured series or profile read [B] (30 s at 10 kHz with five signals is
#: about 20 MB of CSV).
DATA_MAX_BYTES = 200_000_000

_KINDS = ((stat.S_ISDIR, "is a directory, not a file"),
          (stat.S_ISFIFO, "is a named pipe (FIFO), not a file: it is never read, since "
                          "reading would wait for a writer"),
          (stat.S_ISCHR, "is a character device (e.g. /dev/zero), not a file"),
          (stat.S_ISBLK, "is a block device, not a file"),
          (stat.S_ISSOCK, "is a socket, not a file"))


def _kind_problem(mode) -> str | None:
    for test, text in _KINDS:
        if test(mode):
            return text
    return None if stat.S_ISREG(mode) else "is not a regular file"


def _size_text(n: float) -> str:
    return f"{n / 1e6:g} MB" if n >= 1e6 else f"{n / 1e3:g} kB"


def check_regular_file(path, what: str, limit: int, required: str) -> int:
    """The size [B] of ``path`` if it is a regular file of at most ``limit`` bytes; else a
    one-line :class:`~eha_analysis.infra.errors.ParameterError` (``what`` names the item,
    ``required`` ends the message). For readers that open the file themselves (netCDF)."""
    shown = f"{what} {str(path)!r}"
    try:
        st = os.stat(path)
    except FileNotFoundError:
        raise ParameterError(f"{shown}: file not found ({required})") from None
    except OSError as exc:
        raise ParameterError(f"{shown}: cannot read ({_reason(exc)}; {required})") from None
    return _checked_stat(st, shown, limit, required)


def _checked_stat(st, shown, limit, required) -> int:
    """``st.st_size`` if ``st`` is a regular file's within ``limit``; else one line."""
    problem = _kind_problem(st.st_mode)
    if problem:
        raise ParameterError(f"{shown}: {problem} ({required})")
    if st.st_size > limit:
        raise ParameterError(f"{shown}: {_size_text(st.st_size)}, larger than the "
                             f"{_size_text(limit)} read at most ({required})")
    return st.st_size


def read_limited(path, what: str, limit: int, required: str) -> bytes:
    """The bytes of the regular file ``path``, at most ``limit``; every failure a one-line
    :class:`~eha_analysis.infra.errors.ParameterError` naming ``what`` and the path.

    The file is opened without blocking and checked before anything is read: a
    directory, a named pipe (FIFO: reading would wait forever for a writer), a device
    (``/dev/zero`` would be read without end) or a socket is refused, and so is a file
    larger than ``limit`` (also one that grows while it is read). An empty path, a
    missing or unreadable file are named as such; ``required`` ends each message.
    """
    shown = f"{what} {str(path)!r}"
    if str(path).strip() == "":
        raise ParameterError(f"{shown}: empty path ({required})")
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_NOCTTY", 0)
    try:
        fd = os.open(path, flags)
    except FileNotFoundError:
        raise ParameterError(f"{shown}: file not found ({required})") from None
    except IsADirectoryError:
        raise ParameterError(f"{shown}: is a directory, not a file ({required})") from None
    except PermissionError:
        raise ParameterError(f"{shown}: not readable (permission denied; {required})") from None
    except (OSError, ValueError) as exc:
        reason = _reason(exc) if isinstance(exc, OSError) else str(exc)
        raise ParameterError(f"{shown}: cannot read ({reason}; {required})") from None
    try:
        _checked_stat(os.fstat(fd), shown, limit, required)
        chunks, total = [], 0
        while True:
            chunk = os.read(fd, min(1 << 20, limit + 1 - total))
            if not chunk:
                break
            chunks.append(chunk)
            total += len(chunk)
            if total > limit:
                raise ParameterError(f"{shown}: grows beyond the {_size_text(limit)} read at "
                                     f"most ({required})")
    except IsADirectoryError:
        raise ParameterError(f"{shown}: is a directory, not a file ({required})") from None
    except OSError as exc:
        raise ParameterError(f"{shown}: cannot read ({_reason(exc)}; {required})") from None
    finally:
        os.close(fd)
    return b"".join(chunks)


# ---------------------------------------------------------------------------- TOML
def _toml_key(k: str) -> str:
    k = str(k)
    if k and all(c.isascii() and (c.isalnum() or c in "_-") for c in k):
        return k
    return _toml_string(k)


def _toml_string(s: str) -> str:
    esc = {'"': '\\"', "\\": "\\\\", "\b": "\\b", "\t": "\\t", "\n": "\\n", "\f": "\\f",
           "\r": "\\r"}
    out = []
    for c in str(s):
        if c in esc:
            out.append(esc[c])
        elif ord(c) < 0x20 or ord(c) == 0x7F:
            out.append(f"\\u{ord(c):04x}")
        else:
            out.append(c)
    return '"' + "".join(out) + '"'


def toml_value(v) -> str:
    """One TOML value: bool, int, float (repr: round-trips exactly), string, array."""
    np = _numpy()
    if np is not None and isinstance(v, np.generic):
        v = v.item()
    if np is not None and isinstance(v, np.ndarray):
        v = v.tolist()
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(int(v))
    if isinstance(v, float):
        v = float(v)
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return _toml_string(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    raise ParameterError(f"TOML: cannot write a value of type {type(v).__name__}")


def toml_dumps(doc: dict, comments=None, header="") -> str:
    """A nested dict as TOML.

    Scalars and arrays of each table first, then its sub-tables as
    ``[a.b."c.d"]`` headers. ``comments`` maps (table path tuple, key) to a
    trailing comment; None values are left out (TOML has no null).
    """
    comments = comments or {}
    lines = [f"# {ln}" if ln else "#" for ln in header.splitlines()]

    def emit(table, path):
        scalars = [(k, v) for k, v in table.items() if not isinstance(v, dict) and v is not None]
        subs = [(k, v) for k, v in table.items() if isinstance(v, dict)]
        if path and (scalars or not subs):
            if lines:
                lines.append("")
            lines.append("[" + ".".join(_toml_key(p) for p in path) + "]")
        for k, v in scalars:
            c = comments.get((path, k))
            lines.append(f"{_toml_key(k)} = {toml_value(v)}" + (f"  # {c}" if c else ""))
        for k, v in subs:
            emit(v, path + (k,))

    emit(doc, ())
    return "\n".join(lines) + "\n"
