"""Rerun recordings of a solution: the ``recording.rrd`` that ``rodplan solve`` writes.

:func:`record` draws a :class:`~solvers.solution.Solution` and its scenario into a
rerun ``.rrd`` file (application id ``rodplan``, one recording per solution,
its id derived from the scenario name and the control points, a default
blueprint embedded), written atomically: a temporary file in the target's
folder, renamed into place when complete, removed on any error or Ctrl-C.

Entity paths (a contract: the tests and the README name them)
--------------------------------------------------------------
Static:

* ``world/obstacles/<name or index>``: each obstacle as its shape (Ellipsoids3D
  for spheres and ellipsoids, Boxes3D, Mesh3D for a polytope's hull, a large
  translucent square for a halfspace), as at t = 0; an obstacle that moves has
  a Transform3D on the timeline, its translation ``velocity t + acceleration t^2 / 2``
  at every recorded time;
* ``world/formation/initial``, ``world/formation/final``: the target curves,
  black, wider (:data:`TARGET_RADIUS`) than the rod and the achieved edge,
  which lie on them at t = 0 and t = T, so that they show around those, and
  between the agents (larger, their labels hidden); ``world/formation/
  achieved_final``: the solved edge r(s, T), orange;
* ``world/surface``: the swept surface r(s, t) as a Mesh3D coloured by the
  speed ratio norm(r_t) / v_max (red above 1) or by t / T;
* ``world/trajectories``: every agent's path, one colour per agent;
* ``world/certificate`` (when a certificate is given): where each judged
  constraint is tightest, green if it holds, red if not; each point is labelled
  with its row of the table ``certificate`` and its margin, but the labels are
  hidden (they overlap where constraints are tightest at one point): hover a
  point, or turn them on in the viewer;
* ``certificate`` (when a certificate is given): the whole certificate as a
  markdown table (a TextDocument, in its own view), one row per entry, its
  margin ``bound - worst`` for a maximum, ``worst - bound`` for a minimum
  (>= 0 holds), as :attr:`solvers.certificate.Entry.margin`;
* ``bounds/surfaces/<speed|angular_rate|strain|bending>``: the norm over the
  unit square (s / L, t / T) as a Mesh3D whose height is norm / bound, and
  under ``.../bound`` the bound as the flat plane z = 1 (for the strain also
  nu_min / nu_max below it: the strain holds between the two), under
  ``.../axes`` the three axes, labelled; each view's camera frames the whole
  surface (:func:`surface_eye`), z up.

On the timeline ``time`` (a duration, seconds), one row per sample time:

* ``world/rod``: the centreline, :data:`ROD_SAMPLES` points (its radius static);
* ``world/agents``: the agents (Points3D; labels, hidden, colours and radii static);
* ``world/agents/frames``: each agent's directors d1, d2, d3 (the columns of
  R(theta)) as red, green and blue arrows (colours static);
* ``bounds/<name>`` (Scalars): the largest ratio over s of the motion to its
  bound, in one convention, at or below 1 where it holds: ``speed`` norm(r_t) /
  v_max, ``angular_rate`` norm(w) / w_max, ``bending`` norm(h) / mu_max,
  ``strain_max`` norm(r_s) / nu_max, ``strain_min`` nu_min / norm(r_s) (when
  nu_min > 0: the lower bound over the smallest strain), ``limit`` the
  constant 1; ``bounds/clearance/<obstacle>`` the smallest distance (m) from
  the rod to it (at or above 0 where it holds).  Each series' name
  (:data:`SERIES_NAMES`) says what it plots.

The rates are those of the motion itself, as in :mod:`solvers.margins`:
w = J(theta) theta_t and h = J(theta) theta_s, not the auxiliary fields.  Bulk
data goes through one ``send_columns`` call per entity.
"""

from __future__ import annotations

import hashlib
import math
import os
import uuid
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

# rerun's own log lines (coloured, e.g. "Dropping data" after an interrupted recording)
# would reach the user's terminal unescaped; rodplan reports what matters itself
os.environ.setdefault("RUST_LOG", "error")

import rerun as rr
import rerun.blueprint as rrb

from rodplan.agents import RATE, sample_times
from rodplan.compiler import bernstein as bz
from rodplan.compiler import rotations
from rodplan.compiler.surfaces import FIELDS
from rodplan.dsl import Scenario, geometry
from rodplan.solvers import margins
from rodplan.solvers.certificate import Certificate
from rodplan.solvers.files import atomic_write_bytes
from rodplan.solvers.solution import Solution

APPLICATION_ID = "rodplan"
TIMELINE = "time"
CURVE_SAMPLES = 201
"""Samples along s of the target curves, the achieved edge and the bounds' extremes over s."""
ROD_SAMPLES = 101
"""Points of the centreline ``world/rod`` at each time."""
GRID_SAMPLES = 41
"""Samples along s and along t of ``world/surface`` and ``bounds/surfaces/*``."""
COLOURINGS = ("speed", "time")
"""What colours ``world/surface``: the speed ratio norm(r_t) / v_max, or t / T."""
SURFACE_BOUNDS = ("speed", "angular_rate", "strain", "bending")

