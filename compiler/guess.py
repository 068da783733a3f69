"""Initial guesses for the decision vector.

``interpolate`` blends the initial and final edges linearly in t, holds the
attitude at its initial value, and sets the strain and velocity fields
consistently with that motion.  ``static`` is the seed paper's start: the
initial formation held still (infeasible, since it never reaches the target).
"""

from __future__ import annotations

import numpy as np

from rodplan.compiler import bernstein as bz
from rodplan.compiler import rotations
from rodplan.dsl import geometry


def horizon_guess(start: np.ndarray, end: np.ndarray, speed: float) -> float:
    """A horizon at which the straight blend from ``start`` to ``end`` keeps ``speed``.

    The blend's t-derivative control points are ``end - start`` (unit time),
    so ``T = 1.2 max ||end_i - start_i|| / v_max`` leaves a margin of 20 %.
    """
    distance = float(np.linalg.norm(end - start, axis=1).max())
    return max(1.2 * distance / speed, 1e-2)


def consistent_fields(r: np.ndarray, theta: np.ndarray, length: float,
                      horizon: float) -> dict[str, np.ndarray]:
    """l, h, v, w that satisfy the kinematics at the control points for given r, theta."""
    rotation = geometry.euler_to_matrix(theta)  # (m+1, n+1, 3, 3)
    rate = np.stack([np.stack(row, axis=-1) for row in rotations.rate_entries(
        theta[..., 0], theta[..., 1])], axis=-2)
    r_s = bz.derivative_surface(r, 0, elevated=True) / length
    r_t = bz.derivative_surface(r, 1, elevated=True) / horizon
    theta_s = bz.derivative_surface(theta, 0, elevated=True) / length
    theta_t = bz.derivative_surface(theta, 1, elevated=True) / horizon
    return {
        "l": np.einsum("ijba,ijb->ija", rotation, r_s),
        "v": np.einsum("ijba,ijb->ija", rotation, r_t),
        "h": np.einsum("ijab,ijb->ija", rate, theta_s),
        "w": np.einsum("ijab,ijb->ija", rate, theta_t),
    }


def blend(start: np.ndarray, end: np.ndarray, n: int) -> np.ndarray:
    """Control points ``(m+1, n+1, 3)`` of the linear blend of two edges in t.

    (A blend that starts and ends at rest, repeating each edge in the next
    column, was tried: it cost Case 1 at degree (8, 8) far more IPOPT
    iterations, measured when this was chosen; see the git log of these lines.)
    """
    tau = np.linspace(0.0, 1.0, n + 1)[None, :, None]
    return (1.0 - tau) * start[:, None, :] + tau * end[:, None, :]


def interpolate(start: np.ndarray, end: np.ndarray, attitude: np.ndarray, n: int,
                length: float, horizon: float) -> dict[str, np.ndarray]:
    """The ``interpolate`` guess: the edges blended in t, the attitude held."""
    r = blend(start, end, n)
    theta = np.repeat(attitude[:, None, :], n + 1, axis=1)
    return {"r": r, "theta": theta, **consistent_fields(r, theta, length, horizon)}


def static(start: np.ndarray, attitude: np.ndarray, n: int, length: float,
           horizon: float) -> dict[str, np.ndarray]:
    """The seed paper's guess: the initial formation, still, for the whole horizon."""
    r = np.repeat(start[:, None, :], n + 1, axis=1)
    theta = np.repeat(attitude[:, None, :], n + 1, axis=1)
    return {"r": r, "theta": theta, **consistent_fields(r, theta, length, horizon)}


def route_around(r: np.ndarray, frames: list[tuple[np.ndarray, np.ndarray]],
                 clearance: float = 1.25) -> np.ndarray:
    """The guess ``r`` with its interior control points pushed out of obstacles.

    ``frames`` holds, per obstacle, ``(center, matrix)`` with
    ``||matrix (x - center)|| >= 1`` outside it (its margin included); ``center``
    is ``(3,)``, or ``(n+1, 3)`` per column of r for an obstacle that moves.  Every
    control point of the columns ``0 < j < n`` (the edges are the formations)
    with ``||matrix (x - center)|| < clearance`` moves radially, in that frame,
    to ``clearance``, so that the start does not run through an obstacle that
    the straight blend crosses.
    """
    out = np.array(r, dtype=float, copy=True)
    for center, matrix in frames:
        center = np.asarray(center, dtype=float)
        if center.ndim == 2:  # a moving obstacle's centre per column of r
            center = center[1:-1]
        inverse = np.linalg.inv(matrix)
        inner = out[:, 1:-1]
        local = (inner - center) @ matrix.T
        radius = np.linalg.norm(local, axis=-1, keepdims=True)
        inside = radius[..., 0] < clearance
        if not inside.any():
            continue
        direction = np.where(radius > 1e-9, local / np.maximum(radius, 1e-9), _away(local, matrix))
        moved = center + (clearance * direction) @ inverse.T
        inner[inside] = moved[inside]
    return out


def _away(local: np.ndarray, matrix: np.ndarray) -> np.ndarray:
    """A unit direction for control points at an obstacle's centre: its shortest axis."""
    axis = np.zeros(3)
    axis[int(np.argmax(np.linalg.norm(matrix, axis=1)))] = 1.0
    return np.broadcast_to(axis, local.shape)
