"""Monte Carlo study integrity: study identity, damaged rows, the
lock, the plan line and the size guard. Each test replays one measured defect.

Runs here are a fake ``MonteCarloStudy.run`` that records the indices it runs (no simulation):
the file handling is what is tested, and rerun counts are exact.
"""

import json
import os
import socket
import subprocess
import sys
import threading
import time

import pytest

from eha_analysis.analysis import montecarlo as mc
from eha_analysis.analysis.montecarlo import plan as mc_plan
from eha_analysis.analysis.montecarlo import spec as mc_spec
from eha_analysis.simulation import engine
from eha_analysis.infra.errors import ParameterError

N = 40


@pytest.fixture
def calls(monkeypatch):
    """Indices run, in order; MonteCarloStudy.run replaced by a deterministic fake."""
    record = []

    def fake_run(self, i):
        record.append(int(i))
        params, sseed = self.sample(i)
        return {"i": int(i), "params": params, "sensor_seed": sseed, "status": "ok",
                "e_max_m": 0.01 + 1e-4 * params["plant.C_i"] / 2.4e-11,
                "e_1_m_s": 0.1 + i * 1e-3, "e_s_m": 1e-3}

    monkeypatch.setattr(mc.MonteCarloStudy, "run", fake_run)
    # a task's runs through run (which a test may replace in turn), not a lock-step batch
    monkeypatch.setattr(mc.MonteCarloStudy, "runs",
                        lambda self, indices: [self.run(i) for i in indices])
    monkeypatch.setattr(engine, "warmup", lambda: 0.0)
    return record


def spec(n=N, seed=3):
    return mc.MonteCarloStudy.with_distributions("C4", n=n, seed=seed, duration=1.5)


def study(out, calls, n=N, seed=3, **kw):
    """Run a study; returns (summary, the indices run by this call, the log lines)."""
    log = []
    kw.setdefault("workers", 1)
    start = len(calls)
    s = mc.montecarlo(spec(n, seed), out, progress=False, log=log.append, **kw)
    return s, sorted(calls[start:]), log


def lines(out):
    return (out / mc.RUNS_FILE).read_bytes().splitlines(keepends=True)


def set_lines(out, new):
    (out / mc.RUNS_FILE).write_bytes(b"".join(new))


def rows(out):
    return [r for _, r in sorted(mc.read_rows(out / mc.RUNS_FILE).items())]


def stats(summary):
    return {k: v for k, v in summary.items() if k not in ("timing", "figures")}


@pytest.fixture
def full(tmp_path, calls):
    """An uninterrupted study of N runs (the reference) and its directory."""
    s, _, _ = study(tmp_path / "full", calls)
    return s, tmp_path / "full"


def copy_study(src, dst):
    dst.mkdir()
    for name in (mc.STUDY_FILE, mc.RUNS_FILE):
        (dst / name).write_bytes((src / name).read_bytes())
    return dst


# ----------------------------------------------------------------------------- damaged rows
def _garbage(line, row):
    return b'{"i": 7, "params": {"plant.B_m": 18#@!\n'


def _no_index(line, row):
    return (json.dumps({k: v for k, v in row.items() if k != "i"}) + "\n").encode()


def _nan(line, row):
    return (json.dumps({**row, "e_max_m": float("nan")}) + "\n").encode()


def _out_of_range(line, row):
    return (json.dumps({**row, "i": 999}) + "\n").encode()


def _not_integer(line, row):
    return (json.dumps({**row, "i": "seven"}) + "\n").encode()


def _other_study(line, row):
    return (json.dumps({**row, "study": "0123456789abcdef"}) + "\n").encode()


def _ok_without_metric(line, row):
    return (json.dumps({**row, "e_s_m": None}) + "\n").encode()


