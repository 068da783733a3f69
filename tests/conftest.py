"""Shared fixtures: the shipped scenarios, loaded and optionally re-discretized."""

from __future__ import annotations

from pathlib import Path

import pytest

from dsl import load_scenario

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"


@pytest.fixture
def load_case():
    """``load_case(name, **discretization)``: a shipped scenario, with discretization changes."""

    def load(name: str, **discretization):
        scenario = load_scenario(SCENARIOS / f"{name}.yaml")
        if discretization:
            scenario = scenario.model_copy(update={
                "discretization": scenario.discretization.model_copy(update=discretization)})
        return scenario

    return load
