"""Outputs: every --out checked before any work, every file written
atomically, a failed write one line with the previous file intact, the report's previous
complete version kept, stale build folders removed, Dask addresses refused cleanly.

Each measured defect of the issue is replayed here: the full disk through a write that
raises ``OSError(ENOSPC)`` (and, where the machine allows a user namespace, on a real
tmpfs of a few hundred kB), the read-only directory through ``chmod`` (skipped as root,
where it does not stop writes; the same refusal is tested through a directory in which
creating a file fails), the parent that is a file, the directory named like the file.
"""

import errno
import gc
import hashlib
import json
import os
import shutil
import socket
import subprocess
import sys
import textwrap
import threading
import time
from pathlib import Path

import pytest
from test_inputs import one_line_error

from eha_analysis.core.params import Config
from eha_analysis.infra import files
from eha_analysis.infra.errors import ParameterError
from eha_analysis.infra.files import OutputError, check_output
from eha_analysis.report import Table, Text, build_report, builder
from eha_analysis.report.context import SectionSpec

ROOT = Path(__file__).resolve().parents[1]


def digest(path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def one_line(err: str) -> str:
    """The single stderr line of a clean failure (no traceback)."""
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: "), err
    assert "Traceback" not in err
    return lines[0]


def enospc(*args, **kwargs):
    raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))


@pytest.fixture
def full_disk(monkeypatch):
    """Every fsync of an atomic write fails as on a full disk (the data never lands)."""
    monkeypatch.setattr(files.os, "fsync", enospc)


@pytest.fixture(scope="module")
def short_run():
    """A 0.3 s C2 run on the fast engine (for the netCDF writer)."""
    from eha_analysis.simulation.run import simulate

    return simulate(Config(), "C2", engine="fast", duration=0.3)


# ----------------------------------------------------------------------------- check_output
def test_check_output_refuses_each_bad_path_in_one_line(tmp_path):
    (tmp_path / "afile").write_text("x")
    (tmp_path / "run.nc").mkdir()
    (tmp_path / "study").mkdir()
    (tmp_path / "study" / "table2.json").mkdir()
    cases = [
        (tmp_path / "afile" / "r.nc", "file", (), "afile is a file, not a directory"),
        (tmp_path / "afile" / "a" / "b" / "r.nc", "file", (), "afile is a file, not a directory"),
        (tmp_path / "run.nc", "file", (), "is a directory (a file is needed"),
        (tmp_path / "afile", "dir", (), "is a file, not a directory (a directory is needed)"),
        (tmp_path / "afile" / "sub", "dir", (), "afile is a file, not a directory"),
        (tmp_path / "study", "dir", ("table2.json",), "table2.json is a directory where the "
                                                      "command writes a file"),
        ("", "dir", (), "empty path"),
    ]
    for path, kind, names, problem in cases:
        with pytest.raises(ParameterError) as info:
            check_output(path, kind, names=names)
        msg = str(info.value)
        assert msg.startswith(f"--out {path}") and problem in msg and "\n" not in msg, msg
    # nothing was created by the checks, and good paths pass
    assert sorted(p.name for p in tmp_path.iterdir()) == ["afile", "run.nc", "study"]
    assert check_output(tmp_path / "new" / "deeper" / "r.nc") == tmp_path / "new/deeper/r.nc"
    assert check_output(tmp_path / "new" / "dir", "dir") == tmp_path / "new" / "dir"
    assert not (tmp_path / "new").exists()


def _root_ignores_chmod(directory: Path) -> bool:
    try:
        (directory / "probe").write_text("x")
    except PermissionError:
        return False
    (directory / "probe").unlink()
    return True


READ_ONLY_CLI = textwrap.dedent("""
    import sys
    from eha_analysis.cli import main
    sys.exit(main(["simulate", "--controller", "C2", "--engine", "fast", "--duration", "0.3",
                   "--out", sys.argv[1]]))
""")


