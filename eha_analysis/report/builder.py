"""Build the report: run the sections, render HTML and PDF, publish atomically.

Output layout under ``out`` (default ``reports/``)::

    eha_report.html      self-contained HTML
    eha_report.pdf       PDF (Typst); eha_report.typ is its source
    results/             every number shown (CSV/JSON) and the figures (SVG)
    notebooks/           executed notebooks and their HTML (with --notebooks)

Robustness: everything is written into a fresh build directory inside ``out``
(``.build-<pid>-<random>``, same file system, with a note of its owning process)
and moved into place only after the HTML and the PDF have been rendered:

- an exception outside a section builder, or an interruption (KeyboardInterrupt),
  leaves the previous report untouched and removes the build directory;
- an exception *inside* a section builder does not abort the build: that section
  is shown as failed with its error (an error that is not one of the workbench's
  own one-line errors is headed "internal error ... at FILE:LINE"), and
  :attr:`BuildResult.ok` is false (the command exits with 1). Such a build does
  **not** replace the previous report: it is written to ``out/failed-build/``
  (replacing an earlier failed build) with ``FAILED.txt`` naming the failed
  sections; the next complete build removes ``failed-build/``;
- publishing is all-or-nothing (:func:`publish`): the previous items are first
  moved aside into ``.old-<pid>-<ns>/`` (with a journal), then the new ones moved
  in; an error in between moves everything back, and a publish killed in between
  is rolled back by the next build (its journal names what was moved);
- build and ``.old-`` directories left by a killed build are removed by the next
  build into the same ``out`` (only those whose owning process is gone, or,
  without an owner note, untouched for :data:`STALE_AGE_S`); a build running
  concurrently keeps its own. Publishing and this cleanup hold a lock on
  ``out/.publish.lock``;
- a build replaces only what a build made: each writes :data:`MANIFEST`, the
  list of every file it wrote, and publishes it with them (a failed build keeps
  its own in ``failed-build/``). Anything in ``out`` under a name the build
  publishes that the manifest does not list -- a ``results/`` folder of the
  user's, a file they added to the report's ``results/`` -- is refused with one
  line before the build starts and again before it publishes, and never
  removed (:func:`check_owned`). A report written before manifests existed is
  recognised by its ``results/sections.json``.
"""

from __future__ import annotations

import json
import os
import shutil
import sys
import tempfile
import time
import traceback
from dataclasses import dataclass, field
from pathlib import Path

from eha_analysis.infra.errors import EHAError
from eha_analysis.infra.files import (
    OutputError,
    check_output,
    output_error,
    write_atomic,
    write_json,
    write_text,
)
from eha_analysis.infra.locks import ProcessLock
from eha_analysis.infra.locks import owner_alive as _alive
from eha_analysis.infra.locks import owner_note as _owner
from eha_analysis.infra.parallel import stop_pool, worker_init
from eha_analysis.infra.plotting import figure_formats
from eha_analysis.report import html, lint, pdf
from eha_analysis.report import sections as _sections  # noqa: F401  (registers the sections)
from eha_analysis.report.blocks import STATUS_LABELS, Section, Table
from eha_analysis.report.context import SECTIONS, Context, Unavailable

TITLE = "Underwater electro-hydrostatic actuator: analysis report"
SUBTITLE = ("Reproduction and checks of Nie et al., Modeling and Extended State "
            "Observer-Based Backstepping Control of Underwater Electro Hydrostatic Actuator "
            "with Pressure Compensator and External Load, Electronics 2022, 11, 1286.")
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


@dataclass
class BuildResult:
    """What a build produced."""

    sections: list
    out: Path
    files: dict = field(default_factory=dict)
    elapsed_s: float = 0.0
    context: Context | None = None
    #: The report directory asked for (``out`` is where this build's files are: the same
    #: for a complete build, ``target/failed-build`` for one with failed sections).
    target: Path | None = None
    #: Stale build directories removed before this build.
    removed_stale: list = field(default_factory=list)

    @property
    def location(self) -> Path:
        """Where this build's files are (``out``)."""
        return self.out

    @property
    def published(self) -> bool:
        """The build replaced the report in ``target`` (it is complete)."""
        return self.target is None or self.out == self.target

    @property
    def ok(self) -> bool:
        """No section failed ("unavailable" is not a failure)."""
        return all(s.status != "failed" for s in self.sections)

    @property
    def failed(self) -> list:
        return [s for s in self.sections if s.status == "failed"]


