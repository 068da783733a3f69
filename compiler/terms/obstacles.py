"""Obstacle avoidance over the whole surface r(s, t), one function per shape.

Rows are put on the (elevated, split) control points of r, so by the convex
hull property every point of the rod, not just every agent, keeps its margin.
"""

from __future__ import annotations

from dataclasses import replace

import casadi as ca
import numpy as np

from rodplan.compiler.hull import Patches, Refinement, refine, stacked
from rodplan.compiler.rows import Origin, Rows, rows
from rodplan.compiler.surfaces import Surfaces
from rodplan.compiler.terms.bounds import directed_lower_bound
from rodplan.dsl import geometry


def seen_from(r: np.ndarray, shape, horizon: float) -> np.ndarray:
    """Numeric control points of r as seen from ``shape``: r less its offset
    ``v t + a t^2 / 2`` for one that moves (:func:`drifted`'s surfaces in numbers), r
    itself for one at rest.  ``r`` is ``(..., n+1, 3)``, time the axis before the last:
    a rod's ``(m+1, n+1, 3)``, a sheet's ``(m1+1, m2+1, n+1, 3)``."""
    if not geometry.is_moving(shape):
        return r
    return r - geometry.offset_coefficients(shape, horizon, r.shape[-2] - 1)


def drifted(surfaces: Surfaces, velocity, acceleration=None) -> Surfaces:
    """The surfaces as seen from an obstacle moving at ``velocity`` (and ``acceleration``):
    r(s, t) - (v t + a t^2 / 2) (:func:`drifted_components` of r)."""
    return replace(surfaces, r=drifted_components(surfaces.r, velocity, acceleration,
                                                  surfaces.horizon))


def drifted_components(components: list, velocity, acceleration, horizon) -> list:
    """CasADi matrices whose columns are degree-n coefficients in the unit time tau (a rod's
    r, ``(m+1, n+1)``; a sheet's volume, ``((m1+1)(m2+1), n+1)``), less an obstacle's offset
    ``v t + a t^2 / 2`` over [0, T].

    ``v t`` has the degree-n coefficients ``v T j / n`` (column j; T the horizon, itself a
    variable when free) and ``a t^2 / 2`` the coefficients ``a T^2 / 2 j (j - 1) /
    (n (n - 1))`` (n >= 2; ``acceleration`` ``None`` for none), the same in every row, so
    the result is again of r's degrees, and every clearance row written on it
    (directions, planes, halfspaces) holds for the moving obstacle exactly as for one at
    rest.  ``velocity`` and ``acceleration``: numbers or parameters.
    """
    rows, columns = components[0].shape
    if acceleration is not None and columns < 3:  # as offset_coefficients refuses it
        raise ValueError(f"an accelerating obstacle needs degree n >= 2 in t, got "
                         f"{columns - 1}")
    linear, square = geometry.time_powers(columns - 1)
    offset = [velocity[k] * (ca.DM(linear).T * horizon) for k in range(3)]
    if acceleration is not None:
        bend = ca.DM(square).T * (0.5 * horizon**2)
        offset = [offset[k] + acceleration[k] * bend for k in range(3)]
    return [components[k] - ca.repmat(offset[k], rows, 1) for k in range(3)]


def ellipsoid_rows(surfaces: Surfaces, center, frame, directions: ca.SX,
                   refinement: Refinement, origin: Origin) -> list[Rows]:
    """A sphere or an ellipsoid: ``||M (r - c)|| >= 1`` by a unit direction field per patch.

    ``M`` (``frame``, 3 x 3) and ``c`` (``center``, 3) from
    :func:`obstacle_frame`: the unit ball in the frame is the obstacle grown
    by its margin.  ``u_P . M (r - c) >= 1`` on every control point of the
    product surface (``compiler.terms.bounds.directed_lower_bound``): a plane
    through every point, turning with the patch, so the whole surface clears
    the obstacle.  ``M`` and ``c`` may be parameters: a sphere and an
    ellipsoid then share one structure, whatever their sizes (one that moves:
    the same rows on :func:`drifted` surfaces).
    """
    offset = [component - center[k] for k, component in enumerate(surfaces.r)]
    local = [sum(frame[k, b] * offset[b] for b in range(3)) for k in range(3)]
    return directed_lower_bound(local, directions, 1.0, refinement, origin)


