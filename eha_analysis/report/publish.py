"""Where a build's files go: the report's file names, publishing a build atomically, the
cleanup of what killed builds left, and which files a build owns (its manifest).

The rules are those of :mod:`eha_analysis.report.builder`'s docstring.
"""

from __future__ import annotations

import json
import os
import shutil
import time
from pathlib import Path

from eha_analysis.infra.files import OutputError, output_error, write_json, write_text
from eha_analysis.infra.locks import ProcessLock
from eha_analysis.infra.locks import owner_alive as _alive
from eha_analysis.infra.locks import owner_note as _owner

HTML_NAME, PDF_NAME, TYP_NAME = "eha_report.html", "eha_report.pdf", "eha_report.typ"
#: The build's status beside the report: sections, their build times, the lint's findings.
STATUS_NAME = "eha_report.json"
#: The list of every file a build wrote, published with them (:func:`owned`).
MANIFEST = "eha_report.manifest.json"
#: What a build may publish into ``out`` (besides :data:`FAILED_DIR`).
PUBLISHED = (HTML_NAME, PDF_NAME, TYP_NAME, STATUS_NAME, MANIFEST, "results", "notebooks")
#: Where a build with failed sections goes (inside ``out``), and its note.
FAILED_DIR, FAILED_NOTE = "failed-build", "FAILED.txt"
#: A build or ``.old-`` directory without an owner note is stale after this many seconds
#: without a change [s] (one left by an older version of the builder).
STALE_AGE_S = 3600.0
OWNER_NOTE, JOURNAL = ".owner.json", ".journal.json"


# ----------------------------------------------------------------------------- processes
def _read_note(path: Path):
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError, UnicodeDecodeError):
        return None


def _newest_change(path: Path) -> float:
    """The latest modification time of ``path`` or anything inside it [s since epoch]."""
    newest = path.lstat().st_mtime
    for root, dirs, names in os.walk(path):
        for n in dirs + names:
            try:
                newest = max(newest, os.lstat(os.path.join(root, n)).st_mtime)
            except OSError:
                pass
    return newest


def _stale(path: Path, note_name: str) -> bool:
    """A build / ``.old-`` directory whose owner is gone (module docstring)."""
    note = _read_note(path / note_name)
    if isinstance(note, dict) and "pid" in note:
        return not _alive(note)
    try:
        return time.time() - _newest_change(path) > STALE_AGE_S
    except OSError:
        return False


def _remove(path: Path) -> None:
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path, ignore_errors=True)
    else:
        try:
            path.unlink()
        except FileNotFoundError:
            pass


def _publish_lock(out: Path, wait: float = 600.0) -> ProcessLock:
    """The lock ``out/.publish.lock`` (publishing and the cleanup of stale directories),
    waited for up to ``wait`` seconds while a live build holds it (infra.locks)."""
    return ProcessLock(out / ".publish.lock", what=f"the report folder {out}", wait=wait,
                       io_error=output_error)


def _rollback_publish(out: Path, aside: Path, journal: dict, build_dir: Path | None) -> None:
    """Undo a publish that did not finish: the previous items back, the new ones out."""
    had = set(journal.get("had", []))
    for name in journal.get("items", []):
        target, old = out / name, aside / name
        if os.path.lexists(old):  # moved aside: what is in out now is new (or nothing)
            if os.path.lexists(target):
                if build_dir is not None and build_dir.is_dir():
                    os.rename(target, build_dir / name)
                else:
                    _remove(target)
            os.rename(old, target)
        elif name not in had and os.path.lexists(target):  # new, nothing to restore
            if build_dir is not None and build_dir.is_dir():
                os.rename(target, build_dir / name)
            else:
                _remove(target)
    _remove(aside)


def clean_stale(out: Path) -> list[str]:
    """Remove (or, for a publish killed halfway, roll back) what killed builds left in
    ``out``; return the names removed. Call with :func:`_publish_lock` held."""
    removed = []
    for path in sorted(out.glob(".build-*")):
        if path.is_dir() and _stale(path, OWNER_NOTE):
            _remove(path)
            removed.append(path.name)
    for path in sorted(out.glob(".old-*")):
        if not path.is_dir():
            continue
        journal = _read_note(path / JOURNAL)
        if isinstance(journal, dict) and "pid" in journal:
            if _alive(journal):
                continue
            if journal.get("state") != "done":
                _rollback_publish(out, path, journal, None)
            _remove(path)
            removed.append(path.name)
        else:
            # ``.old-<item>-<pid>-<ns>`` (a failed build replacing an earlier one, or an older
            # builder's publish): the previous item, moved aside before the new one went in;
            # put back if nothing took its place
            parts = path.name[len(".old-"):].rsplit("-", 2)
            pid = parts[-2] if len(parts) >= 2 else ""
            dead = pid.isdigit() and not _alive({"pid": pid})
            if not (dead or _stale(path, JOURNAL)):
                continue
            item = parts[0] if len(parts) == 3 else ""  # ``.old-<pid>-<ns>``: a publish
            if item and not os.path.lexists(out / item):  # killed before its journal
                os.rename(path, out / item)
            else:
                _remove(path)
            removed.append(path.name)
    return removed


