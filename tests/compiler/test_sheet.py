"""The sheet's transcription: independent of the agents, rows traced, sound on a dense check."""

from __future__ import annotations

from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from rodplan.compiler import volume as vol
from rodplan.compiler.sheet import (
    TIGHT,
    compile_sheet,
    energy,
    fit_edge,
    greville,
    initial_volume,
    rate_gain,
)
from rodplan.dsl import load_scenario
from rodplan.solvers.backends import structure_key

from ..solvers.sheet_dense import dense_values

ROOT = Path(__file__).resolve().parents[2]
DOME = ROOT / "scenarios" / "sheet_dome.yaml"


def with_agents(scenario, agents):
    sheet = scenario.formation.sheet.model_copy(update={"agents": agents})
    return scenario.model_copy(update={"formation": scenario.formation.model_copy(
        update={"sheet": sheet})})


def test_the_nlp_is_the_same_for_ten_by_ten_and_a_million_agents():
    base = load_scenario(DOME)
    small, large = (compile_sheet(with_agents(base, agents)) for agents in ((10, 10),
                                                                              (1000, 1000)))
    assert structure_key(small) == structure_key(large)
    for name in ("x0", "lbx", "ubx", "lbg", "ubg", "p0"):
        np.testing.assert_array_equal(getattr(small, name), getattr(large, name))
    assert small.rows_by_key() == large.rows_by_key()
    assert (small.variables, small.constraints) == (823, 1275)


def test_every_row_is_traced_to_a_scenario_key_and_a_point_of_the_cube():
    nlp = compile_sheet(load_scenario(DOME))
    assert sum(block.count for block in nlp.blocks) == nlp.constraints
    assert {block.key for block in nlp.blocks} == {
        "bounds.speed", "bounds.stretch", "bounds.bending", "bounds.pitch",
        "bounds.angular_rate", "obstacles[0]"}
    for block in nlp.blocks:
        assert block.points.shape == (block.count, 3)
        assert block.points.min() >= 0.0
        assert block.points.max() <= 1.0
        assert block.position is not None
        assert block.position.startswith(str(DOME))
    assert nlp.block_of(nlp.constraints - 1).key == "obstacles[0]"


def test_the_edges_are_pinned_to_their_fitted_surfaces_and_at_rest():
    scenario = load_scenario(DOME)
    nlp = compile_sheet(scenario)
    m1, m2, n = nlp.degree
    lower = nlp.lbx[nlp.slices["r"]].reshape(m1 + 1, m2 + 1, n + 1, 3)
    upper = nlp.ubx[nlp.slices["r"]].reshape(m1 + 1, m2 + 1, n + 1, 3)
    first, last = fit_edge(scenario, "initial", m1, m2), fit_edge(scenario, "final", m1, m2)
    for k, expected in ((0, first), (1, first), (n - 1, last), (n, last)):  # both at rest
        np.testing.assert_array_equal(lower[:, :, k], expected)
        np.testing.assert_array_equal(upper[:, :, k], expected)
    assert np.all(np.isinf(lower[:, :, 2]))


def test_a_plane_is_fitted_exactly_and_a_cap_closely():
    scenario = load_scenario(DOME)
    plane = fit_edge(scenario, "initial", 4, 4)
    u = np.linspace(0, 1, 7)
    values = vol.evaluate_volume(plane[:, :, None, :], u, u, [0.0])[:, :, 0]
    xx, yy = np.meshgrid(u, u, indexing="ij")
    np.testing.assert_allclose(values, scenario.formations.initial.points(xx, yy, (1, 1)),
                               atol=1e-12)
    cap = fit_edge(scenario, "final", 4, 4)
    fitted = vol.evaluate_volume(cap[:, :, None, :], u, u, [0.0])[:, :, 0]
    radius = np.linalg.norm(fitted - np.array([0, 0, 0.5]), axis=-1)
    assert np.abs(radius - 0.5).max() < 5e-3


def test_energy_bounds_the_integral_from_above():
    rng = np.random.default_rng(3)
    degrees = (2, 3, 2)
    values = rng.normal(size=(3, 4, 3, 3))
    symbols = [ca.SX.sym(f"c{k}", 12, 3) for k in range(3)]
    bound = float(ca.Function("e", symbols, [energy(symbols, degrees)])(
        *[vol.flat(values[..., k]) for k in range(3)]))
    grid = np.linspace(0, 1, 61)
    sampled = np.sum(vol.evaluate_volume(values, grid, grid, grid) ** 2, axis=-1)
    integral = sampled.mean()  # a fine Riemann mean over the unit cube
    assert integral <= bound + 1e-3


def test_the_rate_gain_bounds_the_euler_rate_matrix_while_the_pitch_is_bounded():
    """sqrt(1 + sin p_max) >= ||J(theta)|| for every |pitch| <= p_max (numeric against the
    matrix of compiler.rotations), attained at the pitch bound."""
    from rodplan.compiler.rotations import rate_entries

    rng = np.random.default_rng(5)
    p_max = np.radians(60.0)
    for _ in range(200):
        roll, pitch = rng.uniform(-np.pi, np.pi), rng.uniform(-p_max, p_max)
        matrix = np.array(rate_entries(roll, pitch), dtype=float)
        assert np.linalg.norm(matrix, 2) <= rate_gain(p_max) + 1e-12
    attained = np.linalg.norm(np.array(rate_entries(0.3, p_max), dtype=float), 2)
    assert attained == pytest.approx(rate_gain(p_max))


