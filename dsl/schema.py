"""The JSON Schema of the language, for YAML language servers and editors."""

from __future__ import annotations

import re
from typing import Any

from pydantic.json_schema import GenerateJsonSchema, JsonSchemaValue
from pydantic_core import core_schema

from rodplan.dsl.docstrings import field_docstrings
from rodplan.dsl.models import Scenario

SCHEMA_DIALECT = "https://json-schema.org/draft/2020-12/schema"

_VALUES = frozenset({"default", "const", "enum", "examples"})
"""Keywords whose values are data of a scenario, not schemas (left as they are)."""


def scenario_json_schema() -> dict[str, Any]:
    """The JSON Schema of a scenario file (validation mode: what may be written).

    Every property carries a ``description`` (the field's docstring in
    :mod:`~dsl.models`), which editors show on hover; a docstring's line breaks
    are joined, so that each paragraph is one line.
    """
    from rodplan.dsl.sheet import SheetScenario  # not imported by a rod's run

    schema = _with_sheets(
        Scenario.model_json_schema(mode="validation", schema_generator=DescribedSchema),
        SheetScenario.model_json_schema(mode="validation", schema_generator=DescribedSchema))
    return {
        "$schema": SCHEMA_DIALECT,
        "title": "rodplan scenario",
        "description": (
            "A formation manoeuvre for rodplan (the scenario language v1). Numbers may be "
            "expressions of literals and pi with + - * / ( ), or carry a 'deg' suffix."
        ),
        **{key: _unwrap(value) for key, value in schema.items()
           if key not in ("title", "description")},
    }


class DescribedSchema(GenerateJsonSchema):
    """pydantic's JSON Schema, each model's properties described by their fields'
    docstrings (:mod:`~dsl.docstrings`; the models do not read them as they are defined)."""

    def model_schema(self, schema: core_schema.ModelSchema) -> JsonSchemaValue:
        json_schema = super().model_schema(schema)
        docstrings = field_docstrings(schema["cls"])
        for name, node in json_schema.get("properties", {}).items():
            if name in docstrings and "description" not in node:
                node["description"] = docstrings[name]
        return json_schema


SHEET_KEYS = ("formation", "formations", "bounds", "cost", "discretization")
"""The top-level keys whose models differ between a rod and a sheet."""


def _with_sheets(rod: dict[str, Any], sheet: dict[str, Any]) -> dict[str, Any]:
    """The rod's schema, whose :data:`SHEET_KEYS` also take a sheet's model (``anyOf``,
    the description beside it), with every definition of both in ``$defs``."""
    defs = {**sheet.get("$defs", {}), **rod.get("$defs", {})}
    properties = dict(rod["properties"])
    for key in SHEET_KEYS:
        rods, sheets = dict(properties[key]), dict(sheet["properties"][key])
        description = rods.pop("description", "")
        sheets.pop("description", None)
        rods.pop("default", None)
        sheets.pop("default", None)
        properties[key] = {"description": f"{description} For a sheet (`formation: {{sheet: "
                                          f"...}}`): {sheet['properties'][key]['description']}",
                           "anyOf": [rods, sheets]}
    return {**rod, "properties": properties, "$defs": defs}


def _unwrap(node: Any) -> Any:
    """``node`` with the line breaks inside each description's paragraphs made spaces."""
    if isinstance(node, list):
        return [_unwrap(item) for item in node]
    if not isinstance(node, dict):
        return node
    out = {}
    for key, value in node.items():
        if key == "description" and isinstance(value, str):
            out[key] = re.sub(r"(?<!\n)\n(?!\n)", " ", value)
        elif key in _VALUES:
            out[key] = value
        else:
            out[key] = _unwrap(value)
    return out