def ellipsoid_scale(semi_axes, margin: float) -> np.ndarray:
    """Semi-axes of an ellipsoid that contains the obstacle grown by ``margin``.

    ``a (1 + eps / min(a))``: the scaled ellipsoid contains the Minkowski sum of
    the ellipsoid and the ball of radius eps (``a + eps`` per axis does not when
    the axes differ).
    """
    semi_axes = np.asarray(semi_axes, dtype=float)
    return semi_axes * (1.0 + margin / semi_axes.min())


def obstacle_frame(shape, margin: float):
    """``(center, matrix)`` with ``||matrix (x - center)|| >= 1`` outside a sphere or
    ellipsoid grown by ``margin``: the frame in which its directions are guessed."""
    center = np.asarray(shape.center, dtype=float)
    if shape.kind == "sphere":
        return center, np.eye(3) / (shape.radius + margin)
    rotation = geometry.euler_to_matrix(shape.euler)
    return center, np.diag(1.0 / ellipsoid_scale(shape.semi_axes, margin)) @ rotation.T


def separating_planes(surfaces: Surfaces, planes: ca.SX, vertices: np.ndarray, margin: float,
                      refinement: Refinement, origin: Origin) -> list[Rows]:
    """Convex obstacles given by vertices (boxes, polytopes): one plane per patch.

    ``planes`` is ``(P, 4)``: for patch k, ``(a_k, b_k)`` with
    ``a_k . x >= b_k + eps`` at every control point x of the patch,
    ``a_k . q <= b_k`` at every vertex q, and ``||a_k|| = 1``, so the plane
    separates the whole patch from the obstacle by at least eps.
    """
    refined = [refine(c, refinement) for c in surfaces.r]
    clearance, points = [], []
    for k in range(len(refinement.patches)):
        side = sum(planes[k, c] * refined[c][k].block for c in range(3)) - planes[k, 3]
        clearance.append(ca.vec(side))
        points.append(refined[0][k].points)
    centers = refinement.patches.centers()
    every = np.arange(len(refinement.patches))
    count = vertices.shape[0]
    vertices = vertices if isinstance(vertices, ca.SX) else ca.DM(np.asarray(vertices, float))
    vertex_side = ca.mtimes(planes[:, :3], vertices.T) - ca.repmat(planes[:, 3], 1, count)
    unit = ca.sum2(planes[:, :3] ** 2)

    def part(label: str) -> Origin:
        return Origin(origin.key, f"{origin.label}: {label}", origin.position)

    return [
        rows(ca.vertcat(*clearance), margin, np.inf, part("rod side of each plane"),
             np.concatenate(points), np.repeat(every, [len(p) for p in points])),
        rows(vertex_side, -np.inf, 0.0, part("obstacle side of each plane"),
             np.tile(centers, (count, 1)), np.tile(every, count)),
        rows(unit, 1.0, 1.0, part("unit plane normals"), centers, every),
    ]


def halfspace(surfaces: Surfaces, normal, offset, margin: float, refinement: Refinement,
              origin: Origin) -> Rows:
    """``n . r - n . point >= eps``, linear in the control points (``normal`` the unit
    ``n``, ``offset`` the number ``n . point``; either may be a parameter)."""
    height = sum(normal[k] * surfaces.r[k] for k in range(3)) - offset
    refined, points, patches = stacked(refine(height, refinement))
    return rows(refined, margin, np.inf, origin, points, patches)


def plane_guess(r: np.ndarray, vertices: np.ndarray, patches: Patches) -> np.ndarray:
    """Initial separating planes ``(P, 4)`` for a numeric r ``(m+1, n+1, 3)``.

    For each patch: the unit direction from the obstacle's centroid to the
    patch's centroid, offset to touch the obstacle.
    """
    centroid = vertices.mean(axis=0)
    planes = np.zeros((len(patches), 4))
    for k, piece in enumerate(refine(r, Refinement(patches=patches))):
        direction = np.asarray(piece.block).reshape(-1, 3).mean(axis=0) - centroid
        norm = np.linalg.norm(direction)
        direction = direction / norm if norm > 1e-12 else np.array([0.0, 0.0, 1.0])
        planes[k] = [*direction, float((vertices @ direction).max())]
    return planes
