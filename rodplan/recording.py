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
  translucent square for a halfspace);
* ``world/formation/initial``, ``world/formation/final``: the target curves,
  black; ``world/formation/achieved_final``: the solved edge r(s, T);
* ``world/surface``: the swept surface r(s, t) as a Mesh3D coloured by the
  speed ratio norm(r_t) / v_max (red above 1) or by t / T;
* ``world/trajectories``: every agent's path, one colour per agent;
* ``world/certificate`` (when a certificate is given): where each judged
  constraint is tightest, labelled with its margin, green if it holds, red if
  not;
* ``bounds/surfaces/<speed|angular_rate|strain|bending>``: the norm over the
  unit square (s / L, t / T) as a Mesh3D whose height is norm / bound, and
  under ``.../bound`` the bound as the flat plane z = 1 (for the strain also
  nu_min / nu_max below it), under ``.../axes`` the three axes, labelled.

On the timeline ``time`` (a duration, seconds), one row per sample time:

* ``world/rod``: the centreline, :data:`ROD_SAMPLES` points;
* ``world/agents``: the agents (Points3D; labels, colours and radii static);
* ``world/agents/frames``: each agent's directors d1, d2, d3 (the columns of
  R(theta)) as red, green and blue arrows (colours static);
* ``bounds/<name>`` (Scalars): the largest ratio over s of the motion to its
  bound, ``speed`` norm(r_t) / v_max, ``angular_rate`` norm(w) / w_max,
  ``bending`` norm(h) / mu_max, ``strain_max`` norm(r_s) / nu_max, the smallest
  ``strain_min`` norm(r_s) / nu_min (when nu_min > 0), ``limit`` the constant 1;
  ``bounds/clearance/<obstacle>`` the smallest distance (m) from the rod to it.

The rates are those of the motion itself, as in :mod:`solvers.margins`:
w = J(theta) theta_t and h = J(theta) theta_s, not the auxiliary fields.  Bulk
data goes through one ``send_columns`` call per entity.
"""

from __future__ import annotations

import hashlib
import math
import os
import uuid
from pathlib import Path
from typing import Any

import numpy as np

# rerun's own log lines (coloured, e.g. "Dropping data" after an interrupted recording)
# would reach the user's terminal unescaped; rodplan reports what matters itself
os.environ.setdefault("RUST_LOG", "error")

import rerun as rr
import rerun.blueprint as rrb

from compiler import bernstein as bz
from compiler import rotations
from compiler.surfaces import FIELDS
from dsl import Scenario, geometry
from rodplan.agents import RATE, sample_times
from solvers import margins
from solvers.certificate import Certificate
from solvers.files import atomic_write_bytes
from solvers.solution import Solution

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
LABELS_SHOWN = 50
"""Agents' labels are drawn when there are at most this many agents (always recorded)."""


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
    """``bounds/<name>`` at ``times``: extremes over s of the motion's ratios to its bounds."""
    s_unit = np.linspace(0.0, 1.0, CURVE_SAMPLES)
    norms = motion_norms(solution, s_unit, times / solution.horizon)
    bounds = scenario.bounds
    series = {
        "speed": norms["speed"].max(axis=1) / bounds.speed,
        "angular_rate": norms["angular_rate"].max(axis=1) / bounds.angular_rate,
        "bending": norms["bending"].max(axis=1) / bounds.bending,
        "strain_max": norms["strain"].max(axis=1) / bounds.strain[1],
    }
    if bounds.strain[0] > 0:
        series["strain_min"] = norms["strain"].min(axis=1) / bounds.strain[0]
    series["limit"] = np.ones(len(times))
    return series