def test_a_read_only_directory_is_refused_before_the_run(tmp_path):
    """chmod 555 on the directory; as root (where it does not stop writes) the command runs
    as user nobody (setpriv), or the test is skipped."""
    import tempfile

    base = Path(tempfile.mkdtemp(prefix="eha-ro-", dir="/tmp"))  # reachable by nobody
    try:
        base.chmod(0o755)
        ro = base / "ro"
        ro.mkdir()
        (ro / "old.nc").write_bytes(b"previous")
        (ro / "old.nc").chmod(0o666)  # the file writable: the directory is what refuses
        ro.chmod(0o555)
        out = ro / "old.nc"
        if not _root_ignores_chmod(ro):
            with pytest.raises(ParameterError, match=r"--out .*ro/old\.nc: cannot create "
                                                     r"files in .*ro \(Permission denied\)"):
                check_output(out)
            return
        setpriv = shutil.which("setpriv")
        if setpriv is None:
            pytest.skip("running as root, where chmod 555 does not stop writes, and no "
                        "setpriv(1) to run as another user")
        as_nobody = [setpriv, "--reuid=65534", "--regid=65534", "--clear-groups", sys.executable]
        probe = subprocess.run([*as_nobody, "-c", "import eha_analysis"], capture_output=True,
                               text=True, cwd="/", timeout=120)
        if probe.returncode != 0:  # e.g. a clone inside a mode-700 mktemp directory (CI)
            pytest.skip("user nobody cannot import the package here: "
                        + (probe.stderr.strip().splitlines() or ["?"])[-1])
        script = base / "cli.py"
        script.write_text(READ_ONLY_CLI)
        p = subprocess.run([setpriv, "--reuid=65534", "--regid=65534", "--clear-groups",
                            sys.executable, str(script), str(out)], capture_output=True,
                           text=True, cwd=ROOT, timeout=300,
                           # refused before any run: nothing to compile, no cache to write
                           env={**os.environ, "EHA_NO_JIT": "1", "HOME": str(base)})
        if "Permission denied" in p.stderr and "cli.py" in p.stderr:
            pytest.skip(f"user nobody cannot run the interpreter: {p.stderr.strip()}")
        assert p.returncode == 2, p.stderr
        line = one_line(p.stderr)
        assert line == (f"error: --out {out}: cannot create files in {ro} (Permission "
                        "denied)"), line
        assert p.stdout == "" and out.read_bytes() == b"previous"
        assert sorted(q.name for q in ro.iterdir()) == ["old.nc"]
    finally:
        for q in (base, base / "ro"):
            if q.exists():
                q.chmod(0o755)
        shutil.rmtree(base, ignore_errors=True)


def test_check_output_tries_a_file_rather_than_trusting_access(tmp_path, monkeypatch):
    """What the OS refuses (read-only file system, permissions also for root) is found by
    creating a probe file, so the check holds where os.access says yes."""
    def refuse(*a, **k):
        raise OSError(errno.EROFS, os.strerror(errno.EROFS))

    monkeypatch.setattr(files.tempfile, "mkstemp", refuse)
    with pytest.raises(ParameterError, match="cannot create files in .*Read-only file system"):
        check_output(tmp_path / "r.nc")


# ----------------------------------------------------------------------------- atomic writes
def test_full_disk_keeps_the_previous_file_and_leaves_no_temporary(tmp_path, full_disk):
    path = tmp_path / "x.json"
    path.write_text('{"old": 1}\n')
    before = digest(path)
    with pytest.raises(OutputError) as info:
        files.write_json(path, {"new": 2})
    assert str(info.value) == (f"cannot write {path}: No space left on device (the previous "
                               "file, if any, is unchanged)")
    assert info.value.errno == errno.ENOSPC and isinstance(info.value, OSError)
    assert digest(path) == before and [p.name for p in tmp_path.iterdir()] == ["x.json"]


def test_written_files_get_the_usual_mode_not_the_temporary_files(tmp_path):
    mask = os.umask(0o022)
    os.umask(mask)
    new = files.write_text(tmp_path / "new.txt", "x")
    assert new.stat().st_mode & 0o777 == 0o666 & ~mask  # not mkstemp's 0o600
    new.chmod(0o640)
    files.write_text(new, "y")
    assert new.stat().st_mode & 0o777 == 0o640  # a replaced file keeps its mode


def test_failed_replace_keeps_the_previous_file(tmp_path, monkeypatch):
    path = tmp_path / "x.txt"
    path.write_text("old")

    def busy(src, dst):
        raise OSError(errno.EBUSY, os.strerror(errno.EBUSY))

    monkeypatch.setattr(files.os, "replace", busy)
    with pytest.raises(OutputError, match="cannot write .*x.txt: Device or resource busy"):
        files.write_text(path, "new")
    assert path.read_text() == "old" and [p.name for p in tmp_path.iterdir()] == ["x.txt"]


