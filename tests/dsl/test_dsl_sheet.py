"""The sheet language: loading, the edge surfaces' geometry, and the pre-solve checks."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from rodplan.dsl import Scenario, ScenarioError, loads_scenario
from rodplan.dsl.sheet import SURFACE_KEYS, SheetEdge, SheetScenario, check_sheet

ROOT = Path(__file__).resolve().parents[2]

BASE = """
formation:
  sheet: {{size: [1.0, 0.6], agents: [4, 3]}}
formations:
  initial:
    {initial}
  final:
    {final}
bounds: {{stretch: [0.5, 1.5], bending: 20, speed: 1}}
"""


def sheet(initial: str = "plane: {center: [0, 0, 0]}",
          final: str = "plane: {center: [0, 0, 1]}") -> SheetScenario:
    return loads_scenario(BASE.format(initial=initial, final=final), "s.yaml")


def test_a_sheet_loads_as_a_sheet_and_a_rod_as_a_rod():
    assert isinstance(sheet(), SheetScenario)
    rod = loads_scenario((ROOT / "scenarios" / "paper_case1_ellipse.yaml").read_text(), "c.yaml")
    assert isinstance(rod, Scenario)


def test_every_surface_key_has_a_model():
    assert set(SheetEdge.one_of) == set(SURFACE_KEYS)


def grid(size, count=41):
    return np.meshgrid(np.linspace(0, size[0], count), np.linspace(0, size[1], count),
                       indexing="ij")


def stretches(points, size):
    h1, h2 = size[0] / (points.shape[0] - 1), size[1] / (points.shape[1] - 1)
    return (np.linalg.norm(np.diff(points, axis=0), axis=-1) / h1,
            np.linalg.norm(np.diff(points, axis=1), axis=-1) / h2)


def test_the_plane_is_the_rectangle_about_its_centre():
    s = sheet("plane: {center: [1, 2, 3], axes: [[0, 1, 0], [0, 0, 1]]}")
    x, y = grid(s.size)
    points = s.formations.initial.points(x, y, s.size)
    np.testing.assert_allclose(points[0, 0], [1, 1.5, 2.7])
    np.testing.assert_allclose(points[-1, -1], [1, 2.5, 3.3])
    for stretch in stretches(points, s.size):
        np.testing.assert_allclose(stretch, 1.0, atol=1e-12)


def test_the_cylinder_is_an_isometry_at_its_radius():
    s = sheet(final="cylinder: {center: [0, 0, 0], radius: 0.4, axis: [0, 1, 0]}")
    x, y = grid(s.size, 201)
    points = s.formations.final.points(x, y, s.size)
    distance = np.hypot(points[..., 0], points[..., 2])
    np.testing.assert_allclose(distance, 0.4, atol=1e-12)
    for stretch in stretches(points, s.size):
        np.testing.assert_allclose(stretch, 1.0, atol=2e-4)  # chords of an arc
    np.testing.assert_allclose(points[100, 100], [0, 0, 0.4], atol=1e-12)


def test_the_cap_keeps_distances_from_its_pole_and_lies_on_its_sphere():
    s = sheet(final="cap: {center: [0, 0, 0], radius: 0.5}")
    x, y = grid(s.size, 101)
    points = s.formations.final.points(x, y, s.size)
    np.testing.assert_allclose(np.linalg.norm(points, axis=-1), 0.5, atol=1e-12)
    pole = points[50, 50]
    np.testing.assert_allclose(pole, [0, 0, 0.5], atol=1e-12)
    # along the sheet's axes the map is an exponential map: geodesic distance = s - L/2
    geodesic = 0.5 * np.arccos(np.clip(points[-1, 50] @ pole / 0.25, -1, 1))
    assert geodesic == pytest.approx(0.5, abs=1e-9)
    s1, s2 = stretches(points, s.size)
    assert s1.max() <= 1.0 + 1e-9
    assert s2.max() <= 1.0 + 1e-9


def test_a_patch_and_a_grid_interpolate_their_points():
    corners = "[[[0, 0, 0], [0, 0.6, 0]], [[1, 0, 0], [1, 0.6, 0.3]]]"
    s = sheet(f"patch: {corners}")
    x, y = np.array([0.0, 1.0, 0.5]), np.array([0.0, 0.6, 0.3])
    points = s.formations.initial.points(x, y, s.size)
    np.testing.assert_allclose(points, [[0, 0, 0], [1, 0.6, 0.3], [0.5, 0.3, 0.075]])
    rows = ", ".join("[" + ", ".join(f"[{i}, {j * 0.3}, {i * j * 0.1}]" for j in range(3)) + "]"
                     for i in range(4))
    g = sheet(f"grid: [{rows}]")
    xs, ys = np.meshgrid(np.linspace(0, 1, 4), np.linspace(0, 0.6, 3), indexing="ij")
    at_agents = g.formations.initial.points(xs, ys, g.size)
    np.testing.assert_allclose(at_agents[2, 1], [2, 0.3, 0.2], atol=1e-12)


@pytest.mark.parametrize(("edit", "message"), [
    ("cap: {center: [0, 0, 0], radius: 0.1}", "the sheet does not fit on the cap's sphere"),
    ("grid: [[[0, 0, 0], [1, 0, 0]], [[0, 1, 0], [1, 1, 0]]]", "one point per agent"),
    ("patch: [[[0, 0, 0]], [[1, 0, 0]]]", "every row of a patch needs the same number (>= 2)"),
    ("plane: {center: [0, 0, 0], axes: [[1, 0, 0], [1, 0.1, 0]]}", "not orthogonal"),
    ("cap: {center: [0, 0, 0], radius: 1, reference: [0, 0, 2]}", "parallel to the axis"),
    ("cylinder: {center: [0, 0, 0], radius: 1, axis: [1, 0, 0], reference: [1, 0, 0]}",
     "parallel to the axis"),
    ("plane: {center: [0, 0, 0]}\n    cap: {center: [0, 0, 0], radius: 1}",
     "exactly one surface"),
])
def test_a_bad_surface_is_one_error_at_its_line(edit, message):
    with pytest.raises(ScenarioError) as caught:
        sheet(final=edit)
    rendered = [d.render() for d in caught.value.diagnostics]
    assert any(message in line and line.startswith("s.yaml:") for line in rendered), rendered


def test_a_rod_key_in_a_sheet_names_the_sheet_keys():
    with pytest.raises(ScenarioError) as caught:
        sheet("line: {start: [0, 0, 0], end: [1, 0, 0]}")
    (diagnostic,) = caught.value.diagnostics
    assert "'plane', 'cap', 'cylinder', 'patch', 'grid'" in diagnostic.render()


def test_degrees_and_cells_are_bounded():
    text = BASE.format(initial="plane: {center: [0, 0, 0]}",
                       final="plane: {center: [0, 0, 1]}")
    for line, message in (("discretization: {degree: [1, 4, 4]}", "between 2 and"),
                          ("discretization: {degree: [4, 4, 9]}", "between 2 and"),
                          ("discretization: {cells: [5, 1, 1]}", "between 1 and 4")):
        with pytest.raises(ScenarioError, match=message):
            loads_scenario(text + line + "\n", "s.yaml")


def test_a_million_agents_load_and_more_do_not():
    text = BASE.format(initial="plane: {center: [0, 0, 0]}", final="plane: {center: [0, 0, 1]}")
    assert loads_scenario(text.replace("[4, 3]", "[1000, 1000]"), "s.yaml").formation.sheet.agents \
        == (1000, 1000)
    with pytest.raises(ScenarioError, match="at most 1000000 agents"):
        loads_scenario(text.replace("[4, 3]", "[1000, 1001]"), "s.yaml")


def test_check_finds_an_edge_the_bounds_or_an_obstacle_forbid():
    fine = sheet()
    assert check_sheet(fine) == []
    squeezed = sheet(final="plane: {center: [0, 0, 1]}").model_copy(update={
        "bounds": fine.bounds.model_copy(update={"stretch": (1.2, 1.5)})})
    messages = [d.message for d in check_sheet(squeezed)]
    assert sum("own stretch is outside" in m for m in messages) == 2
    text = BASE.format(initial="plane: {center: [0, 0, 0]}",
                       final="plane: {center: [0, 0, 1]}")
    text += "obstacles:\n  - sphere: {center: [0, 0, 1.05], radius: 0.1}\ntime: {horizon: 3}\n"
    blocked = loads_scenario(text, "s.yaml")
    (diagnostic,) = check_sheet(blocked)
    assert "reaches the final surface (t = 3 s)" in diagnostic.message
    assert diagnostic.render().startswith("s.yaml:11:5: obstacles[0]:")
    free = loads_scenario(text.replace("time: {horizon: 3}\n", ""), "s.yaml")
    assert check_sheet(free) == []  # with a free horizon the final time is not known


def test_a_moving_obstacle_is_judged_where_it_is_at_t():
    text = BASE.format(initial="plane: {center: [0, 0, 0]}",
                       final="plane: {center: [0, 0, 1]}")
    text += ("obstacles:\n  - sphere: {center: [0, 0, 3.05], radius: 0.1, velocity: [0, 0, -1]}"
             "\ntime: {horizon: 2}\n")
    (diagnostic,) = check_sheet(loads_scenario(text, "s.yaml"))
    assert "final surface" in diagnostic.message


@pytest.mark.parametrize(("motion", "horizon", "key"), [
    ("velocity: [0, 0, -6e5]", 2, "velocity"),  # 1.2e6 m down at t = 2 s
    # up at 1e6 m/s against 4e5 m/s^2: back at t = 5 s, 1.25e6 m up at its peak (t = 2.5 s)
    ("velocity: [0, 0, 1e6], acceleration: [0, 0, -4e5]", 5, "acceleration"),
])
def test_a_sheets_obstacle_that_moves_beyond_the_limit_is_refused(motion, horizon, key):
    """As for a rod: every point a certificate judges stays within the coordinate limit,
    the obstacle's whole path included (at its peak, which neither end shows)."""
    text = BASE.format(initial="plane: {center: [0, 0, 0]}",
                       final="plane: {center: [0, 0, 1]}")
    text += f"obstacles:\n  - sphere: {{center: [5, 5, 5], radius: 0.1, {motion}}}\n" \
            f"time: {{horizon: {horizon}}}\n"
    with pytest.raises(ScenarioError, match="moves beyond the coordinate limit") as caught:
        loads_scenario(text, "s.yaml")
    assert f"obstacles[0].sphere.{key}" in str(caught.value)


