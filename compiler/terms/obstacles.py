"""Obstacle avoidance over the whole surface r(s, t), one function per shape.

Rows are put on the (elevated, split) control points of r, so by the convex
hull property every point of the rod, not just every agent, keeps its margin.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from compiler import bernstein as bz
from compiler.hull import Refinement, refine
from compiler.rows import Origin, Rows, grid_points, rows
from compiler.surfaces import Surfaces
from compiler.terms.bounds import refined_squared_norm


def sphere(surfaces: Surfaces, center, radius: float, margin: float, refinement: Refinement,
           origin: Origin) -> Rows:
    """``||r - c||^2 >= (rho + eps)^2`` on the product surface (degree (2m, 2n))."""
    offset = [component - float(c) for component, c in zip(surfaces.r, center, strict=True)]
    refined, points = refined_squared_norm(offset, refinement)
    return rows(refined / (radius + margin) ** 2, 1.0, np.inf, origin, points)


def ellipsoid_scale(semi_axes, margin: float) -> np.ndarray:
    """Semi-axes of an ellipsoid that contains the obstacle grown by ``margin``.

    ``a (1 + eps / min(a))``: the scaled ellipsoid contains the Minkowski sum of
    the ellipsoid and the ball of radius eps (``a + eps`` per axis does not when
    the axes differ).
    """
    semi_axes = np.asarray(semi_axes, dtype=float)
    return semi_axes * (1.0 + margin / semi_axes.min())


def ellipsoid(surfaces: Surfaces, center, semi_axes, rotation: np.ndarray, margin: float,
              refinement: Refinement, origin: Origin) -> Rows:
    """``||diag(1/a') Q^T (r - c)||^2 >= 1`` with ``a'`` from :func:`ellipsoid_scale`."""
    axes = ellipsoid_scale(semi_axes, margin)
    offset = [component - float(c) for component, c in zip(surfaces.r, center, strict=True)]
    local = [sum(float(rotation[b, k]) * offset[b] for b in range(3)) / axes[k] for k in range(3)]
    refined, points = refined_squared_norm(local, refinement)
    return rows(refined, 1.0, np.inf, origin, points)


def separating_planes(surfaces: Surfaces, planes: ca.SX, vertices: np.ndarray, margin: float,
                      refinement: Refinement, origin: Origin) -> list[Rows]:
    """Convex obstacles given by vertices (boxes, polytopes): one plane per patch.

    ``planes`` is ``(p q, 4)``: for patch k, ``(a_k, b_k)`` with
    ``a_k . x >= b_k + eps`` at every control point x of the patch,
    ``a_k . q <= b_k`` at every vertex q, and ``||a_k|| = 1``, so the plane
    separates the whole patch from the obstacle by at least eps.
    """
    (ks, kt), (p, q) = refinement.elevate, refinement.split
    m, n = surfaces.degree
    size_s, size_t = m + ks + 1, n + kt + 1
    refined = [refine(c, refinement) for c in surfaces.r]
    _, s, t = refined[0]
    # plane k = a q + b (row-major over patches) broadcast onto its block of control points
    spread = ca.DM(np.ones((size_s, size_t)))
    normal = [ca.kron(ca.reshape(planes[:, k], q, p).T, spread) for k in range(3)]
    offset = ca.kron(ca.reshape(planes[:, 3], q, p).T, spread)
    clearance = sum(normal[k] * refined[k][0] for k in range(3)) - offset
    centers = np.array([((a + 0.5) / p, (b + 0.5) / q) for a in range(p) for b in range(q)])
    vertices = np.asarray(vertices, dtype=float)
    vertex_side = ca.mtimes(planes[:, :3], ca.DM(vertices.T)) - ca.repmat(planes[:, 3], 1,
                                                                          len(vertices))
    unit = ca.sum2(planes[:, :3] ** 2)

    def part(label: str) -> Origin:
        return Origin(origin.key, f"{origin.label}: {label}", origin.position)

    return [
        rows(clearance, margin, np.inf, part("rod side of each plane"), grid_points(s, t)),
        rows(vertex_side, -np.inf, 0.0, part("obstacle side of each plane"),
             np.tile(centers, (len(vertices), 1))),
        rows(unit, 1.0, 1.0, part("unit plane normals"), centers),
    ]


def halfspace(surfaces: Surfaces, normal, point, margin: float, refinement: Refinement,
              origin: Origin) -> Rows:
    """``n . (r - point) >= eps`` (``n`` normalized), linear in the control points."""
    normal = np.asarray(normal, dtype=float)
    normal = normal / np.linalg.norm(normal)
    height = sum(float(normal[k]) * surfaces.r[k] for k in range(3)) - float(normal @ point)
    refined, s, t = refine(height, refinement)
    return rows(ca.vec(refined), margin, np.inf, origin, grid_points(s, t))


def plane_guess(r: np.ndarray, vertices: np.ndarray, split: tuple[int, int]) -> np.ndarray:
    """Initial separating planes ``(p q, 4)`` for a numeric r ``(m+1, n+1, 3)``.

    For each patch: the unit direction from the obstacle's centroid to the
    patch's centroid, offset to touch the obstacle.
    """
    p, q = split
    patches = bz.subdivide_surface(r, p, q)
    centroid = vertices.mean(axis=0)
    planes = np.zeros((p * q, 4))
    for a in range(p):
        for b in range(q):
            direction = patches[a, b].reshape(-1, 3).mean(axis=0) - centroid
            norm = np.linalg.norm(direction)
            direction = direction / norm if norm > 1e-12 else np.array([0.0, 0.0, 1.0])
            planes[a * q + b] = [*direction, float((vertices @ direction).max())]
    return planes