@pytest.mark.parametrize("damage, reason", [
    (_garbage, "invalid JSON"),
    (_no_index, "no run index 'i'"),
    (_nan, "non-finite value NaN"),
    (_out_of_range, "run index 999 out of range 0..39"),
    (_not_integer, "run index \"seven\" is not a whole number"),
    (_other_study, "a row of another study"),
    (_ok_without_metric, "e_s_m = null: a finite number is needed"),
])
def test_damaged_middle_line_only_that_run_is_rerun(tmp_path, calls, full, damage, reason):
    ref, ref_dir = full
    out = copy_study(ref_dir, tmp_path / "part")
    old = lines(out)
    k = 17  # line 18 of 40
    victim = json.loads(old[k])
    set_lines(out, old[:k] + [damage(old[k], victim)] + old[k + 1:])

    s, rerun, log = study(out, calls, resume=True)
    assert rerun == [victim["i"]]  # only the damaged run; the 22 good rows after it are kept
    assert s["timing"]["runs_this_call"] == 1
    warn = [ln for ln in log if ln.startswith("warning:")]
    assert f"{out / mc.RUNS_FILE} line {k + 1}: {reason}" in warn[0]
    assert "(line 18)" in warn[-1] and mc.REJECTED_FILE in warn[-1]
    assert rows(out) == rows(ref_dir) and stats(s) == stats(ref)
    assert (out / mc.REJECTED_FILE).read_bytes() == damage(old[k], victim)
    assert len(lines(out)) == N  # the file is clean again: a second resume finds nothing
    s2, rerun2, log2 = study(out, calls, resume=True)
    assert rerun2 == [] and not [ln for ln in log2 if ln.startswith("warning:")]


def test_duplicate_index_reported_on_both_lines_and_rerun_once(tmp_path, calls, full):
    ref, ref_dir = full
    out = copy_study(ref_dir, tmp_path / "part")
    old = lines(out)
    changed = json.loads(old[5])
    changed["e_max_m"] = 1.0  # the same run, a different result: which one is right?
    changed["digest"] = mc.row_digest(changed, changed["study"])  # both rows intact
    set_lines(out, old + [(json.dumps(changed) + "\n").encode()])
    s, rerun, log = study(out, calls, resume=True)
    assert rerun == [changed["i"]]
    assert any(f"line 6: duplicate run index {changed['i']} (lines 6, 41)" in ln for ln in log)
    assert any("line 41: duplicate" in ln for ln in log)
    assert rows(out) == rows(ref_dir) and stats(s) == stats(ref)


def test_torn_last_line_is_detected_and_rerun(tmp_path, calls, full):
    ref, ref_dir = full
    out = copy_study(ref_dir, tmp_path / "part")
    old = lines(out)
    last = json.loads(old[-1])
    set_lines(out, old[:-1] + [old[-1][:40]])  # killed in the middle of the write
    s, rerun, log = study(out, calls, resume=True)
    assert rerun == [last["i"]]
    assert any(f"line {N}: incomplete last line" in ln for ln in log)
    assert rows(out) == rows(ref_dir) and stats(s) == stats(ref)
    assert (out / mc.REJECTED_FILE).read_bytes() == old[-1][:40] + b"\n"


def test_many_damaged_lines_summarised(tmp_path, calls, full):
    _, ref_dir = full
    out = copy_study(ref_dir, tmp_path / "part")
    old = lines(out)
    bad = set(range(0, N, 2))
    set_lines(out, [b"not json\n" if k in bad else ln for k, ln in enumerate(old)])
    _, rerun, log = study(out, calls, resume=True)
    assert len(rerun) == len(bad)
    warn = [ln for ln in log if ln.startswith("warning:")]
    assert len(warn) == mc.MAX_DAMAGE_LINES + 1
    assert f"{len(bad)} damaged lines (lines 1, 3, 5" in warn[-1]
    assert rows(out) == rows(ref_dir)


def test_read_rows_skips_a_bad_middle_line(tmp_path, calls, full):
    _, ref_dir = full
    out = copy_study(ref_dir, tmp_path / "part")
    old = lines(out)
    set_lines(out, old[:3] + [b"{broken\n", b'{"no": "index"}\n', b"[1, 2]\n"] + old[3:])
    assert len(mc.read_rows(out / mc.RUNS_FILE)) == N  # was: 3 (stopped at the bad line)


# ----------------------------------------------------------------------------- study.json
def test_deleted_study_json_beside_rows_is_refused(tmp_path, calls, full):
    _, ref_dir = full
    out = copy_study(ref_dir, tmp_path / "part")
    (out / mc.STUDY_FILE).unlink()
    before = lines(out)
    for seed in (3, 9):  # the old seed or another one: the rows' study is unknown
        with pytest.raises(ParameterError, match=r"holds 40 rows but .*study.json is missing.*"
                                                 r"remove .*runs.jsonl"):
            study(out, calls, seed=seed, resume=True)
    assert calls[N:] == [] and lines(out) == before  # nothing ran, nothing changed
    assert not (out / mc.STUDY_FILE).exists() and not (out / mc.LOCK_FILE).exists()
    (out / mc.RUNS_FILE).unlink()  # as the message says: then the study starts again
    s, rerun, _ = study(out, calls, seed=9, resume=True)
    assert len(rerun) == N and s["seed"] == 9


