"""Every Bernstein operation against direct evaluation, by hand-written references.

The references below share no code with ``compiler.bernstein``: the explicit
power-form definition of the basis, de Casteljau's algorithm for evaluation,
finite differences and Gauss-Legendre quadrature.
"""

from __future__ import annotations

from math import comb

import casadi as ca
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from rodplan.compiler import bernstein as bz

DEGREES = range(16)
RTOL = 1e-10


# ---------------------------------------------------------------- references


def de_casteljau(c: np.ndarray, x: float) -> np.ndarray:
    """Point of a curve at x by repeated linear interpolation (de Casteljau)."""
    points = np.array(c, dtype=float)
    while len(points) > 1:
        points = (1.0 - x) * points[:-1] + x * points[1:]
    return points[0]


def surface_point(surface: np.ndarray, s: float, t: float) -> np.ndarray:
    """Point of a surface: de Casteljau along t for every row, then along s."""
    rows = np.array([de_casteljau(row, t) for row in surface])
    return de_casteljau(rows, s)


def surface_grid(surface: np.ndarray, s: np.ndarray, t: np.ndarray) -> np.ndarray:
    return np.array([[surface_point(surface, si, tj) for tj in t] for si in s])


def close(actual, expected, rtol=RTOL) -> bool:
    actual, expected = np.asarray(actual, dtype=float), np.asarray(expected, dtype=float)
    scale = max(1.0, float(np.abs(expected).max(initial=0.0)))
    return bool(np.allclose(actual, expected, rtol=0.0, atol=rtol * scale))


@pytest.fixture
def rng():
    return np.random.default_rng(20261213)


# ------------------------------------------------------- degrees 0 .. 15


@pytest.mark.parametrize("n", DEGREES)
def test_basis_matches_the_power_form_and_is_a_partition_of_unity(n, rng):
    x = rng.uniform(0, 1, 25)
    expected = np.array([[comb(n, i) * xk**i * (1 - xk) ** (n - i) for i in range(n + 1)]
                         for xk in x])
    matrix = bz.basis(n, x)
    assert matrix.shape == (25, n + 1)
    assert close(matrix, expected)
    assert close(matrix.sum(axis=1), np.ones(25))


@pytest.mark.parametrize("n", DEGREES)
def test_evaluate_curve_matches_de_casteljau(n, rng):
    c = rng.normal(size=(n + 1, 3))
    x = rng.uniform(0, 1, 17)
    expected = np.array([de_casteljau(c, xk) for xk in x])
    assert close(bz.evaluate_curve(c, x), expected)


@pytest.mark.parametrize("m", DEGREES)
def test_evaluate_surface_matches_de_casteljau(m, rng):
    n = (m * 7 + 3) % 16
    surface = rng.normal(size=(m + 1, n + 1, 2))
    s, t = rng.uniform(0, 1, 5), rng.uniform(0, 1, 6)
    values = bz.evaluate_surface(surface, s, t)
    assert values.shape == (5, 6, 2)
    assert close(values, surface_grid(surface, s, t))


@pytest.mark.parametrize("n", DEGREES)
def test_derivative_matches_central_differences(n, rng):
    c = rng.normal(size=(n + 1,))
    x = rng.uniform(0.05, 0.95, 9)
    h = 1e-5
    expected = np.array([(de_casteljau(c, xk + h) - de_casteljau(c, xk - h)) / (2 * h)
                         for xk in x])
    for elevated in (False, True):
        d = bz.derivative_curve(c, elevated=elevated)
        assert d.shape == ((n + 1,) if elevated or n == 0 else (n,))
        # central differences are exact to O(h^2) times the third derivative
        assert close(bz.evaluate_curve(d, x), expected, rtol=1e-6)


