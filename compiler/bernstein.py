"""Bernstein curves and surfaces as pure functions on control-point arrays.

Shape convention (the only place it is written down)
----------------------------------------------------
* A **curve** of degree ``n`` is an array of shape ``(n+1, ...)``: axis 0 runs
  over the control points, trailing axes are components.
  ``c(x) = sum_i c[i] B_i^n(x)``.
* A **surface** of degrees ``(m, n)`` is an array of shape ``(m+1, n+1, ...)``:
  axis 0 runs along ``s``, axis 1 along ``t``, trailing axes are components.
  ``C(s, t) = sum_i sum_j C[i, j] B_i^m(s) B_j^n(t)``.
* The domain is the unit interval or the unit square.  Scaling to
  ``[0, L] x [0, T]`` is the caller's: evaluate at ``s / L`` and ``t / T``,
  divide an ``s`` derivative by ``L`` and a ``t`` derivative by ``T``, and
  multiply an integral by ``L * T``.
* Every operator is a small numpy matrix ``M`` (cached on its integer
  arguments, read-only) that maps coefficients ``c`` to ``M @ c`` along the axis
  it acts on.  (The paper's square ``D_m`` is the transpose of
  ``derivative_matrix(m, elevated=True)``: it writes ``D_m^T C`` and ``C D_n``.)

The same function serves numpy and CasADi.  A CasADi value (``SX``, ``MX`` or
``DM``) is two-dimensional, so a CasADi curve is ``(n+1, k)`` (``k`` components
as columns) and a CasADi surface is a scalar ``(m+1, n+1)`` matrix; vector
surfaces are passed to :func:`squared_norm_surface` as a sequence of scalar
component surfaces.  Operators are applied by matrix products (and one
element-wise product for :func:`product_curve` / :func:`product_surface`),
never by loops over control points, so symbolic expressions stay small and
their Jacobians sparse.
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cache, lru_cache
from math import comb
from typing import Any

import casadi as ca
import numpy as np

from rodplan.dsl import geometry

__all__ = [
    "RangeResult",
    "basis",
    "combine_products",
    "derivative_curve",
    "derivative_matrix",
    "derivative_surface",
    "elevate_curve",
    "elevate_surface",
    "elevation_matrix",
    "evaluate_curve",
    "evaluate_surface",
    "integral_curve",
    "integral_surface",
    "monomial_matrix",
    "pairwise_products",
    "product_curve",
    "product_matrices",
    "product_surface",
    "product_terms",
    "project_curve",
    "reduction_matrix",
    "restriction_matrix",
    "self_product_operators",
    "split_matrices",
    "squared_norm_surface",
    "subdivide_curve",
    "subdivide_surface",
    "subdivision_matrix",
    "surface_range",
    "transform_surface",
]

_CASADI_TYPES = (ca.SX, ca.MX, ca.DM)


def _is_casadi(value: Any) -> bool:
    return isinstance(value, _CASADI_TYPES)


def _frozen(matrix: np.ndarray) -> np.ndarray:
    matrix = np.ascontiguousarray(matrix, dtype=float)
    matrix.flags.writeable = False
    return matrix


_CONSTANTS: dict[int, tuple[np.ndarray, ca.DM]] = {}
"""CasADi copies of the cached operators (read-only arrays), by id, each kept with its
array so that the id stays its own; at most ``_KEPT_CONSTANTS``, then started afresh."""
_KEPT_CONSTANTS = 4096


def _as_casadi_constant(matrix: np.ndarray) -> ca.DM:
    """A numpy operator as a CasADi constant, structural zeros dropped (converted once for
    the cached, read-only operators: a refined compilation converts hundreds)."""
    if isinstance(matrix, np.ndarray) and not matrix.flags.writeable:
        known = _CONSTANTS.get(id(matrix))
        if known is not None and known[0] is matrix:
            return known[1]
        converted = ca.sparsify(ca.DM(np.asarray(matrix, dtype=float)))
        if len(_CONSTANTS) >= _KEPT_CONSTANTS:
            _CONSTANTS.clear()
        _CONSTANTS[id(matrix)] = (matrix, converted)
        return converted
    return ca.sparsify(ca.DM(np.asarray(matrix, dtype=float)))


def _degree(count: int) -> int:
    if count < 1:
        raise ValueError("a Bernstein polynomial needs at least one control point")
    return count - 1


def _apply_axis0(operator: np.ndarray, coefficients: Any) -> Any:
    """``operator @ coefficients`` along axis 0 (numpy with trailing axes, or CasADi)."""
    if _is_casadi(coefficients):
        return ca.mtimes(_as_casadi_constant(operator), coefficients)
    coefficients = np.asarray(coefficients)
    if coefficients.ndim <= 2:
        return operator @ coefficients
    rows = operator.shape[0]
    flat = coefficients.reshape(coefficients.shape[0], -1)
    return (operator @ flat).reshape(rows, *coefficients.shape[1:])


def transform_surface(surface: Any, s_operator: np.ndarray | None, t_operator: np.ndarray | None):
    """``S @ C @ T^T``: apply an operator along ``s`` and one along ``t`` (either may be ``None``).

    Every surface operation of this module is one or two such products.
    """
    if _is_casadi(surface):
        out = surface
        if s_operator is not None:
            out = ca.mtimes(_as_casadi_constant(s_operator), out)
        if t_operator is not None:
            out = ca.mtimes(out, _as_casadi_constant(np.asarray(t_operator).T))
        return out
    out = np.asarray(surface)
    if out.ndim < 2:
        raise ValueError(f"a surface needs at least two axes, got shape {out.shape}")
    if s_operator is not None:
        out = _apply_axis0(s_operator, out)
    if t_operator is not None:
        t_operator = np.asarray(t_operator)
        if out.ndim == 2:
            return out @ t_operator.T
        shape = out.shape  # (p, n+1) @ (M, n+1, k): broadcast over s
        out = np.matmul(t_operator, out.reshape(shape[0], shape[1], -1))
        out = out.reshape(shape[0], t_operator.shape[0], *shape[2:])
    return out


def _surface_degrees(surface: Any) -> tuple[int, int]:
    shape = surface.shape
    return _degree(shape[0]), _degree(shape[1])


# --------------------------------------------------------------------------
# Basis and evaluation
# --------------------------------------------------------------------------


def basis(n: int, x: Any) -> np.ndarray:
    """Bernstein basis of degree ``n`` on [0, 1] at the points ``x``.

    Returns the matrix ``(len(x), n+1)`` of ``B_i^n(x) = C(n, i) x^i (1-x)^(n-i)``.
    """
    if n < 0:
        raise ValueError(f"degree must be >= 0, got {n}")
    return geometry.bernstein_basis(n, x)


def evaluate_curve(c: Any, x: Any) -> Any:
    """Values of a curve at parameters ``x`` in [0, 1]: shape ``(len(x), ...)``."""
    return _apply_axis0(basis(_degree(c.shape[0]), x), c)


def evaluate_surface(surface: Any, s: Any, t: Any) -> Any:
    """Values of a surface on the grid ``s x t`` (1-D arrays in [0, 1]).

    Returns shape ``(len(s), len(t), ...)``.
    """
    m, n = _surface_degrees(surface)
    return transform_surface(surface, basis(m, s), basis(n, t))


# --------------------------------------------------------------------------
# Derivative and degree elevation
# --------------------------------------------------------------------------


@cache
def elevation_matrix(n: int, k: int) -> np.ndarray:
    """Degree elevation from ``n`` to ``n + k``: shape ``(n+k+1, n+1)``.

    ``E[i, j] = C(n, j) C(k, i-j) / C(n+k, i)`` (Farouki & Rajan), exact for
    every polynomial of degree ``n``.
    """
    if n < 0 or k < 0:
        raise ValueError(f"need n >= 0 and k >= 0, got n={n}, k={k}")
    matrix = np.zeros((n + k + 1, n + 1))
    for i in range(n + k + 1):
        for j in range(max(0, i - k), min(n, i) + 1):
            matrix[i, j] = comb(n, j) * comb(k, i - j) / comb(n + k, i)
    return _frozen(matrix)


@cache
def derivative_matrix(n: int, elevated: bool = False) -> np.ndarray:
    """Derivative of a degree-``n`` polynomial on [0, 1].

    ``elevated=False``: shape ``(n, n+1)``, the degree ``n-1`` coefficients
    ``d_i = n (c_{i+1} - c_i)``.  ``elevated=True``: shape ``(n+1, n+1)``, the
    same derivative elevated back to degree ``n`` (BeBOT's and the paper's
    square differentiation matrix).  For ``n = 0`` the derivative is the zero
    polynomial of degree 0, shape ``(1, 1)``.
    """
    if n < 0:
        raise ValueError(f"degree must be >= 0, got {n}")
    if n == 0:
        return _frozen(np.zeros((1, 1)))
    matrix = np.zeros((n, n + 1))
    rows = np.arange(n)
    matrix[rows, rows] = -n
    matrix[rows, rows + 1] = n
    if elevated:
        matrix = elevation_matrix(n - 1, 1) @ matrix
    return _frozen(matrix)


def derivative_curve(c: Any, elevated: bool = False) -> Any:
    """Control points of ``dc/dx`` (degree ``n-1``, or ``n`` when ``elevated``)."""
    return _apply_axis0(derivative_matrix(_degree(c.shape[0]), elevated), c)


def derivative_surface(surface: Any, axis: int, elevated: bool = False) -> Any:
    """Control points of the partial derivative along ``axis`` (0: ``s``, 1: ``t``).

    On [0, L] x [0, T], divide the result by ``L`` (axis 0) or ``T`` (axis 1).
    """
    m, n = _surface_degrees(surface)
    if axis == 0:
        return transform_surface(surface, derivative_matrix(m, elevated), None)
    if axis == 1:
        return transform_surface(surface, None, derivative_matrix(n, elevated))
    raise ValueError(f"axis must be 0 (s) or 1 (t), got {axis}")


def elevate_curve(c: Any, k: int) -> Any:
    """The same curve written at degree ``n + k``."""
    return _apply_axis0(elevation_matrix(_degree(c.shape[0]), k), c)


def elevate_surface(surface: Any, ks: int, kt: int) -> Any:
    """The same surface written at degrees ``(m + ks, n + kt)``."""
    m, n = _surface_degrees(surface)
    return transform_surface(surface, elevation_matrix(m, ks), elevation_matrix(n, kt))


# --------------------------------------------------------------------------
# Products (the paper's Property 1)
# --------------------------------------------------------------------------


@cache
def product_matrices(n: int, p: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Operators of the product of a degree-``n`` and a degree-``p`` polynomial.

    Returns ``(lift_a, lift_b, combine)`` with shapes ``(K, n+1)``, ``(K, p+1)``
    and ``(n+p+1, K)``, ``K = (n+1)(p+1)``, such that

        (a b)_e = combine @ ((lift_a @ a) * (lift_b @ b)),

    i.e. ``(a b)_e = sum_q C(n, q) C(p, e-q) / C(n+p, e) a_q b_{e-q}``.
    The lifts copy coefficients (row ``q (p+1) + x`` holds ``a_q`` and ``b_x``);
    one element-wise product then forms every ``a_q b_x``.
    """
    if n < 0 or p < 0:
        raise ValueError(f"degrees must be >= 0, got {n} and {p}")
    size = (n + 1) * (p + 1)
    lift_a = np.kron(np.eye(n + 1), np.ones((p + 1, 1)))
    lift_b = np.kron(np.ones((n + 1, 1)), np.eye(p + 1))
    combine = np.zeros((n + p + 1, size))
    for q in range(n + 1):
        for x in range(p + 1):
            combine[q + x, q * (p + 1) + x] = comb(n, q) * comb(p, x) / comb(n + p, q + x)
    return _frozen(lift_a), _frozen(lift_b), _frozen(combine)