def test_resume_with_another_seed_names_seed_and_both_values(tmp_path, calls, full):
    _, ref_dir = full
    out = copy_study(ref_dir, tmp_path / "part")
    with pytest.raises(ParameterError) as exc:
        study(out, calls, seed=9, resume=True)
    msg = str(exc.value)
    assert "different study: seed (study.json: 3, this run: 9)" in msg and "\n" not in msg
    assert calls[N:] == []


def test_resume_with_other_distributions_or_code_names_the_field(tmp_path, calls, full,
                                                                 monkeypatch):
    _, ref_dir = full
    out = copy_study(ref_dir, tmp_path / "part")
    other = mc.MonteCarloStudy.with_distributions("C4", n=N, seed=3, duration=1.5, table={
        "beta_e": {"dist": "uniform", "low": 6e8, "high": 8e8}})
    with pytest.raises(ParameterError, match=r"distributions.plant.beta_e.low \(study.json: "
                                             r"560000000.0, this run: 600000000.0\)"):
        mc.montecarlo(other, out, workers=1, progress=False, resume=True)
    code = dict(mc.code_version(), source_sha256="feedfacefeedface")
    monkeypatch.setattr(mc_spec, "code_version", lambda: code)
    with pytest.raises(ParameterError, match=r"code.source_sha256 \(study.json: \"[0-9a-f]{16}"
                                             r"\", this run: \"feedfacefeedface\"\)"):
        study(out, calls, resume=True)
    assert calls[N:] == []


def test_study_json_records_the_identity(tmp_path, calls, full):
    _, ref_dir = full
    doc = json.loads((ref_dir / mc.STUDY_FILE).read_text())
    ident = doc["identity"]
    assert doc["n"] == N and ident["seed"] == 3 and ident["controller"] == "C4"
    assert set(ident["distributions"]) == {d.path for d in spec().dists}
    assert ident["parameter_digest"] == spec().base.digest()
    assert set(ident["code"]) == {"eha_analysis", "source_sha256", "numpy", "numba"}
    assert doc["study_id"] == mc.study_id(ident)
    assert all(json.loads(ln)["study"] == doc["study_id"] for ln in lines(ref_dir))


@pytest.mark.parametrize("text, problem", [
    (None, "invalid JSON"),  # truncated in the middle
    ("", "empty"),
    ("[1, 2]\n", "not a JSON object"),
    ('{"n": 40}\n', "field 'identity' is missing"),
])
def test_damaged_study_json_is_a_one_line_error(tmp_path, calls, full, text, problem):
    _, ref_dir = full
    out = copy_study(ref_dir, tmp_path / "part")
    path = out / mc.STUDY_FILE
    path.write_text(path.read_text()[:120] if text is None else text)
    with pytest.raises(ParameterError) as exc:
        study(out, calls, resume=True)
    msg = str(exc.value)
    assert msg.startswith(f"{path}: ") and problem in msg and "\n" not in msg
    assert calls[N:] == []


def test_edited_study_json_is_refused(tmp_path, calls, full):
    _, ref_dir = full
    out = copy_study(ref_dir, tmp_path / "part")
    doc = json.loads((out / mc.STUDY_FILE).read_text())
    doc["identity"]["seed"] = 9  # edited to match another run's seed
    (out / mc.STUDY_FILE).write_text(json.dumps(doc))
    with pytest.raises(ParameterError, match="study_id .* does not match its identity"):
        study(out, calls, seed=9, resume=True)


def test_n_may_grow_but_not_shrink(tmp_path, calls):
    out = tmp_path / "s"
    study(out, calls, n=5)
    _, rerun, _ = study(out, calls, n=8, resume=True)
    assert rerun == [5, 6, 7] and json.loads((out / mc.STUDY_FILE).read_text())["n"] == 8
    with pytest.raises(ParameterError, match=r"--n 6 is smaller .* \(n: study.json: 8, this "
                                             r"run: 6\)"):
        study(out, calls, n=6, resume=True)


# ----------------------------------------------------------------------------- the lock
def _lock(out, pid, host=None):
    out.mkdir(exist_ok=True)
    (out / mc.LOCK_FILE).write_text(json.dumps({"pid": pid, "host": host or
                                                socket.gethostname(), "since": "then"}))