@pytest.mark.parametrize("n", range(1, 16))
def test_derivative_matrix_is_the_exact_power_form_derivative(n, rng):
    c = rng.normal(size=(n + 1,))
    x = rng.uniform(0, 1, 11)
    # d/dx B_i^n = n (B_{i-1}^{n-1} - B_i^{n-1})
    lower = np.hstack([np.zeros((11, 1)), bz.basis(n - 1, x), np.zeros((11, 1))])
    expected = n * (lower[:, :-1] - lower[:, 1:]) @ c
    assert close(bz.evaluate_curve(bz.derivative_curve(c), x), expected)
    square = bz.derivative_matrix(n, elevated=True)
    assert square.shape == (n + 1, n + 1)
    assert close(bz.evaluate_curve(square @ c, x), expected)


@pytest.mark.parametrize("m", DEGREES)
def test_derivative_surface_along_each_axis(m, rng):
    n = 15 - m
    surface = rng.normal(size=(m + 1, n + 1))
    s, t = rng.uniform(0.05, 0.95, 4), rng.uniform(0.05, 0.95, 4)
    h = 1e-5
    ds = (surface_grid(surface, s + h, t) - surface_grid(surface, s - h, t)) / (2 * h)
    dt = (surface_grid(surface, s, t + h) - surface_grid(surface, s, t - h)) / (2 * h)
    assert close(bz.evaluate_surface(bz.derivative_surface(surface, 0), s, t), ds, rtol=1e-6)
    assert close(bz.evaluate_surface(bz.derivative_surface(surface, 1), s, t), dt, rtol=1e-6)
    with pytest.raises(ValueError, match="axis"):
        bz.derivative_surface(surface, 2)


@pytest.mark.parametrize("n", DEGREES)
@pytest.mark.parametrize("k", [0, 1, 3])
def test_elevation_keeps_the_curve(n, k, rng):
    c = rng.normal(size=(n + 1, 2))
    x = rng.uniform(0, 1, 13)
    raised = bz.elevate_curve(c, k)
    assert raised.shape == (n + k + 1, 2)
    assert close(bz.evaluate_curve(raised, x), bz.evaluate_curve(c, x))
    assert close(bz.elevation_matrix(n, k).sum(axis=1), np.ones(n + k + 1))


@pytest.mark.parametrize("n", DEGREES)
def test_product_curve_is_the_pointwise_product(n, rng):
    p = (3 * n + 1) % 16
    a, b = rng.normal(size=(n + 1, 3)), rng.normal(size=(p + 1, 3))
    x = rng.uniform(0, 1, 19)
    product = bz.product_curve(a, b)
    assert product.shape == (n + p + 1, 3)
    expected = np.array([de_casteljau(a, xk) * de_casteljau(b, xk) for xk in x])
    assert close(bz.evaluate_curve(product, x), expected)


@pytest.mark.parametrize("m", DEGREES)
def test_product_surface_is_the_pointwise_product(m, rng):
    n, a, b = (m + 5) % 16, (2 * m) % 7, (m + 2) % 5
    left, right = rng.normal(size=(m + 1, n + 1)), rng.normal(size=(a + 1, b + 1))
    s, t = rng.uniform(0, 1, 4), rng.uniform(0, 1, 5)
    product = bz.product_surface(left, right)
    assert product.shape == (m + a + 1, n + b + 1)
    expected = surface_grid(left, s, t) * surface_grid(right, s, t)
    assert close(bz.evaluate_surface(product, s, t), expected)


def test_product_surface_matches_property_1_term_by_term(rng):
    """The paper's formula written out with its four binomials."""
    m, n, a, b = 3, 2, 2, 4
    g, h = rng.normal(size=(m + 1, n + 1)), rng.normal(size=(a + 1, b + 1))
    expected = np.zeros((m + a + 1, n + b + 1))
    for e in range(m + a + 1):
        for f in range(n + b + 1):
            for q in range(max(0, e - a), min(m, e) + 1):
                for r in range(max(0, f - b), min(n, f) + 1):
                    weight = (comb(m, q) * comb(n, r) * comb(a, e - q) * comb(b, f - r)
                              / (comb(m + a, e) * comb(n + b, f)))
                    expected[e, f] += weight * g[q, r] * h[e - q, f - r]
    assert close(bz.product_surface(g, h), expected, rtol=1e-13)


