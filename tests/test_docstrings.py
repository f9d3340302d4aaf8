"""Every public name of ``eha_analysis.__all__`` has a numpydoc docstring that documents each
of its parameters, none extra, in sections numpydoc can read; and the API reference page
lists every one of them.

"Public" is every name of ``eha_analysis.__all__`` (the ``eha.nb`` namespace: every name
of its ``__all__``) and, of a class, every public method, class or static method and
property that the class or one of its bases in the package defines. The checks are
numpydoc's (``numpydoc.validate``, the codes of :data:`CHECKS`), plus any warning or error
numpydoc's parser raises on a docstring (a malformed section). python-control's own
docstring test is the model: it checks that each argument of a public function is
documented; numpydoc's validation also finds the documented ones that are not arguments.

The docstring checks need numpydoc (the ``docs`` extra); without it (CI's lowest-versions
job installs the core and ``[test]`` only) they are skipped, saying so.
"""

import inspect
import re
import warnings
from pathlib import Path

import pytest

import eha_analysis

ROOT = Path(__file__).resolve().parent.parent
API_PAGE = ROOT / "docs" / "api.rst"

try:
    import numpydoc.validate  # noqa: F401
    HAVE_NUMPYDOC = True
except ImportError:  # the docs extra is absent
    HAVE_NUMPYDOC = False
needs_numpydoc = pytest.mark.skipif(
    not HAVE_NUMPYDOC, reason="numpydoc is not installed (the 'docs' extra: "
                              "pip install 'eha-analysis[docs]'); the docstrings are unchecked")

#: numpydoc's validation codes this test enforces (numpydoc.validate.ERROR_MSGS has them all).
CHECKS = {
    "GL08": "no docstring",
    "PR01": "a parameter is not documented",
    "PR02": "a documented parameter is not a parameter",
    "PR03": "the parameters are documented in another order than the signature's",
    "PR04": "a parameter has no type",
    "PR07": "a parameter has no description",
    "PR10": "no space before the colon of 'name : type'",
    "GL06": "an unknown section (a misspelt heading)",
    "GL07": "the sections in the wrong order",
    "GL10": "a reST directive without its two colons",
    "SS01": "no one-line summary",
}

#: The public names: ``eha.NAME`` and ``eha.nb.NAME`` (strings: collecting imports nothing).
NAMES = [n for n in eha_analysis.__all__ if n not in ("__version__", "nb")]
NB_NAMES = list(eha_analysis.nb.__all__)

#: Names whose docstrings are known to fail and why: an expected failure each, strict (the
#: mark fails once the docstring is fixed, so that it is removed).
KNOWN_GAPS = {}


def _param(dotted):
    gap = KNOWN_GAPS.get(dotted)
    return pytest.param(dotted, marks=pytest.mark.xfail(strict=True, reason=gap)) if gap \
        else dotted


def _resolve(dotted):
    """The object of ``eha_analysis.NAME`` or ``eha_analysis.nb.NAME``."""
    obj = eha_analysis
    for part in dotted.split(".")[1:]:
        obj = getattr(obj, part)
    return obj


def public_members(cls, package="eha_analysis"):
    """``(name, member)`` of the public methods and properties ``cls`` or one of its bases in
    ``package`` defines (what a user calls on it), in definition order."""
    seen, out = set(), []
    for base in cls.__mro__:
        if not base.__module__.startswith(package):
            continue
        for name, member in vars(base).items():
            if name.startswith("_") or name in seen:
                continue
            if isinstance(member, (staticmethod, classmethod)):
                member = member.__func__
            if inspect.isfunction(member) or isinstance(member, property):
                seen.add(name)
                out.append((name, member))
    return out


def documented_objects(dotted):
    """``(qualified name, object)`` of a public name and, of a class, its public members."""
    obj = _resolve(dotted)
    out = [(dotted, obj)]
    if inspect.isclass(obj):
        out += [(f"{dotted}.{name}", member) for name, member in public_members(obj)]
    return out


