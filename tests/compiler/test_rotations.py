"""Rotations: the closed-form quaternion of Euler angles against the rotation matrix."""

from __future__ import annotations

import numpy as np

from compiler import rotations


def test_quaternion_from_euler_is_the_quaternion_of_the_rotation_matrix():
    rng = np.random.default_rng(3)
    euler = rng.uniform(-np.pi, np.pi, size=(2000, 3))
    euler[:, 1] = rng.uniform(-1.5, 1.5, size=2000)
    euler[:5] = [[0, 0, 0], [np.pi, 0, 0], [0, 0, np.pi], [0.3, -1.2, 2.9], [-3, 1.4, -0.1]]
    fast = rotations.quaternion_from_euler(euler)
    slow = rotations.quaternion_from_matrix(rotations.rotation_matrix(euler))
    np.testing.assert_allclose(np.linalg.norm(fast, axis=-1), 1.0, atol=1e-12)
    assert np.all(fast[:, 3] >= 0)
    # the same rotation (q and -q agree when w = 0)
    np.testing.assert_allclose(np.abs(np.sum(fast * slow, axis=-1)), 1.0, atol=1e-9)