def publish(build_dir: Path, out: Path) -> list[str]:
    """Move every item of ``build_dir`` into ``out``, replacing what was there: all or
    nothing (module docstring). Names starting with a dot stay behind. Call with
    :func:`_publish_lock` held."""
    items = sorted(p.name for p in build_dir.iterdir() if not p.name.startswith("."))
    check_owned(out, items)  # again: something may have appeared during the build
    had = [n for n in items if os.path.lexists(out / n)]
    aside = out / f".old-{os.getpid()}-{time.time_ns()}"
    journal = {**_owner(), "build": build_dir.name, "items": items, "had": had,
               "state": "moving"}
    try:
        aside.mkdir()
        write_json(aside / JOURNAL, journal)
    except OSError as exc:
        _remove(aside)
        raise output_error(out, exc) from None
    try:
        for name in had:
            os.rename(out / name, aside / name)
        for name in items:
            os.rename(build_dir / name, out / name)
    except BaseException as exc:
        _rollback_publish(out, aside, journal, build_dir)
        if isinstance(exc, OSError) and not isinstance(exc, OutputError):
            err = OutputError(f"cannot publish the report in {out}: {exc.strerror or exc} "
                              "(the previous report is unchanged)")
            err.errno = exc.errno
            raise err from None
        raise
    try:
        write_json(aside / JOURNAL, {**journal, "state": "done"})
    except OSError:
        pass  # complete anyway; the aside directory is removed now or by the next build
    _remove(aside)
    return items


# ----------------------------------------------------------------------------- ownership
def _files(folder: Path, names=None) -> list[str]:
    """Relative paths (POSIX) of every file, link and special file under the entries
    ``names`` of ``folder`` (default: all but dot-named ones), directories walked, links
    not followed; a directory is listed only through its contents."""
    out = []
    for name in sorted(os.listdir(folder) if names is None else names):
        if names is None and name.startswith("."):
            continue
        path = folder / name
        if not os.path.lexists(path):
            continue
        if path.is_dir() and not path.is_symlink():
            for root, dirs, files in os.walk(path):
                dirs.sort()
                rel = Path(root).relative_to(folder).as_posix()
                out += [f"{rel}/{f}" for f in sorted(files)]
                out += [f"{rel}/{d}" for d in dirs if Path(root, d).is_symlink()]
        else:
            out.append(name)
    return out


def write_manifest(folder: Path) -> Path:
    """:data:`MANIFEST` of ``folder``: every file a build wrote there (itself included)."""
    files = sorted(set(_files(folder)) | {MANIFEST})
    return write_json(folder / MANIFEST, {"written_by": "eha-analysis report", "format": 1,
                                          "files": files})


def _listed(folder: Path):
    """The files the manifest in ``folder`` lists (a set), or None without a readable one.
    A report from before manifests (``results/sections.json``, a list of sections) counts
    as listing what it holds under the published names."""
    note = _read_note(folder / MANIFEST)
    if isinstance(note, dict) and isinstance(note.get("files"), list):
        return {f for f in note["files"] if isinstance(f, str)}
    legacy = _read_note(folder / "results" / "sections.json")
    if isinstance(legacy, list) and legacy and all(isinstance(x, dict) and "id" in x
                                                  for x in legacy):
        return set(_files(folder, PUBLISHED))
    return None


def owned(out: Path, name: str):
    """Why ``out/name`` is not a build's (the first file no manifest lists), or None."""
    path = out / name
    if not os.path.lexists(path):
        return None
    if name == FAILED_DIR:  # a failed build keeps its own manifest inside
        listed = _listed(path) if path.is_dir() and not path.is_symlink() else None
        files = [f"{FAILED_DIR}/{f}" for f in _files(path)] if listed is not None else [name]
        listed = {f"{FAILED_DIR}/{f}" for f in listed or ()}
    else:
        listed = _listed(out) or set()
        files = _files(out, [name])
    for f in files or [name]:
        if f not in listed:
            return f
    return None


def check_owned(out: Path, names=PUBLISHED + (FAILED_DIR,)) -> None:
    """Refuse, in one line, when something under ``names`` in ``out`` is not a build's."""
    out = Path(out)
    if not out.is_dir():
        return
    for name in names:
        foreign = owned(out, name)
        if foreign is not None:
            raise OutputError(
                f"--out {out}: {out / name} is not a report this command wrote ({foreign} is "
                f"in no build's {MANIFEST}); the report never replaces or removes what it did "
                "not write: move it away, or choose another --out (nothing was changed)")


def _failed_note(sections, out: Path) -> str:
    failed = [s for s in sections if s.status == "failed"]
    lines = [f"This build is incomplete: {len(failed)} section(s) failed, so it did not "
             f"replace the report in {out} (the previous complete report, if any, is "
             "unchanged there).", "", "Failed sections:"]
    for s in failed:
        first = (s.error or "").strip().splitlines()
        lines.append(f"- {s.id} ({s.title}): {first[0] if first else 'no message'}")
    lines += ["", f"Written {time.strftime('%Y-%m-%d %H:%M:%S %Z')}; the next complete build "
              f"into {out} removes this folder."]
    return "\n".join(lines) + "\n"


def _place_failed(build_dir: Path, out: Path, sections) -> Path:
    """Move a build with failed sections to ``out/failed-build`` (replacing an earlier one)."""
    target = out / FAILED_DIR
    write_text(build_dir / FAILED_NOTE, _failed_note(sections, out))
    (build_dir / OWNER_NOTE).unlink(missing_ok=True)
    write_manifest(build_dir)
    check_owned(out, (FAILED_DIR,))
    try:  # mkdtemp made it 0o700; as a folder of the report it gets a directory's usual mode
        mask = os.umask(0o022)
        os.umask(mask)
        build_dir.chmod(0o777 & ~mask)
    except OSError:
        pass
    old = None
    try:
        if os.path.lexists(target):
            old = out / f".old-{FAILED_DIR}-{os.getpid()}-{time.time_ns()}"
            os.rename(target, old)
        os.rename(build_dir, target)
    except OSError as exc:
        if old is not None and not os.path.lexists(target):
            os.rename(old, target)
        raise output_error(target, exc) from None
    if old is not None:
        _remove(old)
    return target