def test_no_direct_writes_left_in_the_package():
    """Every file goes through infra.files (an audit, kept): no open(..., "w"),
    write_text/write_bytes, savefig to a path or to_netcdf to a path outside it."""
    import re

    pattern = re.compile(r"""open\([^)]*['"][wa]b?['"]|\.write_text\(|\.write_bytes\(|"""
                         r"""(savefig|savemat|np\.savez?)\((?!buf)|to_netcdf\((?!engine)""")
    allowed = {"infra/files.py", "infra/gencache.py",  # the writer; a probe of a cache dir
               "export/fmu/build.py",  # files of the FMU's build directory, zipped and written atomically
               # writes only into the report's build directory, published all-or-nothing
               # (not yet through infra.files: reported to its owner)
               "report/notebooks.py",
               "analysis/montecarlo/runs.py",  # runs.jsonl: appended line by line, by design
               "cli/__init__.py"}  # stdout to /dev/null after a broken pipe
    found = []
    for path in sorted((ROOT / "eha_analysis").rglob("*.py")):
        rel = path.relative_to(ROOT / "eha_analysis").as_posix()
        for i, line in enumerate(path.read_text().splitlines(), 1):
            code = line.split("#", 1)[0]
            if pattern.search(code) and rel not in allowed and ">>>" not in line:
                found.append(f"{rel}:{i}: {line.strip()}")
    assert found == []


# ----------------------------------------------------------------------------- netCDF
def test_run_file_on_a_full_disk_is_one_error_and_the_old_file_intact(tmp_path, short_run,
                                                                     full_disk):
    old = tmp_path / "old.nc"
    old.write_bytes(b"previous run file")
    with pytest.raises(OutputError, match=r"cannot write .*old\.nc: No space left on device"):
        short_run.save(old)
    assert old.read_bytes() == b"previous run file"
    assert [p.name for p in tmp_path.iterdir()] == ["old.nc"]  # no 0-byte or temporary file


def test_an_oserror_from_inside_h5py_is_one_error(tmp_path, short_run, monkeypatch):
    import xarray as xr

    old = tmp_path / "old.nc"
    short_run.save(old)
    before = digest(old)
    monkeypatch.setattr(xr.Dataset, "to_netcdf", enospc)
    with pytest.raises(OutputError, match="No space left on device"):
        short_run.save(old)
    assert digest(old) == before and [p.name for p in tmp_path.iterdir()] == ["old.nc"]


def test_run_file_round_trips_after_the_in_memory_write(tmp_path, short_run):
    from eha_analysis.simulation.results import RunResult

    path = short_run.save(tmp_path / "r.nc")
    back = RunResult.load(path)
    assert back.metrics() == short_run.metrics()
    assert (back.time == short_run.time).all()


def test_simulate_on_a_full_disk_exits_2_in_one_line(tmp_path, run_cli, monkeypatch):
    old = tmp_path / "old.nc"
    code, _, err = run_cli("simulate", "--controller", "C2", "--engine", "fast",
                           "--duration", 0.3, "--out", old)
    assert code == 0, err
    before = digest(old)
    monkeypatch.setattr(files.os, "fsync", enospc)
    code, out, err = run_cli("simulate", "--controller", "C2", "--engine", "fast",
                             "--duration", 0.5, "--out", old)
    assert code == 2 and out == ""
    assert "No space left on device" in one_line(err)
    assert digest(old) == before and [p.name for p in tmp_path.iterdir()] == ["old.nc"]


def test_study_files_on_a_full_disk_are_one_error_and_all_kept(tmp_path, run_cli,
                                                               monkeypatch):
    """linearize --out writes JSON, MATLAB and figure files: on a full disk the command
    stops at the first with one line, and every file of the previous call is unchanged."""
    out = tmp_path / "lin"
    code, _, err = run_cli("linearize", "--position", "0.15", "--out", out)
    assert code == 0, err
    before = {p.name: digest(p) for p in out.iterdir()}
    assert "linearization.json" in before and len(before) >= 3
    monkeypatch.setattr(files.os, "fsync", enospc)
    code, stdout, err = run_cli("linearize", "--position", "0.2", "--out", out)
    assert code == 2 and "No space left on device" in one_line(err)
    assert {p.name: digest(p) for p in out.iterdir()} == before


@pytest.mark.parametrize("when", ["at the start", "during the build"])
def test_report_on_a_full_disk_is_one_line_and_the_previous_report_intact(when, tmp_path,
                                                                         monkeypatch, run_cli):
    before = _previous_report(tmp_path)

    def disk_fills(ctx):  # the section's own files still land, everything after fails
        blocks = _ok(ctx)
        ctx.save_json("a_numbers", {"x": 1})
        monkeypatch.setattr(files.os, "fsync", enospc)
        return blocks

    monkeypatch.setattr(builder, "SECTIONS", [_spec("a", disk_fills)])
    if when == "at the start":
        monkeypatch.setattr(files.os, "fsync", enospc)
    code, _, err = run_cli("report", "--quick", "--out", tmp_path)
    assert code == 2 and "Traceback" not in err
    line = err.strip().splitlines()[-1]  # after the progress lines
    assert line.startswith(f"error: cannot write {tmp_path}") or \
        line.startswith(f"error: cannot write the report in {tmp_path}: No space left on "
                        "device (writing results/"), line
    assert "No space left on device" in line and "unchanged" in line
    assert _snapshot(tmp_path) == before and _dot_dirs(tmp_path) == []
    assert not (tmp_path / builder.FAILED_DIR).exists()


