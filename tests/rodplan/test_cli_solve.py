"""`rodplan solve` and `rodplan export`: exit codes, files, columns, no tracebacks."""

from __future__ import annotations

import contextlib
import csv
import dataclasses
import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from rodplan import pipeline as pipeline_module
from rodplan.agents import AGENT_COLUMNS, sample_times
from rodplan.cli import app
from rodplan.compiler.bernstein import NotDecided
from rodplan.solvers import refine as refine_module
from rodplan.solvers.solution_file import read_solution

ROOT = Path(__file__).resolve().parents[2]
CASE1 = str(ROOT / "scenarios" / "paper_case1_ellipse.yaml")
COLUMNS = ["agent", "s", "t", "x", "y", "z", "qx", "qy", "qz", "qw",
           "vx", "vy", "vz", "wx", "wy", "wz"]
# A yaw of pi/2 at <= 0.5 rad/s needs >= 3.14 s; the horizon is fixed at 1 s.  `check`
# does not see it; IPOPT reports the problem infeasible in well under a second.
TOO_FAST_TURN = """\
name: too_fast_turn
formations:
  initial:
    line: {start: [0, 0, 1], end: [0.5, 0, 1]}
  final:
    line: {start: [0, 0.2, 1], end: [0.5, 0.2, 1]}
    attitude: {euler: [0, 0, pi/2]}
bounds:
  strain: [0.7, 2.25]
  bending: 1.55
  speed: 0.35
  angular_rate: 0.5
time:
  horizon: 1
discretization:
  degree: [4, 4]
"""
runner = CliRunner()


def invoke(*args: str):
    return runner.invoke(app, list(args), catch_exceptions=False)


@pytest.fixture(scope="module")
def solved(tmp_path_factory):
    out = tmp_path_factory.mktemp("case1")
    result = invoke("solve", CASE1, "--degree", "4,4", "--out", str(out))
    return result, out


def test_solve_writes_solution_and_agents(solved):
    result, out = solved
    assert result.exit_code == 0, result.output
    assert sorted(p.name for p in out.iterdir()) == ["agents.csv", "recording.rrd",
                                                      "solution.json"]
    for line in ("status: solved", "horizon: ", "cost: ", "iterations: ", "build: ",
                 "bounds.speed", "bounds.angular_rate", "obstacles[0]"):
        assert line in result.output
    document = json.loads((out / "solution.json").read_text())
    assert document["format"] == "rodplan.solution/1"
    assert document["status"] == "solved"
    assert document["degree"] == [4, 4]
    assert document["scenario_path"] == CASE1
    with (out / "agents.csv").open() as handle:
        rows = list(csv.reader(handle))
    assert rows[0] == COLUMNS == list(AGENT_COLUMNS)
    times = sample_times(document["horizon"], 20.0)
    assert len(rows) - 1 == 10 * len(times)  # formation.agents of the scenario
    table = np.array(rows[1:], dtype=float)
    assert table[0, 2] == 0.0
    assert table[-1, 2] == pytest.approx(document["horizon"], abs=1e-9)
    assert table[-1, 0] == 9
    np.testing.assert_allclose(np.diff(times[:-1]), 0.05)
    np.testing.assert_allclose(np.linalg.norm(table[:, 6:10], axis=1), 1.0, atol=1e-8)


def test_sample_times_end_exactly_at_the_horizon():
    assert sample_times(1.0, 20.0).tolist() == pytest.approx(np.arange(21) / 20)
    times = sample_times(1.597, 20.0)
    assert times[-1] == 1.597
    assert times[-2] == pytest.approx(1.55)


