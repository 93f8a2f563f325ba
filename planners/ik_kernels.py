"""Compiled (numba) damped Newton steps of ``ArmKinematics.ik``, for batches of any size.

One job: run the rows (target, seed) of one IK round row by row in machine code, where the
numpy path pays its per-operation overhead once per array operation and Newton iteration
(about 1.3 ms for a single target). ``ArmKinematics`` keeps the seeds (the pose table and
the draws from its ``rng``) and sends rounds of fewer than ``FAST_PATH_ROWS`` rows (all of
them, as shipped) here. The arithmetic is the numpy path's, operation for operation and in the
same order (``ArmKinematics._frames``, ``_tip``, ``_jacobian_rows`` and ``_newton``), so FK and
Jacobians are bit-identical to it. Two steps cannot be: the rotation error's arctangent
(glibc's here, numpy's SIMD one there, 1 ulp apart now and then) and the 6x6 solve (the
numpy path's Cholesky here; numpy itself calls LAPACK's LU below 600 rows). So answers
agree to about 1e-11 rad, with the same success flags and iteration counts.

Frames and units are those of ``ArmKinematics``: poses in the world frame (metres),
joint values in radians, rotation error as an axis-angle vector (rad). The chain is given
as constant arrays (see ``ArmKinematics``): for each moving joint i (the waist first) the
fixed transform from the previous joint frame (``origin_R[i]``, ``origin_p[i]``; the first
one from the world), whether that rotation is the identity, the principal axis (0, 1, 2 for
x, y, z) it turns about and the axis' sign; then the fixed TCP offset from the last joint
frame. Importing this module compiles nothing; each kernel compiles on its first call (or
loads numba's on-disk cache, ``cache=True``).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def _apply_const(R, v, out):
    """out = R @ v (3,) for a rotation R (3, 3) and a constant v (3,), skipping v's zeros as the numpy path does."""
    for a in range(3):
        acc = 0.0
        for j in range(3):
            if v[j] != 0.0:
                acc += R[a, j] * v[j]
        out[a] = acc


@njit(cache=True)
def _times_const(R, M, out):
    """out = R @ M (3, 3) for a rotation R and a constant M, column by column as the numpy path does."""
    for k in range(3):
        for a in range(3):
            acc = 0.0
            for j in range(3):
                if M[j, k] != 0.0:
                    acc += R[a, j] * M[j, k]
            out[a, k] = acc


@njit(cache=True)
def _frames(origin_R, origin_p, origin_identity, principal, axis_sign, qf, Rs, ps, off, Rtmp):
    """World rotations Rs (J, 3, 3) and positions ps (J, 3) of the J joint frames at joint values qf (J,), rad.

    ``off`` (3,) and ``Rtmp`` (3, 3) are scratch space (no allocation per row).
    """
    J = qf.shape[0]
    R = origin_R[0]
    p = origin_p[0]
    for i in range(J):
        if i:
            _apply_const(R, origin_p[i], off)
            for a in range(3):
                ps[i, a] = p[a] + off[a]
            if not origin_identity[i]:
                _times_const(R, origin_R[i], Rtmp)
                R = Rtmp
        else:
            for a in range(3):
                ps[0, a] = p[a]
        k = principal[i]
        a_, b_ = (k + 1) % 3, (k + 2) % 3
        c, s = math.cos(qf[i]), math.sin(qf[i]) * axis_sign[i]
        for r in range(3):
            # A rotation about a principal axis mixes just two columns of R.
            Rk, Ra, Rb = R[r, k], R[r, a_], R[r, b_]
            Rs[i, r, k] = Rk
            Rs[i, r, a_] = c * Ra + s * Rb
            Rs[i, r, b_] = c * Rb - s * Ra
        R = Rs[i]
        p = ps[i]


@njit(cache=True)
def _tip(Rs, ps, tip_R, tip_p, R, p, off):
    """TCP rotation R (3, 3) and position p (3,), world frame, from the last joint frame of Rs, ps; ``off``: scratch."""
    last = Rs.shape[0] - 1
    _times_const(Rs[last], tip_R, R)
    _apply_const(Rs[last], tip_p, off)
    for a in range(3):
        p[a] = ps[last, a] + off[a]


