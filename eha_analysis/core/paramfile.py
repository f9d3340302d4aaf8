"""Parameter files: the presets shipped with the package and the reading of a TOML
parameter file (UTF-8 text, size and nesting limits, a preset's base resolved first).
Every failure is a one-line :class:`~eha_analysis.infra.errors.ParameterError`.
"""

from __future__ import annotations

import tomllib
from pathlib import Path

from eha_analysis.infra.errors import ParameterError
from eha_analysis.infra.files import PARAMS_MAX_BYTES, read_limited


#: Directory of the presets shipped with the package (``<name>.toml``, overrides of the
#: paper preset; see :func:`preset_names`).
PRESET_DIR = Path(__file__).parent.parent / "presets"
#: Top-level tables of a parameter file that describe it and are not parameters.
METADATA_TABLES = ("calibration",)


def preset_names() -> list[str]:
    """Names of the presets: ``paper`` (Table 1 plus our choices) and the package's files.

    Examples
    --------
    >>> import eha_analysis as eha
    >>> eha.preset_names()[:2]
    ['paper', 'paper-calibrated']
    """
    files = sorted(p.stem for p in PRESET_DIR.glob("*.toml")) if PRESET_DIR.is_dir() else []
    return ["paper"] + [n for n in files if n != "paper"]


def preset_path(name: str) -> Path | None:
    """The file of a shipped preset (None for ``paper``, which is the dataclass defaults)."""
    if name == "paper":
        return None
    if name not in preset_names():
        raise ParameterError(f"preset {name!r}: unknown (allowed: {', '.join(preset_names())})")
    return PRESET_DIR / f"{name}.toml"


#: What a parameter file must be (the end of every error about reading one).
FILE_REQUIRED = "a parameter file must be UTF-8 text in TOML"


def read_text_file(path, what: str, required: str = FILE_REQUIRED,
                   limit: int = PARAMS_MAX_BYTES) -> str:
    """The text of ``path`` as UTF-8; every failure a :class:`ParameterError` of one line.

    ``what`` names the item (``--params``); ``required`` ends the message with what
    is required. An empty path, a directory, a named pipe or a device (never read: a
    FIFO would block, ``/dev/zero`` never ends), a file above ``limit`` bytes
    (:func:`eha_analysis.infra.files.read_limited`), a missing or unreadable file, and
    bytes that are not UTF-8 (Latin-1, UTF-16, binary) are each named as such; a UTF-8
    byte-order mark is accepted.
    """
    shown = f"{what} {str(path)!r}"
    data = read_limited(path, what, limit, required)
    if data[:2] in (b"\xff\xfe", b"\xfe\xff") or (len(data) >= 2 and b"\x00" in data[:2]):
        raise ParameterError(f"{shown}: looks like UTF-16 text, not UTF-8 ({required}; "
                             f"convert it, e.g. iconv -f UTF-16 -t UTF-8)")
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = data[:exc.start].count(b"\n") + 1
        raise ParameterError(f"{shown}: not UTF-8 (byte 0x{data[exc.start]:02x} on line "
                             f"{line}; a Latin-1 or binary file?) ({required})") from None
    if "\x00" in text:
        raise ParameterError(f"{shown}: holds NUL bytes, a binary file? ({required})")
    return text


#: Deepest nesting of tables and arrays a parameter file may have (``[scenario.load]``
#: is 2 levels; a [montecarlo] distribution's inline table 2, a [calibrate] fit's bounds 3).
MAX_TOML_DEPTH = 8


def _depth(obj, limit, level=0) -> int:
    """Levels of tables and arrays below ``obj`` (a scalar: 0), counted up to ``limit + 1``."""
    if level > limit:
        return level
    if isinstance(obj, dict):
        items = obj.values()
    elif isinstance(obj, list):
        items = obj
    else:
        return level
    return max((_depth(v, limit, level + 1) for v in items), default=level + 1)


def _read_toml(path: Path, what: str) -> dict:
    """The parsed TOML of ``path``; invalid TOML and nesting deeper than
    :data:`MAX_TOML_DEPTH` (thousands of nested arrays or inline tables exhaust the
    parser's recursion) are one-line errors."""
    text = read_text_file(path, what)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ParameterError(f"{what} {path}: not valid TOML ({exc})") from None
    except RecursionError:
        raise ParameterError(f"{what} {path}: tables or arrays nested too deeply for the TOML "
                             f"parser (a parameter file nests at most {MAX_TOML_DEPTH} "
                             "levels)") from None
    if max((_depth(v, MAX_TOML_DEPTH) for v in data.values()), default=0) > MAX_TOML_DEPTH:
        raise ParameterError(f"{what} {path}: tables or arrays nested more than "
                             f"{MAX_TOML_DEPTH} levels deep (a parameter file nests at most "
                             f"{MAX_TOML_DEPTH}: [scenario.load] is 2)")
    return data


def _preset_data(name: str, seen=()) -> dict:
    """The override tables of a preset, its own ``preset = ...`` base resolved first."""
    if name in seen:
        raise ParameterError(f"preset {name!r}: its files name each other in a cycle")
    path = preset_path(name)
    if path is None:
        return {}
    data = _read_toml(path, f"preset {name!r}:")
    return _layer(_preset_data(data.pop("preset", "paper"), seen + (name,)), _strip(data))


def _strip(data: dict) -> dict:
    return {k: v for k, v in data.items() if k not in METADATA_TABLES}


def _layer(base: dict, top: dict) -> dict:
    """Nested tables of ``top`` over those of ``base`` (keys of ``top`` win)."""
    out = dict(base)
    for k, v in top.items():
        out[k] = _layer(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
    return out


def _exists(path) -> bool:
    """Whether ``path`` names something on disk (a name the OS refuses: no, and no error)."""
    try:
        return Path(path).exists()
    except (OSError, ValueError):  # too long, a NUL byte, ...
        return False


def resolve_file(path, preset: str = "paper", extra_tables: tuple = ()) -> tuple[dict, dict]:
    """(parameter tables, extra tables) of :func:`eha_analysis.core.params.load_config`:
    the preset's tables with the TOML file's overrides layered on (a file may name its own
    ``preset``; a ``path`` that is no file but a preset's name is that preset), and the raw
    ``extra_tables`` the file holds; errors name the file, the key and what is allowed."""
    if preset not in preset_names():
        raise ParameterError(f"preset = {preset!r}: unknown (allowed: "
                             f"{', '.join(preset_names())})")
    extra = {}
    if path is not None and str(path).strip() == "":
        raise ParameterError(f"--params {str(path)!r}: empty path (expected a UTF-8 TOML file "
                             f"or a preset name: {', '.join(preset_names())})")
    if path is not None and not _exists(path):
        if str(path) not in preset_names():
            raise ParameterError(f"--params {path}: no such file, and not a preset name "
                                 f"(presets: {', '.join(preset_names())})")
        preset, path = str(path), None
    data = _preset_data(preset)
    if path is not None:
        own = _read_toml(Path(path), "--params")
        base = own.pop("preset", None)
        if base is not None:
            if not isinstance(base, str) or base not in preset_names():
                raise ParameterError(f"--params {path}: preset = {base!r}: unknown (allowed: "
                                     f"{', '.join(preset_names())})")
            data = _preset_data(base)
        for name in extra_tables:
            if name in own:
                extra[name] = own.pop(name)
                if not isinstance(extra[name], dict):
                    raise ParameterError(f"--params {path}: {name} = {extra[name]!r}: expected "
                                         f"a table [{name}] of keys")
        data = _layer(data, _strip(own))
    return data, extra
