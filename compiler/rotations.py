"""Z-Y-X Euler angles: rotation matrices and the rate map, element-wise.

``theta = [roll, pitch, yaw]`` and ``R = Rz(yaw) Ry(pitch) Rx(roll)``; the
columns of ``R`` are the body directors d1, d2, d3 in the world frame.

Each function takes the three angles as arrays of any one shape (numpy arrays,
or CasADi matrices of equal shape, such as the control points of the three
angle surfaces) and works entry by entry, so the same code builds the NLP and
evaluates solutions.  Whole numpy rotation matrices and their Euler angles are
:func:`dsl.geometry.euler_to_matrix` and :func:`dsl.geometry.matrix_to_euler`
(the lowest layer, which every package uses).
"""

from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np


def _trig(angle: Any) -> tuple[Any, Any]:
    if isinstance(angle, (ca.SX, ca.MX, ca.DM)):
        return ca.cos(angle), ca.sin(angle)
    return cos_sin(angle)


def cos_sin(angle: Any) -> tuple[np.ndarray, np.ndarray]:
    """``cos a`` and ``sin a`` of an array from one tangent of the half angle.

    With ``u = tan(a / 2)``: ``cos a = (1 - u)(1 + u) / (1 + u^2)`` and
    ``sin a = 2 u / (1 + u^2)`` (the Weierstrass substitution), within 5e-16
    of ``np.cos`` and ``np.sin`` for every finite ``a`` (``a`` = pi gives ``u``
    about 1.6e16, not infinity). The error is absolute: near a zero of the
    cosine it can be a large part of the value (1.1e-16 for cos(pi/2), whose
    double is 6.1e-17), which is what rotations need. Always float64.
    numpy 2.4 on x86-64 evaluates ``tan`` in SIMD loops where its
    double-precision ``sin`` and ``cos`` are scalar, which makes one tangent
    cheaper than calling both (measured by ``bench/extract.py`` against the
    sampling that called both, ``bench/results/extract.json``; README, *Why it
    scales*).
    """
    u = np.tan(np.asarray(angle, dtype=float) / 2.0)
    scale = 1.0 / (1.0 + u * u)
    return (1.0 - u) * (1.0 + u) * scale, 2.0 * u * scale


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


def quaternion_from_euler(euler: Any) -> np.ndarray:
    """Unit quaternions ``(..., 4)`` as ``[x, y, z, w]`` (w >= 0) of Z-Y-X Euler angles.

    ``q = q_z(yaw) q_y(pitch) q_x(roll)`` in closed form from the half angles:
    no rotation matrix is formed (what makes 10^7 attitudes cheap).
    """
    euler = np.asarray(euler, dtype=float)
    halves = [cos_sin(euler[..., k] / 2.0) for k in range(3)]
    q = np.stack(_quaternion(*halves), axis=-1)
    return np.where(q[..., 3:] < 0, -q, q)


def quaternion_and_body_rate(roll: Any, pitch: Any, yaw: Any, roll_t: Any, pitch_t: Any,
                             yaw_t: Any) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """The quaternion ``[x, y, z, w]`` (w >= 0) and the body rate ``J theta_dot``, by entries.

    The sines and cosines of the half angles (:func:`cos_sin`) serve both:
    the full angles' ``cos a = (c - s)(c + s)`` and ``sin a = 2 s c`` follow
    from them, so a pose with its rate costs three tangents. ``J`` is
    :func:`rate_entries`. Contiguous arrays are fastest (numpy's SIMD loops).
    """
    (cr, sr), (cp, sp), halves_yaw = (cos_sin(np.asarray(a, dtype=float) / 2.0)
                                      for a in (roll, pitch, yaw))
    quaternion = _quaternion((cr, sr), (cp, sp), halves_yaw)
    flip = quaternion[3] < 0
    quaternion = [np.where(flip, -q, q) for q in quaternion]
    cos_roll, sin_roll = (cr - sr) * (cr + sr), 2.0 * sr * cr
    cos_pitch, sin_pitch = (cp - sp) * (cp + sp), 2.0 * sp * cp
    yaw_cp = yaw_t * cos_pitch
    body_rate = [roll_t - sin_pitch * yaw_t,
                 cos_roll * pitch_t + sin_roll * yaw_cp,
                 cos_roll * yaw_cp - sin_roll * pitch_t]
    return quaternion, body_rate


def _quaternion(roll: tuple[Any, Any], pitch: tuple[Any, Any],
                yaw: tuple[Any, Any]) -> list[Any]:
    """``q_z(yaw) q_y(pitch) q_x(roll)`` as ``[x, y, z, w]`` from (cos, sin) of half angles."""
    (cr, sr), (cp, sp), (cy, sy) = roll, pitch, yaw
    crcp, srsp, srcp, crsp = cr * cp, sr * sp, sr * cp, cr * sp
    return [srcp * cy - crsp * sy, crsp * cy + srcp * sy,
            crcp * sy - srsp * cy, crcp * cy + srsp * sy]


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
