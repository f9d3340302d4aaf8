"""Fields with a unit: the one factory for every parameter the workbench takes.

The plant's and the scenario's parameters (:mod:`eha_analysis.core.params`), the
paper's controller and observer gains and the sensor parameters
(:mod:`eha_analysis.simulation`), the motor and the pump
(:mod:`eha_analysis.simulation.energy`) and the gains of a user's controller
(:func:`eha_analysis.simulation.user.gain`) are all dataclass fields made by :func:`p`.
Each carries in its metadata

- ``unit`` (SI, as :mod:`eha_analysis.infra.units` writes it), ``source`` (Table 1 of
  the paper, inferred from its text, or chosen by us) and ``doc``;
- ``allowed``: a rule (:func:`positive`, :func:`between`, ...) with the text of what
  it allows; optionally ``why`` (the reason for the rule, said in the error) and
  ``integer`` (a whole number, kept an ``int``).

:func:`document` writes a class's numpydoc ``Attributes`` from that metadata, so the
documentation cannot drift from the values; :func:`check_fields` (called in
``__post_init__``) is the one check, with the one-line error that names the field,
the value, what is allowed and the unit; :func:`merge_overrides` applies a parameter
file's table with strict types and a suggestion for an unknown key.
"""

from __future__ import annotations

import dataclasses
import difflib
import inspect
import math
import numbers
from dataclasses import dataclass, field
from typing import Any, Callable

from eha_analysis.infra.errors import ParameterError


@dataclass(frozen=True)
class _Allowed:
    """A rule for a field's values: ``test(value)`` and the text of what it allows."""

    test: Callable[[Any], bool]
    text: str


def positive():
    return _Allowed(lambda v: v > 0, "a number > 0")


def nonnegative():
    return _Allowed(lambda v: v >= 0, "a number >= 0")


def between(lo, hi, *, open_lo=False):
    if open_lo:
        return _Allowed(lambda v: lo < v <= hi, f"a number in ({lo:g}, {hi:g}]")
    return _Allowed(lambda v: lo <= v <= hi, f"a number in [{lo:g}, {hi:g}]")


def one_of(*choices):
    return _Allowed(lambda v: v in choices, "one of " + ", ".join(repr(c) for c in choices))


def anything(text="any number"):
    return _Allowed(lambda v: True, text)


def plausible(lo, hi, why=None):
    """A physically plausible range [lo, hi]; ``why`` says where the bounds come from
    (without it, the field's error gives its own reason, :func:`p`'s ``why``).

    The text states the sign rule first ("a number > 0" or, with lo = 0, ">= 0"),
    so a negative or zero value reads as what it is.
    """
    note = f" ({why})" if why else ""
    if lo == 0:
        return _Allowed(lambda v: 0 <= v <= hi, f"a number >= 0 and <= {hi:g}{note}")
    return _Allowed(lambda v: lo <= v <= hi, f"a number > 0 in [{lo:g}, {hi:g}]{note}")


def allows(cls, name, value) -> bool:
    """Whether field ``name`` of parameter class ``cls`` allows the number ``value``."""
    md = {f.name: f.metadata for f in dataclasses.fields(cls)}[name]
    try:
        return math.isfinite(value) and bool(md["allowed"].test(value))
    except TypeError:
        return False


def integer_at_least(lo):
    """A whole number >= ``lo`` (kept an ``int``; numpy integers too)."""
    return _Allowed(lambda v: v >= lo, f"an integer >= {lo:g}")


def p(default, unit, source, doc, allowed=None, *, why=None, integer=False):
    """Declare a field with its unit, source, meaning and allowed values.

    ``allowed`` is a rule (default :func:`positive`); ``why`` is said in the error after
    the unit (``controller.k1 = -1.0: must be a number > 0 (a non-positive gain makes
    the loop unstable)`` for a gain, whose error names its reason instead of the unit);
    ``integer`` keeps a whole number an ``int``.
    """
    if allowed is None:
        allowed = positive()
    md = {"unit": unit, "source": source, "doc": doc, "allowed": allowed}
    if why:
        md["why"] = why
    if integer:
        md["integer"] = True
    return field(default=default, metadata=md)


def flag(default: bool, doc: str):
    """A switch (true or false) with its meaning; parameter files give it as a TOML
    boolean (:func:`merge_overrides` refuses anything else)."""
    return field(default=default, metadata={"doc": doc})