BLACK = (0, 0, 0, 255)
ACHIEVED = (255, 140, 0, 255)
OBSTACLE = (200, 70, 60, 110)
HALFSPACE = (120, 90, 60, 60)
BOUND_PLANE = (220, 30, 30, 70)
OVER = (220, 30, 30, 255)
PASSED = (30, 160, 60, 255)
DIRECTORS = np.array([[230, 40, 40, 255], [40, 180, 40, 255], [40, 80, 230, 255]], np.uint8)
_VIRIDIS = np.array([[68, 1, 84], [59, 82, 139], [33, 145, 140], [94, 201, 98], [253, 231, 37]],
                    dtype=float)
LARGE_AGENTS = 50
"""Up to this many agents are drawn :data:`AGENT_RADIUS` large, more at half of it."""
AGENT_RADIUS = 6.0
"""Radius (UI points) of the agents, when there are at most :data:`LARGE_AGENTS`."""
TARGET_RADIUS = 3.0
"""Radius (UI points) of the black target curves: wider than the achieved edge
(:data:`EDGE_RADIUS`) and the rod (:data:`ROD_RADIUS`), which lie on the final curve at
t = T and would hide it, so that it shows around them and between the agents."""
EDGE_RADIUS = 1.0
"""Radius (UI points) of the achieved final edge, drawn inside the final target curve."""
ROD_RADIUS = 1.0
"""Radius (UI points) of the centreline ``world/rod``."""
FOV_Y = math.radians(55.0)
"""The vertical field of view of rerun's 3-D views (its default), for :func:`surface_eye`."""


class RecordingError(ValueError):
    """A solution that cannot be drawn (a non-finite or non-positive length or horizon)."""


# --------------------------------------------------------------------------- identity


def as_scenario(scenario: Scenario | dict[str, Any]) -> Scenario:
    """The scenario model (a solution file stores it as its normalized dict)."""
    return scenario if isinstance(scenario, Scenario) else Scenario.model_validate(scenario)


def recording_id(solution: Solution, scenario: Scenario | dict[str, Any]) -> str:
    """A UUID from the scenario's name, L, T and every field's control points.

    The same solution gives the same id whether it comes from the solver or
    from its reloaded ``solution.json`` (JSON numbers round-trip exactly).
    """
    digest = hashlib.sha256(as_scenario(scenario).name.encode("utf-8"))
    digest.update(np.array([solution.length, solution.horizon], dtype="<f8").tobytes())
    for name in FIELDS:
        digest.update(name.encode("ascii"))
        digest.update(np.ascontiguousarray(solution.fields[name], dtype="<f8").tobytes())
    return str(uuid.UUID(bytes=digest.digest()[:16], version=4))


def check_drawable(solution: Solution) -> None:
    """Raise :class:`RecordingError` unless L and T are positive and the control points finite."""
    for name, value in (("length", solution.length), ("horizon", solution.horizon)):
        if not (math.isfinite(value) and value > 0):
            raise RecordingError(f"cannot draw the solution: its {name} is {value}")
    for name in FIELDS:
        if not np.all(np.isfinite(solution.fields[name])):
            raise RecordingError(f"cannot draw the solution: fields.{name} is not finite")


def obstacle_names(scenario: Scenario) -> list[str]:
    """Path parts of the obstacles: the name (escaped) if given and unique, else its index."""
    names = [obstacle.name for obstacle in scenario.obstacles]
    return [rr.escape_entity_path_part(name) if name and names.count(name) == 1 else str(index)
            for index, name in enumerate(names)]


# --------------------------------------------------------------------------- sampling


def evaluate(coefficients: np.ndarray, s_unit: np.ndarray, t_unit: np.ndarray) -> np.ndarray:
    """A surface at ``t_unit x s_unit`` (both in [0, 1]), time-major: ``(len(t), len(s), ...)``."""
    return bz.evaluate_surface(np.swapaxes(coefficients, 0, 1), t_unit, s_unit)


def motion_norms(solution: Solution, s_unit: np.ndarray,
                 t_unit: np.ndarray) -> dict[str, np.ndarray]:
    """:func:`solvers.margins.motion_norms` time-major, as drawn: each ``(len(t), len(s))``."""
    return {key: values.T for key, values in margins.motion_norms(solution, s_unit, t_unit).items()}


def directors(theta: np.ndarray, length: float) -> np.ndarray:
    """Arrows d1, d2, d3 of R(theta) scaled to ``length``: ``(..., 3, 3)`` float32.

    ``out[..., k, :]`` is the k-th column of R, the director d_(k+1), in the world frame.
    """
    theta = np.asarray(theta, dtype=float)
    entries = rotations.rotation_entries(theta[..., 0], theta[..., 1], theta[..., 2])
    out = np.empty((*theta.shape[:-1], 3, 3), dtype=np.float32)
    for row in range(3):
        for column in range(3):
            out[..., column, row] = entries[row][column] * length
    return out


