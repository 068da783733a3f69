"""Certified maxima of the body rates ``norm(J(theta) theta_s)`` and ``norm(J(theta) theta_t)``.

These are not polynomials (J holds sines and cosines of the Euler angles), so
:func:`compiler.bernstein.surface_range` does not apply directly.  For the
Z-Y-X convention of :func:`compiler.rotations.rate_entries`,

    J^T J = [[1, 0, -sin p], [0, 1, 0], [-sin p, 0, 1]],

so for the derivative ``d`` of theta along s or t

    norm(J d)^2 = A - 2 sin(p) B,   A = norm(d)^2,   B = d_roll d_yaw,

with A and B exact Bernstein surfaces and p the pitch surface.  A branch and
bound over patches of the unit square bounds it.  On a patch, with p_c the
pitch at its centre and delta the largest distance of its pitch control
points from p_c, Taylor's theorem gives
sin p = sin p_c + cos p_c (p - p_c) + R, |R| <= (p - p_c)^2 / 2, so

    norm(J d)^2 <= g + delta^2 max|B|,
    g = A - 2 (sin p_c - p_c cos p_c) B - 2 cos(p_c) (p B),

where g is a Bernstein surface (``p B`` is an exact product) bounded by its
largest control point (convex hull).  Both terms shrink like the patch's size
squared, as in :func:`compiler.bernstein.surface_range`.  At the patch corners
A, B and p are attained values (end-point property).  The patch with the
largest upper bound is halved until that bound is within ``tol`` of a value
attained.
"""

from __future__ import annotations

import heapq
import math
from dataclasses import dataclass

import numpy as np

from rodplan.compiler import bernstein as bz


@dataclass(frozen=True)
class RateRange:
    """The maximum of a body-rate norm: in ``[lower, upper]``; ``lower`` attained at
    ``(s_unit, t_unit)``; ``patches`` visited."""

    lower: float
    upper: float
    s_unit: float
    t_unit: float
    patches: int


def _halve(patch: np.ndarray, axis: int, side: int) -> np.ndarray:
    n = patch.shape[axis] - 1
    operator = bz.halving_matrices(n)[side]
    return operator @ patch if axis == 0 else patch @ operator.T


def _spread(patch: np.ndarray, axis: int) -> float:
    return float(np.abs(np.diff(patch, axis=axis)).max()) if patch.shape[axis] > 1 else 0.0


def _split_axis(a: np.ndarray, b: np.ndarray, pb: np.ndarray, p: np.ndarray) -> int:
    """The axis whose halving shrinks the bound most: the variation of the polynomial
    part along it, plus that of the pitch times its weight in the remainder."""
    weight = float(np.abs(b).max()) * float(np.abs(p - p.mean()).max())
    scores = [_spread(a, axis) + _spread(b, axis) + _spread(pb, axis)
              + _spread(p, axis) * weight for axis in (0, 1)]
    return 0 if scores[0] >= scores[1] else 1


def rate_range(theta: np.ndarray, axis: int, scale: float, tol: float = 1e-9,
               max_patches: int = 200_000) -> RateRange:
    """Certified maximum of ``norm(J(theta) d theta / d x)`` over the unit square.

    Parameters
    ----------
    theta
        Control points ``(m+1, n+1, 3)`` of roll, pitch, yaw over (s/L, t/T).
    axis
        0 for d/ds (bending), 1 for d/dt (angular rate).
    scale
        L or T: the derivative of the unit-square surface is divided by it.
    tol
        Absolute width of the result on the squared norm.

    Raises
    ------
    RuntimeError
        When ``max_patches`` patches do not reach ``tol`` (no unproven bound).
    """
    theta = np.asarray(theta, dtype=float)
    d = bz.derivative_surface(theta, axis) / scale
    p = theta[..., 1]
    b = bz.product_surface(d[..., 0], d[..., 2])
    pb = bz.product_surface(p, b)
    ks, kt = pb.shape[0] - b.shape[0], pb.shape[1] - b.shape[1]
    a = bz.elevate_surface(bz.squared_norm_surface(d), ks, kt)
    b = bz.elevate_surface(b, ks, kt)
    best = {"value": -np.inf, "point": (0.0, 0.0), "pruned": -np.inf}
    heap: list[tuple[float, int, tuple]] = []
    counter = 0

    def visit(pa, pb_, ppb, pp, box) -> None:
        nonlocal counter
        s0, s1, t0, t1 = box
        for i, j, s, t in ((0, 0, s0, t0), (0, -1, s0, t1), (-1, 0, s1, t0), (-1, -1, s1, t1)):
            value = pa[i, j] - 2.0 * math.sin(pp[i, j]) * pb_[i, j]
            if value > best["value"]:
                best["value"], best["point"] = float(value), (s, t)
        centre = float(bz.evaluate_surface(pp, [0.5], [0.5])[0, 0])
        delta = float(np.abs(pp - centre).max())
        sine, cosine = math.sin(centre), math.cos(centre)
        g = pa - 2.0 * (sine - centre * cosine) * pb_ - 2.0 * cosine * ppb
        upper = float(g.max()) + delta**2 * float(np.abs(pb_).max())
        if upper > best["value"] + tol:
            counter += 1
            heapq.heappush(heap, (-upper, counter, (pa, pb_, ppb, pp, box)))
        else:
            best["pruned"] = max(best["pruned"], upper)

    visit(a, b, pb, p, (0.0, 1.0, 0.0, 1.0))
    visited = 1
    while heap:
        negative, _, (pa, pb_, ppb, pp, box) = heapq.heappop(heap)
        if -negative <= best["value"] + tol:
            best["pruned"] = max(best["pruned"], -negative)
            continue
        if visited >= max_patches:
            raise bz.NotDecided(f"rate_range did not reach tol={tol:g} within {max_patches} "
                               f"patches (gap {-negative - best['value']:.3g})")
        s0, s1, t0, t1 = box
        along = _split_axis(pa, pb_, ppb, pp)
        middle = 0.5 * (s0 + s1) if along == 0 else 0.5 * (t0 + t1)
        boxes = ((s0, middle, t0, t1), (middle, s1, t0, t1)) if along == 0 else \
            ((s0, s1, t0, middle), (s0, s1, middle, t1))
        for side, child in enumerate(boxes):
            visit(*(_halve(patch, along, side) for patch in (pa, pb_, ppb, pp)), child)
        visited += 2
    proven = max(best["value"], best["pruned"])
    lower = math.sqrt(max(best["value"], 0.0))
    upper = math.sqrt(max(proven, 0.0))
    return RateRange(lower, upper, best["point"][0], best["point"][1], visited)
