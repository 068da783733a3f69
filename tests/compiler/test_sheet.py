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
    assert (small.variables, small.constraints) == (448, 1050)


def test_every_row_is_traced_to_a_scenario_key_and_a_point_of_the_cube():
    nlp = compile_sheet(load_scenario(DOME))
    assert sum(block.count for block in nlp.blocks) == nlp.constraints
    assert {block.key for block in nlp.blocks} == {"bounds.speed", "bounds.stretch",
                                                     "bounds.bending", "obstacles[0]"}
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


def test_the_rate_gain_matches_its_derivation():
    lo, hi, shear = 0.8, 1.2, 0.3
    k1, k3 = 1 / lo, 2 * hi / np.sqrt(lo**4 - shear**2)
    assert rate_gain(lo, hi, shear) == pytest.approx(np.sqrt((k1**2 + k3**2 + (k1 + k3)**2) / 2))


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
    # and it ends as the cap around the ball: every agent 0.5 m from the ball's centre
    final = plan.agents(np.array([plan.horizon]))[:, :, 0]
    distance = np.linalg.norm(final - np.array([0, 0, 0.5]), axis=-1)
    assert np.abs(distance - 0.5).max() < 5e-3


def test_rows_are_stricter_than_their_bounds():
    assert 0.0 < 1.0 - TIGHT <= 1e-4
