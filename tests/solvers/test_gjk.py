"""GJK distances and signed distances against references that do not use GJK.

References
----------
* Constructed pairs: ``B`` is moved so that the supporting planes of ``A`` and
  ``B`` with normal ``d`` are ``gap`` apart and their support points face each
  other: then ``dist(A, B) = gap`` exactly (the slab separates, the two support
  points are ``gap`` apart).  Every pair of shapes, touching (``gap = 0``),
  nearly touching and apart.
* Random pairs separated by a random slab: sphere to anything in closed form
  (``sd_B(c) - r``); polytope or box to polytope or box by brute force over
  features (every vertex against every triangle of vertex triples, every
  segment of vertex pairs against every other); ellipsoid to anything by dense
  sampling of its surface and a zoom search, the value of an actual point.
* Overlapping pairs (``B``'s centre at a point of ``A``): distance 0.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from rodplan.dsl import geometry
from rodplan.dsl.models import Box, Ellipsoid, Halfspace, Obstacle, Polytope, Sphere
from rodplan.solvers import gjk

KINDS = ("sphere", "ellipsoid", "box", "polytope")
TOL = 1e-9
SLACK = 1e-9


def random_shape(kind: str, rng: np.random.Generator, center=None):
    c = rng.normal(size=3) if center is None else np.asarray(center, dtype=float)
    euler = tuple(rng.uniform(-math.pi, math.pi, 3))
    if kind == "sphere":
        return Sphere(center=tuple(c), radius=rng.uniform(0.2, 1.5))
    if kind == "ellipsoid":
        return Ellipsoid(center=tuple(c), semi_axes=tuple(rng.uniform(0.2, 2.0, 3)), euler=euler)
    if kind == "box":
        return Box(center=tuple(c), size=tuple(rng.uniform(0.2, 2.0, 3)), euler=euler)
    vertices = c + rng.normal(size=(int(rng.integers(4, 11)), 3))
    return Polytope(vertices=[tuple(v) for v in vertices])


def shifted(shape, offset):
    offset = np.asarray(offset, dtype=float)
    if shape.kind == "polytope":
        return Polytope(vertices=[tuple(np.asarray(v) + offset) for v in shape.vertices])
    return shape.model_copy(update={"center": tuple(np.asarray(shape.center) + offset)})


def unit_vector(rng):
    d = rng.normal(size=3)
    return d / np.linalg.norm(d)


def vertices(shape) -> np.ndarray:
    """The corners of a box or the vertices of a polytope."""
    if shape.kind == "polytope":
        return np.asarray(shape.vertices, dtype=float)
    corners = np.array(list(itertools.product((-0.5, 0.5), repeat=3))) * np.asarray(shape.size)
    return shape.center + corners @ geometry.euler_to_matrix(shape.euler).T


def separated_by(shape_a, shape_b, direction, gap):
    """``shape_b`` moved along ``direction`` so that the slab between the two is ``gap`` wide."""
    a = gjk.shape_support(shape_a)(direction)
    b = gjk.shape_support(shape_b)(-direction)
    return shifted(shape_b, a - b + gap * direction)


def check_bounds(result, reference, tol=TOL):
    assert result.lower <= reference + SLACK, (result, reference)
    assert result.upper >= reference - SLACK, (result, reference)
    assert result.upper - result.lower <= tol, result
    np.testing.assert_allclose(np.linalg.norm(result.witness_a - result.witness_b), result.upper,
                               atol=1e-12)


# --------------------------------------------------------------------------- references


def zoom_minimum(function, start, half_width, low, high, rounds=45, points=9):
    """Minimize ``function`` (vectorized over ``(N, 2)``) near ``start`` by shrinking grids."""
    best = np.asarray(start, dtype=float)
    width = np.asarray(half_width, dtype=float)
    offsets = np.stack(np.meshgrid(np.linspace(-1, 1, points), np.linspace(-1, 1, points)),
                       axis=-1).reshape(-1, 2)
    value = float(function(best[None])[0])
    for _ in range(rounds):
        trial = np.clip(best + offsets * width, low, high)
        values = function(trial)
        k = int(np.argmin(values))
        if values[k] <= value:
            best, value = trial[k], float(values[k])
        width = width / 2.0
    return value


def ellipsoid_points(shape, angles):
    theta, phi = angles[:, 0], angles[:, 1]
    unit = np.stack([np.sin(theta) * np.cos(phi), np.sin(theta) * np.sin(phi), np.cos(theta)], 1)
    local = unit * np.asarray(shape.semi_axes)
    return shape.center + local @ geometry.euler_to_matrix(shape.euler).T


def exact_signed(shape, points):
    """Signed distances by :mod:`dsl.geometry` (ellipsoid: by the Newton root of gjk)."""
    if shape.kind == "ellipsoid":
        return gjk.signed_distance(points, shape)
    if shape.kind == "polytope":
        return polytope_signed(shape)(points)
    return geometry.obstacle_distance(shape, points)


def polytope_signed(shape):
    """geometry.polytope_distance with the facets computed once: planes inside, triangles out."""
    normals, offsets, polygons = geometry.polytope_facets(shape.vertices)
    faces = [(polygon[0], polygon[k], polygon[k + 1])
             for polygon in polygons for k in range(1, len(polygon) - 1)]

    def signed(points):
        points = np.atleast_2d(np.asarray(points, dtype=float))
        depth = np.max(points @ normals.T - offsets, axis=1)
        outside = np.minimum.reduce([geometry.point_triangle_distance(points, *face)
                                     for face in faces])
        return np.where(depth <= 0.0, depth, outside)

    return signed


def ellipsoid_minimum(ellipsoid, function) -> float:
    """min of ``function`` (vectorized over points) on the ellipsoid's surface: grid, then zoom."""
    theta, phi = np.meshgrid(np.linspace(0, math.pi, 41), np.linspace(-math.pi, math.pi, 81))
    grid = np.stack([theta.ravel(), phi.ravel()], axis=1)

    def on_surface(angles):
        return function(ellipsoid_points(ellipsoid, angles))

    values = on_surface(grid)
    starts = grid[np.argsort(values)[:2]]
    step = np.array([math.pi / 40, 2 * math.pi / 80]) * 2
    return min(zoom_minimum(on_surface, start, step, [0, -4 * math.pi], [math.pi, 4 * math.pi])
               for start in starts)