def product_curve(a: Any, b: Any) -> Any:
    """Control points of the product of two curves (degree ``n + p``).

    Trailing component axes are multiplied element-wise (broadcast).
    """
    lift_a, lift_b, combine = product_matrices(_degree(a.shape[0]), _degree(b.shape[0]))
    return _apply_axis0(combine, _apply_axis0(lift_a, a) * _apply_axis0(lift_b, b))


def pairwise_products(a: Any, b: Any) -> Any:
    """Every product ``a[q, r] * b[x, y]`` of two surfaces' control points.

    Shape ``((m+1)(p+1), (n+1)(k+1), ...)``, row ``q (p+1) + x`` and column
    ``r (k+1) + y``: the element-wise step of :func:`product_surface`, which
    :func:`combine_products` turns into the product's control points.
    """
    (ma, na), (mb, nb) = _surface_degrees(a), _surface_degrees(b)
    lift_sa, lift_sb, _ = product_matrices(ma, mb)
    lift_ta, lift_tb, _ = product_matrices(na, nb)
    return (transform_surface(a, lift_sa, lift_ta) * transform_surface(b, lift_sb, lift_tb))


def combine_products(pairs: Any, degrees_a: tuple[int, int], degrees_b: tuple[int, int]) -> Any:
    """Control points of a product from its :func:`pairwise_products` (a linear map)."""
    (ma, na), (mb, nb) = degrees_a, degrees_b
    return transform_surface(pairs, product_matrices(ma, mb)[2], product_matrices(na, nb)[2])


