"""Patches, refinement and the direction-field lower bound, against direct evaluation."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rodplan.compiler import bernstein as bz
from rodplan.compiler.guess import route_around
from rodplan.compiler.hull import Patches, Refinement, refine
from rodplan.compiler.rows import Origin
from rodplan.compiler.terms.bounds import (
    DIRECTION_DEGREE,
    directed_lower_bound,
    direction_components,
    direction_guess,
    direction_shape,
    fit_directions,
)


@settings(max_examples=40, deadline=None)
@given(st.integers(1, 7), st.floats(0.0, 0.9), st.floats(0.05, 1.0), st.integers(0, 10**6))
def test_restriction_matches_the_curve_on_the_sub_interval(n, start, width, seed):
    stop = min(start + width, 1.0)
    coefficients = np.random.default_rng(seed).normal(size=(n + 1, 2))
    restricted = bz.restriction_matrix(n, start, stop) @ coefficients
    x = np.linspace(0.0, 1.0, 9)
    assert np.allclose(bz.evaluate_curve(restricted, x),
                       bz.evaluate_curve(coefficients, start + (stop - start) * x), atol=1e-12)


def test_restriction_refuses_an_empty_interval():
    with pytest.raises(ValueError, match="start < stop"):
        bz.restriction_matrix(3, 0.5, 0.5)


def test_patches_split_and_locate():
    grid = Patches.grid(2, 3)
    assert len(grid) == 6
    assert grid.rectangles[4] == (0.5, 1.0, 1 / 3, 2 / 3)
    halved = Patches().split(0, axis=1)
    assert halved.rectangles == ((0.0, 1.0, 0.0, 0.5), (0.0, 1.0, 0.5, 1.0))
    quartered = halved.split(1)
    assert len(quartered) == 5
    assert quartered.locate(0.75, 0.9) == 4
    area = sum((s1 - s0) * (t1 - t0) for s0, s1, t0, t1 in quartered.rectangles)
    assert area == pytest.approx(1.0)


@pytest.mark.parametrize("lift", [False, True])
def test_refined_patches_are_the_surface_on_each_rectangle(lift):
    rng = np.random.default_rng(3)
    surface = rng.normal(size=(5, 4))
    patches = Patches.grid(2, 1).split(1)  # one half in s, and the other in quarters
    symbol = ca.SX.sym("c", 5, 4)
    lifted: list = []

    def lifting(expr, linear=None):
        lifted.append(expr)
        # each patch says how it was made: S surface T^T
        source, s_operator, t_operator = linear
        made = ca.Function("made", [symbol], [expr - bz.transform_surface(source, s_operator,
                                                                          t_operator)])
        assert np.abs(np.array(made(surface))).max() == 0.0
        return expr

    pieces = refine(symbol, Refinement((1, 2), patches, lifting if lift else None))
    evaluate = ca.Function("f", [symbol], [piece.block for piece in pieces])
    x = np.linspace(0.0, 1.0, 5)
    for piece, block in zip(pieces, evaluate(surface), strict=True):
        s0, s1, t0, t1 = piece.rectangle
        block = np.array(block)
        assert block.shape == (6, 6)
        assert np.allclose(bz.evaluate_surface(block, x, x),
                           bz.evaluate_surface(surface, s0 + (s1 - s0) * x, t0 + (t1 - t0) * x))
        assert piece.points.shape == (36, 2)
    # elevation alone is never lifted; every patch that restricts is, in one stage
    assert len(lifted) == (5 if lift else 0)


def test_the_directed_product_is_the_dot_product_of_the_two_fields():
    """Numeric against symbolic: the rows are u . f at the product's control points."""
    rng = np.random.default_rng(7)
    f = rng.normal(size=(4, 3, 3))
    patches = Patches.grid(2, 2)
    directions = rng.normal(size=direction_shape(len(patches)))
    components = [ca.SX.sym(f"f{k}", 4, 3) for k in range(3)]
    block = ca.SX.sym("u", len(patches), directions[0].size)
    rows = directed_lower_bound(components, block, 1.0, Refinement(patches=patches),
                                Origin("bounds.strain", "test"))
    evaluate = ca.Function("rows", [*components, block], [rows[0].expr, rows[1].expr])
    products, units = (np.array(v).reshape(-1) for v in evaluate(
        *[f[..., k] for k in range(3)], directions.reshape(len(patches), -1)))
    a, b = DIRECTION_DEGREE
    size = (3 + a + 1) * (2 + b + 1)
    x = np.linspace(0.0, 1.0, 6)
    for k, (s0, s1, t0, t1) in enumerate(patches.rectangles):
        product = products[k * size:(k + 1) * size].reshape(2 + b + 1, 3 + a + 1).T
        direct = np.einsum("ijc,ijc->ij", bz.evaluate_surface(directions[k], x, x),
                           bz.evaluate_surface(f, s0 + (s1 - s0) * x, t0 + (t1 - t0) * x))
        assert np.allclose(bz.evaluate_surface(product, x, x), direct, atol=1e-12)
        assert np.allclose(units[4 * k:4 * (k + 1)],
                           (directions[k] ** 2).sum(axis=-1).reshape(-1))
    symbolic = [np.array(ca.Function("u", [block], direction_components(block, k))(
        directions.reshape(len(patches), -1))[c]) for k in range(1) for c in range(3)]
    assert np.allclose(np.stack(symbolic, axis=-1), directions[0])


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 10**6))
def test_rows_that_hold_prove_the_norm_bound_everywhere(seed):
    """Soundness: wherever every row holds, ||f|| >= bound on a dense grid."""
    rng = np.random.default_rng(seed)
    f = rng.normal(size=(4, 4, 3)) * 0.3 + rng.normal(size=3)
    patches = Patches.grid(2, 2)
    directions = direction_guess(f, patches)
    components = [ca.SX.sym(f"f{k}", 4, 4) for k in range(3)]
    block = ca.SX.sym("u", len(patches), directions[0].size)
    rows = directed_lower_bound(components, block, 1.0, Refinement(patches=patches),
                                Origin("k", "test"))
    evaluate = ca.Function("rows", [*components, block], [rows[0].expr])
    products = np.array(evaluate(*[f[..., k] for k in range(3)],
                                 directions.reshape(len(patches), -1))).reshape(-1)
    bound = float(products.min())
    if bound <= 0:
        return  # the rows prove nothing positive for this draw
    grid = np.linspace(0.0, 1.0, 41)
    norms = np.linalg.norm(bz.evaluate_surface(f, grid, grid), axis=-1)
    assert norms.min() >= bound - 1e-12


