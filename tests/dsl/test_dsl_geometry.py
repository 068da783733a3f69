"""Geometry against hand computations."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rodplan.dsl import geometry as g
from rodplan.dsl.models import (
    Arc,
    Bezier,
    Box,
    Ellipse,
    Ellipsoid,
    Halfspace,
    Helix,
    Line,
    Points,
    Polytope,
    Sphere,
)

ELLIPSE = Ellipse(
    center=(0.1, 0.1, 0.1),
    semi_axes=(0.2, 0.1),
    axes=((1.0, 0.0, 0.0), (0.0, 1.0, 0.0)),
    angles=(0.0, math.pi / 2),
)


def test_euler_matrix_is_rz_ry_rx():
    roll, pitch, yaw = 0.3, -0.4, 1.1
    rx = np.array(
        [[1, 0, 0], [0, math.cos(roll), -math.sin(roll)], [0, math.sin(roll), math.cos(roll)]]
    )
    ry = np.array(
        [[math.cos(pitch), 0, math.sin(pitch)], [0, 1, 0], [-math.sin(pitch), 0, math.cos(pitch)]]
    )
    rz = np.array(
        [[math.cos(yaw), -math.sin(yaw), 0], [math.sin(yaw), math.cos(yaw), 0], [0, 0, 1]]
    )
    np.testing.assert_allclose(g.euler_to_matrix([roll, pitch, yaw]), rz @ ry @ rx, atol=1e-15)
    np.testing.assert_allclose(g.matrix_to_euler(rz @ ry @ rx), [roll, pitch, yaw], atol=1e-12)


def test_quarter_ellipse_length_and_strain_of_the_paper():
    length = g.curve_length(ELLIPSE)
    assert length == pytest.approx(0.24221, abs=1e-5)
    s = np.array([0.0, 0.12, 0.24])
    assert g.curve_strain(ELLIPSE, s, 0.24, "arc_length") == pytest.approx(length / 0.24)
    uniform = g.curve_strain(ELLIPSE, s, 0.24, "uniform")
    assert uniform[0] == pytest.approx(0.1 * (math.pi / 2) / 0.24)  # 0.6545 < 0.7
    assert uniform[-1] == pytest.approx(0.2 * (math.pi / 2) / 0.24)


def test_arc_length_parameterization_spreads_points_evenly():
    s = np.linspace(0, 0.24, 7)
    points = g.curve_points(ELLIPSE, s, 0.24, "arc_length")
    chords = np.linalg.norm(np.diff(points, axis=0), axis=1)
    assert np.ptp(chords) < 0.03 * chords.mean()  # chords, not arcs: curvature shortens them
    np.testing.assert_allclose(points[0], [0.3, 0.1, 0.1], atol=1e-12)
    np.testing.assert_allclose(points[-1], [0.1, 0.2, 0.1], atol=1e-12)
    u = g.curve_parameter(ELLIPSE, s, 0.24)
    arc = [g._partial_length(ELLIPSE, np.array([0.0]), np.array([x]))[0] for x in u]
    np.testing.assert_allclose(arc, s / 0.24 * g.curve_length(ELLIPSE), atol=1e-12)


def test_line_arc_and_tangents():
    line = Line(start=(0, 0, 0), end=(0, 0, 0.24))
    np.testing.assert_allclose(g.curve_points(line, [0.12], 0.24), [[0, 0, 0.12]])
    np.testing.assert_allclose(g.curve_tangents(line, [0.0], 0.24), [[0, 0, 1]])
    arc = Arc(center=(0, 0, 0), radius=2, normal=(0, 0, 1), start_angle=0, end_angle=math.pi)
    assert g.curve_length(arc) == pytest.approx(2 * math.pi)
    np.testing.assert_allclose(g.curve_points(arc, [math.pi], 2 * math.pi), [[0, 2, 0]], atol=1e-12)
    np.testing.assert_allclose(g.curve_tangents(arc, [0.0], 2 * math.pi), [[0, 1, 0]], atol=1e-12)


def test_default_reference_switches_to_y_for_x_normals():
    e1, e2 = g.plane_basis([1, 0, 0], None)
    np.testing.assert_allclose(e1, [0, 1, 0])
    np.testing.assert_allclose(e2, [0, 0, 1])


def test_helix_rises_a_pitch_per_turn():
    helix = Helix(center=(0, 0, 0), axis=(0, 0, 1), radius=0.01, pitch=0.02 * math.pi, turns=2)
    per_turn = 2 * math.pi * math.hypot(0.01, 0.01)
    assert helix.length == pytest.approx(2 * per_turn)
    assert helix.slope == pytest.approx(math.pi / 4)
    end = g.curve_points(helix, [helix.length], helix.length)[0]
    np.testing.assert_allclose(end, [0.01, 0, 0.04 * math.pi], atol=1e-12)
    assert g.curve_strain(helix, [0.0, 0.1], helix.length) == pytest.approx(1.0)


def test_bezier_and_points():
    bezier = Bezier(points=[(0, 0, 0), (1, 1, 0), (2, 0, 0)])
    np.testing.assert_allclose(g.evaluate_curve(bezier, [0.5])[0], [[1, 0.5, 0]])
    np.testing.assert_allclose(g.evaluate_curve(bezier, [0.0])[1], [[2, 2, 0]])
    polyline = Points(points=[(0, 0, 0), (1, 0, 0), (1, 3, 0)])
    assert g.curve_length(polyline) == pytest.approx(4.0)
    np.testing.assert_allclose(g.curve_points(polyline, [2.0], 4.0), [[1, 1, 0]])
    np.testing.assert_allclose(g.curve_points(polyline, [2.0], 4.0, "uniform"), [[1, 0, 0]])


def test_tangent_frame_keeps_pitch_zero_on_a_level_curve():
    frames, clearance = g.tangent_frames(np.array([[1.0, 0, 0]]), [0, 0, 1])
    np.testing.assert_allclose(frames[0], [[0, 0, 1], [1, 0, 0], [0, 1, 0]], atol=1e-15)
    assert g.matrix_to_euler(frames)[0, 1] == pytest.approx(0.0)
    assert clearance[0] == pytest.approx(1.0)


def test_frame_rate_of_a_circle_is_its_curvature():
    arc = Arc(center=(0, 0, 0), radius=0.5, normal=(0, 0, 1), start_angle=0, end_angle=1)
    s = np.linspace(0, 0.5, 101)
    frames, _ = g.tangent_frames(g.curve_tangents(arc, s, 0.5), [0, 0, 1])
    np.testing.assert_allclose(g.frame_rates(frames, s), 2.0, rtol=1e-9)


def test_sphere_box_halfspace_distances():
    points = np.array([[0, 0, 0], [3, 0, 0], [0, 0, 0.5]])
    sphere = Sphere(center=(0, 0, 0), radius=1)
    np.testing.assert_allclose(g.obstacle_distance(sphere, points), [-1, 2, -0.5])
    box = Box(center=(0, 0, 0), size=(2, 2, 2))
    np.testing.assert_allclose(
        g.obstacle_distance(box, [[3, 2, 0], [0, 0, 0.5]]), [math.sqrt(5), -0.5]
    )
    turned = Box(center=(0, 0, 0), size=(2, 2, 2), euler=(0, 0, math.pi / 4))
    assert g.obstacle_distance(turned, [[3, 0, 0]])[0] == pytest.approx(3 - math.sqrt(2))
    ground = Halfspace(normal=(0, 0, 2), point=(0, 0, 1))
    np.testing.assert_allclose(g.obstacle_distance(ground, [[5, 5, 3], [0, 0, 0]]), [2, -1])


def test_ellipsoid_distance_on_axes_and_as_a_sphere():
    shape = Ellipsoid(center=(0, 0, 0), semi_axes=(3, 2, 1))
    points = [[5, 0, 0], [0, 4, 0], [0, 0, 0.25], [0, 0, 0]]
    np.testing.assert_allclose(g.obstacle_distance(shape, points), [2, 2, -0.75, -1], atol=1e-9)
    ball = Ellipsoid(center=(1, 1, 1), semi_axes=(1, 1, 1), euler=(0.3, 0.2, 0.1))
    rng = np.random.default_rng(1)
    x = rng.normal(size=(50, 3)) * 2
    expected = g.obstacle_distance(Sphere(center=(1, 1, 1), radius=1), x)
    np.testing.assert_allclose(g.obstacle_distance(ball, x), expected, atol=1e-9)


def test_polytope_distance_matches_the_same_box():
    corners = [(x, y, z) for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]
    cube = Polytope(vertices=corners)
    box = Box(center=(0, 0, 0), size=(2, 2, 2))
    rng = np.random.default_rng(2)
    x = rng.uniform(-3, 3, size=(200, 3))
    np.testing.assert_allclose(
        g.obstacle_distance(cube, x), g.obstacle_distance(box, x), atol=1e-12
    )
    normals, _offsets, polygons = g.polytope_facets(corners)
    assert len(normals) == 6
    assert all(len(polygon) == 4 for polygon in polygons)


def test_tetrahedron_distance_to_a_vertex():
    tetra = Polytope(vertices=[(0, 0, 0), (1, 0, 0), (0, 1, 0), (0, 0, 1)])
    assert g.obstacle_distance(tetra, [[-1, -1, -1]])[0] == pytest.approx(math.sqrt(3))
    assert g.obstacle_distance(tetra, [[0.1, 0.1, 0.1]])[0] == pytest.approx(-0.1)


def test_unit_is_idempotent():
    v = g.unit((0.53, 0.26, 0.80))
    assert g.unit(v) == v
