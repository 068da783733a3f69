"""Certified clearance of a Bernstein surface from a convex obstacle, by branch and bound.

Mathematics
-----------
The surface is ``r(u, w) = sum_ij C[i, j] B_i^m(u) B_j^n(w)`` on the unit square
(``u = s / L``, ``w = t / T``; the shape convention of
:mod:`compiler.bernstein`).  Its **clearance** from an obstacle ``O`` is

    c = min_{(u, w) in [0, 1]^2} sd_O(r(u, w)),

with ``sd_O`` the signed distance of :func:`solvers.gjk.signed_distance`
(negative inside ``O``).  The algorithm is the one the paper cites (convex
hull of control points, end-point values, de Casteljau subdivision, GJK:
Gilbert, Johnson and Keerthi 1988; Chang et al. 2011), as a branch and bound
over patches, each the restriction of ``r`` to a rectangle, written by de
Casteljau subdivision as a Bernstein surface of the same degrees:

* **lower bound** of a patch (convex hull property: the patch lies in the hull
  ``H`` of its control points, so ``min_patch sd_O >= min_H sd_O``):

  - halfspace: ``min_k (P_k - p) . n`` over the control points ``P_k``, exact
    for ``H`` (``sd_O`` is linear);
  - sphere: ``dist(H, c) - r`` (GJK from the hull to the centre, finite);
  - ellipsoid, box, polytope: the GJK separation of ``H`` and ``O`` (their
    distance when apart), and, for a hull that reaches into ``O``, supporting
    halfspaces of ``O``: ``sd_O(x) >= n . x - h_O(n)`` for every unit ``n``
    (``h_O`` its support function), so
    ``min_H sd_O >= max_n (min_k n . P_k - h_O(n))`` over the facet normals of
    a box or polytope, and over an ellipsoid's normals at the boundary points
    closest to the patch's evaluated points (tight to second order where the
    depth is smooth);

* **upper bound** (end-point values): the four corner control points of a
  patch are points of the surface, as is its centre ``r`` at the middle of
  the rectangle; the smallest ``sd_O`` among them is an attained value.

The patch with the smallest lower bound is halved (de Casteljau at 1/2)
along the parameter in which its control points spread most, until the best
attained value is within ``tol`` of the smallest lower bound of every patch
not yet discarded.  The certified statement is then

    clearance >= lower,   clearance <= upper,   upper - lower <= tol,

and ``(s_unit, t_unit)`` is where ``upper`` is attained.  When ``upper < 0``
the surface penetrates the obstacle (certainly): ``upper`` is the signed
value at a point inside, ``lower`` (``<= upper < 0``) bounds the depth, and
the depth is resolved to ``max(tol, depth_rtol |upper|)`` only (the
constraint fails whatever it is).  The distance is to the shape itself; an
obstacle's margin is the caller's to compare
(``clearance >= Scenario.obstacle_margin(obstacle)``).
"""

from __future__ import annotations

import heapq
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rodplan.compiler import bernstein as bz
from rodplan.dsl import geometry, models
from rodplan.solvers import gjk

__all__ = ["ClearanceResult", "PointsClearance", "points_clearance", "surface_clearance"]

FloatArray = NDArray[np.float64]
Rectangle = tuple[float, float, float, float]
"""``(s0, s1, t0, t1)``: a patch's parameter rectangle in the unit square."""

DEFAULT_MAX_PATCHES = 200_000
"""Patches visited before :func:`surface_clearance` gives up."""
DEFAULT_DEPTH_RTOL = 1e-2
"""Relative resolution of a penetration depth (see :func:`surface_clearance`)."""
GJK_TOLERANCE_FRACTION = 0.25
"""Each patch's GJK bound is converged to this fraction of ``tol``."""


@dataclass(frozen=True)
class ClearanceResult:
    """Certified clearance ``c = min sd_O(r(u, w))`` of a surface from an obstacle.

    ``lower <= c <= upper``; ``upper`` is attained at ``(s_unit, t_unit)`` (that
    is ``s = s_unit L``, ``t = t_unit T``).  When ``converged``,
    ``upper - lower <= tol`` for a clearance ``c >= 0``, and
    ``upper - lower <= max(tol, depth_rtol |upper|)`` for a penetration
    (``upper < 0``); a penetration may also stop unresolved at ``max_patches``
    (``converged`` is then ``False``; the bounds hold all the same).
    ``patches`` counts the patches visited.
    """

    lower: float
    upper: float
    s_unit: float
    t_unit: float
    patches: int
    tol: float
    converged: bool

    @property
    def penetrates(self) -> bool:
        """Whether the surface certainly enters the obstacle (``upper < 0``)."""
        return self.upper < 0.0