@pytest.mark.parametrize(("acceleration", "message"), [
    ("[0, 0, .nan]", "the number is not finite or too large"),
    ("[0, .inf, 0]", "the number is not finite or too large"),
    ("[1, 2]", "wrong number of items"),
    ("down", "not a list"),
    ("{z: -1}", "not a list"),
])
def test_a_sheets_bad_acceleration_is_one_error_at_its_key(acceleration, message):
    text = BASE.format(initial="plane: {center: [0, 0, 0]}",
                       final="plane: {center: [0, 0, 1]}")
    text += (f"obstacles:\n  - sphere: {{center: [5, 5, 5], radius: 0.1, "
             f"acceleration: {acceleration}}}\n")
    with pytest.raises(ScenarioError) as caught:
        loads_scenario(text, "s.yaml")
    (line,) = str(caught.value).splitlines()
    assert line.startswith("s.yaml:")
    assert "obstacles[0].sphere.acceleration" in line
    assert message in line


def test_a_problem_too_large_is_refused_before_anything_is_built():
    text = BASE.format(initial="plane: {center: [0, 0, 0]}", final="plane: {center: [0, 0, 1]}")
    spheres = "".join(f"  - sphere: {{center: [{5 + i}, 5, 5], radius: 0.1}}\n" for i in range(40))
    text += "discretization: {degree: [8, 8, 8], cells: [4, 4, 4]}\nobstacles:\n" + spheres
    with pytest.raises(ScenarioError, match="more than the limit of 100000") as caught:
        loads_scenario(text, "s.yaml")
    assert caught.value.diagnostics[0].render().startswith("s.yaml:10:17: discretization:")