def test_lock_held_by_a_live_process_refuses_a_second_resume(tmp_path, calls, full):
    _, ref_dir = full
    out = copy_study(ref_dir, tmp_path / "part")
    set_lines(out, lines(out)[:10])
    child = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        _lock(out, child.pid)
        with pytest.raises(ParameterError) as exc:
            study(out, calls, resume=True)
        msg = str(exc.value)
        assert str(out / mc.LOCK_FILE) in msg and f"PID {child.pid}" in msg and "\n" not in msg
        assert calls[N:] == [] and len(lines(out)) == 10  # nothing ran twice
        assert json.loads((out / mc.LOCK_FILE).read_text())["pid"] == child.pid  # untouched
    finally:
        child.kill()
        child.wait()


def test_lock_from_another_host_is_not_taken_over(tmp_path, calls, full):
    _, ref_dir = full
    out = copy_study(ref_dir, tmp_path / "part")
    _lock(out, os.getpid(), host="elsewhere.example")
    with pytest.raises(ParameterError, match=f"in use by PID {os.getpid()} on host "
                                             r"elsewhere.example \(another host"):
        study(out, calls, resume=True)


def test_two_concurrent_runs_of_one_study(tmp_path, calls, monkeypatch):
    """A real second resume while the first one runs: refused, the first one finishes."""
    out = tmp_path / "s"
    started, go = threading.Event(), threading.Event()
    fake = mc.MonteCarloStudy.run

    def slow_run(self, i):
        if i == 3:
            started.set()
            go.wait(10)
        return fake(self, i)

    monkeypatch.setattr(mc.MonteCarloStudy, "run", slow_run)
    result = {}
    first = threading.Thread(target=lambda: result.update(
        s=mc.montecarlo(spec(8), out, workers=1, chunk=1, progress=False, log=lambda _: None)))
    first.start()
    try:
        assert started.wait(10)
        with pytest.raises(ParameterError, match=f"study.lock: the study is in use by PID "
                                                 f"{os.getpid()}"):
            mc.montecarlo(spec(8), out, workers=1, progress=False, resume=True)
    finally:
        go.set()
        first.join(10)
    assert result["s"]["n_done"] == 8 and calls == list(range(8))  # each run once
    assert not (out / mc.LOCK_FILE).exists()


def test_stale_lock_of_a_dead_process_is_taken_over(tmp_path, calls, full):
    _, ref_dir = full
    out = copy_study(ref_dir, tmp_path / "part")
    set_lines(out, lines(out)[:30])
    child = subprocess.Popen([sys.executable, "-c", "pass"])
    child.wait()  # its PID is not running any more
    _lock(out, child.pid)
    s, rerun, log = study(out, calls, resume=True)
    assert len(rerun) == 10 and s["n_done"] == N
    assert any(f"taking over a stale lock (PID {child.pid} is not running)" in ln for ln in log)
    assert not (out / mc.LOCK_FILE).exists()


def test_empty_lock_file_old_is_stale_young_is_held(tmp_path, calls):
    out = tmp_path / "s"
    out.mkdir()
    (out / mc.LOCK_FILE).write_text("")
    with pytest.raises(ParameterError, match="lock file is empty or unreadable"):
        study(out, calls, n=3)
    old = time.time() - 2 * mc.STALE_EMPTY_LOCK_S
    os.utime(out / mc.LOCK_FILE, (old, old))
    s, _, log = study(out, calls, n=3)
    assert s["n_done"] == 3 and any("stale lock" in ln for ln in log)


def test_lock_removed_on_interrupt_and_on_error(tmp_path, calls):
    out = tmp_path / "s"

    def stop(n_done):
        if n_done >= 3:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        study(out, calls, chunk=1, on_chunk=stop)
    assert not (out / mc.LOCK_FILE).exists() and len(lines(out)) == 3
    with pytest.raises(ParameterError, match="different study"):
        study(out, calls, seed=5, resume=True)
    assert not (out / mc.LOCK_FILE).exists()
    s, rerun, _ = study(out, calls, resume=True)
    assert rerun == list(range(3, N)) and s["n_done"] == N


# ----------------------------------------------------------------------------- plan and size
def test_plan_line_comes_first(run_cli, tmp_path, calls):
    code, out, err = run_cli("montecarlo", "--controller", "C4", "--n", 6, "--out",
                             tmp_path / "s", "--workers", 1, "--duration", 1.5, "--no-figures")
    assert code == 0, err
    first = err.splitlines()[0]
    assert first.startswith("montecarlo C4: plan: 6 runs (0 done, 6 to run) on 1 worker; ")
    assert "per run (measured)" in first and "in total" in first and "on disk" in first
    assert "6/6 runs" in out


