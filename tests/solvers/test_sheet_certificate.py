"""The sheet's certificate: it encloses what a dense check finds, and refuses a bad plan."""

from __future__ import annotations

import numpy as np
import pytest

from rodplan.dsl import loads_scenario
from rodplan.solvers.sheet_certificate import certify_sheet
from rodplan.solvers.sheet_solution import SheetSolution

from .sheet_dense import dense_values

SCENARIO = """
formation:
  sheet: {size: [1.0, 0.8], agents: [3, 3]}
formations:
  initial: {plane: {center: [0, 0, 0]}}
  final: {plane: {center: [0, 0, 1]}}
obstacles:
  - sphere: {center: [0.1, 0.2, 0.5], radius: 0.1}
  - box: {center: [2.0, 0, 0.5], size: [0.3, 0.2, 0.4], euler: [0, 0, 0.3]}
  - halfspace: {normal: [0, 0, 1], point: [0, 0, -2]}
  - sphere: {center: [0, -1.5, 0.5], radius: 0.2, velocity: [0, 1, 0]}
  - ellipsoid: {center: [-1.5, 0, 0], semi_axes: [0.2, 0.3, 0.1], euler: [0.2, 0, 0]}
  - polytope: {vertices: [[0, 2, 0], [0.3, 2, 0], [0, 2.3, 0], [0, 2, 0.3]]}
  - sphere: {center: [0.2, 1.2, 1.4], radius: 0.15, velocity: [0, -0.5, 0.4],
             acceleration: [0, 0, -0.8]}
bounds: {stretch: [0.5, 5], shear: 0.2, bending: 1000, speed: 100, angular_rate: 1000,
         pitch: 85deg}
time: {horizon: 2}
"""


def wobbly(seed: int) -> tuple[SheetSolution, object]:
    """A random volume near a flat sheet rising by 1 m: no bound is tight, every quantity
    varies."""
    scenario = loads_scenario(SCENARIO, "w.yaml")
    rng = np.random.default_rng(seed)
    m1, m2, n = 3, 2, 3
    u1, u2, tau = (np.linspace(0, 1, d + 1) for d in (m1, m2, n))
    grid = np.stack(np.meshgrid(u1 - 0.5, (u2 - 0.5) * 0.8, tau, indexing="ij"), axis=-1)
    r = grid.copy()
    r[..., 2] = grid[..., 2]  # rise along t
    r += 0.08 * rng.normal(size=r.shape)
    theta = 0.4 * rng.normal(size=r.shape)  # every angle turning, the pitch by up to ~1 rad
    return SheetSolution(r=r, theta=theta, horizon=2.0, size=(1.0, 0.8), grid=(3, 3)), scenario


@pytest.mark.parametrize("seed", range(4))
def test_every_finding_encloses_the_dense_check(seed):
    solution, scenario = wobbly(seed)
    certificate = certify_sheet(scenario, solution.r, solution.theta, solution.horizon)
    dense = dense_values(solution, scenario)
    found = {f.label: f.value for f in certificate.findings}
    tol = 1e-9
    assert found["speed"] >= dense["speed"] - tol
    for axis, name in ((0, "s1"), (1, "s2")):
        assert found[f"stretch along {name} (max)"] >= dense[f"stretch_max_{axis}"] - tol
        assert found[f"stretch along {name} (min)"] <= dense[f"stretch_min_{axis}"] + tol
        assert found[f"bending along {name}"] >= dense[f"bending_{axis}"] - tol
    assert found["shear |r_s1 . r_s2|"] >= dense["shear"] - tol
    assert found["pitch |theta_2|"] >= dense["pitch"] - tol
    assert found["pitch |theta_2|"] <= dense["pitch"] * 1.05  # exact polynomial: tight
    assert found["angular rate |J(theta) theta_t|"] >= dense["angular_rate"] * (1 - 1e-5)
    clearances = [f for f in certificate.findings if f.key.startswith("obstacles")]
    assert len(clearances) == len(scenario.obstacles)
    for index, finding in enumerate(clearances):
        assert finding.value <= dense[f"clearance_{index}"] + 1e-9, finding
    # the enclosures are tight where they are exact (polynomials): within the grid's reach
    assert found["speed"] <= dense["speed"] * 1.05