@dataclass(frozen=True)
class PointsClearance:
    """The smallest signed distance over a set of points, and which point has it.

    ``index`` indexes the leading axes of the points given (a grid of points
    ``(p, q, 3)`` gives ``(i, j)``).
    """

    value: float
    index: tuple[int, ...]
    point: FloatArray


def _prepared(obstacle: Any) -> gjk.ConvexShape:
    if isinstance(obstacle, gjk.ConvexShape):
        return obstacle
    shape = obstacle.shape if isinstance(obstacle, models.Obstacle) else obstacle
    return gjk.convex_shape(shape)


def points_clearance(points: ArrayLike, obstacle: Any) -> PointsClearance:
    """``min_k sd_O(x_k)`` over points ``(..., 3)`` (a dense cross-check of a surface).

    ``obstacle`` is an ``Obstacle`` (its shape is used, not its margin), a shape
    model or a :class:`~solvers.gjk.ConvexShape`.  For a polytope only the
    points whose facet-plane bound ``max_f (n_f . x - o_f) <= sd_O(x)`` can
    still beat the best value are measured exactly.
    """
    convex = _prepared(obstacle)
    x = np.asarray(points, dtype=float)
    if x.shape[-1:] != (3,) or x.size == 0:
        raise ValueError(f"points must have shape (..., 3) with at least one point, got {x.shape}")
    flat = x.reshape(-1, 3)
    if convex.kind == "polytope":
        flat_index, value = _polytope_minimum(flat, convex)
    else:
        values = gjk.signed_distance(flat, convex)
        flat_index = int(np.argmin(values))
        value = float(values[flat_index])
    index = tuple(int(i) for i in np.unravel_index(flat_index, x.shape[:-1]))
    return PointsClearance(value=value, index=index, point=flat[flat_index].copy())


def _polytope_minimum(points: FloatArray, convex: gjk.ConvexShape) -> tuple[int, float]:
    bounds = np.max(points @ convex.normals.T - convex.offsets, axis=1)
    order = np.argsort(bounds, kind="stable")
    best_index, best_value = int(order[0]), math.inf
    for index in order:
        if bounds[index] >= best_value:
            break
        value = float(gjk.signed_distance(points[index], convex))
        if value < best_value:
            best_index, best_value = int(index), value
    return best_index, best_value


# --------------------------------------------------------------------------- branch and bound


@dataclass(frozen=True)
class _Operators:
    """The de Casteljau halves along s and t and the centre weights, for one degree pair."""

    left_s: FloatArray
    right_s: FloatArray
    left_t: FloatArray
    right_t: FloatArray
    centre_s: FloatArray
    centre_t: FloatArray


def _operators(m: int, n: int) -> _Operators:
    left_s, right_s = bz.halving_matrices(m)
    left_t, right_t = bz.halving_matrices(n)
    return _Operators(left_s, right_s, left_t, right_t, bz.basis(m, [0.5]), bz.basis(n, [0.5]))


def _evaluated_points(patch: FloatArray, rectangle: Rectangle,
                      ops: _Operators) -> tuple[FloatArray, list[tuple[float, float]]]:
    """The patch's corners (control points that lie on the surface) and its centre."""
    s0, s1, t0, t1 = rectangle
    centre = bz.transform_surface(patch, ops.centre_s, ops.centre_t)[0, 0]
    points = np.stack([patch[0, 0], patch[0, -1], patch[-1, 0], patch[-1, -1], centre])
    where = [(s0, t0), (s0, t1), (s1, t0), (s1, t1), (0.5 * (s0 + s1), 0.5 * (t0 + t1))]
    return points, where


def _point_values(points: FloatArray, convex: gjk.ConvexShape,
                  best: float) -> tuple[FloatArray, tuple[FloatArray, FloatArray] | None]:
    """Signed distances of a few points, and (ellipsoid) the normals at their closest points.

    A polytope measures exactly only the points whose facet-plane bound can beat ``best``.
    """
    if convex.kind == "ellipsoid":
        values, closest = gjk.ellipsoid_closest(points, convex.shape)
        return values, _ellipsoid_normals(closest, convex.shape)
    if convex.kind != "polytope":
        return gjk.signed_distance(points, convex), None
    values = np.max(points @ convex.normals.T - convex.offsets, axis=1)
    for index in np.flatnonzero((values > 0.0) & (values < best)):
        values[index] = gjk.signed_distance(points[index], convex)
    return values, None


def _supporting_bound(control: FloatArray, normals: FloatArray, offsets: FloatArray) -> float:
    """``max_f (min_k n_f . P_k - o_f)``: a lower bound of sd_O on the hull of the ``P_k``.

    Valid for unit normals ``n_f`` and ``o_f >= h_O(n_f)``, the support function
    of ``O``: ``sd_O(x) >= n . x - h_O(n)`` for every unit ``n`` (``O`` lies in
    the halfspace ``n . x <= h_O(n)``).
    """
    return float(np.max(np.min(control @ normals.T, axis=0) - offsets))