def bound_series(solution: Solution, scenario: Scenario,
                 times: np.ndarray) -> dict[str, np.ndarray]:
    """``bounds/<name>`` at ``times``: the largest ratios over s of the motion to its bounds.

    Every one holds at or below 1: ``strain_min`` is nu_min / norm(r_s) (its
    largest over s is nu_min over the smallest strain).
    """
    s_unit = np.linspace(0.0, 1.0, CURVE_SAMPLES)
    norms = motion_norms(solution, s_unit, times / solution.horizon)
    bounds = scenario.bounds
    series = {
        "speed": norms["speed"].max(axis=1) / bounds.speed,
        "angular_rate": norms["angular_rate"].max(axis=1) / bounds.angular_rate,
        "bending": norms["bending"].max(axis=1) / bounds.bending,
        "strain_max": norms["strain"].max(axis=1) / bounds.strain[1],
        "pitch": norms["pitch"].max(axis=1) / bounds.pitch,
    }
    if bounds.strain[0] > 0:  # inverted, so that it too holds at or below 1
        series["strain_min"] = bounds.strain[0] / norms["strain"].min(axis=1)
    if bounds.acceleration is not None:
        series["acceleration"] = norms["acceleration"].max(axis=1) / bounds.acceleration
    series["limit"] = np.ones(len(times))
    return series


def clearance_series(solution: Solution, scenario: Scenario,
                     times: np.ndarray) -> dict[str, np.ndarray]:
    """``bounds/clearance/<obstacle>``: the smallest signed distance (m) over s at each time."""
    s_unit = np.linspace(0.0, 1.0, CURVE_SAMPLES)
    points = evaluate(solution.fields["r"], s_unit, times / solution.horizon)  # (T, S, 3)
    out = {}
    for name, obstacle in zip(obstacle_names(scenario), scenario.obstacles, strict=True):
        seen = geometry.relative_points(obstacle.shape, points, times[:, None])  # it may move
        out[name] = geometry.obstacle_distance(obstacle.shape, seen.reshape(-1, 3)).reshape(
            len(times), -1).min(axis=1)
    return out


# --------------------------------------------------------------------------- colours, meshes


def colour_map(values: np.ndarray) -> np.ndarray:
    """RGBA ``uint8`` of values in [0, 1] (viridis, interpolated); above 1 red, NaN grey."""
    values = np.asarray(values, dtype=float)
    anchors = np.linspace(0.0, 1.0, len(_VIRIDIS))
    clipped = np.clip(np.nan_to_num(values, nan=0.0), 0.0, 1.0)
    rgb = np.stack([np.interp(clipped, anchors, _VIRIDIS[:, k]) for k in range(3)], axis=-1)
    rgb[values > 1.0] = OVER[:3]
    rgb[np.isnan(values)] = (128, 128, 128)
    alpha = np.full((*values.shape, 1), 255.0)
    return np.concatenate([rgb, alpha], axis=-1).round().astype(np.uint8)


def hues(fractions: np.ndarray) -> np.ndarray:
    """One distinct RGBA ``uint8`` colour per fraction in [0, 1].

    HSV with hue 0.8 x fraction (red to violet), saturation 0.75, value 0.9.
    """
    hue = 0.8 * np.asarray(fractions, dtype=float)[:, None]
    k = (np.array([5.0, 3.0, 1.0]) + hue * 6.0) % 6.0
    rgb = 0.9 - 0.9 * 0.75 * np.clip(np.minimum(k, 4.0 - k), 0.0, 1.0)
    alpha = np.ones((len(rgb), 1))
    return (255 * np.hstack([rgb, alpha])).round().astype(np.uint8)


def grid_triangles(rows: int, columns: int) -> np.ndarray:
    """Triangles of a ``rows x columns`` vertex grid (row-major), two per cell: ``(K, 3)``."""
    index = np.arange(rows * columns, dtype=np.uint32).reshape(rows, columns)
    a, b = index[:-1, :-1].ravel(), index[:-1, 1:].ravel()
    c, d = index[1:, :-1].ravel(), index[1:, 1:].ravel()
    return np.concatenate([np.stack([a, c, b], 1), np.stack([b, c, d], 1)])


def _square(centre: np.ndarray, e1: np.ndarray, e2: np.ndarray, half: float) -> np.ndarray:
    corners = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]], dtype=float) * half
    return centre + corners[:, :1] * e1 + corners[:, 1:] * e2


SQUARE_TRIANGLES = np.array([[0, 1, 2], [0, 2, 3]], dtype=np.uint32)