def product_surface(a: Any, b: Any) -> Any:
    """Control points of the product of two surfaces: degrees ``(m + a, n + b)``.

    The paper's Property 1, for any two degrees.  Trailing component axes are
    multiplied element-wise (broadcast).
    """
    return combine_products(pairwise_products(a, b), _surface_degrees(a), _surface_degrees(b))


@cache
def product_terms(degrees_a: tuple[int, int], degrees_b: tuple[int, int]) -> tuple[
        np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The product of two surfaces (:func:`product_surface`) term by term.

    With ``a`` and ``b`` flattened row-major (``a[q, r]`` at ``q (na+1) + r``), returns
    ``(first, second, rows, weights)``, one entry per pair of control points: the
    product's control point ``rows[k]`` (row-major in its ``(ma+mb+1, na+nb+1)``)
    receives ``weights[k] a[first[k]] b[second[k]]``, with the weight
    ``C(ma, q) C(mb, x) / C(ma+mb, q+x)`` times the same in t.  Each pair lands in
    exactly one control point, so the product's derivatives are read off these
    arrays: ``d(ab)_e / da_i`` is the weight times ``b_j`` and the second derivative
    in ``(a_i, b_j)`` the weight alone (``solvers.derivatives``).
    """
    (ma, na), (mb, nb) = degrees_a, degrees_b
    if min(ma, na, mb, nb) < 0:
        raise ValueError(f"degrees must be >= 0, got {degrees_a} and {degrees_b}")
    q, r, x, y = (axis.reshape(-1) for axis in np.meshgrid(
        np.arange(ma + 1), np.arange(na + 1), np.arange(mb + 1), np.arange(nb + 1),
        indexing="ij"))

    def binomials(n: int) -> np.ndarray:
        return np.array([comb(n, k) for k in range(n + 1)], dtype=float)

    weights = (binomials(ma)[q] * binomials(mb)[x] / binomials(ma + mb)[q + x]
               * binomials(na)[r] * binomials(nb)[y] / binomials(na + nb)[r + y])
    first, second = q * (na + 1) + r, x * (nb + 1) + y
    rows = (q + x) * (na + nb + 1) + (r + y)
    return (_read_only(first), _read_only(second), _read_only(rows), _frozen(weights))


@cache
def self_product_operators(m: int, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                                    np.ndarray]:
    """The product of a surface with itself, each distinct pair of control points once.

    With ``c`` the control points flattened row-major (``p = i (n+1) + j``),
    returns ``(first, second, rows, weights)`` for the ``P = K (K+1) / 2``
    pairs ``first[k] <= second[k]`` (``K = (m+1)(n+1)``): the product's control
    point ``rows[k]`` (row-major in the (2m+1, 2n+1) result) receives
    ``weights[k] c[first[k]] c[second[k]]``, the weight counting both orders.
    Half the terms of :func:`product_surface` on ``(C, C)``.
    """
    count = (m + 1) * (n + 1)
    first, second = np.triu_indices(count)
    i, j = np.divmod(first, n + 1)
    k, l = np.divmod(second, n + 1)  # noqa: E741
    weights = np.array([comb(m, a) * comb(m, b) / comb(2 * m, a + b)
                        * comb(n, c) * comb(n, d) / comb(2 * n, c + d)
                        for a, b, c, d in zip(i, k, j, l, strict=True)])
    weights = np.where(first < second, 2.0 * weights, weights)
    rows = (i + k) * (2 * n + 1) + (j + l)
    return tuple(_frozen(a) if a.dtype == float else _read_only(a)
                 for a in (first, second, rows, weights))


def _read_only(array: np.ndarray) -> np.ndarray:
    array = np.ascontiguousarray(array)
    array.flags.writeable = False
    return array


def _casadi_squared(component: Any) -> Any:
    """``||c||^2`` surface of one CasADi scalar surface, by distinct pairs (sparse)."""
    m, n = _surface_degrees(component)
    first, second, rows, weights = self_product_operators(m, n)
    combine = ca.DM.triplet(rows.tolist(), list(range(len(first))), weights.tolist(),
                            (2 * m + 1) * (2 * n + 1), len(first))
    flat = ca.vec(component.T)  # row-major
    products = flat[first.tolist()] * flat[second.tolist()]
    return ca.reshape(ca.mtimes(combine, products), 2 * n + 1, 2 * m + 1).T


def squared_norm_surface(surface: Any) -> Any:
    """Control points of ``||C(s, t)||^2`` for a vector surface (degrees doubled).

    ``surface`` is a numpy array ``(m+1, n+1, k)`` or a sequence of ``k``
    scalar surfaces (numpy or CasADi).  CasADi components go through
    :func:`self_product_operators` (each pair of control points once: half the
    expression, so less for CasADi to differentiate).
    """
    if isinstance(surface, Sequence) and not isinstance(surface, np.ndarray):
        components = list(surface)
        if not components:
            raise ValueError("a vector surface needs at least one component")
        square = _casadi_squared if _is_casadi(components[0]) else (
            lambda c: product_surface(c, c))
        total = square(components[0])
        for component in components[1:]:
            total = total + square(component)
        return total
    surface = np.asarray(surface)
    if surface.ndim != 3:
        raise ValueError(f"a vector surface has shape (m+1, n+1, k), got {surface.shape}")
    return product_surface(surface, surface).sum(axis=2)


# --------------------------------------------------------------------------
# de Casteljau subdivision
# --------------------------------------------------------------------------


def split_matrices(n: int, tau: float) -> tuple[np.ndarray, np.ndarray]:
    """de Casteljau split of a degree-``n`` polynomial at ``tau`` in [0, 1].

    Returns ``(left, right)``, each ``(n+1, n+1)``: ``left @ c`` are the control
    points of ``c`` on [0, tau] and ``right @ c`` those on [tau, 1], each
    reparameterized to [0, 1].  ``left[i, j] = B_j^i(tau)`` and
    ``right[i, j] = B_{j-i}^{n-i}(tau)``.
    """
    if n < 0:
        raise ValueError(f"degree must be >= 0, got {n}")
    if not 0.0 <= tau <= 1.0:
        raise ValueError(f"tau must lie in [0, 1], got {tau}")
    left = np.zeros((n + 1, n + 1))
    right = np.zeros((n + 1, n + 1))
    for i in range(n + 1):
        for j in range(i + 1):
            left[i, j] = comb(i, j) * tau**j * (1.0 - tau) ** (i - j)
        for j in range(i, n + 1):
            right[i, j] = comb(n - i, j - i) * tau ** (j - i) * (1.0 - tau) ** (n - j)
    return left, right


@lru_cache(maxsize=4096)  # bounded: a replanning loop restricts at ever new times
def restriction_matrix(n: int, start: float, stop: float) -> np.ndarray:
    """Control points of ``c`` restricted to [start, stop], reparameterized to [0, 1].

    Two de Casteljau splits: at ``start``, then the right part at the image of
    ``stop``.  Shape ``(n+1, n+1)``; the identity for [0, 1].
    """
    if not 0.0 <= start < stop <= 1.0:
        raise ValueError(f"need 0 <= start < stop <= 1, got [{start}, {stop}]")
    _, right = split_matrices(n, start)
    left, _ = split_matrices(n, (stop - start) / (1.0 - start))
    return _frozen(left @ right)


@cache
def subdivision_matrix(n: int, pieces: int) -> np.ndarray:
    """Control points of ``pieces`` equal pieces of a degree-``n`` polynomial.

    Shape ``(pieces (n+1), n+1)``: rows ``k (n+1) .. k (n+1) + n`` are the
    control points of the piece on [k / pieces, (k+1) / pieces].
    """
    if pieces < 1:
        raise ValueError(f"pieces must be >= 1, got {pieces}")
    blocks = [restriction_matrix(n, k / pieces, (k + 1) / pieces) for k in range(pieces)]
    return _frozen(np.vstack(blocks))


def subdivide_curve(c: Any, pieces: int) -> list[Any]:
    """The control points of ``pieces`` equal pieces of a curve, in order."""
    n = _degree(c.shape[0])
    stacked = _apply_axis0(subdivision_matrix(n, pieces), c)
    return [stacked[k * (n + 1) : (k + 1) * (n + 1)] for k in range(pieces)]


def subdivide_surface(surface: Any, p: int, q: int) -> Any:
    """Split a surface into ``p x q`` equal patches (de Casteljau).

    ``patches[a][b]`` holds the control points of the patch on
    ``[a/p, (a+1)/p] x [b/q, (b+1)/q]``.  For numpy the result is an array
    ``(p, q, m+1, n+1, ...)``; for CasADi a list of ``p`` lists of ``q``
    matrices.
    """
    m, n = _surface_degrees(surface)
    stacked = transform_surface(surface, subdivision_matrix(m, p), subdivision_matrix(n, q))
    if _is_casadi(stacked):
        return [
            [
                stacked[a * (m + 1) : (a + 1) * (m + 1), b * (n + 1) : (b + 1) * (n + 1)]
                for b in range(q)
            ]
            for a in range(p)
        ]
    trailing = stacked.shape[2:]
    blocks = stacked.reshape((p, m + 1, q, n + 1, *trailing))
    return np.moveaxis(blocks, 2, 1)


# --------------------------------------------------------------------------
# Power basis and degree reduction
# --------------------------------------------------------------------------


@cache
def monomial_matrix(n: int) -> np.ndarray:
    """Bernstein to power basis: ``a = M @ c`` with ``c(x) = sum_k a_k x^k``.

    ``M[k, i] = C(n, k) C(k, i) (-1)^(k-i)`` for ``i <= k`` (lower triangular),
    from expanding ``(1 - x)^(n-i)`` in ``B_i^n(x) = C(n, i) x^i (1 - x)^(n-i)``.
    """
    if n < 0:
        raise ValueError(f"degree must be >= 0, got {n}")
    matrix = np.zeros((n + 1, n + 1))
    for k in range(n + 1):
        for i in range(k + 1):
            matrix[k, i] = comb(n, k) * comb(k, i) * (-1.0) ** (k - i)
    return _frozen(matrix)


def _end_derivatives(n: int, orders: int) -> np.ndarray:
    """Rows giving the derivatives of orders ``0 .. orders-1`` at x = 0, then at x = 1, of a
    degree-``n`` curve from its control points: ``(2 orders, n+1)``."""
    power = monomial_matrix(n)
    at_zero = [math.factorial(j) * power[j] for j in range(orders)]
    at_one = [sum(math.factorial(k) / math.factorial(k - j) * power[k]
                  for k in range(j, n + 1)) for j in range(orders)]
    return np.array(at_zero + at_one)


@cache
def reduction_matrix(n: int, p: int, orders: int) -> np.ndarray:
    """Degree reduction from ``n`` to ``p < n`` keeping both ends to ``orders`` derivatives.

    ``d = R @ c`` (``R`` is ``(p+1, n+1)``): the degree-``p`` curve whose values
    and first ``orders - 1`` derivatives at x = 0 and x = 1 equal those of ``c``
    (so pieces reduced this way join with the continuity the original had) and
    whose elevation to degree ``n`` is closest to ``c`` in the least-squares
    sense of the control points.  The error is not estimated here: elevate
    ``d`` back to ``n`` and take the hull of the difference, which bounds it.
    Needs ``2 orders <= p + 1``.
    """
    if not 0 <= p < n:
        raise ValueError(f"need 0 <= p < n, got p={p}, n={n}")
    if not 0 <= 2 * orders <= p + 1:
        raise ValueError(f"degree {p} cannot keep {orders} derivatives at both ends")
    elevate = elevation_matrix(p, n - p)
    keep_d, keep_c = _end_derivatives(p, orders), _end_derivatives(n, orders)
    # minimize ||E d - c||^2 subject to K_d d = K_c c: the KKT system, solved for every c
    size, rows = p + 1, 2 * orders
    kkt = np.zeros((size + rows, size + rows))
    kkt[:size, :size] = 2.0 * elevate.T @ elevate
    kkt[:size, size:] = keep_d.T
    kkt[size:, :size] = keep_d
    right = np.vstack([2.0 * elevate.T, keep_c])
    return _frozen(np.linalg.solve(kkt, right)[:size])


# --------------------------------------------------------------------------
# Integral and projection
# --------------------------------------------------------------------------


def integral_curve(c: Any) -> Any:
    """Exact integral over [0, 1]: the mean of the control points (times ``L``)."""
    n = _degree(c.shape[0])
    weights = np.full((1, n + 1), 1.0 / (n + 1))
    out = _apply_axis0(weights, c)
    return out if _is_casadi(out) else out[0]


def integral_surface(surface: Any) -> Any:
    """Exact integral over the unit square: the mean of the control points.

    Each ``B_i^m`` integrates to ``1/(m+1)``; over [0, L] x [0, T] multiply by
    ``L * T``.  Returns the trailing component shape (a 1 x 1 matrix for CasADi).
    """
    m, n = _surface_degrees(surface)
    out = transform_surface(surface, np.full((1, m + 1), 1.0 / (m + 1)),
                            np.full((1, n + 1), 1.0 / (n + 1)))
    return out if _is_casadi(out) else out[0, 0]


def _distinct(x: np.ndarray) -> int:
    """How many distinct values ``x`` holds (``np.unique`` would import ``numpy.ma``: 10 ms
    of every command's start)."""
    return 0 if x.size == 0 else int(np.count_nonzero(np.diff(np.sort(x.ravel())))) + 1


def project_curve(x: Any, values: Any, n: int) -> np.ndarray:
    """Least-squares Bernstein coefficients of degree ``n`` for samples.

    ``values[k]`` (shape ``(len(x), ...)``) is the curve at parameter ``x[k]`` in
    [0, 1]; returns the ``(n+1, ...)`` coefficients minimizing
    ``sum_k ||c(x_k) - values[k]||^2``.  Needs at least ``n + 1`` distinct
    parameters.
    """
    x = np.asarray(x, dtype=float)
    values = np.asarray(values, dtype=float)
    if _distinct(x) < n + 1:
        raise ValueError(f"degree {n} needs at least {n + 1} distinct samples, got {len(x)}")
    flat = values.reshape(len(x), -1)
    coefficients, *_ = np.linalg.lstsq(basis(n, x), flat, rcond=None)
    return coefficients.reshape((n + 1, *values.shape[1:]))


# --------------------------------------------------------------------------
# Range of a scalar surface by branch and bound
# --------------------------------------------------------------------------


class NotDecided(RuntimeError):
    """A branch and bound that did not reach its tolerance within its patch budget.

    Raised by :func:`surface_range` here and by the certificate's searches
    (``solvers.rates``, ``solvers.clearance``): a bound that is neither proven
    nor refuted, which callers report as "not decided", never as a pass.
    """


@dataclass(frozen=True)
class RangeResult:
    """Certified range of a scalar surface on the unit square.

    The true minimum lies in ``[min_lower, min_upper]`` and the true maximum in
    ``[max_lower, max_upper]``; each interval is at most ``tol`` wide.
    ``argmin`` / ``argmax`` are the (s, t) of ``min_upper`` / ``max_lower``,
    values the surface attains.
    """

    min_lower: float
    min_upper: float
    argmin: tuple[float, float]
    max_lower: float
    max_upper: float
    argmax: tuple[float, float]
    tol: float
    patches: int

    @property
    def minimum(self) -> float:
        """An attained value within ``tol`` of the true minimum."""
        return self.min_upper

    @property
    def maximum(self) -> float:
        """An attained value within ``tol`` of the true maximum."""
        return self.max_lower


@cache
def halving_matrices(n: int) -> tuple[np.ndarray, np.ndarray]:
    """:func:`split_matrices` at 1/2, computed once per degree (read-only arrays)."""
    left, right = split_matrices(n, 0.5)
    return _frozen(left), _frozen(right)


def _minimize(surface: np.ndarray, tol: float, max_patches: int):
    """Branch and bound for the minimum of a scalar surface on the unit square.

    Bounds come from two Bernstein properties: the convex hull (a patch's
    minimum is at least its smallest control point) and the end-point values
    (a patch's corner control points are values of the surface, so the
    smallest of them is an upper bound on the minimum).  The patch with the
    lowest lower bound is split in half along the axis where its control
    points vary most, until no patch can hold a value below the best known one
    by more than ``tol``.
    """
    m, n = _surface_degrees(surface)
    left_s, right_s = halving_matrices(m)
    left_t, right_t = halving_matrices(n)

    best_value = np.inf
    best_point = (0.0, 0.0)
    pruned_lower = np.inf
    counter = 0
    heap: list[tuple[float, int, np.ndarray, tuple[float, float, float, float]]] = []

    def visit(patch: np.ndarray, box: tuple[float, float, float, float]) -> None:
        nonlocal best_value, best_point, counter, pruned_lower
        s0, s1, t0, t1 = box
        corners = (
            (patch[0, 0], s0, t0),
            (patch[0, -1], s0, t1),
            (patch[-1, 0], s1, t0),
            (patch[-1, -1], s1, t1),
        )
        for value, s, t in corners:
            if value < best_value:
                best_value, best_point = float(value), (s, t)
        lower = float(patch.min())
        if lower >= best_value - tol:
            pruned_lower = min(pruned_lower, lower)
            return
        counter += 1
        heapq.heappush(heap, (lower, counter, patch, box))

    visit(surface, (0.0, 1.0, 0.0, 1.0))
    visited = 1
    while heap:
        lower, _, patch, (s0, s1, t0, t1) = heapq.heappop(heap)
        if lower >= best_value - tol:
            pruned_lower = min(pruned_lower, lower)
            continue
        if visited >= max_patches:
            raise NotDecided(
                f"a surface's minimum did not reach tol={tol:g} within {max_patches} patches "
                f"(gap {best_value - lower:.3g}); raise max_patches or tol"
            )
        spread_s = np.abs(patch[1:] - patch[:-1]).max() if m > 0 else 0.0
        spread_t = np.abs(patch[:, 1:] - patch[:, :-1]).max() if n > 0 else 0.0
        if spread_s >= spread_t:
            mid = 0.5 * (s0 + s1)
            visit(left_s @ patch, (s0, mid, t0, t1))
            visit(right_s @ patch, (mid, s1, t0, t1))
        else:
            mid = 0.5 * (t0 + t1)
            visit(patch @ left_t.T, (s0, s1, t0, mid))
            visit(patch @ right_t.T, (s0, s1, mid, t1))
        visited += 2
    lower_bound = min(pruned_lower, best_value)
    return lower_bound, best_value, best_point, visited


def surface_minimum(surface: Any, tol: float = 1e-9, max_patches: int = 1_000_000):
    """The minimum alone of :func:`surface_range` (half its work): ``(lower, upper,
    (s, t) of upper, patches)`` with ``lower <= min <= upper <= lower + tol``, ``upper`` a
    value of the surface.  Raises :class:`NotDecided` as :func:`surface_range` does."""
    surface = np.asarray(surface, dtype=float)
    if surface.ndim != 2:
        raise ValueError(f"surface_minimum takes a scalar surface (m+1, n+1), got "
                         f"{surface.shape}")
    if not np.all(np.isfinite(surface)):
        raise ValueError("surface_minimum needs finite control points")
    if tol <= 0:
        raise ValueError(f"tol must be > 0, got {tol}")
    return _minimize(surface, tol, max_patches)


def surface_range(surface: Any, tol: float = 1e-9, max_patches: int = 1_000_000) -> RangeResult:
    """Exact minimum and maximum of a scalar surface on the unit square, to ``tol``.

    Branch and bound on the control points (convex hull bounds, end-point
    values, de Casteljau halving).  ``tol`` is absolute.  The result's
    intervals always contain the true extremes: this is what certifies a
    solution.  Raises :class:`NotDecided` if ``max_patches`` patches do not
    suffice (never returns an unproven bound).
    """
    surface = np.asarray(surface, dtype=float)
    if surface.ndim != 2:
        raise ValueError(f"surface_range takes a scalar surface (m+1, n+1), got {surface.shape}")
    if not np.all(np.isfinite(surface)):
        raise ValueError("surface_range needs finite control points")
    if tol <= 0:
        raise ValueError(f"tol must be > 0, got {tol}")
    min_lower, min_upper, argmin, visited_min = _minimize(surface, tol, max_patches)
    neg_lower, neg_upper, argmax, visited_max = _minimize(-surface, tol, max_patches)
    return RangeResult(
        min_lower=min_lower,
        min_upper=min_upper,
        argmin=argmin,
        max_lower=-neg_upper,
        max_upper=-neg_lower,
        argmax=argmax,
        tol=tol,
        patches=visited_min + visited_max,
    )