def test_plan_before_the_runs(tmp_path, calls, monkeypatch):
    events = []
    fake = mc.MonteCarloStudy.run
    monkeypatch.setattr(mc.MonteCarloStudy, "run", lambda self, i: events.append(i) or fake(self, i))
    mc.montecarlo(spec(6), tmp_path / "s", workers=1, progress=False, log=events.append)
    # the one run that measures the time per run, then the plan, then the other runs
    assert events[0] == 0 and events[1].startswith("montecarlo C4: plan: 6 runs")
    assert events[2:] == [1, 2, 3, 4, 5]


def test_resume_plan_counts_done_runs(tmp_path, calls):
    out = tmp_path / "s"
    study(out, calls, n=5)
    _, _, log = study(out, calls, n=9, resume=True)
    assert log[0].startswith("montecarlo C4: plan: 9 runs (5 done, 4 to run)")
    _, _, log = study(out, calls, n=9, resume=True)
    assert log == ["montecarlo C4: plan: all 9 runs done; summarising"]


def test_huge_study_refused_at_once_with_the_estimate(run_cli, tmp_path, calls, monkeypatch):
    fake = mc.MonteCarloStudy.run

    def five_ms(self, i):
        time.sleep(5e-3)
        return fake(self, i)

    monkeypatch.setattr(mc.MonteCarloStudy, "run", five_ms)
    out = tmp_path / "huge"
    t0 = time.perf_counter()
    code, stdout, err = run_cli("montecarlo", "--controller", "C4", "--n", 100_000_000,
                                "--out", out, "--workers", 2, "--duration", 1.5)
    assert time.perf_counter() - t0 < 10  # was: a minute of silence (then hours)
    assert code == 2 and stdout == "" and err.count("\n") == 1 and err.startswith("error: ")
    assert "--n 100000000: too large for this machine" in err and "--yes-large" in err
    assert "time " in err and "> 24 h" in err and "memory" in err
    assert "100000000 runs on 2 workers at" in err and "per run (measured)" in err
    assert not out.exists()  # refused: nothing left behind


def test_too_large_needs_yes_large(run_cli, tmp_path, calls, monkeypatch):
    monkeypatch.setattr(mc_plan, "MAX_STUDY_HOURS", 1e-12)
    argv = ["montecarlo", "--controller", "C4", "--n", 4, "--out", tmp_path / "s", "--workers",
            1, "--duration", 1.5, "--no-figures"]
    code, _, err = run_cli(*argv)
    assert code == 2 and "too large" in err and err.count("\n") == 1 and calls == [0]
    code, out, err = run_cli(*argv, "--yes-large")
    assert code == 0 and "4/4 runs" in out and sorted(calls[1:]) == [0, 1, 2, 3]


def test_plan_estimate_from_the_measured_run():
    line = (json.dumps({"i": 0, "pad": "a" * 440}) + "\n").encode()
    plan = mc._plan(spec(1000), 0, 1000, 4, 0.02, line, 2000, 10, ".")
    assert plan.total_s == pytest.approx(0.02 * (1 + 999 / 4))
    assert plan.disk_bytes == 1000 * len(line) and plan.memory_bytes > 1000 * len(line)
    assert plan.exceeds() == [] and "about 5.0 s in total" in plan.text()
    big = mc._plan(spec(10 ** 9), 0, 10 ** 9, 4, 0.02, line, 2000, 10, ".")
    assert any(e.startswith("time ") for e in big.exceeds())


# ----------------------------------------------------------------------------- CLI
def test_cli_integrity_errors_are_one_line(run_cli, tmp_path, calls):
    out = tmp_path / "s"
    base = ["montecarlo", "--controller", "C4", "--n", 5, "--out", out, "--workers", 1,
            "--duration", 1.5, "--no-figures"]
    assert run_cli(*base)[0] == 0
    code, _, err = run_cli(*base, "--resume", "--seed", 7)
    assert code == 2 and err.count("\n") == 1 and "seed (study.json: 0, this run: 7)" in err
    (out / mc.STUDY_FILE).write_text('{"format": 2, "study_id": ')
    code, _, err = run_cli(*base, "--resume")
    assert code == 2 and err.count("\n") == 1 and f"{out / mc.STUDY_FILE}: invalid JSON" in err
    (out / mc.STUDY_FILE).unlink()
    code, _, err = run_cli(*base, "--resume")
    assert code == 2 and err.count("\n") == 1 and "study.json is missing" in err
    _lock(out, os.getpid(), host="elsewhere.example")
    code, _, err = run_cli(*base, "--resume")
    assert code == 2 and err.count("\n") == 1 and f"PID {os.getpid()}" in err
    assert str(out / mc.LOCK_FILE) in err
    f = tmp_path / "a-file"
    f.write_text("")
    code, _, err = run_cli(*base[:6], f, *base[7:])
    assert code == 2 and err.count("\n") == 1 and "not a directory" in err