def ellipsoid_reference(ellipsoid, other) -> float:
    """min over the ellipsoid's surface of sd_other: the distance when the two are apart."""
    signed = polytope_signed(other) if other.kind == "polytope" else (
        lambda points: exact_signed(other, points))
    return ellipsoid_minimum(ellipsoid, signed)


def segment_pair_distances(p0, p1, q0, q1):
    """Distances between segments ``[p0_k, p1_k]`` and ``[q0_k, q1_k]`` (arrays (K, 3))."""
    d1, d2, r = p1 - p0, q1 - q0, p0 - q0
    a, e, b = np.sum(d1 * d1, 1), np.sum(d2 * d2, 1), np.sum(d1 * d2, 1)
    c, f = np.sum(d1 * r, 1), np.sum(d2 * r, 1)
    det = a * e - b * b
    ok = det > 1e-12 * a * e
    s = np.where(ok, (b * f - c * e) / np.where(ok, det, 1.0), -1.0)
    t = np.where(ok, (a * f - b * c) / np.where(ok, det, 1.0), -1.0)
    inside = ok & (s >= 0) & (s <= 1) & (t >= 0) & (t <= 1)
    interior = np.linalg.norm(p0 + s[:, None] * d1 - q0 - t[:, None] * d2, axis=1)
    ends = [point_segment(p0, q0, q1), point_segment(p1, q0, q1),
            point_segment(q0, p0, p1), point_segment(q1, p0, p1)]
    return np.minimum(np.where(inside, interior, np.inf), np.minimum.reduce(ends))


def point_segment(x, p, q):
    step = q - p
    u = np.clip(np.sum((x - p) * step, 1) / np.maximum(np.sum(step * step, 1), 1e-300), 0, 1)
    return np.linalg.norm(x - p - u[:, None] * step, axis=1)


def triangles(points):
    out = []
    for i, j, k in itertools.combinations(range(len(points)), 3):
        a, b, c = points[i], points[j], points[k]
        if np.linalg.norm(np.cross(b - a, c - a)) > 1e-9:
            out.append((a, b, c))
    return out


