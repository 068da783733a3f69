"""Numpy geometry of the scenario language: curves, attitudes, obstacles.

The checks use it, and the compiler reuses it (sampling target formations for
their least-squares projection, initial guesses, reported formation errors).

Conventions
-----------
* Points and vectors are arrays whose last axis has length 3; ``s`` is an
  array of shape ``(N,)`` with values in ``[0, length]`` (``length`` = s_f).
* A curve model (``Line``, ``Arc``, ``Ellipse``, ``Helix``, ``Bezier``,
  ``Points`` of :mod:`dsl.models`) is dispatched on its ``kind``; the curve's
  own parameter ``u`` runs over :func:`parameter_range`.  Under
  ``"uniform"`` parameterization u is linear in s; under ``"arc_length"`` the
  arc length from the start is ``s * curve_length / length``.
* Euler angles are ``[roll, pitch, yaw]``, Z-Y-X: R = Rz(yaw) Ry(pitch) Rx(roll);
  the columns of R are the directors d1, d2, d3.
* Obstacle distances are Euclidean and signed: positive outside, zero on the
  boundary, negative inside (minus the distance to the boundary).
"""

from __future__ import annotations

import functools
import math
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

Parameterization = Literal["arc_length", "uniform"]
FloatArray = NDArray[np.float64]

_GAUSS_NODES, _GAUSS_WEIGHTS = np.polynomial.legendre.leggauss(8)
_TABLE_INTERVALS = 512
_NEWTON_TOLERANCE = 1e-14
"""Arc-length error, relative to the curve's length, at which :func:`curve_parameter`'s
Newton steps stop (they stop after six in any case)."""
_CONSTANT_SPEED = frozenset({"line", "arc", "helix"})


# --------------------------------------------------------------------------- frames


class UndefinedAttitude(ValueError):
    """A formation's ``attitude: tangent`` with ``up`` parallel to the curve's tangent."""


def plane_basis(normal: ArrayLike, reference: ArrayLike | None) -> tuple[FloatArray, FloatArray]:
    """In-plane unit vectors (e1, e2) for a plane with this normal.

    ``e1`` is ``reference`` projected onto the plane and normalized (default:
    the world x axis, or y when the normal's x component exceeds 0.9 in
    magnitude); ``e2 = normal x e1``.
    """
    n = np.asarray(normal, dtype=float)
    n = n / np.linalg.norm(n)
    ref = default_reference(n) if reference is None else np.asarray(reference, dtype=float)
    e1 = ref - np.dot(ref, n) * n
    size = np.linalg.norm(e1)
    if size < 1e-9:
        raise ValueError("the reference direction is parallel to the normal")
    e1 = e1 / size
    return e1, np.cross(n, e1)


def default_reference(normal: ArrayLike) -> FloatArray:
    """The world x axis, or the world y axis when ``abs(normal[0]) > 0.9``."""
    n = np.asarray(normal, dtype=float)
    return np.array([0.0, 1.0, 0.0]) if abs(n[0]) > 0.9 else np.array([1.0, 0.0, 0.0])


def euler_to_matrix(euler: ArrayLike) -> FloatArray:
    """R = Rz(yaw) Ry(pitch) Rx(roll) for ``euler = [roll, pitch, yaw]`` (shape (..., 3))."""
    angles = np.asarray(euler, dtype=float)
    roll, pitch, yaw = angles[..., 0], angles[..., 1], angles[..., 2]
    cr, sr = np.cos(roll), np.sin(roll)
    cp, sp = np.cos(pitch), np.sin(pitch)
    cy, sy = np.cos(yaw), np.sin(yaw)
    rows = [
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ]
    return np.stack([np.stack(row, axis=-1) for row in rows], axis=-2)


