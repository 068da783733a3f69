"""The JSON Schema of the language, for YAML language servers and editors."""

from __future__ import annotations

from typing import Any

from dsl.models import Scenario

SCHEMA_DIALECT = "https://json-schema.org/draft/2020-12/schema"


def scenario_json_schema() -> dict[str, Any]:
    """The JSON Schema of a scenario file (validation mode: what may be written)."""
    schema = Scenario.model_json_schema(mode="validation")
    return {
        "$schema": SCHEMA_DIALECT,
        "title": "rodplan scenario",
        "description": (
            "A formation manoeuvre for rodplan (the scenario language v1). Numbers may be "
            "expressions of literals and pi with + - * / ( ), or carry a 'deg' suffix."
        ),
        **{key: value for key, value in schema.items() if key not in ("title", "description")},
    }
