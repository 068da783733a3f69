"""Bernstein volumes against direct evaluation, and CasADi against numpy."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rodplan.compiler import volume as vol
from rodplan.compiler.bernstein import basis

DEGREES = st.tuples(st.integers(0, 4), st.integers(0, 4), st.integers(0, 4))


def direct(coefficients: np.ndarray, s1: float, s2: float, t: float) -> np.ndarray:
    """sum V[i, j, k] B_i(s1) B_j(s2) B_k(t), term by term."""
    m1, m2, n = vol.degrees_of(coefficients)
    b1, b2, bt = basis(m1, [s1])[0], basis(m2, [s2])[0], basis(n, [t])[0]
    total = np.zeros(coefficients.shape[3:])
    for i in range(m1 + 1):
        for j in range(m2 + 1):
            for k in range(n + 1):
                total = total + coefficients[i, j, k] * b1[i] * b2[j] * bt[k]
    return total


def random_volume(degrees, seed: int, components: tuple[int, ...] = ()) -> np.ndarray:
    shape = tuple(d + 1 for d in degrees) + components
    return np.random.default_rng(seed).normal(size=shape)


POINTS = np.array([[0.0, 0.0, 0.0], [1.0, 1.0, 1.0], [0.3, 0.7, 0.2], [0.9, 0.1, 0.55]])


@settings(max_examples=25, deadline=None)
@given(DEGREES, st.integers(0, 10**6))
def test_evaluation_matches_the_sum(degrees, seed):
    v = random_volume(degrees, seed, (3,))
    grid = vol.evaluate_volume(v, POINTS[:, 0], POINTS[:, 1], POINTS[:, 2])
    for a, (s1, s2, t) in enumerate(POINTS):
        np.testing.assert_allclose(grid[a, a, a], direct(v, s1, s2, t), atol=1e-12)


@settings(max_examples=25, deadline=None)
@given(DEGREES, st.integers(0, 10**6), st.integers(0, 2))
def test_derivative_matches_finite_differences(degrees, seed, axis):
    v = random_volume(degrees, seed)
    d = vol.derivative_volume(v, axis)
    assert vol.degrees_of(d) == vol.derived_degrees(degrees, axis)
    h = 1e-6
    for point in POINTS[2:]:
        ahead, back = point.copy(), point.copy()
        ahead[axis] += h
        back[axis] -= h
        numeric = (direct(v, *ahead) - direct(v, *back)) / (2 * h)
        np.testing.assert_allclose(direct(d, *point), numeric, atol=1e-5)


@settings(max_examples=25, deadline=None)
@given(DEGREES, st.integers(0, 10**6), st.tuples(*[st.integers(0, 2)] * 3))
def test_elevation_keeps_the_values(degrees, seed, ks):
    v = random_volume(degrees, seed)
    e = vol.elevate_volume(v, *ks)
    assert vol.degrees_of(e) == tuple(d + k for d, k in zip(degrees, ks, strict=True))
    for point in POINTS:
        np.testing.assert_allclose(direct(e, *point), direct(v, *point), atol=1e-11)


@settings(max_examples=25, deadline=None)
@given(DEGREES, DEGREES, st.integers(0, 10**6))
def test_product_matches_the_product_of_values(da, db, seed):
    a, b = random_volume(da, seed), random_volume(db, seed + 1)
    p = vol.product_volume(a, b)
    assert vol.degrees_of(p) == vol.product_degrees(da, db)
    for point in POINTS:
        np.testing.assert_allclose(direct(p, *point), direct(a, *point) * direct(b, *point),
                                   atol=1e-10)


@settings(max_examples=20, deadline=None)
@given(DEGREES, st.integers(0, 10**6))
def test_restriction_reparameterizes_a_box(degrees, seed):
    v = random_volume(degrees, seed, (2,))
    box = ((0.2, 0.6), (0.5, 1.0), (0.0, 0.3))
    piece = vol.restrict_volume(v, box)
    for u in POINTS:
        inside = [lo + (hi - lo) * x for (lo, hi), x in zip(box, u, strict=True)]
        np.testing.assert_allclose(direct(piece, *u), direct(v, *inside), atol=1e-11)


def test_subdivision_covers_the_cube_in_order():
    v = random_volume((2, 3, 2), 4)
    pieces = vol.subdivide_volume(v, (2, 1, 3))
    boxes = vol.cells((2, 1, 3))
    assert len(pieces) == len(boxes) == 6
    for piece, box in zip(pieces, boxes, strict=True):
        corner = [lo for lo, _ in box]
        np.testing.assert_allclose(piece[0, 0, 0], direct(v, *corner), atol=1e-12)


@pytest.mark.parametrize(("da", "db"), [((2, 1, 3), (1, 2, 0)), ((0, 0, 0), (3, 3, 3))])
def test_casadi_operations_equal_numpy(da, db):
    a, b = random_volume(da, 1), random_volume(db, 2)
    sym_a = ca.SX.sym("a", (da[0] + 1) * (da[1] + 1), da[2] + 1)
    sym_b = ca.SX.sym("b", (db[0] + 1) * (db[1] + 1), db[2] + 1)
    outputs = [
        vol.product_volume(sym_a, sym_b, da, db),
        vol.derivative_volume(sym_a, 1, da),
        vol.elevate_volume(sym_a, 1, 0, 2, da),
        vol.restrict_volume(sym_a, ((0.1, 0.4), (0.0, 1.0), (0.5, 0.9)), da),
        vol.evaluate_volume(sym_a, [0.2, 0.8], [0.1], [0.3, 0.6, 0.9], da),
    ]
    f = ca.Function("f", [sym_a, sym_b], outputs)
    got = [np.array(value) for value in f(vol.flat(a), vol.flat(b))]
    expected = [
        vol.product_volume(a, b),
        vol.derivative_volume(a, 1),
        vol.elevate_volume(a, 1, 0, 2),
        vol.restrict_volume(a, ((0.1, 0.4), (0.0, 1.0), (0.5, 0.9))),
        vol.evaluate_volume(a, [0.2, 0.8], [0.1], [0.3, 0.6, 0.9]),
    ]
    for value, reference in zip(got, expected, strict=True):
        np.testing.assert_allclose(value, vol.flat(reference), atol=1e-12)


def test_casadi_volume_needs_its_degrees():
    with pytest.raises(ValueError, match="degrees"):
        vol.derivative_volume(ca.SX.sym("a", 4, 2), 0)


@settings(max_examples=20, deadline=None)
@given(DEGREES, st.integers(0, 10**6))
def test_minimum_encloses_the_sampled_minimum(degrees, seed):
    v = random_volume(degrees, seed)
    bound = vol.volume_minimum(v, tol=1e-6)
    grid = np.linspace(0, 1, 15)
    sampled = vol.evaluate_volume(v, grid, grid, grid).min()
    assert bound.lower <= sampled + 1e-12
    assert bound.upper - bound.lower <= 1e-6 + 1e-12
    assert bound.lower <= direct(v, *bound.where) + 1e-12
    np.testing.assert_allclose(direct(v, *bound.where), bound.upper, atol=1e-12)


def test_minimum_with_a_threshold_stops_at_a_proof_or_a_counterexample():
    v = random_volume((3, 3, 3), 7)
    true_min = vol.volume_minimum(v, tol=1e-9).lower
    proof = vol.volume_minimum(v, stop_above=true_min - 0.5)
    assert proof.lower >= true_min - 0.5 - 1e-12
    counter = vol.volume_minimum(v, stop_above=true_min + 0.5)
    assert counter.upper < true_min + 0.5
    low, high = vol.volume_range(v, tol=1e-8)
    assert low.lower <= true_min <= low.upper + 1e-12
    assert -high.upper >= v.min() - 1e-12 or -high.lower >= -high.upper


def test_minimum_refuses_what_it_cannot_decide():
    v = random_volume((4, 4, 4), 3)
    with pytest.raises(vol.NotDecided):
        vol.volume_minimum(v, tol=1e-14, max_cells=3)