def polyhedra_reference(points_a, points_b) -> float:
    """Distance of two disjoint hulls: the closest features (vertex-triangle, edge-edge)."""
    best = math.inf
    for a, b, c in triangles(points_b):
        best = min(best, float(geometry.point_triangle_distance(points_a, a, b, c).min()))
    for a, b, c in triangles(points_a):
        best = min(best, float(geometry.point_triangle_distance(points_b, a, b, c).min()))
    pairs_a = np.array(list(itertools.combinations(range(len(points_a)), 2)))
    pairs_b = np.array(list(itertools.combinations(range(len(points_b)), 2)))
    ia, ib = np.repeat(pairs_a, len(pairs_b), 0), np.tile(pairs_b, (len(pairs_a), 1))
    segments = segment_pair_distances(points_a[ia[:, 0]], points_a[ia[:, 1]],
                                      points_b[ib[:, 0]], points_b[ib[:, 1]])
    return min(best, float(segments.min()))


def brute_force_distance(shape_a, shape_b) -> float:
    """A reference distance of two disjoint shapes, without GJK."""
    if shape_a.kind == "sphere":
        return max(0.0, float(exact_signed(shape_b, [shape_a.center])[0]) - shape_a.radius)
    if shape_b.kind == "sphere":
        return brute_force_distance(shape_b, shape_a)
    if shape_a.kind == "ellipsoid":
        return max(0.0, ellipsoid_reference(shape_a, shape_b))
    if shape_b.kind == "ellipsoid":
        return max(0.0, ellipsoid_reference(shape_b, shape_a))
    return polyhedra_reference(vertices(shape_a), vertices(shape_b))


# --------------------------------------------------------------------------- GJK distance


@pytest.mark.parametrize(("kind_a", "kind_b"), list(itertools.product(KINDS, KINDS)))
def test_distance_of_constructed_pairs_is_the_gap(kind_a, kind_b):
    rng = np.random.default_rng([KINDS.index(kind_a), KINDS.index(kind_b), 1])
    for gap in [0.0, 1e-12, 1e-7, 1e-3, *rng.uniform(0.01, 3.0, 16)]:
        a = random_shape(kind_a, rng)
        direction = unit_vector(rng)
        b = separated_by(a, random_shape(kind_b, rng), direction, gap)
        result = gjk.distance(gjk.shape_support(a), gjk.shape_support(b), tol=TOL)
        check_bounds(result, gap)
        assert result.separation <= gap + SLACK


@pytest.mark.parametrize(("kind_a", "kind_b"), list(itertools.product(KINDS, KINDS)))
def test_distance_of_random_separated_pairs_matches_brute_force(kind_a, kind_b):
    rng = np.random.default_rng([KINDS.index(kind_a), KINDS.index(kind_b), 2])
    curved = "ellipsoid" in (kind_a, kind_b) and "sphere" not in (kind_a, kind_b)
    for _ in range(4 if curved else 10):
        a = random_shape(kind_a, rng)
        direction = unit_vector(rng)
        b = separated_by(a, random_shape(kind_b, rng), direction, rng.uniform(0.0, 1.0))
        sideways = rng.normal(size=3) * 0.5
        b = shifted(b, sideways - (sideways @ direction) * direction)  # along the slab
        reference = brute_force_distance(a, b)
        result = gjk.distance(gjk.shape_support(a), gjk.shape_support(b), tol=TOL)
        check_bounds(result, reference)


@pytest.mark.parametrize(("kind_a", "kind_b"), list(itertools.product(KINDS, KINDS)))
def test_overlapping_pairs_are_at_distance_zero(kind_a, kind_b):
    rng = np.random.default_rng([KINDS.index(kind_a), KINDS.index(kind_b), 3])
    for _ in range(8):
        a = random_shape(kind_a, rng)
        support = gjk.shape_support(a)
        inner = 0.3 * support(unit_vector(rng)) + 0.7 * support(unit_vector(rng))
        b = random_shape(kind_b, rng)
        centre = np.mean(b.vertices, axis=0) if kind_b == "polytope" else b.center
        b = shifted(b, inner - centre)
        result = gjk.distance(support, gjk.shape_support(b), tol=TOL)
        check_bounds(result, 0.0)
        assert result.separation <= 0.0
        if result.intersecting:
            assert result.upper == result.lower == 0.0