def test_a_rods_start_file_is_refused_for_a_sheet():
    text = BASE.format(initial="plane: {center: [0, 0, 0]}", final="plane: {center: [0, 0, 1]}")
    text += "solver: {initial_guess: old/solution.json}\n"
    (diagnostic,) = check_sheet(loads_scenario(text, "s.yaml"))
    assert diagnostic.path == ("solver", "initial_guess")
    assert "takes no other start" in diagnostic.message


def test_both_edges_at_rest_need_room_in_time():
    text = BASE.format(initial="plane: {center: [0, 0, 0]}",
                       final="plane: {center: [0, 0, 1]}\n    at_rest: true")
    with pytest.raises(ScenarioError, match="degree in t must be at least 3"):
        loads_scenario(text + "discretization: {degree: [4, 4, 2]}\n", "s.yaml")
    assert loads_scenario(text + "discretization: {degree: [4, 4, 3]}\n", "s.yaml")


def test_a_loaded_sheet_knows_its_file_as_a_rod_does(tmp_path):
    from rodplan.dsl import load_scenario

    path = tmp_path / "s.yaml"
    path.write_text(BASE.format(initial="plane: {center: [0, 0, 0]}",
                                final="plane: {center: [0, 0, 1]}"))
    scenario = load_scenario(path)
    assert scenario.source_file == str(path)
    assert str(scenario.position(("bounds", "speed"))).startswith(f"{path}:")


