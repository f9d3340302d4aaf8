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

import os
import shutil
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

from eha_analysis.infra.files import (
    OutputError,
    check_output,
    output_error,
    write_atomic,
    write_json,
    write_text,
)
from eha_analysis.report import html, lint, pdf
from eha_analysis.report import sections as _sections  # noqa: F401  (registers the sections)
from eha_analysis.report.blocks import Section, Table
from eha_analysis.report.context import SECTIONS, Context

# the build's parts, importable from here as before: the sections' schedule and publishing
from eha_analysis.report.publish import (  # noqa: F401
    FAILED_DIR,
    FAILED_NOTE,
    HTML_NAME,
    JOURNAL,
    MANIFEST,
    OWNER_NOTE,
    PDF_NAME,
    PUBLISHED,
    STALE_AGE_S,
    STATUS_NAME,
    TYP_NAME,
    _alive,
    _owner,
    _place_failed,
    _publish_lock,
    _remove,
    check_owned,
    clean_stale,
    owned,
    publish,
    write_manifest,
)
from eha_analysis.report.schedule import (  # noqa: F401
    COST_S,
    HERE,
    _claim,
    _collect,
    _shared_order,
    build_section,
    build_sections,
)

TITLE = "Underwater electro-hydrostatic actuator: analysis report"
SUBTITLE = ("Reproduction and checks of Nie et al., Modeling and Extended State "
            "Observer-Based Backstepping Control of Underwater Electro Hydrostatic Actuator "
            "with Pressure Compensator and External Load, Electronics 2022, 11, 1286.")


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

    lay = layout.measure(typ_path, getattr(ctx, "typst", None))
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
    ctx.typst = pdf.compiler(typ)  # the layout check compiles with it too (check_layout)
    with cf.ThreadPoolExecutor(max_workers=1) as pool:
        job = pool.submit(pdf.compile_pdf, typ, ctx.typst)
        text = html.render(sections, ctx.results, TITLE, SUBTITLE)
        page = write_text(ctx.out / HTML_NAME, text)
        html_findings = lint.lint_html(text)
        pdf_bytes = job.result()
    files = {"html": page, "typ": typ, "pdf": write_atomic(ctx.out / PDF_NAME, pdf_bytes)}
    return files, html_findings


def build_report(cfg, out, *, params_path=None, quick=False, notebooks=False, progress=True,
                 specs=None, controllers=(), notebooks_dir=None) -> BuildResult:
    """Build the report into ``out`` (see the module docstring); return a :class:`BuildResult`.

    A complete build replaces the report in ``out``; one with failed sections goes to
    ``out/failed-build/`` and leaves the report in ``out`` as it was. ``notebooks_dir``:
    the folder of the notebooks that ``notebooks=True`` executes (default: the package's).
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
                      notebooks=notebooks, progress=progress, controllers=controllers,
                      notebooks_dir=notebooks_dir)
        ctx.target = out
        sections = build_sections(ctx, SECTIONS if specs is None else specs)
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
