"""Sheets from the command line: solve, verify, export (every format), the recording."""

from __future__ import annotations

import csv
import json
import re
import shutil
from pathlib import Path

import numpy as np
import pytest
from rerun.chunk import RrdReader
from typer.testing import CliRunner

from rodplan.cli import app
from rodplan.dsl import load_scenario
from rodplan.sheets import document, plan_sheet, write_sheet_set

from ..solvers import test_sheet_certificate as certificate_case
from ..solvers.sheet_dense import dense_values

ROOT = Path(__file__).resolve().parents[2]
DOME = ROOT / "scenarios" / "sheet_dome.yaml"
runner = CliRunner()


def invoke(*args: str):
    return runner.invoke(app, list(args), catch_exceptions=False)


@pytest.fixture(scope="module")
def dome_run(tmp_path_factory, sheet_dome_plan):
    """The dome's output set, written as ``rodplan solve`` writes it."""
    from rodplan.outputs import Outputs

    folder = tmp_path_factory.mktemp("dome")
    with Outputs.open(folder) as outputs:
        write_sheet_set(outputs, sheet_dome_plan)  # (paths, notes)
    return folder


def test_solve_writes_one_certified_set(tmp_path):
    result = invoke("solve", str(DOME), "--out", str(tmp_path / "run"))
    assert result.exit_code == 0, result.output
    assert "certificate (certified; proven on the continuum of (s1, s2, t))" in result.output
    written = {path.name for path in (tmp_path / "run").iterdir()}
    assert written == {"solution.json", "agents.csv", "recording.rrd"}
    saved = json.loads((tmp_path / "run" / "solution.json").read_text())
    assert saved["format"] == "rodplan.sheet/2"
    assert saved["status"] == "solved"
    assert saved["certificate"]["certified"] is True
    assert set(saved["files"]) == {"agents.csv", "recording.rrd"}
    assert saved["problem"]["variables"] == 823
    assert np.asarray(saved["theta"]).shape == np.asarray(saved["r"]).shape


def test_the_agent_table_holds_every_agent_at_every_time(dome_run, sheet_dome_plan):
    with (dome_run / "agents.csv").open() as handle:
        rows = list(csv.DictReader(handle))
    times = sorted({float(row["t"]) for row in rows})
    assert len(rows) == 100 * len(times)
    assert {"agent", "s", "t", "x", "y", "z", "qw", "vx", "wx"} <= set(rows[0])
    assert times[0] == 0.0
    assert times[-1] == pytest.approx(sheet_dome_plan.horizon, rel=1e-5)
    corner = [row for row in rows if row["agent"] == "99" and float(row["t"]) == 0.0]
    assert [float(corner[0][k]) for k in "xyz"] == pytest.approx([0.5, 0.5, 1.2])
    # every drone ends facing out of the dome (attitude: surface): its d3 along the normal
    last = [row for row in rows if float(row["t"]) == times[-1]]
    for row in last:
        x, y, z, w = (float(row[k]) for k in ("qx", "qy", "qz", "qw"))
        d3 = np.array([2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)])
        position = np.array([float(row[k]) for k in "xyz"])
        outward = (position - np.array([0, 0, 0.5])) / np.linalg.norm(
            position - np.array([0, 0, 0.5]))
        assert d3 @ outward > 0.97


def test_verify_passes_the_plan_and_fails_a_plan_pushed_into_the_ball(dome_run, tmp_path):
    assert invoke("verify", str(dome_run / "solution.json")).exit_code == 0
    saved = json.loads((dome_run / "solution.json").read_text())
    r = np.asarray(saved["r"])
    n = r.shape[2] - 1
    r[:, :, 1:n] = np.array([0, 0, 0.5]) + 0.3 * (r[:, :, 1:n] - np.array([0, 0, 0.5]))
    saved["r"] = r.tolist()
    tampered = tmp_path / "solution.json"
    tampered.write_text(json.dumps(saved))
    result = invoke("verify", str(tampered))
    assert result.exit_code == 3
    assert "FAILS" in result.output
    refused = invoke("export", str(tampered), "--format", "csv", "--out", str(tmp_path / "a.csv"))
    assert refused.exit_code == 3
    assert not (tmp_path / "a.csv").exists()


