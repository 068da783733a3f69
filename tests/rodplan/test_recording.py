"""rodplan.recording: entity paths, static and temporal rows, counts, values, atomic writes."""

from __future__ import annotations

import dataclasses
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from rerun.chunk import RrdReader

from rodplan import recording
from rodplan.agents import sample_times
from rodplan.dsl import geometry
from rodplan.dsl.models import Obstacle
from rodplan.solvers.margins import motion_margins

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
    # inverted, so that it holds at or below 1 like the others: nu_min / min norm(r_s)
    assert series["strain_min"].max() == pytest.approx(
        bounds.strain[0] / margins["bounds.strain", "min"], rel=1e-9)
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
    matrix = geometry.euler_to_matrix(theta)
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
    from rodplan.solvers.certificate import certify

    solution, scenario = case1
    certificate = certify(solution, scenario)
    path = recording.record(solution, scenario, tmp_path / "a.rrd", certificate=certificate)
    marks = chunks_by_entity(path)["/world/certificate"]
    assert all(chunk.is_static for chunk in marks)
    judged = [e for e in certificate.entries if e.passed is not None]
    (labels,) = column(marks, "Points3D:labels")
    assert len(labels) == len(judged)
    # numbered as the rows of the table ``certificate``
    assert labels[0].startswith("1. bounds.speed max norm(r_t)")
    (positions,) = column(marks, "Points3D:positions")
    speed = judged[0]
    np.testing.assert_allclose(positions[0], solution.sample("r", [speed.s], [speed.t])[0, 0],
                               atol=1e-6)
    without = chunks_by_entity(recording.record(solution, scenario, tmp_path / "b.rrd"))
    assert "/world/certificate" not in without
    assert "/certificate" not in without


# --------------------------------------------------------------------------- as the viewer shows it


def blueprint_views(path: Path) -> dict[str, dict[str, list]]:
    """The embedded blueprint's views by origin: each component's first row, the view's own
    and its properties' (``<view>/EyeControls3D`` and the like), e.g. ``ViewBlueprint:
    display_name`` or ``EyeControls3D:position``."""
    reader = RrdReader(path)
    (store,) = reader.blueprints()
    rows: dict[str, dict[str, list]] = {}
    for chunk in reader.stream(store=store):
        if not chunk.entity_path.startswith("/view/"):
            continue
        view = "/".join(chunk.entity_path.split("/")[:3])
        batch = chunk.to_record_batch()
        for name in batch.schema.names:
            if ":" in name and not name.startswith("rerun."):
                rows.setdefault(view, {})[name] = batch.column(name).to_pylist()[0]
    return {row["ViewBlueprint:space_origin"][0]: row for row in rows.values()}


def test_the_certificate_is_a_table_and_its_marks_labels_are_hidden(case1, tmp_path):
    """The marks' labels overlap where several constraints are tightest at one point: they
    are hidden (shown on hover), and the certificate is a markdown table in its own view."""
    from rodplan.solvers.certificate import certify

    solution, scenario = case1
    certificate = certify(solution, scenario)
    path = recording.record(solution, scenario, tmp_path / "a.rrd", certificate=certificate)
    entities = chunks_by_entity(path)
    assert column(entities["/world/certificate"], "Points3D:show_labels") == [[False]]
    table = entities["/certificate"]
    assert all(chunk.is_static for chunk in table)
    assert column(table, "TextDocument:media_type") == [["text/markdown"]]
    ((text,),) = column(table, "TextDocument:text")
    assert text == recording.certificate_table(certificate)
    assert text.startswith("**The certificate holds**")
    assert "**>= 0 holds**" in text
    rows = [line for line in text.splitlines() if line.startswith("| ") and line[2].isdigit()]
    assert len(rows) == len(certificate.entries)
    for number, (row, entry) in enumerate(zip(rows, certificate.entries, strict=True), start=1):
        cells = [cell.strip() for cell in row.strip("|").split(" | ")]
        assert cells[0] == str(number)
        assert cells[1] == {True: "yes", False: "**NO**", None: "reported"}[entry.passed]
        assert cells[2] == entry.key
        # one convention, the certificate's own: bound - worst (max), worst - bound (min)
        assert cells[4] == ("–" if entry.margin is None else f"{entry.margin:+.3g}")
        assert cells[5] == f"{entry.worst:.6g}"
    views = blueprint_views(path)
    assert views["certificate"]["ViewBlueprint:class_identifier"] == ["TextDocument"]
    assert "margin >= 0 holds" in views["certificate"]["ViewBlueprint:display_name"][0]
    assert "certificate" not in blueprint_views(recording.record(solution, scenario,
                                                                 tmp_path / "b.rrd"))


def test_a_failed_certificate_says_so_in_its_table(case1):
    from rodplan.solvers.certificate import certify

    solution, scenario = case1
    certificate = certify(solution, scenario)
    entry = next(e for e in certificate.entries if e.passed)
    failed = dataclasses.replace(certificate, entries=(
        dataclasses.replace(entry, passed=False, upper=2 * entry.bound),
        *certificate.entries[1:]))
    text = recording.certificate_table(failed)
    assert text.startswith("**The certificate fails (1 entry does not hold)**")
    row = next(line for line in text.splitlines() if line.startswith("| 1 |"))
    assert "| **NO** |" in row
    assert f"| {-entry.bound:+.3g} |" in row


