"""Hostile inputs of moving obstacles, replanning and ``rodplan simulate``: each is refused
at once with one line (exit 2) or a ``ValueError``, never a traceback or a hang."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

import rodplan
from rodplan.cli import build_app
from rodplan.dsl.loader import loads_scenario

ROOT = Path(__file__).resolve().parents[2]
SCENARIO = ROOT / "scenarios" / "crossing_ball.yaml"
TEXT = SCENARIO.read_text(encoding="utf-8")
HANG = 30.0
"""A guard against hangs, not a speed measure."""
runner = CliRunner()

THROWN = (ROOT / "scenarios" / "thrown_ball.yaml").read_text(encoding="utf-8")
MOTIONS = [  # (key, its value in the shipped file, text, a bad value, the message)
    *[("velocity", "[0, -0.2, 0]", TEXT, value, message) for value, message in (
        ("[1, 2]", "wrong number of items"),
        ("[.nan, 0, 0]", "the number is not finite or too large"),
        ("fast", "not a list"),
        ("{x: 1}", "not a list"),
        ("[1e9, 0, 0]", "a coordinate beyond the limit"),
        # 2 km/s for the free horizon's 1000 s: 2e6 m away, beyond what a certificate
        # resolves
        ("[0, -2000, 0]", "the obstacle moves beyond the coordinate limit within the horizon"),
    )],
    *[("acceleration", "[0, 0, -1]", THROWN, value, message) for value, message in (
        ("[1, 2]", "wrong number of items"),
        ("[0, 0, .inf]", "the number is not finite or too large"),
        ("[.nan, 0, 0]", "the number is not finite or too large"),
        ("down", "not a list"),
        ("{z: -1}", "not a list"),
        ("[1e9, 0, 0]", "a coordinate beyond the limit"),
        # 1 m/s^2 for 100 s is 5 km: within the limit; 300 m/s^2 is 1.5e6 m away at 100 s
        ("[0, 0, -300]", "the obstacle moves beyond the coordinate limit within the horizon"),
    )],
]


def refused(text: str, name: str = "t.yaml") -> str:
    """The one line a scenario's text is refused with."""
    with pytest.raises(rodplan.ScenarioError) as caught:
        loads_scenario(text, name)
    (line,) = str(caught.value).splitlines()
    return line


@pytest.mark.parametrize(("key", "shipped", "text", "value", "message"), MOTIONS,
                         ids=[f"{key}={value}" for key, _, _, value, _ in MOTIONS])
def test_a_bad_velocity_or_acceleration_is_one_error_at_its_key(key, shipped, text, value,
                                                                message):
    line = refused(text.replace(f"{key}: {shipped}", f"{key}: {value}"), "c.yaml")
    assert line.startswith("c.yaml:")
    assert f"obstacles[0].sphere.{key}" in line
    assert message in line


def test_a_thrown_obstacle_is_refused_where_its_peak_passes_the_limit():
    """Thrown up at 60 km/s against 1200 m/s^2: back where it started at t = 100 s (the
    horizon's upper bound), within the limit at both ends, but 1.5e6 m up at its peak."""
    text = THROWN.replace("velocity: [0, -0.2, 0]", "velocity: [0, 0, 60000]").replace(
        "acceleration: [0, 0, -1]", "acceleration: [0, 0, -1200]")
    line = refused(text)
    assert "the obstacle moves beyond the coordinate limit within the horizon" in line
    assert "at t = 50 s" in line


def test_a_thrown_polytope_is_refused_where_a_vertex_passes_the_limit():
    """The reach rule on every vertex of a polytope (its place is its vertices): thrown up
    at 2.4 km/s against 48 m/s^2, back where it started at t = 100 s; the near vertices
    stay within the limit all along, the one at 950 km passes it near the peak."""
    polytope = ("  - polytope: {vertices: [[0.1, 0.1, 0.1], [0.2, 0.1, 0.1], [0.1, 0.2, 0.1], "
                "[0.1, 0.1, 950000]], velocity: [0, 0, 2400], acceleration: [0, 0, -48]}\n")
    text = THROWN[:THROWN.index("obstacles:\n") + len("obstacles:\n")] + polytope + \
        THROWN[THROWN.index("bounds:"):]
    line = refused(text)
    assert "obstacles[0].polytope.acceleration" in line
    assert "the obstacle moves beyond the coordinate limit within the horizon" in line
    assert "at t = 50 s" in line
    near = text.replace("950000", "0.3")  # the same throw, every vertex near: loads
    assert loads_scenario(near, "t.yaml").obstacles[0].shape.kind == "polytope"