@pytest.mark.parametrize("fmt", ["csv", "json", "npz", "parquet", "curves", "bernstein",
                                 "crazyswarm"])
def test_every_export_format_writes_the_sheets_agents(dome_run, tmp_path, fmt):
    source = tmp_path / "solution.json"
    shutil.copy(dome_run / "solution.json", source)
    result = invoke("export", str(source), "--format", fmt)
    assert result.exit_code == 0, result.output
    assert "100" in result.output


def test_the_exported_curves_are_the_sheets_own(dome_run, tmp_path, sheet_dome_plan):
    source = tmp_path / "solution.json"
    shutil.copy(dome_run / "solution.json", source)
    assert invoke("export", str(source), "--format", "curves").exit_code == 0
    with np.load(tmp_path / "curves-100.npz") as data:
        curves = data["control_points"]
    from rodplan.compiler.bernstein import basis

    t = np.linspace(0, 1, 9)
    along = np.einsum("tk,akc->atc", basis(curves.shape[1] - 1, t), curves)
    direct = sheet_dome_plan.agents(t * sheet_dome_plan.horizon).reshape(100, 9, 3)
    np.testing.assert_allclose(along, direct, atol=1e-12)


def test_an_export_of_another_count_is_refused(dome_run, tmp_path):
    source = tmp_path / "solution.json"
    shutil.copy(dome_run / "solution.json", source)
    result = invoke("export", str(source), "--agents", "5")
    assert result.exit_code == 2
    assert "10 x 10 = 100 agents, not 5" in result.output


def test_the_agents_attitudes_start_level_and_are_exact_curves(sheet_dome_plan):
    solution = sheet_dome_plan.solution
    sampled = solution.agents(100, [0.0, sheet_dome_plan.horizon])
    q = sampled["quaternion"]
    np.testing.assert_allclose(np.linalg.norm(q, axis=-1), 1.0, atol=1e-12)
    np.testing.assert_allclose(q[:, 0], [[0, 0, 0, 1]] * 100, atol=1e-9)  # level at the start
    np.testing.assert_allclose(sampled["velocity"], 0.0, atol=1e-9)  # at rest at both ends
    np.testing.assert_allclose(sampled["body_rate"], 0.0, atol=1e-9)  # and still
    # the attitude's curves (what a Crazyswarm export flies the yaw of) are theta's own
    from rodplan.compiler.bernstein import basis

    curves = solution.agent_curves(100, name="theta")
    t = np.linspace(0, 1, 7)
    along = np.einsum("tk,akc->atc", basis(curves.shape[1] - 1, t), curves)
    axes = (np.linspace(0, 1, 10),) * 2  # the dome's 10 x 10 grid over its 1 m square
    direct = solution.sample(*axes, t * solution.horizon, name="theta").reshape(100, 7, 3)
    np.testing.assert_allclose(along, direct, atol=1e-12)
    assert np.abs(direct[:, -1]).max() > 0.3  # the cap's frames are not level


def test_rod_options_are_refused_for_a_sheet(tmp_path):
    result = invoke("solve", str(DOME), "--degree", "4,4", "--out", str(tmp_path / "x"))
    assert result.exit_code == 2
    assert "not for a sheet" in result.output
    assert not (tmp_path / "x").exists()


def test_check_reports_the_sheets_problem():
    result = invoke("check", str(DOME))
    assert result.exit_code == 0, result.output
    assert "sheet 1 x 1 m, 10 x 10 agents, degree (4, 4, 4)" in result.output
    assert "823 variables, 1275 constraint rows" in result.output


