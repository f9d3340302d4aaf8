"""What we assumed where the paper is silent or wrong, collected from where the code decides it.

Each item's text is read from the docstring or comment at the place in the
code that makes the choice (the "one place" rule of the project), so the
report cannot describe a choice the code does not make. A docstring that no
longer has the expected paragraph raises :class:`LookupError`, and the
report shows the section as failed instead of an incomplete list.
"""

from __future__ import annotations

import dataclasses
import inspect
import re

from eha_analysis.analysis import compensator, depth, ingress
from eha_analysis.core import model, oil, params
from eha_analysis.figures import paper as figures
from eha_analysis.simulation import classify, closedloop, controllers, observers, results
from eha_analysis.simulation.sensors import SensorParams


def rst_to_markup(text: str) -> str:
    """RST docstring text -> the report's inline markup (``code``, :math:, roles, emphasis)."""
    text = re.sub(r":math:`([^`]+)`", r"$\1$", text)
    text = re.sub(r":\w+:`~?([^`]+)`", lambda m: "`" + m.group(1).split(".")[-1] + "`", text)
    text = re.sub(r"``([^`]+)``", r"`\1`", text)
    text = re.sub(r"(?<![*\w])\*(?!\*)([^*]+?)\*(?![*\w])", r"\1", text)
    return re.sub(r"\s+", " ", text).strip()


def paragraphs(obj) -> list[str]:
    doc = inspect.getdoc(obj) or ""
    return [p.strip() for p in re.split(r"\n\s*\n", doc) if p.strip()]


def paragraph(obj, contains: str, start: bool = False, until: str | None = None) -> str:
    """The first docstring paragraph of ``obj`` containing ``contains``, as inline markup.

    ``start=True`` drops the paragraph's text before ``contains``; ``until``
    ends it after the first occurrence of that text.
    """
    for p in paragraphs(obj):
        p = re.sub(r"\s+", " ", p)
        if contains in p:
            if start:
                p = p[p.index(contains):]
            if until is not None and until in p:
                p = p[:p.index(until) + len(until)]
            return rst_to_markup(p)
    raise LookupError(f"{getattr(obj, '__name__', obj)}: no docstring paragraph containing "
                      f"{contains!r}; update eha_analysis/report/assumptions.py")


def bullets(obj, after: str) -> list[str]:
    """The ``* ...`` bullets of the docstring list that follows the line containing ``after``."""
    doc = inspect.getdoc(obj) or ""
    if after not in doc:
        raise LookupError(f"{obj.__name__}: docstring has no {after!r}")
    tail = doc.split(after, 1)[1]
    items, cur = [], None
    for line in tail.splitlines()[1:]:
        if line.startswith("* "):
            if cur is not None:
                items.append(cur)
            cur = line[2:]
        elif cur is not None and line.startswith("  "):
            cur += " " + line.strip()
        elif cur is not None and not line.strip():
            continue
        elif cur is not None:
            break
    if cur is not None:
        items.append(cur)
    if not items:
        raise LookupError(f"{obj.__name__}: no bullets after {after!r}")
    return [rst_to_markup(i) for i in items]


def code_comments(module, marker: str) -> list[str]:
    """Comment blocks in ``module``'s source that start with ``# <marker>``."""
    src = inspect.getsource(module)
    pat = re.compile(r"(?m)^[ \t]*# (" + re.escape(marker) + r".*(?:\n[ \t]*# (?!" +
                     re.escape(marker) + r").*)*)")
    found = [re.sub(r"\n[ \t]*# ", " ", m.group(1)) for m in pat.finditer(src)]
    if not found:
        raise LookupError(f"{module.__name__}: no comment starting with {marker!r}")
    return [rst_to_markup(f) for f in found]