@pytest.mark.parametrize("m", DEGREES)
def test_squared_norm_surface(m, rng):
    n = 15 - m
    surface = rng.normal(size=(m + 1, n + 1, 3))
    s, t = rng.uniform(0, 1, 4), rng.uniform(0, 1, 4)
    squared = bz.squared_norm_surface(surface)
    assert squared.shape == (2 * m + 1, 2 * n + 1)
    expected = (surface_grid(surface, s, t) ** 2).sum(axis=2)
    assert close(bz.evaluate_surface(squared, s, t), expected)
    components = [surface[..., k] for k in range(3)]
    assert close(bz.squared_norm_surface(components), squared)


@pytest.mark.parametrize("n", DEGREES)
def test_split_matrices_give_both_halves(n, rng):
    c = rng.normal(size=(n + 1, 2))
    tau = float(rng.uniform(0.1, 0.9))
    left, right = bz.split_matrices(n, tau)
    u = rng.uniform(0, 1, 11)
    assert close(bz.evaluate_curve(left @ c, u), np.array([de_casteljau(c, tau * x) for x in u]))
    expected_right = np.array([de_casteljau(c, tau + (1 - tau) * x) for x in u])
    assert close(bz.evaluate_curve(right @ c, u), expected_right)


@pytest.mark.parametrize("m", DEGREES)
def test_subdivide_surface_into_patches(m, rng):
    n, p, q = (m + 9) % 16, 1 + m % 3, 1 + (m + 1) % 4
    surface = rng.normal(size=(m + 1, n + 1, 3))
    patches = bz.subdivide_surface(surface, p, q)
    assert patches.shape == (p, q, m + 1, n + 1, 3)
    u, v = rng.uniform(0, 1, 3), rng.uniform(0, 1, 3)
    for a in range(p):
        for b in range(q):
            s, t = (a + u) / p, (b + v) / q
            assert close(bz.evaluate_surface(patches[a, b], u, v), surface_grid(surface, s, t))


@pytest.mark.parametrize("n", DEGREES)
def test_subdivide_curve(n, rng):
    c = rng.normal(size=(n + 1,))
    pieces = bz.subdivide_curve(c, 3)
    u = rng.uniform(0, 1, 7)
    for k, piece in enumerate(pieces):
        expected = [de_casteljau(c, (k + x) / 3) for x in u]
        assert close(bz.evaluate_curve(piece, u), expected)


@pytest.mark.parametrize("m", DEGREES)
def test_integral_surface_matches_gauss_legendre(m, rng):
    n = (m + 4) % 16
    surface = rng.normal(size=(m + 1, n + 1, 2))
    nodes, weights = np.polynomial.legendre.leggauss(12)  # exact to degree 23
    x, w = 0.5 * (nodes + 1.0), 0.5 * weights
    expected = np.einsum("i,j,ijk->k", w, w, surface_grid(surface, x, x))
    assert close(bz.integral_surface(surface), expected)
    assert close(bz.integral_curve(surface[:, 0]), np.einsum("i,ik->k", w,
                 np.array([de_casteljau(surface[:, 0], xi) for xi in x])))


@pytest.mark.parametrize("n", DEGREES)
def test_project_curve_recovers_a_polynomial_and_fits_least_squares(n, rng):
    c = rng.normal(size=(n + 1, 3))
    x = np.linspace(0, 1, 3 * n + 5)
    values = bz.evaluate_curve(c, x)
    assert close(bz.project_curve(x, values, n), c, rtol=1e-8)
    # a non-polynomial target: the residual is orthogonal to the basis
    target = np.stack([np.sin(3 * x), np.cos(2 * x), np.exp(x)], axis=1)
    fit = bz.project_curve(x, target, n)
    residual = target - bz.evaluate_curve(fit, x)
    assert close(bz.basis(n, x).T @ residual, np.zeros((n + 1, 3)), rtol=1e-9)


