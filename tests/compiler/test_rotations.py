"""Rotations: closed forms (quaternions, body rates, half-angle trigonometry) against direct."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from rodplan.compiler import rotations
from rodplan.dsl import geometry


def test_quaternion_from_euler_is_the_quaternion_of_the_rotation_matrix():
    rng = np.random.default_rng(3)
    euler = rng.uniform(-np.pi, np.pi, size=(2000, 3))
    euler[:, 1] = rng.uniform(-1.5, 1.5, size=2000)
    euler[:5] = [[0, 0, 0], [np.pi, 0, 0], [0, 0, np.pi], [0.3, -1.2, 2.9], [-3, 1.4, -0.1]]
    fast = rotations.quaternion_from_euler(euler)
    slow = rotations.quaternion_from_matrix(geometry.euler_to_matrix(euler))
    np.testing.assert_allclose(np.linalg.norm(fast, axis=-1), 1.0, atol=1e-12)
    assert np.all(fast[:, 3] >= 0)
    # the same rotation (q and -q agree when w = 0)
    np.testing.assert_allclose(np.abs(np.sum(fast * slow, axis=-1)), 1.0, atol=1e-9)


@settings(max_examples=300, deadline=None)
@given(st.lists(st.floats(-1e4, 1e4, allow_nan=False) | st.floats(-1e300, 1e300),
                min_size=1, max_size=50))
def test_cos_sin_from_the_half_angle_tangent_match_libm(angles):
    angles = np.array(angles)
    cos, sin = rotations.cos_sin(angles)
    np.testing.assert_allclose(cos, np.cos(angles), rtol=0, atol=5e-16)
    np.testing.assert_allclose(sin, np.sin(angles), rtol=0, atol=5e-16)


def test_cos_sin_at_the_multiples_of_a_right_angle_and_on_a_dense_sample():
    special = [0.0, np.pi / 2, np.pi, -np.pi, 3 * np.pi / 2, 2 * np.pi, 3 * np.pi, -1e-300]
    angles = np.concatenate([special, np.random.default_rng(5).uniform(-100, 100, 200_000)])
    cos, sin = rotations.cos_sin(angles)
    np.testing.assert_allclose(cos, np.cos(angles), rtol=0, atol=5e-16)
    np.testing.assert_allclose(sin, np.sin(angles), rtol=0, atol=5e-16)
    assert np.all(np.isfinite(cos))
    assert np.all(np.isfinite(sin))


def test_quaternion_and_body_rate_agree_with_the_rotation_and_rate_matrices():
    rng = np.random.default_rng(4)
    euler = rng.uniform(-2 * np.pi, 2 * np.pi, size=(3, 40, 50))
    euler[1] = rng.uniform(-1.5, 1.5, size=(40, 50))
    rate = rng.normal(size=(3, 40, 50))
    quaternion, body_rate = rotations.quaternion_and_body_rate(*euler, *rate)
    np.testing.assert_allclose(np.stack(quaternion, axis=-1),
                               rotations.quaternion_from_euler(np.moveaxis(euler, 0, -1)),
                               rtol=0, atol=1e-15)
    expected = rotations.apply(rotations.rate_entries(euler[0], euler[1]), list(rate))
    for found, wanted in zip(body_rate, expected, strict=True):
        np.testing.assert_allclose(found, wanted, rtol=0, atol=1e-14)
