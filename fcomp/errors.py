"""The exception types for bad input and a bad setup, and the formatting of their one-line
messages. The command line turns a ParameterError (and so an OutputError) into one line on
stderr and exit code 2, and shows a RunFileWarning as one line."""

from __future__ import annotations

import difflib
from typing import Iterable

from pydantic import ValidationError


class ParameterError(ValueError):
    """A parameter or config value is invalid; the message names it and what is allowed."""


class OutputError(ParameterError):
    """Results cannot be written or read where the user asked (a full disk, a folder that is
    not writable, a name too long, a link out of a results directory): a problem of the
    setup, not of a run; the message names the path and the operating system's reason."""

    @classmethod
    def writing(cls, path: object, exc: OSError) -> "OutputError":
        """'PATH: cannot write (REASON)' for an OSError met while writing PATH."""
        return cls(f"{path}: cannot write ({exc.strerror or exc})")


class RunFileWarning(UserWarning):
    """A stored run file is not what fcomp writes for its run (copied over another, edited,
    cut short): it is not counted as done, and its run is computed again."""


def nearest(name: str, valid: Iterable[str], n: int = 3) -> str:
    """' (did you mean: a, b?)' for the closest valid names, or '' when none is close."""
    close = difflib.get_close_matches(name, list(valid), n=n, cutoff=0.5)
    return f" (did you mean: {', '.join(close)}?)" if close else ""


#: Characters of a value quoted in a message, beyond which it is cut (a 4000-digit number).
MAX_SHOWN = 60


def shown(value: object) -> str:
    """``repr(value)``, cut to MAX_SHOWN characters with its length said."""
    try:
        text = repr(value)
    except ValueError:  # an integer too long to print
        return "an integer of more than 4300 digits"
    if len(text) <= MAX_SHOWN:
        return text
    return f"{text[:MAX_SHOWN - 20]}... ({len(text)} characters)"


def lower_first(msg: str) -> str:
    """Pydantic's message with its first letter in lower case (not the whole message: it
    may quote a pattern or a value)."""
    return msg[:1].lower() + msg[1:]


def format_validation_error(exc: ValidationError, source: str, prefix: str = "",
                            model: type | None = None) -> str:
    """One line for the first error of a pydantic ValidationError: 'source: path: message'.
    ``model`` is the validated model, whose field names are offered for an unknown key."""
    errors = exc.errors()
    err = errors[0]
    # a field that is a union (friction.model: a name or a module path) reports one error
    # per member, each under a tag of its own in loc, as "literal[...]": not a key
    loc = [str(p) for p in err["loc"] if not _union_tag(p)]
    path = ".".join(([prefix] if prefix else []) + loc)
    kind = err["type"]
    if kind == "extra_forbidden":
        valid = _valid_names(model, loc[:-1]) if model is not None else []
        msg = f"unknown key '{loc[-1]}'{nearest(loc[-1], valid)}"
    elif kind == "literal_error":
        expected = err.get("ctx", {}).get("expected", "")
        msg = f"unknown value {err['input']!r}; allowed: {expected}"
        if any(e["type"] == "string_pattern_mismatch" and e["loc"][:-1] == err["loc"][:-1]
               for e in errors[1:]):
            msg += ", or the module path of a model of your own (mymodels.dahl)"
    elif kind == "value_error":
        text = str(err.get("ctx", {}).get("error", err["msg"]))
        return f"{source}: {text}"
    else:
        msg = f"{lower_first(err['msg'])} (got {shown(err.get('input'))})"
    return f"{source}: {path}: {msg}" if path else f"{source}: {msg}"


def _union_tag(part) -> bool:
    """Whether a part of a pydantic error's loc names a member of a union, not a key."""
    return isinstance(part, str) and (part.startswith(("literal[", "function-")) or
                                      part in ("constrained-str", "str"))


def _valid_names(model: type, loc: list[str]) -> list[str]:
    node = model
    for part in loc:
        fields = getattr(node, "model_fields", {})
        if part not in fields:
            return []
        node = fields[part].annotation
    return list(getattr(node, "model_fields", {}))