SMALL_DISK = textwrap.dedent("""
    import hashlib, json, os, subprocess, sys
    d = sys.argv[1]
    subprocess.run(["mount", "-t", "tmpfs", "-o", "size=320k", "tmpfs", d], check=True)
    from eha_analysis.cli import main
    first = main(["simulate", "--controller", "C2", "--engine", "fast", "--duration", "0.3",
                  "--out", d + "/old.nc"])
    sha = lambda p: hashlib.sha256(open(p, "rb").read()).hexdigest()
    before = sha(d + "/old.nc")
    second = main(["simulate", "--controller", "C2", "--engine", "fast", "--duration", "2",
                   "--out", d + "/old.nc"])
    print(json.dumps({"first": first, "second": second, "same": sha(d + "/old.nc") == before,
                      "files": sorted(os.listdir(d))}))
""")


def test_simulate_on_a_real_full_tmpfs(tmp_path):
    """A real full disk: a tmpfs of 320 kB in a private mount namespace (nothing mounted
    outside this test's process); skipped where user namespaces or tmpfs are not allowed."""
    unshare = shutil.which("unshare")
    if unshare is None:
        pytest.skip("no unshare(1) on this machine")
    probe = subprocess.run([unshare, "--user", "--map-root-user", "--mount", "sh", "-c",
                            f"mount -t tmpfs -o size=64k tmpfs {tmp_path}"],
                           capture_output=True, text=True)
    if probe.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs in a user namespace: {probe.stderr.strip()}")
    mnt = tmp_path / "mnt"
    mnt.mkdir()
    script = tmp_path / "small_disk.py"
    script.write_text(SMALL_DISK)
    p = subprocess.run([unshare, "--user", "--map-root-user", "--mount", sys.executable,
                        str(script), str(mnt)], capture_output=True, text=True, cwd=ROOT,
                       timeout=300)
    assert p.returncode == 0, p.stderr
    res = json.loads(p.stdout.strip().splitlines()[-1])
    assert res["first"] == 0 and res["second"] == 2 and res["same"], res
    assert res["files"] == ["old.nc"]  # no torn, empty or temporary file
    line = one_line(p.stderr)
    assert "old.nc: No space left on device" in line
    assert p.returncode != 139


# ----------------------------------------------------------------------------- every --out
def _no_work(monkeypatch):
    """Make any closed-loop run fail loudly: the checks must come before the work."""
    from eha_analysis.simulation import run

    def work(*a, **k):
        raise AssertionError("work started before --out was checked")

    monkeypatch.setattr(run, "simulator", lambda *a, **k: work)
    monkeypatch.setattr(run, "simulate", work)


COMMANDS = [  # (command and options before --out, kind of --out)
    (("simulate", "--controller", "C2"), "file"),
    (("table2",), "dir"),
    (("figures",), "dir"),
    (("linearize", "--position", "0.15"), "dir"),
    (("margins",), "dir"),
    (("theorem1",), "dir"),
    (("theorem2",), "dir"),
    (("observer-poles", "--alpha1", "10", "--alpha2", "20", "--eps", "0.05"), "dir"),
    (("sensitivity", "--param", "K_x", "--values", "3100", "--workers", "1"), "dir"),
    (("montecarlo", "--controller", "C2", "--n", "2", "--workers", "1"), "dir"),
    (("calibrate", "--fit", "D_p=1e-8:1e-5", "--cells", "C4.e_max"), "dir"),
    (("report", "--quick"), "dir"),
]


@pytest.mark.parametrize("argv, kind", COMMANDS, ids=[c[0][0] for c in COMMANDS])
def test_every_out_is_checked_before_any_work(argv, kind, tmp_path, run_cli, monkeypatch):
    _no_work(monkeypatch)
    blocker = tmp_path / "afile"
    blocker.write_text("keep me")
    named = tmp_path / ("run.nc" if kind == "file" else "out")
    if kind == "file":
        named.mkdir()  # a directory named like the file
    else:
        named.write_text("keep me too")  # an existing file where a directory is needed
    target = "run.nc" if kind == "file" else "out"
    for out, problem in [(blocker / target, "afile is a file, not a directory"),
                         (named, "is a directory (a file is needed" if kind == "file"
                          else "is a file, not a directory")]:
        code, stdout, err = run_cli(*argv, "--out", out)
        assert code == 2, err
        line = one_line(err)
        assert line.startswith(f"error: --out {out}: ") and problem in line, line
    assert blocker.read_text() == "keep me"
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(["afile", named.name])