def polytope_mesh(vertices: Any) -> rr.Mesh3D:
    """The convex hull of ``vertices`` as a Mesh3D, one fan of triangles per facet."""
    normals, _, polygons = geometry.polytope_facets(vertices)
    sizes = [len(polygon) for polygon in polygons]
    starts = np.cumsum([0, *sizes[:-1]])
    triangles = np.concatenate([
        np.stack([np.full(size - 2, start), start + np.arange(1, size - 1),
                  start + np.arange(2, size)], axis=1)
        for start, size in zip(starts, sizes, strict=True)
    ])
    return rr.Mesh3D(vertex_positions=np.concatenate(polygons),
                     vertex_normals=np.repeat(normals, sizes, axis=0),
                     triangle_indices=triangles.astype(np.uint32), albedo_factor=OBSTACLE)


def _quaternion(euler: Any) -> rr.Quaternion:
    return rr.Quaternion(xyzw=rotations.quaternion_from_euler(euler))


def obstacle_archetype(shape: Any, centre: np.ndarray, extent: float) -> Any:
    """The archetype of one obstacle shape (:data:`ARCHETYPES`); a halfspace is a square of
    half-side ``extent`` in its boundary plane, centred on the foot of ``centre`` (the
    middle of the drawn scene)."""
    draw = ARCHETYPES.get(getattr(shape, "kind", None))
    if draw is None:
        raise TypeError(f"not an obstacle shape: {shape!r}")
    return draw(shape, centre, extent)


def _sphere(shape: Any, centre: np.ndarray, extent: float) -> Any:
    return rr.Ellipsoids3D(centers=[shape.center], half_sizes=[[shape.radius] * 3],
                           colors=[OBSTACLE], fill_mode=rr.components.FillMode.Solid)


def _ellipsoid(shape: Any, centre: np.ndarray, extent: float) -> Any:
    return rr.Ellipsoids3D(centers=[shape.center], half_sizes=[shape.semi_axes],
                           quaternions=[_quaternion(shape.euler)], colors=[OBSTACLE],
                           fill_mode=rr.components.FillMode.Solid)


def _box(shape: Any, centre: np.ndarray, extent: float) -> Any:
    return rr.Boxes3D(centers=[shape.center], half_sizes=[np.asarray(shape.size) / 2.0],
                      quaternions=[_quaternion(shape.euler)], colors=[OBSTACLE],
                      fill_mode=rr.components.FillMode.Solid)


def _halfspace(shape: Any, centre: np.ndarray, extent: float) -> Any:
    normal, point = np.asarray(shape.normal, float), np.asarray(shape.point, float)
    foot = centre - ((centre - point) @ normal) * normal
    e1, e2 = geometry.plane_basis(normal, None)
    return rr.Mesh3D(vertex_positions=_square(foot, e1, e2, extent),
                     vertex_normals=np.tile(normal, (4, 1)),
                     triangle_indices=SQUARE_TRIANGLES, albedo_factor=HALFSPACE)


ARCHETYPES: dict[str, Any] = {
    "sphere": _sphere,
    "ellipsoid": _ellipsoid,
    "box": _box,
    "polytope": lambda shape, centre, extent: polytope_mesh(shape.vertices),
    "halfspace": _halfspace,
}
"""How each obstacle shape is drawn, by its key (``tests/test_coverage.py`` checks that
every shape of the language is listed)."""


# --------------------------------------------------------------------------- logging


def _log_world(rec: rr.RecordingStream, solution: Solution, scenario: Scenario,
               colour: str, norms: dict[str, np.ndarray]) -> None:
    """The static 3-D scene: obstacles, target and achieved curves, the swept surface."""
    length = solution.length
    s = np.linspace(0.0, length, CURVE_SAMPLES)
    for key in ("initial", "final"):
        points = geometry.formation_points(getattr(scenario.formations, key), s, length)
        rec.log(f"world/formation/{key}",
                rr.LineStrips3D([points], colors=[BLACK],
                                radii=rr.Radius.ui_points(TARGET_RADIUS)),
                static=True)
    edge = solution.sample("r", s, [solution.horizon])[:, 0]
    rec.log("world/formation/achieved_final",
            rr.LineStrips3D([edge], colors=[ACHIEVED], radii=rr.Radius.ui_points(EDGE_RADIUS)),
            static=True)

    unit = np.linspace(0.0, 1.0, GRID_SAMPLES)
    surface = evaluate(solution.fields["r"], unit, unit)  # (t, s, 3)
    if colour == "speed":
        values = norms["speed"] / scenario.bounds.speed
    else:
        values = np.broadcast_to(unit[:, None], surface.shape[:2])
    rec.log("world/surface",
            rr.Mesh3D(vertex_positions=surface.reshape(-1, 3),
                      triangle_indices=grid_triangles(GRID_SAMPLES, GRID_SAMPLES),
                      vertex_colors=colour_map(values.reshape(-1))),
            static=True)

    low, high = surface.reshape(-1, 3).min(axis=0), surface.reshape(-1, 3).max(axis=0)
    centre, extent = (low + high) / 2.0, max(float(np.max(high - low)), length)
    for name, obstacle in zip(obstacle_names(scenario), scenario.obstacles, strict=True):
        rec.log(f"world/obstacles/{name}", obstacle_archetype(obstacle.shape, centre, extent),
                static=True)


