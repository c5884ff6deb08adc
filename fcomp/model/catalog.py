"""The parameters as a user reads them, from the pydantic models of fcomp.model.params: name,
default, unit, allowed values and description (``fcomp params``, ``help(simulate)``).
fcomp.experiment.schema builds a config file's JSON Schema from the same models.

A unit is the first ``[...]`` of a field's description that holds no space (``[kg]``,
``[m/s^2]``); a field without one has no unit (a gain, a count, a name).
"""

from __future__ import annotations

import re
import typing
from dataclasses import dataclass
from typing import Any, Literal

from fcomp.errors import ParameterError, nearest
from fcomp.model.params import METRICS_SECTION, Metrics, SimParams

_UNIT = re.compile(r"\[([^\]\s,]+)\]")


@dataclass(frozen=True)
class ParameterInfo:
    """One parameter: its dotted name, default, unit ('' for none), allowed values and
    description, as ``fcomp params`` prints them."""

    name: str
    default: Any
    unit: str
    allowed: str
    description: str


def sections() -> list[tuple[str, type]]:
    """(section name, pydantic model) of every parameter section, [metrics] last."""
    return [*((s, i.annotation) for s, i in SimParams.model_fields.items()),
            (METRICS_SECTION, Metrics)]


def _number(value: float) -> str:
    return f"{value:g}"


def _allowed(info) -> str:
    """'lugre, coulomb, ...', 'true, false', '> 0', 'integer >= 0', 'a list of numbers'."""
    ann = info.annotation
    args = typing.get_args(ann)
    optional = type(None) in args
    if optional:
        ann = next(a for a in args if a is not type(None))
    names = [a for a in typing.get_args(ann) if typing.get_origin(a) is Literal]
    if typing.get_origin(ann) is Literal:
        text = ", ".join(typing.get_args(ann))
    elif names:  # friction.model: a name, or the module path of a model of one's own
        text = ", ".join(typing.get_args(names[0])) + ", or a module path (mymodels.dahl)"
    elif ann is bool:
        text = "true, false"
    elif typing.get_origin(ann) is tuple:
        text = "a list of numbers"
    else:
        bounds = []
        for m in info.metadata:
            for attr, sign in (("gt", ">"), ("ge", ">="), ("lt", "<"), ("le", "<=")):
                if getattr(m, attr, None) is not None:
                    bounds.append(f"{sign} {_number(getattr(m, attr))}")
        kind = "integer" if ann is int else "number"
        text = f"{kind} {', '.join(bounds)}" if bounds else f"any {kind}"
    return f"{text}; unset by default" if optional else text


def shown_default(value: Any) -> str:
    if value is None:
        return "unset"
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, float):
        return _number(value)
    if isinstance(value, tuple):
        return "[" + ", ".join(map(_number, value)) + "]"
    return str(value)


def describe(prefix: str = "") -> list[ParameterInfo]:
    """Every parameter (simulation and metric conventions) whose dotted name is ``prefix``
    or starts with ``prefix.`` (all of them for ""); an unknown prefix is a ParameterError
    naming the sections."""
    out = []
    for section, model in sections():
        for name, info in model.model_fields.items():
            dotted = f"{section}.{name}"
            if prefix and dotted != prefix and not dotted.startswith(prefix + "."):
                continue
            desc = info.description or ""
            unit = _UNIT.search(desc)
            out.append(ParameterInfo(dotted, info.default, unit.group(1) if unit else "",
                                     _allowed(info), desc))
    if not out:
        known = [s for s, _ in sections()]
        names = known + [p.name for p in describe()]
        raise ParameterError(f"params {prefix}: no parameter named so or under it"
                             f"{nearest(prefix, names)}; sections: {', '.join(known)}")
    return out


def listing(prefix: str = "", width: int | None = 100) -> str:
    """The parameters as a text table: name, default, unit, allowed, description (the
    description wrapped to fit ``width``; None for no limit)."""
    from rich.console import Console
    from rich.table import Table
    from rich.text import Text

    rows = describe(prefix)
    table = Table(box=None, padding=(0, 1), show_edge=False, pad_edge=False)
    table.add_column("name", no_wrap=True, min_width=max(len(p.name) for p in rows))
    table.add_column("default", no_wrap=True)
    table.add_column("unit", no_wrap=True)
    table.add_column("allowed", ratio=2, overflow="fold")
    table.add_column("description", ratio=3, overflow="fold")
    for p in rows:
        table.add_row(*map(Text, (p.name, shown_default(p.default), p.unit or "-",
                                  p.allowed, p.description)))  # Text: [kg] is no markup
    console = Console(width=width or 10_000, record=True, file=_Null(), color_system=None)
    console.print(table)
    return "\n".join(line.rstrip() for line in console.export_text().splitlines()) + "\n"


class _Null:
    def write(self, _: str) -> int:
        return 0

    def flush(self) -> None:
        pass


__all__ = ["ParameterInfo", "describe", "listing", "shown_default"]