def test_agents_option_and_default_out_folder(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    result = invoke("solve", CASE1, "--degree", "4,4", "--agents", "3")
    assert result.exit_code == 0, result.output
    out = tmp_path / "runs" / "paper_case1_ellipse"
    rows = (out / "agents.csv").read_text().splitlines()
    assert {row.split(",")[0] for row in rows[1:]} == {"0", "1", "2"}


def test_an_invalid_scenario_exits_2_without_traceback(tmp_path):
    bad = ROOT / "scenarios" / "invalid" / "bad_choices.yaml"
    result = invoke("solve", str(bad), "--out", str(tmp_path / "out"))
    assert result.exit_code == 2
    assert "Traceback" not in result.output
    assert ":" in result.output
    assert not (tmp_path / "out").exists()


def test_an_unknown_solver_exits_2_listing_the_available_ones(tmp_path):
    result = invoke("solve", CASE1, "--solver", "nope", "--out", str(tmp_path / "out"))
    assert result.exit_code == 2
    # the override is validated as the file's key would be, naming the backends
    assert ("solver.name: not an accepted value (found 'nope', expected one of 'ipopt', "
            "'blocksqp')") in result.output
    assert not (tmp_path / "out").exists()


def test_bad_degree_is_a_usage_error():
    result = invoke("solve", CASE1, "--degree", "4,x")
    assert result.exit_code == 2
    assert "--degree" in result.output


def test_a_provably_infeasible_scenario_exits_2_before_the_solve(tmp_path, monkeypatch):
    def no_solve(*args, **kwargs):
        raise AssertionError("the solver must not run")

    monkeypatch.setattr(pipeline_module, "plan", no_solve)
    monkeypatch.setattr("rodplan.api.plan_scenario", no_solve)
    out = tmp_path / "out"
    result = invoke("solve", str(ROOT / "scenarios" / "paper_case2_helix.yaml"), "--out",
                    str(out))
    assert result.exit_code == 2, result.output
    assert "formations.final.helix: with fit: project at degree 6" in result.output
    assert not out.exists()


def test_an_infeasible_scenario_exits_3_with_a_diagnosis(tmp_path):
    scenario = tmp_path / "too_fast_turn.yaml"
    scenario.write_text(TOO_FAST_TURN)
    out = tmp_path / "out"
    (out).mkdir()
    (out / "agents.csv").write_text("stale\n")
    result = invoke("solve", str(scenario), "--out", str(out), "--max-time", "30")
    assert result.exit_code == 3, result.output
    # the failed plan is still recorded, to be looked at; agents.csv is not written
    assert sorted(p.name for p in out.iterdir()) == ["recording.rrd", "solution.json"]
    document = json.loads((out / "solution.json").read_text())
    assert document["status"] != "solved"
    assert document["diagnosis"]
    # the formations are pinned (bounds): what the solver cannot meet is the rate bound
    assert document["diagnosis"][0]["key"] == "bounds.angular_rate"
    assert "most violated constraints:" in result.output
    # the cause, not the residual: the angular-rate rows push back hardest
    tight = [item for item in document["diagnosis"] if item.get("tight")]
    assert tight[0]["key"] == "bounds.angular_rate"
    assert "a longer time.horizon" in tight[0]["advice"]
    assert "tightest constraints (largest multipliers" in result.output
    assert "to relax: its rows bound control points" in result.output


def test_ctrl_c_during_the_solve_exits_130_and_writes_nothing(tmp_path, monkeypatch):
    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(refine_module, "solve", interrupted)
    out = tmp_path / "out"
    result = invoke("solve", CASE1, "--degree", "4,4", "--out", str(out))
    assert result.exit_code == 130
    assert "interrupted" in result.output
    assert not out.exists()


def test_ctrl_c_swallowed_by_the_solver_still_exits_130(tmp_path, monkeypatch):
    real = refine_module.solve

    def swallowing(nlp, name, options):  # what CasADi does: catch, then return 'failed'
        with contextlib.suppress(KeyboardInterrupt):
            os.kill(os.getpid(), signal.SIGINT)
        return real(nlp, name, options)

    monkeypatch.setattr(refine_module, "solve", swallowing)
    out = tmp_path / "out"
    result = invoke("solve", CASE1, "--degree", "4,4", "--out", str(out))
    assert result.exit_code == 130
    assert not out.exists()


def export(solution: Path, *args: str):
    return invoke("export", str(solution), *args)


MANY = [1_000, pytest.param(100_000, marks=pytest.mark.slow)]


@pytest.mark.parametrize("agents", MANY)
def test_export_csv_json_npz_of_many_agents(solved, tmp_path, agents):
    _, out = solved
    solution_path = out / "solution.json"
    solution, _ = read_solution(solution_path)
    horizon = solution.horizon
    times = f"0,{horizon / 2},{horizon}"

    result = export(solution_path, "--agents", str(agents), "--times", times,
                    "--out", str(tmp_path / "a.csv"))
    assert result.exit_code == 0, result.output
    with (tmp_path / "a.csv").open() as handle:
        header = handle.readline().strip().split(",")
        count = sum(1 for _ in handle)
    assert header == COLUMNS
    assert count == agents * 3

    result = export(solution_path, "--agents", str(agents), "--times", times,
                    "--format", "npz", "--out", str(tmp_path / "a.npz"))
    assert result.exit_code == 0, result.output
    with np.load(tmp_path / "a.npz", allow_pickle=False) as data:
        assert sorted(data.files) == sorted(
            ["s", "t", "position", "quaternion", "velocity", "body_rate"])
        assert data["position"].shape == (agents, 3, 3)
        assert data["quaternion"].shape == (agents, 3, 4)
        expected = solution.agents(agents, [0.0, horizon / 2, horizon])
        np.testing.assert_array_equal(data["position"], expected["position"])

    result = export(solution_path, "--agents", str(agents), "--times", times,
                    "--format", "json", "--out", str(tmp_path / "a.json"))
    assert result.exit_code == 0, result.output
    items = json.loads((tmp_path / "a.json").read_text())
    assert len(items) == agents
    assert set(items[-1]) == {"agent", "s", "t", "position", "quaternion", "velocity",
                              "body_rate"}
    assert items[-1]["s"] == pytest.approx(solution.length)
    assert len(items[0]["position"]) == 3
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.csv", "a.json", "a.npz"]


@pytest.mark.parametrize("agents", MANY)
def test_export_bernstein_of_many_agents(solved, tmp_path, agents):
    _, out = solved
    solution_path = out / "solution.json"
    solution, _ = read_solution(solution_path)
    target = tmp_path / "curves"
    result = export(solution_path, "--agents", str(agents), "--format", "bernstein",
                    "--out", str(target))
    assert result.exit_code == 0, result.output
    files = sorted(target.iterdir())
    assert len(files) == agents
    assert [p.name for p in tmp_path.iterdir()] == ["curves"]
    last = json.loads(files[-1].read_text())
    assert files[-1].name == f"agent-{agents - 1}.json"
    assert last["duration"] == solution.horizon
    points = np.array(last["control_points"])
    assert points.shape == (solution.degree[1] + 1, 3)
    # A Bezier curve starts at its first control point and ends at its last one.
    ends = solution.agents(agents, [0.0, solution.horizon])["position"][-1]
    np.testing.assert_allclose(points[[0, -1]], ends, atol=1e-12)


def test_export_rate_default_and_bad_inputs(solved, tmp_path):
    _, out = solved
    solution_path = out / "solution.json"
    result = export(solution_path, "--agents", "2", "--rate", "10", "--out",
                    str(tmp_path / "b.csv"))
    assert result.exit_code == 0, result.output
    horizon = read_solution(solution_path)[0].horizon
    rows = (tmp_path / "b.csv").read_text().splitlines()
    assert len(rows) - 1 == 2 * len(sample_times(horizon, 10.0))

    result = export(solution_path, "--agents", "2", "--times", "-1")
    assert result.exit_code == 2
    assert "outside the plan's horizon" in result.output

    other = tmp_path / "other.json"
    other.write_text("{}")
    result = export(other, "--agents", "2")
    assert result.exit_code == 2
    assert "not a rodplan solution file" in result.output
    assert "Traceback" not in result.output


def test_export_refuses_an_unsolved_solution(tmp_path):
    scenario = tmp_path / "too_fast_turn.yaml"
    scenario.write_text(TOO_FAST_TURN)
    invoke("solve", str(scenario), "--out", str(tmp_path / "out"))
    result = export(tmp_path / "out" / "solution.json", "--agents", "2")
    assert result.exit_code == 3
    assert "not solved" in result.output


def test_a_certificate_not_decided_fails_the_plan_but_keeps_the_file(tmp_path, monkeypatch):
    from rodplan.solvers import certificate as certificate_module

    def undecided(*args, **kwargs):
        raise NotDecided("rate_range did not reach tol=1e-06 within 10 patches")

    monkeypatch.setattr(certificate_module, "rate_range", undecided)
    out = tmp_path / "out"
    result = invoke("solve", CASE1, "--degree", "4,4", "--out", str(out),
                    "--no-record")
    assert result.exit_code == 3
    document = json.loads((out / "solution.json").read_text())
    assert document["status"] == "failed"
    assert document["solver"]["return_status"] == "Solve_Succeeded"
    assert document["diagnosis"][0]["key"] == "certificate"
    assert "not decided" in document["diagnosis"][0]["constraint"]
    assert not (out / "agents.csv").exists()


def test_a_plan_with_non_finite_values_is_written_but_not_recorded(case1_solved, tmp_path):
    from rodplan.outputs import Outputs, write_set
    from rodplan.pipeline import Plan
    from rodplan.solvers.solution_file import solution_document

    solution, scenario = case1_solved
    broken = dataclasses.replace(solution, status="failed", fields={
        **solution.fields, "r": solution.fields["r"] * np.nan})
    plan = Plan(broken, None, [], solution_document(broken, scenario, None, []))
    with Outputs.open(tmp_path / "out") as outputs:
        written, notes = write_set(outputs, plan, scenario, 3, 20.0)
    assert notes == ["no recording: cannot draw the solution: fields.r is not finite"]
    assert written == [tmp_path / "out" / "solution.json"]
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["solution.json"]


@pytest.mark.parametrize(("value", "code"), [("auto", 0), ("1,1", 0), ("aut", 2), ("0,1", 2)])
def test_split_on_the_command_line(tmp_path, value, code):
    result = invoke("solve", CASE1, "--degree", "4,4", "--split", value, "--out",
                    str(tmp_path / "out"), "--no-record")
    assert result.exit_code == code, result.output
    if code == 0:
        document = json.loads((tmp_path / "out" / "solution.json").read_text())
        assert document["refinement"]["split"] == ("auto" if value == "auto" else "fixed")
    else:
        assert "--split" in result.output


def test_quiet_prints_the_result_line_only(tmp_path):
    result = runner.invoke(app, ["solve", CASE1, "--degree", "4,4", "--out", str(tmp_path),
                                 "-q", "--no-record"], catch_exceptions=False)
    assert result.exit_code == 0, result.output
    line, = result.output.splitlines()
    assert line.startswith("status: solved (certified), horizon ")
    assert line.endswith(f": wrote {tmp_path}")


def test_off_a_terminal_each_stage_is_one_line_and_no_iteration_is_shown(tmp_path):
    completed = subprocess.run([sys.executable, "-m", "rodplan", "solve", CASE1, "--degree",
                                "4,4", "--out", str(tmp_path), "--no-record"],
                               capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert completed.returncode == 0, completed.stderr
    assert completed.stderr.splitlines() == [
        "compiling (1 patch)", "deriving (CasADi builds the derivatives)", "solving (IPOPT)",
        "certifying", "writing"]