def test_the_attitudes_default_to_the_surface_frame_at_the_start_and_free_at_the_end():
    s = sheet()
    assert s.formations.initial.attitude == "surface"
    assert s.formations.final.attitude == "free"
    turned = sheet(final="plane: {center: [0, 0, 1]}\n    attitude: {euler: [0, 10deg, 90deg]}")
    np.testing.assert_allclose(turned.formations.final.attitude.euler,
                               [0, np.radians(10), np.pi / 2])
    assert not [d for d in check_sheet(turned) if d.is_error]


def test_a_misspelt_attitude_suggests_the_right_one():
    with pytest.raises(ScenarioError, match="did you mean 'surface'"):
        sheet(final="plane: {center: [0, 0, 1]}\n    attitude: surfac")
    with pytest.raises(ScenarioError, match="'free', 'surface' or"):
        sheet(final="plane: {center: [0, 0, 1]}\n    attitude: 3")


def test_a_surface_without_a_normal_has_no_frame_to_start_in():
    collapsed = ("patch: [[[0, 0, 0], [0, 0, 0]], [[1, 0, 0], [1, 0, 0]]]\n"
                 "    attitude: surface")
    errors = [d for d in check_sheet(sheet(initial=collapsed)) if d.is_error]
    assert any("no normal somewhere" in d.message for d in errors)
    free = collapsed.replace("surface", "free")
    assert not any("normal" in d.message for d in check_sheet(sheet(initial=free)))


def test_an_attitude_beyond_the_pitch_bound_is_refused_before_the_solve():
    steep = ("plane: {center: [0, 0, 0], axes: [[0.5, 0, 0.8660254], [0, 1, 0]]}\n"
             "    attitude: surface")  # s1 climbs at 60 degrees
    text = BASE.format(initial=steep, final="plane: {center: [0, 0, 1]}").replace(
        "speed: 1}", "speed: 1, pitch: 50deg}")
    errors = [d for d in check_sheet(loads_scenario(text, "s.yaml")) if d.is_error]
    assert [d.path for d in errors] == [("formations", "initial", "attitude")]
    assert "60 deg" in errors[0].found