@njit(cache=True)
def forward(origin_R, origin_p, origin_identity, principal, axis_sign, tip_R, tip_p, qf):
    """TCP poses (N, 4, 4), world frame (m), of N full-chain configurations qf (N, J), rad (the waist first)."""
    n, J = qf.shape
    out = np.zeros((n, 4, 4))
    Rs, ps = np.empty((J, 3, 3)), np.empty((J, 3))
    R, p, off, Rtmp = np.empty((3, 3)), np.empty(3), np.empty(3), np.empty((3, 3))
    for r in range(n):
        _frames(origin_R, origin_p, origin_identity, principal, axis_sign, qf[r], Rs, ps, off, Rtmp)
        _tip(Rs, ps, tip_R, tip_p, R, p, off)
        out[r, :3, :3] = R
        out[r, :3, 3] = p
        out[r, 3, 3] = 1.0
    return out


@njit(cache=True)
def _jacobian(Rs, ps, p, principal, axis_sign, first, J6):
    """Geometric Jacobian J6 (6, dof) of the TCP at p (3,), world frame: rows vx, vy, vz, wx, wy, wz.

    Joint columns are the frames first.. of Rs, ps (first = 1 with the waist fixed).
    """
    for c in range(J6.shape[1]):
        i = c + first
        k = principal[i]
        z0, z1, z2 = Rs[i, 0, k] * axis_sign[i], Rs[i, 1, k] * axis_sign[i], Rs[i, 2, k] * axis_sign[i]
        d0, d1, d2 = p[0] - ps[i, 0], p[1] - ps[i, 1], p[2] - ps[i, 2]
        J6[0, c] = z1 * d2 - z2 * d1
        J6[1, c] = z2 * d0 - z0 * d2
        J6[2, c] = z0 * d1 - z1 * d0
        J6[3, c], J6[4, c], J6[5, c] = z0, z1, z2


@njit(cache=True)
def _spd_solve(A, b, x, L, y):
    """x = A^-1 b for a symmetric positive definite A (n, n), by the numpy path's Cholesky (``_cholesky_solve``).

    ``L`` (n, n) and ``y`` (n,) are scratch space; only L's lower triangle is used.
    """
    n = A.shape[0]
    for j in range(n):
        acc = 0.0
        for k in range(j):
            acc += L[j, k] * L[j, k]
        L[j, j] = math.sqrt(max(A[j, j] - acc, 1e-300))
        for i in range(j + 1, n):
            acc = 0.0
            for k in range(j):
                acc += L[i, k] * L[j, k]
            L[i, j] = (A[i, j] - acc) / L[j, j]
    for i in range(n):
        acc = 0.0
        for k in range(i):
            acc += L[i, k] * y[k]
        y[i] = (b[i] - acc) / L[i, i]
    for i in range(n - 1, -1, -1):
        acc = 0.0
        for k in range(i + 1, n):
            acc += L[k, i] * x[k]
        x[i] = (y[i] - acc) / L[i, i]