def _ellipsoid_normals(closest: FloatArray, shape: Any) -> tuple[FloatArray, FloatArray]:
    """Outward unit normals at boundary points of an ellipsoid, and its support values there.

    At a boundary point ``q`` (body coordinates) the normal is along ``q / a^2``;
    ``h(n) = n . c + |a R^T n|``.
    """
    rotation = geometry.euler_to_matrix(shape.euler)
    centre = np.asarray(shape.center, dtype=float)
    axes = np.asarray(shape.semi_axes, dtype=float)
    local = (closest - centre) @ rotation / axes**2
    normals = local @ rotation.T
    normals = normals / np.linalg.norm(normals, axis=1)[:, None]
    offsets = normals @ centre + np.linalg.norm((normals @ rotation) * axes, axis=1)
    return normals, offsets


def _patch_lower(
    control: FloatArray,
    convex: gjk.ConvexShape,
    tol: float,
    cutoff: float,
    direction: FloatArray | None,
    planes: tuple[FloatArray, FloatArray] | None,
) -> tuple[float, FloatArray | None]:
    """A lower bound of sd_O over the hull of a patch's control points ``(K, 3)``.

    ``planes`` are extra supporting planes (normals, support values) of a
    curved obstacle, used when GJK does not separate the hull from it.
    """
    kind = convex.kind
    if kind == "halfspace":
        return _supporting_bound(control, convex.normals, convex.offsets), None
    hull = gjk.points_support(control)
    if kind == "sphere":
        shape = convex.shape
        radius = float(shape.radius)
        result = gjk.distance(hull, gjk.point_support(shape.center), tol=tol,
                              direction=direction, cutoff=cutoff + radius)
        return result.lower - radius, result.direction
    result = gjk.distance(hull, convex.support, tol=tol, direction=direction, cutoff=cutoff)
    lower = result.separation
    if result.lower <= 0.0:
        if convex.normals is not None:
            planes = (convex.normals, convex.offsets)
        if planes is not None:
            lower = max(lower, _supporting_bound(control, *planes))
    return lower, result.direction


def sphere_clearance(C: ArrayLike, center: ArrayLike, radius: float,
                     tol: float = 1e-6, max_patches: int = DEFAULT_MAX_PATCHES) -> ClearanceResult:
    """Certified clearance of a Bernstein surface from a sphere, from the exact polynomial.

    ``q(u, w) = ||r(u, w) - c||^2`` is a Bernstein surface of twice the degrees (the
    paper's product property), so its minimum is found by the branch and bound of
    :func:`compiler.bernstein.surface_minimum` (convex hull and end-point values) with no
    GJK at all, and the clearance is ``sqrt(min q) - radius`` (``sqrt`` is increasing, so
    the enclosure carries over).  The squared tolerance ``2 max(radius, sqrt(q_hull)) tol``
    (``q_hull`` the least control point of q, below its minimum) gives the clearance to
    ``tol`` wherever the surface is outside the sphere (``sqrt(q) >= radius`` there, and
    ``d sqrt(q) = dq / (2 sqrt(q))``), however far it is.  Measured on the replans of
    Case 1 (the ``bench/replan.py`` case): about a tenth of :func:`surface_clearance`'s
    time.
    """
    surface = np.asarray(C, dtype=float)
    if surface.ndim != 3 or surface.shape[2] != 3 or not np.all(np.isfinite(surface)):
        raise ValueError("sphere_clearance needs finite control points (m+1, n+1, 3)")
    squared = bz.squared_norm_surface(surface - np.asarray(center, dtype=float))
    # the hull's least control point is below min q, so this gap keeps sqrt(q)'s width
    # within tol at any distance (a fixed 2 radius tol is finer than the doubles of a
    # squared distance far away: the search would never end)
    floor = math.sqrt(max(float(squared.min()), 0.0))
    gap = 2.0 * max(float(radius), floor, 1e-12) * tol
    lower, upper, (s_unit, t_unit), visited = bz.surface_minimum(squared, gap, max_patches)
    return ClearanceResult(math.sqrt(max(lower, 0.0)) - radius,
                           math.sqrt(max(upper, 0.0)) - radius, s_unit, t_unit, visited, tol,
                           True)