def test_the_dome_is_certified_and_a_plan_pushed_into_the_ball_is_not(sheet_dome_plan):
    plan = sheet_dome_plan
    assert plan.status == "solved"
    assert plan.certificate.certified
    pushed = plan.r.copy()
    center = np.array([0.0, 0.0, 0.5])
    n = pushed.shape[2] - 1
    pushed[:, :, 1:n] = center + 0.3 * (pushed[:, :, 1:n] - center)
    failed = certify_sheet(plan.scenario, pushed, plan.theta, plan.horizon)
    assert not failed.certified
    (worst,) = [f for f in failed.findings if not f.holds and f.key == "obstacles[0]"]
    assert worst.value < plan.scenario.obstacle_margin(plan.scenario.obstacles[0])


def test_a_slow_plan_fails_its_speed():
    solution, scenario = wobbly(1)
    strict = scenario.model_copy(update={"bounds": scenario.bounds.model_copy(
        update={"speed": 0.1})})
    certificate = certify_sheet(strict, solution.r, solution.theta, solution.horizon)
    (speed,) = [f for f in certificate.findings if f.key == "bounds.speed"]
    assert not speed.holds
    assert not certificate.certified
    assert certificate.worst().ratio >= speed.ratio


def straight(scenario_text: str, degree=(2, 2, 3)):
    """A flat sheet moving straight from its initial plane to its final one, as a volume, and
    its attitude as the compiler starts it."""
    from rodplan.compiler.sheet import initial_attitude, initial_volume, pinned_attitudes

    scenario = loads_scenario(scenario_text, "s.yaml")
    return (scenario, initial_volume(scenario, degree),
            initial_attitude(degree, pinned_attitudes(scenario, degree)))


CROSSING = """
formation: {{sheet: {{size: [1.0, 1.0], agents: [3, 3]}}}}
formations:
  initial: {{plane: {{center: [0, 0, 0]}}, at_rest: false}}
  final: {{plane: {{center: [0, 0, 2]}}}}
obstacles:
  - {obstacle}
bounds: {{stretch: [0.5, 2], bending: 100, speed: 100}}
discretization: {{degree: [2, 2, 3]}}
"""


@pytest.mark.parametrize("obstacle", [
    "box: {center: [0, 0, 1], size: [0.2, 0.2, 0.2]}",
    "polytope: {vertices: [[0, 0, 0.9], [0.1, 0, 1.1], [0, 0.1, 1.1], [-0.1, -0.1, 1.1]]}",
    "ellipsoid: {center: [0, 0, 1], semi_axes: [0.3, 0.2, 0.1]}",
    "sphere: {center: [0, 0, 1], radius: 0.2}",
    "halfspace: {normal: [0, 0, -1], point: [0, 0, 1]}",
])
def test_a_sheet_through_an_obstacle_fails_even_at_margin_zero(obstacle):
    scenario, r, theta = straight(CROSSING.format(obstacle=obstacle))
    certificate = certify_sheet(scenario, r, theta, 2.0)
    (clearance,) = [f for f in certificate.findings if f.key == "obstacles[0]"]
    assert not clearance.holds
    assert not certificate.certified
    assert clearance.value <= 0.0  # a lower bound of the signed distance: inside
    from rodplan.dsl import geometry

    solution = SheetSolution(r=r, theta=theta, horizon=2.0, size=(1.0, 1.0), grid=(3, 3))
    grid = np.linspace(0, 1, 31)
    points = solution.sample(grid, grid, grid * 2.0).reshape(-1, 3)
    signed = geometry.obstacle_distance(scenario.obstacles[0].shape, points).min()
    assert clearance.value <= signed + 1e-9


