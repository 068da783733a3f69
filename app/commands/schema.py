"""``rodplan schema``: print the JSON Schema of the scenario language."""

from __future__ import annotations

import json

import typer

from rodplan.dsl import scenario_json_schema


def schema_text() -> str:
    """The schema as printed (2-space indented JSON, keys in model order)."""
    return json.dumps(scenario_json_schema(), indent=2)


def schema_command() -> None:
    """Print the JSON Schema of scenario files.

    Point a YAML language server at it with a first line such as
    ``# yaml-language-server: $schema=rodplan.schema.json``.
    """
    typer.echo(schema_text())