def test_the_edges_attitudes_are_pinned_and_the_surface_frame_is_fitted():
    """The dome ends in the cap's own frame (``attitude: surface``): the pinned Euler angles
    give every agent's d3 along the sphere's outward normal, d1 along s1; it starts level
    (the plane's frame: every angle 0), and at rest both edges hold theta still."""
    from rodplan.compiler.sheet import edge_attitude, pinned_attitudes
    from rodplan.dsl import geometry

    scenario = load_scenario(DOME)
    nlp = compile_sheet(scenario)
    m1, m2, n = nlp.degree
    lower = nlp.lbx[nlp.slices["theta"]].reshape(m1 + 1, m2 + 1, n + 1, 3)
    upper = nlp.ubx[nlp.slices["theta"]].reshape(m1 + 1, m2 + 1, n + 1, 3)
    pins = pinned_attitudes(scenario, nlp.degree)
    assert sorted(pins) == [0, 1, n - 1, n]
    for k, layer in pins.items():
        np.testing.assert_array_equal(lower[:, :, k], layer)
        np.testing.assert_array_equal(upper[:, :, k], layer)
    assert np.all(np.isinf(lower[:, :, 2]))
    np.testing.assert_allclose(pins[0], 0.0, atol=1e-12)
    cap = fit_edge(scenario, "final", m1, m2)
    np.testing.assert_array_equal(pins[n], edge_attitude(scenario, "final", cap))
    u = np.linspace(0.05, 0.95, 7)
    euler = vol.evaluate_volume(pins[n][:, :, None, :], u, u, [0.0])[:, :, 0]
    frames = geometry.euler_to_matrix(euler)
    points = vol.evaluate_volume(cap[:, :, None, :], u, u, [0.0])[:, :, 0]
    outward = (points - np.array([0, 0, 0.5])) / 0.5
    assert np.abs(np.sum(frames[..., 2] * outward, axis=-1) - 1).max() < 2e-2


def test_a_free_edge_at_rest_holds_its_attitude_still_by_rows():
    scenario = load_scenario(DOME)
    final = scenario.formations.final.model_copy(update={"attitude": "free"})
    free = scenario.model_copy(update={"formations": scenario.formations.model_copy(
        update={"final": final})})
    nlp = compile_sheet(free)
    (block,) = [b for b in nlp.blocks if b.label == "at rest at the final attitude (theta_t)"]
    assert block.key == "formations.final.at_rest"
    np.testing.assert_array_equal(nlp.lbg[block.start:block.stop], 0.0)
    np.testing.assert_array_equal(nlp.ubg[block.start:block.stop], 0.0)
    assert np.all(block.points[:, 2] == 1.0)


def test_the_start_blends_the_edges_and_holds_them_still():
    scenario = load_scenario(DOME)
    start = initial_volume(scenario, (4, 4, 4))
    np.testing.assert_array_equal(start[:, :, 0], start[:, :, 1])
    np.testing.assert_array_equal(start[:, :, 3], start[:, :, 4])
    assert greville((1, 1, 1)).shape == (8, 3)


def test_the_dome_meets_every_bound_on_a_dense_check(sheet_dome_plan):
    plan = sheet_dome_plan
    assert plan.status == "solved"
    dense = dense_values(plan.solution, plan.scenario, count=25)
    bounds = plan.scenario.bounds
    lo, hi = bounds.stretch
    assert dense["speed"] <= bounds.speed
    for axis in (0, 1):
        assert lo <= dense[f"stretch_min_{axis}"] <= dense[f"stretch_max_{axis}"] <= hi
        assert dense[f"bending_{axis}"] <= bounds.bending
    assert dense["clearance_0"] >= plan.scenario.obstacle_margin(plan.scenario.obstacles[0])
    assert dense["pitch"] <= bounds.pitch
    assert dense["angular_rate"] <= bounds.angular_rate
    assert dense["angular_rate"] > 0.3 * bounds.angular_rate  # the agents do turn outward
    # and it ends as the cap around the ball: every agent 0.5 m from the ball's centre
    final = plan.agents(np.array([plan.horizon]))[:, 0]
    distance = np.linalg.norm(final - np.array([0, 0, 0.5]), axis=-1)
    assert np.abs(distance - 0.5).max() < 5e-3


def test_rows_are_stricter_than_their_bounds():
    assert 0.0 < 1.0 - TIGHT <= 1e-4


