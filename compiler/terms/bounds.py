"""The feasibility bounds of ``bounds.*``, in both formulations.

``certified`` (default) bounds the motion derived from the pose surfaces, so
each bound holds at every (s, t) (README, *Formulations*; ARCHITECTURE.md):

* an upper bound on a vector norm puts every refined control point of the
  vector surface in the ball of that radius (the ball is convex);
* the lower strain bound puts ``u . r_s >= nu_min`` on every control point of
  the product with a unit direction field ``u`` per patch (decision
  variables, :func:`directed_lower_bound`);
* body rates: ``omega = J(theta) theta_t`` and ``h = J(theta) theta_s`` with
  ``||J|| <= sqrt(1 + sin(pitch_max))`` while ``|pitch| <= pitch_max``.

``paper`` bounds the squared norms of the auxiliary fields l, h, v, w (the
seed paper's Eq. 3), which the motion satisfies only at control points.

Every row is scaled by its bound so that rows are of order one.
"""

from __future__ import annotations

from math import sin, sqrt

import casadi as ca
import numpy as np

from rodplan.compiler import bernstein as bz
from rodplan.compiler.hull import (
    Refinement,
    greville,
    patch_operator,
    refine,
    refine_components,
    stacked,
)
from rodplan.compiler.rows import Origin, Products, Rows, grid_points, rows
from rodplan.compiler.surfaces import Surfaces


def refined_ball(components: list[ca.SX], refinement: Refinement, refined=None):
    """``sum_k q_k^2`` at every refined control point of a vector surface, with the
    rows' points and patches.

    ``refined`` (:func:`~compiler.hull.refine_components` of ``components``)
    when the caller has refined them already.
    """
    refined = refined or refine_components(components, refinement)
    columns = [stacked(pieces) for pieces in refined]
    return sum(block**2 for block, _, _ in columns), columns[0][1], columns[0][2]


def refined_squared_norm(components: list[ca.SX], refinement: Refinement):
    """Every refined control point of the product surface ``||f||^2``.

    With a lift, the product's control points become auxiliary variables, so
    their elevation and splits are linear rows with constant Jacobians.
    (Lifting the pairwise products too makes the rows shorter but makes
    MUMPS's factorization far slower, measured on Case 1 when this was chosen;
    see the git log of these lines.)
    """
    squared = bz.squared_norm_surface(components)
    if refinement.lift is not None and not refinement.identity:
        squared = refinement.lift(squared)
    return stacked(refine(squared, refinement))


DIRECTION_DEGREE = (1, 1)
"""Degrees (in s, t) of the direction field of one patch in a directed lower bound."""


def direction_shape(patches: int) -> tuple[int, int, int, int]:
    """Layout shape of the direction fields of ``patches`` patches: ``(P, a+1, b+1, 3)``."""
    a, b = DIRECTION_DEGREE
    return (patches, a + 1, b + 1, 3)


def direction_components(directions: ca.SX, patch: int) -> list[ca.SX]:
    """The three ``(a+1, b+1)`` component matrices of one patch's direction field.

    ``directions`` is the block as ``Layout.entries`` gives it: ``(P, (a+1)(b+1) 3)``,
    entry ``[k, (i (b+1) + j) 3 + c]``.
    """
    a, b = DIRECTION_DEGREE
    return [ca.reshape(directions[patch, [(i * (b + 1) + j) * 3 + c
                                           for j in range(b + 1) for i in range(a + 1)]],
                       a + 1, b + 1)
            for c in range(3)]