def _error_text(exc: BaseException) -> str:
    """A failed section's error: one headline, then the last frames of the traceback.

    The workbench's own errors (:class:`~eha_analysis.infra.errors.EHAError`) are their
    message; any other exception is a defect of the code, not of the input, and its
    headline says so and where it was raised, e.g. ``internal error (TypeError at
    report/sections/x.py:12 in build): unsupported operand type(s) for /: 'float' and
    'NoneType'``.
    """
    root = exc  # a shared computation's failure (Context.cached) carries the original
    while root.__cause__ is not None and root.__cause__ is not root:
        root = root.__cause__
    tb = traceback.format_exception(type(root), root, root.__traceback__, chain=False)
    # the last frames and the message are what a reader needs
    lines = "".join(tb).rstrip().splitlines()
    message = " ".join(str(exc).split()) or type(exc).__name__
    if isinstance(root, EHAError):
        head = message
    else:
        frames = traceback.extract_tb(root.__traceback__)
        where = ""
        if frames:
            f = frames[-1]
            name = f.filename.replace(os.sep, "/")
            name = name.split("/eha_analysis/", 1)[-1]
            where = f" at {name}:{f.lineno} in {f.name}"
        head = (f"internal error ({type(root).__name__}{where}): {message} -- a defect of "
                "the workbench, not of the input")
    return head + "\n\n" + "\n".join(lines[-14:])


def build_section(spec, ctx: Context) -> Section:
    """Run one builder; exceptions become a failed section (KeyboardInterrupt propagates)."""
    t0 = time.perf_counter()
    ctx.verdict = None
    try:
        with figure_formats("svg"):  # both outputs embed the SVG; no PNG copies
            out = spec.build(ctx)
        sec = out if isinstance(out, Section) else Section(spec.id, spec.title, list(out or []),
                                                          verdict=ctx.verdict)
    except Unavailable as exc:
        sec = Section(spec.id, spec.title, status="unavailable", note=str(exc))
    except Exception as exc:  # noqa: BLE001 - shown in the report, build goes on
        sec = Section(spec.id, spec.title, status="failed", error=_error_text(exc))
    sec.elapsed_s = time.perf_counter() - t0
    return sec


#: Sections that stay in the build's own process: they share the Table 2 runs and the loop
#: analyses (:meth:`Context.runs`, :meth:`Context.loops`, ...) with each other and with the
#: findings, which are built last, here, from the same cache.
HERE = ("table2", "theorems", "figures", "linear")

#: Seconds each section took in a full build on the 2-core machine (the order in which the
#: two processes take the other sections: longest first, so the last one taken is short and
#: the processes finish together). Only the order depends on them; a section not listed
#: comes last.
COST_S = {"depth": 19.6, "montecarlo": 13.7, "robustness": 7.3, "adrc": 5.2,
          "sensitivity": 2.5, "observer_poles": 2.4, "model": 0.9}


def _shared_order(specs) -> list:
    """The sections the two processes share, longest first (:data:`COST_S`)."""
    rest = [s for s in specs if not s.last and s.id not in HERE]
    return sorted(rest, key=lambda s: -COST_S.get(s.id, 0.0))


def _claim(counter, n: int):
    """The next index of the shared list (a ``multiprocessing.Value`` both processes count
    up), or None when every section is taken."""
    with counter.get_lock():
        i = counter.value
        if i >= n:
            return None
        counter.value = i + 1
        return i


_COUNTER = None  # the shared counter in the second process (set by its initializer)


def _second_init(counter, parent) -> None:
    global _COUNTER
    _COUNTER = counter
    worker_init(None, parent)


