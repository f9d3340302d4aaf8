"""Calibration: the fitted values written as a parameter file (a preset with a
``[calibration]`` metadata table), atomically.
"""

from __future__ import annotations

import datetime
from pathlib import Path

from eha_analysis import __version__
from eha_analysis.analysis.calibration.solve import Calibration
from eha_analysis.analysis.calibration.text import format_value
from eha_analysis.core.params import Config, load_config
from eha_analysis.infra.errors import ParameterError
from eha_analysis.infra.files import check_writable, toml_dumps, write_atomic
from eha_analysis.infra.provenance import git_commit


def _git_state() -> dict:
    """The checkout's commit and whether it has uncommitted changes ({} outside git)."""
    g = git_commit()
    return {} if g["commit"] == "unknown" else {"git_commit": g["commit"], "git_dirty": g["dirty"]}


def _diff(a: dict, b: dict) -> dict:
    """Keys of nested dict ``a`` whose values differ from ``b``'s."""
    out = {}
    for k, v in a.items():
        if isinstance(v, dict):
            sub = _diff(v, b.get(k, {}))
            if sub:
                out[k] = sub
        elif b.get(k) != v:
            out[k] = v
    return out


def summary_note(cal: Calibration) -> str:
    """The measured numbers of a fit in one sentence (recorded in the preset's note)."""
    parts = []
    for p in cal.parameters():
        v, iv = format_value(p["value"], p["ci95"], least=4)
        iv = f"95 % interval {iv}" if iv else f"95 % interval not available: {p['ci95_note']}"
        parts.append(f"{p['name']} = {v} {p['unit']} ({iv}; start {p['start']:.4g}, "
                     f"{p['space']} space)")
    if cal.problem.target.kind == "table2":
        res = "ours (start -> fitted, paper) " + ", ".join(
            f"{r['target']} {r['start']:.4g} -> {r['fitted']:.4g} {r['unit']} "
            f"({r['reference']:.4g})" for r in cal.residual_rows())
    else:
        res = "RMS of sim - meas (start -> fitted, scale) " + ", ".join(
            f"{r['signal']} {r['start']:.4g} -> {r['fitted']:.4g} {r['unit']} "
            f"({r['reference']:.4g})" for r in cal.residual_rows())
    corr = cal.stats["correlation"]
    cs = ""
    if corr is not None and cal.problem.n > 1:
        names = [p.path for p in cal.problem.params]
        cs = "; correlations " + ", ".join(
            f"{names[i]}/{names[j]} {corr[i, j]:+.3f}" for i in range(len(names))
            for j in range(i + 1, len(names)))
    return (f"Measured: {'; '.join(parts)}; cost {cal.cost_start:.4g} -> {cal.cost:.4g} "
            f"({cal.evaluations} runs); {res}{cs}.")


def preset_document(cal: Calibration, note=None, command=None) -> tuple:
    """(document dict, comments) of the preset: the parameter tables that differ from the
    paper preset (the fitted values and whatever the starting set changed) and the
    ``[calibration]`` metadata table."""

    fitted_cfg = cal.problem.config(cal.u)
    params = {k: v for k, v in fitted_cfg.to_dict().items() if k != "controller_model"}
    paper = {k: v for k, v in Config().to_dict().items() if k != "controller_model"}
    doc = _diff(params, paper)
    comments = {}
    for p in cal.problem.params:
        if p.path.startswith("controller."):
            continue
        *tables, key = p.path.split(".")
        d = doc
        for t in tables:
            d = d.setdefault(t, {})
        d[key] = float(p.from_u(cal.u[cal.problem.params.index(p)]))
        comments[(tuple(tables), key)] = f"{p.unit}, fitted by eha-analysis calibrate"
    auto = summary_note(cal)
    fitted = {}
    for p in cal.parameters():
        item = {"value": p["value"], "unit": p["unit"], "start": p["initial"],
                "bounds": p["bounds"], "space": p["space"]}
        if p["ci95"] is not None:
            item["ci95"] = p["ci95"]
        else:
            item["ci95_note"] = p["ci95_note"]
        if p["start_clipped"]:
            item["start_clipped_to"] = p["start"]
        if p["name"].startswith("controller."):
            item["applies"] = ("a controller gain: not a parameter of this file; pass it with "
                               f"--gain {p['name'].split('.', 1)[1]}={p['value']!r}")
        fitted[p["name"]] = item
    residuals = {}
    for r in cal.residual_rows():
        key = r.get("signal", r["target"])
        residuals[key] = {"reference": r["reference"], "start": r["start"],
                          "fitted": r["fitted"], "weight": r["weight"],
                          "residual": r["residual"], "unit": r["unit"]}
    t = cal.problem.target
    meta = {"targets": t.describe(), "note": f"{note} {auto}" if note else auto,
            "command": command, "cost_start": cal.cost_start, "cost": cal.cost,
            "evaluations": cal.evaluations, "m": len(cal.r), "n": cal.problem.n,
            "date_utc": datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%dT%H:%M:%SZ"),
            "eha_analysis_version": __version__, **_git_state(),
            "engine": "fast", "parameter_digest": fitted_cfg.digest(),
            "fitted": fitted, "residuals": residuals}
    if t.kind == "table2":
        meta["cells"] = t.names
        meta["duration_s"] = t.duration if t.duration is not None else \
            fitted_cfg.simulation.duration
    doc["calibration"] = meta
    return doc, comments


def check_preset_path(path) -> Path:
    """A ``--preset-out`` path: ends in ``.toml`` and its directory is writable."""
    path = Path(path)
    if path.suffix != ".toml":
        raise ParameterError(f"--preset-out {path}: the preset file must end in .toml")
    return check_writable(path, "--preset-out")


def preset_toml(cal: Calibration, note=None, command=None) -> str:
    """The preset file's text (see :func:`preset_document`)."""
    doc, comments = preset_document(cal, note, command)
    header = ("Parameter set written by `eha-analysis calibrate`; use it with --params FILE.\n"
              "Tables override the paper preset; [calibration] describes the fit and is not "
              "read as parameters.")
    return toml_dumps(doc, comments, header)


def write_preset(path, cal: Calibration, note=None, command=None) -> Path:
    """Write the preset atomically, after checking that the complete file loads with
    ``--params`` as the fitted parameter set."""

    path = check_preset_path(path)
    want = cal.problem.config(cal.u).digest()

    def check(tmp):
        if load_config(tmp)[0].digest() != want:  # pragma: no cover  a writer bug
            raise ParameterError(f"--preset-out {path}: the file does not read back as the "
                                 "fitted parameter set")

    return write_atomic(path, preset_toml(cal, note, command), check)