def test_the_final_target_curve_shows_around_what_lies_on_it(case1, tmp_path):
    """At t = T the rod, the achieved edge and the agents lie on the final target curve:
    it is drawn wider than the rod and the edge (it shows around them), the agents wider
    still (beads on it), and the agents' labels, which covered it, are hidden."""
    solution, scenario = case1
    path = recording.record(solution, scenario, tmp_path / "a.rrd", agents=10, rate=5.0)
    entities = chunks_by_entity(path)

    def radius(entity: str, archetype: str) -> float:
        (radii,) = column(entities[entity], f"{archetype}:radii")
        assert len(radii) == 1
        assert radii[0] < 0, entity  # UI points: the same on screen at any zoom
        return -radii[0]

    target = radius("/world/formation/final", "LineStrips3D")
    assert target == recording.TARGET_RADIUS == radius("/world/formation/initial", "LineStrips3D")
    assert column(entities["/world/formation/final"], "LineStrips3D:colors") == [
        [0x000000FF]]  # black
    assert target > radius("/world/formation/achieved_final", "LineStrips3D")
    assert target > radius("/world/rod", "LineStrips3D")
    assert radius("/world/agents", "Points3D") > target
    assert column(entities["/world/agents"], "Points3D:show_labels") == [[False]]
    assert column(entities["/world/agents"], "Points3D:labels") == [[str(i) for i in range(10)]]


def test_every_bound_series_holds_at_or_below_one_and_says_what_it_plots(case1, tmp_path):
    """One convention for the plot titled "<= 1 holds": strain_min is nu_min / strain."""
    solution, scenario = case1
    path = recording.record(solution, scenario, tmp_path / "a.rrd", agents=2, rate=20.0)
    entities = chunks_by_entity(path)
    names = {key: column(entities[f"/bounds/{key}"], "SeriesLines:names")[0][0]
             for key in recording.SERIES_NAMES if f"/bounds/{key}" in entities}
    assert names == {"speed": "speed / v_max", "angular_rate": "angular rate / w_max",
                     "bending": "bending / mu_max", "strain_max": "strain / nu_max",
                     "strain_min": "nu_min / strain", "pitch": "abs(pitch) / pitch_max",
                     "limit": "bound"}  # Case 1 sets no acceleration bound
    # the plan is certified, so every ratio is at most 1 (up to the certificate's tolerance)
    for key in names:
        values = [row[0] for row in column(entities[f"/bounds/{key}"], "Scalars:scalars")]
        assert max(values) <= 1.0 + 1e-6, key
    assert column(entities["/bounds/clearance/0"], "SeriesLines:names") == [["0 clearance (m)"]]
    views = blueprint_views(path)
    assert views["bounds"]["ViewBlueprint:display_name"] == [recording.BOUNDS_TITLE]
    assert "(<= 1 holds)" in recording.BOUNDS_TITLE
    assert views["bounds/clearance"]["ViewBlueprint:display_name"] == [
        "obstacle clearance (m, >= 0 holds)"]
    # where nu_min / strain exceeds 1 the strain is below nu_min: that is what a failure shows
    strain = recording.motion_norms(solution, np.linspace(0, 1, recording.CURVE_SAMPLES),
                                    np.array([0.5]))["strain"]
    raised = scenario.model_copy(update={"bounds": scenario.bounds.model_copy(
        update={"strain": (1.01 * float(strain.min()), scenario.bounds.strain[1])})})
    series = recording.bound_series(solution, raised, np.array([0.5 * solution.horizon]))
    assert series["strain_min"][0] == pytest.approx(1.01)


def test_each_bound_surface_view_frames_the_whole_surface(case1, tmp_path):
    """The camera of each bound surface's view looks at the middle of the box [0, 1]^2 x
    [0, top], z up, from far enough that the box's bounding sphere fits the field of view."""
    solution, scenario = case1
    path = recording.record(solution, scenario, tmp_path / "a.rrd", agents=2, rate=5.0)
    entities = chunks_by_entity(path)
    views = blueprint_views(path)
    ratios = recording.surface_ratios(scenario, recording.grid_norms(solution))
    for key in recording.SURFACE_BOUNDS:
        view = views[f"bounds/surfaces/{key}"]
        heights = np.array(column(entities[f"/bounds/surfaces/{key}"],
                                  "Mesh3D:vertex_positions")[0])[:, 2]
        top = max(1.0, heights.max())
        assert top == pytest.approx(max(1.0, ratios[key].max()), rel=1e-6)
        target = np.array(view["EyeControls3D:look_target"][0])
        eye = np.array(view["EyeControls3D:position"][0])
        np.testing.assert_allclose(target, [0.5, 0.5, top / 2], rtol=1e-6)
        assert view["EyeControls3D:eye_up"] == [[0.0, 0.0, 1.0]]
        radius = 0.5 * np.sqrt(2.0 + top**2)
        assert np.linalg.norm(eye - target) >= radius / np.sin(recording.FOV_Y / 2)
        assert eye[2] > top  # from above
        assert column(entities[f"/bounds/surfaces/{key}"], "ViewCoordinates:xyz") == [
            [[3, 5, 1]]]  # right-handed, z up (rerun's codes: 3 right, 5 forward, 1 up)
        assert view["ViewBlueprint:display_name"][0].startswith(recording.SURFACE_NAMES[key])
    # a surface above its bound is framed too
    assert recording.surface_eye(3.0).look_target.as_arrow_array().to_pylist() == [
        [0.5, 0.5, 1.5]]


