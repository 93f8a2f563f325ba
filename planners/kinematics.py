"""Batched forward and inverse kinematics of the HiroNX arms, read from the URDF.

Poses are 4x4 matrices in the world frame (metres). Joint values are radians. Every
function takes N configurations or N targets at once; the left and right arms are the same
code with a different chain.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from functools import cached_property, lru_cache

import numpy as np

from .description import ARMS, RobotDescription, check_arm, default_base_pose
from .gripper import Gripper
from .reach_shell import ReachShell
from .transforms import axis_angle_matrix, invert_pose

MIRROR = np.diag([1.0, -1.0, 1.0, 1.0])  # the reflection in the plane y = 0 (the robot's symmetry)


@dataclass(frozen=True)
class IKResult:
    """Batched IK output: q (N, n) radians, success (N,), residuals in m and rad."""

    q: np.ndarray
    success: np.ndarray
    position_error: np.ndarray
    rotation_error: np.ndarray
    iterations: int


_EYE3 = np.eye(3)
_EYE3.flags.writeable = False


def _as_batch(x, width: int, what: str) -> tuple[np.ndarray, bool]:
    """(N, width) float array of x, and whether x was a single row; checks shape and finiteness."""
    a = np.asarray(x, dtype=float)
    single = a.ndim == 1
    if single:
        a = a[None]
    if a.ndim != 2 or a.shape[1] != width:
        raise ValueError(f"{what} must have shape (N, {width}) or ({width},), got {np.shape(x)}")
    if not np.isfinite(a).all():
        raise ValueError(f"{what} contains NaN or infinite values")
    return a, single


def _as_poses(T, fast_rows: float = 0) -> tuple[np.ndarray, bool]:
    """(N, 4, 4) float array of target poses T, and whether T was a single pose; checks shape, finiteness and
    that the rotations are orthonormal (to 1e-6) and right-handed. Fewer than ``fast_rows`` poses are checked
    in one compiled kernel (``ik_kernels.pose_defect``), the same checks without numpy's small-array
    overhead, which had cost a fifth of a one-target IK."""
    a = np.asarray(T, dtype=float)
    single = a.ndim == 2
    if single:
        a = a[None]
    if a.ndim != 3 or a.shape[1:] != (4, 4):
        raise ValueError(f"target poses must have shape (N, 4, 4) or (4, 4), got {np.shape(T)}")
    kernels = _ik_kernels() if len(a) < fast_rows else None
    if kernels is not None:
        a = np.ascontiguousarray(a)
        defect = kernels.pose_defect(a, 1e-6)
    else:
        R = a[:, :3, :3]
        defect = 1 if not np.isfinite(a).all() else 2 if (
            (np.abs(R @ np.swapaxes(R, 1, 2) - _EYE3) > 1e-6).any() or (np.linalg.det(R) < 0).any()) else 0
    if defect == 1:
        raise ValueError("target poses contain NaN or infinite values")
    if defect == 2:
        raise ValueError("target poses must have orthonormal, right-handed rotations")
    return a, single


def _times_const(R: np.ndarray, M: np.ndarray) -> np.ndarray:
    """R @ M for joint-major rotations R (3, 3, N) and a constant 3x3 M."""
    out = np.empty_like(R)
    for k in range(3):
        out[:, k] = _apply_const(R, M[:, k])
    return out


@lru_cache(maxsize=1)
def _ik_kernels():
    """The compiled IK kernels (``planners.ik_kernels``), or None when numba is missing.

    Imported on first use, not with this module: numba's import costs a few tenths of a
    second that a process which never solves IK should not pay.
    """
    try:
        from . import ik_kernels
    except ImportError:
        logging.getLogger(__name__).info("numba is not installed: IK runs on the numpy path only")
        return None
    return ik_kernels


@lru_cache(maxsize=1)
def _collision_kernels():
    """The compiled whole-robot FK and collision kernels (``planners.collision_kernels``), or None
    when numba is missing; imported on first use, as ``_ik_kernels``."""
    try:
        from . import collision_kernels
    except ImportError:
        logging.getLogger(__name__).info("numba is not installed: link_poses runs on the numpy path only")
        return None
    return collision_kernels


def _apply_const(R: np.ndarray, v: np.ndarray) -> np.ndarray:
    """R @ v (3, N) for joint-major rotations R (3, 3, N) and a constant vector v (3,)."""
    out = np.zeros(R.shape[1:])
    for j in np.flatnonzero(v):
        out += R[:, j] * v[j]
    return out


class ArmKinematics:
    """One arm's chain from the robot's root to its TCP; 6 joints, or 7 with the waist free.

    With ``waist_free=False`` the waist angle is a parameter (``waist=``, default 0) and q
    holds the six arm joints. With ``waist_free=True`` q is [waist, arm joints...].
    """

    def __init__(self, description: RobotDescription, arm: str, waist_free: bool = False,
                 base_pose: np.ndarray | None = None):
        self.arm = arm
        self.waist_free = waist_free
        self.base_pose = default_base_pose() if base_pose is None else np.asarray(base_pose, float)
        self.tip = description.tcp_link(arm)
        urdf = description.urdf
        chain = urdf.chain(self.tip)
        # Collapse fixed joints into the origin of the next moving joint (or the tip).
        self._origins, self._axes, self.joint_names, self.link_names = [], [], [], []
        self._link_offsets = []  # (moving joint index, fixed offset) per link on the chain
        acc = self.base_pose.copy()
        for j in chain:
            acc = acc @ j.origin
            if j.type in ("revolute", "continuous"):
                self._origins.append(acc)
                self._axes.append(j.axis)
                self.joint_names.append(j.name)
                acc = np.eye(4)
            elif j.type != "fixed":
                raise ValueError(f"unsupported joint type {j.type!r} on the arm chain")
            self.link_names.append(j.child)
            self._link_offsets.append((len(self.joint_names) - 1, acc.copy()))
        self._tip_offset = acc
        if self.joint_names[0] != description.waist_joint or tuple(self.joint_names[1:]) != description.arm(arm).joints:
            raise ValueError(f"expected the {arm} arm's chain to be the waist {description.waist_joint} and its group's joints")
        self._origins = np.array(self._origins)
        self._axes = np.array(self._axes)
        self._origin_is_identity = [np.allclose(O[:3, :3], np.eye(3), atol=0) for O in self._origins]
        # Index of the principal axis each joint turns about (-1 for a general axis) and its sign.
        self._principal = [int(np.argmax(np.abs(a))) if np.isclose(np.max(np.abs(a)), 1.0, atol=1e-15, rtol=0) else -1
                           for a in self._axes]
        self._axis_sign = [float(np.sign(a[k])) if k >= 0 else 1.0 for a, k in zip(self._axes, self._principal)]
        lim = [(urdf.joints[n].lower, urdf.joints[n].upper, urdf.joints[n].velocity) for n in self.joint_names]
        self._all_lower, self._all_upper, self._all_velocity = (np.array(c) for c in zip(*lim))
        k = 0 if waist_free else 1
        self.lower, self.upper = self._all_lower[k:], self._all_upper[k:]
        self.velocity_limit = self._all_velocity[k:]
        self.dof = len(self.lower)
        if not waist_free:
            self.joint_names = self.joint_names[1:]

    # -- forward kinematics ------------------------------------------------------------
    def _full_q(self, q: np.ndarray, waist) -> np.ndarray:
        if self.waist_free:
            return q
        w = np.asarray(waist, dtype=float)
        w = np.full(len(q), float(w)) if w.ndim == 0 else np.broadcast_to(w, (len(q),))
        if not np.isfinite(w).all():
            raise ValueError("waist angle must be finite")
        return np.concatenate([w[:, None], q], axis=1)

    def _frames(self, qf: np.ndarray):
        """Joint frames of N configurations, laid out joint-major for speed.

        Returns rotations (J, 3, 3, N) and positions (J, 3, N) in the world; the batch
        index is last so that every operation below runs on contiguous rows of N.
        """
        n, J = qf.shape
        Rs = np.empty((J, 3, 3, n))
        ps = np.empty((J, 3, n))
        c_all, s_all = np.cos(qf.T), np.sin(qf.T)
        R = np.broadcast_to(self._origins[0][:3, :3, None], (3, 3, n))
        p = np.broadcast_to(self._origins[0][:3, 3, None], (3, n))
        for i in range(J):
            if i:
                O = self._origins[i]
                p = p + _apply_const(R, O[:3, 3])
                if not self._origin_is_identity[i]:
                    R = _times_const(R, O[:3, :3])
            Ri = Rs[i]
            k = self._principal[i]
            if k >= 0:
                # A rotation about a principal axis mixes just two columns of R.
                a, b = (k + 1) % 3, (k + 2) % 3
                c, s = c_all[i], s_all[i] * self._axis_sign[i]
                Ri[:, k] = R[:, k]
                Ri[:, a] = c * R[:, a] + s * R[:, b]
                Ri[:, b] = c * R[:, b] - s * R[:, a]
            else:
                Ri[:] = np.einsum("ijn,njk->ikn", R, axis_angle_matrix(self._axes[i], qf[:, i]))
            ps[i] = p
            R, p = Ri, ps[i]
        return Rs, ps

    def _tip(self, Rs, ps):
        """Tip rotation (3, 3, N) and position (3, N) from the last joint frame."""
        off = self._tip_offset
        R = _times_const(Rs[-1], off[:3, :3])
        p = ps[-1] + _apply_const(Rs[-1], off[:3, 3])
        return R, p

    @staticmethod
    def _poses(R, p) -> np.ndarray:
        """(N, 4, 4) poses from joint-major rotations (3, 3, N) and positions (3, N)."""
        T = np.zeros((R.shape[-1], 4, 4))
        T[:, :3, :3] = R.transpose(2, 0, 1)
        T[:, :3, 3] = p.T
        T[:, 3, 3] = 1.0
        return T

    def fk(self, q, waist=0.0) -> np.ndarray:
        """TCP poses (N, 4, 4) in the world for joint values q (N, dof), radians.

        Batches of fewer than ``FAST_PATH_ROWS`` run compiled (``ik_kernels.forward``, the same
        operations with libm's cosine and sine: poses equal to about 1e-16).
        """
        q, single = _as_batch(q, self.dof, "q")
        qf = self._full_q(q, waist)
        kernels = _ik_kernels() if len(q) < self.FAST_PATH_ROWS and self._kernel_chain is not None else None
        if kernels is not None:
            T = kernels.forward(*self._kernel_chain[:7], np.ascontiguousarray(qf, dtype=float))
        else:
            T = self._poses(*self._tip(*self._frames(qf)))
        return T[0] if single else T

    def link_poses(self, q, waist=0.0) -> dict[str, np.ndarray]:
        """World poses (N, 4, 4) of every link on the chain, the root excluded, by name."""
        q, _ = _as_batch(q, self.dof, "q")
        Rs, ps = self._frames(self._full_q(q, waist))
        out = {}
        for name, (i, off) in zip(self.link_names, self._link_offsets):
            R = _times_const(Rs[i], off[:3, :3])
            p = ps[i] + _apply_const(Rs[i], off[:3, 3])
            out[name] = self._poses(R, p)
        return out

    def jacobian(self, q, waist=0.0) -> np.ndarray:
        """Geometric Jacobians (N, 6, dof) of the TCP in the world: rows vx, vy, vz, wx, wy, wz."""
        q, single = _as_batch(q, self.dof, "q")
        J = self._jacobian(*self._frames(self._full_q(q, waist)))[0]
        return J[0] if single else J

    def _jacobian_rows(self, Rs, ps, p) -> np.ndarray:
        """Jacobians (6, dof, N), batch last, of the TCP at p (3, N) from joint-major frames."""
        first = 0 if self.waist_free else 1
        J = Rs.shape[0] - first
        out = np.empty((J, 6, Rs.shape[-1]))
        k = self._principal[first:]
        if min(k) >= 0:  # principal axes: each joint's world axis is a column of its frame
            out[:, 3:] = Rs[np.arange(first, Rs.shape[0]), :, k] * np.array(self._axis_sign[first:])[:, None, None]
        else:
            out[:, 3:] = np.einsum("jabn,jb->jan", Rs[first:], self._axes[first:])
        z, d = out[:, 3:], p[None] - ps[first:]
        out[:, 0] = z[:, 1] * d[:, 2] - z[:, 2] * d[:, 1]
        out[:, 1] = z[:, 2] * d[:, 0] - z[:, 0] * d[:, 2]
        out[:, 2] = z[:, 0] * d[:, 1] - z[:, 1] * d[:, 0]
        return out.transpose(1, 0, 2)

    def _jacobian(self, Rs, ps):
        """Jacobians (N, 6, dof) plus the tip rotation (3, 3, N) and position (3, N)."""
        R, p = self._tip(Rs, ps)
        return self._jacobian_rows(Rs, ps, p).transpose(2, 0, 1), R, p

    def manipulability(self, q, waist=0.0) -> np.ndarray:
        """Yoshikawa manipulability sqrt(det(J J^T)) (N,) of the TCP Jacobian."""
        J = self.jacobian(np.atleast_2d(q), waist)
        d = np.linalg.det(J @ np.swapaxes(J, 1, 2))
        out = np.sqrt(np.maximum(d, 0.0))
        return out if np.ndim(q) == 2 else out[0]

    # -- inverse kinematics ------------------------------------------------------------
    def random_configurations(self, rng: np.random.Generator, n: int) -> np.ndarray:
        """n configurations (n, dof) drawn uniformly inside the joint limits."""
        return rng.uniform(self.lower, self.upper, size=(n, self.dof))

    # A table of (configuration, TCP pose) samples; the nearest entries seed IK, which then
    # converges in a few Newton steps on the right solution branch. Drawn once with a fixed
    # seed so that every model instance (and process) has the same table.
    SEED_TABLE_SIZE = 50000
    _SEED_TABLE_RNG = 20240601
    _ROTATION_WEIGHT = 0.1  # metres per radian when comparing poses
    _STALL_AFTER = 6  # Newton iterations before a row that is still far off is dropped
    _STALL_ERROR = 0.03  # metres (+ 0.1 m/rad), "far off"
    # Newton rounds of fewer rows (target, seed) than this run in the compiled kernels
    # (planners/ik_kernels.py), the same steps row by row; the batched numpy path is the
    # fallback without numba. ``python benchmarks/bench_fast_path.py`` measures both per batch
    # size: the compiled rows are ahead at every size, from 1 target to 32,768 (README), so
    # they take every round. 0 turns the compiled path off (tests compare the two).
    FAST_PATH_ROWS = math.inf
    # IK turns away the targets outside the arm's reach shell before any Newton step (it changes
    # no answer: ``planners/reach_shell.py``). False tries every target (benchmarks compare).
    REACH_SHELL = True

    @cached_property
    def _kernel_chain(self) -> tuple | None:
        """The chain as the compiled kernels take it (see ``planners.ik_kernels``), or None
        when a joint turns about a general axis (the kernels handle principal axes only)."""
        if min(self._principal) < 0:
            return None
        c = np.ascontiguousarray
        return (c(self._origins[:, :3, :3]), c(self._origins[:, :3, 3]), np.array(self._origin_is_identity),
                np.array(self._principal, dtype=np.int64), np.array(self._axis_sign), c(self._tip_offset[:3, :3]),
                c(self._tip_offset[:3, 3]), c(self.lower), c(self.upper))

    @cached_property
    def _shell(self) -> ReachShell | None:
        """The arm's reach shell (``planners.reach_shell``) at a given waist angle; None with the waist free
        (the shoulder then moves) or for a chain of another shape."""
        if self.waist_free:
            return None
        return ReachShell.from_chain(self._origins, self._axes, self._tip_offset, self._all_lower[1:],
                                     self._all_upper[1:])

    def within_reach_shell(self, targets, waist=0.0) -> np.ndarray:
        """(N,) False where a TCP pose of ``targets`` (N, 4, 4; world frame, m) lies outside the arm's reach
        shell at the waist angle ``waist`` (rad, one or (N,)): no configuration within the joint limits
        reaches it. True promises nothing (IK decides); every target is True with ``REACH_SHELL`` off,
        with the waist free, or for a chain without a shell."""
        targets = np.asarray(targets, dtype=float).reshape(-1, 4, 4)
        return self._possible(targets, np.broadcast_to(np.asarray(waist, dtype=float), (len(targets),)))

    def prepare(self) -> None:
        """Build the IK seed table now (once per arm, about a second), rather than in the first ``ik`` call."""
        self._seed_table

    def _possible(self, targets: np.ndarray, waist: np.ndarray) -> np.ndarray:
        """(N,) whether the arm's reach shell lets each target (N, 4, 4), world, through at its waist angle
        (rad); compiled for batches of fewer than ``FAST_PATH_ROWS`` targets, as the Newton rounds."""
        shell = self._shell
        if shell is None or not self.REACH_SHELL:
            return np.ones(len(targets), bool)
        kernels = _ik_kernels() if len(targets) < self.FAST_PATH_ROWS else None
        if kernels is None:
            return shell.possible(targets, waist)
        return kernels.shell_possible(np.ascontiguousarray(targets), np.ascontiguousarray(waist, dtype=float),
                                      *shell.kernel_args)

    @cached_property
    def _seed_table(self):
        from scipy.spatial import cKDTree

        lo, hi = self._all_lower[1:], self._all_upper[1:]
        q = np.random.default_rng(self._SEED_TABLE_RNG).uniform(lo, hi, size=(self.SEED_TABLE_SIZE, len(lo)))
        # Arm joints only, at waist 0; a waist-free solve turns its targets to match.
        R, p = self._tip(*self._frames(np.concatenate([np.zeros((len(q), 1)), q], axis=1)))
        azimuth = float(np.arctan2(p[1].mean() - self.base_pose[1, 3], p[0].mean() - self.base_pose[0, 3]))
        return q, R.transpose(2, 0, 1).copy(), cKDTree(self._pose_features(R, p)), azimuth

    def _pose_features(self, R, p) -> np.ndarray:
        """(N, 6) features of joint-major tip poses: position and the scaled approach axis.

        The roll about the approach axis is left out: it is the last joint's angle, which
        each seed then takes from its target directly (see ``_roll_to``).
        """
        return np.concatenate([p, R[:, 0] * self._ROTATION_WEIGHT], axis=0).T

    @staticmethod
    def _roll_angle(R_seed: np.ndarray, R_target: np.ndarray) -> np.ndarray:
        """Angles (N,) about the TCP x axis that best turn R_seed towards R_target."""
        M = np.swapaxes(R_seed, 1, 2) @ R_target
        return np.arctan2(M[:, 2, 1] - M[:, 1, 2], M[:, 1, 1] + M[:, 2, 2])

    def _waist_zero_targets(self, targets: np.ndarray, waist: np.ndarray) -> np.ndarray:
        """The targets as seen with the waist turned back to zero (for table lookups)."""
        if not np.any(waist):
            return targets
        base = self.base_pose
        c, s = np.cos(-waist), np.sin(-waist)
        Rz = np.zeros((len(waist), 4, 4))
        Rz[:, 0, 0], Rz[:, 0, 1], Rz[:, 1, 0], Rz[:, 1, 1] = c, -s, s, c
        Rz[:, 2, 2] = Rz[:, 3, 3] = 1.0
        return base @ Rz @ invert_pose(base) @ targets

    def ik(self, targets, rng: np.random.Generator | None = None, *, waist=0.0, q0=None,
           seeds_per_round: tuple[int, ...] = (1, 6, 24), max_iterations: int | None = None,
           position_tolerance: float = 1e-5, rotation_tolerance: float = 1e-4,
           damping: float = 1e-3) -> IKResult:
        """Joint values reaching TCP target poses (N, 4, 4), world frame, by batched damped least squares.

        ``max_iterations`` is per round (default 10, or 20 with the waist free). Solving
        runs in rounds; round r tries ``seeds_per_round[r]`` seeds at once for each
        target not yet solved. Seeds are q0 (if given), then the nearest entries of a
        precomputed pose table, then random in-limit configurations drawn from ``rng``.
        Solutions always lie within the joint limits; ``success`` marks those within the
        tolerances (m, rad). Unreachable targets come back with success False, never an
        exception. With ``waist_free`` the waist is solved for and ``waist`` is ignored.
        Targets outside the arm's reach shell (``planners.reach_shell``: no configuration within
        the limits reaches them) get no Newton step: they fail with q0 (else the zero configuration
        clipped to the limits) and its residuals; the random seeds others get stay the same.
        Rounds of fewer than ``FAST_PATH_ROWS`` rows (target, seed) run the same Newton
        steps compiled (``planners/ik_kernels.py``, when numba is installed): the same
        success flags and iteration counts, joint values equal to about 1e-11 rad.
        """
        targets, single = _as_poses(targets, self.FAST_PATH_ROWS)
        n = len(targets)
        rng = np.random.default_rng(0) if rng is None else rng
        if max_iterations is None:
            # The redundant 7-joint chain takes smaller minimum-norm steps.
            max_iterations = 20 if self.waist_free else 10
        waist = np.asarray(0.0 if self.waist_free else waist, dtype=float)
        waist_all = np.full(n, float(waist)) if waist.ndim == 0 else np.broadcast_to(waist, (n,)).copy()
        if not np.isfinite(waist_all).all():
            raise ValueError("waist angle must be finite")
        table_q, table_R, tree, azimuth = self._seed_table
        n_table = min(sum(seeds_per_round[:2]), len(table_q))  # table seeds, then random ones
        if self.waist_free:
            # Guess the waist that turns the arm's usual workspace towards the target.
            d = targets[:, :3, 3] - self.base_pose[:3, 3]
            waist_all = np.clip(np.arctan2(d[:, 1], d[:, 0]) - azimuth, self.lower[0], self.upper[0])
        if q0 is not None:
            q0 = _as_batch(q0, self.dof, "q0")[0]
            if q0.shape != (n, self.dof):
                q0 = np.broadcast_to(q0, (n, self.dof))
            q0 = np.clip(q0, self.lower, self.upper)
        # Poses no configuration reaches get no Newton step (most candidate grasps are such poses).
        possible = self._possible(targets, waist_all)
        # A waist-free solve also tries the waist a little either side of its guess.
        offsets = (0.0, -0.5, 0.5) if self.waist_free else (0.0,)

        def seeds(todo: np.ndarray, first: int, k: int, drawn: np.ndarray) -> np.ndarray:
            """Seed slots first..first+k-1 of the targets todo, as (len(todo) * k, dof) rows. Random seeds are
            drawn for every target of ``drawn`` (todo among them), so that the draws do not depend on which
            poses the shell turned away."""
            if q0 is not None and first == 0 and k == 1:
                return q0[todo]  # a straight line's seeds: q0 alone, no table and no draws
            out = np.empty((len(todo), k, self.dof))
            slots = np.arange(first, first + k) - (q0 is not None)
            if q0 is not None and first == 0:
                out[:, 0] = q0[todo]
            for o, off in enumerate(offsets):
                # Table slot s uses waist offset s % len(offsets) and the (s // len)-th neighbour.
                cols = np.flatnonzero((slots >= 0) & (slots < n_table) & (slots % len(offsets) == o))
                if not len(cols):
                    continue
                w = np.clip(waist_all[todo] + off, self._all_lower[0], self._all_upper[0])
                t0 = self._waist_zero_targets(targets[todo], w)
                ranks = slots[cols] // len(offsets)
                _, near = tree.query(self._pose_features(t0[:, :3, :3].transpose(1, 2, 0), t0[:, :3, 3].T),
                                     k=list(ranks + 1))
                near = near.reshape(len(todo), len(cols))
                arm_q = table_q[near]  # (T, C, 6)
                # The last joint turns the TCP about its approach axis (the wrist roll axis
                # points the other way, hence the minus).
                roll = self._roll_angle(table_R[near].reshape(-1, 3, 3),
                                        np.repeat(t0[:, :3, :3], len(cols), axis=0)).reshape(near.shape)
                arm_q[..., -1] = np.clip(np.angle(np.exp(1j * (arm_q[..., -1] - roll))), self.lower[-1], self.upper[-1])
                if self.waist_free:
                    arm_q = np.concatenate([np.broadcast_to(w[:, None, None], near.shape + (1,)), arm_q], axis=2)
                out[:, cols] = arm_q
            rand = np.flatnonzero(slots >= n_table)
            if len(rand):
                draws = self.random_configurations(rng, len(drawn) * len(rand)).reshape(len(drawn), len(rand), -1)
                out[:, rand] = draws[possible[drawn]]
            return out.reshape(-1, self.dof)

        best_q = np.empty((n, self.dof))
        best_err = np.full(n, np.inf)
        best_pe = np.full(n, np.inf)
        best_re = np.full(n, np.inf)
        done = np.zeros(n, bool)
        used = 0
        total = 0
        if not possible.all():
            never = np.flatnonzero(~possible)
            best_q[never] = np.clip(0.0, self.lower, self.upper) if q0 is None else q0[never]
            T = self.fk(best_q[never], waist_all[never])
            best_pe[never] = np.linalg.norm(T[:, :3, 3] - targets[never, :3, 3], axis=1)
            # The angle from the trace: a residual to report, where rotation_log's precision near 0 is not needed.
            trace = np.einsum("nij,nij->n", T[:, :3, :3], targets[never, :3, :3])
            best_re[never] = np.arccos(np.clip(0.5 * (trace - 1.0), -1.0, 1.0))
        for r, k in enumerate(seeds_per_round):
            drawn = np.flatnonzero(~done)
            todo = drawn[possible[drawn]]
            if not len(todo):
                break
            rows_t = np.repeat(todo, k)  # target index of each row
            if r == 0:
                rows_q = seeds(todo, used, k, drawn)
                used += k
            else:
                # Each round goes on from the best point so far, beside k - 1 fresh seeds:
                # a slow but steady row is not thrown away at a round's end.
                fresh = seeds(todo, used, k - 1, drawn).reshape(len(todo), k - 1, self.dof)
                used += k - 1
                rows_q = np.concatenate([best_q[todo, None], fresh], axis=1).reshape(-1, self.dof)
            iters = max(2, max_iterations // 2) if r == 0 and len(seeds_per_round) > 1 else max_iterations
            total += self._newton(targets, waist_all, rows_t, rows_q, iters, position_tolerance,
                                  rotation_tolerance, damping, best_q, best_err, best_pe, best_re, done)
        if single:
            return IKResult(best_q[0], done[0], best_pe[0], best_re[0], total)
        return IKResult(best_q, done, best_pe, best_re, total)

    def _newton(self, targets, waist, rows_t, q, max_iterations, pos_tol, rot_tol, damping,
                best_q, best_err, best_pe, best_re, done) -> int:
        """Damped Newton steps on rows (target index, seed); updates the per-target bests in place.

        Arrays are joint-major (batch last) throughout, and the 6x6 damped normal equations
        of many rows are solved by an unrolled Cholesky factorisation, which numpy runs
        faster on thousands of small systems than a batched LAPACK call. Fewer than
        ``FAST_PATH_ROWS`` rows (as shipped, every round) go to the compiled kernel instead
        (``ik_kernels.newton``); this numpy path is the one without numba.
        """
        rw = self._ROTATION_WEIGHT
        kernels = _ik_kernels() if len(rows_t) < self.FAST_PATH_ROWS and self._kernel_chain is not None else None
        if kernels is not None:
            # numpy's per-operation overhead, not arithmetic, dominates small rounds (a single
            # target took 1.3 ms) and its temporaries large ones, so the same steps run compiled,
            # row by row. The arrays are made contiguous so that numba never compiles another
            # specialisation.
            return kernels.newton(*self._kernel_chain, np.ascontiguousarray(targets), np.ascontiguousarray(waist),
                                  np.ascontiguousarray(rows_t, dtype=np.int64), np.ascontiguousarray(q),
                                  int(max_iterations), float(pos_tol), float(rot_tol), float(damping), float(rw),
                                  -1 if self.waist_free else int(self._STALL_AFTER), float(self._STALL_ERROR),
                                  best_q, best_err, best_pe, best_re, done)
        w = np.array([1, 1, 1, rw, rw, rw])
        tgt_p = targets[rows_t, :3, 3].T.copy()
        tgt_R = targets[rows_t, :3, :3].transpose(1, 2, 0).copy()
        wst = waist[rows_t]
        shared = len(np.unique(rows_t)) < len(rows_t)
        for it in range(max_iterations + 1):
            Rs, ps = self._frames(self._full_q(q, wst))
            R, p = self._tip(Rs, ps)
            ep = tgt_p - p
            # Rotation error: the log of Rt R^T from its antisymmetric part and trace.
            M = np.einsum("ikn,jkn->ijn", tgt_R, R)
            v = np.stack([M[2, 1] - M[1, 2], M[0, 2] - M[2, 0], M[1, 0] - M[0, 1]])
            cos = 0.5 * (M[0, 0] + M[1, 1] + M[2, 2] - 1.0)
            sin = 0.5 * np.sqrt(np.einsum("in,in->n", v, v))
            angle = np.arctan2(sin, cos)
            er = 0.5 * v * np.where(sin > 1e-12, angle / np.maximum(sin, 1e-300), 1.0)
            pe = np.sqrt(np.einsum("in,in->n", ep, ep))
            re = angle
            err = pe + rw * re
            # Keep each target's best row (several rows may share a target).
            if shared:
                order = np.lexsort((err, rows_t))
                first = np.ones(len(order), bool)
                first[1:] = rows_t[order][1:] != rows_t[order][:-1]
                sel = order[first]
            else:
                sel = np.arange(len(rows_t))
            t = rows_t[sel]
            better = err[sel] < best_err[t]
            t, sel = t[better], sel[better]
            best_err[t], best_pe[t], best_re[t], best_q[t] = err[sel], pe[sel], re[sel], q[sel]
            done[t] |= (pe[sel] <= pos_tol) & (re[sel] <= rot_tol)
            keep = ~done[rows_t]
            if it >= self._STALL_AFTER and not self.waist_free:
                # Newton converges fast near a solution; a row still far off is in the wrong
                # basin or pinned at a limit, and its target is better served by a new seed.
                keep &= err < self._STALL_ERROR
            if it == max_iterations or not keep.any():
                return it + 1
            if not keep.all():
                q, rows_t, wst = q[keep], rows_t[keep], wst[keep]
                tgt_p, tgt_R = tgt_p[:, keep], tgt_R[:, :, keep]
                Rs, ps, p, ep, er = Rs[..., keep], ps[..., keep], p[:, keep], ep[:, keep], er[:, keep]
            J = self._jacobian_rows(Rs, ps, p)  # (6, dof, N)
            e = np.concatenate([ep, er], axis=0)
            # dq = J^T W (J W J^T + lambda^2 I)^-1 W e, with W the row weights w2.
            Jw = J * w[:, None, None]
            M = np.einsum("ikn,jkn->ijn", Jw, Jw)
            M[np.arange(6), np.arange(6)] += damping ** 2
            dq = np.einsum("ikn,in->kn", Jw, _spd_solve(M, e * w[:, None]))
            # A bounded step keeps the linearisation honest far from the solution.
            m = np.max(np.abs(dq), axis=0)
            dq *= np.minimum(1.0, 0.4 / np.maximum(m, 1e-12))
            q = np.minimum(np.maximum(q + dq.T, self.lower), self.upper)
        return max_iterations + 1


def _spd_solve(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Solve A x = b for symmetric positive definite A (n, n, N) and b (n, N), batch last."""
    if A.shape[-1] < 600:  # few systems: one LAPACK call beats the unrolled loop's overhead
        return np.linalg.solve(A.transpose(2, 0, 1), b.T[..., None])[..., 0].T
    return _cholesky_solve(A, b)