@pytest.mark.parametrize("trailing", [(), (3,), (2, 3)])
def test_transform_surface_applies_each_operator_along_its_axis(trailing, rng):
    """``S C T^T`` per component, whatever the trailing axes (a field, a batch of them)."""
    surface = rng.normal(size=(4, 5, *trailing))
    s_operator, t_operator = rng.normal(size=(6, 4)), rng.normal(size=(3, 5))
    out = bz.transform_surface(surface, s_operator, t_operator)
    assert out.shape == (6, 3, *trailing)
    for index in np.ndindex(*trailing):
        component = surface[(slice(None), slice(None), *index)]
        np.testing.assert_allclose(out[(slice(None), slice(None), *index)],
                                   s_operator @ component @ t_operator.T, rtol=RTOL)
    np.testing.assert_allclose(bz.transform_surface(surface, None, t_operator),
                               np.einsum("qj,ij...->iq...", t_operator, surface), rtol=RTOL)
    np.testing.assert_allclose(bz.transform_surface(surface, s_operator, None),
                               np.einsum("pi,ij...->pj...", s_operator, surface), rtol=RTOL)


def test_project_curve_needs_enough_samples():
    with pytest.raises(ValueError, match="at least 4 distinct samples"):
        bz.project_curve([0.0, 0.5, 1.0], [0.0, 1.0, 2.0], 3)


def test_operator_matrices_are_cached_and_read_only():
    assert bz.elevation_matrix(5, 2) is bz.elevation_matrix(5, 2)
    for matrix in (bz.elevation_matrix(5, 2), bz.derivative_matrix(5), bz.subdivision_matrix(4, 2),
                   *bz.product_matrices(3, 4)):
        with pytest.raises(ValueError, match="read-only"):
            matrix[0, 0] = 1.0


# ---------------------------------------------------------------- properties

coefficients = st.floats(-10, 10, allow_nan=False, allow_infinity=False)


@st.composite
def surfaces(draw, max_degree=8):
    m = draw(st.integers(0, max_degree))
    n = draw(st.integers(0, max_degree))
    return draw(arrays(float, (m + 1, n + 1), elements=coefficients))


unit = st.floats(0, 1)


@settings(max_examples=60, deadline=None)
@given(surfaces(), st.integers(0, 3), st.integers(0, 3), unit, unit)
def test_elevation_leaves_the_surface_unchanged(surface, ks, kt, s, t):
    raised = bz.elevate_surface(surface, ks, kt)
    assert close(bz.evaluate_surface(raised, [s], [t]), surface_point(surface, s, t))


@settings(max_examples=60, deadline=None)
@given(surfaces(), st.integers(1, 3), st.integers(1, 3), unit, unit)
def test_splitting_leaves_the_surface_unchanged_on_each_patch(surface, p, q, u, v):
    patches = bz.subdivide_surface(surface, p, q)
    for a in range(p):
        for b in range(q):
            expected = surface_point(surface, (a + u) / p, (b + v) / q)
            assert close(bz.evaluate_surface(patches[a, b], [u], [v]), expected, rtol=1e-9)


@settings(max_examples=60, deadline=None)
@given(surfaces(), surfaces(), unit, unit)
def test_product_equals_the_pointwise_product(left, right, s, t):
    expected = surface_point(left, s, t) * surface_point(right, s, t)
    assert close(bz.evaluate_surface(bz.product_surface(left, right), [s], [t]), expected)


@settings(max_examples=60, deadline=None)
@given(surfaces(), st.floats(0.01, 0.99), st.floats(0.01, 0.99))
def test_derivatives_match_the_analytic_derivative(surface, s, t):
    m, n = surface.shape[0] - 1, surface.shape[1] - 1
    # analytic: differentiate the power-form basis, B_i^m'(s)
    def dbasis(k, x):
        out = np.zeros(k + 1)
        if k == 0:
            return out
        lower = bz.basis(k - 1, [x])[0]
        out[1:] += k * lower
        out[:-1] -= k * lower
        return out

    ds = dbasis(m, s) @ surface @ bz.basis(n, [t])[0]
    dt = bz.basis(m, [s])[0] @ surface @ dbasis(n, t)
    assert close(bz.evaluate_surface(bz.derivative_surface(surface, 0), [s], [t]), ds)
    assert close(bz.evaluate_surface(bz.derivative_surface(surface, 1, elevated=True), [s], [t]),
                 dt)