def test_the_blueprint_is_made_active_so_the_web_viewer_shows_it(case1, tmp_path):
    """Only a default blueprint is not used by the web viewer, which has made a layout of
    its own by the time the file's blueprint arrives: the tabs never showed."""
    solution, scenario = case1
    path = recording.record(solution, scenario, tmp_path / "a.rrd", agents=2, rate=5.0)
    completed = subprocess.run([sys.executable, "-m", "rerun", "rrd", "print", str(path)],
                               capture_output=True, text=True, check=True)
    (command,) = [line for line in completed.stdout.splitlines()
                  if line.startswith("BlueprintActivationCommand")]
    assert "make_active: true" in command
    assert "make_default: true" in command


@pytest.mark.slow
@pytest.mark.skipif(shutil.which("chromium") is None, reason="no chromium (apt-get install "
                    "chromium) to screenshot the web viewer")
def test_the_web_viewer_shows_both_tabs(case1, tmp_path, monkeypatch):
    """``bench/viewer_screenshot.py`` on a recording: the viewer shows the plan, and the
    second tab (the bound surfaces) opens; the PNGs are for a person to look at."""
    pytest.importorskip("playwright.sync_api", reason="pip install playwright")
    image = pytest.importorskip("PIL.Image", reason="pip install pillow")
    from rodplan.solvers.certificate import certify

    # bench/ is a folder of scripts, not a package: imported as the scripts are run
    monkeypatch.syspath_prepend(str(ROOT / "bench"))
    screenshot = pytest.importorskip("viewer_screenshot")
    solution, scenario = case1
    path = recording.record(solution, scenario, tmp_path / "a.rrd",
                            certificate=certify(solution, scenario))
    plan, surfaces = screenshot.screenshots(path, tmp_path / "shots")
    # the recording's blueprint is applied: its second tab opened, on click
    assert screenshot.tab_selected(surfaces)
    assert not screenshot.tab_selected(plan)
    pictures = [image.open(png).convert("RGB") for png in (plan, surfaces)]
    assert all(picture.size == screenshot.SIZE for picture in pictures)
    # drawn, not blank: many colours in each (the welcome screen or an empty view has few)
    assert all(len(picture.getcolors(1 << 24)) > 1000 for picture in pictures)


def test_a_moving_obstacle_moves_on_the_timeline(case1, tmp_path):
    solution, scenario = case1
    from rodplan.dsl.loader import validate_data

    data = scenario.model_dump(mode="json")
    data["obstacles"][0]["sphere"]["velocity"] = [0.1, 0.0, -0.05]
    moving = validate_data(data, scenario.source)
    path = recording.record(solution, moving, tmp_path / "m.rrd", agents=5, rate=10.0)
    times = sample_times(solution.horizon, 10.0)
    chunks = chunks_by_entity(path)["/world/obstacles/0"]
    assert any(chunk.is_static for chunk in chunks)  # the shape, its size and colour
    assert temporal_rows(chunks) == len(times)
    moved = [row[0] for row in column([c for c in chunks if not c.is_static],
                                      "Transform3D:translation")]
    np.testing.assert_allclose(moved, np.outer(times, (0.1, 0.0, -0.05)), atol=1e-6)
    data["obstacles"][0]["sphere"]["acceleration"] = [0.0, 0.0, -1.0]  # and one thrown
    thrown = validate_data(data, scenario.source)
    path = recording.record(solution, thrown, tmp_path / "a.rrd", agents=5, rate=10.0)
    chunks = chunks_by_entity(path)["/world/obstacles/0"]
    moved = [row[0] for row in column([c for c in chunks if not c.is_static],
                                      "Transform3D:translation")]
    np.testing.assert_allclose(moved, np.outer(times, (0.1, 0.0, -0.05))
                               + np.outer(times**2, (0.0, 0.0, -0.5)), atol=1e-6)
    clearance = recording.clearance_series(solution, moving, times)["0"]
    seen = geometry.relative_points(moving.obstacles[0].shape,
                                    solution.sample("r", np.linspace(0, solution.length, 201),
                                                    times), times[None, :])
    direct = geometry.obstacle_distance(moving.obstacles[0].shape, seen.reshape(-1, 3))
    assert clearance.min() == pytest.approx(direct.min(), abs=1e-3)
