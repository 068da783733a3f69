"""Obstacles that move: the plan that knows the motion clears it, certified; a plan that
takes the obstacle for one at rest does not."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import rodplan
from rodplan.compiler.compile import compile_scenario
from rodplan.dsl import geometry
from rodplan.dsl.loader import validate_data
from rodplan.solvers.certificate import relative_surface
from rodplan.solvers.margins import motion_margins

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"


def at_rest(scenario):
    """The scenario with its ball at rest where it is at t = 0."""
    data = scenario.model_dump(mode="json")
    data["obstacles"][0]["sphere"]["velocity"] = None
    return validate_data(data, scenario.source)


def dense_clearance(solution, shape) -> float:
    """The smallest distance from r(s, t) to the ball at t, on a dense grid (a check): its
    centre at ``center + velocity t + acceleration t^2 / 2``, written out."""
    times = np.linspace(0.0, solution.horizon, 401)
    r = solution.sample("r", np.linspace(0.0, solution.length, 101), times)  # (S, T, 3)
    centre = np.asarray(shape.center) + np.outer(times, shape.velocity)
    if getattr(shape, "acceleration", None) is not None:
        centre = centre + 0.5 * np.outer(times**2, shape.acceleration)
    return float((np.linalg.norm(r - centre[None], axis=-1) - shape.radius).min())


def assert_knowing_clears_and_naive_hits(scenario, knowing, naive) -> None:
    """The plan that knows the ball's motion is certified and clears it on a dense check;
    the plan made for a simpler motion is certified for that one, not for the true ball:
    a dense check, ``rodplan verify`` and the dense margins all find it inside."""
    shape = scenario.obstacles[0].shape
    assert knowing.solution.status == "solved"
    assert knowing.certificate.passed
    (entry,) = [e for e in knowing.certificate.entries if e.key == "obstacles[0]"]
    assert entry.passed
    assert entry.lower >= 0.0
    assert dense_clearance(knowing.solution, shape) >= entry.lower - 1e-9
    assert naive.solution.status == "solved"
    assert naive.certificate.passed
    assert dense_clearance(naive.solution, shape) < -0.01
    verdict = rodplan.verify(naive.solution, scenario)
    assert [e.key for e in verdict.failures] == ["obstacles[0]"]
    margins = {m.key: m for m in motion_margins(naive.solution, scenario)}
    assert margins["obstacles[0]"].value < -0.01


@pytest.fixture(scope="module")
def crossing():
    from rodplan.dsl.loader import load_scenario

    scenario = load_scenario(SCENARIOS / "crossing_ball.yaml")
    return scenario, rodplan.plan(scenario), rodplan.plan(at_rest(scenario))


def test_the_plan_that_knows_the_motion_clears_the_ball_and_the_static_one_does_not(crossing):
    assert_knowing_clears_and_naive_hits(*crossing)


def test_the_surface_seen_from_a_moving_obstacle_is_r_less_its_drift(case1_solved):
    solution, scenario = case1_solved
    shape = scenario.obstacles[0].shape.model_copy(update={"velocity": (0.1, -0.2, 0.3)})
    relative = relative_surface(solution, shape)
    s, t = np.linspace(0, 1, 5), np.linspace(0, 1, 7)
    from rodplan.compiler import bernstein as bz

    expected = bz.evaluate_surface(solution.fields["r"], s, t) - \
        np.outer(t * solution.horizon, shape.velocity)[None]
    assert np.allclose(bz.evaluate_surface(relative, s, t), expected, atol=1e-12)
    at_rest_shape = scenario.obstacles[0].shape
    assert relative_surface(solution, at_rest_shape) is solution.fields["r"]
    assert np.allclose(geometry.offset_coefficients(shape.model_copy(
        update={"velocity": (1, 0, 0)}), 2.0, 4)[:, 0],
                       [0, 0.5, 1.0, 1.5, 2.0])


def test_the_velocity_is_a_parameter_of_the_nlp(load_case):
    nlp = compile_scenario(load_case("crossing_ball"))
    keys = {entry.key for entry in nlp.parameters}
    assert "obstacles[0].velocity" in keys
    static = compile_scenario(at_rest(load_case("crossing_ball")))
    assert "obstacles[0].velocity" not in {entry.key for entry in static.parameters}


def test_relative_points_see_the_obstacle_at_rest():
    from rodplan.dsl.models import Sphere

    ball = Sphere(center=(0, 0, 0), radius=0.1, velocity=(1, 0, 0))
    points = np.array([[2.0, 0, 0], [2.0, 0, 0]])
    seen = geometry.relative_points(ball, points, np.array([2.0, 0.0]))
    assert np.allclose(geometry.obstacle_distance(ball, seen), [-0.1, 1.9])
    assert not geometry.is_moving(Sphere(center=(0, 0, 0), radius=0.1))
    assert not geometry.is_moving(Sphere(center=(0, 0, 0), radius=0.1, velocity=(0, 0, 0)))


@pytest.mark.parametrize("shape", ["box", "polytope", "ellipsoid"])
def test_every_shape_that_translates_is_cleared_as_it_moves(shape):
    """The ball of ``crossing_ball`` replaced by another shape moving alike: the plan is
    certified, and a dense check against the shape where it is at each t agrees."""
    from rodplan.dsl.loader import load_scenario

    base = load_scenario(SCENARIOS / "crossing_ball.yaml")
    data = base.model_dump(mode="json")
    centre, velocity = [0.134, 0.118, 0.142], [0.0, -0.2, 0.0]
    corners = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]) * 0.025
    data["obstacles"] = [{"name": "moving", shape: {
        "box": {"center": centre, "size": [0.05, 0.05, 0.05], "velocity": velocity},
        "polytope": {"vertices": (np.array(centre) + corners).tolist(), "velocity": velocity},
        "ellipsoid": {"center": centre, "semi_axes": [0.03, 0.025, 0.02],
                      "velocity": velocity},
    }[shape]}]
    scenario = validate_data(data, base.source)
    planned = rodplan.plan(scenario)
    assert planned.solution.status == "solved", planned.solution.diagnosis
    (entry,) = [e for e in planned.certificate.entries if e.key == "obstacles[0]"]
    assert entry.passed
    solution, body = planned.solution, scenario.obstacles[0].shape
    times = np.linspace(0.0, solution.horizon, 301)
    r = solution.sample("r", np.linspace(0.0, solution.length, 81), times)
    seen = geometry.relative_points(body, r, times[None, :])
    dense = geometry.obstacle_distance(body, seen.reshape(-1, 3)).min()
    assert dense >= entry.lower - 1e-9
    assert dense >= -1e-6


# ----------------------------------------------------------------- accelerating obstacles


@pytest.fixture(scope="module")
def thrown():
    from rodplan.dsl.loader import load_scenario

    scenario = load_scenario(SCENARIOS / "thrown_ball.yaml")
    data = scenario.model_dump(mode="json")
    data["obstacles"][0]["sphere"]["acceleration"] = None
    straight = validate_data(data, scenario.source)
    return scenario, rodplan.plan(scenario), rodplan.plan(straight)


def test_the_plan_that_knows_the_parabola_clears_the_thrown_ball_and_a_straight_one_not(
        thrown):
    """The straight one: planned for a ball flying straight on at its initial velocity."""
    assert_knowing_clears_and_naive_hits(*thrown)


def test_the_offset_coefficients_are_the_parabola_in_unit_time():
    from rodplan.compiler import bernstein as bz
    from rodplan.dsl.models import Sphere

    ball = Sphere(center=(1, 2, 3), radius=0.1, velocity=(0.3, -0.2, 0.5),
                  acceleration=(0.1, 0.0, -9.81))
    horizon, tau = 1.7, np.linspace(0.0, 1.0, 9)
    for n in (2, 3, 6):
        coefficients = geometry.offset_coefficients(ball, horizon, n)
        assert coefficients.shape == (n + 1, 3)
        np.testing.assert_allclose(bz.evaluate_curve(coefficients, tau),
                                   geometry.obstacle_offset(ball, horizon * tau), atol=1e-12)
    with pytest.raises(ValueError, match="n >= 2"):
        geometry.offset_coefficients(ball, horizon, 1)
    assert geometry.is_moving(Sphere(center=(0, 0, 0), radius=0.1, acceleration=(0, 0, -1)))
    assert not geometry.is_accelerating(ball.model_copy(update={"acceleration": None}))
    # its velocity is the offset's derivative (central differences of the parabola: exact)
    times, step = np.array([0.0, 0.4, 1.3]), 1e-3
    np.testing.assert_allclose(
        geometry.obstacle_rate(ball, times),
        (geometry.obstacle_offset(ball, times + step)
         - geometry.obstacle_offset(ball, times - step)) / (2 * step), atol=1e-9)
    np.testing.assert_allclose(geometry.obstacle_rate(ball, 0.0), ball.velocity)


def test_the_surface_seen_from_an_accelerating_obstacle_is_r_less_its_parabola(case1_solved):
    from rodplan.compiler import bernstein as bz

    solution, scenario = case1_solved
    shape = scenario.obstacles[0].shape.model_copy(
        update={"velocity": (0.1, -0.2, 0.3), "acceleration": (0.0, 0.5, -1.0)})
    relative = relative_surface(solution, shape)
    s, t = np.linspace(0, 1, 5), np.linspace(0, 1, 7)
    expected = bz.evaluate_surface(solution.fields["r"], s, t) - \
        geometry.obstacle_offset(shape, t * solution.horizon)[None]
    np.testing.assert_allclose(bz.evaluate_surface(relative, s, t), expected, atol=1e-12)


def test_the_acceleration_is_a_parameter_and_the_drifted_surfaces_are_the_parabolas(
        load_case):
    """The surfaces the rows are written on (CasADi, T a symbol) against the numeric
    ``seen_from`` the certificate uses."""
    import casadi as ca

    from rodplan.compiler.terms import obstacles

    scenario = load_case("thrown_ball")
    nlp = compile_scenario(scenario)
    assert {"obstacles[0].velocity", "obstacles[0].acceleration"} <= \
        {entry.key for entry in nlp.parameters}
    # the drift of the surfaces, symbolically, against the numbers
    horizon = ca.SX.sym("T")
    r = [ca.SX.sym(f"r{k}", 7, 7) for k in range(3)]
    from rodplan.compiler.surfaces import Surfaces

    shape = scenario.obstacles[0].shape
    surfaces = Surfaces(r=r, theta=r, l=r, h=r, v=r, w=r, horizon=horizon, length=1.0,
                        degree=(6, 6))
    moved = obstacles.drifted(surfaces, shape.velocity, shape.acceleration)
    values = np.random.default_rng(3).normal(size=(7, 7, 3))
    function = ca.Function("drift", [*r, horizon], moved.r)
    out = np.stack([np.array(part) for part in function(*[values[..., k] for k in range(3)],
                                                          1.4)], axis=-1)
    np.testing.assert_allclose(out, obstacles.seen_from(values, shape, 1.4), atol=1e-12)
    # a sheet's volume (time the axis before the last) loses the same offset per column
    volume = np.random.default_rng(4).normal(size=(3, 4, 7, 3))
    np.testing.assert_allclose(obstacles.seen_from(volume, shape, 1.4)[1, 2],
                               obstacles.seen_from(volume[1], shape, 1.4)[2], atol=1e-15)
    # the symbolic drift refuses an acceleration at degree 1, as the numbers do
    line = [ca.SX.sym(f"q{k}", 7, 2) for k in range(3)]
    with pytest.raises(ValueError, match="n >= 2"):
        obstacles.drifted_components(line, shape.velocity, shape.acceleration, horizon)
