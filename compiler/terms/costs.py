"""Cost terms, each integrated exactly with the product and integral properties.

On [0, L] x [0, T] an integral is ``L T`` times the mean of the control points
of the integrand's product surface (``compiler.bernstein.integral_surface``).
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from rodplan.compiler import bernstein as bz
from rodplan.compiler.rows import CostTerm, Origin
from rodplan.compiler.surfaces import Surfaces


def _tracking(edge: list[ca.SX], target) -> ca.SX:
    """``integral_0^1 ||c(tau) - target||^2 dtau`` of a curve given by components."""
    total = 0
    for k, component in enumerate(edge):
        difference = component - target[k]
        total = total + bz.integral_curve(bz.product_curve(difference, difference))
    return total


def leader_tracking(surfaces: Surfaces, weight: float, first_position, first_euler,
                    last_position, last_euler, origin: Origin) -> CostTerm:
    """The seed's Eq. 13: ``int_0^T ||r(0,t) - r0||^2 + ||theta(0,t) - theta0||^2 + (s = L) dt``.

    An attitude target of ``None`` leaves that leader's attitude out.
    """
    total = 0
    for row, position, euler in ((0, first_position, first_euler),
                                 (-1, last_position, last_euler)):
        total = total + _tracking([c[row, :].T for c in surfaces.r], position)
        if euler is not None:
            total = total + _tracking([c[row, :].T for c in surfaces.theta], euler)
    return CostTerm(weight * surfaces.horizon * total, origin)


def time(surfaces: Surfaces, weight: float, origin: Origin) -> CostTerm:
    """``t_f``."""
    return CostTerm(weight * surfaces.horizon, origin)


def energy(surfaces: Surfaces, weight: float, origin: Origin) -> CostTerm:
    """``(1/L) int int ||v||^2 + ||omega||^2 ds dt = T mean(||v||^2 + ||w||^2)``."""
    integrand = bz.squared_norm_surface(surfaces.v) + bz.squared_norm_surface(surfaces.w)
    return CostTerm(weight * surfaces.horizon * bz.integral_surface(integrand), origin)


def acceleration(surfaces: Surfaces, weight: float, origin: Origin) -> CostTerm:
    """``(1/L) int int ||r_tt||^2 ds dt = mean(||D_tt r||^2) / T^3`` (unit-square D)."""
    second = Surfaces.d_t(Surfaces.d_t(surfaces.r))
    mean = bz.integral_surface(bz.squared_norm_surface(second))
    return CostTerm(weight * mean / surfaces.horizon**3, origin)


def soft_edge(surfaces: Surfaces, column: int, target: np.ndarray, weight: float,
              origin: Origin) -> CostTerm:
    """A formation imposed softly: ``weight int_0^1 ||r(sigma, t_edge) - target(sigma)||^2``.

    ``target`` is the ``(m+1, 3)`` projection of the target curve (numbers or a
    parameter).
    """
    target = target if isinstance(target, ca.SX) else ca.DM(np.asarray(target, float))
    total = 0
    for k in range(3):
        difference = surfaces.r[k][:, column] - target[:, k]
        total = total + bz.integral_curve(bz.product_curve(difference, difference))
    return CostTerm(weight * total, origin)
