"""rodplan.recording: entity paths, static and temporal rows, counts, values, atomic writes."""

from __future__ import annotations

import dataclasses
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from rerun.chunk import RrdReader

from compiler import rotations
from dsl import geometry
from dsl.models import Obstacle
from rodplan import recording
from rodplan.agents import sample_times
from solvers.margins import motion_margins

ROOT = Path(__file__).resolve().parents[2]
CASE1 = ROOT / "scenarios" / "paper_case1_ellipse.yaml"
STATIC = [
    "/world/obstacles/0", "/world/formation/initial", "/world/formation/final",
    "/world/formation/achieved_final", "/world/surface", "/world/trajectories",
    *(f"/bounds/surfaces/{key}" for key in ("speed", "angular_rate", "strain", "bending")),
    *(f"/bounds/surfaces/{key}/bound" for key in ("speed", "angular_rate", "strain", "bending")),
]
TEMPORAL = [
    "/world/rod", "/world/agents", "/world/agents/frames",
    *(f"/bounds/{key}" for key in ("speed", "angular_rate", "bending", "strain_max",
                                   "strain_min", "limit", "clearance/0")),
]


pytestmark = pytest.mark.usefixtures("strict_rerun")


@pytest.fixture(scope="module")
def case1(case1_solved):
    return case1_solved


def chunks_by_entity(path: Path) -> dict[str, list]:
    found: dict[str, list] = {}
    for chunk in RrdReader(path).stream():
        found.setdefault(chunk.entity_path, []).append(chunk)
    return found


def column(chunks, name: str) -> list:
    """The rows of one component column over an entity's chunks (each row a list)."""
    rows = []
    for chunk in chunks:
        batch = chunk.to_record_batch()
        if name in batch.schema.names:
            rows.extend(batch.column(name).to_pylist())
    return rows


def temporal_rows(chunks) -> int:
    return sum(chunk.num_rows for chunk in chunks if not chunk.is_static)


def test_every_entity_is_recorded_static_or_once_per_sample_time(case1, tmp_path):
    solution, scenario = case1
    path = recording.record(solution, scenario, tmp_path / "a.rrd", agents=7, rate=10.0)
    assert path == tmp_path / "a.rrd"
    times = sample_times(solution.horizon, 10.0)
    entities = chunks_by_entity(path)
    for name in STATIC:
        assert name in entities, name
        assert all(chunk.is_static for chunk in entities[name]), name
    for name in TEMPORAL:
        assert name in entities, name
        assert temporal_rows(entities[name]) == len(times), name
        assert all(chunk.timeline_names == [recording.TIMELINE]
                   for chunk in entities[name] if not chunk.is_static), name

    agents = entities["/world/agents"]
    assert [len(row) for row in column(agents, "Points3D:positions")] == [7] * len(times)
    assert column(agents, "Points3D:labels") == [[str(i) for i in range(7)]]
    frames = entities["/world/agents/frames"]
    assert [len(row) for row in column(frames, "Arrows3D:vectors")] == [21] * len(times)
    assert len(column(frames, "Arrows3D:colors")[0]) == 21
    rod = column(entities["/world/rod"], "LineStrips3D:strips")
    assert [len(row) for row in rod] == [1] * len(times)
    assert len(rod[0][0]) == recording.ROD_SAMPLES
    strips = column(entities["/world/trajectories"], "LineStrips3D:strips")[0]
    assert [len(strip) for strip in strips] == [len(times)] * 7
    # the last agent's path is r(L, t) at the sample times
    expected = solution.sample("r", [solution.length], times)[0]
    np.testing.assert_allclose(strips[-1], expected, atol=1e-6)
    edge = column(entities["/world/formation/achieved_final"], "LineStrips3D:strips")[0][0]
    np.testing.assert_allclose(edge[-1], solution.sample("r", [solution.length],
                                                         [solution.horizon])[0, 0], atol=1e-6)
    surface = column(entities["/world/surface"], "Mesh3D:vertex_positions")[0]
    assert len(surface) == recording.GRID_SAMPLES**2


def test_the_file_names_the_app_and_the_solution_and_embeds_a_blueprint(case1, tmp_path):
    solution, scenario = case1
    path = recording.record(solution, scenario, tmp_path / "a.rrd", agents=3)
    reader = RrdReader(path)
    (store,) = reader.recordings()
    assert store.application_id == recording.APPLICATION_ID == "rodplan"
    assert store.recording_id == recording.recording_id(solution, scenario)
    assert len(reader.blueprints()) == 1


def test_recording_id_depends_on_the_name_and_the_control_points(case1):
    solution, scenario = case1
    same = recording.recording_id(solution, scenario.model_dump(mode="json"))
    assert same == recording.recording_id(solution, scenario)
    fields = {**solution.fields, "r": solution.fields["r"] + 1e-12}
    moved = dataclasses.replace(solution, fields=fields)
    assert recording.recording_id(moved, scenario) != same
    renamed = scenario.model_copy(update={"name": "other"})
    assert recording.recording_id(solution, renamed) != same