@pytest.mark.usefixtures("strict_rerun")
def test_the_recording_holds_the_mesh_agents_obstacle_and_every_bounds_ratio(dome_run):
    found: dict[str, list] = {}
    for chunk in RrdReader(dome_run / "recording.rrd").stream():
        found.setdefault(chunk.entity_path, []).append(chunk)
    for entity in ("/world/sheet", "/world/agents", "/world/agents/d3", "/world/obstacles/0",
                   "/bounds/speed", "/bounds/stretch", "/bounds/bending", "/bounds/pitch",
                   "/bounds/angular_rate", "/bounds/clearance/0"):
        assert entity in found, sorted(found)
    rows = sum(chunk.num_rows for chunk in found["/world/sheet"] if not chunk.is_static)
    assert rows == 41
    speeds = []
    for chunk in found["/bounds/speed"]:
        batch = chunk.to_record_batch()
        name = next(n for n in batch.schema.names if n.endswith("scalars"))
        speeds.extend(value[0] for value in batch.column(name).to_pylist())
    assert 0.0 < max(speeds) <= 1.0


def test_a_sheet_that_fails_is_a_status_with_its_certificate():
    scenario = load_scenario(DOME)
    scenario = scenario.model_copy(update={"solver": scenario.solver.model_copy(
        update={"max_iter": 2})})
    plan = plan_sheet(scenario)
    assert plan.status != "solved"
    saved = document(plan)
    assert saved["status"] == plan.status
    worst = saved["diagnosis"][0]
    assert worst["key"] in {"bounds.speed", "bounds.stretch", "bounds.bending", "obstacles[0]"}
    assert worst["position"].startswith(str(DOME))
    assert worst["violation"] > 0
    assert len(worst["where"]) == 3
    from rodplan.sheets import summary_lines

    assert "most violated constraints:" in summary_lines(plan)


def test_angular_rate_and_shear_are_certified_and_hold_densely(tmp_path):
    """The sheet tilts by 30 degrees and its agents' attitudes turn with it (the final one
    is the tilted plane's frame): the rate bound is proven and holds on a dense check of
    the rotation matrices' own finite differences."""
    text = """
formation:
  sheet: {size: [0.6, 0.6], agents: [5, 5]}
formations:
  initial:
    plane: {center: [0, 0, 0]}
  final:
    plane: {center: [0.5, 0, 0.5], axes: [[0.8660254, 0, 0.5], [0, 1, 0]]}
    attitude: surface
    at_rest: true
bounds: {stretch: [0.8, 1.2], shear: 0.3, bending: 10, speed: 1.5, angular_rate: 3}
discretization: {degree: [2, 2, 4]}
"""
    path = tmp_path / "tilt.yaml"
    path.write_text(text)
    plan = plan_sheet(load_scenario(path))
    assert plan.status == "solved"
    labels = {f.key for f in plan.certificate.findings}
    assert {"bounds.shear", "bounds.angular_rate"} <= labels
    dense = dense_values(plan.solution, plan.scenario)
    assert dense["angular_rate"] <= 3.0
    assert dense["shear"] <= 0.3
    assert dense["angular_rate"] > 0.2  # it does turn: the final sheet is tilted by 30 degrees


@pytest.mark.slow
def test_a_sheet_passes_a_gap_narrower_than_itself_by_bending():
    scenario = load_scenario(ROOT / "scenarios" / "sheet_gap.yaml")
    plan = plan_sheet(scenario)
    assert plan.status == "solved"
    assert plan.certificate.certified
    assert len(plan.rounds) > 1  # the walls were grown around a start that crossed them
    dense = dense_values(plan.solution, scenario)
    for index in (0, 1):
        assert dense[f"clearance_{index}"] >= 0.02 - 1e-6
    # in the gap (x = 0) the sheet is narrower than the gap, so it is not flat there
    times = np.linspace(0, plan.horizon, 201)
    middle = plan.solution.sample([0.5], [0.2], times)[0, 0]
    crossing = times[np.argmin(np.abs(middle[:, 0]))]
    s1 = np.linspace(0, 1, 41)
    line = plan.solution.sample(s1, [0.2], [crossing])[:, 0, 0]
    assert np.ptp(line[:, 1]) < 0.66 + 1e-6           # its width fits the gap
    chord = np.linalg.norm(np.diff(line, axis=0), axis=-1).sum()
    assert chord >= 0.8 * 1.0 - 1e-6                   # while its length stays >= lo L1
    assert np.ptp(line[:, 2]) > 0.05 or np.ptp(line[:, 0]) > 0.05  # so it bends out of line