def _build_elsewhere(cfg, out, quick, params_path, notebooks, ids) -> list:
    """Build, in a fresh process into the same build directory, the sections of ``ids``
    (the shared list) that this process takes from the shared counter before the other."""
    ctx = Context(cfg, out, quick=quick, params_path=params_path, notebooks=notebooks,
                  progress=False)
    by_id = {s.id: s for s in SECTIONS}
    built = []
    while (i := _claim(_COUNTER, len(ids))) is not None:
        built.append(build_section(by_id[ids[i]], ctx))
    return built


def _workers() -> int:
    """Processes for the build: 2 on a multi-core machine, 1 if EHA_REPORT_SERIAL is set."""
    if os.environ.get("EHA_REPORT_SERIAL", "") not in ("", "0"):
        return 1
    return 2 if (os.cpu_count() or 1) >= 2 else 1


def build_sections(ctx: Context, specs=None, workers=None) -> list[Section]:
    """All sections, in report order (those marked ``last`` are built after the others).

    With ``workers`` = 2 (the default on a multi-core machine, :func:`_workers`) a second
    process (spawned, so it shares no state) builds sections while this one does: this one
    builds :data:`HERE` first, the second starts on the others at once, longest first
    (:data:`COST_S`), and from then on each process takes the next section of that list when
    it is done with one, so neither waits while the other has work left. Each writes its own
    files into the build directory. A second process that dies takes its sections down as
    failed, not the build (those it took; this one takes the rest).
    """
    specs = list(SECTIONS if specs is None else specs)
    workers = _workers() if workers is None else workers
    here_first = [s for s in specs if not s.last and s.id in HERE]
    shared = _shared_order(specs)
    last = [s for s in specs if s.last]
    built = {}
    pool = future = counter = None
    if workers > 1 and len(shared) > 0 and len(here_first) + len(shared) > 1:
        import concurrent.futures as cf
        import multiprocessing as mp

        spawn = mp.get_context("spawn")
        counter = spawn.Value("i", 0)
        # its process ignores Ctrl-C and ends with this one, kill -9 included (parallel)
        pool = cf.ProcessPoolExecutor(max_workers=1, mp_context=spawn,
                                      initializer=_second_init,
                                      initargs=(counter, os.getpid()))
        future = pool.submit(_build_elsewhere, ctx.cfg, ctx.out, ctx.quick, ctx.params_path,
                             ctx.notebooks, tuple(s.id for s in shared))
        if ctx.progress:
            print("building sections in two processes", file=sys.stderr, flush=True)
    done, i = False, 0

    def build_here(spec):
        nonlocal i
        i += 1
        if ctx.progress:
            print(f"[{i}] {spec.id} ...", file=sys.stderr, flush=True)
        sec = build_section(spec, ctx)
        built[spec.id] = sec
        ctx.sections.append(sec)
        if ctx.progress:
            print(f"[{i}] {spec.id}: {STATUS_LABELS[sec.status]} ({sec.elapsed_s:.1f} s)",
                  file=sys.stderr, flush=True)

    try:
        for spec in here_first:
            build_here(spec)
        if counter is None:
            for spec in shared:
                build_here(spec)
        else:
            while (k := _claim(counter, len(shared))) is not None:
                build_here(shared[k])
            _collect(future, shared, built, ctx)
            future = None
        for spec in last:  # the last ones read the others' results
            build_here(spec)
        done = True
    finally:
        if pool is not None:
            if done:
                pool.shutdown(wait=True, cancel_futures=True)
            else:  # an error, Ctrl-C or SIGTERM: end the second process now
                stop_pool(pool)
    return [built[s.id] for s in specs]