def clearance_series(solution: Solution, scenario: Scenario,
                     times: np.ndarray) -> dict[str, np.ndarray]:
    """``bounds/clearance/<obstacle>``: the smallest signed distance (m) over s at each time."""
    s_unit = np.linspace(0.0, 1.0, CURVE_SAMPLES)
    points = evaluate(solution.fields["r"], s_unit, times / solution.horizon).reshape(-1, 3)
    return {
        name: geometry.obstacle_distance(obstacle.shape, points).reshape(len(times), -1).min(axis=1)
        for name, obstacle in zip(obstacle_names(scenario), scenario.obstacles, strict=True)
    }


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
    """The archetype of one obstacle shape; a halfspace is a square of half-side ``extent``.

    The square lies in the halfspace's boundary plane, centred on the foot of
    ``centre`` (the middle of the drawn scene).
    """
    solid = rr.components.FillMode.Solid
    kind = shape.kind
    if kind == "sphere":
        return rr.Ellipsoids3D(centers=[shape.center], half_sizes=[[shape.radius] * 3],
                               colors=[OBSTACLE], fill_mode=solid)
    if kind == "ellipsoid":
        return rr.Ellipsoids3D(centers=[shape.center], half_sizes=[shape.semi_axes],
                               quaternions=[_quaternion(shape.euler)], colors=[OBSTACLE],
                               fill_mode=solid)
    if kind == "box":
        return rr.Boxes3D(centers=[shape.center], half_sizes=[np.asarray(shape.size) / 2.0],
                          quaternions=[_quaternion(shape.euler)], colors=[OBSTACLE],
                          fill_mode=solid)
    if kind == "polytope":
        return polytope_mesh(shape.vertices)
    if kind == "halfspace":
        normal, point = np.asarray(shape.normal, float), np.asarray(shape.point, float)
        foot = centre - ((centre - point) @ normal) * normal
        e1, e2 = geometry.plane_basis(normal, None)
        return rr.Mesh3D(vertex_positions=_square(foot, e1, e2, extent),
                         vertex_normals=np.tile(normal, (4, 1)),
                         triangle_indices=SQUARE_TRIANGLES, albedo_factor=HALFSPACE)
    raise TypeError(f"not an obstacle shape: {shape!r}")


# --------------------------------------------------------------------------- logging


def _log_world(rec: rr.RecordingStream, solution: Solution, scenario: Scenario,
               colour: str, norms: dict[str, np.ndarray]) -> None:
    """The static 3-D scene: obstacles, target and achieved curves, the swept surface."""
    length = solution.length
    s = np.linspace(0.0, length, CURVE_SAMPLES)
    for key in ("initial", "final"):
        points = geometry.formation_points(getattr(scenario.formations, key), s, length)
        rec.log(f"world/formation/{key}",
                rr.LineStrips3D([points], colors=[BLACK], radii=rr.Radius.ui_points(1.5)),
                static=True)
    edge = solution.sample("r", s, [solution.horizon])[:, 0]
    rec.log("world/formation/achieved_final",
            rr.LineStrips3D([edge], colors=[ACHIEVED], radii=rr.Radius.ui_points(1.5)),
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


def _log_bound_surfaces(rec: rr.RecordingStream, scenario: Scenario,
                        norms: dict[str, np.ndarray]) -> None:
    """``bounds/surfaces/<key>``: height norm / bound over (s / L, t / T); the plane z = 1."""
    unit = np.linspace(0.0, 1.0, GRID_SAMPLES)
    bounds = scenario.bounds
    limits = {"speed": bounds.speed, "angular_rate": bounds.angular_rate,
              "strain": bounds.strain[1], "bending": bounds.bending}
    s_grid, t_grid = np.meshgrid(unit, unit)  # (t, s), like the norms
    triangles = grid_triangles(GRID_SAMPLES, GRID_SAMPLES)
    for key in SURFACE_BOUNDS:
        ratio = norms[key] / limits[key]
        vertices = np.stack([s_grid, t_grid, ratio], axis=-1).reshape(-1, 3)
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
                rr.Arrows3D(vectors=np.eye(3), labels=["s / L", "t / T", f"{key} / bound"],
                            colors=[BLACK]), static=True)


def _index(times: np.ndarray) -> list[rr.TimeColumn]:
    return [rr.TimeColumn(TIMELINE, duration=times)]


def _log_rod(rec: rr.RecordingStream, solution: Solution, times: np.ndarray) -> None:
    """``world/rod``: the centreline r(., t) at :data:`ROD_SAMPLES` points, one strip a time."""
    s_unit = np.linspace(0.0, 1.0, ROD_SAMPLES)
    rod = evaluate(solution.fields["r"], s_unit, times / solution.horizon).astype(np.float32)
    rec.send_columns("world/rod", indexes=_index(times),
                     columns=rr.LineStrips3D.columns(strips=rod), strict=True)


