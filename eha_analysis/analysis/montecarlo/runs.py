"""Monte Carlo: ``runs.jsonl``, one checked JSON row per run: reading, validation and
repair of damaged rows.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

from eha_analysis.analysis.montecarlo.identity import (
    REJECTED_FILE,
    RUNS_FILE,
    STUDY_MAX_BYTES,
    _MISSING,
    _shown,
)
from eha_analysis.analysis.montecarlo.statistics import METRICS
from eha_analysis.infra.errors import ParameterError
from eha_analysis.infra.files import check_regular_file


#: Warning lines about damaged rows printed one by one (the rest in the summary line).
MAX_DAMAGE_LINES = 20


#: Largest row of runs.jsonl a study may hold [B] (a row of the defaults is about 700 B).
ROW_MAX_BYTES = 64_000
_RUNS_NEED = f"{RUNS_FILE} holds one JSON row per run"


def runs_limit(n) -> int:
    """Largest runs.jsonl read for a study of ``n`` runs [B] (None: any study, 10 GB)."""
    return 10_000_000_000 if n is None else max(STUDY_MAX_BYTES, int(n) * ROW_MAX_BYTES)


class _NonFinite(ValueError):
    pass


def _reject_constant(name):
    raise _NonFinite(name)


def _finite(v) -> bool:
    return (isinstance(v, (int, float)) and not isinstance(v, bool)
            and math.isfinite(v))


def row_digest(row: dict, sid: str) -> str:
    """SHA-256 (32 hex digits) of a row's content without its ``digest``, with the study's
    tag: written into each row, checked on resume (an edited value, valid JSON or not,
    no longer matches; a deliberate forger can recompute it, damage and edits cannot)."""
    body = {k: v for k, v in row.items() if k != "digest"}
    text = json.dumps(body, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(f"{sid}\0{text}".encode()).hexdigest()[:32]


def _draw_problem(row, draw) -> str | None:
    """Why the row's parameters and sensor seed are not run i's draw (``draw(i)``), or None."""
    params, sseed = draw(row["i"])
    for k, v in params.items():
        got = row["params"].get(k)
        if got != v:
            return (f"params.{k} = {_shown(got)} is not run {row['i']}'s draw ({v!r}, which "
                    "the seed and the index determine)")
    if row["sensor_seed"] != sseed:
        return (f"sensor_seed = {row['sensor_seed']} is not run {row['i']}'s draw ({sseed}, "
                "which the seed and the index determine)")
    return None


def check_row(row, n: int, sid: str, paths, draw=None) -> str | None:
    """Why ``row`` is not a valid row of the study (``n`` runs, tag ``sid``, parameter
    ``paths``, ``draw(i)``: run i's parameters and sensor seed), or None. Rows hold finite
    numbers; an ok run has every metric; the parameters are the run's draw; the digest
    (:func:`row_digest`) matches."""
    if not isinstance(row, dict):
        return f"not a JSON object but {type(row).__name__}"
    if "i" not in row:
        return "no run index 'i'"
    i = row["i"]
    if isinstance(i, bool) or not isinstance(i, int):
        return f"run index {_shown(i)} is not a whole number"
    if not 0 <= i < n:
        return f"run index {i} out of range 0..{n - 1}"
    tag = row.get("study")
    if tag != sid:
        return ("no study tag (not written by this study)" if tag is None
                else f"a row of another study ({_shown(tag)}; this study is {sid})")
    status = row.get("status")
    if status not in ("ok", "diverged"):
        return f"status {_shown(status)} (expected \"ok\" or \"diverged\")"
    params = row.get("params")
    if not isinstance(params, dict) or sorted(params) != sorted(paths):
        return "its parameters are not the study's uncertain parameters"
    for k, v in params.items():
        if not _finite(v):
            return f"params.{k} = {_shown(v)}: not a finite number"
    if isinstance(row.get("sensor_seed"), bool) or not isinstance(row.get("sensor_seed"), int):
        return f"sensor_seed = {_shown(row.get('sensor_seed', _MISSING))}: not a whole number"
    need = METRICS if status == "ok" else ("t_diverged_s",)
    for k in need:
        if not _finite(row.get(k)):
            return f"{k} = {_shown(row.get(k, _MISSING))}: a finite number is needed ({status} run)"
    if draw is not None:
        why = _draw_problem(row, draw)
        if why is not None:
            return why
    if "digest" not in row:
        return "no digest (rows carry one since study format 3)"
    if row["digest"] != row_digest(row, sid):
        return ("its digest does not match its content (a value was edited or damaged after "
                "the run wrote it)")
    return None


@dataclass
class RunsScan:
    """What :func:`scan_runs` found in runs.jsonl."""

    rows: dict  # run index -> row (valid, unique)
    lines: dict  # run index -> its line number
    damaged: list  # [(line number, run index or None, reason)]
    torn: bool  # the last line is incomplete (an interrupted write)
    total_lines: int


def scan_runs(path: Path, n: int, sid: str, paths, draw=None) -> RunsScan:
    """Check every line of ``runs.jsonl``: damaged lines (invalid JSON, non-finite values,
    missing or out-of-range index, another study's row, parameters that are not the run's
    draw (``draw``, :meth:`MonteCarloStudy.sample`), a digest that does not match, a duplicate
    index, a torn last line) are listed by line number; the good rows after them are kept."""
    rows, lines, damaged, torn = {}, {}, [], False
    dups = {}
    lineno = 0
    if path.exists():
        check_regular_file(path, "runs file", runs_limit(n), _RUNS_NEED)
        with open(path, "rb") as fh:
            for lineno, raw in enumerate(fh, 1):
                if not raw.endswith(b"\n"):
                    torn = True
                    damaged.append((lineno, None, "incomplete last line (a write interrupted "
                                                  "by a kill or a full disk)"))
                    break
                try:
                    row = json.loads(raw, parse_constant=_reject_constant)
                except _NonFinite as exc:
                    damaged.append((lineno, None, f"non-finite value {exc} (rows hold finite "
                                                  "numbers or null)"))
                    continue
                except UnicodeDecodeError:
                    damaged.append((lineno, None, "not UTF-8 text"))
                    continue
                except json.JSONDecodeError as exc:
                    what = ("an empty line" if not raw.strip()
                            else f"invalid JSON ({exc.msg} at character {exc.pos + 1})")
                    damaged.append((lineno, None, what))
                    continue
                why = check_row(row, n, sid, paths, draw)
                if why is not None:
                    i = row.get("i") if isinstance(row, dict) else None
                    ok_i = isinstance(i, int) and not isinstance(i, bool) and 0 <= i < n
                    damaged.append((lineno, i if ok_i else None, why))
                    continue
                i = row["i"]
                if i in rows or i in dups:
                    dups.setdefault(i, [lines.pop(i)] if i in lines else []).append(lineno)
                    rows.pop(i, None)
                    continue
                rows[i], lines[i] = row, lineno
    for i, where in dups.items():
        for ln in where:
            damaged.append((ln, i, f"duplicate run index {i} (lines "
                                   f"{', '.join(map(str, where))})"))
    damaged.sort(key=lambda d: d[0])
    return RunsScan(rows, lines, damaged, torn, lineno)


def _report_damage(path, scan: RunsScan, log):
    for ln, i, why in scan.damaged[:MAX_DAMAGE_LINES]:
        rerun = ("its run is rerun" if i is None
                 else f"run {i} is kept from line {scan.lines[i]}" if i in scan.rows
                 else f"run {i} is rerun")
        log(f"warning: {path} line {ln}: {why}; set aside, {rerun}")
    nums = [str(ln) for ln, _, _ in scan.damaged]
    shown = ", ".join(nums[:50]) + (f", ... ({len(nums) - 50} more)" if len(nums) > 50 else "")
    log(f"warning: {path}: {len(nums)} damaged line{'s' if len(nums) != 1 else ''} "
        f"(line{'s' if len(nums) != 1 else ''} {shown}) moved to {path.parent / REJECTED_FILE}; "
        f"{len(scan.rows)} good rows kept")


def _repair_runs(path: Path, scan: RunsScan):
    """Move the damaged lines of runs.jsonl to runs.rejected and keep the good ones (a torn
    last line only: truncate; else an atomic rewrite)."""
    keep = set(scan.lines.values())
    rejected = path.parent / REJECTED_FILE
    bad = []
    if all(ln == scan.total_lines for ln, _, _ in scan.damaged) and scan.torn:
        with open(path, "r+b") as fh:  # only the torn last line: cut it off
            data_end = 0
            for raw in fh:
                if not raw.endswith(b"\n"):
                    bad.append(raw + b"\n")
                    break
                data_end += len(raw)
            fh.truncate(data_end)
            fh.flush()
            os.fsync(fh.fileno())
    else:
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
        try:
            with os.fdopen(fd, "wb") as dst, open(path, "rb") as src:
                for ln, raw in enumerate(src, 1):
                    if ln in keep:
                        dst.write(raw)
                    else:
                        bad.append(raw if raw.endswith(b"\n") else raw + b"\n")
                dst.flush()
                os.fsync(dst.fileno())
            os.replace(tmp, path)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
    with open(rejected, "ab") as fh:
        fh.writelines(bad)
        fh.flush()
        os.fsync(fh.fileno())


def read_rows(path: Path) -> dict:
    """Rows of ``runs.jsonl`` by run index, leniently (for reading a finished study):
    lines that are not complete JSON objects with a whole-number ``i`` are skipped, the
    first row of an index wins. :func:`montecarlo` checks the file strictly
    (:func:`scan_runs`) and repairs it before it continues a study."""
    rows = {}
    if not Path(path).exists():
        return rows
    check_regular_file(path, "runs file", runs_limit(None), _RUNS_NEED)
    with open(path, "rb") as fh:
        for raw in fh:
            if not raw.endswith(b"\n"):
                break
            try:
                row = json.loads(raw)
            except ValueError:
                continue
            i = row.get("i") if isinstance(row, dict) else None
            if isinstance(i, int) and not isinstance(i, bool):
                rows.setdefault(i, row)
    return rows


def _row_line(row: dict, sid: str, n: int, paths) -> bytes:
    """One complete line of runs.jsonl (the row tagged with the study id), checked."""
    tagged = {"i": row["i"], "study": sid, **row}
    tagged["digest"] = row_digest(tagged, sid)
    why = check_row(tagged, n, sid, paths)
    if why is not None:
        raise ParameterError(f"montecarlo run {row.get('i')}: its result is not a valid row "
                             f"({why})")
    return (json.dumps(tagged, allow_nan=False) + "\n").encode()


def _append(fd, path, data: bytes):
    """Append complete lines to runs.jsonl and fsync (a kill leaves at most a torn last
    line, which the next resume detects)."""
    try:
        view = memoryview(data)
        while view:
            view = view[os.write(fd, view):]
        os.fsync(fd)
    except OSError as exc:
        raise ParameterError(f"{path}: cannot write ({exc.strerror or exc}); the rows written "
                             "so far are kept, --resume continues the study") from None
