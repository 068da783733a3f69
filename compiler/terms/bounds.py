"""The feasibility bounds of ``bounds.*``, in both formulations.

``certified`` (default) bounds the motion derived from the pose surfaces, so
each bound holds at every (s, t) (design notes, section 3):

* an upper bound on a vector norm puts every refined control point of the
  vector surface in the ball of that radius (the ball is convex);
* the lower strain bound bounds the product surface ``||r_s||^2`` from below;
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

from compiler import bernstein as bz
from compiler.hull import Refinement, greville, refine
from compiler.rows import Origin, Rows, grid_points, rows
from compiler.surfaces import Surfaces


def refined_ball(components: list[ca.SX], refinement: Refinement):
    """``sum_k q_k^2`` at every refined control point of a vector surface."""
    refined = [refine(c, refinement) for c in components]
    squared = sum(q * q for q, _, _ in refined)
    _, s, t = refined[0]
    return ca.vec(squared), grid_points(s, t)


def refined_squared_norm(components: list[ca.SX], refinement: Refinement):
    """Every refined control point of the product surface ``||f||^2``.

    With a lift, the product's control points become auxiliary variables, so
    their elevation and splits are linear rows with constant Jacobians.
    (Lifting the pairwise products too makes the rows shorter but, measured
    on Case 1, makes MUMPS's factorization a hundred times slower.)
    """
    squared = bz.squared_norm_surface(components)
    if refinement.lift is not None and not refinement.identity:
        squared = refinement.lift(squared)
    refined, s, t = refine(squared, refinement)
    return ca.vec(refined), grid_points(s, t)


def rate_gain(pitch_max: float) -> float:
    """The bound ``sqrt(1 + sin(pitch_max))`` on ``||J(theta)||``."""
    return sqrt(1.0 + sin(min(abs(pitch_max), np.pi / 2)))


# ----------------------------------------------------------------- certified


def speed_certified(surfaces: Surfaces, v_max: float, refinement: Refinement,
                    origin: Origin) -> Rows:
    """``||r_t|| <= v_max`` everywhere: ``||D_t r||^2 / v_max^2 - T^2 <= 0``."""
    squared, points = refined_ball(Surfaces.d_t(surfaces.r), refinement)
    return rows(squared / v_max**2 - surfaces.horizon**2, -np.inf, 0.0, origin, points)


def acceleration_certified(surfaces: Surfaces, a_max: float, refinement: Refinement,
                           origin: Origin) -> Rows:
    """``||r_tt|| <= a_max`` everywhere: ``||D_tt r||^2 / a_max^2 - T^4 <= 0``."""
    second = Surfaces.d_t(Surfaces.d_t(surfaces.r))
    squared, points = refined_ball(second, refinement)
    return rows(squared / a_max**2 - surfaces.horizon**4, -np.inf, 0.0, origin, points)


def strain_certified(surfaces: Surfaces, nu_min: float, nu_max: float, refinement: Refinement,
                     origin: Origin) -> list[Rows]:
    """``nu_min <= ||r_s|| <= nu_max`` everywhere.

    The upper bound by the ball on ``D_s r``, the lower one by the product
    surface ``||D_s r||^2`` (degree (2m-2, 2n)), each bounded from below.
    """
    derivative = Surfaces.d_s(surfaces.r)
    scale = surfaces.length**2
    upper, upper_points = refined_ball(derivative, refinement)
    lower, lower_points = refined_squared_norm(derivative, refinement)
    return [
        rows(upper / (nu_max**2 * scale), -np.inf, 1.0,
             Origin(origin.key, f"{origin.label}, upper", origin.position), upper_points),
        rows(lower / (nu_min**2 * scale), 1.0, np.inf,
             Origin(origin.key, f"{origin.label}, lower", origin.position), lower_points),
    ]


def bending_certified(surfaces: Surfaces, mu_max: float, pitch_max: float,
                      refinement: Refinement, origin: Origin) -> Rows:
    """``||h|| <= mu_max`` everywhere, from ``h = J(theta) theta_s``."""
    radius = mu_max * surfaces.length / rate_gain(pitch_max)
    squared, points = refined_ball(Surfaces.d_s(surfaces.theta), refinement)
    return rows(squared / radius**2, -np.inf, 1.0, origin, points)


def angular_rate_certified(surfaces: Surfaces, w_max: float, pitch_max: float,
                           refinement: Refinement, origin: Origin) -> Rows:
    """``||omega|| <= w_max`` everywhere, from ``omega = J(theta) theta_t``."""
    radius = w_max / rate_gain(pitch_max)
    squared, points = refined_ball(Surfaces.d_t(surfaces.theta), refinement)
    return rows(squared / radius**2 - surfaces.horizon**2, -np.inf, 0.0, origin, points)


def pitch(surfaces: Surfaces, pitch_max: float, origin: Origin) -> Rows:
    """``|pitch| <= pitch_max`` on every control point of the pitch surface (convex hull)."""
    m, n = surfaces.degree
    return rows(ca.vec(surfaces.theta[1]) / pitch_max, -1.0, 1.0, origin,
                grid_points(greville(m), greville(n)))


# --------------------------------------------------------------------- paper


def squared_norm_bound(components: list[ca.SX], lower: float | None, upper: float,
                       refinement: Refinement, origin: Origin) -> Rows:
    """The seed's bound on an auxiliary field: ``lower^2 <= ||f||^2 <= upper^2``
    on every (refined) control point of the product surface ``||f||^2``."""
    squared, points = refined_squared_norm(components, refinement)
    low = -np.inf if lower is None else lower**2 / upper**2
    return rows(squared / upper**2, low, 1.0, origin, points)