def directed_lower_bound(components: list[ca.SX], directions: ca.SX, bound: float,
                         refinement: Refinement, origin: Origin, refined=None) -> list[Rows]:
    """``||f(s, t)|| >= bound`` everywhere, by a unit direction field per patch.

    On each patch P a low-degree field ``u_P`` (control points in the unit
    ball, so ``||u_P|| <= 1`` everywhere) with ``u_P . f >= bound`` on every
    control point of the product surface (degree + ``DIRECTION_DEGREE``):
    then ``||f|| >= u_P . f >= bound`` on P by Cauchy-Schwarz and the convex
    hull.  Each row couples a few control points of f with four directions,
    where the product surface ``||f||^2`` coupled all of f's: the KKT system
    stays sparse.  Tight where ``u_P`` follows ``f / ||f||``.  ``refined`` as
    for :func:`refined_ball`.
    """
    refined = refined or refine_components(components, refinement)
    written = Products(
        tuple(tuple(direction_components(directions, k)) for k in range(len(refinement.patches))),
        tuple(tuple(refined[c][k].block for c in range(3))
              for k in range(len(refinement.patches))),
        bound)
    points, patches = [], []
    for k, (rows_, cols_) in enumerate(written.shapes()):
        s0, s1, t0, t1 = refined[0][k].rectangle
        points.append(grid_points(greville(rows_ - 1, s0, s1), greville(cols_ - 1, t0, t1)))
        patches.append(np.full(rows_ * cols_, k))
    unit = directions[:, 0::3] ** 2 + directions[:, 1::3] ** 2 + directions[:, 2::3] ** 2
    centers = np.repeat(refinement.patches.centers(), unit.size2(), axis=0)
    return [
        rows(written.expr(), 1.0, np.inf, origin, np.concatenate(points),
             np.concatenate(patches), written=written),
        rows(ca.vec(unit.T), -np.inf, 1.0,
             Origin(origin.key, f"{origin.label}: unit directions", origin.position), centers,
             np.repeat(np.arange(len(refinement.patches)), unit.size2())),
    ]


def direction_guess(values: np.ndarray, patches, fallback=(0.0, 0.0, 1.0)) -> np.ndarray:
    """Directions ``(P, a+1, b+1, 3)`` from a numeric vector surface ``(m+1, n+1, 3)``.

    Each patch's field interpolates ``f / ||f||`` at the Greville points of
    its degree (for (1, 1): the patch's corners).
    """
    a, b = DIRECTION_DEGREE
    out = np.zeros(direction_shape(len(patches)))
    for k, (s0, s1, t0, t1) in enumerate(patches.rectangles):
        sample = bz.evaluate_surface(values, greville(a, s0, s1), greville(b, t0, t1))
        norm = np.linalg.norm(sample, axis=-1, keepdims=True)
        out[k] = np.where(norm > 1e-12, sample / np.maximum(norm, 1e-12), np.asarray(fallback))
    return out


FIT_ITERATIONS = 200
"""Projected-gradient steps of :func:`fit_directions` per patch (each a few small matrix
products)."""

FIT_GAIN = 0.9
""":func:`fit_directions` keeps a fitted field only where it brings the patch's largest
row violation below this fraction of the interpolated field's."""