def test_the_python_api_plans_a_sheet():
    import rodplan

    plan = rodplan.plan(rodplan.load(str(DOME)))
    assert plan.status == "solved"
    assert plan.solution.agent_count == 100
    with pytest.raises(TypeError, match="not for a sheet"):
        rodplan.plan(rodplan.load(str(DOME)), degree=(4, 4))


def test_replay_records_a_sheets_solution_first(dome_run, tmp_path, monkeypatch):
    from rodplan.commands import replay as replay_module

    source = tmp_path / "solution.json"
    shutil.copy(dome_run / "solution.json", source)
    seen = []

    def run(command):
        path = Path(command[-1])
        entities = {chunk.entity_path for chunk in RrdReader(path).stream()}
        seen.append(entities)
        return 0

    monkeypatch.setattr(replay_module, "has_display", lambda: True)
    monkeypatch.setattr(replay_module, "run_viewer", run)
    result = invoke("replay", str(source))
    assert result.exit_code == 0, result.output
    (entities,) = seen
    assert {"/world/sheet", "/world/agents", "/bounds/speed"} <= entities


@pytest.mark.parametrize(("edit", "message"), [
    (lambda d: d.update(r=[[1, 2], [3]]), "r: 2 items, expected control points of shape"),
    (lambda d: d.update(r=np.zeros((10, 2, 2, 3)).tolist()), "r: 10 items, expected"),
    (lambda d: d.update(r=np.zeros((5, 5, 3, 3)).tolist()), "shape (5, 5, 5, 3)"),
    (lambda d: d.update(r=(np.ones((5, 5, 5, 3)) * 1e9).tolist()), "finite coordinates"),
    (lambda d: d["r"][0][0][0].__setitem__(1, True), "r[0][0][0][1]: bool, expected a number"),
    (lambda d: d.pop("theta"), "theta: NoneType, expected control points of shape"),
    (lambda d: d.update(theta=None), "theta: NoneType, expected control points of shape"),
    (lambda d: d.update(theta=np.zeros((5, 5, 4, 3)).tolist()), "theta[0][0]: 4 items"),
    (lambda d: d["theta"][0][0][0].__setitem__(2, True), "theta[0][0][0][2]: bool"),
    (lambda d: d["theta"][1][0][0].__setitem__(0, "0.1"), "theta[1][0][0][0]: str"),
    (lambda d: d.update(theta=(np.ones((5, 5, 5, 3)) * 1e300).tolist()), "finite angles"),
    (lambda d: d.update(horizon=-1), "horizon: expected seconds"),
    (lambda d: d["scenario"]["formation"]["sheet"].update(agents=[1, 5]), "scenario.formation"),
    (lambda d: d.pop("scenario"), "scenario: missing"),
])
def test_a_malformed_sheet_file_is_one_line_and_exit_2(dome_run, tmp_path, edit, message):
    saved = json.loads((dome_run / "solution.json").read_text())
    edit(saved)
    path = tmp_path / "solution.json"
    path.write_text(json.dumps(saved))
    for command in (("verify", str(path)), ("export", str(path), "--out", str(tmp_path / "a.csv"))):
        result = invoke(*command)
        assert result.exit_code == 2, result.output
        assert message in result.output
        assert "Traceback" not in result.output


def test_a_wild_sheet_is_refused_quickly(dome_run, tmp_path):
    import time

    saved = json.loads((dome_run / "solution.json").read_text())
    saved["scenario"]["discretization"]["degree"] = [8, 8, 8]  # the largest a file may hold
    r = np.random.default_rng(0).normal(scale=50.0, size=(9, 9, 9, 3))
    saved["r"] = r.tolist()
    saved["theta"] = np.random.default_rng(1).normal(scale=3.0, size=(9, 9, 9, 3)).tolist()
    path = tmp_path / "solution.json"
    path.write_text(json.dumps(saved))
    start = time.perf_counter()
    result = invoke("verify", str(path))
    assert result.exit_code == 3
    assert "FAILS" in result.output
    assert time.perf_counter() - start < 60  # a guard against a hang, not a speed test


