"""User controllers: the registry that finds one by name, ``module:NAME``, ``file.py:NAME`` or
an installed entry point (:func:`resolve`), importing the user's code under
:func:`~eha_analysis.simulation.user.controller.running_user_code`."""

from __future__ import annotations

import dataclasses
import hashlib
import importlib
import importlib.metadata
import importlib.util
import os
import sys
from pathlib import Path

from eha_analysis.core.catalog import ALL_CONTROLLERS
from eha_analysis.infra.errors import EHAError
from eha_analysis.simulation.user.controller import (
    ENTRY_POINT_GROUP,
    ControllerError,
    UserController,
    _exc_text,
    running_user_code,
)

# ----------------------------------------------------------------------------- registry
_BY_NAME: dict = {}
_BY_GAINS: dict = {}


def register(ctrl: UserController, spec: str | None = None) -> UserController:
    """Make ``ctrl`` known by its name and its gains class in this process; returns it."""
    if not isinstance(ctrl, UserController):
        raise ControllerError(f"controller {spec or ctrl!r}: {type(ctrl).__name__} is not an "
                              "eha_analysis.simulation.user.UserController")
    if spec and not ctrl.spec:
        ctrl = dataclasses.replace(ctrl, spec=spec)
    old = _BY_NAME.get(ctrl.name)
    if old is not None and old.step is not ctrl.step and old.spec != ctrl.spec:
        raise ControllerError(f"controller {ctrl.name}: two different controllers with this "
                              f"name ({old.spec} and {ctrl.spec})")
    _BY_NAME[ctrl.name] = ctrl
    _BY_GAINS[ctrl.gains] = ctrl
    return ctrl


def for_gains(gains) -> UserController | None:
    """The registered controller whose gains class ``gains`` is an instance of, or None."""
    return _BY_GAINS.get(type(gains))


def entry_points() -> dict:
    """Installed controllers ``{name: entry point}`` of :data:`ENTRY_POINT_GROUP`."""
    return {ep.name: ep for ep in importlib.metadata.entry_points(group=ENTRY_POINT_GROUP)}


def is_spec(text) -> bool:
    """Whether ``text`` names a user controller (not a paper name): ``mod:NAME``, a file, an
    entry point or a registered name."""
    return isinstance(text, str) and text not in ALL_CONTROLLERS and (
        ":" in text or text in _BY_NAME or text in entry_points())


def resolve(text: str) -> UserController:
    """The user controller ``text`` names (registered name, ``module:NAME``,
    ``file.py:NAME`` or an entry point), imported and registered."""
    if isinstance(text, UserController):
        return register(text)
    if text in _BY_NAME:
        return _BY_NAME[text]
    for c in _BY_NAME.values():
        if c.spec == text:
            return c
    if not isinstance(text, str) or not text:
        raise ControllerError(f"--controller {text!r}: expected a name or module:NAME")
    if ":" not in text:
        eps = entry_points()
        if text not in eps:
            allowed = list(ALL_CONTROLLERS) + sorted(eps) + ["package.module:NAME",
                                                             "path/file.py:NAME"]
            raise ControllerError(f"--controller {text!r}: unknown (allowed: "
                                  f"{', '.join(allowed)})")
        try:
            with running_user_code(f"--controller {text}: loading entry point "
                                   f"{eps[text].value}"):
                obj = eps[text].load()
        except EHAError:
            raise
        except Exception as exc:
            raise ControllerError(f"--controller {text}: loading entry point "
                                  f"{eps[text].value} failed: {_exc_text(exc)}") from None
        return register(obj, spec=text)
    mod_text, _, attr = text.rpartition(":")
    if not mod_text or not attr:
        raise ControllerError(f"--controller {text!r}: expected package.module:NAME or "
                              "path/file.py:NAME")
    if mod_text.endswith(".py") or os.sep in mod_text or "/" in mod_text:
        path = Path(mod_text).expanduser().resolve()
        module = _import_file(path, text)
        spec = f"{path}:{attr}"
    else:
        module = _import_module(mod_text, text)
        spec = text
    if spec in (c.spec for c in _BY_NAME.values()):
        return next(c for c in _BY_NAME.values() if c.spec == spec)
    obj = getattr(module, attr, None)
    if obj is None:
        names = [k for k, v in vars(module).items() if isinstance(v, UserController)]
        raise ControllerError(f"--controller {text}: {mod_text} has no {attr!r} (controllers "
                              f"there: {', '.join(names) or 'none'})")
    return register(obj, spec=spec)


def _import_module(name, text):
    try:
        with running_user_code(f"--controller {text}: importing {name}"):
            return importlib.import_module(name)
    except ModuleNotFoundError as exc:
        if exc.name is None or not name.startswith(exc.name):
            raise ControllerError(f"--controller {text}: importing {name} failed: "
                                  f"{_exc_text(exc)}") from None
        cwd = os.getcwd()
        if cwd not in sys.path:  # a console script does not put the working directory there
            sys.path.append(cwd)
            try:
                with running_user_code(f"--controller {text}: importing {name}"):
                    return importlib.import_module(name)
            except ModuleNotFoundError:
                pass
        raise ControllerError(f"--controller {text}: no module named {name!r} (give "
                              "package.module:NAME importable from here, or path/file.py:NAME)"
                              ) from None
    except EHAError:
        raise
    except Exception as exc:
        raise ControllerError(f"--controller {text}: importing {name} failed: "
                              f"{_exc_text(exc)}") from None


def _import_file(path: Path, text):
    if not path.is_file():
        raise ControllerError(f"--controller {text}: no such file {path}")
    digest = hashlib.sha256(str(path).encode()).hexdigest()[:10]
    modname = f"eha_user_{path.stem}_{digest}"
    if modname in sys.modules:
        return sys.modules[modname]
    spec = importlib.util.spec_from_file_location(modname, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[modname] = module  # before exec: dataclasses and pickling look it up
    try:
        with running_user_code(f"--controller {text}: importing {path}"):
            spec.loader.exec_module(module)
    except EHAError:
        del sys.modules[modname]
        raise
    except Exception as exc:
        del sys.modules[modname]
        raise ControllerError(f"--controller {text}: importing {path} failed: "
                              f"{_exc_text(exc)}") from None
    return module