def surface_clearance(
    C: ArrayLike,
    obstacle: Any,
    tol: float = 1e-6,
    max_patches: int = DEFAULT_MAX_PATCHES,
    depth_rtol: float = DEFAULT_DEPTH_RTOL,
) -> ClearanceResult:
    """Certified minimum signed distance from a Bernstein surface to a convex obstacle.

    Parameters
    ----------
    C
        Control points ``(m+1, n+1, 3)`` over the unit square (``u = s / L``,
        ``w = t / T``).
    obstacle
        An ``Obstacle`` of :mod:`dsl.models` (its shape; the margin is not
        applied), a shape model, or a :class:`~solvers.gjk.ConvexShape`.
    tol
        Absolute (metres): the width ``upper - lower`` to reach.
    max_patches
        Patches to visit at most.  Without a proven penetration, running out
        raises :class:`~compiler.bernstein.NotDecided` (never an unproven bound); with one
        (``upper < 0``), the valid bounds found so far are returned
        (``converged`` is then ``False``).
    depth_rtol
        Once the surface is proven to penetrate (``upper < 0``), the width to
        reach is ``max(tol, depth_rtol |upper|)``: the constraint fails
        whatever the depth, and inside a box, polytope or ellipsoid the
        bounds tighten only linearly with the patch size where two faces are
        equally deep, so resolving a depth to ``tol`` could take millions of
        patches.

    Returns
    -------
    ClearanceResult
        ``lower <= min_{u, w} sd_O(r(u, w)) <= upper`` and where ``upper`` is.
    """
    surface = np.asarray(C, dtype=float)
    if surface.ndim != 3 or surface.shape[2] != 3 or min(surface.shape[:2]) < 1:
        raise ValueError(f"a position surface has shape (m+1, n+1, 3), got {surface.shape}")
    if not np.all(np.isfinite(surface)):
        raise ValueError("surface_clearance needs finite control points")
    if not tol > 0.0:
        raise ValueError(f"tol must be > 0, got {tol}")
    if not depth_rtol >= 0.0:
        raise ValueError(f"depth_rtol must be >= 0, got {depth_rtol}")
    convex = _prepared(obstacle)
    m, n = surface.shape[0] - 1, surface.shape[1] - 1
    ops = _operators(m, n)
    gjk_tol = GJK_TOLERANCE_FRACTION * tol

    best_value, best_point = math.inf, (0.0, 0.0)
    pruned_lower = math.inf
    counter = 0
    heap: list[tuple[float, int, FloatArray, Rectangle, FloatArray | None]] = []

    def width() -> float:
        """The gap to reach: it only grows as the best value falls (pruning stays valid)."""
        return max(tol, -depth_rtol * best_value)

    def visit(patch: FloatArray, rectangle: Rectangle, direction: FloatArray | None) -> None:
        nonlocal best_value, best_point, pruned_lower, counter
        points, where = _evaluated_points(patch, rectangle, ops)
        values, planes = _point_values(points, convex, best_value)
        k = int(np.argmin(values))
        if values[k] < best_value:
            best_value, best_point = float(values[k]), where[k]
        lower, direction = _patch_lower(patch.reshape(-1, 3), convex, gjk_tol,
                                        best_value - width(), direction, planes)
        if lower >= best_value - width():
            pruned_lower = min(pruned_lower, lower)
            return
        counter += 1
        heapq.heappush(heap, (lower, counter, patch, rectangle, direction))

    visit(surface, (0.0, 1.0, 0.0, 1.0), None)
    visited = 1
    converged = True
    while heap:
        lower, _, patch, (s0, s1, t0, t1), direction = heap[0]
        if lower >= best_value - width():
            heapq.heappop(heap)
            pruned_lower = min(pruned_lower, lower)
            continue
        if visited >= max_patches:
            if best_value < 0.0:
                converged = False
                break
            raise bz.NotDecided(
                f"surface_clearance did not reach tol={tol:g} within {max_patches} patches "
                f"(gap {best_value - lower:.3g}); raise max_patches or tol"
            )
        heapq.heappop(heap)
        spread_s = np.linalg.norm(np.diff(patch, axis=0), axis=2).max() if m > 0 else 0.0
        spread_t = np.linalg.norm(np.diff(patch, axis=1), axis=2).max() if n > 0 else 0.0
        if spread_s >= spread_t:
            middle = 0.5 * (s0 + s1)
            visit(bz.transform_surface(patch, ops.left_s, None), (s0, middle, t0, t1), direction)
            visit(bz.transform_surface(patch, ops.right_s, None), (middle, s1, t0, t1), direction)
        else:
            middle = 0.5 * (t0 + t1)
            visit(bz.transform_surface(patch, None, ops.left_t), (s0, s1, t0, middle), direction)
            visit(bz.transform_surface(patch, None, ops.right_t), (s0, s1, middle, t1), direction)
        visited += 2
    open_lower = min((entry[0] for entry in heap), default=math.inf)
    lower_bound = min(pruned_lower, open_lower, best_value)
    return ClearanceResult(
        lower=float(lower_bound),
        upper=float(best_value),
        s_unit=float(best_point[0]),
        t_unit=float(best_point[1]),
        patches=visited,
        tol=tol,
        converged=converged,
    )