@njit(cache=True)
def newton(origin_R, origin_p, origin_identity, principal, axis_sign, tip_R, tip_p, lower, upper,
           targets, waist, rows_t, q, max_iterations, pos_tol, rot_tol, damping, rot_weight,
           stall_after, stall_error, best_q, best_err, best_pe, best_re, done):
    """Damped Newton steps on rows (target ``rows_t[r]``, seed ``q[r]``): ``ArmKinematics._newton``, compiled.

    ``targets`` (n, 4, 4) are TCP poses in the world (m); ``waist`` (n,) the fixed waist
    angle of each target (rad), unused when the waist is free (q then holds it first: q
    has J columns, else J - 1). Each iteration evaluates every live row, keeps
    each target's best row so far (lowest error in m + ``rot_weight`` m/rad; the first row
    on ties) in ``best_q``, ``best_err``, ``best_pe`` (m), ``best_re`` (rad), marks ``done``
    the targets within ``pos_tol`` m and ``rot_tol`` rad, drops the rows of done targets and,
    from iteration ``stall_after`` on (if it is >= 0), rows whose error is still
    >= ``stall_error``; then it takes one bounded damped least-squares step on each live row
    and clips it to [lower, upper]. Returns the number of iterations run (the last
    iteration + 1), as the numpy path does. The best arrays are updated in place.
    """
    m, dof = q.shape
    J = origin_R.shape[0]
    first = J - dof
    n = targets.shape[0]
    q = q.copy()
    w = np.array([1.0, 1.0, 1.0, rot_weight, rot_weight, rot_weight])
    Rs = np.empty((m, J, 3, 3))
    ps = np.empty((m, J, 3))
    tip_ps = np.empty((m, 3))
    e = np.empty((m, 6))
    err = np.empty(m)
    pe = np.empty(m)
    re = np.empty(m)
    qf = np.empty(J)
    R = np.empty((3, 3))
    M = np.empty((3, 3))
    off = np.empty(3)
    Rtmp = np.empty((3, 3))
    L = np.zeros((6, 6))
    y = np.empty(6)
    J6 = np.empty((6, dof))
    A = np.empty((6, 6))
    rhs = np.empty(6)
    x = np.empty(6)
    dq = np.empty(dof)
    it_err = np.full(n, np.inf)
    it_sel = np.full(n, -1)
    live = np.arange(m)  # the live rows, in their original order (ties go to the first)
    n_live = m
    d2 = damping ** 2
    for it in range(max_iterations + 1):
        for a in range(n_live):
            r = live[a]
            t = rows_t[r]
            if first:
                qf[0] = waist[t]
            for c in range(dof):
                qf[first + c] = q[r, c]
            _frames(origin_R, origin_p, origin_identity, principal, axis_sign, qf, Rs[r], ps[r], off, Rtmp)
            p = tip_ps[r]
            _tip(Rs[r], ps[r], tip_R, tip_p, R, p, off)
            for c in range(3):
                e[r, c] = targets[t, c, 3] - p[c]
            # Rotation error: the log of Rt R^T from its antisymmetric part and trace.
            for i in range(3):
                for j in range(3):
                    acc = 0.0
                    for k in range(3):
                        acc += targets[t, i, k] * R[j, k]
                    M[i, j] = acc
            v0, v1, v2 = M[2, 1] - M[1, 2], M[0, 2] - M[2, 0], M[1, 0] - M[0, 1]
            cos = 0.5 * (M[0, 0] + M[1, 1] + M[2, 2] - 1.0)
            sin = 0.5 * math.sqrt(0.0 + v0 * v0 + v1 * v1 + v2 * v2)
            angle = math.atan2(sin, cos)
            f = angle / max(sin, 1e-300) if sin > 1e-12 else 1.0
            e[r, 3], e[r, 4], e[r, 5] = 0.5 * v0 * f, 0.5 * v1 * f, 0.5 * v2 * f
            pe[r] = math.sqrt(0.0 + e[r, 0] * e[r, 0] + e[r, 1] * e[r, 1] + e[r, 2] * e[r, 2])
            re[r] = angle
            err[r] = pe[r] + rot_weight * angle
        # Keep each target's best row (several rows may share a target).
        for a in range(n_live):
            r = live[a]
            t = rows_t[r]
            if err[r] < it_err[t]:
                it_err[t], it_sel[t] = err[r], r
        for a in range(n_live):
            t = rows_t[live[a]]
            s = it_sel[t]
            if s < 0:
                continue  # this target's row was handled already
            if err[s] < best_err[t]:
                best_err[t], best_pe[t], best_re[t] = err[s], pe[s], re[s]
                best_q[t] = q[s]
                done[t] |= (pe[s] <= pos_tol) and (re[s] <= rot_tol)
            it_err[t], it_sel[t] = np.inf, -1
        kept = 0
        for a in range(n_live):
            r = live[a]
            # Newton converges fast near a solution; a row still far off is in the wrong
            # basin or pinned at a limit, and its target is better served by a new seed.
            if not done[rows_t[r]] and not (0 <= stall_after <= it and not err[r] < stall_error):
                live[kept] = r
                kept += 1
        if it == max_iterations or kept == 0:
            return it + 1
        n_live = kept
        for a in range(n_live):
            r = live[a]
            _jacobian(Rs[r], ps[r], tip_ps[r], principal, axis_sign, first, J6)
            # dq = J^T W (J W J^T + lambda^2 I)^-1 W e, with W the row weights w2.
            for i in range(6):
                for j in range(6):
                    acc = 0.0
                    for k in range(dof):
                        acc += (J6[i, k] * w[i]) * (J6[j, k] * w[j])
                    A[i, j] = acc
                A[i, i] += d2
                rhs[i] = e[r, i] * w[i]
            _spd_solve(A, rhs, x, L, y)
            big = 0.0
            for k in range(dof):
                acc = 0.0
                for i in range(6):
                    acc += (J6[i, k] * w[i]) * x[i]
                dq[k] = acc
                big = max(big, abs(acc))
            # A bounded step keeps the linearisation honest far from the solution.
            scale = min(1.0, 0.4 / max(big, 1e-12))
            for k in range(dof):
                q[r, k] = min(max(q[r, k] + dq[k] * scale, lower[k]), upper[k])
    return max_iterations + 1