def fit_directions(values: np.ndarray, patches, bound: float, elevate: tuple[int, int] = (0, 0),
                   fallback=(0.0, 0.0, 1.0), iterations: int = FIT_ITERATIONS) -> np.ndarray:
    """Directions ``(P, a+1, b+1, 3)`` for a numeric vector surface ``f`` ``(m+1, n+1, 3)``
    that meet :func:`directed_lower_bound`'s rows ``u . f >= bound`` as nearly as they can.

    Once ``f`` is fixed the rows are linear in the field, ``A u >= 1`` (A: the product's
    control points per unit of each control point of u, over ``bound``), so each patch's
    field is fitted by minimizing the convex ``||max(0, 1 - A u)||^2`` over control points
    in the unit ball: accelerated projected gradient (FISTA) from :func:`direction_guess`,
    which interpolates ``f / ||f||`` at the patch's corners and is kept where it meets every
    row.  A fit that does not bring the patch's largest violation below ``FIT_GAIN`` times
    the interpolated field's is dropped too: the field then cannot follow ``f`` (as where
    the straight guess of ``baton_turn.yaml`` passes r_s through zero), and its compromise
    was measured a worse start than the unit field.

    Why: the rows a start violates carry multipliers that IPOPT's first iterations
    inflate (to 1e8 on Case 1 at (10, 10)), and the Hessian perturbation that follows
    them turns its steps into gradient steps.  Measured with ``bench/solve.py`` (see the
    git log of these lines): Case 1 at (6, 6) 50 -> 38 iterations, (8, 8) 94 -> 68,
    (10, 10) 108 -> 64, the arc past a ball 110 -> 74, the 10x helix 50 -> 32, the same
    optima.
    """
    a, b = DIRECTION_DEGREE
    m, n = values.shape[0] - 1, values.shape[1] - 1
    ks, kt = elevate
    out = direction_guess(values, patches, fallback)
    basis = np.eye((a + 1) * (b + 1)).reshape(-1, a + 1, b + 1)
    for k, (s0, s1, t0, t1) in enumerate(patches.rectangles):
        s_matrix, t_matrix = patch_operator(m, ks, s0, s1), patch_operator(n, kt, t0, t1)
        block = np.einsum("ia,abc,jb->ijc", s_matrix, values, t_matrix)
        columns = [bz.product_surface(e, block[:, :, c]).reshape(-1)
                   for e in basis for c in range(3)]  # u's entry (i, j, c), C order
        matrix = np.stack(columns, axis=1) / bound
        start = out[k].reshape(-1)
        before = float(np.max(1.0 - matrix @ start))
        if before <= 0.0:
            continue
        fitted = _fit_field(matrix, start, iterations)
        if float(np.max(1.0 - matrix @ fitted)) < FIT_GAIN * before:
            out[k] = fitted.reshape(a + 1, b + 1, 3)
    return out


def _fit_field(matrix: np.ndarray, start: np.ndarray, iterations: int) -> np.ndarray:
    """FISTA on ``||max(0, 1 - A u)||^2`` with every triple of u in the unit ball."""
    step = 1.0 / (2.0 * max(np.linalg.norm(matrix, 2) ** 2, 1e-300))
    previous, y, momentum = start, start, 1.0
    for _ in range(iterations):
        gap = np.maximum(0.0, 1.0 - matrix @ y)
        current = _unit_balls(y + 2.0 * step * (matrix.T @ gap))
        following = 0.5 * (1.0 + sqrt(1.0 + 4.0 * momentum**2))
        y = current + (momentum - 1.0) / following * (current - previous)
        previous, momentum = current, following
    return previous


def _unit_balls(u: np.ndarray) -> np.ndarray:
    """Each consecutive triple of ``u`` projected onto the unit ball."""
    triples = u.reshape(-1, 3)  # the norms as np.linalg.norm has them, without its overhead
    norms = np.maximum(np.sqrt(np.add.reduce(triples * triples, axis=1, keepdims=True)), 1.0)
    return (triples / norms).reshape(-1)


def rate_gain(pitch_max):
    """The bound ``sqrt(1 + sin(pitch_max))`` on ``||J(theta)||`` (``0 < pitch_max < pi/2``,
    as ``bounds.pitch`` is validated): a number, or a CasADi expression of a parameter."""
    if isinstance(pitch_max, ca.SX):
        return ca.sqrt(1.0 + ca.sin(pitch_max))
    return sqrt(1.0 + sin(min(abs(pitch_max), np.pi / 2)))


# ----------------------------------------------------------------- certified


def speed_certified(surfaces: Surfaces, v_max: float, refinement: Refinement,
                    origin: Origin) -> Rows:
    """``||r_t|| <= v_max`` everywhere: ``||D_t r||^2 / (v_max^2 T) - T <= 0``.

    (Quadratic over linear: convex in (r, T) for T > 0, where the equivalent
    ``||D_t r||^2 / v_max^2 - T^2`` is not.)
    """
    squared, points, patches = refined_ball(Surfaces.d_t(surfaces.r), refinement)
    return rows(_over_horizon(squared / v_max**2, surfaces.horizon), -np.inf, 0.0, origin,
                points, patches)


