"""Rotation logarithm and angle, including the half turns where the axis is hardest to read."""

from __future__ import annotations

import numpy as np

from planners.transforms import axis_angle_matrix, rotation_angle, rotation_log


def test_the_log_inverts_axis_angle_up_to_a_half_turn():
    rng = np.random.default_rng(0)
    axes = rng.normal(size=(400, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    angles = np.concatenate([rng.uniform(0, np.pi, 300), np.pi - np.logspace(-9, -1, 50), np.full(50, np.pi)])
    R = axis_angle_matrix(axes, angles)
    w = rotation_log(R)
    np.testing.assert_allclose(np.linalg.norm(w, axis=1), angles, atol=1e-7)
    # Back to the same rotation (at a half turn the axis' sign is either).
    np.testing.assert_allclose(axis_angle_matrix(w / np.linalg.norm(w, axis=1, keepdims=True),
                                                 np.linalg.norm(w, axis=1)), R, atol=1e-7)
    flip = np.diag([1.0, -1.0, -1.0])  # a half turn about x
    assert rotation_angle(np.eye(3), flip) == np.pi
    assert rotation_angle(flip, flip) == 0.0
