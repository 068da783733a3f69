"""Every key of the language is accepted with its meaning and round-trips unchanged."""

from __future__ import annotations

import json
import math

import pytest
import yaml

from rodplan.dsl import ScenarioError, loads_scenario
from rodplan.dsl.models import (
    HORIZON_GUESS_FACTOR,
    Bounds,
    Cost,
    Discretization,
    FinalFormation,
    Formations,
    InitialFormation,
    LeaderTarget,
    LeaderTracking,
    Obstacle,
    Rod,
    Scenario,
    Solver,
    Time,
)

# The language reference's keys, table by table (scenario-language.md).
SPEC_KEYS = {
    Scenario: {
        "name",
        "description",
        "formation",
        "formations",
        "obstacles",
        "margin",
        "bounds",
        "time",
        "cost",
        "discretization",
        "solver",
    },
    Rod: {"length", "agents", "separation"},  # separation: issue 16's extension
    Formations: {"initial", "final"},
    InitialFormation: {
        "line",
        "arc",
        "ellipse",
        "helix",
        "bezier",
        "points",
        "parameterization",
        "fit",
        "attitude",
        "at_rest",
        "weight",
        "up",
    },
    Obstacle: {"sphere", "ellipsoid", "box", "polytope", "halfspace", "margin", "name"},
    Bounds: {"strain", "bending", "speed", "angular_rate", "acceleration", "pitch"},
    Time: {"horizon", "bounds", "guess"},
    Cost: {"leader_tracking", "time", "energy", "acceleration"},
    LeaderTracking: {"weight", "targets"},
    LeaderTarget: {"position", "euler"},
    Discretization: {"degree", "elevate", "split", "formulation"},
    Solver: {"name", "max_iter", "max_time", "tol", "initial_guess", "options"},
}


@pytest.mark.parametrize("model", list(SPEC_KEYS), ids=lambda m: m.__name__)
def test_models_have_exactly_the_keys_of_the_spec(model):
    assert set(model.model_fields) == SPEC_KEYS[model]
    assert set(FinalFormation.model_fields) == SPEC_KEYS[InitialFormation]


BOUNDS = """
bounds:
  strain: [0.7, 2.25]
  bending: 1.55
  speed: 0.35
  angular_rate: 2.5
"""

# Every key of the language at least once across these texts.
EVERY_KEY = [
    """
name: every-key_1
description: all top-level keys
formation: {length: 1.2, agents: 5}
formations:
  initial:
    arc: {center: [0, 0, 1], radius: 0.5, normal: [0, 0, 2], start_angle: 0,
          end_angle: 120deg, reference: [1, 1, 0]}
    parameterization: uniform
    fit: soft
    weight: 50
    attitude: tangent
    up: [0, 0, 3]
    at_rest: false
  final:
    helix: {center: [3, 0, 0], axis: [0, 0, 1], radius: 0.2, slope: pi/8, turns: 0.7,
            phase: 0.3, reference: [0, 1, 0]}
    fit: project
    attitude: {euler: [0.1, -0.2, 90deg]}
    at_rest: true
obstacles:
  - sphere: {center: [1.5, 0, 5], radius: 0.1}
    name: ball
    margin: 0.05
  - ellipsoid: {center: [1.5, 0, -5], semi_axes: [0.3, 0.2, 0.1], euler: [0, 0.1, 0.2]}
  - box: {center: [1.5, 5, 0], size: [0.2, 0.3, 0.4], euler: [0.1, 0, 0]}
  - polytope: {vertices: [[1, -5, 0], [2, -5, 0], [1, -4, 0], [1, -5, 1]]}
  - halfspace: {normal: [0, 0, 1], point: [0, 0, -3]}
margin: 0.01
bounds:
  strain: [0.5, 3]
  bending: 10
  speed: 2
  angular_rate: 5
  acceleration: 4
  pitch: 70deg
time:
  horizon: free
  bounds: [0.5, 50]
  guess: 4
cost:
  leader_tracking:
    weight: 2
    targets:
      first: {position: [3, 0, 0], euler: [0, 0, 0]}
      last: {position: [3, 0, 1]}
  time: 1
  energy: {weight: 0.5}
  acceleration: 0.1
discretization:
  degree: [8, 5]
  elevate: [1, 2]
  split: [3, 2]
  formulation: paper
solver:
  name: ipopt
  max_iter: 100
  max_time: 30
  tol: 1e-8
  initial_guess: static
  options: {ipopt.linear_solver: mumps, mu_strategy: adaptive, nlp_scaling_max_gradient: 10}
""",
    """
formations:
  initial:
    ellipse: {center: [0, 0, 0], semi_axes: [0.2, 0.1], axes: [[0.53, 0.26, 0.80],
              [0.45, -0.89, 0]], angles: [0, pi/2]}
  final:
    bezier: [[0, 1, 0], [0.1, 1.1, 0], [0.2, 1, 0]]
time: {horizon: 3}
discretization: {elevate: 2}
"""
    + BOUNDS,
    """
formations:
  initial:
    points: {points: [[0, 0, 0], [0.1, 0, 0], [0.2, 0.05, 0]]}
  final:
    line: {start: [0, 1, 0], end: [0.2, 1, 0]}
    fit: exact
cost: {}
"""
    + BOUNDS,
    """
formations:
  initial:
    bezier: {points: [[0, 0, 0], [0.1, 0.1, 0], [0.2, 0, 0]]}
  final:
    points: [[0, 1, 0], [0.1, 1, 0], [0.2, 1.05, 0]]
    parameterization: arc_length
"""
    + BOUNDS,
]


