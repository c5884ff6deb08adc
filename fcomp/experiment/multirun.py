"""``fcomp sweep CONFIG --sweep observer.k=1,3,5``: a config's sweep axes set from the command
line, as Hydra's multirun does.

An axis that a [[sweep]] block has gets the values given, in every block that has it. A
new axis joins the runs in which the parameter acts (fcomp.model.relevance: k does not multiply
a row without an observer; a block's cases in which it does not act are split off into a
block of their own) and the table's rows, so that each run keeps a cell of its own. The values given have the last word: an [[override]] that sets the parameter
(Table 3's N footnotes) no longer sets it, and [[override]] blocks that match no run any
more (a footnote of a value no longer swept) are let be. The stored config text is the file's, with its [[sweep]] blocks (and
[table], when an axis was added) rewritten, so that what reads it (fcomp plot) sees the
axes that ran.
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Callable
from typing import Any

from fcomp.errors import ParameterError
from fcomp.model.relevance import acting
from fcomp.experiment.sampling import split_block
from fcomp.experiment.layout import CASE, TableLayout


def resweep(raw: dict[str, Any], text: str, sweep: dict[str, list[Any]], where: str,
            expand: Callable[..., Any], sets: dict[str, Any] | None = None
            ) -> tuple[dict[str, Any], str]:
    """The parsed config ``raw`` and its ``text`` with the axes of ``sweep`` (dotted name ->
    values) set; ``sets`` are the --set values, which may not name the same parameters.
    ``expand`` is fcomp.experiment.config.from_dict, which tells the runs a new axis acts in (passed
    in, so that this module does not import the module that calls it)."""
    blocks = raw.get("sweep", [{}])
    blocks = [dict(b) for b in ([blocks] if isinstance(blocks, dict) else blocks)]
    layout = TableLayout.model_validate(raw.get("table", {}))
    rows = list(layout.rows)
    overrides = [dict(o) for o in raw.get("override", [])]
    for key, values in sweep.items():
        if key == CASE:
            raise ParameterError(f"--sweep {CASE}: cases are chosen with --only case=NAME")
        if sets and key in sets:
            raise ParameterError(f"--sweep {key}: also given with --set; choose one")
        overrides = [o for o in (_without(o, key) for o in overrides) if o is not None]
        having = [b for b in blocks if key in b]
        if not having:
            exp = expand({**raw, "sweep": blocks, "override": overrides}, where=where,
                            unused_overrides=True)
            blocks, having = _split(blocks, exp.runs, key, where)
            if not having:
                raise ParameterError(f"--sweep {key}: acts in no run of {where} "
                                     "(fcomp.model.relevance), so its values would change nothing")
            if key not in rows and key != layout.columns:
                rows.append(key)
        for b in having:
            b[key] = list(values)
    new = {**raw, "sweep": blocks, "override": overrides}
    replaced: dict[str, Any] = {"sweep": blocks}
    if overrides != raw.get("override", []):
        replaced["override"] = overrides
    if rows != list(layout.rows):
        new["table"] = {**raw.get("table", {}), "rows": rows}
        replaced["table"] = new["table"]
    return new, _rewritten(text, replaced, sweep)


def _without(override: Any, key: str) -> Any:
    """An [[override]] block that no longer sets ``key`` (None when it sets nothing else)."""
    if not isinstance(override, dict) or not isinstance(override.get("set"), dict):
        return override  # not a valid block: the config's validation says so
    flat = {k: v for k, v in override["set"].items() if k != key}
    flat = {k: v for k, v in flat.items()
            if not (isinstance(v, dict) and key.startswith(k + ".") and
                    set(v) == {key.split(".", 1)[1]})}
    return {**override, "set": flat} if flat else None


def _split(blocks: list[dict[str, Any]], runs, key: str,
           where: str) -> tuple[list[dict], list[dict]]:
    """The blocks, those with a case axis split into the cases in whose runs ``key`` acts
    and the others; and the blocks (of the new list) in some run of which it acts. Runs
    come in block order."""
    out, acting_blocks, start = [], [], 0
    for i, block in enumerate(blocks):
        blk = split_block(block, f"{where}: sweep[{i}]")
        n = math.prod(len(v) for v in blk.listed.values()) * blk.samples
        part, start = runs[start:start + n], start + n
        acts = [r for r in part if acting(r.params).get(key) is not None]
        if not acts:
            out.append(block)
            continue
        cases = block.get(CASE)
        if isinstance(cases, list) and len(acts) < len(part):
            with_key = {r.labels.get(CASE) for r in acts}
            inside = [c for c in cases if c in with_key]
            outside = [c for c in cases if c not in with_key]
            block = {**block, CASE: inside}
            out.append(block)
            if outside:
                out.append({**block, CASE: outside})
        else:
            out.append(block)
        acting_blocks.append(block)
    return out, acting_blocks


def toml_value(value: Any) -> str:
    """A value in TOML's syntax (numbers, text, booleans, lists, inline tables)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        return repr(value) if math.isfinite(value) else ("nan" if value != value else
                                                          "inf" if value > 0 else "-inf")
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(map(toml_value, value)) + "]"
    if isinstance(value, dict):
        return "{ " + ", ".join(f"{json.dumps(k)} = {toml_value(v)}" for k, v in value.items()) \
            + " }"
    raise TypeError(f"no TOML form for {value!r}")


_HEADER = re.compile(r"^\s*\[")


def _rewritten(text: str, replaced: dict[str, Any], sweep: dict[str, list[Any]]) -> str:
    """``text`` without its sections named in ``replaced`` ([[sweep]], [[override]],
    [table]), which are
    appended as given; when the result would not parse back to them (a section written
    inline), the text with a comment that says what changed."""
    import tomllib

    keep, dropping = [], False
    names = "|".join(map(re.escape, replaced))
    section = re.compile(rf"^\s*\[\[?\s*({names})\s*\]\]?\s*(#.*)?$")
    for line in text.splitlines():
        if section.match(line):
            dropping = True
        elif dropping and _HEADER.match(line):
            dropping = False
        if not dropping:
            keep.append(line)
    given = " ".join(f"{k}={','.join(map(str, v))}" for k, v in sweep.items())
    out = "\n".join(keep).rstrip("\n") + f"\n\n# set by --sweep {given}\n"
    if "table" in replaced:
        out += "[table]\n" + "".join(f"{json.dumps(k)} = {toml_value(v)}\n"
                                     for k, v in replaced["table"].items()) + "\n"
    for block in replaced.get("override", []):
        out += "[[override]]\n" + "".join(f"{k} = {toml_value(v)}\n" for k, v in block.items()) \
            + "\n"
    for block in replaced["sweep"]:
        out += "[[sweep]]\n" + "".join(f"{json.dumps(k)} = {toml_value(v)}\n"
                                       for k, v in block.items()) + "\n"
    try:
        back = tomllib.loads(out)
        if all(back.get(k, type(v)()) == v for k, v in replaced.items()):
            return out
    except tomllib.TOMLDecodeError:
        pass
    return text + f"\n# [[sweep]] changed by --sweep: {json.dumps(replaced['sweep'])}\n"


__all__ = ["resweep", "toml_value"]