def test_what_plans_only_rods_says_so_for_a_sheet(tmp_path):
    import rodplan
    from rodplan.dsl import ScenarioError
    from rodplan.dsl.sweep import load_sweep

    result = invoke("simulate", str(DOME), "--replan-every", "0.3", "-o", str(tmp_path / "s.rrd"))
    assert result.exit_code == 2
    assert "replans rods only" in result.output
    sweep = tmp_path / "sweep.yaml"
    sweep.write_text(f"scenario: {DOME}\nproduct:\n  bounds.speed: [1.0, 1.2]\n")
    with pytest.raises(ScenarioError, match="sweeps of sheets are not supported"):
        load_sweep(sweep)
    assert invoke("check", str(sweep)).exit_code == 2
    with pytest.raises(TypeError, match="replans a rod's scenario"):
        rodplan.Planner(rodplan.load(str(DOME)))


def test_a_rods_command_names_a_sheets_file_for_what_it_is(dome_run, tmp_path):
    source = tmp_path / "solution.json"
    shutil.copy(dome_run / "solution.json", source)
    result = invoke("record", str(source))
    assert result.exit_code == 2
    assert "a sheet's solution (rodplan.sheet/2)" in result.output


def test_a_degenerate_sheet_exported_unverified_has_finite_frames(dome_run, tmp_path):
    saved = json.loads((dome_run / "solution.json").read_text())
    saved["r"] = np.zeros((5, 5, 5, 3)).tolist()
    path = tmp_path / "solution.json"
    path.write_text(json.dumps(saved))
    result = invoke("export", str(path), "--format", "npz", "--unverified",
                    "--out", str(tmp_path / "a.npz"))
    assert result.exit_code == 0, result.output
    with np.load(tmp_path / "a.npz") as data:
        assert np.all(np.isfinite(data["quaternion"]))
        assert np.all(np.isfinite(data["body_rate"]))


def test_a_files_horizon_must_be_its_scenarios(dome_run, tmp_path):
    saved = json.loads((dome_run / "solution.json").read_text())
    saved["horizon"] = 5000.0  # beyond time.bounds [0.01, 1000]
    path = tmp_path / "solution.json"
    path.write_text(json.dumps(saved))
    result = invoke("verify", str(path))
    assert result.exit_code == 2
    assert "expected the scenario's time: within [0.01, 1000.0] s" in result.output


def test_a_rods_export_still_needs_its_agent_count(tmp_path):
    folder = tmp_path / "rod"
    solved = invoke("solve", str(ROOT / "scenarios" / "paper_case1_ellipse.yaml"), "--degree",
                    "4,4", "--no-record", "--out", str(folder), "-q")
    assert solved.exit_code == 0, solved.output
    result = invoke("export", str(folder / "solution.json"), "--format", "csv")
    assert result.exit_code == 2
    assert "--agents: required for a rod's solution" in result.output
    assert not list(folder.glob("agents-*"))


PLACES = """
formation:
  sheet:
    size: [1.0, 1.0]
    places: [[0.5, 0.5], [0, 0], [1, 0], [1, 1], [0, 1], [0.25, 0.75], [0.8, 0.3]]
formations:
  initial: {plane: {center: [0, 0, 1.2]}}
  final: {cap: {center: [0, 0, 0.5], radius: 0.5}, attitude: surface, at_rest: true}
obstacles:
  - sphere: {center: [0, 0, 0.5], radius: 0.3}
margin: 0.05
bounds: {stretch: [0.6, 1.6], bending: 12, speed: 1.0, angular_rate: 3}
"""