def _log_agents(rec: rr.RecordingStream, positions: np.ndarray, times: np.ndarray) -> None:
    """``world/agents`` at ``positions`` ``(T, N, 3)``; labels, colours and radii static."""
    agents = positions.shape[1]
    shown = agents <= LABELS_SHOWN
    rec.log("world/agents",
            rr.Points3D.from_fields(labels=[str(i) for i in range(agents)],
                                    colors=hues(np.linspace(0.0, 1.0, agents)),
                                    radii=rr.Radius.ui_points(3.0 if shown else 1.5),
                                    show_labels=shown), static=True)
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
    "strain_min": "strain / nu_min (min)", "limit": "bound",
}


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


def blueprint(scenario: Scenario) -> rrb.Blueprint:
    """The default layout: the 3-D world large, the bounds' time series beside it, and a
    second tab with the four bound surfaces."""
    series: list[Any] = [rrb.TimeSeriesView(
        name="motion / bound (<= 1 holds)", origin="bounds",
        contents=["+ $origin/**", "- $origin/clearance/**", "- $origin/surfaces/**"])]
    if scenario.obstacles:
        series.append(rrb.TimeSeriesView(name="obstacle clearance (m)",
                                         origin="bounds/clearance"))
    plan = rrb.Horizontal(
        rrb.Spatial3DView(name="formation", origin="world",
                          background=rrb.components.BackgroundKind.GradientBright),
        rrb.Vertical(*series),
        column_shares=[3, 1], name="plan")
    surfaces = rrb.Grid(*(rrb.Spatial3DView(name=f"{key} / bound over (s / L, t / T)",
                                            origin=f"bounds/surfaces/{key}")
                          for key in SURFACE_BOUNDS), name="bound surfaces")
    return rrb.Blueprint(rrb.Tabs(plan, surfaces), rrb.TimePanel(timeline=TIMELINE),
                         collapse_panels=False)


def _log_certificate(rec: rr.RecordingStream, solution: Solution,
                     certificate: Certificate) -> None:
    """``world/certificate``: where each judged constraint is tightest, green if it holds."""
    entries = [entry for entry in certificate.entries
               if entry.passed is not None and entry.s is not None and entry.t is not None]
    if not entries:
        return
    points = np.array([solution.sample("r", [entry.s], [entry.t])[0, 0] for entry in entries])
    labels = [f"{entry.key} {entry.quantity}: margin {entry.margin:+.3g}" for entry in entries]
    colours = [PASSED if entry.passed else OVER for entry in entries]
    rec.log("world/certificate", rr.Points3D(points, labels=labels, colors=colours,
                                             radii=rr.Radius.ui_points(6.0)), static=True)


def log_solution(rec: rr.RecordingStream, solution: Solution, scenario: Scenario, agents: int,
                 times: np.ndarray, colour: str = "speed",
                 certificate: Certificate | None = None) -> None:
    """Log everything of :mod:`rodplan.recording`'s contract into ``rec``."""
    rec.send_recording_name(scenario.name)
    if certificate is not None:
        _log_certificate(rec, solution, certificate)
    unit = np.linspace(0.0, 1.0, GRID_SAMPLES)
    norms = motion_norms(solution, unit, unit)  # (t, s), for the surfaces
    _log_world(rec, solution, scenario, colour, norms)
    _log_bound_surfaces(rec, scenario, norms)
    _log_bounds(rec, solution, scenario, times)
    _log_motion(rec, solution, agents, times)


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
        is tightest (green if it holds, red if not).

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
    rec = rr.RecordingStream(APPLICATION_ID, recording_id=recording_id(solution, scenario))
    if not rr.is_enabled(rec):
        raise RecordingError("rerun is turned off (RERUN in the environment): unset it "
                             "to write a recording")
    # rerun's own file sink logs a failed write (a full disk) and carries on, so the
    # recording is streamed to memory and written here, where every write is checked
    stream = rec.binary_stream()
    try:
        rec.send_blueprint(blueprint(scenario), make_active=False, make_default=True)
        log_solution(rec, solution, scenario, count, samples, colour, certificate)
        data = stream.read(flush=True, flush_timeout_sec=60.0) or b""
    finally:
        rec.disconnect()
    if not data:
        raise RecordingError("rerun produced no data")
    atomic_write_bytes(path, data)
    return Path(path)
