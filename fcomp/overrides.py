"""``key=value`` items of the command line: overrides (``--set``) and run selections
(``--only``). The value is read as a TOML value (``0.2``, ``true``, ``[0.1, 0.2]``,
``"pade1"``), a bare word as a name (``lugre``)."""

from __future__ import annotations

import tomllib
from typing import Any

from fcomp.errors import ParameterError, nearest
from fcomp.params import field_names


def parse_value(text: str) -> Any:
    """A TOML value, or the text itself when it is a bare word such as lugre or pade1."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def parse_sets(items: list[str], option: str = "--set") -> dict[str, Any]:
    """Dotted overrides from ``key=value`` items; an unknown key or an item without ``=``
    is a ParameterError naming the option."""
    out: dict[str, Any] = {}
    valid = field_names()
    for item in items:
        if "=" not in item:
            raise ParameterError(f"{option} {item!r}: expected key=value")
        key, value = item.split("=", 1)
        key = key.strip()
        if key not in valid:
            raise ParameterError(f"{option} {key}: unknown key '{key}'{nearest(key, valid)}")
        out[key] = parse_value(value.strip())
    return out


def parse_only(items: list[str], option: str = "--only") -> dict[str, list[Any]]:
    """Selections from ``key=value`` items: key -> the values asked for (a key given twice
    selects either value). The keys are checked by fcomp.config.select, which knows the
    sweep's axes."""
    out: dict[str, list[Any]] = {}
    for item in items:
        if "=" not in item:
            raise ParameterError(f"{option} {item!r}: expected key=value (case=pade1, say)")
        key, value = item.split("=", 1)
        out.setdefault(key.strip(), []).append(parse_value(value.strip()))
    return out


def parse_sweeps(items: list[str], option: str = "--sweep") -> dict[str, list[Any]]:
    """Sweep axes from ``key=v1,v2,...`` items (or ``key=[v1, v2]``): key -> its values."""
    out: dict[str, list[Any]] = {}
    valid = field_names()
    for item in items:
        if "=" not in item:
            raise ParameterError(f"{option} {item!r}: expected key=v1,v2,... (observer.k=1,3,5)")
        key, text = (part.strip() for part in item.split("=", 1))
        if key not in valid and key != "case":
            raise ParameterError(f"{option} {key}: unknown key '{key}'{nearest(key, valid)}")
        parsed = parse_value(text) if text.startswith("[") else \
            [parse_value(v.strip()) for v in text.split(",")]
        values = parsed if isinstance(parsed, list) else [parsed]
        if not values or any(v == "" for v in values):
            raise ParameterError(f"{option} {key}: expected one value or more, comma-separated "
                                 f"(got {text!r})")
        if key in out:
            raise ParameterError(f"{option} {key}: given twice; list all its values once")
        out[key] = values
    return out