def test_export_fmu_checks_its_out(tmp_path, run_cli):
    (tmp_path / "x.fmu").mkdir()
    code, _, err = run_cli("export-fmu", "--out", tmp_path / "x.fmu")
    assert code == 2 and "x.fmu: is a directory" in one_line(err)


def test_table2_refuses_a_directory_in_place_of_one_of_its_files(tmp_path, run_cli,
                                                                 monkeypatch):
    _no_work(monkeypatch)
    (tmp_path / "run_C4.nc").mkdir()
    code, _, err = run_cli("table2", "--out", tmp_path)
    assert code == 2
    assert "run_C4.nc is a directory where the command writes a file" in one_line(err)


# ----------------------------------------------------------------------------- report
def _spec(sid, fn):
    return SectionSpec(sid, sid.title(), fn)


def _ok(ctx):
    return [Text("fine"), Table("t_ok", "A table.", ["a", "b"], [[1, 2.5]])]


def _internal_bug(ctx):
    rate = None
    return [Text(f"{1.0 / rate}")]  # TypeError: float / NoneType


def _previous_report(out: Path) -> dict:
    """A report a previous build wrote (with the manifest a build writes)."""
    (out / "results").mkdir(parents=True)
    (out / "eha_report.html").write_text("OLD HTML")
    (out / "eha_report.pdf").write_bytes(b"%PDF old")
    (out / "results" / "old.csv").write_text("old")
    builder.write_manifest(out)
    return _snapshot(out)


def _snapshot(out: Path) -> dict:
    """Every file of the report in ``out`` (not failed-build, not dot names): digests."""
    snap = {}
    for p in sorted(out.rglob("*")):
        rel = p.relative_to(out)
        if p.is_file() and rel.parts[0] != builder.FAILED_DIR and not rel.name.startswith("."):
            snap[rel.as_posix()] = digest(p)
    return snap


def _dot_dirs(out: Path) -> list:
    return sorted(p.name for p in out.iterdir() if p.name.startswith((".build-", ".old-")))


def test_failed_sections_keep_the_previous_report_and_go_beside_it(tmp_path):
    before = _previous_report(tmp_path)
    res = build_report(Config(), tmp_path, progress=False,
                       specs=[_spec("a", _ok), _spec("bug", _internal_bug)])
    assert not res.ok and not res.published
    assert _snapshot(tmp_path) == before and _dot_dirs(tmp_path) == []
    failed = tmp_path / builder.FAILED_DIR
    assert res.out == failed and res.target == tmp_path
    assert res.files["html"] == failed / "eha_report.html"
    assert (failed / "eha_report.pdf").read_bytes().startswith(b"%PDF-")
    assert (failed / "results" / "t_ok.csv").exists() and not (failed / ".owner.json").exists()
    assert failed.stat().st_mode & 0o777 == (tmp_path / "results").stat().st_mode & 0o777
    note = (failed / builder.FAILED_NOTE).read_text()
    assert "1 section(s) failed" in note and "- bug (Bug): internal error (TypeError" in note
    # the internal TypeError is a clear headline in the failed section, with where it was
    err = res.failed[0].error
    head = err.splitlines()[0]
    assert head.startswith("internal error (TypeError at ") and "test_outputs.py:" in head
    assert "unsupported operand type(s) for /: 'float' and 'NoneType'" in head
    assert "a defect of the workbench, not of the input" in head
    assert "Traceback" in err  # the frames follow, for the developer
    page = (failed / "eha_report.html").read_text()
    assert "internal error (TypeError at" in page

    # the next complete build replaces the report and removes failed-build/
    res2 = build_report(Config(), tmp_path, progress=False, specs=[_spec("a", _ok)])
    assert res2.ok and res2.published and res2.out == tmp_path
    assert not failed.exists() and not (tmp_path / "results" / "old.csv").exists()
    assert (tmp_path / "eha_report.html").read_text() != "OLD HTML"
    assert _dot_dirs(tmp_path) == []