def test_bound_series_are_the_dense_margins_over_time(case1):
    solution, scenario = case1
    times = np.linspace(0.0, solution.horizon, 201)  # the grid of motion_margins
    series = recording.bound_series(solution, scenario, times)
    clearance = recording.clearance_series(solution, scenario, times)
    margins = {(m.key, m.kind): m.value for m in motion_margins(solution, scenario)}
    bounds = scenario.bounds
    expected = {
        "speed": margins["bounds.speed", "max"] / bounds.speed,
        "angular_rate": margins["bounds.angular_rate", "max"] / bounds.angular_rate,
        "bending": margins["bounds.bending", "max"] / bounds.bending,
        "strain_max": margins["bounds.strain", "max"] / bounds.strain[1],
    }
    for key, value in expected.items():
        assert series[key].max() == pytest.approx(value, rel=1e-9), key
    assert series["strain_min"].min() == pytest.approx(
        margins["bounds.strain", "min"] / bounds.strain[0], rel=1e-9)
    assert clearance["0"].min() == pytest.approx(margins["obstacles[0]", "min"], abs=1e-12)
    assert np.all(series["limit"] == 1.0)


SHAPES = [
    {"sphere": {"center": [1, 1, 1], "radius": 0.1}, "name": "ball"},
    {"ellipsoid": {"center": [1, 0, 1], "semi_axes": [0.1, 0.2, 0.05],
                   "euler": [0.1, 0.2, 0.3]}},
    {"box": {"center": [0, 1, 1], "size": [0.1, 0.2, 0.3]}, "name": "crate 1"},
    {"polytope": {"vertices": [[2, 0, 0], [2.1, 0, 0], [2, 0.1, 0], [2, 0, 0.1]]}},
    {"halfspace": {"normal": [0, 0, 1], "point": [0, 0, -1]}, "name": "ground"},
]


def test_every_obstacle_shape_is_drawn_as_its_archetype(case1, tmp_path):
    solution, scenario = case1
    obstacles = tuple(Obstacle.model_validate(shape) for shape in SHAPES)
    scenario = scenario.model_copy(update={"obstacles": obstacles})
    names = recording.obstacle_names(scenario)
    assert names == ["ball", "1", r"crate\ 1", "3", "ground"]
    path = recording.record(solution, scenario, tmp_path / "a.rrd", agents=2, rate=5.0)
    entities = chunks_by_entity(path)
    expected = {"ball": "Ellipsoids3D:half_sizes", "1": "Ellipsoids3D:quaternions",
                r"crate\ 1": "Boxes3D:half_sizes", "3": "Mesh3D:triangle_indices",
                "ground": "Mesh3D:vertex_positions"}
    for name, component in expected.items():
        chunks = entities[f"/world/obstacles/{name}"]
        assert all(chunk.is_static for chunk in chunks)
        assert column(chunks, component), name
        assert temporal_rows(entities[f"/bounds/clearance/{name}"]) == len(
            sample_times(solution.horizon, 5.0))
    # a tetrahedron: four triangular facets
    assert len(column(entities["/world/obstacles/3"], "Mesh3D:triangle_indices")[0]) == 4
    ground = np.array(column(entities["/world/obstacles/ground"], "Mesh3D:vertex_positions")[0])
    np.testing.assert_allclose(ground[:, 2], -1.0)
    times = np.array([0.0, solution.horizon])
    clearance = recording.clearance_series(solution, scenario, times)
    r = solution.sample("r", np.linspace(0, solution.length, recording.CURVE_SAMPLES), times)
    for name, obstacle in zip(names, obstacles, strict=True):
        distances = geometry.obstacle_distance(obstacle.shape, r[:, 0])
        assert clearance[name][0] == pytest.approx(distances.min(), abs=1e-12)


def test_rerun_verifies_a_file_with_every_shape(case1, tmp_path):
    solution, scenario = case1
    obstacles = tuple(Obstacle.model_validate(shape) for shape in SHAPES)
    scenario = scenario.model_copy(update={"obstacles": obstacles})
    path = recording.record(solution, scenario, tmp_path / "a.rrd", agents=4, rate=5.0)
    completed = subprocess.run([sys.executable, "-m", "rerun", "rrd", "verify", str(path)],
                               capture_output=True, text=True, check=False)
    assert completed.returncode == 0, completed.stdout + completed.stderr


def test_directors_are_the_columns_of_the_rotation(case1):
    theta = np.array([[0.3, -0.4, 1.2], [0.0, 0.0, 0.0]])
    arrows = recording.directors(theta, 2.0)
    matrix = rotations.rotation_matrix(theta)
    for k in range(3):
        np.testing.assert_allclose(arrows[:, k, :], 2.0 * matrix[:, :, k], atol=1e-6)