def _collect(future, shared, built, ctx) -> None:
    """The second process's sections (or, if it died, the shared sections this process did
    not build, each as failed)."""
    t0 = time.perf_counter()
    try:
        secs = future.result()
    except Exception as exc:  # noqa: BLE001 - the process died: its sections failed
        secs = [Section(s.id, s.title, status="failed",
                        error=f"the second build process failed:\n{_error_text(exc)}")
                for s in shared if s.id not in built]
    for sec in secs:
        built[sec.id] = sec
        ctx.sections.append(sec)
        if ctx.progress:
            print(f"[second process] {sec.id}: {STATUS_LABELS[sec.status]} "
                  f"({sec.elapsed_s:.1f} s)", file=sys.stderr, flush=True)
    if ctx.progress:
        print(f"waited {time.perf_counter() - t0:.1f} s for the second process",
              file=sys.stderr, flush=True)


def write_tables(ctx: Context, sections) -> None:
    """Every table as ``results/<id>.csv`` (raw values)."""
    seen = set()
    for s in sections:
        for b in s.blocks:
            if isinstance(b, Table):
                if b.id in seen:
                    raise ValueError(f"two tables with id {b.id!r}")
                seen.add(b.id)
                # the SI unit, without the display qualifier ("m (depth)": m)
                header = [f"{c.name} [{c.unit.split(' (')[0]}]" if c.unit else c.name
                          for c in b.columns]
                ctx.save_csv(b.id, header, b.rows)


def check_text(ctx: Context, files: dict, html_findings=None) -> list:
    """The report lint over both outputs (:mod:`eha_analysis.report.lint`): ``[]`` for a clean
    report, else one failed section "lint" whose error lists every finding (so the build goes
    to ``failed-build/`` like one with a failed section). ``html_findings``: the HTML's,
    when :func:`render` linted it while Typst compiled (else it is linted here)."""
    import concurrent.futures as cf

    t0 = time.perf_counter()
    if html_findings is None:
        html_findings = lint.lint_html(Path(files["html"]).read_text(encoding="utf-8"))
    # the layout is measured (Typst renders the pages: it releases the GIL) while the PDF's
    # text is linted
    with cf.ThreadPoolExecutor(max_workers=1) as pool:
        job = pool.submit(check_layout, ctx, files["typ"])
        findings = html_findings + lint.lint_pdf(files["pdf"])
        job.result()
    ctx.lint = {"findings": [vars(f) for f in findings], "elapsed_s": time.perf_counter() - t0}
    if ctx.progress:
        print(lint.summary(findings), file=sys.stderr, flush=True)
    if not findings:
        return []
    return [Section("lint", "Report lint", status="failed", error=lint.summary(findings),
                    elapsed_s=time.perf_counter() - t0)]


def check_layout(ctx: Context, typ_path) -> list[str]:
    """The PDF's layout rules (:mod:`eha_analysis.report.layout`) over this build: the
    breaches, each one line (also in the status file; a warning on stderr, not a failed
    build: how the pages break depends on the text, which a parameter set changes)."""
    from eha_analysis.report import layout

    lay = layout.measure(typ_path)
    bad = layout.problems(lay)
    ctx.layout = {"pages": lay.pages, "problems": bad,
                  "fill": {str(p): round(f, 3) for p, f in sorted(lay.fill.items())}}
    if ctx.progress:
        print(f"layout: {len(bad)} problem(s) in {lay.pages} pages" + "".join(
            f"\n  {b}" for b in bad), file=sys.stderr, flush=True)
    return bad


def write_status(ctx: Context, sections) -> Path:
    """The build's status beside the report (:data:`STATUS_NAME`), not in its text: the
    command, every section's status, verdict and build time, the lint's findings."""
    from eha_analysis.report import provenance

    return write_json(ctx.out / STATUS_NAME, {
        "command": provenance.command_line(ctx), "date_utc": ctx.started_utc.isoformat(
            timespec="seconds"), "elapsed_s": round(ctx.elapsed(), 2),
        "complete": all(s.status != "failed" for s in sections),
        "sections": [{"id": s.id, "title": s.title, "status": s.status, "verdict": s.verdict,
                      "error": s.error, "note": s.note, "elapsed_s": round(s.elapsed_s, 3)}
                     for s in sections],
        "lint": getattr(ctx, "lint", None), "layout": getattr(ctx, "layout", None)})


