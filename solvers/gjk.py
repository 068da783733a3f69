"""Distance between convex sets by GJK (Gilbert, Johnson and Keerthi 1988), and to obstacles.

Mathematics
-----------
A compact convex set ``K`` in R^3 is given by a **support mapping**
``s_K(d) in argmax_{x in K} d . x``; its support function is
``h_K(d) = d . s_K(d)``.  The Minkowski difference ``D = A - B`` has
``s_D(d) = s_A(d) - s_B(-d)`` and ``dist(A, B) = min_{z in D} |z|``.

GJK keeps a simplex (at most four points of ``D``) and ``v``, the point of
its convex hull closest to the origin.  Each iteration adds
``w = s_D(-v) = s_A(-v) - s_B(v)`` and moves ``v`` to the closest point of
the new simplex (the sub-distance problem, solved here by signed areas and
volumes with a fall-back to the faces of a degenerate simplex).  Two bounds
hold at every iteration, whatever ``v``:

* **lower**: for any direction ``v``, the slab between the two supporting
  planes separates the sets, so
  ``dist(A, B) >= (min_{a in A} v . a - max_{b in B} v . b) / |v| = v . w / |v|``
  (clipped at 0).  The unclipped value (the **separation**) is also a lower
  bound on ``min_{a in A} sd_B(a)``, the signed distance of ``A``'s points to
  ``B`` (negative inside), because ``B`` lies in the halfspace
  ``v . x <= h_B(v)``;
* **upper**: ``v = sum_i l_i (a_i - b_i)`` with weights ``l_i >= 0`` summing
  to 1, so the witnesses ``a = sum_i l_i a_i`` (in ``A``) and
  ``b = sum_i l_i b_i`` (in ``B``) are points of the sets and
  ``dist(A, B) <= |a - b|``.

The iteration stops when ``upper - lower <= tol``.  Polytopes (point sets,
boxes) terminate after finitely many steps; curved sets (spheres,
ellipsoids) converge asymptotically, which is why both bounds are reported.
A simplex that encloses the origin proves that the sets intersect.

Obstacle shapes are the models of :mod:`dsl.models` (dispatched on
``kind``): ``Sphere``, ``Ellipsoid``, ``Box`` (body axes are the columns of
``geometry.euler_to_matrix(euler)``, local coordinates ``(x - center) @ R``),
``Polytope`` (the hull of its vertices) and ``Halfspace`` (the forbidden side
``(x - point) . normal <= 0``), which is unbounded and handled in closed
form, not by GJK.  Signed distances follow :mod:`dsl.geometry`: positive
outside, negative inside (minus the penetration depth).  An obstacle's
``margin`` is not applied here: compare a distance with
``Scenario.obstacle_margin(obstacle)``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rodplan.dsl import geometry

__all__ = [
    "ConvexShape",
    "DistanceResult",
    "Support",
    "box_support",
    "convex_shape",
    "distance",
    "ellipsoid_closest",
    "ellipsoid_support",
    "halfspace_distance",
    "point_support",
    "points_support",
    "polytope_support",
    "shape_support",
    "signed_distance",
    "sphere_support",
]

FloatArray = NDArray[np.float64]
Support = Callable[[FloatArray], FloatArray]
"""A support mapping: direction ``d`` (3,) -> a point of the set maximizing ``d . x``."""

Vector = tuple[float, float, float]

DEFAULT_MAX_ITERATIONS = 128
"""GJK iterations before giving up (a polytope pair needs far fewer)."""
_SEGMENT_DEGENERACY = 1e-24
"""A segment is a point when ``|q - p|^2 <= this * max(|p|^2, |q|^2)``."""
_TRIANGLE_DEGENERACY = 1e-20
"""A triangle is flat when ``sin^2`` of its angle at the first vertex is below this."""
_TETRAHEDRON_DEGENERACY = 1e-10
"""A tetrahedron is flat when ``|det| <= this * |ab| |ac| |ad|``."""
POINT_TOLERANCE = 1e-13
"""Absolute GJK tolerance of point-to-polytope distances (finite termination)."""
ELLIPSOID_NEWTON_STEPS = 100
"""Newton steps cap for the point-to-ellipsoid root (monotone; a point near the medial
disc starts near the pole of the root's function, where the steps are short, and needs
the most: fewer than this when it was chosen, see the git log of these lines)."""


# --------------------------------------------------------------------------- support mappings


def points_support(points: ArrayLike) -> Support:
    """Support mapping of the convex hull of a finite point set ``(..., 3)``.

    ``s(d) = x_k`` with ``k = argmax_i x_i . d`` (one matrix product): the
    hull's support function is the maximum over its points.
    """
    array = np.ascontiguousarray(np.asarray(points, dtype=float).reshape(-1, 3))
    if len(array) == 0:
        raise ValueError("a point set needs at least one point")

    def support(direction: FloatArray) -> FloatArray:
        return array[int(np.argmax(array @ direction))]

    return support


def point_support(point: ArrayLike) -> Support:
    """Support mapping of a single point ``p``: ``s(d) = p``."""
    array = np.asarray(point, dtype=float).reshape(3)
    return lambda direction: array


polytope_support = points_support
"""A polytope is the hull of its vertices: :func:`points_support`."""


def sphere_support(center: ArrayLike, radius: float) -> Support:
    """Support mapping of the ball ``|x - c| <= r``: ``s(d) = c + r d / |d|``."""
    c = np.asarray(center, dtype=float).reshape(3)
    r = float(radius)
    any_point = c + np.array([r, 0.0, 0.0])

    def support(direction: FloatArray) -> FloatArray:
        size = math.sqrt(float(direction @ direction))
        return c + (r / size) * direction if size > 0.0 else any_point

    return support


def ellipsoid_support(center: ArrayLike, semi_axes: ArrayLike, rotation: ArrayLike) -> Support:
    """Support mapping of ``{c + R diag(a) u : |u| <= 1}``.

    With ``e = R^T d`` (local direction), ``s(d) = c + R (a^2 e / |a e|)``
    (element-wise products), the maximizer of ``e . (a u)`` over the unit ball.
    """
    c = np.asarray(center, dtype=float).reshape(3)
    a = np.asarray(semi_axes, dtype=float).reshape(3)
    r = np.asarray(rotation, dtype=float).reshape(3, 3)
    any_point = c + r[:, 0] * a[0]

    def support(direction: FloatArray) -> FloatArray:
        scaled = a * (direction @ r)
        size = math.sqrt(float(scaled @ scaled))
        return c + r @ (a * scaled / size) if size > 0.0 else any_point

    return support


def box_support(center: ArrayLike, size: ArrayLike, rotation: ArrayLike) -> Support:
    """Support mapping of the box ``{c + R z : |z_k| <= size_k / 2}``.

    ``s(d) = c + R (sign(R^T d) * size / 2)``: a vertex (``sign(0)`` taken as +1).
    """
    c = np.asarray(center, dtype=float).reshape(3)
    half = np.asarray(size, dtype=float).reshape(3) / 2.0
    r = np.asarray(rotation, dtype=float).reshape(3, 3)

    def support(direction: FloatArray) -> FloatArray:
        return c + r @ np.where(direction @ r >= 0.0, half, -half)

    return support


def shape_support(shape: Any) -> Support:
    """Support mapping of a bounded obstacle shape of :mod:`dsl.models` (:data:`SUPPORTS`).

    Raises ``ValueError`` for a halfspace (unbounded: use
    :func:`halfspace_distance`) and ``TypeError`` for anything else.
    """
    support = SUPPORTS[_kind(shape)]
    if support is None:
        raise ValueError("a halfspace has no support mapping (it is unbounded): "
                         "use halfspace_distance")
    return support(shape)


SUPPORTS: dict[str, Any] = {
    "sphere": lambda shape: sphere_support(shape.center, shape.radius),
    "ellipsoid": lambda shape: ellipsoid_support(shape.center, shape.semi_axes,
                                                 geometry.euler_to_matrix(shape.euler)),
    "box": lambda shape: box_support(shape.center, shape.size,
                                     geometry.euler_to_matrix(shape.euler)),
    "polytope": lambda shape: polytope_support(shape.vertices),
    "halfspace": None,  # unbounded: measured by its plane (``convex_shape``'s facets)
}
"""The support mapping of each obstacle shape, by its key (``tests/test_coverage.py``
checks that every shape of the language is listed)."""


def _kind(shape: Any) -> str:
    kind = getattr(type(shape), "kind", None)
    if kind not in SUPPORTS:
        raise TypeError(f"not an obstacle shape: {shape!r}")
    return kind


# --------------------------------------------------------------------------- prepared shapes


@dataclass(frozen=True)
class ConvexShape:
    """An obstacle shape with what distance queries need, computed once.

    ``support`` is its support mapping (``None`` for a halfspace).
    ``normals`` (F, 3) and ``offsets`` (F,) are outward unit normals of its
    facet planes, the shape being ``normals @ x <= offsets`` (box: 6 faces;
    polytope: the hull's facets; halfspace: its boundary plane; ``None`` for
    curved shapes).  For a point inside a box or polytope the signed distance
    is exactly ``max_f (normals_f . x - offsets_f)``; everywhere it is at least
    that.
    """

    shape: Any
    kind: str
    support: Support | None
    normals: FloatArray | None
    offsets: FloatArray | None


def convex_shape(shape: Any) -> ConvexShape:
    """Prepare an obstacle shape of :mod:`dsl.models` for :func:`signed_distance`."""
    kind = _kind(shape)
    normals = offsets = None
    if kind == "box":
        rotation = geometry.euler_to_matrix(shape.euler)
        half = np.asarray(shape.size, dtype=float) / 2.0
        normals = np.vstack([rotation.T, -rotation.T])
        offsets = normals @ np.asarray(shape.center, dtype=float) + np.concatenate([half, half])
    elif kind == "polytope":
        normals, offsets, _ = geometry.polytope_facets(shape.vertices)
    elif kind == "halfspace":
        normal = np.asarray(shape.normal, dtype=float)
        normal = normal / np.linalg.norm(normal)
        normals = normal[None, :]
        offsets = np.array([float(normal @ np.asarray(shape.point, dtype=float))])
    support = None if kind == "halfspace" else shape_support(shape)
    return ConvexShape(shape=shape, kind=kind, support=support, normals=normals, offsets=offsets)


# --------------------------------------------------------------------------- GJK


@dataclass(frozen=True)
class DistanceResult:
    """Certified bounds on ``dist(A, B) = min |a - b|`` over ``a in A``, ``b in B``.

    ``lower <= dist(A, B) <= upper``, where ``upper = |witness_a - witness_b|``
    for the points ``witness_a`` of ``A`` and ``witness_b`` of ``B``.
    ``separation <= lower`` is the best unclipped slab width
    ``(min_A v . a - max_B v . b) / |v|`` (negative when the sets overlap): a
    lower bound on ``min_{a in A} sd_B(a)``, attained along the unit
    ``direction`` (which points from ``B`` towards ``A``; pass it back to
    :func:`distance` to warm-start a similar query); it is ``-inf`` when the
    very first support points coincided (no slab was measured).
    ``intersecting`` is ``True`` only when a common point was found (then
    ``lower = upper = 0`` and the witnesses coincide up to rounding); sets that
    merely touch within ``tol`` report ``upper <= tol``.
    """

    lower: float
    upper: float
    witness_a: FloatArray
    witness_b: FloatArray
    separation: float
    direction: FloatArray
    iterations: int
    intersecting: bool
    tol: float

    @property
    def converged(self) -> bool:
        """Whether ``upper - lower <= tol``."""
        return self.upper - self.lower <= self.tol


def distance(
    support_a: Support,
    support_b: Support,
    tol: float = 1e-9,
    max_iterations: int = DEFAULT_MAX_ITERATIONS,
    direction: ArrayLike | None = None,
    cutoff: float = math.inf,
) -> DistanceResult:
    """GJK distance between two compact convex sets given by support mappings.

    Parameters
    ----------
    support_a, support_b
        Support mappings (:data:`Support`).
    tol
        Absolute: stop when ``upper - lower <= tol``.
    max_iterations
        Stop there in any case (the bounds stay valid; see ``converged``).
    direction
        Initial guess of ``a - b`` at the closest points (any non-zero vector).
    cutoff
        Stop as soon as ``lower >= cutoff`` (a branch and bound needs no more).

    Returns
    -------
    DistanceResult
        ``lower <= dist(A, B) <= upper`` and the witnesses of ``upper``.
    """
    guess = np.array([1.0, 0.0, 0.0]) if direction is None else np.asarray(direction, float)
    if not float(guess @ guess) > 0.0:
        guess = np.array([1.0, 0.0, 0.0])
    a, b = support_a(-guess), support_b(guess)
    points_a, points_b = [a], [b]
    simplex: list[Vector] = [_vector(a - b)]
    witness_a, witness_b = a, b
    upper = _norm(simplex[0])
    v = simplex[0]
    separation, best_direction = -math.inf, guess / math.sqrt(float(guess @ guess))
    intersecting = False
    iterations = 0
    while iterations < max_iterations:
        size = _norm(v)
        if size == 0.0:
            intersecting = True
            break
        iterations += 1
        direction_v = np.array(v)
        a, b = support_a(-direction_v), support_b(direction_v)
        w = _vector(a - b)
        slab = _dot(v, w) / size
        if slab > separation:
            separation, best_direction = slab, direction_v / size
        lower = max(separation, 0.0)
        if upper - lower <= tol or lower >= cutoff or w in simplex:
            break
        simplex.append(w)
        points_a.append(a)
        points_b.append(b)
        weights, kept, inside = _closest(simplex)
        simplex = [simplex[i] for i in kept]
        points_a = [points_a[i] for i in kept]
        points_b = [points_b[i] for i in kept]
        new_a = _combine(weights, points_a)
        new_b = _combine(weights, points_b)
        if inside:
            witness_a, witness_b, intersecting = new_a, new_b, True
            break
        new_upper = float(np.linalg.norm(new_a - new_b))
        if new_upper >= upper:
            break  # no progress in floating point: the bounds are final
        witness_a, witness_b, upper = new_a, new_b, new_upper
        v = _PROJECTIONS[len(simplex)](simplex) if len(simplex) > 1 else simplex[0]
    if intersecting:
        upper = 0.0
    lower = min(max(separation, 0.0), upper)
    return DistanceResult(
        lower=lower,
        upper=upper,
        witness_a=np.asarray(witness_a, dtype=float),
        witness_b=np.asarray(witness_b, dtype=float),
        separation=min(separation, upper),
        direction=best_direction,
        iterations=iterations,
        intersecting=intersecting,
        tol=tol,
    )


def _line_projection(segment: list[Vector]) -> Vector:
    """The origin's projection onto the line of a segment: ``t x (p x t) / |t|^2``.

    Cross products instead of ``p + u t`` (which cancels when the line passes
    near the origin), so the direction of ``v`` stays sharp.
    """
    p, q = segment
    step = _sub(q, p)
    v = _cross(step, _cross(p, step))
    scale = 1.0 / _dot(step, step)
    return (scale * v[0], scale * v[1], scale * v[2])


def _plane_projection(triangle: list[Vector]) -> Vector:
    """The origin's projection onto the plane of a triangle: ``(n . a / |n|^2) n``.

    Its direction comes from the edges' cross product, accurate even when the
    triangle passes within rounding of the origin (where ``sum_i l_i w_i`` has
    lost its direction), so the next support and slab bound stay sharp for two
    parallel faces a hair apart.
    """
    a, b, c = triangle
    normal = _cross(_sub(b, a), _sub(c, a))
    scale = _dot(normal, a) / _dot(normal, normal)
    return (scale * normal[0], scale * normal[1], scale * normal[2])


_PROJECTIONS = {2: _line_projection, 3: _plane_projection}
"""``v`` of a segment or triangle simplex whose closest point is interior."""


def _vector(array: FloatArray) -> Vector:
    return (float(array[0]), float(array[1]), float(array[2]))


def _combine(weights: tuple[float, ...], points: list[FloatArray]) -> FloatArray:
    out = weights[0] * points[0]
    for weight, point in zip(weights[1:], points[1:], strict=True):
        out = out + weight * point
    return out


def _dot(u: Vector, v: Vector) -> float:
    return u[0] * v[0] + u[1] * v[1] + u[2] * v[2]


def _norm(u: Vector) -> float:
    return math.sqrt(_dot(u, u))


def _sub(u: Vector, v: Vector) -> Vector:
    return (u[0] - v[0], u[1] - v[1], u[2] - v[2])


def _cross(u: Vector, v: Vector) -> Vector:
    return (u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0])


# --------------------------------------------------------------------------- sub-distance

Candidate = tuple[tuple[float, ...], tuple[int, ...]]


def _closest(simplex: list[Vector]) -> tuple[tuple[float, ...], tuple[int, ...], bool]:
    """Closest point of the hull of 1 to 4 points to the origin.

    Returns its barycentric weights (``>= 0``, summing to 1), the indices of
    the points they apply to (the smallest face holding the closest point),
    and whether the origin lies inside the (non-degenerate) tetrahedron.
    """
    count = len(simplex)
    if count == 1:
        return (1.0,), (0,), False
    if count == 2:
        return (*_segment(simplex, 0, 1), False)
    if count == 3:
        return (*_triangle(simplex, 0, 1, 2), False)
    return _tetrahedron(simplex)


def _squared_norm(simplex: list[Vector], candidate: Candidate) -> float:
    weights, indices = candidate
    x = y = z = 0.0
    for weight, index in zip(weights, indices, strict=True):
        point = simplex[index]
        x += weight * point[0]
        y += weight * point[1]
        z += weight * point[2]
    return x * x + y * y + z * z


def _best(simplex: list[Vector], candidates: list[Candidate]) -> Candidate:
    """The candidate closest to the origin (the first, of the fewest points, on ties)."""
    return min(candidates, key=lambda candidate: (_squared_norm(simplex, candidate),
                                                  len(candidate[1])))


def _segment(simplex: list[Vector], i: int, j: int) -> Candidate:
    """Closest point of the segment ``[p, q]``: ``p + u (q - p)``, ``u`` clipped to [0, 1]."""
    p, q = simplex[i], simplex[j]
    step = _sub(q, p)
    length2 = _dot(step, step)
    if length2 <= _SEGMENT_DEGENERACY * max(_dot(p, p), _dot(q, q)):
        return ((1.0,), (i,)) if _dot(p, p) <= _dot(q, q) else ((1.0,), (j,))
    u = -_dot(p, step) / length2
    if u <= 0.0:
        return (1.0,), (i,)
    if u >= 1.0:
        return (1.0,), (j,)
    return (1.0 - u, u), (i, j)


def _triangle(simplex: list[Vector], i: int, j: int, k: int) -> Candidate:
    """Closest point of the triangle ``abc``, by signed areas.

    With ``n = (b - a) x (c - a)``, the origin's projection onto the plane has
    barycentric coordinates ``(n . (b x c), n . (c x a), n . (a x b)) / |n|^2``.
    When one is negative the closest point lies on the opposite edge (the best
    of those edges is taken); a flat triangle is the best of its three edges.
    """
    a, b, c = simplex[i], simplex[j], simplex[k]
    ab, ac = _sub(b, a), _sub(c, a)
    normal = _cross(ab, ac)
    area2 = _dot(normal, normal)
    if area2 <= _TRIANGLE_DEGENERACY * _dot(ab, ab) * _dot(ac, ac) or area2 == 0.0:
        return _best(simplex, [_segment(simplex, i, j), _segment(simplex, j, k),
                               _segment(simplex, i, k)])
    la = _dot(normal, _cross(b, c))
    lb = _dot(normal, _cross(c, a))
    lc = _dot(normal, _cross(a, b))
    if la >= 0.0 and lb >= 0.0 and lc >= 0.0:
        total = la + lb + lc
        return (la / total, lb / total, lc / total), (i, j, k)
    edges = []
    if la < 0.0:
        edges.append(_segment(simplex, j, k))
    if lb < 0.0:
        edges.append(_segment(simplex, i, k))
    if lc < 0.0:
        edges.append(_segment(simplex, i, j))
    return _best(simplex, edges)


def _tetrahedron(simplex: list[Vector]) -> tuple[tuple[float, ...], tuple[int, ...], bool]:
    """Closest point of the tetrahedron ``abcd``, by signed volumes.

    The origin's barycentric coordinates are ``vol(o, b, c, d) / vol(a, b, c, d)``
    and so on, ``vol(p, q, r, s) = (q - p) . ((r - p) x (s - p))``.  All
    non-negative: the origin is inside.  Otherwise the closest point lies on
    a face opposite a negative coordinate (the best of those is taken); a
    flat tetrahedron is the best of its four faces.
    """
    a, b, c, d = simplex
    ab, ac, ad = _sub(b, a), _sub(c, a), _sub(d, a)
    volume = _dot(ab, _cross(ac, ad))
    scale = _norm(ab) * _norm(ac) * _norm(ad)
    faces = ((1, 2, 3), (0, 2, 3), (0, 1, 3), (0, 1, 2))  # opposite a, b, c, d
    if abs(volume) <= _TETRAHEDRON_DEGENERACY * scale or volume == 0.0:
        return (*_best(simplex, [_triangle(simplex, *face) for face in faces]), False)
    minus_a = (-a[0], -a[1], -a[2])
    coordinates = (
        _dot(b, _cross(c, d)) / volume,
        _dot(minus_a, _cross(ac, ad)) / volume,
        _dot(ab, _cross(minus_a, ad)) / volume,
        _dot(ab, _cross(ac, minus_a)) / volume,
    )
    if min(coordinates) >= 0.0:
        total = sum(coordinates)
        return tuple(x / total for x in coordinates), (0, 1, 2, 3), True
    visible = [_triangle(simplex, *face) for face, x in zip(faces, coordinates, strict=True)
               if x < 0.0]
    return (*_best(simplex, visible), False)


# --------------------------------------------------------------------------- closed forms


def halfspace_distance(points: ArrayLike, normal: ArrayLike, point: ArrayLike) -> DistanceResult:
    """Distance from the hull of ``points`` to the halfspace ``(x - p) . n <= 0``, exactly.

    A linear function is smallest over a hull at one of its points, so
    ``min_i (x_i - p) . n / |n|`` is the exact minimum of the (signed, linear)
    distance over the hull: it is the ``separation``, and
    ``lower = upper = max(0, separation)``.
    """
    x = np.asarray(points, dtype=float).reshape(-1, 3)
    n = np.asarray(normal, dtype=float)
    n = n / np.linalg.norm(n)
    heights = (x - np.asarray(point, dtype=float)) @ n
    index = int(np.argmin(heights))
    separation = float(heights[index])
    gap = max(separation, 0.0)
    return DistanceResult(
        lower=gap,
        upper=gap,
        witness_a=x[index].copy(),
        witness_b=x[index] - gap * n,
        separation=separation,
        direction=n.copy(),
        iterations=0,
        intersecting=separation <= 0.0,
        tol=0.0,
    )


# --------------------------------------------------------------------------- signed distance


def signed_distance(points: ArrayLike, shape: Any) -> FloatArray:
    """Signed distance of points ``(..., 3)`` to an obstacle shape: shape ``(...)``.

    ``shape`` is a model of :mod:`dsl.models` or a :class:`ConvexShape`.
    Positive outside (the Euclidean distance), negative inside (minus the
    distance to the boundary, the penetration depth):

    * sphere ``|x - c| - r``, box (in body coordinates
      ``|max(|z| - h, 0)| + min(max_k(|z_k| - h_k), 0)``) and halfspace
      ``(x - p) . n``: exact closed forms (:func:`dsl.geometry.obstacle_distance`);
    * polytope: inside, ``max_f (n_f . x - o_f)`` over the hull's facet
      planes (exact); outside, the GJK distance from the point to the hull of
      the vertices (finite termination: exact to rounding, the distance to
      an actual point of the hull);
    * ellipsoid: :func:`ellipsoid_closest` (Eberly's root by monotone Newton
      steps).  Outside, the distance to an actual boundary point, exact to
      rounding.  Inside, minus the depth, exact to about ``1e-10`` of the
      largest semi-axis (points are moved off the symmetry planes by that)
      and ``<= 0``: a penetration is always reported, its depth is not
      certified below that nudge.
    """
    convex = shape if isinstance(shape, ConvexShape) else convex_shape(shape)
    x = np.asarray(points, dtype=float)
    if x.shape[-1:] != (3,):
        raise ValueError(f"points must have shape (..., 3), got {x.shape}")
    flat = x.reshape(-1, 3)
    if convex.kind == "ellipsoid":
        values = _ellipsoid_signed(flat, convex.shape)
    elif convex.kind == "polytope":
        values = _polytope_signed(flat, convex)
    else:
        values = geometry.obstacle_distance(convex.shape, flat) if len(flat) else np.zeros(0)
    return values.reshape(x.shape[:-1])


def _polytope_signed(points: FloatArray, convex: ConvexShape) -> FloatArray:
    values = np.max(points @ convex.normals.T - convex.offsets, axis=1)
    centre = np.mean(np.asarray(convex.shape.vertices, dtype=float), axis=0)
    for index in np.flatnonzero(values > 0.0):
        result = distance(point_support(points[index]), convex.support, tol=POINT_TOLERANCE,
                          direction=points[index] - centre)
        values[index] = max(result.upper, values[index])
    return values


def _ellipsoid_signed(points: FloatArray, shape: Any) -> FloatArray:
    return ellipsoid_closest(points, shape)[0]


def ellipsoid_closest(points: ArrayLike, shape: Any) -> tuple[FloatArray, FloatArray]:
    """Signed distances of points ``(N, 3)`` to an ellipsoid model and their closest points.

    In body coordinates ``y = R^T (x - c)`` the closest boundary point is
    ``q_k = a_k^2 y_k / (t + a_k^2)`` with ``t`` the root on ``(-a_min^2, inf)`` of

        F(t) = sum_k (a_k y_k / (t + a_k^2))^2 - 1

    (Eberly; ``t > 0`` outside, ``t < 0`` inside).  ``F`` is convex and
    decreasing there, so Newton's method started left of the root increases
    monotonically to it: from ``max(0, a_min |y| - a_max^2)`` outside
    (``F(t) + 1 >= a_min^2 |y|^2 / (t + a_max^2)^2``) and from Eberly's
    ``-a_min^2 + a_min |y_min|`` inside.  ``q`` is then scaled onto the surface.
    Outside, ``|y - q|`` is the distance to an actual boundary point: exact to
    rounding and never below the true distance.  Inside, the coordinates are
    first moved off the symmetry planes by ``1e-10`` of the largest semi-axis
    (as :func:`dsl.geometry.ellipsoid_distance` does; on the plane of the
    smallest axis the root leaves the bracket): the depth is exact to about
    that, and the value is ``<= 0``.

    Returns
    -------
    signed, closest
        ``(N,)`` signed distances (negative inside) and ``(N, 3)`` closest
        boundary points in world coordinates.
    """
    x = np.atleast_2d(np.asarray(points, dtype=float))
    rotation = geometry.euler_to_matrix(shape.euler)
    centre = np.asarray(shape.center, dtype=float)
    axes = np.asarray(shape.semi_axes, dtype=float)
    local = (x - centre) @ rotation
    inside = np.sum((local / axes) ** 2, axis=1) <= 1.0
    magnitude = np.abs(local)
    magnitude[inside] = np.maximum(magnitude[inside], 1e-10 * float(axes.max()))
    closest = _ellipsoid_root(magnitude, axes, inside) * np.where(local < 0.0, -1.0, 1.0)
    closest = closest / np.sqrt(np.sum((closest / axes) ** 2, axis=1))[:, None]
    gap = np.linalg.norm(local - closest, axis=1)
    return np.where(inside, -gap, gap), centre + closest @ rotation.T


def _ellipsoid_root(y: FloatArray, axes: FloatArray, inside: NDArray[np.bool_]) -> FloatArray:
    """Closest points ``a^2 y / (t + a^2)`` for ``y >= 0`` (body frame, first octant)."""
    if len(y) == 0:
        return np.zeros((0, 3))
    squares = axes**2
    smallest = int(np.argmin(axes))
    a_min = float(axes[smallest])
    weighted = (axes * y) ** 2
    t = np.where(
        inside,
        -(a_min**2) + a_min * y[:, smallest],
        np.maximum(0.0, a_min * np.linalg.norm(y, axis=1) - float(squares.max())),
    )
    for _ in range(ELLIPSOID_NEWTON_STEPS):
        denominator = t[:, None] + squares
        value = np.sum(weighted / denominator**2, axis=1) - 1.0
        slope = -2.0 * np.sum(weighted / denominator**3, axis=1)
        step = np.maximum(-value / slope, 0.0)
        t = t + step
        if np.all(step <= 1e-15 * (np.abs(t) + float(squares.max()))):
            break
    return squares * y / (t[:, None] + squares)
