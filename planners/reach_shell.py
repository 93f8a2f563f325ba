"""A necessary condition for an arm to reach a TCP pose: how far the wrist may be from the shoulder.

IK of a pose no configuration reaches costs every seed its Newton steps, and most of the
candidate grasps the planners try (at a tabletop pose, at each hand-over rotation) are such
poses. For an arm shaped like HiroNX's, two distances bound the reach exactly enough to
turn most of them away without a Newton step:

- the distance from the shoulder (the first arm joint's origin, on the second joint's axis)
  to the wrist point (the fifth joint's origin) depends on the elbow angle alone, because
  the fourth joint turns about the line to the wrist point; over the elbow's limits it spans
  an interval ``[near, far]``;
- the wrist point seen from a TCP pose lies on a circle about the last joint's axis, one
  point per wrist-roll angle within its limits.

A pose is possible only if some point of that circle lies within ``[near, far]`` of the
shoulder (minus the waist-dependent shoulder position). Both ranges come in closed form
(a cosine and sine of one angle over an interval), so the test is exact for what it
checks, and it ignores the other joints' limits: it never turns away a pose IK could reach.
``MARGIN`` widens it beyond any IK tolerance.

A chain of another shape gets no shell (``from_chain`` returns None) and IK tries every pose.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from .transforms import axis_angle_matrix

MARGIN = 1e-3  # metres the shell is widened by: far more than IK's 1e-5 m and 1e-4 rad tolerances reach


def harmonic_range(a, b, c, lo: float, hi: float) -> tuple[np.ndarray, np.ndarray]:
    """Least and greatest values of a + b cos t + c sin t = a + r cos(t - phi) over t in [lo, hi] (rad),
    elementwise over a, b, c: a + r where phi lies in the interval (modulo a turn), a - r where phi
    plus half a turn does, else the greater or lesser of the two ends."""
    a, b, c = (np.asarray(x, dtype=float) for x in (a, b, c))
    r, phi = np.hypot(b, c), np.arctan2(c, b)
    ends = a + b * np.cos(lo) + c * np.sin(lo), a + b * np.cos(hi) + c * np.sin(hi)
    width = hi - lo
    top = np.where(np.mod(phi - lo, 2 * np.pi) <= width, a + r, np.maximum(*ends))
    bottom = np.where(np.mod(phi + np.pi - lo, 2 * np.pi) <= width, a - r, np.minimum(*ends))
    return bottom, top


@dataclass(frozen=True)
class ReachShell:
    """Where an arm's wrist point may be: the arrays ``possible`` needs, in the waist and wrist frames (m).

    The wrist point in the last joint's turned frame is ``Rot(axis, s) @ v = along + cos(s) across +
    sin(s) turned`` for minus the roll angle s, with ``along`` v's part along the axis.
    """

    waist_origin: np.ndarray  # (4, 4) the waist joint's frame in the world, before it turns
    waist_axis: np.ndarray  # (3,)
    shoulder: np.ndarray  # (3,) the first arm joint's origin in the turned waist frame
    near: float  # least and greatest shoulder-to-wrist-point distance over the elbow's range
    far: float
    tip_to_roll: np.ndarray  # (4, 4) the last joint's (turned) frame in the TCP frame
    along: np.ndarray  # (3,) the wrist point's parts in the last joint's frame (see above)
    across: np.ndarray
    turned: np.ndarray
    roll_range: tuple  # the range of minus the roll angle (rad): the wrist point turns the other way

    @classmethod
    def from_chain(cls, origins: np.ndarray, axes: np.ndarray, tip_offset: np.ndarray,
                   lower: np.ndarray, upper: np.ndarray) -> ReachShell | None:
        """The shell of a chain of waist and six arm joints: ``origins`` (7, 4, 4), each joint's frame in the
        previous one's (the first in the world), ``axes`` (7, 3), ``tip_offset`` the TCP in the last joint's
        frame, and the six arm joints' limits (rad). None unless the shoulder joints share an origin and
        the fourth arm joint turns about the line to the fifth's origin (what makes the two distances
        above depend on one angle each)."""
        if len(origins) != 7 or len(lower) != 6:
            return None
        t = [o[:3, 3] for o in origins]
        if np.linalg.norm(t[2]) > 1e-12 or np.linalg.norm(np.cross(t[5], axes[4])) > 1e-12:
            return None
        # Shoulder to wrist point: |t3 + R3 Rot(elbow) u|, u the wrist point in the elbow's turned frame.
        u = t[4] + origins[4][:3, :3] @ t[5]
        e = axes[3]
        u_along = e * (e @ u)
        R3 = origins[3][:3, :3]
        a = t[3] @ t[3] + u @ u + 2 * t[3] @ R3 @ u_along
        near2, far2 = harmonic_range(a, 2 * t[3] @ R3 @ (u - u_along), 2 * t[3] @ R3 @ np.cross(e, u),
                                     float(lower[2]), float(upper[2]))
        k = np.asarray(axes[6], float)
        v = -origins[6][:3, :3].T @ t[6]  # the fifth joint's origin in the sixth's frame
        along = k * (k @ v)
        return cls(origins[0].copy(), np.asarray(axes[0], float), t[1].copy(), float(np.sqrt(max(near2, 0.0))),
                   float(np.sqrt(far2)), np.linalg.inv(tip_offset), along, v - along, np.cross(k, v),
                   (-float(upper[5]), -float(lower[5])))

    def shoulders(self, waist, n: int) -> np.ndarray:
        """(n, 3) the shoulder's world position with the waist at ``waist`` (rad, scalar or (n,))."""
        w = np.broadcast_to(np.asarray(waist, dtype=float), (n,))
        W = self.waist_origin
        if not np.any(w):
            return np.broadcast_to(W[:3, 3] + W[:3, :3] @ self.shoulder, (n, 3))
        return W[:3, 3] + (W[:3, :3] @ axis_angle_matrix(self.waist_axis, w) @ self.shoulder)

    @cached_property
    def kernel_args(self) -> tuple:
        """What ``ik_kernels.shell_possible`` takes after the targets and waist angles."""
        c, X, W = np.ascontiguousarray, self.tip_to_roll, self.waist_origin
        return (c(W[:3, :3]), c(W[:3, 3]), c(self.waist_axis), c(self.shoulder), c(X[:3, :3]), c(X[:3, 3]),
                c(self.along), c(self.across), c(self.turned), float(self.roll_range[0]), float(self.roll_range[1]),
                self.near, self.far, MARGIN)

    def possible(self, targets: np.ndarray, waist) -> np.ndarray:
        """(N,) False where no configuration within the limits puts the TCP at ``targets`` (N, 4, 4), world,
        with the waist at ``waist`` (rad, scalar or (N,)); True where one may."""
        targets = np.asarray(targets, dtype=float)
        roll = targets @ self.tip_to_roll
        d = roll[:, :3, 3] - self.shoulders(waist, len(targets))  # the last joint's origin, from the shoulder
        Rd = np.einsum("ni,nij->nj", d, roll[:, :3, :3])  # d in the last joint's frame
        v2 = self.along @ self.along + self.across @ self.across
        # |d + R (along + cos s across + sin s turned)|^2 over the range of s.
        lo, hi = harmonic_range((d * d).sum(axis=1) + v2 + 2 * Rd @ self.along, 2 * Rd @ self.across,
                                2 * Rd @ self.turned, *self.roll_range)
        return (np.sqrt(np.maximum(lo, 0.0)) <= self.far + MARGIN) & (np.sqrt(hi) >= self.near - MARGIN)