def test_agents_given_one_by_one_are_planned_certified_and_exported_in_order(tmp_path):
    """The same dome for seven agents at given places: the same NLP as the grid's (the
    problem never depends on the agents), and every output holds agent k at place k."""
    path = tmp_path / "places.yaml"
    path.write_text(PLACES)
    scenario = load_scenario(path)
    assert scenario.formation.sheet.count == 7
    result = invoke("solve", str(path), "--out", str(tmp_path / "run"))
    assert result.exit_code == 0, result.output
    assert "7 agents (places)" in result.output
    saved = json.loads((tmp_path / "run" / "solution.json").read_text())
    assert saved["status"] == "solved"
    assert saved["agents"] is None
    assert saved["places"][6] == [0.8, 0.3]
    with (tmp_path / "run" / "agents.csv").open() as handle:
        rows = list(csv.DictReader(handle))
    assert {row["agent"] for row in rows} == {str(k) for k in range(7)}
    first = [row for row in rows if row["agent"] == "1" and float(row["t"]) == 0.0]
    assert [float(first[0][k]) for k in "xyz"] == pytest.approx([-0.5, -0.5, 1.2])
    assert invoke("verify", str(tmp_path / "run" / "solution.json")).exit_code == 0
    out = tmp_path / "cf"
    exported = invoke("export", str(tmp_path / "run" / "solution.json"), "--format",
                      "crazyswarm", "--out", str(out))
    assert exported.exit_code == 0, exported.output
    wrong = invoke("export", str(tmp_path / "run" / "solution.json"), "--agents", "9")
    assert wrong.exit_code == 2
    assert "7 agents (places), not 9" in wrong.output


@pytest.mark.parametrize(("places", "message"), [
    ("[[0.5, 0.5], [0.5, 1.5]]", "a place is off the sheet"),
    ("[[0.5, 0.5], [-0.1, 0.5]]", "a place is off the sheet"),
    ("[]", "a sheet needs at least 2 agents (found 0 places"),
    ("[[0.5, 0.5]]", "a sheet needs at least 2 agents (found 1 place,"),
    ("[[0.5, 0.5], [.nan, 0.5]]", "places"),
    ("[[0.5, 0.5], [.inf, 0.5]]", "places"),
    ("[[0.5, 0.5], [true, 0.5]]", "places[1][0]: not a number (found true"),
    ("[[0.5, 0.5], [0.5, 0.5, 0.5]]", "places[1]: wrong number of items"),
    ("[[0.5, 0.5], 0.5]", "places[1]: not a list (found 0.5"),
    ("7", "places"),
    ("[" + ", ".join(["[0.5, 0.5]"] * 10_001) + "]", "at most 10000"),
])
def test_places_off_the_sheet_or_none_are_refused(places, message):
    """Each hostile list gets its own message, and only it (no "too few items" beside a bad
    item)."""
    from rodplan.dsl import ScenarioError, loads_scenario

    text = PLACES.replace(
        "[[0.5, 0.5], [0, 0], [1, 0], [1, 1], [0, 1], [0.25, 0.75], [0.8, 0.3]]", places)
    with pytest.raises(ScenarioError, match=re.escape(message)) as caught:
        loads_scenario(text, "p.yaml")
    assert len(caught.value.diagnostics) == 1


def test_places_and_a_grid_together_are_refused():
    from rodplan.dsl import ScenarioError, loads_scenario

    text = PLACES.replace("    size: [1.0, 1.0]\n", "    size: [1.0, 1.0]\n    agents: [3, 3]\n")
    with pytest.raises(ScenarioError, match="as a grid or as places, not both"):
        loads_scenario(text, "p.yaml")
    grid = PLACES.replace("initial: {plane: {center: [0, 0, 1.2]}}",
                          "initial: {grid: [[[0, 0, 0], [1, 0, 0]], [[0, 1, 0], [1, 1, 0]]]}")
    with pytest.raises(ScenarioError, match="a grid surface needs the agents as a grid"):
        loads_scenario(grid, "p.yaml")


