"""The scenario language: frozen pydantic models, YAML loading with a source map, checks.

This package imports nothing else of rodplan's.

The pipeline's first two steps::

    scenario = load_scenario("scenarios/paper_case1_ellipse.yaml")  # or loads_scenario(text)
    diagnostics = check(scenario)          # errors, warnings, notes with positions

Every user mistake is one :class:`ScenarioError` carrying :class:`Diagnostic`
items rendered ``FILE:LINE:COLUMN: key.path: message (found ..., expected ...)``.
"""

from rodplan.dsl import geometry
from rodplan.dsl.check import check, check_or_raise
from rodplan.dsl.errors import Diagnostic, ScenarioError, format_path, safe_text
from rodplan.dsl.expressions import ExpressionError, evaluate
from rodplan.dsl.loader import load_scenario, loads_scenario
from rodplan.dsl.models import (
    Arc,
    Bezier,
    Bounds,
    Box,
    Cost,
    CostTerm,
    Discretization,
    Ellipse,
    Ellipsoid,
    EulerAttitude,
    FinalFormation,
    Formation,
    Formations,
    Halfspace,
    Helix,
    InitialFormation,
    LeaderTarget,
    LeaderTargets,
    LeaderTracking,
    Line,
    Obstacle,
    Points,
    Polytope,
    Rod,
    Scenario,
    Solver,
    Sphere,
    Time,
    travel_distance,
)
from rodplan.dsl.schema import scenario_json_schema
from rodplan.dsl.yaml_source import SourceMap, SourcePosition

__all__ = [
    "Arc",
    "Bezier",
    "Bounds",
    "Box",
    "Cost",
    "CostTerm",
    "Diagnostic",
    "Discretization",
    "Ellipse",
    "Ellipsoid",
    "EulerAttitude",
    "ExpressionError",
    "FinalFormation",
    "Formation",
    "Formations",
    "Halfspace",
    "Helix",
    "InitialFormation",
    "LeaderTarget",
    "LeaderTargets",
    "LeaderTracking",
    "Line",
    "Obstacle",
    "Points",
    "Polytope",
    "Rod",
    "Scenario",
    "ScenarioError",
    "Solver",
    "SourceMap",
    "SourcePosition",
    "Sphere",
    "Time",
    "check",
    "check_or_raise",
    "evaluate",
    "format_path",
    "geometry",
    "load_scenario",
    "loads_scenario",
    "safe_text",
    "scenario_json_schema",
    "travel_distance",
]
