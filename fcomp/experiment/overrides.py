"""``key=value`` items of the command line: overrides (``--set``) and run selections
(``--only``). The value is read as a TOML value (``0.2``, ``true``, ``[0.1, 0.2]``,
``"pade1"``), a bare word as a name (``lugre``)."""

from __future__ import annotations

import re
import tomllib
from typing import Any

from fcomp.errors import ParameterError, nearest
from fcomp.model.params import MAX_INT_DIGITS, MAX_NESTING, field_names

#: An integer longer than Python reads (underscores allowed between digits, as in TOML).
_LONG_INT = re.compile(r"\d(?:_?\d){%d,}" % MAX_INT_DIGITS)


def toml_loads(text: str, where: str, key: str | None = None) -> dict[str, Any]:
    """``tomllib.loads(text)`` within fcomp's limits: an integer of more than
    MAX_INT_DIGITS digits or arrays and tables nested deeper than MAX_NESTING levels are a
    ParameterError naming ``where`` and the key (``key``, else the one whose line holds the
    value), instead of Python's ValueError or RecursionError. A TOML syntax error is passed
    on as tomllib.TOMLDecodeError."""
    def refuse(found: str | None, what: str, limit: str) -> ParameterError:
        name = key or found or "a value"
        return ParameterError(f"{where + ': ' if where else ''}{name}: {what}, above the "
                              f"limit of {limit}")

    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError:
        raise
    except ValueError as exc:  # int(): "Exceeds the limit (4300 digits) for integer ..."
        if "integer string conversion" not in str(exc):
            raise
        found, digits = _long_integer(text)
        raise refuse(found, f"an integer of {digits} digits",
                     f"{MAX_INT_DIGITS} digits (fcomp.model.params.MAX_INT_DIGITS)") from None
    except RecursionError:
        raise refuse(_deep_key(text), "arrays or tables nested too deep",
                     f"{MAX_NESTING} levels (fcomp.model.params.MAX_NESTING)") from None
    deep = _too_deep(raw)
    if deep is not None:
        raise refuse(deep, "arrays or tables nested too deep",
                     f"{MAX_NESTING} levels (fcomp.model.params.MAX_NESTING)")
    return raw


def _key_of(line: str) -> str | None:
    """The key a TOML line sets (``"observer.k" = ...`` -> observer.k), if it sets one."""
    if "=" not in line:
        return None
    return line.split("=", 1)[0].strip().strip("\"'") or None


def _long_integer(text: str) -> tuple[str | None, int]:
    """(the key of the first integer longer than MAX_INT_DIGITS, its digits)."""
    key = None
    for n, line in enumerate(text.splitlines(), 1):
        key = _key_of(line) or key
        m = _LONG_INT.search(line)
        if m:
            return key or f"line {n}", sum(c.isdigit() for c in m.group())
    return None, MAX_INT_DIGITS + 1


def _deep_key(text: str) -> str | None:
    """The key of the value whose nesting first goes beyond MAX_NESTING (brackets and braces
    outside strings and comments; a table header counts while it is open)."""
    depth, key = 0, None
    for n, line in enumerate(text.splitlines(), 1):
        if depth == 0:
            key = _key_of(line) or key
        quote = None
        for ch in line:
            if quote:
                quote = None if ch == quote else quote
            elif ch in "\"'":
                quote = ch
            elif ch == "#":
                break
            elif ch in "[{":
                depth += 1
                if depth > MAX_NESTING:
                    return key or f"line {n}"
            elif ch in "]}":
                depth = max(0, depth - 1)
    return key


def _too_deep(raw: dict[str, Any]) -> str | None:
    """The dotted path of the first value nested deeper than MAX_NESTING, or None."""
    stack = [(raw, "", 0)]
    while stack:
        value, path, depth = stack.pop()
        if depth > MAX_NESTING:
            return path
        items = value.items() if isinstance(value, dict) else \
            enumerate(value) if isinstance(value, list) else ()
        for k, v in items:
            if isinstance(v, (dict, list)):  # named by keys and blocks, not array positions
                where = (f"{path}.{k}" if path else k) if isinstance(k, str) else \
                    f"{path}[{k}]" if isinstance(v, dict) else path
                stack.append((v, where, depth + 1))
    return None


def parse_value(text: str, name: str = "value") -> Any:
    """A TOML value, or the text itself when it is a bare word such as lugre or pade1; a
    value beyond fcomp's limits (:func:`toml_loads`) is a ParameterError naming ``name``."""
    try:
        return toml_loads(f"v = {text}", "", key=name)["v"]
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
        out[key] = parse_value(value.strip(), f"{option} {key}")
    return out


def parse_only(items: list[str], option: str = "--only") -> dict[str, list[Any]]:
    """Selections from ``key=value`` items: key -> the values asked for (a key given twice
    selects either value). The keys are checked by fcomp.experiment.config.select, which knows the
    sweep's axes."""
    out: dict[str, list[Any]] = {}
    for item in items:
        if "=" not in item:
            raise ParameterError(f"{option} {item!r}: expected key=value (case=pade1, say)")
        key, value = item.split("=", 1)
        out.setdefault(key.strip(), []).append(
            parse_value(value.strip(), f"{option} {key.strip()}"))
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
        parsed = parse_value(text, f"{option} {key}") if text.startswith("[") else \
            [parse_value(v.strip(), f"{option} {key}") for v in text.split(",")]
        values = parsed if isinstance(parsed, list) else [parsed]
        if not values or any(v == "" for v in values):
            raise ParameterError(f"{option} {key}: expected one value or more, comma-separated "
                                 f"(got {text!r})")
        if key in out:
            raise ParameterError(f"{option} {key}: given twice; list all its values once")
        out[key] = values
    return out
