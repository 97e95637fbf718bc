"""TOML files written by the project (a fit's scenario): tables of numbers, booleans,
strings and lists of them, nested tables as [section.sub] headers."""

from __future__ import annotations

import json
import math
import re
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from cardiokin.errors import InputError
from cardiokin.io.atomic import write_text

__all__ = ["toml_text", "write_toml"]

_BARE_KEY = re.compile(r"^[A-Za-z0-9_-]+$")


def write_toml(path: str | Path, table: Mapping[str, Any]) -> Path:
    """Writes `table` (sections of values) as a TOML file."""
    return write_text(Path(path), toml_text(table))


def toml_text(table: Mapping[str, Any], prefix: str = "") -> str:
    """`table` as TOML: its values first, then each nested table under its header."""
    lines = [f"{_key(k)} = {_value(v, prefix + k)}" for k, v in table.items()
             if not isinstance(v, Mapping)]
    text = "".join(line + "\n" for line in lines)
    for key, inner in table.items():
        if isinstance(inner, Mapping):
            name = prefix + _key(key)
            only_tables = inner and all(isinstance(v, Mapping) for v in inner.values())
            header = "" if only_tables else f"\n[{name}]\n"  # [a.b] alone defines [a]
            text += header + toml_text(inner, name + ".")
    return text


def _key(key: str) -> str:
    return key if _BARE_KEY.match(key) else json.dumps(key)


def _value(value: Any, where: str) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if not math.isfinite(value):
            raise InputError(f"{where}: TOML has no {value}")
        return repr(value)
    if isinstance(value, (str, Path)):
        return json.dumps(str(value), ensure_ascii=False)  # JSON strings are TOML strings
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_value(v, where) for v in value) + "]"
    raise InputError(f"{where}: cannot write {type(value).__name__} {value!r} as TOML")