def _cholesky_solve(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Solve A x = b for symmetric positive definite A (n, n, N) and b (n, N), batch last."""
    n = A.shape[0]
    L = np.zeros_like(A)
    for j in range(n):
        d = A[j, j] - np.einsum("kn,kn->n", L[j, :j], L[j, :j])
        L[j, j] = np.sqrt(np.maximum(d, 1e-300))
        for i in range(j + 1, n):
            L[i, j] = (A[i, j] - np.einsum("kn,kn->n", L[i, :j], L[j, :j])) / L[j, j]
    y = np.empty_like(b)
    for i in range(n):
        y[i] = (b[i] - np.einsum("kn,kn->n", L[i, :i], y[:i])) / L[i, i]
    x = np.empty_like(b)
    for i in reversed(range(n)):
        x[i] = (y[i] - np.einsum("kn,kn->n", L[i + 1:, i], x[i + 1:])) / L[i, i]
    return x


class RobotModel:
    """The robot for the planners: its description (URDF and SRDF), each arm's kinematic chain and gripper.

    ``allowed`` holds the link pairs that may touch beyond parent and child (the SRDF's
    ``disable_collisions``). Configurations are (N, J) in ``joint_order`` (radians).
    """

    def __init__(self, description: RobotDescription | None = None, base_pose: np.ndarray | None = None):
        self.description = description if description is not None else RobotDescription.from_files()
        self.urdf = self.description.urdf
        self.allowed = set(self.description.allowed)
        self.base_pose = default_base_pose() if base_pose is None else np.asarray(base_pose, float)
        self._arms: dict = {}
        order = self.joint_order
        self.lower = np.array([self.urdf.joints[n].lower for n in order])
        self.upper = np.array([self.urdf.joints[n].upper for n in order])
        # Tree order: every joint after the joint of its parent link.
        tree, frontier = [], [self.urdf.root]
        while frontier:
            link = frontier.pop(0)
            for j in self.urdf.joints.values():
                if j.parent == link:
                    tree.append(j)
                    frontier.append(j.child)
        self._tree = tree
        self._column = {n: i for i, n in enumerate(order)}
        self.grippers = {a: self.description.gripper(a) for a in ARMS}
        self._finger = {n: a for a in ARMS for n in self.grippers[a].joint_values(0.0)}
        revolute = [j for j in tree if j.type in ("revolute", "continuous") and j.name not in self._finger]
        unknown = [j.name for j in revolute if j.name not in self._column]
        if unknown:
            raise ValueError(f"URDF has revolute joints outside the SRDF's body group: {unknown}")
        self._rev_index = {j.name: k for k, j in enumerate(revolute)}
        self._rev_axes = np.array([j.axis for j in revolute])
        self._rev_cols = np.array([self._column[j.name] for j in revolute])
        # The fingers' revolute linkage joints, turned in one batch by link_poses.
        moving = {j.name for g in self.grippers.values() for j in g.joints if j.type != "fixed"}
        self._bends = [j for j in self._tree if j.name in moving and j.type != "prismatic"]
        self._bend_axes = np.array([j.axis for j in self._bends]).reshape(-1, 3)

    # -- the description's facts ------------------------------------------------------------
    @property
    def joint_order(self) -> tuple:
        """The joints of a configuration, in column order."""
        return self.description.joint_order

    @property
    def home(self) -> np.ndarray:
        """The home configuration (J,), radians (a copy)."""
        return self.description.home.copy()

    def columns(self, arm: str) -> np.ndarray:
        """(6,) an arm's joint columns in a configuration."""
        return self.description.columns(arm)

    def tcp_link(self, arm: str) -> str:
        """The name of an arm's TCP link."""
        return self.description.tcp_link(arm)

    def full(self, arm: str, q, base=None) -> np.ndarray:
        """Configurations (N, J): an arm's joints q (N, 6), the rest from base (J,) or (N, J) (default home)."""
        return self.description.full(arm, q, base)

    def arm(self, arm: str = "right", waist_free: bool = False) -> ArmKinematics:
        """The (cached) kinematic chain of one arm."""
        key = (arm, waist_free)
        if key not in self._arms:
            self._arms[key] = ArmKinematics(self.description, check_arm(arm), waist_free, self.base_pose)
        return self._arms[key]

    @cached_property
    def digest(self) -> str:
        """A SHA-256 of what planning depends on: joints, collision shapes, allowed pairs, the grippers'
        clearance and the base pose (cache keys)."""
        import hashlib

        h = hashlib.sha256(np.ascontiguousarray(self.base_pose).tobytes())
        for j in sorted(self.urdf.joints.values(), key=lambda j: j.name):
            h.update(repr((j.name, j.type, j.parent, j.child, j.lower, j.upper, j.velocity, j.mimic)).encode())
            h.update(np.ascontiguousarray(j.origin).tobytes() + np.ascontiguousarray(j.axis).tobytes())
        for name in sorted(self.urdf.links):
            for shape in self.urdf.links[name].shapes:
                h.update(repr((name, shape.kind, tuple(shape.size))).encode())
                h.update(np.ascontiguousarray(shape.origin).tobytes())
        h.update(repr(sorted(tuple(sorted(p)) for p in self.allowed)).encode())
        for arm in ARMS:  # the jaw's approach clearance is the one gripper fact the URDF does not hold
            h.update(repr(self.grippers[arm].clearance).encode())
        return h.hexdigest()

    @cached_property
    def mirrored(self) -> bool:
        """Whether the left arm is the right arm mirrored in y (limits and FK): then one IK batch serves both."""
        right, left = self.arm("right"), self.arm("left")
        q = right.random_configurations(np.random.default_rng(0), 64)
        flip = mirror_configuration(np.ones(6))
        lo, hi = np.minimum(right.lower * flip, right.upper * flip), np.maximum(right.lower * flip, right.upper * flip)
        return bool(np.allclose(lo, left.lower, atol=1e-12) and np.allclose(hi, left.upper, atol=1e-12)
                    and np.allclose(left.fk(mirror_configuration(q)), MIRROR @ right.fk(q) @ MIRROR, atol=1e-9))

    def ik(self, arms, targets, rng: np.random.Generator | None = None, q0=None, **kw) -> IKResult:
        """IK of TCP targets (N, 4, 4), world frame, each for its own arm (``arms``: N names), in one batch.

        The left arm's targets are solved as the right arm's mirrored in y when the model is
        symmetric; otherwise each arm's rows go to its own chain. ``q0`` (N, 6) and the other
        keywords are as in ``ArmKinematics.ik``.
        """
        arms = np.asarray(arms)
        targets = np.asarray(targets, dtype=float)
        left = arms == "left"
        if not left.any() or (left.all() and not self.mirrored):
            return self.arm("left" if left.any() else "right").ik(targets, rng, q0=q0, **kw)
        q0 = None if q0 is None else np.broadcast_to(np.asarray(q0, dtype=float), (len(targets), 6))
        if self.mirrored:
            t = targets.copy()
            t[left] = MIRROR @ t[left] @ MIRROR
            seed = None if q0 is None else np.where(left[:, None], mirror_configuration(q0), q0)
            r = self.arm("right").ik(t, rng, q0=seed, **kw)
            return IKResult(np.where(left[:, None], mirror_configuration(r.q), r.q), r.success, r.position_error,
                            r.rotation_error, r.iterations)
        out = IKResult(np.zeros((len(targets), 6)), np.zeros(len(targets), bool), np.zeros(len(targets)),
                       np.zeros(len(targets)), 0)
        for arm, rows in (("right", ~left), ("left", left)):
            r = self.arm(arm).ik(targets[rows], rng, q0=None if q0 is None else q0[rows], **kw)
            out.q[rows], out.success[rows], out.position_error[rows], out.rotation_error[rows] = (
                r.q, r.success, r.position_error, r.rotation_error)
        return out

    @cached_property
    def link_names(self) -> tuple[str, ...]:
        """Every link, root first."""
        return (self.urdf.root,) + tuple(j.child for j in self._tree)

    # Batches of at most this many configurations walk the tree in the compiled kernel
    # (planners/collision_kernels.py), with bit-identical poses; numpy is the fallback without
    # numba. The compiled walk is ahead at every batch size measured (bench_collision,
    # bench_fast_path), so it takes them all. 0 turns the compiled path off (tests compare the two).
    FAST_PATH_ROWS = math.inf

    @cached_property
    def _kernel_tree(self) -> tuple | None:
        """The tree as ``collision_kernels.link_poses`` takes it, or None: when numba is missing,
        when the tree holds a joint the kernel does not handle (a prismatic one), or when the
        kernel's poses are not bit-identical to the numpy path's on random configurations
        (a BLAS that rounds its 4x4 products otherwise than OpenBLAS's FMA kernels)."""
        kernels = _collision_kernels()
        if kernels is None:
            return None
        slot = {self.urdf.root: 0} | {j.child: t + 1 for t, j in enumerate(self._tree)}
        bends = {j.name: k for k, j in enumerate(self._bends)}
        kind, column = [], []
        for j in self._tree:
            if j.name in bends:
                kind.append(kernels.BEND)
                column.append(bends[j.name])
            elif j.name in self._finger or j.type not in ("fixed", "revolute", "continuous"):
                return None
            elif j.type == "fixed":
                kind.append(kernels.FIXED)
                column.append(0)
            else:
                kind.append(kernels.REVOLUTE)
                column.append(self._rev_index[j.name])
        c = np.ascontiguousarray
        tree = (kernels, c(self.base_pose, dtype=float), np.array([slot[j.parent] for j in self._tree], dtype=np.int64),
                c(np.array([j.origin for j in self._tree], dtype=float)), np.array(kind, dtype=np.int64),
                np.array(column, dtype=np.int64), c(self._rev_axes, dtype=float), c(self._bend_axes, dtype=float))
        rng = np.random.default_rng(0)
        q = rng.uniform(self.lower, self.upper, (64, len(self.lower)))
        jaw = rng.uniform(0.0, self.open_jaws.max(), (64, 2))
        fast, slow = self._link_poses_compiled(tree, q, *self._bend_trig(jaw)), self._link_poses_numpy(
            q, self._finger_values(jaw))
        if not all(np.array_equal(fast[i], slow[k]) for i, k in enumerate(self.link_names)):
            logging.getLogger(__name__).warning("compiled link_poses differ from numpy's here: using numpy only")
            return None
        return tree

    def _finger_values(self, jaw: np.ndarray) -> dict[str, np.ndarray]:
        """Every finger joint's values (N,) at jaw widths (N, 2) (right, left; m)."""
        fingers = {}
        for a, arm in enumerate(ARMS):
            fingers.update(self.grippers[arm].joint_values(jaw[:, a]))
        return fingers

    def link_poses(self, q, jaw=None) -> dict[str, np.ndarray]:
        """World poses (N, 4, 4) of every link for configurations q (N, J) in ``joint_order``.

        ``jaw`` (N, 2) holds the right and left jaw widths in metres (default: fully open);
        the fingers' linkage joints follow from them (see ``Gripper``). Batches of at most
        ``FAST_PATH_ROWS`` configurations run compiled (``planners/collision_kernels.py``),
        with bit-identical poses.
        """
        return dict(zip(self.link_names, self.link_pose_array(q, jaw)))

    def link_pose_array(self, q, jaw=None) -> np.ndarray:
        """``link_poses`` as one array (L, N, 4, 4), the links in ``link_names`` order (root first): what a
        batched caller indexes without building a dict."""
        q, _ = _as_batch(q, len(self.joint_order), "q")
        n = len(q)
        if jaw is None:
            jaw = self.open_jaws
        jaw = np.asarray(jaw, dtype=float)
        if jaw.shape != (n, 2):
            jaw = np.broadcast_to(jaw, (n, 2))
        if not np.isfinite(jaw).all():
            raise ValueError("jaw widths contain NaN or infinite values")
        tree = self._kernel_tree if n <= self.FAST_PATH_ROWS else None
        if tree is not None:
            return self._link_poses_compiled(tree, q, *self._bend_trig(jaw))
        out = self._link_poses_numpy(q, self._finger_values(jaw))
        return np.stack([out[name] for name in self.link_names])

    @cached_property
    def _bend_plan(self) -> tuple | None:
        """How ``_bend_values`` gets each finger linkage joint (``_bends`` order) from its jaw's drive angle:
        (arm index, mimic multiplier, offset, whether it is a drive) arrays; None when a joint mimics
        another mimic (then ``_finger_values`` serves)."""
        arm, mult, offset, drive = [], [], [], []
        for j in self._bends:
            a = self._finger[j.name]
            joint = {g.name: g for g in self.grippers[a].joints}[j.name]
            if joint.mimic is not None and joint.mimic[0] not in self.grippers[a].drives:
                return None
            m, o = joint.mimic[1:] if joint.mimic is not None else (1.0, 0.0)
            arm.append(ARMS.index(a))
            mult.append(m)
            offset.append(o)
            drive.append(joint.mimic is None)
        return np.array(arm, dtype=int), np.array(mult, dtype=float), np.array(offset, dtype=float), np.array(drive)

    def _bend_values(self, jaw: np.ndarray) -> np.ndarray:
        """(N, Jb) the finger linkage joints' values (rad, ``_bends`` order) at jaw widths (N, 2): the values of
        ``_finger_values``, by the same arithmetic, without a dict per joint."""
        plan = self._bend_plan
        if plan is None:
            fingers = self._finger_values(jaw)
            return np.stack([fingers[j.name] for j in self._bends], axis=1)
        arm, mult, offset, drive = plan
        if self._same_hands:  # one interpolation for both jaws (it is element-wise)
            angle = self.grippers[ARMS[0]].angle(jaw)[:, arm]
        else:
            angle = np.stack([self.grippers[a].angle(jaw[:, k]) for k, a in enumerate(ARMS)], axis=1)[:, arm]
        return np.where(drive, angle, mult * angle + offset)

    def _bend_trig(self, jaw: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Cosines and sines (N, Jb) of ``_bend_values(jaw)``, contiguous, as the compiled FK takes them. Kept
        per jaw array of up to 64 rows: small checks, whose fixed costs count, come back with the same few
        widths (open, or holding a grasp)."""
        n = len(jaw)
        if n > 1 and jaw.strides[0] == 0 and self._rows_alike:
            # One jaw pair broadcast to every row (a motion's checks): its row's values, repeated, keep
            # the cache from filling with a copy per batch size.
            c, s = self._bend_trig(jaw[:1])
            return np.repeat(c, n, axis=0), np.repeat(s, n, axis=0)
        key = (jaw.shape, jaw.tobytes()) if n <= 64 else None
        out = self._trig_cache.get(key)
        if out is None:
            bent = self._bend_values(jaw)
            # Writable, though never written: numba would compile another specialisation for read-only arrays.
            out = np.ascontiguousarray(np.cos(bent)), np.ascontiguousarray(np.sin(bent))
            if key is not None:
                if len(self._trig_cache) >= 256:
                    self._trig_cache.clear()
                self._trig_cache[key] = out
        return out

    @cached_property
    def _trig_cache(self) -> dict:
        return {}

    @cached_property
    def _rows_alike(self) -> bool:
        """Whether numpy's cosine and sine give every row of a batch of equal rows the bits they give one row
        (a SIMD loop could round its lanes and its tail apart), so that ``_bend_trig`` may repeat one row."""
        rng = np.random.default_rng(0)
        row = rng.uniform(-np.pi, np.pi, (1, 2 * len(self._bends) + 1))
        many = np.repeat(row, 67, axis=0)
        return all(np.array_equal(f(many), np.repeat(f(row), 67, axis=0)) for f in (np.cos, np.sin))

    @cached_property
    def _same_hands(self) -> bool:
        """Whether both grippers map jaw widths to drive angles by the same table (the HiroNX's do)."""
        a, b = (self.grippers[arm] for arm in ARMS)
        return np.array_equal(a.widths, b.widths) and np.array_equal(a.angles, b.angles)

    def _link_poses_compiled(self, tree: tuple, q: np.ndarray, cos_bent: np.ndarray, sin_bent: np.ndarray) -> np.ndarray:
        """``_link_poses_numpy`` in the compiled kernel, as (L, N, 4, 4) in ``link_names`` order: few
        configurations pay numpy's per-operation overhead (once per joint) many times over their
        arithmetic. numpy takes the sines and cosines, since its SIMD ones need not match libm's to
        the last bit."""
        kernels, base, parent, origin, kind, column, rev_axes, bend_axes = tree
        rev = q[:, self._rev_cols]
        c = np.ascontiguousarray
        return kernels.link_poses(base, parent, origin, kind, column, rev_axes, c(np.cos(rev)), c(np.sin(rev)),
                                  bend_axes, cos_bent, sin_bent)

    def _link_poses_numpy(self, q: np.ndarray, fingers: dict) -> dict[str, np.ndarray]:
        """World poses (N, 4, 4) of every link at configurations q (N, J) and finger joint values (N,), batched."""
        n = len(q)
        out = {self.urdf.root: np.broadcast_to(self.base_pose, (n, 4, 4))}
        turns = axis_angle_matrix(self._rev_axes, q[:, self._rev_cols])  # (N, J, 3, 3), all at once
        bend = dict(zip((j.name for j in self._bends), np.moveaxis(axis_angle_matrix(
            self._bend_axes, np.stack([fingers[j.name] for j in self._bends], axis=1)), 1, 0)))
        for j in self._tree:
            T = out[j.parent] @ j.origin
            if j.name in bend:
                T[:, :3, :3] = T[:, :3, :3] @ bend[j.name]
            elif j.name in fingers:  # a prismatic finger
                T[:, :3, 3] += (T[:, :3, :3] @ j.axis) * fingers[j.name][:, None]
            elif j.type in ("revolute", "continuous"):
                T[:, :3, :3] = T[:, :3, :3] @ turns[:, self._rev_index[j.name]]
            out[j.child] = T
        return out

    def gripper(self, arm: str = "right") -> Gripper:
        """An arm's gripper, as the URDF describes it."""
        return self.grippers[check_arm(arm)]

    @property
    def open_jaws(self) -> np.ndarray:
        """Both jaws wide open (2,): (right, left) widths in metres."""
        return np.array([self.grippers[a].stroke for a in ARMS])

    @property
    def jaw_limits(self) -> tuple[float, float]:
        """Smallest and largest jaw width in metres (the right gripper's; the left one is the same hand)."""
        return self.grippers["right"].limits


@lru_cache(maxsize=1)
def shared_robot() -> RobotModel:
    """One RobotModel of the default HiroNX for the whole process.

    The model is read-only once built, and its arms' IK seed tables take a while, so the
    planners and environments that are not given a model share this one.
    """
    return RobotModel()


def downward_poses(rng: np.random.Generator, n: int, low, high, max_tilt: float = 0.6) -> np.ndarray:
    """n TCP poses (n, 4, 4) in a world box [low, high] (m), approaching about straight down.

    The approach axis is -z tilted by up to ``max_tilt`` rad in a random direction, turned
    by a random angle about the vertical: poses a hand takes over a table.
    """
    down = np.array([[0, 0, 1], [0, 1, 0], [-1, 0, 0.0]])  # x (approach) along -z
    axes = rng.normal(size=(n, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    T = np.tile(np.eye(4), (n, 1, 1))
    T[:, :3, :3] = axis_angle_matrix(np.tile([0, 0, 1.0], (n, 1)), rng.uniform(-np.pi, np.pi, n)) @ down
    T[:, :3, :3] = axis_angle_matrix(axes, rng.uniform(0, max_tilt, n)) @ T[:, :3, :3]
    T[:, :3, 3] = rng.uniform(low, high, (n, 3))
    return T


def mirror_configuration(q: np.ndarray) -> np.ndarray:
    """Joint values (..., 6) or (..., 7 with the waist first) of the other arm mirrored in y."""
    q = np.asarray(q, dtype=float)
    # Mirroring in y reverses rotations about x and z (joints 0, 3, 5 and the waist).
    signs = {6: np.array([-1, 1, 1, -1, 1, -1.0]), 7: np.array([-1, -1, 1, 1, -1, 1, -1.0])}
    if q.shape[-1] not in signs:
        raise ValueError(f"q must have 6 or 7 joint values, got shape {q.shape}")
    return q * signs[q.shape[-1]]