def test_witness_points_lie_in_their_sets():
    rng = np.random.default_rng(4)
    for kind_a, kind_b in itertools.product(KINDS, KINDS):
        a = random_shape(kind_a, rng)
        b = separated_by(a, random_shape(kind_b, rng), unit_vector(rng), 0.5)
        result = gjk.distance(gjk.shape_support(a), gjk.shape_support(b), tol=TOL)
        assert gjk.signed_distance(result.witness_a, a) <= 1e-9
        assert gjk.signed_distance(result.witness_b, b) <= 1e-9


def test_degenerate_point_sets():
    """Hulls that are points, segments or flat, all 2 from the unit ball (closest (3, 0, 0))."""
    rng = np.random.default_rng(5)
    ball = gjk.sphere_support([0.0, 0.0, 0.0], 1.0)
    square = [[3.0, y, z] for y in (-1.0, 1.0) for z in (-1.0, 1.0)]
    cases = {
        "point": np.array([[3.0, 0.0, 0.0]]),
        "duplicates": np.array([[3.0, 0.0, 0.0]] * 5 + [[3.0, 1.0, 0.0]] * 3),
        "collinear": np.array([[3.0, t, 0.0] for t in np.linspace(-1, 1, 7)]),
        "coplanar": np.vstack([square, np.column_stack([np.full(20, 3.0),
                                                        rng.uniform(-1, 1, (20, 2))])]),
    }
    for name, points in cases.items():
        result = gjk.distance(gjk.points_support(points), ball, tol=TOL)
        check_bounds(result, 2.0)
        assert result.upper - 2.0 <= TOL, name
    same = gjk.points_support(cases["coplanar"])
    result = gjk.distance(same, same, tol=TOL)
    assert result.upper <= TOL
    assert result.lower == 0.0


def test_far_away_sets_keep_valid_bounds():
    rng = np.random.default_rng(6)
    for offset in (1e3, 1e5):
        for kind_a, kind_b in [("box", "ellipsoid"), ("polytope", "sphere"), ("box", "box")]:
            a = random_shape(kind_a, rng)
            b = separated_by(a, random_shape(kind_b, rng), unit_vector(rng), 0.25)
            far = offset * unit_vector(rng)
            result = gjk.distance(gjk.shape_support(shifted(a, far)),
                                  gjk.shape_support(shifted(b, far)), tol=1e-8)
            slack = 1e-14 * offset
            assert result.lower <= 0.25 + slack
            assert result.upper >= 0.25 - slack
            assert result.converged


def test_warm_start_and_cutoff():
    rng = np.random.default_rng(7)
    a, b = random_shape("ellipsoid", rng), random_shape("box", rng)
    b = separated_by(a, b, unit_vector(rng), 0.7)
    sa, sb = gjk.shape_support(a), gjk.shape_support(b)
    cold = gjk.distance(sa, sb, tol=TOL)
    warm = gjk.distance(sa, sb, tol=TOL, direction=cold.direction)
    check_bounds(warm, 0.7)
    assert warm.iterations <= cold.iterations
    early = gjk.distance(sa, sb, tol=TOL, cutoff=0.5)
    assert 0.5 <= early.lower <= 0.7 + SLACK


def test_support_mappings_maximize_over_the_shape():
    rng = np.random.default_rng(8)
    for kind in KINDS:
        shape = random_shape(kind, rng, center=(0.0, 0.0, 0.0))
        support = gjk.shape_support(shape)
        samples = rng.uniform(-3, 3, size=(20000, 3))
        samples = samples[exact_signed(shape, samples) <= 0.0]
        for _ in range(20):
            d = rng.normal(size=3)
            point = support(d)
            assert abs(float(exact_signed(shape, point[None])[0])) <= 1e-9
            assert float(point @ d) >= float(np.max(samples @ d)) - 1e-12


def test_shape_support_rejects_halfspaces_and_other_things():
    with pytest.raises(ValueError, match="halfspace_distance"):
        gjk.shape_support(Halfspace(normal=(0, 0, 1), point=(0, 0, 0)))
    with pytest.raises(TypeError, match="not an obstacle shape"):
        gjk.shape_support("sphere")
    with pytest.raises(ValueError, match="at least one point"):
        gjk.points_support(np.zeros((0, 3)))


