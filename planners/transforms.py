"""Homogeneous transforms and rotations, batched over leading axes (SI units, radians)."""

from __future__ import annotations

import math

import numpy as np


def rpy_matrix(rpy) -> np.ndarray:
    """3x3 rotation of URDF roll-pitch-yaw angles (fixed axes x, then y, then z), radians."""
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    return np.array([
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ])


def make_pose(rotation=None, translation=None) -> np.ndarray:
    """4x4 pose from a 3x3 rotation and a translation in metres (identity parts if None)."""
    T = np.eye(4)
    if rotation is not None:
        T[:3, :3] = rotation
    if translation is not None:
        T[:3, 3] = translation
    return T


def axis_angle_matrix(axis, angle) -> np.ndarray:
    """Rotation matrices (..., 3, 3) about unit axes (..., 3) by angles (...) in radians."""
    axis = np.asarray(axis, dtype=float)
    angle = np.asarray(angle, dtype=float)
    x, y, z = axis[..., 0], axis[..., 1], axis[..., 2]
    c, s = np.cos(angle), np.sin(angle)
    C = 1.0 - c
    R = np.empty(np.broadcast_shapes(x.shape, c.shape) + (3, 3))
    R[..., 0, 0] = c + x * x * C
    R[..., 0, 1] = x * y * C - z * s
    R[..., 0, 2] = x * z * C + y * s
    R[..., 1, 0] = y * x * C + z * s
    R[..., 1, 1] = c + y * y * C
    R[..., 1, 2] = y * z * C - x * s
    R[..., 2, 0] = z * x * C - y * s
    R[..., 2, 1] = z * y * C + x * s
    R[..., 2, 2] = c + z * z * C
    return R


def rotation_log(R: np.ndarray) -> np.ndarray:
    """Rotation vectors (..., 3) (axis times angle, radians) of rotation matrices (..., 3, 3)."""
    R = np.asarray(R, dtype=float)
    w = np.stack([R[..., 2, 1] - R[..., 1, 2], R[..., 0, 2] - R[..., 2, 0], R[..., 1, 0] - R[..., 0, 1]], -1)
    s = 0.5 * np.linalg.norm(w, axis=-1)  # sin(angle)
    c = np.clip(0.5 * (np.trace(R, axis1=-2, axis2=-1) - 1.0), -1.0, 1.0)  # cos(angle)
    angle = np.arctan2(s, c)
    # Away from pi the antisymmetric part gives the axis; near pi use the symmetric part.
    with np.errstate(invalid="ignore", divide="ignore"):
        scale = np.where(s > 1e-9, angle / (2.0 * np.maximum(s, 1e-300)), 0.5 + angle * angle / 12.0)
    out = w * scale[..., None]
    near_pi = c < -0.99
    if np.any(near_pi):
        Rp = R[near_pi]
        B = 0.5 * (Rp + np.swapaxes(Rp, -1, -2)) - c[near_pi][:, None, None] * np.eye(3)
        k = np.argmax(np.stack([B[:, 0, 0], B[:, 1, 1], B[:, 2, 2]], -1), axis=-1)
        # B = (1 - cos) n n^T: any of its rows is the axis n, scaled; normalise it.
        axis = B[np.arange(len(k)), k]
        axis = axis / np.maximum(np.linalg.norm(axis, axis=-1, keepdims=True), 1e-300)
        # pick the sign that agrees with the antisymmetric part
        sign = np.where(np.sum(axis * w[near_pi], -1) < 0, -1.0, 1.0)
        out[near_pi] = axis * (sign * angle[near_pi])[:, None]
    return out


def rotation_angle(Ra: np.ndarray, Rb: np.ndarray) -> np.ndarray:
    """Angle in radians of the relative rotation Ra^T Rb, for batches of 3x3 matrices."""
    return np.linalg.norm(rotation_log(np.swapaxes(Ra, -1, -2) @ Rb), axis=-1)


def invert_pose(T: np.ndarray) -> np.ndarray:
    """Inverse of poses (..., 4, 4)."""
    T = np.asarray(T, dtype=float)
    out = np.zeros_like(T)
    Rt = np.swapaxes(T[..., :3, :3], -1, -2)
    out[..., :3, :3] = Rt
    out[..., :3, 3] = -np.einsum("...ij,...j->...i", Rt, T[..., :3, 3])
    out[..., 3, 3] = 1.0
    return out


def _rotation_rows(q) -> list[list[float]]:
    """The rows of the 3x3 rotation of a quaternion in pybullet's (x, y, z, w) order, as Python floats."""
    q = np.asarray(q, dtype=float)
    # Python floats: the same IEEE operations as on numpy scalars, without numpy's cost per scalar
    # (the playback converts a pose at every waypoint). ``sqrt(q.dot(q))`` is what np.linalg.norm
    # computes for a vector, and a division rounds alike in numpy and in Python.
    n = math.sqrt(q.dot(q))
    x, y, z, w = (v / n for v in q.tolist())
    return [
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ]


def quaternion_to_matrix(q) -> np.ndarray:
    """3x3 rotation from a quaternion in pybullet's (x, y, z, w) order."""
    return np.array(_rotation_rows(q))


def pose_from_quaternion(position, q) -> np.ndarray:
    """4x4 pose from a position (3,) in metres and a quaternion in pybullet's (x, y, z, w) order:
    ``make_pose(quaternion_to_matrix(q), position)``, the same values in one array."""
    r0, r1, r2 = _rotation_rows(q)
    px, py, pz = position
    return np.array([r0 + [px], r1 + [py], r2 + [pz], [0.0, 0.0, 0.0, 1.0]], dtype=float)


def matrix_to_quaternion(R) -> np.ndarray:
    """Quaternion in pybullet's (x, y, z, w) order of a 3x3 rotation."""
    R = np.asarray(R, dtype=float)
    t = float(R.trace())  # numpy's sum, whose order of additions is its own
    m = R.tolist()  # Python floats, as in quaternion_to_matrix
    if t > 0:
        s = 2.0 * math.sqrt(t + 1.0)
        q = [(m[2][1] - m[1][2]) / s, (m[0][2] - m[2][0]) / s, (m[1][0] - m[0][1]) / s, 0.25 * s]
    else:
        d = [m[0][0], m[1][1], m[2][2]]
        i = d.index(max(d))  # the first of equal ones, as np.argmax
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * math.sqrt(1.0 + m[i][i] - m[j][j] - m[k][k])
        q = [0.0, 0.0, 0.0, (m[k][j] - m[j][k]) / s]
        q[i] = 0.25 * s
        q[j] = (m[j][i] + m[i][j]) / s
        q[k] = (m[k][i] + m[i][k]) / s
    q = np.array(q)
    return q / math.sqrt(q.dot(q))
