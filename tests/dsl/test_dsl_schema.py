"""The JSON Schema helps editors: every key has a description, and the reference lists them.

A YAML language server shows a property's ``description`` on hover, so a key
without one is a key without help: these tests walk the generated schema
(through ``$defs``, ``anyOf``/``oneOf``/``allOf``, ``then``, ``items`` and
``prefixItems``) and fail on any property that lacks a non-empty description,
so that a new field without a docstring fails CI.  They also check that the
language reference lists every key of every curve and obstacle shape.
"""

from __future__ import annotations

import re
import typing
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from pydantic import BaseModel

from rodplan.dsl import scenario_json_schema
from rodplan.dsl.docstrings import field_docstrings
from rodplan.dsl.models import (
    CURVE_KEYS,
    SHAPE_KEYS,
    InitialFormation,
    Obstacle,
    Scenario,
)
from rodplan.dsl.schema import SHEET_KEYS
from rodplan.dsl.sheet import SURFACE_KEYS, InitialSheetEdge, SheetScenario

ROOT = Path(__file__).resolve().parents[2]
REFERENCE = ROOT / "docs" / "scenario-language.md"
TABLE = re.compile(r"^`(\w+)`(?:[^\n]|\n(?!\n))*:\n\n((?:\|[^\n]*\n)+)", re.MULTILINE)
"""A paragraph that starts with a `name` and ends with ':', and the table after it."""

SKIPPED = frozenset({"if", "not"})
"""Keywords holding conditions (``if: {properties: {name: {const: ...}}}``), not keys to
document: editors show no help from them."""
VALUES = frozenset({"default", "const", "enum", "examples"})
"""Keywords whose values are data of a scenario, not schemas."""


def properties(node: Any, path: str = "#") -> Iterator[tuple[str, dict[str, Any]]]:
    """Every property schema under ``node``, by its JSON pointer-like path."""
    if isinstance(node, list):
        for index, item in enumerate(node):
            yield from properties(item, f"{path}/{index}")
        return
    if not isinstance(node, dict):
        return
    for key, value in node.items():
        if key in SKIPPED or key in VALUES:
            continue
        if key == "properties" and isinstance(value, dict):
            for name, schema in value.items():
                yield f"{path}/properties/{name}", schema
                yield from properties(schema, f"{path}/properties/{name}")
        else:
            yield from properties(value, f"{path}/{key}")


@pytest.fixture(scope="module")
def schema() -> dict[str, Any]:
    return scenario_json_schema()


def test_every_property_has_a_description(schema):
    found = list(properties(schema))
    missing = [path for path, prop in found
               if not isinstance(prop.get("description"), str) or not prop["description"].strip()]
    assert not missing, (
        "properties without a description (give the field a docstring in dsl/models.py):\n"
        + "\n".join(missing)
    )
    # the walk reaches the models' fields, nested ones and the solver options alike
    paths = {path for path, _ in found}
    assert "#/properties/bounds" in paths
    assert "#/$defs/Helix/properties/slope" in paths
    assert "#/$defs/Bezier/anyOf/0/properties/points" in paths
    assert "#/$defs/LeaderTracking/anyOf/0/properties/targets" in paths
    assert any(path.endswith("/properties/options/properties/print_level") for path in paths)
    assert len(found) > 100


def test_the_walk_finds_a_missing_description():
    bare = {"$defs": {"A": {"anyOf": [{"type": "object", "properties": {
        "x": {"type": "number", "description": "x"}, "y": {"$ref": "#/$defs/B"}}}]}},
        "properties": {"a": {"$ref": "#/$defs/A", "description": " "}}}
    missing = [path for path, prop in properties(bare) if not prop.get("description", "").strip()]
    assert missing == ["#/$defs/A/anyOf/0/properties/y", "#/properties/a"]


def _models(model: type[BaseModel], seen: set[type[BaseModel]]) -> None:
    if model in seen:
        return
    seen.add(model)
    for info in model.model_fields.values():
        stack = [info.annotation]
        while stack:
            annotation = stack.pop()
            if isinstance(annotation, type) and issubclass(annotation, BaseModel):
                _models(annotation, seen)
            stack.extend(typing.get_args(annotation))


def test_every_field_of_every_model_has_a_description():
    seen: set[type[BaseModel]] = set()
    _models(Scenario, seen)
    _models(SheetScenario, seen)
    assert InitialFormation in seen
    assert InitialSheetEdge in seen
    assert Obstacle in seen
    missing = [f"{model.__name__}.{name}" for model in seen
               for name in model.model_fields
               if not field_docstrings(model).get(name, "").strip()]
    assert not missing, f"fields without a docstring: {missing}"


def test_descriptions_are_beside_refs(schema):
    """A property whose type is a model is a ``$ref`` with its description beside it
    (draft 2020-12), where editors show it."""
    for key in ("formation", "formations", "bounds", "time", "cost", "discretization",
                "solver"):
        prop = schema["properties"][key]
        # a key whose model a sheet replaces takes either (anyOf), the description beside
        refs = [prop] if key not in SHEET_KEYS else prop["anyOf"]
        assert all("$ref" in ref for ref in refs), key
        assert len(refs) == (2 if key in SHEET_KEYS else 1), key
        assert prop["description"].strip(), key
    for key in CURVE_KEYS:
        prop = schema["$defs"]["FinalFormation"]["properties"][key]
        assert "$ref" in prop, key
        assert prop["description"].strip(), key


def test_descriptions_are_single_paragraphs(schema):
    """Docstrings wrap at the line length; the schema joins their lines."""
    for path, prop in properties(schema):
        assert "\n" not in prop["description"], path


def test_descriptions_give_units_and_the_forms_of_numbers(schema):
    defs = schema["$defs"]
    assert "(m)" in defs["Sphere"]["properties"]["radius"]["description"]
    assert "(rad" in defs["Arc"]["properties"]["start_angle"]["description"]
    assert "`90deg`" in defs["Arc"]["properties"]["start_angle"]["description"]
    assert "(m/s)" in defs["Bounds"]["properties"]["speed"]["description"]
    assert "default 3000" in defs["Solver"]["properties"]["max_iter"]["description"]


def _reference_keys(heading: str) -> dict[str, set[str]]:
    """The keys listed in the table after each paragraph that starts with a ```` `name` ````
    and ends with ``:``, in the section ``heading`` (one table per curve or shape)."""
    text = REFERENCE.read_text(encoding="utf-8")
    section = text.split(f"\n## {heading}\n", 1)[1].split("\n## ", 1)[0]
    tables: dict[str, set[str]] = {}
    for match in TABLE.finditer(section):
        rows = match.group(2).splitlines()[2:]
        tables[match.group(1)] = {re.match(r"\| `(\w+)` \|", row).group(1) for row in rows}
    return tables


@pytest.mark.parametrize(
    ("heading", "keys", "holder"),
    [("`formations.initial` and `formations.final`", CURVE_KEYS, InitialFormation),
     ("`obstacles`", SHAPE_KEYS, Obstacle),
     ("Sheets", SURFACE_KEYS, InitialSheetEdge)],
)
def test_the_reference_lists_every_key_of_every_curve_and_shape(heading, keys, holder):
    tables = _reference_keys(heading)
    for key in keys:
        model = holder.model_fields[key].annotation
        assert key in tables, f"the reference has no table of the keys of '{key}'"
        assert tables[key] == set(model.model_fields), key
