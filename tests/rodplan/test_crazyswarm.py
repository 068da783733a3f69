"""``rodplan export --format crazyswarm``: tables Crazyswarm2 reads, exact or within a proof."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

import rodplan
from rodplan.cli import app
from rodplan.compiler import bernstein as bz
from rodplan.crazyswarm import (
    DEGREE,
    HEADER,
    MAX_PIECES,
    ROW_NUMBERS,
    TooManyPieces,
    fit_pieces,
)

ROOT = Path(__file__).resolve().parents[2]
CASE1 = ROOT / "scenarios" / "paper_case1_ellipse.yaml"
AGENTS = 6


def load_like_crazyswarm(path: Path) -> np.ndarray:
    """What ``crazyflie_py.uav_trajectory.Trajectory.loadcsv`` reads: one row of 33 per piece."""
    return np.loadtxt(path, delimiter=",", skiprows=1, usecols=range(33), ndmin=2)


def horner(coefficients: np.ndarray, tau: float) -> float:
    """``Polynomial.eval`` of uav_trajectory: Horner's rule, lowest power first."""
    value = 0.0
    for coefficient in coefficients[::-1]:
        value = value * tau + coefficient
    return value


def evaluate(data: np.ndarray, t: float) -> np.ndarray:
    """``Trajectory.eval(t)``: x, y, z and yaw of the piece holding ``t``."""
    start = 0.0
    for row in data:
        if t <= start + row[0]:
            return np.array([horner(row[1 + 8 * a:9 + 8 * a], t - start) for a in range(4)])
        start += row[0]
    raise AssertionError(f"t = {t} beyond the trajectory")


@pytest.fixture(scope="module", params=[((6, 6), (1, 1)), ((6, 8), (1, 1)), ((6, 6), (2, 2))],
                ids=["6x6", "6x8", "6x6-split-2x2"])
def exported(request, tmp_path_factory):
    (degree, split) = request.param
    folder = tmp_path_factory.mktemp("plan")
    scenario = rodplan.with_overrides(rodplan.load(CASE1), degree=degree, split=split)
    saved = rodplan.solve_into(scenario, folder, record=False)
    assert saved.plan.solution.status == "solved"
    result = CliRunner().invoke(app, ["export", str(folder / "solution.json"), "--format",
                                      "crazyswarm", "--agents", str(AGENTS)],
                                catch_exceptions=False)
    assert result.exit_code == 0, result.output
    solution, _ = rodplan.read(folder / "solution.json")
    return solution, folder / f"crazyswarm-{AGENTS}", result.output


def test_every_table_is_what_crazyswarm_loads_and_flies_the_plan(exported):
    solution, folder, output = exported
    times = np.linspace(0.0, solution.horizon, 157)
    expected = solution.agents(AGENTS, times)["position"]
    s = solution.agent_positions(AGENTS) / solution.length
    yaw = bz.evaluate_surface(solution.fields["theta"][..., 2], s, times / solution.horizon)
    pieces = fit_pieces(solution, AGENTS)
    tolerance = 1e-9 if solution.degree[1] <= DEGREE else pieces.position_error + 1e-9
    if solution.degree[1] <= DEGREE:
        assert "exact" in output
    else:
        assert 0 < pieces.position_error <= 1e-4  # the default --tol
        assert f"within {pieces.position_error:.3g} m" in output
    for agent in range(AGENTS):
        path = folder / f"agent-{agent}.csv"
        assert path.read_text().splitlines()[0] == HEADER
        assert len(HEADER.split(",")) == ROW_NUMBERS == 33
        data = load_like_crazyswarm(path)
        assert data.shape[1] == 33
        assert 1 <= len(data) <= MAX_PIECES
        assert data[:, 0].sum() == pytest.approx(solution.horizon, rel=1e-12)
        flown = np.array([evaluate(data, t) for t in times])
        assert np.abs(flown[:, :3] - expected[agent]).max() <= tolerance
        assert np.abs(flown[:, 3] - yaw[agent]).max() <= max(pieces.yaw_error, 0.0) + 1e-9


def test_pieces_join_in_position_velocity_and_acceleration():
    scenario = rodplan.with_overrides(rodplan.load(CASE1), degree=(6, 10))
    solution = rodplan.plan(scenario).solution
    pieces = fit_pieces(solution, AGENTS)
    assert pieces.count > 1
    for agent in range(AGENTS):
        for k in range(pieces.count - 1):
            left, right = pieces.coefficients[agent, k], pieces.coefficients[agent, k + 1]
            for order in range(3):  # value, velocity, acceleration at the joint
                scale = np.array([np.prod(range(j - order + 1, j + 1)) for j in range(8)])
                at_end = sum(scale[j] * left[:, j] * pieces.duration ** (j - order)
                             for j in range(order, 8))
                at_start = scale[order] * right[:, order]
                assert np.allclose(at_end, at_start, rtol=1e-7, atol=1e-9), (agent, k, order)


def test_the_start_positions_are_the_agents_at_t_0(exported):
    solution, folder, _ = exported
    robots = yaml.safe_load((folder / "initial_positions.yaml").read_text())["robots"]
    assert list(robots) == [f"agent-{i}" for i in range(AGENTS)]
    start = solution.agents(AGENTS, [0.0])["position"][:, 0]
    assert np.allclose([robots[f"agent-{i}"]["initial_position"] for i in range(AGENTS)],
                       start, atol=1e-12)


def test_a_plan_needing_more_pieces_than_allowed_is_refused_with_the_numbers(tmp_path):
    scenario = rodplan.with_overrides(rodplan.load(CASE1), degree=(6, 8))
    saved = rodplan.solve_into(scenario, tmp_path / "plan", record=False)
    with pytest.raises(TooManyPieces, match=r"3 pieces of degree 7 deviate from the plan by up "
                                            r"to [0-9.e-]+ m"):
        fit_pieces(saved.plan.solution, AGENTS, tol=1e-12, max_pieces=3)
    result = CliRunner().invoke(app, ["export", str(tmp_path / "plan" / "solution.json"),
                                      "--format", "crazyswarm", "--agents", str(AGENTS),
                                      "--tol", "1e-12", "--max-pieces", "3"])
    assert result.exit_code == 2
    assert "--format crazyswarm: degree 8 in t: 3 pieces" in result.output
    assert "raise --tol / --yaw-tol or --max-pieces" in result.output
    assert not (tmp_path / "plan" / f"crazyswarm-{AGENTS}").exists()


def test_a_bad_tolerance_is_refused_before_the_file_is_read(tmp_path):
    result = CliRunner().invoke(app, ["export", str(tmp_path / "missing.json"), "--format",
                                      "crazyswarm", "--agents", "3", "--tol", "0"])
    assert result.exit_code == 2
    assert result.output.startswith("--tol: expected a tolerance > 0")  # the file: never read