def problems(obj, name=None):
    """The docstring problems of ``obj``: ``CODE message`` lines for :data:`CHECKS`, and any
    warning or error of numpydoc's parser."""
    from numpydoc.docscrape import get_doc_object
    from numpydoc.validate import validate

    name = name or getattr(obj, "__qualname__", repr(obj))
    found = []
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            result = validate(get_doc_object(obj))
        except Exception as exc:  # numpydoc's parser refuses the docstring
            return [f"{name}: numpydoc cannot parse the docstring: {exc}"]
    found += [f"{name}: numpydoc: {w.message}" for w in caught]
    found += [f"{name}: {code} {msg}" for code, msg in result["errors"] if code in CHECKS]
    return found


@needs_numpydoc
@pytest.mark.parametrize("dotted", [_param(f"eha_analysis.{n}") for n in NAMES]
                         + [f"eha_analysis.nb.{n}" for n in NB_NAMES])
def test_public_docstring(dotted):
    obj = _resolve(dotted)
    if not (callable(obj) or inspect.isclass(obj)):  # a constant: its #: comment is its doc
        assert not inspect.ismodule(obj)
        return
    found = [p for qual, member in documented_objects(dotted) for p in problems(member, qual)]
    assert not found, "\n".join(found)


# ----------------------------------------------------------------------- the test can fail
def _planted(cfg, duration=None, *, progress=False):
    """Run the planted example (it documents ``extra`` instead of ``duration``).

    Parameters
    ----------
    cfg : Config
        Parameter set.
    extra : float
        Not a parameter.
    progress : bool
        A progress bar.
    """


def _planted_sections(cfg):
    """Run the planted example with a misspelt section.

    Parameter
    ---------
    cfg : Config
        Parameter set.
    """


class _Planted:
    """A class whose method has no docstring."""

    def run(self, n):
        return n


@needs_numpydoc
def test_the_checks_find_planted_defects():
    """An undocumented parameter, a documented one that is not a parameter, a misspelt
    section and a method without a docstring are each found."""
    found = "\n".join(problems(_planted))
    assert "PR01" in found and "'duration'" in found  # the undocumented parameter
    assert "PR02" in found and "'extra'" in found  # the documented non-parameter
    assert "progress" not in found  # a documented one is not reported
    found = "\n".join(problems(_planted_sections))
    assert "GL06" in found and '"Parameter"' in found
    members = dict(public_members(_Planted, package=__name__))
    assert list(members) == ["run"]
    assert "GL08" in "\n".join(problems(members["run"]))


@needs_numpydoc
def test_the_walk_reaches_methods_and_helpers():
    """The parametrized test sees the classes' methods and properties and the ``eha.nb``
    helpers (a walk that found nothing would pass vacuously)."""
    quals = {q for n in NAMES for q, _ in documented_objects(f"eha_analysis.{n}")}
    for q in ("eha_analysis.RunResult.metrics", "eha_analysis.Config.with_overrides",
              "eha_analysis.Config.controller_model", "eha_analysis.MonteCarloStudy.run",
              "eha_analysis.RunResult.load"):
        assert q in quals
    assert len(quals) > len(NAMES) + 30
    assert "table" in NB_NAMES and len(NB_NAMES) >= 10


# --------------------------------------------------------------------- the reference page
def test_api_page_lists_every_public_name():
    """docs/api.rst documents every name of ``__all__`` (and of ``eha.nb``) once, with the
    directive of its kind (``autofunction``, ``autoclass``, ``autodata``)."""
    text = API_PAGE.read_text()
    assert ".. automodule:: eha_analysis.nb" in text
    listed, module = {}, None
    for line in text.splitlines():
        m = re.match(r"\.\. currentmodule:: (\S+)", line)
        if m:
            module = m.group(1)
        m = re.match(r"\.\. auto(function|class|data):: (\S+)", line)
        if m:
            key = f"{module}.{m.group(2)}"
            assert key not in listed, f"{key} twice in docs/api.rst"
            listed[key] = m.group(1)
    expected = ({f"eha_analysis.{n}" for n in NAMES} | {"eha_analysis.__version__"}
                | {f"eha_analysis.nb.{n}" for n in NB_NAMES})
    assert set(listed) == expected, (sorted(expected - set(listed)), sorted(set(listed) - expected))
    for key, kind in listed.items():
        obj = _resolve(key)
        want = "class" if inspect.isclass(obj) else "function" if callable(obj) else "data"
        assert kind == want, f"{key}: auto{kind}, expected auto{want}"