@pytest.mark.parametrize("text", EVERY_KEY)
def test_normalized_scenario_round_trips_through_json_and_yaml(text):
    scenario = loads_scenario(text, filename="every.yaml")
    dumped = scenario.model_dump(mode="json")
    again = loads_scenario(json.dumps(dumped), filename="again.yaml")
    assert again.model_dump(mode="json") == dumped
    third = loads_scenario(yaml.safe_dump(dumped), filename="third.yaml")
    assert third.model_dump(mode="json") == dumped
    assert Scenario.model_validate(dumped).model_dump(mode="json") == dumped


def test_every_key_is_read_with_its_meaning():
    s = loads_scenario(EVERY_KEY[0], filename="x.yaml")
    assert s.name == "every-key_1"
    assert s.length == 1.2
    assert s.formation.agents == 5
    initial = s.formations.initial
    assert initial.curve_key == "arc"
    assert initial.arc.normal == (0.0, 0.0, 1.0)
    assert initial.arc.end_angle == pytest.approx(2 * math.pi / 3)
    assert (initial.parameterization, initial.fit, initial.weight) == ("uniform", "soft", 50)
    assert initial.attitude == "tangent"
    assert initial.up == (0.0, 0.0, 1.0)
    assert initial.at_rest is False
    final = s.formations.final
    helix = final.curve
    assert helix.pitch == pytest.approx(2 * math.pi * 0.2 * math.tan(math.pi / 8))
    assert helix.length == pytest.approx(
        0.7 * 2 * math.pi * math.hypot(0.2, helix.pitch / (2 * math.pi))
    )
    assert final.attitude.euler == pytest.approx((0.1, -0.2, math.pi / 2))
    assert [o.shape_key for o in s.obstacles] == [
        "sphere",
        "ellipsoid",
        "box",
        "polytope",
        "halfspace",
    ]
    assert s.obstacle_margin(s.obstacles[0]) == 0.05
    assert s.obstacle_margin(s.obstacles[1]) == 0.01
    assert s.bounds.pitch == pytest.approx(math.radians(70))
    assert s.bounds.acceleration == 4
    assert s.time.is_free
    assert s.time.bounds == (0.5, 50)
    assert s.time.guess == 4
    targets = s.cost.leader_tracking.targets
    assert targets.first.euler == (0, 0, 0)
    assert targets.last.position == (3, 0, 1)
    assert targets.last.euler == pytest.approx((0.1, -0.2, math.pi / 2))  # from the final attitude
    assert set(s.cost.terms()) == {"leader_tracking", "time", "energy", "acceleration"}
    assert s.cost.energy.weight == 0.5
    assert s.discretization.degree == (8, 5)
    assert s.discretization.elevate == (1, 2)
    assert s.discretization.split == (3, 2)
    assert s.discretization.formulation == "paper"
    assert s.solver.options == {"linear_solver": "mumps", "mu_strategy": "adaptive",
                                "nlp_scaling_max_gradient": 10.0}
    assert s.solver.max_time == 30
    assert s.solver.tol == 1e-8
    assert s.solver.initial_guess == "static"