def document(cls):
    """Add a numpydoc ``Parameters`` section generated from the field metadata (before the
    docstring's ``Examples``, if it has them): the fields are the dataclass's constructor
    parameters (and its attributes of the same names)."""
    doc = inspect.cleandoc(cls.__doc__)
    head, sep, examples = doc.partition("\nExamples\n--------")
    lines = [head.rstrip(), "", "Parameters", "----------"]
    for f in dataclasses.fields(cls):
        md = f.metadata
        if "unit" in md:
            default = "" if f.default is dataclasses.MISSING else f", default {f.default!r}"
            lines.append(f"{f.name} : {type(f.default).__name__ if default else f.type}"
                         f"{default}")
            lines.append(f"    {md['doc']} Unit: {md['unit']}. Source: {md['source']}. "
                         f"Allowed: {md['allowed'].text}.")
        elif "doc" in md:
            lines.append(f"{f.name} : {f.type}, default {f.default!r}")
            lines.append(f"    {md['doc']}")
        else:
            lines.append(f"{f.name} : {f.type}")
            lines.append("    See the class of this field.")
    cls.__doc__ = "\n".join(lines) + ("\n\n" + sep.lstrip("\n") + examples if sep else "") + "\n"
    return cls


def _why(md) -> str:
    """The note of an error: the unit, or the rule's reason where the field has one."""
    return md["why"] if "why" in md else md["unit"]


def check_fields(obj, prefix):
    """Check every field of ``obj`` made by :func:`p` (numbers finite and allowed, ints
    made floats unless ``integer``; strings strings; flags bools); a
    :class:`~eha_analysis.infra.errors.ParameterError` of one line names ``prefix.field``,
    the value, what is allowed and the unit (or the rule's reason)."""
    for f in dataclasses.fields(obj):
        md = f.metadata
        if "allowed" not in md:
            continue
        value = getattr(obj, f.name)
        name = f"{prefix}.{f.name}"
        if isinstance(f.default, str):
            if not isinstance(value, str):
                raise ParameterError(f"{name} = {value!r}: expected a string, {md['allowed'].text}")
        elif isinstance(f.default, bool):
            if not isinstance(value, bool):
                raise ParameterError(f"{name} = {value!r}: expected true or false")
        elif md.get("integer"):
            if isinstance(value, bool) or not isinstance(value, numbers.Integral) \
                    or not md["allowed"].test(value):
                raise ParameterError(f"{name} = {value!r}: must be {md['allowed'].text}")
            continue
        else:
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ParameterError(
                    f"{name} = {value!r}: expected a number in {md['unit']}, {md['allowed'].text}")
            if not math.isfinite(value):
                raise ParameterError(f"{name} = {value!r}: must be a finite number "
                                     f"({md['allowed'].text})")
            object.__setattr__(obj, f.name, float(value))
            value = float(value)
        if not md["allowed"].test(value):
            raise ParameterError(f"{name} = {value!r}: must be {md['allowed'].text} ({_why(md)})")


def _check_type(name, current, value):
    """Strict types for an override: a switch takes only true/false, a number only a number.

    TOML's own types decide: ``use_observers = "no"`` or ``= 1`` is refused (not read as
    a truthy string or integer), ``k1 = true`` or ``= "30"`` too, and a table or list
    where a single value belongs. The dataclass's validation then checks the value.
    """
    if isinstance(current, bool):
        if not isinstance(value, bool):
            raise ParameterError(f"{name} = {value!r}: expected true or false (a TOML boolean, "
                                 "unquoted)")
    elif isinstance(current, (int, float)):
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ParameterError(f"{name} = {value!r}: expected a number")
    elif isinstance(current, str):
        if not isinstance(value, str):
            raise ParameterError(f"{name} = {value!r}: expected a string")
    elif isinstance(value, dict):
        raise ParameterError(f"{name} = {value!r}: expected a single value, not a table")


def merge_overrides(obj, overrides, prefix):
    """Copy of dataclass ``obj`` with a (nested) ``{field: value}`` mapping applied.

    Unknown keys raise :class:`ParameterError` naming ``prefix.key`` with a suggestion;
    the dataclass's own validation checks the values.
    """
    if not isinstance(overrides, dict):
        raise ParameterError(f"{prefix} = {overrides!r}: expected a table of keys")
    names = [f.name for f in dataclasses.fields(obj)]
    changes = {}
    for key, value in overrides.items():
        if key not in names:
            hint = difflib.get_close_matches(key, names, n=1, cutoff=0.5)
            tip = f"; did you mean '{hint[0]}'?" if hint else ""
            raise ParameterError(f"{prefix}.{key}: unknown key{tip} (allowed: {', '.join(names)})")
        current = getattr(obj, key)
        if dataclasses.is_dataclass(current):
            changes[key] = merge_overrides(current, value, f"{prefix}.{key}")
        else:
            _check_type(f"{prefix}.{key}", current, value)
            changes[key] = value
    return dataclasses.replace(obj, **changes)


def with_overrides(label, obj, overrides, prefix):
    """``obj`` itself without ``overrides``, else :func:`merge_overrides` with its errors
    headed by ``label`` (e.g. the controller: ``C2: controller.k1 = ...``)."""
    if not overrides:
        return obj
    try:
        return merge_overrides(obj, overrides, prefix)
    except ParameterError as exc:
        raise ParameterError(f"{label}: {exc}") from None
