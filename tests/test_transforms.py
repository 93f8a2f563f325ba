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


def test_quaternions_convert_as_pybullet_does_on_every_branch():
    import pybullet as pb

    from planners.transforms import matrix_to_quaternion, quaternion_to_matrix

    rng = np.random.default_rng(3)
    q = rng.normal(size=(2000, 4))
    # Half turns about each axis and the identity: the branches where the trace is not positive.
    q = np.concatenate([q, [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1], [1, 1, 0, 1e-9]]])
    unit = q / np.linalg.norm(q, axis=1, keepdims=True)
    branches = set()
    for x, u in zip(q, unit):
        R = quaternion_to_matrix(tuple(x))  # unnormalised, as a tuple (pybullet's own type)
        np.testing.assert_allclose(R, np.reshape(pb.getMatrixFromQuaternion(u.tolist()), (3, 3)), atol=1e-15)
        back = matrix_to_quaternion(R)
        assert abs(abs(back @ u) - 1.0) < 1e-12  # the same rotation, the sign either
        assert abs(np.linalg.norm(back) - 1.0) < 1e-15
        branches.add(-1 if np.trace(R) > 0 else int(np.argmax(np.diag(R))))
    assert branches == {-1, 0, 1, 2}