def test_defaults_of_the_spec():
    s = loads_scenario(
        "formations:\n  initial:\n    line: {start: [0, 0, 0], end: [0, 0, 0.24]}\n"
        "  final:\n    line: {start: [1, 0, 0], end: [1, 0, 0.24]}\n" + BOUNDS,
        filename="dir/my case.yaml",
    )
    assert s.name == "my_case"
    assert s.description == ""
    assert s.length == pytest.approx(0.24)
    assert s.formation.agents == 10
    assert s.formations.initial.attitude.euler == (0, 0, 0)
    assert s.formations.initial.at_rest is True
    assert s.formations.final.attitude == "free"
    assert s.formations.final.at_rest is False
    for formation in (s.formations.initial, s.formations.final):
        assert (formation.fit, formation.parameterization, formation.weight) == (
            "project",
            "arc_length",
            100,
        )
        assert formation.up == (0, 0, 1)
    assert s.obstacles == ()
    assert s.margin == 0
    assert s.bounds.pitch == pytest.approx(math.radians(80))
    assert s.bounds.acceleration is None
    assert s.time.horizon == "free"
    assert s.time.bounds == (0.01, 1000)
    assert s.time.guess == pytest.approx(HORIZON_GUESS_FACTOR * 1.0 / 0.35)
    assert s.cost.leader_tracking.weight == 1
    assert set(s.cost.terms()) == {"leader_tracking"}
    assert s.cost.leader_tracking.targets.first.position == (1, 0, 0)
    assert s.cost.leader_tracking.targets.last.position == pytest.approx((1, 0, 0.24))
    assert s.cost.leader_tracking.targets.last.euler is None
    d = s.discretization
    assert (d.degree, d.elevate, d.split, d.formulation) == ((6, 6), (0, 0), "auto", "certified")
    assert (d.adaptive, d.grid) == (True, (1, 1))
    solver = s.solver
    assert (solver.name, solver.max_iter, solver.tol, solver.initial_guess) == (
        "ipopt",
        3000,
        1e-6,
        "interpolate",
    )
    assert solver.options == {}
    assert solver.max_time is None


def test_ellipse_axes_are_normalized_and_orthogonalized():
    s = loads_scenario(EVERY_KEY[1], filename="x.yaml")
    u1, u2 = s.formations.initial.ellipse.axes
    assert math.hypot(*u1) == pytest.approx(1)
    assert math.hypot(*u2) == pytest.approx(1)
    assert sum(a * b for a, b in zip(u1, u2, strict=True)) == pytest.approx(0, abs=1e-15)
    assert s.formations.initial.ellipse.orthogonalized == pytest.approx(0.00716, abs=1e-5)


def test_scenario_is_frozen_and_keeps_its_source():
    s = loads_scenario(EVERY_KEY[1], filename="x.yaml")
    with pytest.raises(ValueError, match="frozen"):
        s.margin = 3  # type: ignore[misc]
    position = s.position(("bounds", "speed"))
    assert (position.file, position.line, position.column) == ("x.yaml", 14, 10)
    assert str(s.position(("bounds", "pitch"))) == "x.yaml:12:3"  # a default: its mapping
    assert s.source_file == "x.yaml"
    assert s.position(("formations", "final", "bezier", "points", 1)).line == 7
    built = Scenario.model_validate(s.model_dump(mode="json"))
    assert built.position(("bounds",)) is None


SPLIT_TEXT = """
formations:
  initial: {line: {start: [0, 0, 0], end: [0, 0, 1]}}
  final: {line: {start: [1, 0, 0], end: [1, 0, 1]}}
""" + BOUNDS + """
discretization:
  split: SPLIT
"""


@pytest.mark.parametrize(("value", "expected"), [
    ("aut", "split.yaml:13:10: discretization.split: not an accepted split (found 'aut', "
            "expected 'auto' or a list of 2 integers >= 1: [p, q]; did you mean 'auto'?)"),
    ("[2]", "split.yaml:13:10: discretization.split: wrong number of items (found a list of "
            "1 item, expected 'auto' or a list of 2 integers >= 1: [p, q])"),
    ("[0, 1]", "split.yaml:13:10: discretization.split: each piece count must be >= 1 (found "
               "a list of 2 items, expected 'auto' or a list of 2 integers >= 1: [p, q])"),
    ("3", "split.yaml:13:10: discretization.split: not a list (found 3, expected 'auto' or a "
          "list of 2 integers >= 1: [p, q])"),
])
def test_a_bad_split_gives_one_message(value, expected):
    with pytest.raises(ScenarioError) as caught:
        loads_scenario(SPLIT_TEXT.replace("SPLIT", value), filename="split.yaml")
    assert [d.render() for d in caught.value.diagnostics] == [expected]


@pytest.mark.parametrize(("value", "split"), [("auto", "auto"), ("[2, 3]", (2, 3)),
                                              ("['2', 1]", (2, 1))])
def test_split_is_auto_or_a_pair(value, split):
    scenario = loads_scenario(SPLIT_TEXT.replace("SPLIT", value), filename="split.yaml")
    assert scenario.discretization.split == split
    assert scenario.discretization.grid == ((1, 1) if split == "auto" else split)