def _log_moving_obstacles(rec: rr.RecordingStream, scenario: Scenario,
                          times: np.ndarray) -> None:
    """Each obstacle that moves, translated by ``velocity t + acceleration t^2 / 2`` on the
    timeline (its shape, as at t = 0, is static)."""
    for name, obstacle in zip(obstacle_names(scenario), scenario.obstacles, strict=True):
        log_translation(rec, f"world/obstacles/{name}", obstacle.shape, times)


def log_translation(rec: rr.RecordingStream, entity: str, shape: Any,
                    times: np.ndarray) -> None:
    """``entity``'s Transform3D: the translation ``velocity t + acceleration t^2 / 2`` of an
    obstacle that moves at each of ``times`` (nothing for one at rest)."""
    if not geometry.is_moving(shape):
        return
    moved = geometry.obstacle_offset(shape, times)
    rec.send_columns(entity, indexes=_index(times),
                     columns=rr.Transform3D.columns(translation=moved), strict=True)


SURFACE_NAMES = {"speed": "speed / v_max", "angular_rate": "angular rate / w_max",
                 "strain": "strain / nu_max", "bending": "bending / mu_max"}
"""What each bound surface's height is (its z axis' label)."""


def surface_ratios(scenario: Scenario, norms: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The heights of ``bounds/surfaces/<key>``: each norm over its (upper) bound."""
    bounds = scenario.bounds
    limits = {"speed": bounds.speed, "angular_rate": bounds.angular_rate,
              "strain": bounds.strain[1], "bending": bounds.bending}
    return {key: norms[key] / limits[key] for key in SURFACE_BOUNDS}


def surface_eye(top: float) -> rrb.EyeControls3D:
    """A camera that frames a bound surface whole: the box [0, 1] x [0, 1] x [0, top].

    It looks at the box's centre from the side of small t and large s, above it,
    z up, from far enough that the box's bounding sphere fits the vertical field
    of view (:data:`FOV_Y`) with a tenth to spare.
    """
    top = max(float(top), 1.0) if math.isfinite(top) else 1.0
    centre = np.array([0.5, 0.5, top / 2.0])
    radius = 0.5 * math.sqrt(2.0 + top * top)
    direction = np.array([0.8, -1.4, 0.9])
    direction /= np.linalg.norm(direction)
    distance = 1.1 * radius / math.sin(FOV_Y / 2.0)
    return rrb.EyeControls3D(kind=rrb.Eye3DKind.Orbital, position=centre + distance * direction,
                             look_target=centre, eye_up=[0.0, 0.0, 1.0])


def _log_bound_surfaces(rec: rr.RecordingStream, scenario: Scenario,
                        norms: dict[str, np.ndarray]) -> None:
    """``bounds/surfaces/<key>``: height norm / bound over (s / L, t / T); the plane z = 1."""
    unit = np.linspace(0.0, 1.0, GRID_SAMPLES)
    bounds = scenario.bounds
    s_grid, t_grid = np.meshgrid(unit, unit)  # (t, s), like the norms
    triangles = grid_triangles(GRID_SAMPLES, GRID_SAMPLES)
    for key, ratio in surface_ratios(scenario, norms).items():
        vertices = np.stack([s_grid, t_grid, ratio], axis=-1).reshape(-1, 3)
        rec.log(f"bounds/surfaces/{key}", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        rec.log(f"bounds/surfaces/{key}",
                rr.Mesh3D(vertex_positions=vertices, triangle_indices=triangles,
                          vertex_colors=colour_map(ratio.reshape(-1))), static=True)
        heights = [1.0]
        if key == "strain" and bounds.strain[0] > 0:
            heights.append(bounds.strain[0] / bounds.strain[1])
        x, y = np.eye(3)[0], np.eye(3)[1]
        planes = [_square(np.array([0.5, 0.5, h]), x, y, 0.5) for h in heights]
        rec.log(f"bounds/surfaces/{key}/bound",
                rr.Mesh3D(vertex_positions=np.concatenate(planes),
                          triangle_indices=np.concatenate(
                              [SQUARE_TRIANGLES + 4 * k for k in range(len(planes))]),
                          albedo_factor=BOUND_PLANE), static=True)
        rec.log(f"bounds/surfaces/{key}/axes",
                rr.Arrows3D(vectors=np.eye(3), labels=["s / L", "t / T", SURFACE_NAMES[key]],
                            colors=[BLACK]), static=True)


def _index(times: np.ndarray) -> list[rr.TimeColumn]:
    return [rr.TimeColumn(TIMELINE, duration=times)]


def _log_rod(rec: rr.RecordingStream, solution: Solution, times: np.ndarray) -> None:
    """``world/rod``: the centreline r(., t) at :data:`ROD_SAMPLES` points, one strip a time."""
    s_unit = np.linspace(0.0, 1.0, ROD_SAMPLES)
    rod = evaluate(solution.fields["r"], s_unit, times / solution.horizon).astype(np.float32)
    rec.log("world/rod", rr.LineStrips3D.from_fields(radii=rr.Radius.ui_points(ROD_RADIUS)),
            static=True)
    rec.send_columns("world/rod", indexes=_index(times),
                     columns=rr.LineStrips3D.columns(strips=rod), strict=True)


def _log_agents(rec: rr.RecordingStream, positions: np.ndarray, times: np.ndarray) -> None:
    """``world/agents`` at ``positions`` ``(T, N, 3)``; labels, colours and radii static.

    The labels (each agent's index) are recorded but hidden: drawn, they would cover
    the target curve the agents sit on at t = 0 and t = T (hover an agent to see it).
    """
    agents = positions.shape[1]
    large = agents <= LARGE_AGENTS
    rec.log("world/agents",
            rr.Points3D.from_fields(labels=[str(i) for i in range(agents)],
                                    colors=hues(np.linspace(0.0, 1.0, agents)),
                                    radii=rr.Radius.ui_points(AGENT_RADIUS if large
                                                              else AGENT_RADIUS / 2),
                                    show_labels=False), static=True)
    rec.send_columns("world/agents", indexes=_index(times),
                     columns=rr.Points3D.columns(positions=positions.reshape(-1, 3))
                     .partition(np.full(len(times), agents)), strict=True)


def _log_frames(rec: rr.RecordingStream, solution: Solution, positions: np.ndarray,
                times: np.ndarray) -> None:
    """``world/agents/frames``: d1, d2, d3 of each agent as arrows from its position.

    The arrows are ``min(0.1, 0.8 / (N - 1)) L`` long: at most 80 % of the
    agents' spacing along the reference rod.
    """
    agents = positions.shape[1]
    theta = evaluate(solution.fields["theta"], np.linspace(0.0, 1.0, agents),
                     times / solution.horizon)
    arrows = directors(theta, min(0.1, 0.8 / (agents - 1)) * solution.length)  # (T, N, 3, 3)
    del theta
    rec.log("world/agents/frames",
            rr.Arrows3D.from_fields(colors=np.tile(DIRECTORS, (agents, 1)),
                                    radii=rr.Radius.ui_points(1.0)), static=True)
    rec.send_columns("world/agents/frames", indexes=_index(times),
                     columns=rr.Arrows3D.columns(
                         vectors=arrows.reshape(-1, 3),
                         origins=np.repeat(positions, 3, axis=1).reshape(-1, 3))
                     .partition(np.full(len(times), 3 * agents)), strict=True)


def _log_motion(rec: rr.RecordingStream, solution: Solution, agents: int,
                times: np.ndarray) -> None:
    """Rod, agents and their frames on the timeline; every agent's trajectory, static."""
    s_unit = np.linspace(0.0, 1.0, agents)
    positions = evaluate(solution.fields["r"], s_unit, times / solution.horizon)
    positions = positions.astype(np.float32)  # (T, N, 3)
    _log_rod(rec, solution, times)
    _log_agents(rec, positions, times)
    _log_frames(rec, solution, positions, times)
    rec.log("world/trajectories",
            rr.LineStrips3D(np.ascontiguousarray(positions.transpose(1, 0, 2)),
                            colors=hues(s_unit), radii=rr.Radius.ui_points(1.0)), static=True)


SERIES_NAMES = {
    "speed": "speed / v_max", "angular_rate": "angular rate / w_max",
    "bending": "bending / mu_max", "strain_max": "strain / nu_max",
    "strain_min": "nu_min / strain", "pitch": "abs(pitch) / pitch_max",
    "acceleration": "acceleration / a_max", "limit": "bound",
}
"""The name of each ``bounds/<name>`` series: what it plots (each holds at or below 1)."""
BOUNDS_TITLE = "largest motion / bound over s (<= 1 holds)"
CLEARANCE_TITLE = "obstacle clearance (m, >= 0 holds)"
CERTIFICATE_TITLE = "certificate (margin >= 0 holds)"


def _log_bounds(rec: rr.RecordingStream, solution: Solution, scenario: Scenario,
                times: np.ndarray) -> None:
    """``bounds/<name>`` and ``bounds/clearance/<obstacle>`` Scalars on the timeline."""
    index = _index(times)
    series = {**bound_series(solution, scenario, times),
              **{f"clearance/{name}": values
                 for name, values in clearance_series(solution, scenario, times).items()}}
    for key, values in series.items():
        label = SERIES_NAMES.get(key, key.removeprefix("clearance/") + " clearance (m)")
        style = {"colors": [BLACK]} if key == "limit" else {}
        rec.log(f"bounds/{key}", rr.SeriesLines(names=[label], **style), static=True)
        rec.send_columns(f"bounds/{key}", indexes=index,
                         columns=rr.Scalars.columns(scalars=values), strict=True)


def surface_title(key: str, scenario: Scenario) -> str:
    """The name of the view of ``bounds/surfaces/<key>``."""
    below = (" (nu_min / nu_max: the lower plane)"
             if key == "strain" and scenario.bounds.strain[0] > 0 else "")
    return f"{SURFACE_NAMES[key]} over (s / L, t / T){below}"


def blueprint(scenario: Scenario, *, certificate: bool = False,
              tops: Mapping[str, float] | None = None) -> rrb.Blueprint:
    """The default layout: the 3-D world large, the bounds' time series beside it, and a
    second tab with the four bound surfaces.

    ``certificate``: the table ``certificate`` goes under the 3-D world and the series.
    ``tops``: the highest point of each bound surface (default 1), which its
    view's camera frames (:func:`surface_eye`).
    """
    series: list[Any] = [rrb.TimeSeriesView(
        name=BOUNDS_TITLE, origin="bounds",
        contents=["+ $origin/**", "- $origin/clearance/**", "- $origin/surfaces/**"])]
    if scenario.obstacles:
        series.append(rrb.TimeSeriesView(name=CLEARANCE_TITLE, origin="bounds/clearance"))
    plan: Any = rrb.Horizontal(
        rrb.Spatial3DView(name="formation", origin="world",
                          background=rrb.components.BackgroundKind.GradientBright),
        rrb.Vertical(*series), column_shares=[3, 1], name=None if certificate else "plan")
    if certificate:
        plan = rrb.Vertical(plan, rrb.TextDocumentView(name=CERTIFICATE_TITLE,
                                                       origin="certificate"),
                            row_shares=[3, 1], name="plan")
    tops = tops or {}
    surfaces = rrb.Grid(*(rrb.Spatial3DView(name=surface_title(key, scenario),
                                            origin=f"bounds/surfaces/{key}",
                                            eye_controls=surface_eye(tops.get(key, 1.0)))
                          for key in SURFACE_BOUNDS), name="bound surfaces")
    return rrb.Blueprint(rrb.Tabs(plan, surfaces), rrb.TimePanel(timeline=TIMELINE),
                         collapse_panels=False)


def _cell(text: str) -> str:
    return text.replace("|", "\\|")


def certificate_table(certificate: Certificate) -> str:
    """The certificate as markdown: a line saying whether it holds, then one table row per
    entry, numbered as the labels of ``world/certificate``.

    Each row: whether it holds (``reported`` for what is not judged), the
    constraint's key, the quantity (``max`` or ``min``), the margin (``bound -
    worst`` for a maximum, ``worst - bound`` for a minimum: >= 0 holds), the
    certified worst value (``upper`` for a maximum, ``lower`` for a minimum), the
    bound, and where it is tightest (s in m, t in s).
    """
    failures = len(certificate.failures)
    verdict = "holds" if not failures else (
        f"fails ({failures} {'entry does' if failures == 1 else 'entries do'} not hold)")
    lines = [
        f"**The certificate {verdict}** (tolerance {certificate.tol:g}, "
        f"{certificate.agents} agents).  Margin: bound - worst for a maximum, "
        "worst - bound for a minimum; **>= 0 holds**.",
        "",
        "| # | holds | constraint | quantity | margin | worst | bound | at (s, t) |",
        "|---:|---|---|---|---:|---:|---:|---|",
    ]
    for number, entry in enumerate(certificate.entries, start=1):
        bound = "–" if entry.bound is None else f"{entry.bound:.6g}"
        margin = "–" if entry.margin is None else f"{entry.margin:+.3g}"
        where = ("–" if entry.s is None or entry.t is None
                 else f"{entry.s:.4g}, {entry.t:.4g}")
        verdict = {True: "yes", False: "**NO**", None: "reported"}[entry.passed]
        cells = [str(number), verdict, entry.key, f"{entry.kind} {entry.quantity}", margin,
                 f"{entry.worst:.6g}", bound, where]
        lines.append("| " + " | ".join(_cell(cell) for cell in cells) + " |")
    return "\n".join(lines) + "\n"


def _log_certificate(rec: rr.RecordingStream, solution: Solution,
                     certificate: Certificate) -> None:
    """``certificate``: the table; ``world/certificate``: where each judged constraint is
    tightest, green if it holds, its labels (row number, key, margin) hidden."""
    rec.log("certificate", rr.TextDocument(certificate_table(certificate),
                                           media_type=rr.MediaType.MARKDOWN), static=True)
    marked = [(number, entry) for number, entry in enumerate(certificate.entries, start=1)
              if entry.passed is not None and entry.s is not None and entry.t is not None]
    if not marked:
        return
    points = np.array([solution.sample("r", [entry.s], [entry.t])[0, 0] for _, entry in marked])
    labels = [f"{number}. {entry.key} {entry.kind} {entry.quantity}: margin {entry.margin:+.3g}"
              for number, entry in marked]
    colours = [PASSED if entry.passed else OVER for _, entry in marked]
    rec.log("world/certificate", rr.Points3D(points, labels=labels, colors=colours,
                                             radii=rr.Radius.ui_points(6.0),
                                             show_labels=False), static=True)


def grid_norms(solution: Solution) -> dict[str, np.ndarray]:
    """:func:`motion_norms` on the :data:`GRID_SAMPLES` x :data:`GRID_SAMPLES` grid, (t, s)."""
    unit = np.linspace(0.0, 1.0, GRID_SAMPLES)
    return motion_norms(solution, unit, unit)


def log_solution(rec: rr.RecordingStream, solution: Solution, scenario: Scenario, agents: int,
                 times: np.ndarray, colour: str = "speed",
                 certificate: Certificate | None = None,
                 norms: dict[str, np.ndarray] | None = None) -> None:
    """Log everything of :mod:`rodplan.recording`'s contract into ``rec`` (``norms``: those
    of :func:`grid_norms`, computed if not given)."""
    rec.send_recording_name(scenario.name)
    if certificate is not None:
        _log_certificate(rec, solution, certificate)
    if norms is None:
        norms = grid_norms(solution)  # (t, s), for the surfaces
    _log_world(rec, solution, scenario, colour, norms)
    _log_bound_surfaces(rec, scenario, norms)
    _log_bounds(rec, solution, scenario, times)
    _log_motion(rec, solution, agents, times)
    _log_moving_obstacles(rec, scenario, times)


# --------------------------------------------------------------------------- files


def record(
    solution: Solution,
    scenario: Scenario | dict[str, Any],
    path: str | os.PathLike[str],
    *,
    agents: int | None = None,
    rate: float = RATE,
    times: Any = None,
    colour: str = "speed",
    certificate: Certificate | None = None,
) -> Path:
    """Write the recording of ``solution`` to ``path`` (an ``.rrd``) atomically; returns the path.

    Parameters
    ----------
    solution, scenario
        The plan and the scenario it solves (a :class:`~dsl.Scenario` or the
        normalized dict stored in its solution file).
    agents
        Agents drawn (default ``formation.agents`` of the scenario), at least 2.
    rate, times
        The sample times: ``times`` (seconds) if given, else every ``1 / rate``
        seconds over [0, T], the last one exactly T (as ``agents.csv``).
    colour
        ``"speed"`` or ``"time"``: what colours ``world/surface``.
    certificate
        When given, ``world/certificate`` marks where each judged constraint
        is tightest (green if it holds, red if not), and ``certificate`` holds
        it as a table, in a view of its own under the 3-D world.

    Raises
    ------
    RecordingError
        When the solution has no finite, positive L and T or finite control points.
    """
    scenario = as_scenario(scenario)
    check_drawable(solution)
    if colour not in COLOURINGS:
        raise ValueError(f"colour must be one of {', '.join(COLOURINGS)}, got {colour!r}")
    count = scenario.formation.agents if agents is None else int(agents)
    if count < 2:
        raise ValueError(f"at least 2 agents, got {count}")
    samples = (sample_times(solution.horizon, rate) if times is None
               else np.atleast_1d(np.asarray(times, dtype=float)))

    def log(rec: rr.RecordingStream) -> None:
        norms = grid_norms(solution)
        tops = {key: float(np.max(ratio, where=np.isfinite(ratio), initial=1.0))
                for key, ratio in surface_ratios(scenario, norms).items()}
        # active, not only the default: a viewer that already shows a layout for the app
        # (the web viewer has made one from heuristics by the time the file's blueprint
        # arrives) keeps that one otherwise, and never shows this one's tabs
        rec.send_blueprint(blueprint(scenario, certificate=certificate is not None, tops=tops),
                           make_active=True, make_default=True)
        log_solution(rec, solution, scenario, count, samples, colour, certificate, norms)

    return write_recording(path, recording_id(solution, scenario), log)


def write_recording(path: str | os.PathLike[str], identifier: str,
                    log: Callable[[rr.RecordingStream], None]) -> Path:
    """Run ``log`` on a new recording and write what it logged to ``path`` atomically.

    rerun's own file sink logs a failed write (a full disk) and carries on, so the
    recording is streamed to memory and written here, where every write is checked.
    Raises :class:`RecordingError` when rerun is turned off or produced nothing.
    """
    rec = rr.RecordingStream(APPLICATION_ID, recording_id=identifier)
    if not rr.is_enabled(rec):
        raise RecordingError("rerun is turned off (RERUN in the environment): unset it "
                             "to write a recording")
    stream = rec.binary_stream()
    try:
        log(rec)
        data = stream.read(flush=True, flush_timeout_sec=60.0) or b""
    finally:
        rec.disconnect()
    if not data:
        raise RecordingError("rerun produced no data")
    atomic_write_bytes(path, data)
    return Path(path)