def test_an_accelerating_obstacle_needs_degree_two_in_t():
    line = refused(THROWN.replace("degree: [6, 6]", "degree: [6, 1]"))
    assert "obstacles[0].sphere.acceleration" in line
    assert "degree in t to be at least 2" in line
    assert "found discretization.degree n = 1" in line


def simulate(*args: str):
    start = time.perf_counter()
    result = runner.invoke(build_app(), ["simulate", *args])
    assert time.perf_counter() - start < HANG
    assert "Traceback" not in result.output
    return result


@pytest.mark.parametrize(("options", "message"), [
    (["--replan-every", "nan"], "--replan-every: expected seconds > 0"),
    (["--replan-every", "-1"], "--replan-every: expected seconds > 0"),
    (["--replan-every", "inf"], "--replan-every: expected seconds > 0"),
    (["--replan-every", "1e-9"], "more than 1000"),
    (["--replan-every", "0.5", "--disturb", "nan"], "--disturb: expected 0 to 100 m/s"),
    (["--replan-every", "0.5", "--disturb", "-0.1"], "--disturb: expected 0 to 100 m/s"),
    (["--replan-every", "0.5", "--disturb", "1e9"], "--disturb: expected 0 to 100 m/s"),
])
def test_simulate_refuses_bad_options(options, message, tmp_path):
    result = simulate(str(SCENARIO), *options, "-o", str(tmp_path / "s.rrd"))
    assert result.exit_code == 2, result.output
    assert message in result.output
    assert not (tmp_path / "s.rrd").exists()


def test_simulate_refuses_outputs_it_must_not_write(tmp_path):
    folder = tmp_path / "folder"
    folder.mkdir()
    assert simulate(str(SCENARIO), "--replan-every", "0.5", "-o", str(folder)).exit_code == 2
    copy = tmp_path / "crossing_ball.yaml"
    copy.write_text(TEXT)
    result = simulate(str(copy), "--replan-every", "0.5", "-o", str(copy))
    assert result.exit_code == 2
    assert copy.read_text() == TEXT  # the scenario is never overwritten


def test_simulate_refuses_missing_and_invalid_scenarios(tmp_path):
    assert simulate(str(tmp_path / "none.yaml"), "--replan-every", "0.5").exit_code == 2
    bad = tmp_path / "bad.yaml"
    bad.write_text(TEXT.replace("velocity: [0, -0.2, 0]", "velocity: fast"))
    result = simulate(str(bad), "--replan-every", "0.5", "-o", str(tmp_path / "s.rrd"))
    assert result.exit_code == 2
    assert "obstacles[0].sphere.velocity: not a list" in result.output


def test_a_measured_state_is_checked():
    good = np.zeros((7, 3))
    with pytest.raises(ValueError, match="not finite"):
        rodplan.State(good, np.full((7, 3), np.inf), good)
    with pytest.raises(ValueError, match="three"):
        rodplan.State(good, np.zeros((6, 3)), good)
    with pytest.raises(ValueError, match="cannot fix"):
        rodplan.State.measured(np.zeros((3, 3)), np.zeros((3, 3)), degree=6)
    with pytest.raises(ValueError, match=r"\(N, 3\)"):
        rodplan.State.measured(np.zeros((10, 2)), np.zeros((10, 2)), degree=6)


def test_a_tiny_acceleration_loads_without_an_overflow():
    import warnings

    text = THROWN.replace("acceleration: [0, 0, -1]", "acceleration: [0, 1e-320, 0]")
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # -v / a overflows: it turns beyond any horizon
        scenario = loads_scenario(text, "t.yaml")
    assert scenario.obstacles[0].shape.acceleration[1] > 0