def test_a_penetrated_ellipsoids_value_is_a_lower_bound_of_the_signed_distance():
    from rodplan.dsl import geometry

    scenario, r, theta = straight(CROSSING.format(
        obstacle="{ellipsoid: {center: [0.2, 0, 1], semi_axes: [0.6, 0.3, 0.4]}, margin: 0.05}"))
    (clearance,) = [f for f in certify_sheet(scenario, r, theta, 2.0).findings
                    if f.key == "obstacles[0]"]
    solution = SheetSolution(r=r, theta=theta, horizon=2.0, size=(1.0, 1.0), grid=(3, 3))
    grid = np.linspace(0, 1, 31)
    points = solution.sample(grid, grid, grid * 2.0).reshape(-1, 3)
    signed = geometry.obstacle_distance(scenario.obstacles[0].shape, points).min()
    assert signed < 0
    assert clearance.value <= signed + 1e-9


def test_a_plan_that_never_reaches_its_final_formation_fails(sheet_dome_plan):
    plan = sheet_dome_plan
    held = np.repeat(plan.r[:, :, :1], plan.r.shape[2], axis=2)  # the initial plane, always
    certificate = certify_sheet(plan.scenario, held, plan.theta, plan.horizon)
    failing = {f.key for f in certificate.findings if not f.holds}
    assert "formations.final" in failing
    moving = plan.r.copy()
    moving[:, :, 1] += 0.01  # no longer at rest at the start
    failing = {f.key for f in certify_sheet(plan.scenario, moving, plan.theta,
                                            plan.horizon).findings if not f.holds}
    assert failing == {"formations.initial.at_rest"}
    turned = plan.theta.copy()
    turned[:, :, -2:, 2] += 0.1  # the final yaw (held still) no longer the cap's own frame
    turned[:, :, 1, 0] += 0.01  # and the initial roll no longer still
    findings = certify_sheet(plan.scenario, plan.r, turned, plan.horizon).findings
    failing = {f.label for f in findings if not f.holds}
    assert failing == {"the final attitude (rad)", "at rest at the final attitude (rad/s)",
                       "at rest at the initial attitude (rad/s)"}


def test_a_degenerate_file_is_decided_within_the_budget(sheet_dome_plan):
    """A minimum exactly on a line of the cube (every bound tight there) and hundreds of
    obstacles: the searches stop at their budget with valid bounds, not after minutes."""
    import time

    plan = sheet_dome_plan
    flat = plan.r.copy()
    flat[..., 2] = 0.0  # the whole motion in the plane z = 0
    from rodplan.dsl.models import Halfspace, Obstacle

    floor = Obstacle(halfspace=Halfspace(normal=(0, 0, 1), point=(0, 0, 0)))
    obstacles = (floor,) * 300
    scenario = plan.scenario.model_copy(update={"obstacles": obstacles, "margin": 0.0})
    start = time.perf_counter()
    certificate = certify_sheet(scenario, flat, plan.theta, plan.horizon)
    assert time.perf_counter() - start < 60  # a guard against a hang, not a speed test
    assert len(certificate.findings) > 300


def test_a_scenario_whose_surface_edge_has_no_frame_fails_instead_of_raising(sheet_dome_plan):
    """An untrusted file may hold a scenario the checks would refuse: a `surface` attitude
    on a folded patch (its normal vanishes) is a failing finding, not a traceback."""
    from rodplan.dsl.sheet import SheetScenario

    data = sheet_dome_plan.scenario.model_dump(mode="json")
    data["formations"]["final"] = {
        "patch": {"points": [[[0, 0, 0], [0, 1, 0]], [[-1, 0, 0], [-1, -0.9, 0]]]},
        "attitude": "surface", "at_rest": True}
    folded = SheetScenario.model_validate(data)
    certificate = certify_sheet(folded, sheet_dome_plan.r, sheet_dome_plan.theta,
                                sheet_dome_plan.horizon)
    assert not certificate.certified
    assert any("no normal" in f.label and not f.holds for f in certificate.findings)