def test_a_sheet_file_of_the_retired_format_says_what_to_do(dome_run, tmp_path):
    saved = json.loads((dome_run / "solution.json").read_text())
    saved["format"] = "rodplan.sheet/1"
    del saved["theta"]
    path = tmp_path / "solution.json"
    path.write_text(json.dumps(saved))
    result = invoke("verify", str(path))
    assert result.exit_code == 2
    assert "before sheets had an attitude field" in result.output
    assert "solve its scenario again" in result.output
    assert len(result.output.strip().splitlines()) == 1


def test_the_python_api_verifies_saves_records_and_reads_a_sheet(sheet_dome_plan, tmp_path):
    """rodplan.verify, save, record and read take a sheet's plan as the CLI does."""
    import rodplan

    plan = sheet_dome_plan
    certificate = rodplan.verify(plan.solution, plan.scenario)
    assert certificate.certified
    written = rodplan.save(plan, plan.scenario, tmp_path / "run")
    assert {path.name for path in written} == {"solution.json", "agents.csv", "recording.rrd"}
    assert rodplan.record(plan.solution, plan.scenario, tmp_path / "again.rrd").is_file()
    solution, scenario = rodplan.read(tmp_path / "run" / "solution.json")
    np.testing.assert_array_equal(solution.theta, plan.theta)
    assert scenario.model_dump(mode="json") == plan.scenario.model_dump(mode="json")



@pytest.mark.parametrize(("attitude", "message"), [
    ("tangent", "(found 'tangent', expected one of 'free', 'surface')"),
    ("surfce", "did you mean 'surface'"),
    ("3", "'free', 'surface' or {euler: [roll, pitch, yaw]}"),
    ("{euler: [0, 0]}", "euler"),
    ("{euler: [0, .nan, 0]}", "euler"),
    ("{euler: [0, 0, 0], extra: 1}", "extra"),
])
def test_hostile_sheet_attitudes_are_one_line_errors(attitude, message):
    from rodplan.dsl import ScenarioError, loads_scenario

    text = PLACES.replace("attitude: surface", f"attitude: {attitude}")
    with pytest.raises(ScenarioError, match=re.escape(message)) as caught:
        loads_scenario(text, "a.yaml")
    assert all(d.line is not None for d in caught.value.diagnostics)


@pytest.mark.usefixtures("strict_rerun")
def test_a_sheets_recording_moves_an_obstacle_on_its_parabola(tmp_path):
    """A ball at constant velocity and a thrown one (velocity and acceleration): each is
    translated by ``v t + a t^2 / 2`` on the timeline, as its certificate sees it."""
    from rodplan.dsl import geometry, loads_scenario
    from rodplan.sheets import RECORDED_TIMES, record_sheet
    from rodplan.solvers.sheet_solution import SheetSolution

    scenario = loads_scenario(certificate_case.SCENARIO, "w.yaml")  # one of its balls moves,
    # one is thrown
    u1, u2, tau = (np.linspace(0, 1, d + 1) for d in (3, 2, 3))
    r = np.stack(np.meshgrid(u1 - 0.5, (u2 - 0.5) * 0.8, tau, indexing="ij"), axis=-1)
    solution = SheetSolution(r=r, theta=np.zeros_like(r), horizon=2.0, size=(1.0, 0.8),
                             grid=(3, 3))
    path = record_sheet(solution, scenario, tmp_path / "s.rrd")
    found: dict[str, list] = {}
    for chunk in RrdReader(path).stream():
        found.setdefault(chunk.entity_path, []).append(chunk)
    times = np.linspace(0.0, 2.0, RECORDED_TIMES)
    moving = [index for index, obstacle in enumerate(scenario.obstacles)
              if geometry.is_moving(obstacle.shape)]
    assert any(geometry.is_accelerating(scenario.obstacles[i].shape) for i in moving)
    for index in moving:
        moved = []
        for chunk in found[f"/world/obstacles/{index}"]:
            batch = chunk.to_record_batch()
            name = next((n for n in batch.schema.names if n.endswith("translation")), None)
            if name is not None and not chunk.is_static:
                moved.extend(row[0] for row in batch.column(name).to_pylist())
        np.testing.assert_allclose(
            moved, geometry.obstacle_offset(scenario.obstacles[index].shape, times), atol=1e-6)
