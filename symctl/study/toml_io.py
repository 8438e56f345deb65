"""TOML for study specs: a reader whose syntax errors name the file and line, and a writer of the
plain data a spec holds (tables, strings, numbers, booleans, arrays), so that
``loads(dumps(d)) == d`` for every spec dictionary.

The standard library reads TOML (``tomllib``) but does not write it; the writer here covers only
what :mod:`symctl.study.spec` produces: nested tables of scalars and (nested) arrays of scalars,
and arrays of tables (scenario components).  Floats are written with ``repr`` (shortest text that
reads back to the same double), so a round trip is exact.
"""

from __future__ import annotations

import math
import re
import tomllib
from pathlib import Path

from symctl.errors import FileFormatError, InputError

__all__ = ["loads", "load", "dumps"]

_BARE = re.compile(r"^[A-Za-z0-9_-]+$")


def loads(text: str, source: str = "<string>") -> dict:
    """Parse TOML text; a syntax error is a :class:`~symctl.errors.FileFormatError` naming
    ``source`` and the line."""
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        line = getattr(exc, "lineno", None)
        where = f"line {line}: " if line else ""
        raise FileFormatError(source, f"{where}TOML syntax error ({exc})") from None


def load(path) -> dict:
    """Parse a TOML file (missing or unreadable: FileFormatError naming it)."""
    p = Path(path)
    if not p.is_file():
        raise FileFormatError(p, "no such file (expected a study spec in TOML)")
    try:
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise FileFormatError(p, f"unreadable ({exc})") from None
    return loads(text, str(p))


def _key(k: str) -> str:
    return k if _BARE.match(k) else _string(k)


def _string(s: str) -> str:
    out = s.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n").replace("\t", "\\t")
    return f'"{out}"'


def _scalar(v, where: str) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        text = repr(v)
        return text if any(c in text for c in ".en") else text + ".0"
    if isinstance(v, str):
        return _string(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_scalar(x, where) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{_key(k)} = {_scalar(x, f'{where}.{k}')}" for k, x in v.items()) + "}"
    raise InputError(where, type(v).__name__, "a TOML value (string, number, boolean, array or table)")


def _is_table_array(v) -> bool:
    return isinstance(v, (list, tuple)) and len(v) > 0 and all(isinstance(x, dict) for x in v)


def _emit(table: dict, prefix: str, lines: list) -> None:
    plain = [(k, v) for k, v in table.items() if not isinstance(v, dict) and not _is_table_array(v)]
    nested = [(k, v) for k, v in table.items() if isinstance(v, dict) or _is_table_array(v)]
    for k, v in plain:
        if v is None:
            continue  # TOML has no null: an absent key reads back as the default None
        lines.append(f"{_key(k)} = {_scalar(v, f'{prefix}{k}')}")
    for k, v in nested:
        name = f"{prefix}{_key(k)}"
        if isinstance(v, dict):
            lines.extend(["", f"[{name}]"])
            _emit(v, name + ".", lines)
        else:
            for item in v:
                lines.extend(["", f"[[{name}]]"])
                _emit(item, name + ".", lines)


def dumps(data: dict, header: str = "") -> str:
    """TOML text of ``data`` (None values are left out: TOML has no null)."""
    lines = [f"# {h}" if h else "#" for h in header.splitlines()] if header else []
    _emit(data, "", lines)
    return "\n".join(lines).lstrip("\n") + "\n"
