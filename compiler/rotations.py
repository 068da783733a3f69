"""Z-Y-X Euler angles: rotation matrices and the rate map, element-wise.

``theta = [roll, pitch, yaw]`` and ``R = Rz(yaw) Ry(pitch) Rx(roll)``; the
columns of ``R`` are the body directors d1, d2, d3 in the world frame.

Each function takes the three angles as arrays of any one shape (numpy arrays,
or CasADi matrices of equal shape, such as the control points of the three
angle surfaces) and works entry by entry, so the same code builds the NLP and
evaluates solutions.
"""

from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np


def _trig(angle: Any) -> tuple[Any, Any]:
    if isinstance(angle, (ca.SX, ca.MX, ca.DM)):
        return ca.cos(angle), ca.sin(angle)
    return np.cos(angle), np.sin(angle)


def rotation_entries(roll: Any, pitch: Any, yaw: Any) -> list[list[Any]]:
    """The nine entries ``R[a][b]`` of ``Rz(yaw) Ry(pitch) Rx(roll)``."""
    cr, sr = _trig(roll)
    cp, sp = _trig(pitch)
    cy, sy = _trig(yaw)
    return [
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ]


def rate_entries(roll: Any, pitch: Any) -> list[list[Any]]:
    """The Euler-rate-to-body-rate matrix ``J``: ``omega_body = J theta_dot``.

    ``J = [[1, 0, -sin p], [0, cos r, sin r cos p], [0, -sin r, cos r cos p]]``;
    its norm is ``sqrt(1 + |sin p|)``.
    """
    cr, sr = _trig(roll)
    cp, sp = _trig(pitch)
    return [
        [1.0 + 0.0 * roll, 0.0 * roll, -sp],
        [0.0 * roll, cr, sr * cp],
        [0.0 * roll, -sr, cr * cp],
    ]


def apply(entries: list[list[Any]], vector: list[Any] | tuple[Any, ...]) -> list[Any]:
    """``M v`` entry by entry: ``(M v)_a = sum_b M[a][b] * v_b``."""
    return [sum(entries[a][b] * vector[b] for b in range(3)) for a in range(3)]


def apply_transpose(entries: list[list[Any]], vector: list[Any] | tuple[Any, ...]) -> list[Any]:
    """``M^T v`` entry by entry."""
    return [sum(entries[b][a] * vector[b] for b in range(3)) for a in range(3)]


def rotation_matrix(euler: Any) -> np.ndarray:
    """``R`` for numpy Euler angles of shape ``(..., 3)``: returns ``(..., 3, 3)``."""
    euler = np.asarray(euler, dtype=float)
    entries = rotation_entries(euler[..., 0], euler[..., 1], euler[..., 2])
    return np.stack([np.stack(row, axis=-1) for row in entries], axis=-2)


def euler_from_matrix(matrix: Any) -> np.ndarray:
    """Z-Y-X Euler angles ``(..., 3)`` of rotation matrices ``(..., 3, 3)``."""
    matrix = np.asarray(matrix, dtype=float)
    pitch = -np.arcsin(np.clip(matrix[..., 2, 0], -1.0, 1.0))
    roll = np.arctan2(matrix[..., 2, 1], matrix[..., 2, 2])
    yaw = np.arctan2(matrix[..., 1, 0], matrix[..., 0, 0])
    return np.stack([roll, pitch, yaw], axis=-1)


def quaternion_from_euler(euler: Any) -> np.ndarray:
    """Unit quaternions ``(..., 4)`` as ``[x, y, z, w]`` (w >= 0) of Z-Y-X Euler angles.

    ``q = q_z(yaw) q_y(pitch) q_x(roll)`` in closed form from the half angles:
    no rotation matrix is formed (what makes 10^7 attitudes cheap).
    """
    half = np.asarray(euler, dtype=float) / 2.0
    cr, sr = np.cos(half[..., 0]), np.sin(half[..., 0])
    cp, sp = np.cos(half[..., 1]), np.sin(half[..., 1])
    cy, sy = np.cos(half[..., 2]), np.sin(half[..., 2])
    q = np.stack([sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy,
                  cr * cp * sy - sr * sp * cy, cr * cp * cy + sr * sp * sy], axis=-1)
    return np.where(q[..., 3:] < 0, -q, q)


def quaternion_from_matrix(matrix: Any) -> np.ndarray:
    """Unit quaternions ``(..., 4)`` as ``[x, y, z, w]`` (w >= 0) of rotations."""
    m = np.asarray(matrix, dtype=float)
    trace = m[..., 0, 0] + m[..., 1, 1] + m[..., 2, 2]
    candidates = np.stack(
        [
            np.stack([1 + m[..., 0, 0] - m[..., 1, 1] - m[..., 2, 2], m[..., 0, 1] + m[..., 1, 0],
                      m[..., 0, 2] + m[..., 2, 0], m[..., 2, 1] - m[..., 1, 2]], axis=-1),
            np.stack([m[..., 0, 1] + m[..., 1, 0], 1 - m[..., 0, 0] + m[..., 1, 1] - m[..., 2, 2],
                      m[..., 1, 2] + m[..., 2, 1], m[..., 0, 2] - m[..., 2, 0]], axis=-1),
            np.stack([m[..., 0, 2] + m[..., 2, 0], m[..., 1, 2] + m[..., 2, 1],
                      1 - m[..., 0, 0] - m[..., 1, 1] + m[..., 2, 2], m[..., 1, 0] - m[..., 0, 1]],
                     axis=-1),
            np.stack([m[..., 2, 1] - m[..., 1, 2], m[..., 0, 2] - m[..., 2, 0],
                      m[..., 1, 0] - m[..., 0, 1], 1 + trace], axis=-1),
        ],
        axis=-2,
    )
    # pick, per rotation, the candidate with the largest diagonal term (stable)
    diagonal = np.stack([m[..., 0, 0], m[..., 1, 1], m[..., 2, 2], trace], axis=-1)
    best = np.argmax(diagonal, axis=-1)
    chosen = np.take_along_axis(candidates, best[..., None, None], axis=-2)[..., 0, :]
    chosen /= np.linalg.norm(chosen, axis=-1, keepdims=True)
    return np.where(chosen[..., 3:4] < 0, -chosen, chosen)