def items() -> list[tuple[str, str, str]]:
    """``[(topic, text, where in the code), ...]``."""

    out = [("Plant model", b, "`model` module docstring")
           for b in bullets(model, "Conventions we chose")]
    out.append(("Eq. (6), gamma", paragraph(model, "The paper prints gamma"),
                "`model.gamma`"))
    out.append(("Eq. (1), mismatch force", paragraph(params.D1Params, "Our choice"),
                "`params.D1Params`"))
    out.append(("Load-pressure mismatch", paragraph(params.D2Params, "Our choice"),
                "`params.D2Params`"))
    out.append(("Shock at 20 s", paragraph(params.ShockParams, "half-sine"),
                "`params.ShockParams`"))
    out.append(("The scenario before the move", paragraph(params.OnsetParams, "Our choice"),
                "`params.OnsetParams`"))
    out.append(("Trajectory (Figure 3)", paragraph(params.TrajectoryParams, "7th-order"),
                "`params.TrajectoryParams`"))
    out.append(("Observers, eqs. (8)-(9)", paragraph(observers, "Sign correction"),
                "`observers` module docstring"))
    out.append(("Observer discretisation", paragraph(observers, "Discretisation"),
                "`observers` module docstring"))
    for c in code_comments(controllers, "eq. ("):
        out.append(("Backstepping law", c, "`controllers.backstepping_law` (comment at the line)"))
    out.append(("Backstepping robust terms", paragraph(controllers, "robust terms"),
                "`controllers` module docstring"))
    out.append(("C2, the classic backstepping controller",
                paragraph(controllers, "the classic backstepping controller"),
                "`controllers` module docstring"))
    out.append(("C5 (ADRC)", paragraph(controllers.ADRCGains, "Interpretation"),
                "`controllers.ADRCGains`"))
    out.append(("C5 tuning rule", paragraph(controllers.ADRCGains, "Tuning rule"),
                "`controllers.ADRCGains`"))
    out.append(("Sampled-data loop", paragraph(closedloop, "zero-order hold"),
                "`closedloop` module docstring"))
    sensor = SensorParams()
    off = all(getattr(sensor, f.name) == 0 for f in dataclasses.fields(sensor) if f.name != "seed")
    out.append(("Sensors", ("The paper gives no sensor model; Table 2 and the figures use "
                            + ("ideal sensors (no noise, no quantization). " if off else
                               "the default sensor model. ") +
                            paragraph(__import__("eha_analysis.simulation.sensors", fromlist=["x"]),
                                      "measured load force")),
                "`sensors.SensorParams`"))
    out.append(("Table 2 metrics", paragraph(results.tracking_metrics, "The paper's column",
                                                   start=True, until="both are given."),
                "`results.tracking_metrics`"))
    out.append(("Figures 6-8", paragraph(figures, "Which run each figure shows",
                                             start=True, until="proposed controller)."),
                "`figures` module docstring"))
    out.append(("Depth study: the design point", " ".join(
        [paragraph(depth, "Table 1's P_s0 = 4.5 MPa is read as", start=True)]
        + bullets(depth, "Table 1's values are")), "`depth` module docstring"))
    out.append(("Oil anchored to Table 1", " ".join(
        [paragraph(oil, "The depth study takes Table 1", start=True)]
        + bullets(oil, "The depth study takes Table 1")), "`oil` module docstring"))
    out.append(("Compensator volumes", paragraph(compensator, "cannot be the oil in a"),
                "`compensator` module docstring"))
    out.append(("Compensator spring and x_c", paragraph(compensator, "The budget speaks in",
                                                                start=True),
                "`compensator` module docstring"))
    out.append(("Depth study: controller policies", " ".join(
        bullets(depth, "Two controller policies")), "`depth` module docstring"))
    out.append(("Run classes", " ".join(bullets(classify, "when any of three symptoms"))
                + " " + paragraph(classify, "The thresholds are ours").rstrip(":")
                + f": {classify.MAX_REVERSAL_RATE_HZ:g} reversals per second, "
                  f"{100 * classify.MAX_LIMIT_SHARE:g} % of the samples at a limit, "
                  f"{classify.MAX_HF_RMS_RAD_S:g} rad/s of ripple.",
                "`classify` module docstring"))
    out += [("Chamber pressures", b, "`ingress` module docstring")
            for b in bullets(ingress, "this module checks both")]
    return out


def chosen_parameters(cfg) -> list[tuple[str, object, str, str]]:
    """``[(key, value, unit, source)]`` of every parameter the paper does not give as printed."""
    rows = []
    for key, value, unit, source, _doc in parameter_rows(cfg):
        if source.startswith(("chosen", "inferred")) or "printed value" in source:
            rows.append((key, value, unit, source))
    return rows


def parameter_rows(cfg):
    """``[(key, value, unit, source, doc)]`` for every field of the parameter set.

    Examples
    --------
    >>> import eha_analysis as eha
    >>> eha.parameter_rows(eha.load())[0][:3]
    ('plant.m_L', 100.0, 'kg')
    """
    rows = []

    def walk(obj, prefix):
        for f in dataclasses.fields(obj):
            v = getattr(obj, f.name)
            if dataclasses.is_dataclass(v):
                walk(v, f"{prefix}.{f.name}")
            else:
                md = f.metadata
                rows.append((f"{prefix}.{f.name}", v, md.get("unit", ""), md.get("source", ""),
                             md.get("doc", "")))

    for table in ("plant", "mismatch", "scenario", "simulation"):
        walk(getattr(cfg, table), table)
    return rows