def render(ctx: Context, sections) -> tuple[dict, list]:
    """Write HTML, Typst source and PDF into the build directory: (their paths, the report
    lint's findings in the HTML)."""

    import concurrent.futures as cf

    typ = write_text(ctx.out / TYP_NAME,
                     pdf.source(sections, TITLE, SUBTITLE, results_dir=ctx.results))
    # Typst compiles in a thread (it releases the GIL) while the HTML is rendered and linted
    with cf.ThreadPoolExecutor(max_workers=1) as pool:
        job = pool.submit(pdf.compile_pdf, typ)
        text = html.render(sections, ctx.results, TITLE, SUBTITLE)
        page = write_text(ctx.out / HTML_NAME, text)
        html_findings = lint.lint_html(text)
        pdf_bytes = job.result()
    files = {"html": page, "typ": typ, "pdf": write_atomic(ctx.out / PDF_NAME, pdf_bytes)}
    return files, html_findings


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


def build_report(cfg, out, *, params_path=None, quick=False, notebooks=False, progress=True,
                 specs=None, controllers=()) -> BuildResult:
    """Build the report into ``out`` (see the module docstring); return a :class:`BuildResult`.

    A complete build replaces the report in ``out``; one with failed sections goes to
    ``out/failed-build/`` and leaves the report in ``out`` as it was.
    """
    t0 = time.perf_counter()
    out = check_output(out, "dir", option="--out", names=(HTML_NAME, PDF_NAME, TYP_NAME))
    check_owned(out)  # before any work: nothing of the user's is in the way
    try:
        out.mkdir(parents=True, exist_ok=True)
        with _publish_lock(out):
            removed = clean_stale(out)
        build_dir = Path(tempfile.mkdtemp(prefix=f".build-{os.getpid()}-", dir=out))
    except OutputError:
        raise
    except OSError as exc:
        raise output_error(out, exc) from None
    try:
        write_json(build_dir / OWNER_NOTE, _owner())
    except BaseException:
        shutil.rmtree(build_dir, ignore_errors=True)
        raise
    if removed and progress:
        print(f"removed {len(removed)} folder(s) left by killed builds: {', '.join(removed)}",
              file=sys.stderr, flush=True)
    try:
        ctx = Context(cfg, build_dir, quick=quick, params_path=params_path,
                      notebooks=notebooks, progress=progress, controllers=controllers)
        ctx.target = out
        sections = build_sections(ctx, specs)
        write_tables(ctx, sections)
        files, html_findings = render(ctx, sections)
        sections = sections + check_text(ctx, files, html_findings)
        files["status"] = write_status(ctx, sections)
        if all(s.status != "failed" for s in sections):
            write_manifest(build_dir)
            with _publish_lock(out):
                publish(build_dir, out)
                if owned(out, FAILED_DIR) is None:  # superseded (if it is a build's)
                    _remove(out / FAILED_DIR)
            location = out
        else:
            with _publish_lock(out):
                location = _place_failed(build_dir, out, sections)
    except OutputError as exc:
        if exc.filename is None or Path(exc.filename).parent == out:
            raise
        # a file of the build directory: name it relative to the build, say what was kept
        try:
            what = Path(exc.filename).relative_to(build_dir).as_posix()
        except ValueError:
            what = exc.filename
        reason = os.strerror(exc.errno) if exc.errno else str(exc)
        err = OutputError(f"cannot write the report in {out}: {reason} (writing {what}); "
                          f"the build was abandoned and the previous report is unchanged")
        err.errno, err.filename = exc.errno, exc.filename
        raise err from None
    finally:
        shutil.rmtree(build_dir, ignore_errors=True)
    files = {k: location / p.name for k, p in files.items()}
    files["results"] = location / "results"
    if location != out:
        files["note"] = location / FAILED_NOTE
    ctx.out, ctx.results = location, location / "results"
    return BuildResult(sections, location, files, time.perf_counter() - t0, ctx, out, removed)
