"""The shipped scenarios: valid, the paper's values, a schema that is up to date."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from rodplan.dsl import check, load_scenario, scenario_json_schema
from rodplan.dsl.sheet import SheetScenario

ROOT = Path(__file__).resolve().parents[2]
SCENARIOS = sorted((ROOT / "scenarios").glob("*.yaml"))
SCHEMA = ROOT / "scenarios" / "rodplan.schema.json"


def test_enough_scenarios_are_shipped():
    names = {path.stem for path in SCENARIOS}
    assert {"paper_case1_ellipse", "paper_case2_helix", "paper_case2_helix_deg12"} <= names
    assert len(names) >= 7
    assert any(name.startswith("infeasible_") for name in names)


@pytest.mark.parametrize("path", SCENARIOS, ids=lambda p: p.stem)
def test_shipped_scenario_is_valid_and_points_at_the_schema(path):
    assert path.read_text(encoding="utf-8").startswith(
        "# yaml-language-server: $schema=rodplan.schema.json\n"
    )
    scenario = load_scenario(path)
    assert scenario.name == path.stem
    assert [d.render() for d in check(scenario) if d.is_error] == []


def test_the_shipped_scenarios_exercise_the_language():
    loaded = [load_scenario(path) for path in SCENARIOS]
    scenarios = [s for s in loaded if not isinstance(s, SheetScenario)]
    sheets = [s for s in loaded if isinstance(s, SheetScenario)]
    surfaces = {f.surface_key for s in sheets for f in (s.formations.initial, s.formations.final)}
    assert surfaces >= {"plane", "cap"}
    assert {o.shape_key for s in sheets for o in s.obstacles} >= {"sphere", "box"}
    shapes = {o.shape_key for s in scenarios for o in s.obstacles}
    assert shapes >= {"sphere", "box", "polytope", "halfspace"}
    curves = {f.curve_key for s in scenarios for f in (s.formations.initial, s.formations.final)}
    assert curves >= {"line", "ellipse", "helix", "points"}
    assert curves & {"arc", "bezier"}
    assert any(not s.time.is_free for s in scenarios)
    assert any(s.formations.final.attitude == "tangent" for s in scenarios)
    assert any(s.discretization.elevate != (0, 0) for s in scenarios)
    assert any(s.discretization.split != (1, 1) for s in scenarios)


def test_case1_is_table_one():
    s = load_scenario(ROOT / "scenarios" / "paper_case1_ellipse.yaml")
    assert s.formations.initial.line.start == (0, 0, 0)
    assert s.formations.initial.line.end == (0, 0, 0.24)
    assert s.length == pytest.approx(0.24)
    e = s.formations.final.ellipse
    assert e.center == (0.1, 0.1, 0.1)
    assert e.semi_axes == (0.2, 0.1)
    assert e.angles == (0, pytest.approx(math.pi / 2))
    assert e.axes[0] == pytest.approx((0.53 / 0.99424, 0.26 / 0.99424, 0.80 / 0.99424), abs=1e-5)
    assert s.formations.final.parameterization == "arc_length"
    (obstacle,) = s.obstacles
    assert obstacle.sphere.center == (0.11, 0.05, 0.16)
    assert obstacle.sphere.radius == 0.03
    _paper_bounds(s)


def test_case2_is_table_one():
    for name, degree in (("paper_case2_helix", (6, 6)), ("paper_case2_helix_deg12", (12, 6))):
        s = load_scenario(ROOT / "scenarios" / f"{name}.yaml")
        h = s.formations.final.helix
        assert h.radius == 0.01
        assert h.pitch == pytest.approx(0.02 * math.pi)
        assert h.slope == pytest.approx(math.pi / 4)
        assert h.length == pytest.approx(0.24)
        assert h.turns == pytest.approx(2.7, abs=0.01)
        (obstacle,) = s.obstacles
        assert obstacle.sphere.center == (0.06, 0.05, 0.08)
        assert obstacle.sphere.radius == 0.04
        assert s.discretization.degree == degree
        _paper_bounds(s)


def _paper_bounds(s):
    b = s.bounds
    assert (b.strain, b.bending, b.speed, b.angular_rate) == ((0.7, 2.25), 1.55, 0.35, 2.5)
    assert s.discretization.degree[1] == 6


def test_the_shipped_schema_is_up_to_date():
    shipped = json.loads(SCHEMA.read_text(encoding="utf-8"))
    assert shipped == scenario_json_schema(), (
        "regenerate: rodplan schema > scenarios/rodplan.schema.json"
    )