@settings(max_examples=60, deadline=None)
@given(surfaces())
def test_integral_matches_quadrature(surface):
    nodes, weights = np.polynomial.legendre.leggauss(6)
    x, w = 0.5 * (nodes + 1.0), 0.5 * weights
    expected = w @ bz.evaluate_surface(surface, x, x) @ w
    assert close(bz.integral_surface(surface), expected)


@settings(max_examples=60, deadline=None)
@given(surfaces(), unit, unit)
def test_every_value_lies_within_the_control_points(surface, s, t):
    value = float(bz.evaluate_surface(surface, [s], [t])[0, 0])
    slack = 1e-12 * max(1.0, float(np.abs(surface).max()))
    assert surface.min() - slack <= value <= surface.max() + slack


@settings(max_examples=60, deadline=None)
@given(surfaces(), unit)
def test_end_point_values_are_the_corner_and_edge_control_points(surface, x):
    corners = bz.evaluate_surface(surface, [0.0, 1.0], [0.0, 1.0])
    assert close(corners, surface[np.ix_([0, -1], [0, -1])])
    m, n = surface.shape[0] - 1, surface.shape[1] - 1
    assert close(bz.evaluate_surface(surface, [x], [0.0])[0, 0],
                 bz.evaluate_curve(surface[:, 0], [x])[0])
    assert close(bz.evaluate_surface(surface, [1.0], [x])[0, 0],
                 bz.evaluate_curve(surface[m, :], [x])[0])
    assert close(bz.evaluate_surface(surface, [x], [1.0])[0, 0],
                 bz.evaluate_curve(surface[:, n], [x])[0])


# ------------------------------------------------------ numeric vs symbolic


def symbolic(function, *shapes):
    """Run ``function`` on CasADi SX symbols through a ``casadi.Function``."""
    symbols = [ca.SX.sym(f"x{k}", *shape) for k, shape in enumerate(shapes)]
    outputs = function(*symbols)
    outputs = outputs if isinstance(outputs, (list, tuple)) else [outputs]
    compiled = ca.Function("f", symbols, list(outputs))

    def evaluate(*values):
        result = compiled(*[ca.DM(v) for v in values])
        result = result if isinstance(result, (list, tuple)) else [result]
        return [np.array(r) for r in result]

    return evaluate


SYMBOLIC_CASES = {
    "evaluate_surface": (lambda c: bz.evaluate_surface(c, [0.1, 0.7], [0.3, 0.5, 0.9]),
                         lambda c: bz.evaluate_surface(c, [0.1, 0.7], [0.3, 0.5, 0.9])),
    "derivative_s": (lambda c: bz.derivative_surface(c, 0), None),
    "derivative_t_elevated": (lambda c: bz.derivative_surface(c, 1, elevated=True), None),
    "elevate": (lambda c: bz.elevate_surface(c, 2, 1), None),
    "square": (lambda c: bz.product_surface(c, c), None),
    "integral": (lambda c: bz.integral_surface(c), None),
}


@pytest.mark.parametrize("name", sorted(SYMBOLIC_CASES))
@pytest.mark.parametrize("degrees", [(0, 0), (1, 4), (6, 6), (12, 9)])
def test_symbolic_surface_operations_match_numpy(name, degrees, rng):
    function, _ = SYMBOLIC_CASES[name]
    m, n = degrees
    surface = rng.normal(size=(m + 1, n + 1))
    (value,) = symbolic(function, (m + 1, n + 1))(surface)
    assert np.allclose(value, np.asarray(function(surface)).reshape(value.shape), atol=1e-12,
                       rtol=1e-12)