def test_halfspace_distance_is_the_lowest_point():
    rng = np.random.default_rng(9)
    for _ in range(50):
        points = rng.normal(size=(12, 3)) + rng.normal(size=3)
        normal, point = rng.normal(size=3), rng.normal(size=3)
        result = gjk.halfspace_distance(points, normal, point)
        heights = (points - point) @ (normal / np.linalg.norm(normal))
        assert result.separation == pytest.approx(heights.min(), abs=1e-14)
        assert result.lower == result.upper == pytest.approx(max(heights.min(), 0.0), abs=1e-14)
        assert result.intersecting == (heights.min() <= 0.0)
        assert np.linalg.norm(result.witness_a - result.witness_b) == pytest.approx(result.upper)


# --------------------------------------------------------------------------- signed distance


def test_signed_distance_of_spheres_boxes_and_halfspaces_is_exact():
    rng = np.random.default_rng(10)
    x = rng.normal(size=(500, 3)) * 2
    sphere = Sphere(center=(0.1, -0.2, 0.3), radius=0.7)
    np.testing.assert_allclose(gjk.signed_distance(x, sphere),
                               np.linalg.norm(x - sphere.center, axis=1) - 0.7, atol=1e-14)
    ground = Halfspace(normal=(0, 0, 2), point=(0, 0, -0.5))
    np.testing.assert_allclose(gjk.signed_distance(x, ground), x[:, 2] + 0.5, atol=1e-14)
    box = random_shape("box", rng, center=(0.0, 0.0, 0.0))
    as_polytope = Polytope(vertices=[tuple(v) for v in vertices(box)])
    np.testing.assert_allclose(gjk.signed_distance(x, box),
                               geometry.polytope_distance(vertices(box), x), atol=1e-12)
    np.testing.assert_allclose(gjk.signed_distance(x, as_polytope),
                               gjk.signed_distance(x, box), atol=1e-12)
    assert gjk.signed_distance(x.reshape(20, 25, 3), box).shape == (20, 25)


def test_signed_distance_of_polytopes_matches_the_facet_triangles():
    rng = np.random.default_rng(11)
    signs = set()
    for _ in range(10):
        shape = random_shape("polytope", rng, center=(0.0, 0.0, 0.0))
        x = rng.normal(size=(200, 3)) * 1.5
        reference = geometry.polytope_distance(np.asarray(shape.vertices), x)
        values = gjk.signed_distance(x, shape)
        np.testing.assert_allclose(values, reference, atol=1e-10)
        signs |= set(np.sign(values).tolist())
    assert signs == {-1.0, 1.0}


def test_signed_distance_of_ellipsoids():
    rng = np.random.default_rng(12)
    for _ in range(6):
        shape = random_shape("ellipsoid", rng)
        x = shape.center + rng.normal(size=(300, 3)) * 2
        values = gjk.signed_distance(x, shape)
        reference = geometry.obstacle_distance(shape, x)  # Eberly's bisection
        np.testing.assert_allclose(values, reference, atol=1e-9)
        support = gjk.ellipsoid_support(shape.center, shape.semi_axes,
                                        geometry.euler_to_matrix(shape.euler))
        for point in x[values > 0][:10]:
            result = gjk.distance(gjk.point_support(point), support, tol=1e-12)
            assert result.lower - 1e-9 <= float(gjk.signed_distance(point, shape))
            assert float(gjk.signed_distance(point, shape)) <= result.upper + 1e-12
        for point in x[values < 0][:5]:  # inside: minus the distance to the sampled surface
            depth = ellipsoid_minimum(shape, lambda q, p=point: np.linalg.norm(q - p, axis=1))
            assert float(gjk.signed_distance(point, shape)) == pytest.approx(-depth, abs=1e-9)


def test_signed_distance_accepts_prepared_shapes_and_checks_points():
    shape = Polytope(vertices=[(0, 0, 0), (1, 0, 0), (0, 1, 0), (0, 0, 1)])
    prepared = gjk.convex_shape(shape)
    assert gjk.signed_distance([-1, -1, -1], prepared) == pytest.approx(math.sqrt(3))
    assert gjk.signed_distance([0.1, 0.1, 0.1], shape) == pytest.approx(-0.1)
    with pytest.raises(ValueError, match=r"\(\.\.\., 3\)"):
        gjk.signed_distance(np.zeros((4, 2)), shape)
    with pytest.raises(TypeError):
        gjk.convex_shape(Obstacle(sphere=Sphere(center=(0, 0, 0), radius=1)))