def test_an_internal_error_in_a_shared_computation_names_its_origin(tmp_path):
    """Two sections use one failing shared computation (Context.cached): each failed
    section says which computation, the original exception, and where it was raised."""
    def uses_shared(ctx):
        return ctx.cached("rates", lambda: [_internal_bug(ctx)])

    res = build_report(Config(), tmp_path, progress=False,
                       specs=[_spec("one", uses_shared), _spec("two", uses_shared)])
    for sec in res.failed:
        head = sec.error.splitlines()[0]
        assert head.startswith("internal error (TypeError at "), head
        assert "test_outputs.py:" in head and "in _internal_bug" in head
        assert ("shared computation 'rates' failed: TypeError: unsupported operand type(s) "
                "for /: 'float' and 'NoneType'") in head
    assert [s.id for s in res.failed] == ["one", "two"]


def test_report_help_text(capsys):
    from eha_analysis.cli import main

    with pytest.raises(SystemExit):
        main(["report", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "previous report is replaced only when the new one is complete" in text
    assert "failed-build/" in text and "FAILED.txt" in text


def test_a_crash_inside_publish_leaves_the_previous_report_whole(tmp_path, monkeypatch):
    before = _previous_report(tmp_path)
    real = os.rename
    calls = []

    def crash_on_third_move_in(src, dst):
        if Path(src).parent.name.startswith(".build-") and Path(dst).parent == tmp_path:
            calls.append(Path(dst).name)
            if len(calls) == 3:  # two new files are in, the third and results/ are not
                raise OSError(errno.EIO, os.strerror(errno.EIO))
        return real(src, dst)

    monkeypatch.setattr(builder.os, "rename", crash_on_third_move_in)
    with pytest.raises(OutputError, match=r"cannot publish the report in .*: Input/output "
                                          r"error \(the previous report is unchanged\)"):
        build_report(Config(), tmp_path, progress=False, specs=[_spec("a", _ok)])
    assert len(calls) == 3
    assert _snapshot(tmp_path) == before  # no new results/ beside the old HTML/PDF
    assert _dot_dirs(tmp_path) == []


def test_a_publish_killed_halfway_is_rolled_back_by_the_next_build(tmp_path):
    """The state a kill between the moves leaves: old HTML and results aside, the new
    results in, the journal of a dead process. The next build restores, then publishes."""
    before = _previous_report(tmp_path)
    dead = subprocess.Popen(["true"])
    dead.wait()
    build = tmp_path / f".build-{dead.pid}-abc"
    (build / "results").mkdir(parents=True)
    (build / "eha_report.pdf").write_bytes(b"%PDF new")
    (build / ".owner.json").write_text(json.dumps({"pid": dead.pid}))
    aside = tmp_path / f".old-{dead.pid}-1"
    aside.mkdir()
    items = ["eha_report.html", "eha_report.pdf", "results"]
    (aside / ".journal.json").write_text(json.dumps({"pid": dead.pid, "build": build.name,
                                                     "items": items, "had": items,
                                                     "state": "moving"}))
    for name in ("eha_report.html", "results"):  # moved aside ...
        os.rename(tmp_path / name, aside / name)
    (tmp_path / "results").mkdir()  # ... and the new results moved in
    (tmp_path / "results" / "new.csv").write_text("new")

    removed = builder.clean_stale(tmp_path)
    assert sorted(removed) == sorted([build.name, aside.name])
    assert _snapshot(tmp_path) == before and _dot_dirs(tmp_path) == []


def test_stale_build_folders_are_removed_but_not_a_running_build(tmp_path):
    dead = subprocess.Popen(["true"])
    dead.wait()
    alive = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        for name, owner in [(f".build-{dead.pid}-a", {"pid": dead.pid}),
                            (f".build-{alive.pid}-b", {"pid": alive.pid})]:
            (tmp_path / name / "results").mkdir(parents=True)
            (tmp_path / name / "results" / "x.svg").write_bytes(b"x" * 1000)
            (tmp_path / name / ".owner.json").write_text(json.dumps(owner))
        legacy_old = tmp_path / ".build-legacy1"  # an older builder's, untouched for 2 h
        legacy_new = tmp_path / ".build-legacy2"  # one being written now
        for d in (legacy_old, legacy_new):
            (d / "results").mkdir(parents=True)
            (d / "results" / "t.csv").write_text("a")
        two_hours_ago = time.time() - 7200
        for p in [legacy_old, legacy_old / "results", legacy_old / "results" / "t.csv"]:
            os.utime(p, (two_hours_ago, two_hours_ago))
        res = build_report(Config(), tmp_path, progress=False, specs=[_spec("a", _ok)])
        assert res.ok
        assert sorted(res.removed_stale) == sorted([f".build-{dead.pid}-a", ".build-legacy1"])
        assert _dot_dirs(tmp_path) == sorted([f".build-{alive.pid}-b", ".build-legacy2"])
    finally:
        alive.kill()
        alive.wait()


def test_aside_folders_of_dead_processes_are_put_back_or_removed(tmp_path):
    dead = subprocess.Popen(["true"])
    dead.wait()
    alive = os.getpid()
    moved = tmp_path / f".old-failed-build-{dead.pid}-1"  # killed between its two renames
    (moved / "results").mkdir(parents=True)
    (moved / "FAILED.txt").write_text("earlier failure")
    no_journal = tmp_path / f".old-{dead.pid}-2"  # a publish killed before its journal
    no_journal.mkdir()
    running = tmp_path / f".old-results-{alive}-3"  # this process's: not touched
    running.mkdir()
    removed = builder.clean_stale(tmp_path)
    assert sorted(removed) == sorted([moved.name, no_journal.name])
    assert (tmp_path / "failed-build" / "FAILED.txt").read_text() == "earlier failure"
    assert _dot_dirs(tmp_path) == [running.name]


def test_report_out_is_checked_before_the_build(tmp_path):
    (tmp_path / "eha_report.html").mkdir()
    with pytest.raises(ParameterError, match="eha_report.html is a directory where the "
                                             "command writes a file"):
        build_report(Config(), tmp_path, progress=False, specs=[_spec("a", _ok)])
    assert _dot_dirs(tmp_path) == []


# ----------------------------------------------------------------------------- Dask
def _serve(reply: bytes | None):
    """A TCP server on 127.0.0.1 that accepts and sends ``reply`` (None: stays silent)."""
    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen(8)
    conns = []

    def loop():
        while True:
            try:
                c, _ = srv.accept()
            except OSError:
                return
            conns.append(c)
            if reply is not None:
                try:
                    c.sendall(reply)
                except OSError:
                    pass

    threading.Thread(target=loop, daemon=True).start()
    return srv, conns


def _free_port() -> int:
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


@pytest.mark.parametrize("reply", [None, b"\xff" * 64], ids=["silent", "garbage"])
def test_dask_address_that_is_no_scheduler_is_one_clean_error(reply, capfd):
    pytest.importorskip("distributed")
    from eha_analysis.infra.parallel import DaskExecutor

    srv, conns = _serve(reply)
    address = f"tcp://127.0.0.1:{srv.getsockname()[1]}"
    try:
        with pytest.raises(ParameterError, match=r"--dask-scheduler tcp://127\.0\.0\.1:\d+: "
                                                 r"does not answer as a Dask scheduler"):
            DaskExecutor(address, timeout=0.5)
    finally:
        srv.close()
        for c in conns:
            c.close()
    gc.collect()
    assert "Traceback" not in capfd.readouterr().err


@pytest.mark.parametrize("address, problem", [
    ("notaurl::::", "not a scheduler address"),
    ("tcp://localhost", "not a scheduler address (missing port number"),
    ("tcp://127.0.0.1:99999", "port 99999 outside 1-65535"),
    (None, "connection refused (no scheduler listening on 127.0.0.1:"),
])
def test_dask_malformed_or_closed_address_fails_at_once(address, problem, capfd):
    pytest.importorskip("distributed")
    from eha_analysis.cli import main

    address = address or f"tcp://127.0.0.1:{_free_port()}"
    code = main(["sensitivity", "--param", "K_x", "--values", "3100", "--dask-scheduler",
                 address])
    gc.collect()  # a half-built Client would print its __del__ traceback here
    err = capfd.readouterr().err
    assert code == 2 and problem in one_line(err), err
    assert "Client.__del__" not in err


def test_half_built_dask_client_is_discarded_without_traceback(monkeypatch, capfd):
    """Should the address checks pass and the Client still fail (e.g. a scheduler that
    goes away in between), its __del__ neither waits nor prints."""
    pytest.importorskip("distributed")
    from eha_analysis.infra import parallel

    monkeypatch.setattr(parallel, "_check_dask_address", lambda address, timeout: None)
    srv, conns = _serve(b"\xff" * 64)
    try:
        with pytest.raises(ParameterError, match="cannot connect within 0.5 s"):
            parallel.DaskExecutor(f"tcp://127.0.0.1:{srv.getsockname()[1]}", timeout=0.5)
        gc.collect()
    finally:
        srv.close()
        for c in conns:
            c.close()
    err = capfd.readouterr().err
    assert "Client.__del__" not in err and "Traceback" not in err


# ----------------------------------------------------------------------------- ownership
def test_report_out_deletes_a_results_folder_the_user_had(run_cli, tmp_path):
    # report --out DIR removed DIR/results of the user's (their files gone, exit 0)
    mine = tmp_path / "results" / "my_measurements.csv"
    mine.parent.mkdir()
    mine.write_text("t,x\n0,0\n")
    line = one_line_error(run_cli("report", "--quick", "--out", tmp_path),
                          f"{tmp_path / 'results'} is not a report this command wrote",
                          "results/my_measurements.csv", "nothing was changed")
    assert "move it away" in line
    assert mine.read_text() == "t,x\n0,0\n" and sorted(os.listdir(tmp_path)) == ["results"]


def test_a_file_added_to_a_built_report_is_not_replaced(tmp_path):
    res = build_report(Config(), tmp_path, progress=False, specs=[_spec("a", _ok)])
    assert res.ok and (tmp_path / builder.MANIFEST).is_file()
    note = tmp_path / "results" / "notes.txt"  # the user's, in the report's folder
    note.write_text("mine")
    with pytest.raises(OutputError, match="results/notes.txt is in no build's"):
        build_report(Config(), tmp_path, progress=False, specs=[_spec("a", _ok)])
    assert note.read_text() == "mine" and _dot_dirs(tmp_path) == []
    note.unlink()
    again = build_report(Config(), tmp_path, progress=False, specs=[_spec("a", _ok)])
    assert again.ok and again.published  # its own previous report is replaced


def test_user_folder_in_the_way_at_publish_is_refused(tmp_path, monkeypatch):
    # something of the user's appearing during the build: checked again before publishing
    def appear(ctx):
        (tmp_path / "notebooks").mkdir()
        (tmp_path / "notebooks" / "analysis.ipynb").write_text("{}")
        return [Text("fine")]

    real = builder.build_sections

    def with_notebooks(ctx, specs=None, workers=None):
        (ctx.out / "notebooks").mkdir()  # the build publishes notebooks/ too
        (ctx.out / "notebooks" / "x.html").write_text("x")
        return real(ctx, specs, workers)

    monkeypatch.setattr(builder, "build_sections", with_notebooks)
    with pytest.raises(OutputError, match="notebooks is not a report this command wrote"):
        build_report(Config(), tmp_path, progress=False, specs=[_spec("a", appear)])
    assert (tmp_path / "notebooks" / "analysis.ipynb").read_text() == "{}"
    assert _dot_dirs(tmp_path) == []


def test_report_from_before_manifests_is_replaced_and_a_users_failed_build_kept(tmp_path):
    (tmp_path / "results").mkdir()
    (tmp_path / "results" / "sections.json").write_text(json.dumps([{"id": "a"}]))
    (tmp_path / "eha_report.html").write_text("OLD")
    theirs = tmp_path / builder.FAILED_DIR / "keep.txt"
    theirs.parent.mkdir()
    theirs.write_text("mine")
    with pytest.raises(OutputError, match="failed-build is not a report"):
        build_report(Config(), tmp_path, progress=False, specs=[_spec("a", _ok)])
    theirs.rename(tmp_path / "keep.txt")
    (tmp_path / builder.FAILED_DIR).rmdir()
    res = build_report(Config(), tmp_path, progress=False, specs=[_spec("a", _ok)])
    assert res.ok and (tmp_path / "eha_report.html").read_text() != "OLD"


def test_full_disk_figures_leave_a_mix_of_new_and_old(run_cli, tmp_path, monkeypatch):
    out = tmp_path / "figs"
    code, _, err = run_cli("figures", "--out", out, "--engine", "fast", "--duration", "0.5")
    assert code == 0, err
    before = {p.name: digest(p) for p in out.iterdir()}
    assert len(before) >= 10
    real, count = files.os.fsync, []

    def fills_up(fd):  # the disk fills after three more files
        count.append(fd)
        if len(count) > 3:
            enospc()
        return real(fd)

    monkeypatch.setattr(files.os, "fsync", fills_up)
    line = one_line(run_cli("figures", "--out", out, "--engine", "fast", "--duration",
                            "0.7")[2])
    assert "No space left on device" in line
    assert {p.name: digest(p) for p in out.iterdir()} == before  # every old figure, no .tmp


def test_every_help_text_prints_its_percent_signs_once():
    # argparse %-formats option help (there '%%' prints '%'), not a description without
    # '%(prog)': a '%%' there reaches the user as '%%'
    from eha_analysis.cli import build_parser

    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    texts = {"eha-analysis": parser.format_help()}
    texts.update({name: p.format_help() for name, p in sub.choices.items()})
    assert len(texts) > 15
    doubled = {name: text[text.index("%%") - 40:text.index("%%") + 10]
               for name, text in texts.items() if "%%" in text}
    assert not doubled
