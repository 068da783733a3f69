"""``rodplan simulate``: a closed loop that replans around a moving ball, recorded."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from rerun.chunk import RrdReader
from typer.testing import CliRunner

from rodplan.cli import build_app
from rodplan.dsl.loader import load_scenario
from rodplan.simulate import record_simulation, replan_table, simulate, true_obstacles

SCENARIO = Path(__file__).resolve().parents[2] / "scenarios" / "crossing_ball.yaml"
runner = CliRunner()


@pytest.fixture(scope="module")
def undisturbed():
    return simulate(load_scenario(SCENARIO), 0.3)


def test_crossing_the_ball_every_replan_is_certified_and_the_loop_keeps_its_margin(undisturbed):
    assert len(undisturbed.replans) >= 3
    for replan in undisturbed.replans:
        assert replan.accepted, replan.solution.diagnosis
        assert replan.certificate.passed
    assert undisturbed.clear


@pytest.fixture(scope="module")
def disturbed():
    scenario = load_scenario(SCENARIO)
    before = scenario.model_dump(mode="json")
    simulation = simulate(scenario, 0.3, disturb=0.05, seed=3)
    assert scenario.model_dump(mode="json") == before  # nothing is mutated
    return scenario, simulation


def test_a_disturbed_loop_is_judged_against_the_true_ball(disturbed):
    """A replan that fails (the ball's true motion leaves no plan within the bounds) is a
    status, and the loop flies on with the plan it had."""
    scenario, simulation = disturbed
    assert simulation.replans
    for replan in simulation.replans:
        assert replan.status in ("solved", "infeasible", "not_converged", "failed")
        assert (replan.certificate is not None) == replan.accepted
        if replan.accepted:
            assert replan.certificate.passed
    assert simulation.clear
    # the truth is not the scenario: the ball's velocity was disturbed
    truth = simulation.obstacles[0]["sphere"]["velocity"]
    assert not np.allclose(truth, scenario.obstacles[0].shape.velocity)
    # a dense check of the flown motion against the true ball
    times = np.linspace(0.0, simulation.end, 601)
    flown = simulation.positions(times, 41)
    centre = np.asarray(simulation.obstacles[0]["sphere"]["center"]) + np.outer(times, truth)
    distance = np.linalg.norm(flown - centre[:, None], axis=-1).min() - 0.03
    assert distance >= -1e-6
    assert simulation.clearance[0] == pytest.approx(distance, abs=2e-3)


def test_the_pieces_join_continuously(disturbed):
    _, simulation = disturbed
    for before, after in zip(simulation.pieces, simulation.pieces[1:], strict=False):
        at = before.stop
        assert after.start == at
        left = simulation.positions(np.array([at - 1e-7]), 9)
        right = simulation.positions(np.array([at + 1e-7]), 9)
        np.testing.assert_allclose(left, right, atol=1e-5)


def test_the_table_and_the_recording(disturbed, tmp_path):
    _, simulation = disturbed
    lines = replan_table(simulation)
    assert len(lines) == len(simulation.replans) + 2
    assert lines[0].split()[-3:] == ["solves", "setup", "(s)"]
    assert [int(line.split()[5]) for line in lines[1:-1]] == [
        replan.attempts for replan in simulation.replans]
    assert "replans per second" in lines[-1]
    path = record_simulation(simulation, tmp_path / "sim.rrd", agents=5)
    chunks: dict[str, list] = {}
    for chunk in RrdReader(path).stream():
        chunks.setdefault(chunk.entity_path, []).append(chunk)
    replans = sum(c.num_rows for c in chunks["/replan/seconds"] if not c.is_static)
    assert replans == len(simulation.replans)
    assert any(not c.is_static for c in chunks["/world/obstacles/ball"])
    assert "/replan/table" in chunks
    assert "/world/agents" in chunks
    assert any(name.startswith("/world/plans/") for name in chunks)


def test_the_command_runs_the_loop_and_refuses_bad_options(tmp_path):
    app = build_app()
    out = tmp_path / "run.rrd"
    result = runner.invoke(app, ["simulate", str(SCENARIO), "--replan-every", "0.4",
                                 "-o", str(out)])
    assert result.exit_code == 0, result.output
    assert "closest approach to ball" in result.output
    assert out.is_file()
    for option, value in (("--replan-every", "0"), ("--disturb", "-1")):
        args = [str(SCENARIO), "--replan-every", "0.4", option, value]
        if option == "--replan-every":
            args = [str(SCENARIO), option, value]
        result = runner.invoke(app, ["simulate", *args])
        assert result.exit_code == 2, result.output
        assert option in result.output


def test_the_truth_keeps_obstacles_at_rest_at_rest():
    scenario = load_scenario(SCENARIO)
    data = scenario.model_dump(mode="json")
    assert true_obstacles(scenario, 0.0, 0) == data["obstacles"]
    with pytest.raises(ValueError, match="positive"):
        simulate(scenario, float("nan"))


@pytest.mark.parametrize(("name", "seed"), [("crossing_ball", 0), ("thrown_ball", 5)])
def test_a_disturbed_loop_certifies_every_replan(name, seed):
    """The ball's true velocity off by 2 cm/s per axis, replanned every 0.25 s: every warm
    replan solves and is certified.  (Capping IPOPT's barrier at 1e-7 for warm replans,
    measured 1.4 times faster undisturbed, ended these two loops' third replan 5e-7 above
    the speed bound: refused.)"""
    scenario = load_scenario(SCENARIO.parent / f"{name}.yaml")
    run = simulate(scenario, 0.25, disturb=0.02, seed=seed)
    assert [r.status for r in run.replans] == ["solved"] * len(run.replans)
    assert all(r.certificate is not None and r.certificate.passed for r in run.replans)