def test_colours():
    colours = recording.colour_map(np.array([0.0, 1.0, 1.5, np.nan]))
    assert colours.dtype == np.uint8
    assert colours[:, 3].tolist() == [255] * 4
    assert colours[0, :3].tolist() == [68, 1, 84]
    assert colours[1, :3].tolist() == [253, 231, 37]
    assert colours[2, :3].tolist() == list(recording.OVER[:3])
    hues = recording.hues(np.linspace(0.0, 1.0, 5))
    assert len({tuple(colour) for colour in hues.tolist()}) == 5


def test_the_surface_can_be_coloured_by_time(case1, tmp_path):
    solution, scenario = case1
    by_speed = recording.record(solution, scenario, tmp_path / "a.rrd", agents=2, rate=5.0)
    by_time = recording.record(solution, scenario, tmp_path / "b.rrd", agents=2, rate=5.0,
                               colour="time")
    colours = [column(chunks_by_entity(path)["/world/surface"], "Mesh3D:vertex_colors")[0]
               for path in (by_speed, by_time)]
    assert colours[0] != colours[1]
    assert len(colours[1]) == recording.GRID_SAMPLES**2
    with pytest.raises(ValueError, match="colour"):
        recording.record(solution, scenario, tmp_path / "c.rrd", colour="rainbow")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.rrd", "b.rrd"]


def test_ten_thousand_agents_at_given_times(case1, tmp_path):
    solution, scenario = case1
    times = [0.0, solution.horizon / 3, solution.horizon]
    path = recording.record(solution, scenario, tmp_path / "a.rrd", agents=10_000, times=times)
    entities = chunks_by_entity(path)
    rows = column(entities["/world/agents"], "Points3D:positions")
    assert [len(row) for row in rows] == [10_000] * 3
    assert temporal_rows(entities["/world/agents/frames"]) == 3


def test_a_solution_without_a_finite_horizon_is_refused(case1, tmp_path):
    solution, scenario = case1
    with pytest.raises(recording.RecordingError, match="horizon"):
        recording.record(dataclasses.replace(solution, horizon=float("nan")), scenario,
                         tmp_path / "a.rrd")
    with pytest.raises(ValueError, match="at least 2 agents"):
        recording.record(solution, scenario, tmp_path / "a.rrd", agents=1)
    assert list(tmp_path.iterdir()) == []


def test_an_interrupted_recording_leaves_no_file(case1, tmp_path, monkeypatch):
    solution, scenario = case1

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(recording, "_log_frames", interrupted)
    with pytest.raises(KeyboardInterrupt):
        recording.record(solution, scenario, tmp_path / "a.rrd")
    assert list(tmp_path.iterdir()) == []


def test_an_interrupted_recording_keeps_the_earlier_file(case1, tmp_path, monkeypatch):
    solution, scenario = case1
    path = recording.record(solution, scenario, tmp_path / "a.rrd", agents=3)
    before = path.read_bytes()

    def failing(*args, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr(recording, "_log_bounds", failing)
    with pytest.raises(OSError, match="disk full"):
        recording.record(solution, scenario, path, agents=5)
    assert [p.name for p in tmp_path.iterdir()] == ["a.rrd"]
    assert path.read_bytes() == before


def test_rerun_turned_off_in_the_environment_is_an_error_not_an_empty_file(
        case1, tmp_path, monkeypatch):
    solution, scenario = case1
    monkeypatch.setenv("RERUN", "off")
    with pytest.raises(recording.RecordingError, match="RERUN"):
        recording.record(solution, scenario, tmp_path / "recording.rrd")
    assert list(tmp_path.iterdir()) == []


def test_the_certificate_marks_where_each_judged_constraint_is_tightest(case1, tmp_path):
    from solvers.certificate import certify

    solution, scenario = case1
    certificate = certify(solution, scenario)
    path = recording.record(solution, scenario, tmp_path / "a.rrd", certificate=certificate)
    marks = chunks_by_entity(path)["/world/certificate"]
    assert all(chunk.is_static for chunk in marks)
    judged = [e for e in certificate.entries if e.passed is not None]
    (labels,) = column(marks, "Points3D:labels")
    assert len(labels) == len(judged)
    assert labels[0].startswith("bounds.speed norm(r_t)")
    (positions,) = column(marks, "Points3D:positions")
    speed = judged[0]
    np.testing.assert_allclose(positions[0], solution.sample("r", [speed.s], [speed.t])[0, 0],
                               atol=1e-6)
    assert "/world/certificate" not in chunks_by_entity(
        recording.record(solution, scenario, tmp_path / "b.rrd"))