# ----------------------------------------------------------------------------- rows that prove themselves
def test_finished_study_with_a_metric_times_1000_resumes_as_all_runs_done(tmp_path, calls, full):
    # one line's e_max times 1000 (valid JSON): the resume said "all runs done" and the
    # summary reported an e_max of 2.03 m on a 0.3 m stroke
    ref, ref_dir = full
    out = copy_study(ref_dir, tmp_path / "edited")
    old = lines(out)
    k = 11
    row = json.loads(old[k])
    row["e_max_m"] *= 1000.0
    set_lines(out, old[:k] + [(json.dumps(row) + "\n").encode()] + old[k + 1:])
    s, rerun, log = study(out, calls, resume=True)
    assert rerun == [row["i"]]
    assert any(f"line {k + 1}: its digest does not match its content" in ln for ln in log), log
    assert stats(s) == stats(ref) and s["metrics"]["e_max_m"]["max"] < 0.3


def test_changed_parameter_draw_is_accepted_on_resume(tmp_path, calls, full):
    # a row whose parameters are not the draw its seed and index give (digest recomputed:
    # the draw itself is checked)
    ref, ref_dir = full
    out = copy_study(ref_dir, tmp_path / "redrawn")
    old = lines(out)
    for k, key in ((3, "plant.beta_e"), (8, None)):
        row = json.loads(old[k])
        if key:
            row["params"][key] *= 1.01
        else:
            row["sensor_seed"] += 1
        row["digest"] = mc.row_digest(row, row["study"])
        old[k] = (json.dumps(row) + "\n").encode()
    set_lines(out, old)
    s, rerun, log = study(out, calls, resume=True)
    i3, i8 = (json.loads(ln)["i"] for ln in (lines(ref_dir)[3], lines(ref_dir)[8]))
    assert rerun == sorted([i3, i8])
    assert any("line 4: params.plant.beta_e = " in ln and f"is not run {i3}'s draw" in ln
               for ln in log), log
    assert any("line 9: sensor_seed = " in ln for ln in log)
    assert rows(out) == rows(ref_dir) and stats(s) == stats(ref)


def test_summary_of_an_error_larger_than_the_stroke_is_a_statistic(calls):
    sp = spec(n=4)
    good = [{**sp.run(i), "i": i} for i in range(4)]
    bad = [dict(r) for r in good]
    bad[2]["e_max_m"] = 2.03  # on a 0.3 m stroke
    s = mc.summarize(bad, sp)
    assert s["n_outside_bounds"] == 1 and s["findings"][0]["i"] == 2
    assert "run 2: e_max_m = 2.03 exceeds 0.3 (the stroke)" in s["findings"][0]["finding"]
    assert s["metrics"]["e_max_m"]["max"] < 0.3 and s["n_ok"] == 3
    assert "finding: run 2" in mc.format_summary(s)


def test_full_disk_while_taking_the_lock_leaves_an_empty_lock(tmp_path, calls, monkeypatch,
                                                               run_cli):
    # "cannot access: No space left on device" (no path), and an empty lock left behind
    # that refused reruns for 60 s
    import errno

    out = tmp_path / "mc"
    real = os.write

    def full_disk(fd, data):
        if os.readlink(f"/proc/self/fd/{fd}").endswith(mc.LOCK_FILE):
            raise OSError(errno.ENOSPC, "No space left on device")
        return real(fd, data)

    monkeypatch.setattr(os, "write", full_disk)
    with pytest.raises(ParameterError, match=rf"{out / mc.LOCK_FILE}: cannot write the lock "
                                             r"file \(No space left on device\); nothing"):
        study(out, calls)
    assert not (out / mc.LOCK_FILE).exists()
    monkeypatch.setattr(os, "write", real)
    s, rerun, _ = study(out, calls)  # at once, not after 60 s
    assert len(rerun) == N
