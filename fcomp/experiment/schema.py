"""A JSON Schema of an experiment config file (``fcomp params --json-schema``) for editors
that complete and check TOML (taplo, Even Better TOML: ``#:schema fcomp-config.schema.json``
on a config's first line), built from the pydantic models of fcomp.model.params and fcomp.experiment.config.
"""

from __future__ import annotations

import math
from typing import Any

from fcomp.model.catalog import sections
from fcomp.experiment.config import ConfigFile
from fcomp.experiment.sampling import DISTRIBUTIONS

#: The dialect of the schema written.
SCHEMA_DIALECT = "https://json-schema.org/draft/2020-12/schema"


def _field_schemas() -> dict[str, dict[str, Any]]:
    """dotted name -> the JSON Schema of its value (pydantic's, with the unit)."""
    out = {}
    for section, model in sections():
        props = model.model_json_schema()["properties"]
        for name, schema in props.items():
            schema = dict(schema)
            schema.pop("title", None)
            if "anyOf" in schema:  # X | None: TOML has no null, so a value is an X
                schema["anyOf"] = [s for s in schema["anyOf"] if s.get("type") != "null"]
                if len(schema["anyOf"]) == 1:
                    schema.update(schema.pop("anyOf")[0])
            if schema.get("default", 0) is None:
                schema.pop("default")
            for key in ("default", "exclusiveMinimum", "minimum"):
                if isinstance(schema.get(key), float) and not math.isfinite(schema[key]):
                    schema.pop(key)
            out[f"{section}.{name}"] = schema
    return out


def _parameters_schema(fields: dict[str, dict[str, Any]]) -> dict[str, Any]:
    """A table of parameters: dotted keys ("friction.model" = "lugre") or sub-tables
    ([base.friction] model = "lugre"), as fcomp.experiment.config reads both."""
    sections: dict[str, dict[str, Any]] = {}
    for dotted, schema in fields.items():
        section, name = dotted.split(".", 1)
        sections.setdefault(section, {})[name] = schema
    props: dict[str, Any] = dict(fields)
    for section, names in sections.items():
        props[section] = {"type": "object", "properties": names, "additionalProperties": False}
    return {"type": "object", "properties": props, "additionalProperties": False}


def config_schema() -> dict[str, Any]:
    """The JSON Schema of an experiment config file (docs/configs.md): its top-level keys,
    [base] and [cases.NAME] with every parameter, [[sweep]] axes as lists of values (or
    a distribution), [[override]], [table] and [plot]."""
    fields = _field_schemas()
    params = _parameters_schema(fields)
    distribution = {
        "type": "object", "minProperties": 1, "maxProperties": 1,
        "properties": {k: {"type": "array", "items": {"type": "number"}, "minItems": 2,
                           "maxItems": 2, "description": meaning}
                       for k, (meaning, _) in DISTRIBUTIONS.items()},
        "additionalProperties": False,
    }
    axes: dict[str, Any] = {
        "case": {"type": "array", "items": {"type": "string"}, "minItems": 1,
                 "description": "names of [cases] presets"},
        "samples": {"type": "integer", "minimum": 1, "description": "draws of the sampled axes"},
        "seed": {"type": "integer", "minimum": 0, "description": "seed of the draws"},
    }
    for dotted, schema in fields.items():
        axes[dotted] = {"anyOf": [{"type": "array", "items": schema, "minItems": 1},
                                  distribution],
                        "description": schema.get("description", "")}
    block = {"type": "object", "properties": axes, "additionalProperties": False}
    where = {"type": "object", "properties": {"case": {"type": "string"}, **fields},
             "additionalProperties": False}
    top = ConfigFile.model_json_schema()
    props = top["properties"]
    props["base"] = {**params, "description": "overrides of the Table 1 defaults"}
    props["cases"] = {"type": "object", "additionalProperties": params,
                      "description": "named parameter presets, chosen by the case axis"}
    props["sweep"] = {"anyOf": [{"type": "array", "items": block, "minItems": 1}, block],
                      "description": "blocks of axes; each block is a cartesian product"}
    props["override"] = {"type": "array", "items": {
        "type": "object", "required": ["where", "set"], "additionalProperties": False,
        "properties": {"where": where, "set": params}}}
    for name, prop in props.items():
        prop.pop("title", None)
    top.pop("title", None)
    top["$defs"].pop("Override", None)
    return {"$schema": SCHEMA_DIALECT, "title": "fcomp experiment config",
            "description": "An fcomp experiment config (TOML), docs/configs.md",
            **{k: v for k, v in top.items() if k != "description"}}


__all__ = ["SCHEMA_DIALECT", "config_schema"]