@pytest.mark.parametrize("degrees", [(0, 2, 3, 0), (6, 6, 6, 6), (5, 3, 2, 7)])
def test_symbolic_products_and_norms_match_numpy(degrees, rng):
    m, n, a, b = degrees
    left, right = rng.normal(size=(m + 1, n + 1)), rng.normal(size=(a + 1, b + 1))
    (product,) = symbolic(bz.product_surface, left.shape, right.shape)(left, right)
    assert np.allclose(product, bz.product_surface(left, right), atol=1e-12, rtol=1e-12)

    vector = rng.normal(size=(m + 1, n + 1, 3))
    shape = (m + 1, n + 1)
    (norm,) = symbolic(lambda x, y, z: bz.squared_norm_surface([x, y, z]), shape, shape,
                       shape)(*(vector[..., k] for k in range(3)))
    assert np.allclose(norm, bz.squared_norm_surface(vector), atol=1e-12, rtol=1e-12)


@pytest.mark.parametrize("degrees", [(0, 1), (4, 6), (9, 3)])
def test_symbolic_subdivision_matches_numpy(degrees, rng):
    m, n = degrees
    surface = rng.normal(size=(m + 1, n + 1))

    def flat_patches(c):
        patches = bz.subdivide_surface(c, 2, 3)
        return [patches[a][b] for a in range(2) for b in range(3)]

    values = symbolic(flat_patches, surface.shape)(surface)
    expected = bz.subdivide_surface(surface, 2, 3)
    for k, value in enumerate(values):
        assert np.allclose(value, expected[k // 3, k % 3], atol=1e-12, rtol=1e-12)


@pytest.mark.parametrize("n", [0, 3, 11])
def test_symbolic_curve_operations_match_numpy(n, rng):
    a, b = rng.normal(size=(n + 1, 3)), rng.normal(size=(4, 3))
    cases = [
        (lambda x, y: bz.product_curve(x, y), (a, b)),
        (lambda x, y: bz.elevate_curve(x, 2) + 0 * y[0, 0], (a, b)),
        (lambda x, y: bz.derivative_curve(x, elevated=True) + 0 * y[0, 0], (a, b)),
        (lambda x, y: bz.evaluate_curve(x, [0.2, 0.6]) + 0 * y[0, 0], (a, b)),
        (lambda x, y: bz.integral_curve(x) + 0 * y[0, 0], (a, b)),
    ]
    for function, values in cases:
        (value,) = symbolic(function, a.shape, b.shape)(*values)
        assert np.allclose(value, np.asarray(function(*values)).reshape(value.shape), atol=1e-12,
                           rtol=1e-12)


def test_symbolic_derivative_has_the_sparsity_of_the_operator():
    """Operators enter CasADi without their structural zeros (sparse Jacobians)."""
    c = ca.SX.sym("c", 7, 7)
    jacobian = ca.jacobian(ca.vec(bz.derivative_surface(c, 0)), ca.vec(c))
    # d_i = m (c_{i+1} - c_i): two non-zeros per row
    assert jacobian.nnz() == 2 * 6 * 7


# ------------------------------------------------------------ surface_range


def dense_range_with_refinement(surface: np.ndarray) -> tuple[float, float]:
    """Dense sampling, then zooming in around the best samples, four times."""
    def extreme(sign: float) -> float:
        grid = np.linspace(0, 1, 201)
        values = sign * bz.evaluate_surface(surface, grid, grid)
        best = sign * values.max()
        for index in np.argsort(values, axis=None)[-5:]:
            i, j = np.unravel_index(index, values.shape)
            s0, t0, width = grid[i], grid[j], 1 / 200
            for _ in range(4):
                s = np.clip(np.linspace(s0 - width, s0 + width, 41), 0, 1)
                t = np.clip(np.linspace(t0 - width, t0 + width, 41), 0, 1)
                local = sign * bz.evaluate_surface(surface, s, t)
                a, b = np.unravel_index(local.argmax(), local.shape)
                s0, t0, width = s[a], t[b], width / 10
                best = max(best * sign, local.max()) * sign
        return best

    return extreme(-1.0), extreme(1.0)


def wavy_surface(rng, m: int, n: int) -> np.ndarray:
    """A surface with interior extremes: a random trigonometric field, projected."""
    x = np.linspace(0, 1, 3 * max(m, n) + 8)
    freq = rng.uniform(1, 5, size=4)
    phase = rng.uniform(0, 2 * np.pi, size=4)
    field = (np.sin(freq[0] * x[:, None] + phase[0]) * np.cos(freq[1] * x[None, :] + phase[1])
             + 0.5 * np.sin(freq[2] * x[:, None] + freq[3] * x[None, :] + phase[2]))
    rows = bz.project_curve(x, field, m)
    return bz.project_curve(x, rows.T, n).T


@pytest.mark.parametrize("seed", range(12))
def test_surface_range_brackets_the_true_range(seed):
    rng = np.random.default_rng(seed)
    m, n = int(rng.integers(1, 13)), int(rng.integers(1, 13))
    surface = wavy_surface(rng, m, n) if seed % 3 else rng.normal(size=(m + 1, n + 1))
    tol = 1e-9
    result = bz.surface_range(surface, tol)
    sampled_min, sampled_max = dense_range_with_refinement(surface)
    # samples are values: the certified lower bound never exceeds them...
    assert result.min_lower <= sampled_min + 1e-12
    assert result.max_upper >= sampled_max - 1e-12
    # ...the bounds are tol-tight, and the reported points attain them
    assert result.min_upper - result.min_lower <= tol
    assert result.max_upper - result.max_lower <= tol
    assert result.min_upper <= sampled_min + tol
    assert result.max_lower >= sampled_max - tol
    s, t = result.argmin
    assert close(bz.evaluate_surface(surface, [s], [t])[0, 0], result.minimum, rtol=1e-12)
    s, t = result.argmax
    assert close(bz.evaluate_surface(surface, [s], [t])[0, 0], result.maximum, rtol=1e-12)


def test_surface_range_finds_an_interior_minimum_below_every_corner():
    # f(s, t) = (s - 0.3)^2 + (t - 0.6)^2 - 1, minimum -1 at (0.3, 0.6)
    x = np.linspace(0, 1, 9)
    field = (x[:, None] - 0.3) ** 2 + (x[None, :] - 0.6) ** 2 - 1.0
    surface = bz.project_curve(x, bz.project_curve(x, field, 2).T, 2).T
    result = bz.surface_range(surface, 1e-10)
    assert abs(result.minimum + 1.0) <= 1e-10
    assert np.allclose(result.argmin, (0.3, 0.6), atol=1e-4)
    assert abs(result.maximum - (0.7**2 + 0.6**2 - 1.0)) <= 1e-10


def test_surface_range_on_a_ridge_stays_cheap():
    """A maximum along a whole line (a saturated bound) is split along one axis only."""
    x = np.linspace(0, 1, 30)
    ridge = bz.project_curve(x, -((x - 0.5) ** 2), 12)
    surface = np.repeat(ridge[:, None], 13, axis=1)
    result = bz.surface_range(surface, 1e-9)
    assert abs(result.maximum) <= 1e-9
    assert result.patches < 500


def test_surface_range_refuses_what_it_cannot_prove():
    with pytest.raises(ValueError, match="finite"):
        bz.surface_range(np.array([[0.0, np.nan]]))
    with pytest.raises(ValueError, match="scalar surface"):
        bz.surface_range(np.zeros((3, 3, 2)))
    rng = np.random.default_rng(3)
    with pytest.raises(RuntimeError, match="did not reach"):
        bz.surface_range(wavy_surface(rng, 10, 10), 1e-14, max_patches=8)


@pytest.mark.parametrize("degrees", [(0, 0), (1, 3), (6, 6), (9, 4)])
def test_self_product_operators_give_the_square_with_each_pair_once(degrees, rng):
    m, n = degrees
    c = rng.normal(size=(m + 1, n + 1))
    first, second, rows, weights = bz.self_product_operators(m, n)
    assert np.all(first <= second)
    assert len(first) == (m + 1) * (n + 1) * ((m + 1) * (n + 1) + 1) // 2
    flat = c.reshape(-1)
    square = np.zeros((2 * m + 1) * (2 * n + 1))
    np.add.at(square, rows, weights * flat[first] * flat[second])
    assert close(square.reshape(2 * m + 1, 2 * n + 1), bz.product_surface(c, c), rtol=1e-13)


@pytest.mark.parametrize(("degrees_a", "degrees_b"), [((0, 0), (2, 3)), ((1, 1), (6, 6)),
                                                    ((3, 2), (1, 4)), ((2, 2), (0, 5))])
def test_product_terms_give_the_product_one_pair_at_a_time(degrees_a, degrees_b, rng):
    """Every pair of control points once, each into one control point of the product,
    which they sum to; and the product evaluates as the product of the two surfaces."""
    a, b = (rng.normal(size=(m + 1, n + 1)) for m, n in (degrees_a, degrees_b))
    first, second, rows, weights = bz.product_terms(degrees_a, degrees_b)
    assert sorted(zip(first.tolist(), second.tolist(), strict=True)) == [
        (i, j) for i in range(a.size) for j in range(b.size)]
    shape = (degrees_a[0] + degrees_b[0] + 1, degrees_a[1] + degrees_b[1] + 1)
    product = np.zeros(shape[0] * shape[1])
    np.add.at(product, rows, weights * a.reshape(-1)[first] * b.reshape(-1)[second])
    product = product.reshape(shape)
    assert close(product, bz.product_surface(a, b), rtol=1e-13)
    s, t = np.linspace(0, 1, 5), np.linspace(0, 1, 4)
    assert close(bz.evaluate_surface(product, s, t),
                 bz.evaluate_surface(a, s, t) * bz.evaluate_surface(b, s, t), rtol=1e-12)
    with pytest.raises(ValueError, match="degrees"):
        bz.product_terms((-1, 0), degrees_b)


@pytest.mark.parametrize("n", [0, 1, 3, 7, 10])
def test_the_power_basis_evaluates_as_the_bernstein_form(n, rng):
    c = rng.normal(size=(n + 1, 3))
    x = np.linspace(0.0, 1.0, 13)
    power = bz.monomial_matrix(n) @ c
    direct = sum(np.outer(x**k, power[k]) for k in range(n + 1))
    assert close(direct, bz.evaluate_curve(c, x), rtol=1e-9)


@pytest.mark.parametrize(("n", "p", "orders"), [(8, 7, 3), (10, 7, 3), (12, 7, 2), (9, 5, 3)])
def test_a_reduced_curve_keeps_its_ends_and_the_hull_bounds_its_error(n, p, orders, rng):
    c = rng.normal(size=(n + 1, 2))
    d = bz.reduction_matrix(n, p, orders) @ c
    for j in range(orders):  # the ends, to `orders` derivatives
        dc, dd = c, d
        for _ in range(j):
            dc, dd = bz.derivative_curve(dc), bz.derivative_curve(dd)
        assert close(bz.evaluate_curve(dd, [0.0, 1.0]), bz.evaluate_curve(dc, [0.0, 1.0]),
                     rtol=1e-8)
    difference = bz.elevate_curve(d, n - p) - c
    bound = np.linalg.norm(difference, axis=1).max()
    x = np.linspace(0.0, 1.0, 2001)
    error = np.linalg.norm(bz.evaluate_curve(d, x) - bz.evaluate_curve(c, x), axis=1).max()
    assert error <= bound + 1e-12
    assert error > 0  # a degree-n curve is not a degree-p one


def test_reduction_is_exact_for_a_curve_of_the_lower_degree(rng):
    d = rng.normal(size=(8, 3))
    c = bz.elevate_curve(d, 3)
    assert close(bz.reduction_matrix(10, 7, 3) @ c, d, rtol=1e-8)
