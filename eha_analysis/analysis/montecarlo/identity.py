"""Monte Carlo: a study's identity (the code version, the spec) and its ``study.json``,
checked on resume.
"""

from __future__ import annotations

import functools
import hashlib
import json
from pathlib import Path

import numpy as np

from eha_analysis import __version__
from eha_analysis.infra.errors import ParameterError
from eha_analysis.infra.files import read_limited
from eha_analysis.infra.provenance import version


STUDY_FILE, RUNS_FILE, SUMMARY_FILE = "study.json", "runs.jsonl", "summary.json"
LOCK_FILE, REJECTED_FILE = "study.lock", "runs.rejected"
#: Version of the study.json layout (part of a study's identity); 3: rows carry a digest.
STUDY_FORMAT = 3

#: Source files (relative to the package) whose bytes make up a study's code version:
#: the ones that decide a run's numbers. With the package version and numpy/numba versions.
CODE_SOURCES = ("core/*.py", "simulation/**/*.py", "infra/jit.py", "infra/codegen.py",
                "infra/gencache.py", "infra/units.py", "analysis/montecarlo/*.py")


#: Largest study.json read [B].
STUDY_MAX_BYTES = 10_000_000


@functools.lru_cache(maxsize=None)
def code_version() -> dict:
    """The code a study's rows come from: package version, a SHA-256 over the bytes of
    :data:`CODE_SOURCES` (path order; first 16 hex digits) and the numpy and numba versions.
    A study is resumed only by the same code (``--resume`` compares it)."""
    root = Path(__file__).resolve().parents[2]
    h = hashlib.sha256()
    for p in sorted({p for pat in CODE_SOURCES for p in root.glob(pat)}):
        h.update(p.relative_to(root).as_posix().encode() + b"\0" + p.read_bytes() + b"\0")
    return {"eha_analysis": __version__, "source_sha256": h.hexdigest()[:16],
            "numpy": np.__version__, "numba": version("numba")}


def study_id(identity: dict) -> str:
    """Short hash of a study's identity (without n): the tag of each of its rows."""
    text = json.dumps(identity, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _read_study(path: Path) -> dict:
    """study.json, checked; a damaged file raises a one-line ParameterError."""
    fix = (f"restore it, or remove {path.parent} (or its {RUNS_FILE}) to start the study "
           "again")
    try:
        text = read_limited(path, "study file", STUDY_MAX_BYTES, fix).decode()
    except UnicodeDecodeError:
        raise ParameterError(f"{path}: not UTF-8 text (damaged); {fix}") from None
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as exc:
        what = "empty" if not text.strip() else (f"invalid JSON ({exc.msg} at line {exc.lineno} "
                                                  f"column {exc.colno})")
        raise ParameterError(f"{path}: {what}: truncated or damaged; {fix}") from None
    if not isinstance(doc, dict):
        raise ParameterError(f"{path}: not a JSON object (damaged); {fix}")
    if "identity" not in doc and "definition" in doc:
        raise ParameterError(f"{path}: written by an older eha-analysis (no study identity or "
                             "code version), so its rows cannot be checked; remove "
                             f"{path.parent} or choose another --out")
    for key, typ in (("identity", dict), ("study_id", str), ("n", int)):
        if not isinstance(doc.get(key), typ) or isinstance(doc.get(key), bool):
            got = "missing" if key not in doc else f"{doc[key]!r}"
            raise ParameterError(f"{path}: field {key!r} is {got} (damaged); {fix}")
    if doc["n"] < 1:
        raise ParameterError(f"{path}: field 'n' is {doc['n']!r} (damaged); {fix}")
    if study_id(doc["identity"]) != doc["study_id"]:
        raise ParameterError(f"{path}: its study_id {doc['study_id']} does not match its "
                             "identity (the file was edited or damaged); " + fix)
    return doc


_MISSING = object()


def _differences(old, new, prefix=""):
    """[(dotted path, old, new)] where two JSON values differ."""
    if isinstance(old, dict) and isinstance(new, dict):
        out = []
        for k in list(old) + [k for k in new if k not in old]:
            out += _differences(old.get(k, _MISSING), new.get(k, _MISSING), f"{prefix}{k}.")
        return out
    return [] if old == new else [(prefix.rstrip("."), old, new)]


def _shown(v, width=60):
    text = "missing" if v is _MISSING else json.dumps(v)
    return text if len(text) <= width else text[:width - 3] + "..."


def _check_identity(doc, identity, n, study_path):
    diff = _differences(doc["identity"], identity)
    if diff:
        shown = "; ".join(f"{p} (study.json: {_shown(a)}, this run: {_shown(b)})"
                          for p, a, b in diff[:4])
        more = f"; and {len(diff) - 4} more" if len(diff) > 4 else ""
        raise ParameterError(f"--resume: {study_path.parent} holds a different study: {shown}"
                             f"{more}; resume it with its own settings or use another --out")
    if n < doc["n"]:
        raise ParameterError(f"--resume: --n {n} is smaller than the study's n = {doc['n']} "
                             f"({study_path}); a study can grow, not shrink (n: study.json: "
                             f"{doc['n']}, this run: {n})")