@njit(cache=True)
def shell_possible(targets, waist, waist_R, waist_p, waist_axis, shoulder, roll_R, roll_p, along, across, turned,
                   lo, hi, near, far, margin):
    """(N,) ``ReachShell.possible`` row by row: False where no configuration puts the TCP at ``targets``
    (N, 4, 4), world, with the waist at ``waist`` (N,), rad; the rest is the shell's ``kernel_args``."""
    n = targets.shape[0]
    out = np.empty(n, np.bool_)
    v2 = 0.0
    for i in range(3):
        v2 += along[i] * along[i] + across[i] * across[i]
    width = hi - lo
    two_pi = 2.0 * math.pi
    d = np.empty(3)
    x, y, z = waist_axis[0], waist_axis[1], waist_axis[2]
    sx, sy, sz = shoulder[0], shoulder[1], shoulder[2]
    for r in range(n):
        # The shoulder offset turned by the waist angle about its axis (axis_angle_matrix's entries), then into
        # the world by the waist's frame.
        c, s = math.cos(waist[r]), math.sin(waist[r])
        C = 1.0 - c
        turned_shoulder = ((c + x * x * C) * sx + (x * y * C - z * s) * sy + (x * z * C + y * s) * sz,
                           (y * x * C + z * s) * sx + (c + y * y * C) * sy + (y * z * C - x * s) * sz,
                           (z * x * C - y * s) * sx + (z * y * C + x * s) * sy + (c + z * z * C) * sz)
        for i in range(3):
            acc = targets[r, i, 3] - waist_p[i]
            for j in range(3):
                acc += targets[r, i, j] * roll_p[j] - waist_R[i, j] * turned_shoulder[j]
            d[i] = acc
        a, b, c, dd = v2, 0.0, 0.0, 0.0
        for j in range(3):
            rd = 0.0  # d in the last joint's frame, component j
            for i in range(3):
                m = 0.0
                for k in range(3):
                    m += targets[r, i, k] * roll_R[k, j]
                rd += d[i] * m
            a += 2.0 * rd * along[j]
            b += 2.0 * rd * across[j]
            c += 2.0 * rd * turned[j]
        for i in range(3):
            dd += d[i] * d[i]
        a += dd
        amp, phi = math.hypot(b, c), math.atan2(c, b)
        e0 = a + b * math.cos(lo) + c * math.sin(lo)
        e1 = a + b * math.cos(hi) + c * math.sin(hi)
        top = a + amp if (phi - lo) % two_pi <= width else max(e0, e1)
        bottom = a - amp if (phi + math.pi - lo) % two_pi <= width else min(e0, e1)
        out[r] = math.sqrt(max(bottom, 0.0)) <= far + margin and math.sqrt(top) >= near - margin
    return out


@njit(cache=True)
def pose_defect(T, tol):
    """What is wrong with target poses T (N, 4, 4), in ``kinematics._as_poses``' order: 0 nothing, 1 an entry
    that is not finite, 2 a rotation that is not orthonormal (an entry of R R^T off the identity's by more
    than ``tol``) or not right-handed (a negative determinant)."""
    n = T.shape[0]
    for r in range(n):
        for i in range(4):
            for j in range(4):
                if not math.isfinite(T[r, i, j]):
                    return 1
    for r in range(n):
        for i in range(3):
            for j in range(3):
                acc = 0.0
                for k in range(3):
                    acc += T[r, i, k] * T[r, j, k]
                if abs(acc - (1.0 if i == j else 0.0)) > tol:
                    return 2
        # Orthonormal, so the determinant is +-1 and its sign is the cofactor expansion's.
        det = (T[r, 0, 0] * (T[r, 1, 1] * T[r, 2, 2] - T[r, 1, 2] * T[r, 2, 1])
               - T[r, 0, 1] * (T[r, 1, 0] * T[r, 2, 2] - T[r, 1, 2] * T[r, 2, 0])
               + T[r, 0, 2] * (T[r, 1, 0] * T[r, 2, 1] - T[r, 1, 1] * T[r, 2, 0]))
        if det < 0.0:
            return 2
    return 0