def matrix_to_euler(matrix: ArrayLike) -> FloatArray:
    """Z-Y-X Euler angles ``[roll, pitch, yaw]`` of rotation matrices (..., 3, 3)."""
    r = np.asarray(matrix, dtype=float)
    pitch = -np.arcsin(np.clip(r[..., 2, 0], -1.0, 1.0))
    roll = np.arctan2(r[..., 2, 1], r[..., 2, 2])
    yaw = np.arctan2(r[..., 1, 0], r[..., 0, 0])
    return np.stack([roll, pitch, yaw], axis=-1)


def tangent_frames(tangents: ArrayLike, up: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """Director frames of ``attitude: tangent``.

    d3 = tangent, d2 = the part of ``up`` orthogonal to d3 (normalized),
    d1 = d2 x d3.

    Returns
    -------
    frames
        (N, 3, 3) rotation matrices, columns d1, d2, d3.
    clearance
        (N,) norm of the part of ``up`` orthogonal to the tangent (for a unit
        ``up``); near zero where ``up`` is parallel to the tangent and the frame
        is undefined.
    """
    d3 = np.asarray(tangents, dtype=float)
    u = np.asarray(up, dtype=float)
    u = u / np.linalg.norm(u)
    d2 = u[None, :] - np.sum(d3 * u[None, :], axis=1, keepdims=True) * d3
    clearance = np.linalg.norm(d2, axis=1)
    d2 = d2 / np.maximum(clearance, 1e-300)[:, None]
    d1 = np.cross(d2, d3)
    return np.stack([d1, d2, d3], axis=-1), clearance


def frame_rates(frames: FloatArray, s: FloatArray) -> FloatArray:
    """Rotation rate norm(h) of a sampled frame field along s (finite differences).

    Returns (N - 1,) rates on the intervals between samples.
    """
    relative = np.einsum("nji,njk->nik", frames[:-1], frames[1:])
    cos_angle = np.clip((np.trace(relative, axis1=1, axis2=2) - 1.0) / 2.0, -1.0, 1.0)
    return np.arccos(cos_angle) / np.diff(s)


# --------------------------------------------------------------------------- curves


def parameter_range(curve: Any) -> tuple[float, float]:
    """The interval of the curve's own parameter u."""
    kind = curve.kind
    if kind in ("line", "bezier"):
        return 0.0, 1.0
    if kind == "arc":
        return float(curve.start_angle), float(curve.end_angle)
    if kind == "ellipse":
        return float(curve.angles[0]), float(curve.angles[1])
    if kind == "helix":
        return 0.0, helix_total_angle(curve)
    if kind == "points":
        return 0.0, float(len(curve.points) - 1)
    raise TypeError(f"not a curve: {curve!r}")


def helix_total_angle(curve: Any) -> float:
    """The helix angle swept over its arc length (``length`` must be set)."""
    if curve.length is None:
        raise ValueError("the helix length is not set")
    return float(curve.length) / helix_speed(float(curve.radius), float(curve.pitch))


def helix_speed(radius: float, pitch: float) -> float:
    """Arc length per radian of a helix: sqrt(radius^2 + (pitch / 2 pi)^2)."""
    return math.hypot(radius, pitch / (2.0 * math.pi))


def evaluate_curve(curve: Any, u: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """Points and derivatives with respect to the curve's own parameter u.

    Returns
    -------
    points, derivatives
        Both (N, 3).
    """
    u = np.atleast_1d(np.asarray(u, dtype=float))
    kind = curve.kind
    if kind == "line":
        a = np.asarray(curve.start, dtype=float)
        b = np.asarray(curve.end, dtype=float)
        return a + u[:, None] * (b - a), np.broadcast_to(b - a, (u.size, 3)).copy()
    if kind in ("arc", "ellipse"):
        c = np.asarray(curve.center, dtype=float)
        if kind == "arc":
            e1, e2 = plane_basis(curve.normal, curve.reference)
            ra = rb = float(curve.radius)
        else:
            e1, e2 = (np.asarray(axis, dtype=float) for axis in curve.axes)
            ra, rb = (float(value) for value in curve.semi_axes)
        cos, sin = np.cos(u)[:, None], np.sin(u)[:, None]
        return c + ra * cos * e1 + rb * sin * e2, -ra * sin * e1 + rb * cos * e2
    if kind == "helix":
        c = np.asarray(curve.center, dtype=float)
        axis = np.asarray(curve.axis, dtype=float)
        e1, e2 = plane_basis(axis, curve.reference)
        r = float(curve.radius)
        rise = float(curve.pitch) / (2.0 * math.pi)
        angle = float(curve.phase) + u
        cos, sin = np.cos(angle)[:, None], np.sin(angle)[:, None]
        points = c + r * (cos * e1 + sin * e2) + rise * u[:, None] * axis
        return points, r * (-sin * e1 + cos * e2) + rise * axis
    if kind == "bezier":
        control = np.asarray(curve.points, dtype=float)
        degree = len(control) - 1
        points = bernstein_basis(degree, u) @ control
        derivatives = degree * (bernstein_basis(degree - 1, u) @ np.diff(control, axis=0))
        return points, derivatives
    if kind == "points":
        vertices = np.asarray(curve.points, dtype=float)
        segment = np.clip(np.floor(u).astype(int), 0, len(vertices) - 2)
        local = (u - segment)[:, None]
        step = vertices[segment + 1] - vertices[segment]
        return vertices[segment] + local * step, step
    raise TypeError(f"not a curve: {curve!r}")


def bernstein_basis(degree: int, u: ArrayLike) -> FloatArray:
    """(N, degree + 1) matrix of the Bernstein polynomials B_i^degree(u).

    The powers ``u^i`` and ``(1 - u)^(degree - i)`` are running products (2.4 times
    faster than ``**`` on 2001 points at degree 6; the same to rounding).
    """
    u = np.atleast_1d(np.asarray(u, dtype=float)).ravel()
    rising, falling = np.ones((u.size, degree + 1)), np.ones((u.size, degree + 1))
    if degree:
        np.cumprod(np.broadcast_to(u[:, None], (u.size, degree)), axis=1, out=rising[:, 1:])
        np.cumprod(np.broadcast_to((1.0 - u)[:, None], (u.size, degree)), axis=1,
                   out=falling[:, 1:])
    rising *= falling[:, ::-1]
    rising *= _binomials(degree)
    return rising


@functools.cache
def _binomials(degree: int) -> FloatArray:
    coefficients = np.array([math.comb(degree, k) for k in range(degree + 1)], dtype=float)
    coefficients.setflags(write=False)
    return coefficients


def curve_length(curve: Any) -> float:
    """Arc length of the whole curve (m)."""
    kind = curve.kind
    if kind == "line":
        return float(np.linalg.norm(np.subtract(curve.end, curve.start)))
    if kind == "arc":
        return float(curve.radius) * abs(float(curve.end_angle) - float(curve.start_angle))
    if kind == "helix":
        if curve.length is None:
            raise ValueError("the helix length is not set")
        return float(curve.length)
    if kind == "points":
        return float(np.sum(np.linalg.norm(np.diff(np.asarray(curve.points), axis=0), axis=1)))
    return float(_arc_table(curve)[1][-1])


def _speed(curve: Any, u: FloatArray) -> FloatArray:
    return np.linalg.norm(evaluate_curve(curve, u)[1], axis=1)


def _arc_table(curve: Any) -> tuple[FloatArray, FloatArray]:
    """Knots in u and the cumulative arc length at each (8-point Gauss-Legendre); computed
    once per curve (models are frozen; the arrays are read-only): validating a replanned
    scenario measured its final curve's length again each time, 2 ms of a 30 ms replan."""
    try:
        return _arc_table_of(curve)
    except TypeError:  # a curve that is not hashable (not a frozen model)
        return _arc_table_computed(curve)


@functools.lru_cache(maxsize=64)
def _arc_table_of(curve: Any) -> tuple[FloatArray, FloatArray]:
    knots, lengths = _arc_table_computed(curve)
    knots.setflags(write=False)
    lengths.setflags(write=False)
    return knots, lengths


def _arc_table_computed(curve: Any) -> tuple[FloatArray, FloatArray]:
    u0, u1 = parameter_range(curve)
    knots = np.linspace(u0, u1, _TABLE_INTERVALS + 1)
    half = np.diff(knots) / 2.0
    middle = (knots[:-1] + knots[1:]) / 2.0
    nodes = middle[:, None] + half[:, None] * _GAUSS_NODES[None, :]
    speeds = _speed(curve, nodes.ravel()).reshape(nodes.shape)
    pieces = np.abs(half) * (speeds @ _GAUSS_WEIGHTS)
    return knots, np.concatenate([[0.0], np.cumsum(pieces)])


def _partial_length(curve: Any, start: FloatArray, stop: FloatArray) -> FloatArray:
    """Arc length from u = start to u = stop (elementwise, same sign convention as u)."""
    half = (stop - start) / 2.0
    middle = (start + stop) / 2.0
    nodes = middle[:, None] + half[:, None] * _GAUSS_NODES[None, :]
    speeds = _speed(curve, nodes.ravel()).reshape(nodes.shape)
    return half * (speeds @ _GAUSS_WEIGHTS)


def curve_parameter(
    curve: Any, s: ArrayLike, length: float, parameterization: Parameterization = "arc_length"
) -> FloatArray:
    """The curve's own parameter u at each s in [0, length]."""
    s = np.atleast_1d(np.asarray(s, dtype=float))
    u0, u1 = parameter_range(curve)
    fraction = s / float(length)
    if parameterization == "uniform" or curve.kind in _CONSTANT_SPEED:
        return u0 + (u1 - u0) * fraction
    if curve.kind == "points":
        vertices = np.asarray(curve.points, dtype=float)
        cumulative = np.concatenate(
            [[0.0], np.cumsum(np.linalg.norm(np.diff(vertices, axis=0), axis=1))]
        )
        return np.interp(fraction * cumulative[-1], cumulative, np.arange(len(vertices)))
    knots, cumulative = _arc_table(curve)
    target = np.clip(fraction, 0.0, 1.0) * cumulative[-1]
    index = np.clip(np.searchsorted(cumulative, target, side="right") - 1, 0, len(knots) - 2)
    lower, upper = knots[index], knots[index + 1]
    span = cumulative[index + 1] - cumulative[index]
    weight = np.divide(target - cumulative[index], span, out=np.zeros_like(target), where=span > 0)
    u = lower + weight * (upper - lower)
    direction = 1.0 if u1 >= u0 else -1.0
    tolerance = _NEWTON_TOLERANCE * cumulative[-1]
    for _ in range(6):
        error = cumulative[index] + direction * _partial_length(curve, lower, u) - target
        if np.all(np.abs(error) <= tolerance):  # Newton from the table: two or three steps
            break
        speed = np.maximum(_speed(curve, u), 1e-300)
        u = u - direction * error / speed
        u = np.clip(u, np.minimum(lower, upper), np.maximum(lower, upper))
    return u


def curve_points(
    curve: Any, s: ArrayLike, length: float, parameterization: Parameterization = "arc_length"
) -> FloatArray:
    """Points r(s) of the curve, (N, 3)."""
    return evaluate_curve(curve, curve_parameter(curve, s, length, parameterization))[0]


def curve_derivatives(
    curve: Any, s: ArrayLike, length: float, parameterization: Parameterization = "arc_length"
) -> FloatArray:
    """dr/ds, (N, 3); its norm is the strain of that formation."""
    u = curve_parameter(curve, s, length, parameterization)
    derivative = evaluate_curve(curve, u)[1]
    u0, u1 = parameter_range(curve)
    if parameterization == "uniform" or curve.kind in _CONSTANT_SPEED:
        return derivative * ((u1 - u0) / float(length))
    speed = np.linalg.norm(derivative, axis=1, keepdims=True)
    unit = derivative / np.maximum(speed, 1e-300)
    direction = 1.0 if u1 >= u0 else -1.0
    return direction * unit * (curve_length(curve) / float(length))


def curve_tangents(
    curve: Any, s: ArrayLike, length: float, parameterization: Parameterization = "arc_length"
) -> FloatArray:
    """Unit tangents at s, (N, 3), pointing towards increasing s."""
    derivative = curve_derivatives(curve, s, length, parameterization)
    norm = np.linalg.norm(derivative, axis=1, keepdims=True)
    return derivative / np.maximum(norm, 1e-300)


def curve_strain(
    curve: Any, s: ArrayLike, length: float, parameterization: Parameterization = "arc_length"
) -> FloatArray:
    """norm(dr/ds) at s: the stretch the formation itself imposes."""
    return np.linalg.norm(curve_derivatives(curve, s, length, parameterization), axis=1)


def formation_points(formation: Any, s: ArrayLike, length: float) -> FloatArray:
    """Points of a formation model (its curve under its parameterization)."""
    return curve_points(formation.curve, s, length, formation.parameterization)


def formation_frames(formation: Any, s: ArrayLike, length: float) -> FloatArray | None:
    """(N, 3, 3) attitudes along a formation, or ``None`` when ``attitude: free``.

    Raises
    ------
    ValueError
        Where ``attitude: tangent`` and ``up`` is parallel to the tangent.
    """
    s = np.atleast_1d(np.asarray(s, dtype=float))
    attitude = formation.attitude
    if attitude == "free":
        return None
    if attitude == "tangent":
        tangents = curve_tangents(formation.curve, s, length, formation.parameterization)
        frames, clearance = tangent_frames(tangents, formation.up)
        if np.any(clearance < 1e-6):
            raise UndefinedAttitude("'up' is parallel to the tangent")
        return frames
    return np.broadcast_to(euler_to_matrix(attitude.euler), (s.size, 3, 3)).copy()


# --------------------------------------------------------------------------- obstacles


def obstacle_distance(shape: Any, points: ArrayLike) -> FloatArray:
    """Signed Euclidean distance from points (N, 3) to an obstacle shape, (N,).

    ``shape`` is a ``Sphere``, ``Ellipsoid``, ``Box``, ``Polytope`` or
    ``Halfspace`` model (dispatched on ``kind`` by :data:`DISTANCES`).
    Negative inside.
    """
    x = np.atleast_2d(np.asarray(points, dtype=float))
    distance = DISTANCES.get(getattr(shape, "kind", None))
    if distance is None:
        raise TypeError(f"not an obstacle shape: {shape!r}")
    return distance(shape, x)


SHAPE_PLACES = {"sphere": "center", "ellipsoid": "center", "box": "center",
                "polytope": "vertices", "halfspace": "point"}
"""The key of each obstacle shape that says where it is (what its ``velocity`` and
``acceleration`` move)."""


def obstacle_places(shape: Any) -> FloatArray:
    """Where an obstacle is at t = 0: its centre, its vertices or its plane's point,
    ``(K, 3)``."""
    return np.atleast_2d(np.asarray(getattr(shape, SHAPE_PLACES[shape.kind]), dtype=float))


def obstacle_velocity(shape: Any) -> FloatArray:
    """The velocity of an obstacle at t = 0 (m/s; zero for one at rest)."""
    velocity = getattr(shape, "velocity", None)
    return np.zeros(3) if velocity is None else np.asarray(velocity, dtype=float)


def obstacle_acceleration(shape: Any) -> FloatArray:
    """The constant acceleration of an obstacle (m/s^2; zero for none)."""
    acceleration = getattr(shape, "acceleration", None)
    return np.zeros(3) if acceleration is None else np.asarray(acceleration, dtype=float)


def is_moving(shape: Any) -> bool:
    """Whether an obstacle moves (has a nonzero ``velocity`` or ``acceleration``)."""
    return bool(np.any(obstacle_velocity(shape) != 0.0) or is_accelerating(shape))


def is_accelerating(shape: Any) -> bool:
    """Whether an obstacle has a nonzero ``acceleration``."""
    return bool(np.any(obstacle_acceleration(shape) != 0.0))


def obstacle_offset(shape: Any, times: ArrayLike) -> FloatArray:
    """How far an obstacle has moved at ``times`` (s): ``velocity t + acceleration t^2 / 2``,
    shape ``(*times.shape, 3)``."""
    t = np.asarray(times, dtype=float)[..., None]
    return obstacle_velocity(shape) * t + 0.5 * obstacle_acceleration(shape) * t**2


def obstacle_rate(shape: Any, times: ArrayLike) -> FloatArray:
    """An obstacle's velocity at ``times`` (s), the derivative of :func:`obstacle_offset`:
    ``velocity + acceleration t``, shape ``(*times.shape, 3)``."""
    t = np.asarray(times, dtype=float)[..., None]
    return obstacle_velocity(shape) + obstacle_acceleration(shape) * t


def extreme_times(shape: Any, latest: float) -> FloatArray:
    """The times in [0, ``latest``] where a coordinate of an obstacle's offset can be
    extreme: both ends and, for each accelerating axis, its vertex ``-v_k / a_k``."""
    velocity, acceleration = obstacle_velocity(shape), obstacle_acceleration(shape)
    with np.errstate(all="ignore"):  # a tiny acceleration turns beyond any horizon
        turning = [-velocity[k] / acceleration[k] for k in range(3) if acceleration[k] != 0.0]
    inside = [t for t in turning if np.isfinite(t) and 0.0 < t < latest]
    return np.array([0.0, float(latest), *inside])


def time_powers(n: int) -> tuple[FloatArray, FloatArray]:
    """The degree-``n`` Bernstein coefficients of ``tau`` and of ``tau^2`` on [0, 1]:
    ``j / n`` and ``j (j - 1) / (n (n - 1))`` (``tau^2`` needs ``n >= 2``: ``nan`` below)."""
    j = np.arange(n + 1, dtype=float)
    linear = j / n if n else np.zeros(1)
    square = j * (j - 1) / (n * (n - 1)) if n >= 2 else np.full(n + 1, np.nan)
    return linear, square


def offset_coefficients(shape: Any, horizon: float, n: int) -> FloatArray:
    """The Bernstein coefficients, in the plan's unit time ``tau = t / T`` at degree ``n``,
    of an obstacle's offset ``v t + a t^2 / 2`` over [0, T]: ``(n + 1, 3)``, row j
    ``v T j / n + a T^2 / 2 j (j - 1) / (n (n - 1))``.  An accelerating obstacle needs
    ``n >= 2`` (``tau^2`` is not of degree 1; the models refuse it)."""
    linear, square = time_powers(n)
    out = np.outer(linear * float(horizon), obstacle_velocity(shape))
    if is_accelerating(shape):
        if n < 2:
            raise ValueError(f"an accelerating obstacle needs degree n >= 2 in t, got {n}")
        out += np.outer(square * (0.5 * float(horizon) ** 2), obstacle_acceleration(shape))
    return out


def relative_points(shape: Any, points: ArrayLike, times: ArrayLike) -> FloatArray:
    """Points ``(..., 3)`` at ``times`` (s, broadcast against ``points[..., 0]``) as seen
    from an obstacle that moves: ``x - (velocity t + acceleration t^2 / 2)``.  Their
    distance to the obstacle at t = 0 (:func:`obstacle_distance`) is the distance to it
    at t."""
    x = np.asarray(points, dtype=float)
    return x - obstacle_offset(shape, times)


def _sphere_distance(shape: Any, x: FloatArray) -> FloatArray:
    return np.linalg.norm(x - np.asarray(shape.center), axis=1) - float(shape.radius)


def _halfspace_distance(shape: Any, x: FloatArray) -> FloatArray:
    normal = np.asarray(shape.normal, dtype=float)
    normal = normal / np.linalg.norm(normal)
    return (x - np.asarray(shape.point, dtype=float)) @ normal


def _box_distance(shape: Any, x: FloatArray) -> FloatArray:
    local = (x - np.asarray(shape.center)) @ euler_to_matrix(shape.euler)
    excess = np.abs(local) - np.asarray(shape.size, dtype=float) / 2.0
    outside = np.linalg.norm(np.maximum(excess, 0.0), axis=1)
    return outside + np.minimum(np.max(excess, axis=1), 0.0)


def _ellipsoid_shape_distance(shape: Any, x: FloatArray) -> FloatArray:
    local = (x - np.asarray(shape.center)) @ euler_to_matrix(shape.euler)
    return ellipsoid_distance(np.asarray(shape.semi_axes, dtype=float), local)


def _polytope_shape_distance(shape: Any, x: FloatArray) -> FloatArray:
    return polytope_distance(np.asarray(shape.vertices, dtype=float), x)


DISTANCES: dict[str, Any] = {
    "sphere": _sphere_distance,
    "ellipsoid": _ellipsoid_shape_distance,
    "box": _box_distance,
    "polytope": _polytope_shape_distance,
    "halfspace": _halfspace_distance,
}
"""The signed distance of each obstacle shape, by its key (``tests/test_coverage.py``
checks that every shape of the language has one)."""


def ellipsoid_distance(semi_axes: FloatArray, local: FloatArray) -> FloatArray:
    """Signed distance to the axis-aligned ellipsoid sum (x_i / a_i)^2 = 1.

    The closest point is x_i = a_i^2 y_i / (t + a_i^2), with t the root of
    sum (a_i y_i / (t + a_i^2))^2 = 1 on (-min a_i^2, inf), found by bisection
    (Eberly's bracket).  Points on a symmetry plane are nudged by 1e-10 of the
    largest semi-axis so the root is always in the bracket.
    """
    a = semi_axes[None, :]
    y = np.maximum(np.abs(local), 1e-10 * float(np.max(semi_axes)))
    smallest = int(np.argmin(semi_axes))
    a_min = float(semi_axes[smallest])
    low = -(a_min**2) + a_min * y[:, smallest]
    high = -(a_min**2) + np.linalg.norm(a * y, axis=1)
    for _ in range(200):
        middle = (low + high) / 2.0
        value = np.sum((a * y / (middle[:, None] + a**2)) ** 2, axis=1) - 1.0
        low = np.where(value > 0.0, middle, low)
        high = np.where(value > 0.0, high, middle)
    t = (low + high) / 2.0
    closest = a**2 * y / (t[:, None] + a**2)
    distance = np.linalg.norm(closest - y, axis=1)
    inside = np.sum((np.abs(local) / a) ** 2, axis=1) < 1.0
    return np.where(inside, -distance, distance)


def polytope_facets(vertices: ArrayLike) -> tuple[FloatArray, FloatArray, list[FloatArray]]:
    """Facets of the convex hull of at least 4 non-coplanar points.

    Returns
    -------
    normals, offsets
        (F, 3) outward unit normals and (F,) offsets: the hull is
        ``normals @ x <= offsets``.
    polygons
        The vertices of each facet, ordered around it.
    """
    points = np.asarray(vertices, dtype=float)
    scale = float(np.max(np.ptp(points, axis=0)))
    tolerance = 1e-9 * max(scale, 1e-300)
    count = len(points)
    normals: list[FloatArray] = []
    offsets: list[float] = []
    polygons: list[FloatArray] = []
    for i in range(count):
        for j in range(i + 1, count):
            for k in range(j + 1, count):
                normal = np.cross(points[j] - points[i], points[k] - points[i])
                size = np.linalg.norm(normal)
                if size <= tolerance * scale:
                    continue
                normal = normal / size
                side = (points - points[i]) @ normal
                if np.all(side >= -tolerance) and not np.all(side <= tolerance):
                    normal, side = -normal, -side  # make the normal point outwards
                elif not np.all(side <= tolerance):
                    continue  # points on both sides: not a facet
                offset = float(normal @ points[i])
                if any(np.allclose(normal, n, atol=1e-9) for n in normals):
                    continue
                on_facet = points[np.abs(side) <= tolerance]
                normals.append(normal)
                offsets.append(offset)
                polygons.append(_order_polygon(on_facet, normal))
    return np.array(normals), np.array(offsets), polygons


def _order_polygon(points: FloatArray, normal: FloatArray) -> FloatArray:
    centre = points.mean(axis=0)
    e1, e2 = plane_basis(normal, points[0] - centre if len(points) else None)
    relative = points - centre
    angles = np.arctan2(relative @ e2, relative @ e1)
    return points[np.argsort(angles)]


def polytope_distance(vertices: FloatArray, points: FloatArray) -> FloatArray:
    """Signed distance to the convex hull of ``vertices``."""
    normals, offsets, polygons = polytope_facets(vertices)
    plane = points @ normals.T - offsets[None, :]
    inside_depth = np.max(plane, axis=1)
    outside = np.full(len(points), np.inf)
    for polygon in polygons:
        for k in range(1, len(polygon) - 1):
            outside = np.minimum(
                outside, point_triangle_distance(points, polygon[0], polygon[k], polygon[k + 1])
            )
    return np.where(inside_depth <= 0.0, inside_depth, outside)


def point_triangle_distance(
    points: FloatArray, a: FloatArray, b: FloatArray, c: FloatArray
) -> FloatArray:
    """Euclidean distance from points (N, 3) to the triangle abc."""
    normal = np.cross(b - a, c - a)
    normal = normal / np.linalg.norm(normal)
    height = (points - a) @ normal
    projected = points - height[:, None] * normal
    inside = np.ones(len(points), dtype=bool)
    for p, q in ((a, b), (b, c), (c, a)):
        inside &= (np.cross(q - p, projected - p) @ normal) >= 0.0
    edges = np.minimum.reduce([segment_distance(points, p, q) for p, q in ((a, b), (b, c), (c, a))])
    return np.where(inside, np.abs(height), edges)


def segment_distance(points: FloatArray, p: FloatArray, q: FloatArray) -> FloatArray:
    """Euclidean distance from points (N, 3) to the segment pq."""
    step = q - p
    t = np.clip(((points - p) @ step) / float(step @ step), 0.0, 1.0)
    return np.linalg.norm(points - (p + t[:, None] * step), axis=1)


def is_coplanar(points: ArrayLike) -> bool:
    """Whether the points span less than three dimensions (relative tolerance 1e-9)."""
    array = np.asarray(points, dtype=float)
    centred = array - array.mean(axis=0)
    singular = np.linalg.svd(centred, compute_uv=False)
    return bool(len(singular) < 3 or singular[2] <= 1e-9 * max(float(singular[0]), 1e-300))


def unit(vector: ArrayLike) -> tuple[float, float, float]:
    """The vector scaled to unit length; returned unchanged when already unit within 1e-12.

    Leaving unit vectors untouched makes normalization idempotent to the last bit,
    so a normalized scenario reloads unchanged.
    """
    array = np.asarray(vector, dtype=float)
    size = float(np.linalg.norm(array))
    if abs(size - 1.0) <= 1e-12:
        return tuple(float(value) for value in array)  # type: ignore[return-value]
    return tuple(float(value) for value in array / size)  # type: ignore[return-value]
