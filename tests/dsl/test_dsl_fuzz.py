"""Fuzzing: mutated valid scenarios raise nothing but ScenarioError."""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any

import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from rodplan.dsl import ScenarioError, check, loads_scenario

ROOT = Path(__file__).resolve().parents[2]
TEXTS = [path.read_text(encoding="utf-8") for path in sorted((ROOT / "scenarios").glob("*.yaml"))]
DATA = [yaml.safe_load(text) for text in TEXTS]

FUZZ = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])

values = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(min_value=-(10**30), max_value=10**30),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=12),
    st.sampled_from(["pi/2", "90deg", "1/0", "2**9", "free", "tangent", "uniform", "x", "-0"]),
    st.lists(st.floats(min_value=-5, max_value=5), max_size=4),
    st.dictionaries(st.text(max_size=5), st.integers(), max_size=2),
)


def _paths(data: Any, prefix: tuple = ()) -> list[tuple]:
    found = [prefix]
    if isinstance(data, dict):
        for key, value in data.items():
            found.extend(_paths(value, (*prefix, key)))
    elif isinstance(data, list):
        for index, value in enumerate(data):
            found.extend(_paths(value, (*prefix, index)))
    return found


def _load_and_check(text: str) -> None:
    """Load, check and round-trip; a ScenarioError is the only accepted failure."""
    failure: ScenarioError | None = None
    try:
        scenario = loads_scenario(text, filename="fuzz.yaml")
    except ScenarioError as error:
        failure = error
    if failure is not None:
        assert failure.diagnostics
        assert all(d.render().startswith("fuzz.yaml") for d in failure.diagnostics)
        return
    check(scenario)
    # YAML, not JSON: PyYAML reads a JSON surrogate pair as two lone surrogates, and JSON
    # written with ensure_ascii=False keeps characters (such as DEL in an option's name)
    # that YAML does not allow unescaped; safe_dump escapes them.
    dumped = yaml.safe_dump(scenario.model_dump(mode="json"), allow_unicode=True)
    assert loads_scenario(dumped).model_dump(mode="json") == scenario.model_dump(mode="json")


@FUZZ
@given(st.data())
def test_mutated_scenarios_fail_only_with_scenario_errors(data):
    document = copy.deepcopy(data.draw(st.sampled_from(DATA)))
    for _ in range(data.draw(st.integers(min_value=1, max_value=3))):
        paths = [path for path in _paths(document) if path]
        if not paths:
            break
        path = data.draw(st.sampled_from(paths))
        parent = document
        for part in path[:-1]:
            parent = parent[part]
        action = data.draw(st.sampled_from(["delete", "replace", "rename"]))
        if action == "delete":
            del parent[path[-1]]
        elif action == "replace":
            parent[path[-1]] = data.draw(values)
        elif isinstance(parent, dict):
            parent[data.draw(st.text(min_size=1, max_size=8))] = parent.pop(path[-1])
    _load_and_check(yaml.safe_dump(document, allow_unicode=True))


@FUZZ
@given(st.data())
def test_truncated_and_garbled_texts_fail_only_with_scenario_errors(data):
    text = data.draw(st.sampled_from(TEXTS))
    cut = data.draw(st.integers(min_value=0, max_value=len(text)))
    text = text[:cut]
    if data.draw(st.booleans()):
        where = data.draw(st.integers(min_value=0, max_value=len(text)))
        text = text[:where] + data.draw(st.text(max_size=6)) + text[where:]
    _load_and_check(text)


@settings(max_examples=100, deadline=None)
@given(st.text(max_size=60))
def test_arbitrary_text_fails_only_with_scenario_errors(text):
    _load_and_check(text)