def test_each_row_is_placed_at_its_own_control_point():
    """Row tracing: with r_z = (1 + 2 u1 + u2) tau^2 the speed rows' control points are
    ((1 + 2 u1 + u2) (2 k + 1) / n)^2 at (u1, u2, tau = k / (n - 1)), so every row's
    value says where it is, along s1, s2 and t alike."""
    scenario = load_scenario(DOME)
    nlp = compile_sheet(scenario)
    m1, m2, n = nlp.degree
    x = nlp.x0.copy()
    u1, u2, k = np.meshgrid(np.arange(m1 + 1) / m1, np.arange(m2 + 1) / m2, np.arange(n + 1),
                            indexing="ij")
    r = np.zeros((m1 + 1, m2 + 1, n + 1, 3))
    r[..., 2] = (1 + 2 * u1 + u2) * (k / n) ** 2
    x[nlp.slices["r"]] = r.reshape(-1)
    (block,) = [b for b in nlp.blocks if b.key == "bounds.speed"]
    values = nlp.g_at(x)[block.start:block.stop]
    p1, p2, tau = block.points.T
    expected = ((1 + 2 * p1 + p2) * (2 * tau * (n - 1) + 1) / n) ** 2
    T = nlp.horizon_of(x)
    np.testing.assert_allclose(values + (TIGHT * scenario.bounds.speed * T) ** 2, expected,
                               rtol=1e-12)


EDGE = """
name: edge
formation: {{sheet: {{size: [1.0, 1.0], agents: [4, 4]}}}}
formations:
  initial: {{plane: {{center: [0, 0, 1.5]}}}}
  final: {final}
bounds: {{stretch: [0.001, 5], bending: 1000, speed: 1.0}}
"""


@pytest.mark.parametrize(("final", "message"), [
    # a cap so tight that its fitted frames' Euler control points overshoot the 80 degrees
    ("{cap: {center: [0, 0, 0.5], radius: 0.38}, attitude: surface, at_rest: true}",
     "pitches beyond bounds.pitch at a control point"),
    # a fold (the normal vanishes on u1 = 10/19) between the language check's samples
    ("{patch: {points: [[[0, 0, 0], [0, 1, 0]], [[-1, 0, 0], [-1, -0.9, 0]]]}, "
     "attitude: surface}", "the fitted surface has no normal somewhere"),
    # an Euler attitude within the bound, but not within the rows' 1e-5 back-off
    ("{plane: {center: [0, 0, 0]}, attitude: {euler: [0, 1.3962628, 0]}}",
     "pitches beyond bounds.pitch at a control point"),
])
def test_edges_the_rows_cannot_hold_are_errors_before_any_solve(final, message):
    """What only the fitted edges show is found by ``rodplan check`` (exit 2), not by a
    solve that ends infeasible or a traceback."""
    from rodplan.compiler.sheet import edge_diagnostics
    from rodplan.dsl import loads_scenario
    from rodplan.dsl.sheet import check_sheet

    scenario = loads_scenario(EDGE.format(final=final), "edge.yaml")
    assert not [d for d in check_sheet(scenario) if d.is_error]
    errors = [d for d in edge_diagnostics(scenario) if d.is_error]
    assert [d.path for d in errors] == [("formations", "final", "attitude")]
    assert message in errors[0].message
    assert errors[0].line == 6  # the final formation's line


def test_surface_edges_turn_the_short_way():
    """Two level sheets facing about -x: their frames' yaws are near +pi and -pi, each
    edge's own principal value; the final one is moved by a whole turn towards the first."""
    from rodplan.compiler.sheet import pinned_attitudes
    from rodplan.dsl import loads_scenario

    text = EDGE.format(final="{plane: {center: [0, 0, 1], axes: [[-1, -0.05, 0], "
                             "[0.05, -1, 0]]}, attitude: surface}").replace(
        "initial: {plane: {center: [0, 0, 1.5]}}",
        "initial: {plane: {center: [0, 0, 0], axes: [[-1, 0.05, 0], [-0.05, -1, 0]]}}")
    scenario = loads_scenario(text, "turn.yaml")
    pins = pinned_attitudes(scenario, (2, 2, 3))
    first, last = pins[0][..., 2].mean(), pins[3][..., 2].mean()
    assert abs(first) > 3.0
    assert abs(last - first) == pytest.approx(0.1, abs=2e-3)


def test_the_volume_seen_from_an_accelerating_obstacle_is_r_less_its_parabola():
    import casadi as ca

    from rodplan.compiler.terms.obstacles import drifted_components
    from rodplan.dsl import geometry
    from rodplan.dsl.models import Sphere

    ball = Sphere(center=(0, 0, 0), radius=0.1, velocity=(0.2, -0.1, 0.3),
                  acceleration=(0.0, 0.4, -0.9))
    rows, n = 6, 4
    values = np.random.default_rng(5).normal(size=(rows, n + 1, 3))
    T = ca.SX.sym("T")
    comps = [ca.SX.sym(f"c{k}", rows, n + 1) for k in range(3)]
    function = ca.Function("d", [*comps, T], drifted_components(
        comps, list(ball.velocity), list(ball.acceleration), T))
    out = np.stack([np.array(part) for part in function(*[values[..., k] for k in range(3)],
                                                          1.3)], axis=-1)
    expected = values - geometry.offset_coefficients(ball, 1.3, n)[None]
    np.testing.assert_allclose(out, expected, atol=1e-12)
