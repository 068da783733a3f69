"""The rod kinematics, collocated at the control points (Cichella et al.).

With the square differentiation matrices (degree kept), control point (i, j)
of each side must agree:

    D_s r / L = R(theta_ij) l_ij          (r_s = R l)
    D_t r     = T R(theta_ij) v_ij        (r_t = R v)
    J(theta_ij) D_s theta / L = h_ij      (R_s = R h^)
    J(theta_ij) D_t theta = T w_ij        (R_t = R w^)

In the ``certified`` formulation no bound rests on l, h, v, w, so they are not
decision variables: :func:`consistent_strains` gives them as the same equations
solved for the auxiliary control points (for the cost and the outputs), and
no kinematic rows are needed.  The ``paper`` formulation keeps them as
variables tied to the pose by :func:`kinematics`.  (Keeping them as variables
in the certified formulation too once took IPOPT far fewer iterations; with
the convex speed rows, the direction fields and the adaptive barrier, the lean
problem takes fewer iterations on Case 1 at (6, 6) than the lifted one with the
same barrier strategy, and each is far cheaper: measured when this was chosen,
see the git log of these lines.)
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from rodplan.compiler import rotations
from rodplan.compiler.hull import greville
from rodplan.compiler.rows import Origin, Rows, grid_points, rows
from rodplan.compiler.surfaces import Surfaces

KEY = "formation"
"""The scenario key of the kinematic equations' rows, and of the certificate's entries
for them (the equations hold along the whole formation, the rod)."""


def _collocation_points(surfaces: Surfaces, components: int) -> np.ndarray:
    m, n = surfaces.degree
    return np.tile(grid_points(greville(m), greville(n)), (components, 1))


def _stack(residuals: list[ca.SX]) -> ca.SX:
    return ca.vertcat(*[ca.vec(r) for r in residuals])


def consistent_strains(r: list[ca.SX], theta: list[ca.SX], length: float,
                       horizon: ca.SX) -> dict[str, list[ca.SX]]:
    """l, h, v, w at the control points, solved from the collocated kinematics.

    ``l = R^T D_s r / L``, ``v = R^T D_t r / T``, ``h = J D_s theta / L``,
    ``w = J D_t theta / T`` at every control point (square derivatives).
    """
    roll, pitch, yaw = theta
    rotation = rotations.rotation_entries(roll, pitch, yaw)
    rate = rotations.rate_entries(roll, pitch)
    r_s = [d / length for d in Surfaces.d_s(r, elevated=True)]
    r_t = [d / horizon for d in Surfaces.d_t(r, elevated=True)]
    theta_s = [d / length for d in Surfaces.d_s(theta, elevated=True)]
    theta_t = [d / horizon for d in Surfaces.d_t(theta, elevated=True)]
    return {
        "l": rotations.apply_transpose(rotation, r_s),
        "v": rotations.apply_transpose(rotation, r_t),
        "h": rotations.apply(rate, theta_s),
        "w": rotations.apply(rate, theta_t),
    }


def kinematics(surfaces: Surfaces, position: str | None = None) -> list[Rows]:
    """The four kinematic equations as equality rows (3 per control point each)."""
    roll, pitch, yaw = surfaces.theta
    rotation = rotations.rotation_entries(roll, pitch, yaw)
    rate = rotations.rate_entries(roll, pitch)
    length, horizon = surfaces.length, surfaces.horizon
    r_s = [d / length for d in Surfaces.d_s(surfaces.r, elevated=True)]
    r_t = Surfaces.d_t(surfaces.r, elevated=True)
    theta_s = [d / length for d in Surfaces.d_s(surfaces.theta, elevated=True)]
    theta_t = Surfaces.d_t(surfaces.theta, elevated=True)
    def residual(left: list[ca.SX], right: list[ca.SX], factor=1.0) -> list[ca.SX]:
        return [left[k] - factor * right[k] for k in range(3)]

    equations = {
        "r_s = R l": residual(r_s, rotations.apply(rotation, surfaces.l)),
        "r_t = R v": residual(r_t, rotations.apply(rotation, surfaces.v), horizon),
        "R_s = R h^": residual(rotations.apply(rate, theta_s), surfaces.h),
        "R_t = R w^": residual(rotations.apply(rate, theta_t), surfaces.w, horizon),
    }
    return [
        rows(_stack(residual), 0.0, 0.0, Origin(KEY, f"kinematics {label}", position),
             _collocation_points(surfaces, 3))
        for label, residual in equations.items()
    ]
