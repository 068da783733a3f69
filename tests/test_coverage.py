"""Coverage by construction: every bound and every obstacle shape of the language is
compiled, certified and drawn, so a new one cannot compile and never be certified.

The lists come from the models themselves (``Bounds.model_fields``, the shapes
of ``Obstacle``), not from a list kept by hand.
"""

from __future__ import annotations

import typing
from pathlib import Path

import pytest

from rodplan.compiler.compile import compile_scenario
from rodplan.dsl import load_scenario
from rodplan.dsl.models import Bounds, Obstacle, Shape
from rodplan.solvers.certificate import certify

ROOT = Path(__file__).resolve().parents[1]
CASE1 = ROOT / "scenarios" / "paper_case1_ellipse.yaml"

SHAPES = {cls.kind: cls for cls in typing.get_args(Shape)}
"""Every obstacle shape, by its key."""

EXAMPLES = {
    "sphere": {"center": [0.1, 0.05, 0.15], "radius": 0.02},
    "ellipsoid": {"center": [0.1, 0.05, 0.15], "semi_axes": [0.02, 0.03, 0.02],
                  "euler": [0, 0, "30deg"]},
    "box": {"center": [0.1, 0.05, 0.15], "size": [0.03, 0.03, 0.03], "euler": [0, "20deg", 0]},
    "polytope": {"vertices": [[0.08, 0.03, 0.13], [0.12, 0.03, 0.13], [0.1, 0.07, 0.13],
                              [0.1, 0.05, 0.17]]},
    "halfspace": {"normal": [0, 0, 1], "point": [0, 0, -0.5]},
}
"""One small obstacle of each shape near Case 1's path."""

EXTRA_BOUNDS = {"acceleration": 5.0}
"""Values for the bounds Case 1 leaves out."""


def test_every_shape_and_bound_of_the_models_is_listed_here():
    assert set(SHAPES) == set(Obstacle.one_of) == set(EXAMPLES)
    assert set(Bounds.model_fields) - set(EXTRA_BOUNDS) <= \
        set(load_scenario(CASE1).bounds.model_dump(exclude_none=True))


def with_everything(shape: str):
    """Case 1 at (4, 4) with every bound set and one obstacle of ``shape``."""
    base = load_scenario(CASE1)
    data = base.model_dump(mode="json")
    data["bounds"].update(EXTRA_BOUNDS)
    data["obstacles"] = [{shape: EXAMPLES[shape]}]
    data["discretization"]["degree"] = [4, 4]
    from rodplan.dsl.loader import validate_data

    return validate_data(data, base.source)


@pytest.mark.parametrize("shape", sorted(EXAMPLES))
def test_every_bound_and_shape_is_compiled_and_certified(shape, case1_solved):
    scenario = with_everything(shape)
    rows = compile_scenario(scenario).rows_by_key()
    bounds = [f"bounds.{name}" for name in Bounds.model_fields]
    assert [key for key in [*bounds, "obstacles[0]"] if key not in rows] == []
    solution, _ = case1_solved  # any plan of the same rod: the entries are what matters
    judged = {entry.key for entry in certify(solution, scenario, agents=4).entries
              if entry.passed is not None}
    assert [key for key in [*bounds, "obstacles[0]"] if key not in judged] == []


def test_the_kinematics_rows_and_their_certificate_entries_share_one_key(case1_solved):
    from rodplan.compiler.terms.kinematics import KEY

    scenario = with_everything("sphere")
    lifted = scenario.model_copy(update={"discretization": scenario.discretization.model_copy(
        update={"formulation": "paper"})})
    labels = {block.origin.label: block.origin.key for block in compile_scenario(lifted).blocks}
    assert {key for label, key in labels.items() if label.startswith("kinematics")} == {KEY}
    solution, _ = case1_solved
    kinematic = [entry for entry in certify(solution, scenario, agents=4).entries
                 if entry.quantity.startswith("norm(") and " - " in entry.quantity]
    assert kinematic
    assert {entry.key for entry in kinematic} == {KEY}


def test_every_shape_has_an_entry_in_each_dispatch_table():
    """The tables that dispatch on a shape's key: one entry per shape, none left out."""
    from rodplan.compiler.table import CLEARANCE_ROWS
    from rodplan.dsl.geometry import DISTANCES
    from rodplan.recording import ARCHETYPES
    from rodplan.solvers.gjk import SUPPORTS

    for table in (CLEARANCE_ROWS, DISTANCES, SUPPORTS, ARCHETYPES):
        assert set(table) == set(SHAPES)


def test_every_bound_and_shape_is_drawn(case1_solved):
    """The recording plots each bound's ratio over time and draws each obstacle's shape."""
    import numpy as np

    from rodplan.recording import bound_series, obstacle_archetype
    from rodplan.solvers.margins import BOUND_QUANTITIES, motion_norms

    assert set(BOUND_QUANTITIES) == set(Bounds.model_fields)
    solution, _ = case1_solved
    unit = np.linspace(0.0, 1.0, 5)
    assert set(motion_norms(solution, unit, unit)) == set(BOUND_QUANTITIES)
    series = bound_series(solution, with_everything("sphere"), np.linspace(0, 1, 5))
    drawn = {"strain" if key.startswith("strain_") else key for key in series} - {"limit"}
    assert drawn == set(Bounds.model_fields)
    for shape in SHAPES:
        scenario = with_everything(shape)
        assert obstacle_archetype(scenario.obstacles[0].shape, np.zeros(3), 1.0) is not None