def _over_horizon(squared: ca.SX, horizon: ca.SX) -> ca.SX:
    """``squared / T - T``: ``<= 0`` iff ``squared <= T^2``, convex in T > 0."""
    return squared / horizon - horizon


def acceleration_certified(surfaces: Surfaces, a_max: float, refinement: Refinement,
                           origin: Origin) -> Rows:
    """``||r_tt|| <= a_max`` everywhere: ``||D_tt r||^2 / a_max^2 - T^4 <= 0``."""
    second = Surfaces.d_t(Surfaces.d_t(surfaces.r))
    squared, points, patches = refined_ball(second, refinement)
    return rows(squared / a_max**2 - surfaces.horizon**4, -np.inf, 0.0, origin, points,
                patches)


def strain_certified(surfaces: Surfaces, nu_min: float, nu_max: float, directions: ca.SX | None,
                     refinement: Refinement, origin: Origin) -> list[Rows]:
    """``nu_min <= ||r_s|| <= nu_max`` everywhere.

    The upper bound by the ball on ``D_s r``, the lower one by a direction
    field per patch (:func:`directed_lower_bound`; none when ``nu_min`` is 0,
    where ``directions`` is ``None``).
    """
    derivative = Surfaces.d_s(surfaces.r)
    scale = surfaces.length
    refined = refine_components(derivative, refinement)
    upper, upper_points, patches = refined_ball(derivative, refinement, refined)
    out = [rows(upper / (nu_max * scale) ** 2, -np.inf, 1.0,
                Origin(origin.key, f"{origin.label}, upper", origin.position), upper_points,
                patches)]
    if directions is not None:
        out.extend(directed_lower_bound(
            derivative, directions, nu_min * scale, refinement,
            Origin(origin.key, f"{origin.label}, lower", origin.position), refined))
    return out


def bending_certified(surfaces: Surfaces, mu_max: float, pitch_max: float,
                      refinement: Refinement, origin: Origin) -> Rows:
    """``||h|| <= mu_max`` everywhere, from ``h = J(theta) theta_s``."""
    radius = mu_max * surfaces.length / rate_gain(pitch_max)
    squared, points, patches = refined_ball(Surfaces.d_s(surfaces.theta), refinement)
    return rows(squared / radius**2, -np.inf, 1.0, origin, points, patches)


def angular_rate_certified(surfaces: Surfaces, w_max: float, pitch_max: float,
                           refinement: Refinement, origin: Origin) -> Rows:
    """``||omega|| <= w_max`` everywhere, from ``omega = J(theta) theta_t``
    (``||D_t theta||^2 / (radius^2 T) - T <= 0``, as for the speed)."""
    radius = w_max / rate_gain(pitch_max)
    squared, points, patches = refined_ball(Surfaces.d_t(surfaces.theta), refinement)
    return rows(_over_horizon(squared / radius**2, surfaces.horizon), -np.inf, 0.0, origin,
                points, patches)


def pitch(surfaces: Surfaces, pitch_max: float, origin: Origin) -> Rows:
    """``|pitch| <= pitch_max`` on every control point of the pitch surface (convex hull)."""
    m, n = surfaces.degree
    return rows(ca.vec(surfaces.theta[1]) / pitch_max, -1.0, 1.0, origin,
                grid_points(greville(m), greville(n)))


# --------------------------------------------------------------------- paper


def squared_norm_bound(components: list[ca.SX], ratio: float | None, upper,
                       refinement: Refinement, origin: Origin) -> Rows:
    """The seed's bound on an auxiliary field: ``(ratio upper)^2 <= ||f||^2 <= upper^2``
    on every (refined) control point of the product surface ``||f||^2`` (``ratio``,
    a number, is ``lower / upper``; ``None`` for no lower bound)."""
    squared, points, patches = refined_squared_norm(components, refinement)
    low = -np.inf if ratio is None else ratio**2
    return rows(squared / upper**2, low, 1.0, origin, points, patches)