def _row_values(f: np.ndarray, directions: np.ndarray, bound: float, patches: Patches,
                elevate=(0, 0)) -> tuple[np.ndarray, np.ndarray]:
    """The compiler's own rows (products / bound, and |u|^2) at numeric f and directions."""
    m, n = f.shape[0] - 1, f.shape[1] - 1
    components = [ca.SX.sym(f"f{k}", m + 1, n + 1) for k in range(3)]
    block = ca.SX.sym("u", len(patches), directions[0].size)
    rows = directed_lower_bound(components, block, bound,
                                Refinement(elevate=elevate, patches=patches), Origin("k", "t"))
    evaluate = ca.Function("rows", [*components, block], [rows[0].expr, rows[1].expr])
    products, units = evaluate(*[f[..., k] for k in range(3)],
                               directions.reshape(len(patches), -1))
    return np.array(products).reshape(-1), np.array(units).reshape(-1)


@pytest.mark.parametrize("elevate", [(0, 0), (1, 2)])
def test_fitted_directions_meet_more_of_the_compilers_rows(elevate):
    """A surface whose direction turns by 150 degrees across t: the corners' unit field
    violates the rows in the middle; the fit lowers the worst violation of the very rows
    the compiler writes, and keeps every control point in the unit ball."""
    angle = np.linspace(0.0, np.radians(150.0), 5)
    f = np.stack([np.cos(angle), np.sin(angle), np.zeros(5)], axis=-1)
    f = np.repeat(f[None], 4, axis=0) * np.linspace(1.0, 1.5, 4)[:, None, None]
    patches = Patches.grid(1, 2)
    bound = 0.8
    interpolated = direction_guess(f, patches)
    fitted = fit_directions(f, patches, bound, elevate)
    before, _ = _row_values(f, interpolated, bound, patches, elevate)
    after, units = _row_values(f, fitted, bound, patches, elevate)
    assert (1.0 - after).max() < 0.9 * (1.0 - before).max()
    assert units.max() <= 1.0 + 1e-12


def test_a_field_that_meets_its_rows_is_kept():
    rng = np.random.default_rng(3)
    f = np.array([1.0, 0.2, 0.0]) + 0.05 * rng.normal(size=(4, 3, 3))
    patches = Patches.grid(2, 1)
    assert np.array_equal(fit_directions(f, patches, 0.5), direction_guess(f, patches))


def test_a_fit_that_cannot_lower_the_worst_row_is_dropped():
    """Where f vanishes (as r_s does where the baton's straight guess collapses the line)
    some product control points are 0 whatever the field, no fit lowers the worst row,
    and the corners' unit field is kept; the same surface without the zeros is fitted."""
    angle = np.linspace(0.0, np.radians(150.0), 5)
    f = np.stack([np.cos(angle), np.sin(angle), np.zeros(5)], axis=-1)
    f = np.repeat(f[None], 4, axis=0)
    f[:2] = 0.0
    patches = Patches.grid(1, 1)
    assert np.array_equal(fit_directions(f, patches, 0.8), direction_guess(f, patches))
    g = np.repeat(np.stack([np.cos(angle), np.sin(angle), np.zeros(5)], axis=-1)[None], 4, 0)
    assert not np.array_equal(fit_directions(g, patches, 0.8), direction_guess(g, patches))


def test_route_around_pushes_interior_control_points_out_of_a_ball():
    start = np.stack([np.linspace(-1, 1, 4), np.zeros(4), np.zeros(4)], axis=1)
    r = np.repeat(start[:, None, :], 5, axis=1)
    frame = (np.zeros(3), np.eye(3) / 0.5)
    routed = route_around(r, [frame])
    assert np.array_equal(routed[:, 0], r[:, 0])
    assert np.array_equal(routed[:, -1], r[:, -1])
    radius = np.linalg.norm(routed[:, 1:-1], axis=-1)
    assert radius.min() >= 1.25 * 0.5 - 1e-12
    untouched = np.linalg.norm(r[:, 1:-1], axis=-1) >= 0.625
    assert np.array_equal(routed[:, 1:-1][untouched], r[:, 1:-1][untouched])
