"""Surface-to-obstacle clearance against dense sampling with local refinement.

The reference minimum of ``sd_O(r(u, w))`` is the best of a 201 x 201 grid,
polished by a pattern search (9 x 9 grids, clipped to the unit square)
from the two best samples; signed distances are pointwise closed forms
(:mod:`dsl.geometry`; an ellipsoid's by its Newton root), not GJK bounds.
The reference is the value of an actual surface point, so it is never below
the true minimum: ``lower <= reference`` must hold, and
``upper <= reference + tol``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from rodplan.compiler import bernstein as bz
from rodplan.dsl import geometry
from rodplan.dsl.models import Box, Ellipsoid, Halfspace, Obstacle, Polytope, Sphere
from rodplan.solvers import gjk
from rodplan.solvers.clearance import DEFAULT_DEPTH_RTOL, points_clearance, surface_clearance

TOL = 1e-6
DEPTH_RTOL = DEFAULT_DEPTH_RTOL
SLACK = 1e-9


# --------------------------------------------------------------------------- references


def surface_points(C, uw):
    """r(u_k, w_k) at scattered parameters ``uw`` (K, 2)."""
    m, n = C.shape[0] - 1, C.shape[1] - 1
    return np.einsum("ki,ijc,kj->kc", bz.basis(m, uw[:, 0]), C, bz.basis(n, uw[:, 1]))


def signed_function(shape):
    """Signed distance by dsl.geometry (a polytope's facets computed once).

    An ellipsoid's comes from the Newton root of ``gjk.ellipsoid_closest`` (pointwise, no
    GJK; test_gjk checks it against Eberly's bisection in dsl.geometry), ten times faster.
    """
    if shape.kind == "ellipsoid":
        return lambda points: gjk.ellipsoid_closest(points, shape)[0]
    if shape.kind != "polytope":
        return lambda points: geometry.obstacle_distance(shape, points)
    normals, offsets, polygons = geometry.polytope_facets(shape.vertices)
    faces = [(polygon[0], polygon[k], polygon[k + 1])
             for polygon in polygons for k in range(1, len(polygon) - 1)]

    def signed(points):
        depth = np.max(points @ normals.T - offsets, axis=1)
        outside = np.minimum.reduce([geometry.point_triangle_distance(points, *face)
                                     for face in faces])
        return np.where(depth <= 0.0, depth, outside)

    return signed


def zoom_minimum(function, start, half_width, rounds=200, points=9):
    """Pattern search on shrinking 9 x 9 grids clipped to the unit square: (value, (u, w)).

    The grid moves to its best point; it shrinks by half only when the centre is best,
    so the search can travel along a valley (a ridge of the distance) before closing in.
    """
    best = np.asarray(start, dtype=float)
    width = float(half_width)
    offsets = np.stack(np.meshgrid(np.linspace(-1, 1, points), np.linspace(-1, 1, points)),
                       axis=-1).reshape(-1, 2)
    value = float(function(best[None])[0])
    for _ in range(rounds):
        trial = np.clip(best + offsets * width, 0.0, 1.0)
        values = function(trial)
        k = int(np.argmin(values))
        if values[k] < value:
            best, value = trial[k], float(values[k])
        else:
            width /= 2.0
        if width < 1e-13:
            break
    return value, best


def reference_minimum(C, shape, samples=201):
    """Dense grid, then pattern-search polishing from the two best samples: (value, (u, w))."""
    signed = signed_function(shape)
    u = np.linspace(0.0, 1.0, samples)
    grid = bz.evaluate_surface(C, u, u).reshape(-1, 3)
    values = signed(grid)
    best = np.argsort(values)[:2]
    starts = np.column_stack([u[best // samples], u[best % samples]])

    def function(uw):
        return signed(surface_points(C, uw))

    return min((zoom_minimum(function, start, 2.0 / (samples - 1)) for start in starts),
               key=lambda pair: pair[0])


def check_clearance(result, C, shape, tol=TOL):
    """lower <= reference, upper <= reference + width (tol, or 1 % of a penetration depth)."""
    reference, _ = reference_minimum(C, shape)
    width = max(tol, DEPTH_RTOL * -result.upper)
    assert result.lower <= reference + SLACK, (result, reference)
    assert result.upper <= reference + width, (result, reference)
    assert reference <= result.upper + SLACK, (result, reference)  # the reference is good
    assert result.lower <= result.upper
    assert result.converged
    at = surface_points(C, np.array([[result.s_unit, result.t_unit]]))
    assert float(gjk.signed_distance(at, shape)[0]) == pytest.approx(result.upper, abs=1e-12)
    return reference


# --------------------------------------------------------------------------- surfaces


def random_surface(rng, degree=None, scale=1.0):
    """A wavy sheet over [0, 1]^2 in the plane z = 0, of random degrees."""
    m, n = degree if degree is not None else rng.integers(2, 7, size=2)
    u, w = np.meshgrid(np.linspace(0, 1, m + 1), np.linspace(0, 1, n + 1), indexing="ij")
    C = np.stack([u, w, np.zeros_like(u)], axis=-1) + rng.normal(size=(m + 1, n + 1, 3)) * 0.15
    return scale * C


def random_obstacle(kind, rng):
    """An obstacle about 0.2 to 0.6 above the middle of the sheet."""
    centre = np.array([0.5, 0.5, 0.0]) + rng.uniform(-0.3, 0.3, 3) + [0, 0, 0.8]
    euler = tuple(rng.uniform(-math.pi, math.pi, 3))
    if kind == "sphere":
        return Sphere(center=tuple(centre), radius=rng.uniform(0.1, 0.4))
    if kind == "ellipsoid":
        return Ellipsoid(center=tuple(centre), semi_axes=tuple(rng.uniform(0.1, 0.4, 3)),
                         euler=euler)
    if kind == "box":
        return Box(center=tuple(centre), size=tuple(rng.uniform(0.2, 0.6, 3)), euler=euler)
    if kind == "polytope":
        return Polytope(vertices=[tuple(v) for v in centre + rng.normal(size=(8, 3)) * 0.2])
    return Halfspace(normal=tuple(rng.normal(size=3) * 0.2 + [0, 0, -1]), point=tuple(centre))


def polynomial_surface(function, degree):
    """Control points of a polynomial surface of at most ``degree``, exactly (interpolation)."""
    m, n = degree
    u, w = np.linspace(0, 1, m + 1), np.linspace(0, 1, n + 1)
    values = function(*np.meshgrid(u, w, indexing="ij"))
    inverse_s, inverse_t = np.linalg.inv(bz.basis(m, u)), np.linalg.inv(bz.basis(n, w))
    return bz.transform_surface(values, inverse_s, inverse_t)


def bowl(depth=0.0):
    """z = (u - 1/2)^2 + (w - 1/2)^2 - depth: lowest at the centre, degree (4, 5) (elevated)."""
    return polynomial_surface(
        lambda u, w: np.stack([u, w, (u - 0.5) ** 2 + (w - 0.5) ** 2 - depth], axis=-1), (4, 5))


def shapes_below():
    """Every shape, each with its highest point exactly at (1/2, 1/2, 0)."""
    return {
        "sphere": Sphere(center=(0.5, 0.5, -1.0), radius=1.0),
        "ellipsoid": Ellipsoid(center=(0.5, 0.5, -0.3), semi_axes=(0.6, 0.4, 0.3)),
        "box": Box(center=(0.5, 0.5, -0.25), size=(0.7, 0.9, 0.5)),
        "polytope": Polytope(vertices=[(0.5, 0.5, 0.0), (0.0, 0.0, -1.0), (1.2, 0.0, -1.0),
                                       (0.5, 1.2, -1.0), (0.4, 0.3, -0.8)]),
        "halfspace": Halfspace(normal=(0, 0, 1), point=(0, 0, 0)),
    }


KINDS = ("sphere", "ellipsoid", "box", "polytope", "halfspace")


# --------------------------------------------------------------------------- tests


@pytest.mark.parametrize("kind", KINDS)
def test_clearance_of_random_surfaces_matches_dense_sampling(kind):
    rng = np.random.default_rng([KINDS.index(kind), 1])
    for _ in range(3):
        C = random_surface(rng)
        shape = random_obstacle(kind, rng)
        result = surface_clearance(C, shape, tol=TOL)
        check_clearance(result, C, shape)


@pytest.mark.parametrize("kind", KINDS)
def test_a_surface_touching_each_shape_has_clearance_zero(kind):
    shape = shapes_below()[kind]
    result = surface_clearance(bowl(), shape, tol=TOL)
    assert result.lower <= SLACK, result
    assert -SLACK <= result.upper <= TOL, result
    assert result.converged
    if kind == "ellipsoid":
        # at an exact touch an ellipsoid's depth is exact to about 1e-10 of its largest
        # axis (gjk.ellipsoid_closest): rounding may put the point that far inside, so
        # ``penetrates`` may hold by no more than twice that (seen: -8.5e-11 on one
        # machine, 0 on another)
        assert not result.penetrates or result.upper >= -2e-10 * max(shape.semi_axes)
    else:
        assert not result.penetrates
    assert abs(result.s_unit - 0.5) <= 2e-3
    assert abs(result.t_unit - 0.5) <= 2e-3
    check_clearance(result, bowl(), shape)


@pytest.mark.parametrize("kind", ["sphere", "box", "polytope", "halfspace"])
def test_a_penetrating_surface_reports_its_depth(kind):
    """The bowl lowered 0.05 into each shape: the deepest point is the bottom, at -0.05.

    (The polytope's top is a vertex, so there the depth is smaller than 0.05.)
    """
    C = bowl(depth=0.05)
    shape = shapes_below()[kind]
    result = surface_clearance(C, shape, tol=TOL)
    assert result.penetrates
    assert result.converged
    reference = check_clearance(result, C, shape)
    if kind != "polytope":
        assert reference == pytest.approx(-0.05, abs=1e-9)


@pytest.mark.parametrize("kind", KINDS)
def test_a_random_surface_through_each_shape_penetrates(kind):
    """Each shape sits 0.1 above the middle of a sheet that crosses it: resolved to 1 %."""
    rng = np.random.default_rng([KINDS.index(kind), 3])
    C = random_surface(rng, degree=(6, 6))
    middle = bz.evaluate_surface(C, [0.5], [0.5])[0, 0]
    shape = through(random_obstacle(kind, rng), middle + np.array([0.0, 0.0, 0.1]), rng)
    result = surface_clearance(C, shape, tol=TOL)
    assert result.penetrates
    assert result.converged
    assert result.upper - result.lower <= DEPTH_RTOL * -result.upper
    check_clearance(result, C, shape)


def through(shape, point, rng):
    """The shape moved so that its centre (a polytope: a point inside) is ``point``."""
    if shape.kind == "polytope":
        return Polytope(vertices=[tuple(point + rng.normal(size=3) * 0.25) for _ in range(8)])
    if shape.kind == "halfspace":
        return shape.model_copy(update={"point": tuple(point)})
    return shape.model_copy(update={"center": tuple(point)})


def test_an_unresolved_penetration_returns_its_bounds_instead_of_raising():
    """A box crossed by a sheet nearly parallel to a face: the depth along a long ridge."""
    rng = np.random.default_rng(0)
    C = random_surface(rng, degree=(6, 6))
    middle = bz.evaluate_surface(C, [0.5], [0.5])[0, 0]
    shape = through(random_obstacle("box", rng), middle + np.array([0.0, 0.0, 0.1]), rng)
    result = surface_clearance(C, shape, tol=TOL, max_patches=301, depth_rtol=0.0)
    assert result.penetrates
    assert not result.converged
    assert result.patches == 301
    reference, _ = reference_minimum(C, shape)
    assert result.lower <= reference + SLACK
    assert reference <= result.upper + SLACK
    resolved = surface_clearance(C, shape, tol=TOL)
    assert resolved.converged
    assert resolved.lower <= reference + SLACK


def test_small_scale_like_the_papers_case_1():
    """Centimetre obstacles and a 0.24 m rod: tol 1e-6 is then relative 3e-5."""
    rng = np.random.default_rng(4)
    for kind in KINDS:
        C = random_surface(rng, degree=(6, 6), scale=0.25)
        big = random_obstacle(kind, rng)
        shape = big.model_copy(update=_scaled(big, 0.25))
        result = surface_clearance(C, shape, tol=TOL)
        check_clearance(result, C, shape)


def _scaled(shape, factor):
    if shape.kind == "polytope":
        return {"vertices": [tuple(factor * np.asarray(v)) for v in shape.vertices]}
    if shape.kind == "halfspace":
        return {"point": tuple(factor * np.asarray(shape.point))}
    update = {"center": tuple(factor * np.asarray(shape.center))}
    for key in ("radius", "semi_axes", "size"):
        if hasattr(shape, key):
            value = getattr(shape, key)
            update[key] = factor * value if key == "radius" else tuple(factor * np.asarray(value))
    return update


def test_an_obstacle_model_gives_its_shapes_clearance_and_ignores_its_margin():
    rng = np.random.default_rng(5)
    C = random_surface(rng, degree=(3, 4))
    sphere = random_obstacle("sphere", rng)
    with_margin = surface_clearance(C, Obstacle(sphere=sphere, margin=0.05), tol=TOL)
    assert with_margin == surface_clearance(C, sphere, tol=TOL)
    assert surface_clearance(C, gjk.convex_shape(sphere), tol=TOL) == with_margin


def test_unproven_clearance_raises_and_inputs_are_checked():
    rng = np.random.default_rng(6)
    C = random_surface(rng, degree=(6, 6))
    shape = random_obstacle("ellipsoid", rng)
    with pytest.raises(RuntimeError, match="max_patches"):
        surface_clearance(C, shape, tol=1e-9, max_patches=3)
    with pytest.raises(ValueError, match=r"\(m\+1, n\+1, 3\)"):
        surface_clearance(C[..., :2], shape)
    bad = C.copy()
    bad[1, 1, 0] = np.nan
    with pytest.raises(ValueError, match="finite"):
        surface_clearance(bad, shape)
    with pytest.raises(ValueError, match="tol"):
        surface_clearance(C, shape, tol=0.0)
    with pytest.raises(ValueError, match="depth_rtol"):
        surface_clearance(C, shape, depth_rtol=-1.0)


@pytest.mark.parametrize("kind", KINDS)
def test_points_clearance_is_the_smallest_signed_distance(kind):
    rng = np.random.default_rng([KINDS.index(kind), 7])
    C = random_surface(rng, degree=(4, 4))
    shape = random_obstacle(kind, rng)
    u = np.linspace(0.0, 1.0, 61)
    grid = bz.evaluate_surface(C, u, u)
    found = points_clearance(grid, shape)
    values = signed_function(shape)(grid.reshape(-1, 3)).reshape(61, 61)
    assert found.value == pytest.approx(values.min(), abs=1e-10)
    assert values[found.index] == pytest.approx(values.min(), abs=1e-10)
    np.testing.assert_array_equal(found.point, grid[found.index])
    result = surface_clearance(C, shape, tol=TOL)
    assert result.lower <= found.value + SLACK


def test_the_exact_sphere_clearance_agrees_with_the_gjk_search_and_dense_sampling():
    """sphere_clearance (the polynomial ||r - c||^2, no GJK) encloses the dense reference
    as surface_clearance does, for surfaces clear of, touching and through a sphere."""
    from rodplan.solvers.clearance import sphere_clearance

    rng = np.random.default_rng(11)
    cases = [(random_surface(rng), random_obstacle("sphere", rng)) for _ in range(4)]
    touching = shapes_below()["sphere"]
    cases += [(bowl(), touching), (bowl(depth=0.05), touching)]
    for C, shape in cases:
        exact = sphere_clearance(C, shape.center, shape.radius, tol=TOL)
        reference = check_clearance(exact, C, shape)
        searched = surface_clearance(C, shape, tol=TOL)
        assert exact.lower <= searched.upper + SLACK
        assert searched.lower <= exact.upper + SLACK
        if reference >= 0:
            assert exact.upper - exact.lower <= TOL + SLACK
    assert sphere_clearance(bowl(), touching.center, touching.radius).upper <= TOL


def test_the_exact_sphere_clearance_of_a_far_surface_ends_at_its_tolerance():
    """10 km from a 1 mm ball the squared distance is 1e8: a tolerance fixed on the squares
    (2 radius tol) is below its doubles' spacing and the search never ends; scaled with
    the distance it ends at once, to tol in metres."""
    from rodplan.solvers.clearance import sphere_clearance

    C = random_surface(np.random.default_rng(5))
    center = np.array([1e4, 0.0, 0.0])
    found = sphere_clearance(C, center, 1e-3, tol=TOL, max_patches=2000)
    grid = np.linspace(0, 1, 101)
    points = bz.evaluate_surface(C, grid, grid).reshape(-1, 3)
    dense = float(np.linalg.norm(points - center, axis=1).min()) - 1e-3
    assert found.lower <= dense + SLACK
    assert found.upper - found.lower <= TOL
    assert found.patches < 2000
