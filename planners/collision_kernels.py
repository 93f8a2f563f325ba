"""Compiled (numba) kernels of the collision checks: whole-robot FK and the broad phase.

Three jobs, configuration by configuration in machine code, where the numpy paths pay their
per-operation overhead once per joint or per array operation (a few tenths of a ms a call
whatever the batch; the planners check 1 to 40 configurations at a time):

- ``link_poses`` walks the URDF tree (both arms, the head and the grippers' linkage) for
  ``RobotModel.link_poses``;
- ``shape_poses`` places every collision shape on its link (the robot's and the held
  objects'), beside the static ones, in the one array the broad phase reads;
- ``candidates`` runs ``CollisionModel._test``'s world-axis box broad phase and exact
  oriented-box test; FCL's narrow phase for the other shapes stays in Python.

The FK arithmetic is the numpy path's, operation for operation and in the same order, so the
poses are bit-identical to it:

- the joint angles' cosines and sines come in computed by numpy (its SIMD sin and cos need
  not agree with libm's to the last bit);
- the axis-angle matrices are ``transforms.axis_angle_matrix``'s expressions, evaluated
  without fused multiply-adds (numpy's element-wise ufuncs round every product);
- the 4x4 and 3x3 matrix products are those of numpy's ``@``, which runs OpenBLAS's dgemm
  for every matrix of a stack: a chain of fused multiply-adds over k = 0, 1, 2(, 3) from the
  first product. ``_matmul`` makes those FMAs explicit (``_fma``). A machine whose BLAS
  rounds otherwise would break the identity, so ``RobotModel`` (for ``link_poses``) and
  ``CollisionModel`` (for ``shape_poses``) compare the two paths on random configurations
  before they first use a kernel, and keep to numpy if they differ.

The broad phase makes the numpy path's comparisons on the same values (the boxes' extents
summed in the same order), so it finds the same pairs. Frames and units are those of
``RobotModel``: poses (4, 4) in the world frame, metres, angles in radians. Importing this
module compiles nothing; each kernel compiles on its first call (or loads numba's on-disk
cache, ``cache=True``).
"""

from __future__ import annotations

import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.core import cgutils
from numba.extending import intrinsic

FIXED, REVOLUTE, BEND = 0, 1, 2  # joint kinds of ``link_poses``' tree


@intrinsic
def _fma(typingctx, a, b, c):
    """a * b + c rounded once (LLVM's ``llvm.fma.f64``): an explicit fused multiply-add, where
    letting LLVM contract ``acc + a * b`` would leave it free to fuse either product of a sum."""
    sig = types.float64(types.float64, types.float64, types.float64)

    def codegen(context, builder, signature, args):
        f64 = ir.DoubleType()
        fn = cgutils.get_or_insert_function(builder.module, ir.FunctionType(f64, [f64, f64, f64]), "llvm.fma.f64")
        return builder.call(fn, args)

    return sig, codegen


@njit(cache=True)
def _matmul(A, B, out, n):
    """out[:n, :n] = A[:n, :n] @ B[:n, :n] as OpenBLAS's dgemm rounds it: each entry the first
    product, then one fused multiply-add per further k, in order."""
    for i in range(n):
        for j in range(n):
            acc = A[i, 0] * B[0, j]
            for k in range(1, n):
                acc = _fma(A[i, k], B[k, j], acc)
            out[i, j] = acc


@njit(cache=True)
def _axis_angle(x, y, z, c, s, R):
    """R (3, 3): the rotation about the unit axis (x, y, z) with cosine c and sine s, as
    ``transforms.axis_angle_matrix`` writes it (every product rounded on its own)."""
    C = 1.0 - c
    R[0, 0] = c + x * x * C
    R[0, 1] = x * y * C - z * s
    R[0, 2] = x * z * C + y * s
    R[1, 0] = y * x * C + z * s
    R[1, 1] = c + y * y * C
    R[1, 2] = y * z * C - x * s
    R[2, 0] = z * x * C - y * s
    R[2, 1] = z * y * C + x * s
    R[2, 2] = c + z * z * C


@njit(cache=True)
def _same_columns(c, s):
    """(J,) whether column j of the cosines ``c`` and sines ``s`` (N, J) holds row 0's values in every row."""
    n, J = c.shape
    same = np.ones(J, np.bool_)
    for j in range(J):
        for r in range(1, n):
            if c[r, j] != c[0, j] or s[r, j] != s[0, j]:
                same[j] = False
                break
    return same


@njit(cache=True)
def link_poses(base, parent, origin, kind, column, rev_axes, rev_c, rev_s, bend_axes, bend_c, bend_s):
    """World poses (1 + T, N, 4, 4) of the root (``base``, (4, 4)) and the child link of each of T tree joints.

    Joint t (in tree order: every joint after its parent link's joint) hangs from link slot
    ``parent[t]`` (0 for the root, t' + 1 for the child of joint t') at the fixed ``origin[t]``
    (4, 4) and is FIXED, REVOLUTE (an arm, waist or head joint turning about
    ``rev_axes[column[t]]`` (3,)) or BEND (a finger linkage joint about ``bend_axes[column[t]]``).
    ``rev_c``, ``rev_s`` (N, Jr) and ``bend_c``, ``bend_s`` (N, Jb) are the cosines and sines of
    the joint angles (rad) per configuration.

    A link whose joint values, and its parent's pose, are the same in every row (the arm
    that does not move in a check of the other's candidates) is computed in row 0 and copied:
    the same operations on the same values would give the same bits.
    """
    T = parent.shape[0]
    n = rev_c.shape[0]
    rev_same, bend_same = _same_columns(rev_c, rev_s), _same_columns(bend_c, bend_s)
    same = np.ones(T + 1, np.bool_)
    for t in range(T):
        k = kind[t]
        own = k == FIXED or (rev_same[column[t]] if k == REVOLUTE else bend_same[column[t]])
        same[t + 1] = same[parent[t]] and own
    out = np.empty((T + 1, n, 4, 4))
    P = np.empty((4, 4))
    R = np.empty((3, 3))
    Rt = np.empty((3, 3))
    for r in range(n):
        out[0, r] = base
        for t in range(T):
            if r > 0 and same[t + 1]:
                out[t + 1, r] = out[t + 1, 0]
                continue
            # P = parent pose @ origin
            _matmul(out[parent[t], r], origin[t], P, 4)
            k = kind[t]
            if k != FIXED:
                m = column[t]
                if k == REVOLUTE:
                    _axis_angle(rev_axes[m, 0], rev_axes[m, 1], rev_axes[m, 2], rev_c[r, m], rev_s[r, m], R)
                else:
                    _axis_angle(bend_axes[m, 0], bend_axes[m, 1], bend_axes[m, 2], bend_c[r, m], bend_s[r, m], R)
                _matmul(P, R, Rt, 3)
                P[:3, :3] = Rt
            out[t + 1, r] = P
    return out


@njit(cache=True)
def _same_pose(A, B):
    """Whether two poses (4, 4) are equal entry for entry (it stops at the first that differs)."""
    for i in range(4):
        for j in range(4):
            if A[i, j] != B[i, j]:
                return False
    return True


@njit(cache=True)
def shape_poses(links, slot, origin, fixed):
    """World poses (N, M + F, 4, 4) of M shapes mounted on links and F fixed ones, configuration by configuration,
    and (M + F,) whether each shape's pose differs between configurations.

    Shape m sits at ``origin[m]`` (4, 4) in link slot ``slot[m]`` of ``links`` (L, N, 4, 4), so its
    pose is ``links[slot[m], r] @ origin[m]``, rounded as numpy's ``@`` rounds it (``_matmul``);
    the F shapes of ``fixed`` (F, 4, 4) have one pose in every configuration. This is
    ``CollisionModel``'s numpy gather, product and concatenation in one pass, writing the
    array the broad phase reads. A shape on a link whose pose is the same in every row is
    computed in row 0 and copied, and marked as not varying for ``candidates``.
    """
    L, M, F, n = links.shape[0], slot.shape[0], fixed.shape[0], links.shape[1]
    same = np.ones(L, np.bool_)
    for k in range(L):
        for r in range(1, n):
            if not _same_pose(links[k, r], links[k, 0]):
                same[k] = False
                break
    out = np.empty((n, M + F, 4, 4))
    vary = np.zeros(M + F, np.bool_)
    for m in range(M):
        vary[m] = not same[slot[m]]
    for r in range(n):
        for m in range(M):
            if r > 0 and not vary[m]:
                out[r, m] = out[0, m]
            else:
                _matmul(links[slot[m], r], origin[m], out[r, m], 4)
        for f in range(F):
            out[r, M + f] = fixed[f]
    return out, vary


@njit(cache=True)
def _grow(buf, size):
    """``buf`` (M, 3) with room for at least ``size`` rows (doubled when full), its first rows kept."""
    if size <= buf.shape[0]:
        return buf
    out = np.empty((2 * size, 3), dtype=np.int64)
    out[:buf.shape[0]] = buf
    return out


@njit(cache=True)
def _obb_overlap(P, x, y, ha, hb, R, absR, t):
    """Whether the boxes of shapes x and y (poses P[x], P[y] (4, 4), half extents ha, hb (3,), m) overlap.

    ``collision.obb_overlap`` for one pair, its expressions in its order: R[i, j] = A_i . B_j
    and the centre offset t in A's frame, then the 15 separating axes. R, absR (3, 3) and
    t (3,) are the caller's scratch space (an allocation per test cost more than the test).
    """
    d0, d1, d2 = P[y, 0, 3] - P[x, 0, 3], P[y, 1, 3] - P[x, 1, 3], P[y, 2, 3] - P[x, 2, 3]
    for i in range(3):
        for j in range(3):
            R[i, j] = P[x, 0, i] * P[y, 0, j] + P[x, 1, i] * P[y, 1, j] + P[x, 2, i] * P[y, 2, j]
            # the epsilon keeps near-parallel edge axes from false separations
            absR[i, j] = abs(R[i, j]) + 1e-12
        t[i] = P[x, 0, i] * d0 + P[x, 1, i] * d1 + P[x, 2, i] * d2
    for i in range(3):  # A's face normals
        if abs(t[i]) > ha[i] + (absR[i, 0] * hb[0] + absR[i, 1] * hb[1] + absR[i, 2] * hb[2]):
            return False
    for j in range(3):  # B's
        if abs(R[0, j] * t[0] + R[1, j] * t[1] + R[2, j] * t[2]) > (
                absR[0, j] * ha[0] + absR[1, j] * ha[1] + absR[2, j] * ha[2]) + hb[j]:
            return False
    for i in range(3):  # edge-edge axes A_i x B_j
        i1, i2 = (i + 1) % 3, (i + 2) % 3
        for j in range(3):
            j1, j2 = (j + 1) % 3, (j + 2) % 3
            lhs = abs(t[i2] * R[i1, j] - t[i1] * R[i2, j])
            rhs = ha[i1] * absR[i2, j] + ha[i2] * absR[i1, j] + hb[j1] * absR[i, j2] + hb[j2] * absR[i, j1]
            if lhs > rhs:
                return False
    return True


@njit(cache=True)
def candidates(P, half, box, starts, ga, gb, offsets, ia, ib, first_only, vary):
    """The (configuration, shape a, shape b) triples (M, 3) whose boxes overlap: ``CollisionModel._test``'s
    broad phase and exact box test, configuration by configuration.

    P (N, S, 4, 4) holds every shape's world pose, ``half`` (S, 3) its box's half extents (m),
    ``box`` (S,) whether the box is the shape itself (else FCL has the last word on the pair).
    Shapes form groups starting at ``starts`` (G,); group pair k (groups ``ga[k]``, ``gb[k]``)
    holds the shape pairs ``ia``, ``ib`` [``offsets[k]``:``offsets[k + 1]``]. A pair is a
    candidate when its groups' world-axis boxes overlap, then (for groups of several pairs)
    its shapes' ones, then its oriented boxes. With ``first_only`` a configuration stops at
    its first box-box candidate: it collides whatever follows. Comparisons are the numpy
    path's, on the same floating-point values, so the triples are those it finds (the order
    aside, and with ``first_only`` a subset that gives the same verdicts).

    ``vary`` (S,) says which shapes' poses may differ between configurations (False: row 0's
    pose in every row, as ``shape_poses`` reports). Their boxes are worked out once, and a
    group pair of two unvarying groups gives in every row what it gives in row 0: when row 0
    went through every pair and found no candidate among those, later rows skip them.
    """
    n, S = P.shape[0], P.shape[1]
    G = starts.shape[0]
    lo, hi = np.empty((S, 3)), np.empty((S, 3))
    glo, ghi = np.empty((G, 3)), np.empty((G, 3))
    gvary = np.zeros(G, np.bool_)
    for g in range(G):
        end = starts[g + 1] if g + 1 < G else S
        for s in range(starts[g], end):
            gvary[g] = gvary[g] or vary[s]
    out = np.empty((1024, 3), dtype=np.int64)
    R, absR, t = np.empty((3, 3)), np.empty((3, 3)), np.empty(3)
    m = 0
    skip = False  # later rows may leave out the pairs of unvarying groups
    for r in range(n):
        Pr = P[r]
        for s in range(S):
            if r > 0 and not vary[s]:
                continue  # lo, hi keep row 0's box
            for i in range(3):
                e = abs(Pr[s, i, 0]) * half[s, 0] + abs(Pr[s, i, 1]) * half[s, 1] + abs(Pr[s, i, 2]) * half[s, 2]
                lo[s, i] = Pr[s, i, 3] - e
                hi[s, i] = Pr[s, i, 3] + e
        for g in range(G):
            if r > 0 and not gvary[g]:
                continue
            end = starts[g + 1] if g + 1 < G else S
            for i in range(3):
                a, b = lo[starts[g], i], hi[starts[g], i]
                for s in range(starts[g] + 1, end):
                    a = min(a, lo[s, i])
                    b = max(b, hi[s, i])
                glo[g, i], ghi[g, i] = a, b
        done = False
        still_found = False  # a candidate between two unvarying groups
        for k in range(ga.shape[0]):
            x, y = ga[k], gb[k]
            if skip and not gvary[x] and not gvary[y]:
                continue
            if not (glo[x, 0] <= ghi[y, 0] and glo[y, 0] <= ghi[x, 0] and glo[x, 1] <= ghi[y, 1]
                    and glo[y, 1] <= ghi[x, 1] and glo[x, 2] <= ghi[y, 2] and glo[y, 2] <= ghi[x, 2]):
                continue
            single = offsets[k + 1] - offsets[k] == 1  # a pair of single shapes: its groups' test settles it
            for p in range(offsets[k], offsets[k + 1]):
                u, v = ia[p], ib[p]
                if not single and not (lo[u, 0] <= hi[v, 0] and lo[v, 0] <= hi[u, 0] and lo[u, 1] <= hi[v, 1]
                                       and lo[v, 1] <= hi[u, 1] and lo[u, 2] <= hi[v, 2] and lo[v, 2] <= hi[u, 2]):
                    continue
                if not _obb_overlap(Pr, u, v, half[u], half[v], R, absR, t):
                    continue
                out = _grow(out, m + 1)
                out[m, 0], out[m, 1], out[m, 2] = r, u, v
                m += 1
                still_found = still_found or (not gvary[x] and not gvary[y])
                if first_only and box[u] and box[v]:
                    done = True
                    break
            if done:
                break
        if r == 0:
            skip = not done and not still_found
    return out[:m].copy()


@njit(cache=True)
def hand_pairs(Pi, Pj, half_i, half_j, grown_i, grown_j, radius_i, radius_j, near_i, near_j, margin):
    """``handover.hand_hand_matrix``'s box tests, grasp pair by grasp pair: (R, G) grown and exact overlaps.

    Pi (R, K, 4, 4) and Pj (G, K, 4, 4) are the two hands' box poses (object frame, m) at their
    grasps; ``half_*`` (K, 3) the boxes' half extents, ``grown_*`` the same grown by ``margin``,
    ``radius_*`` (K,) the grown boxes' bounding radii. Only the grasp pairs ``near_i``, ``near_j``
    (whose whole hands' spheres meet) are tested; a box pair whose spheres are apart is skipped,
    and a grasp pair stops at its first exact overlap (it is then both grown and exact), as the
    numpy path's sets do. Its box test is ``_obb_overlap``: the numpy path's comparisons.
    """
    R, G, K = Pi.shape[0], Pj.shape[0], Pi.shape[1]
    grown = np.zeros((R, G), np.bool_)
    exact = np.zeros((R, G), np.bool_)
    pair = np.empty((2, 4, 4))
    R, absR, t = np.empty((3, 3)), np.empty((3, 3)), np.empty(3)
    for m in range(near_i.shape[0]):
        i, j = near_i[m], near_j[m]
        for a in range(K):
            for b in range(K):
                if exact[i, j]:
                    break
                dx = Pi[i, a, 0, 3] - Pj[j, b, 0, 3]
                dy = Pi[i, a, 1, 3] - Pj[j, b, 1, 3]
                dz = Pi[i, a, 2, 3] - Pj[j, b, 2, 3]
                if np.sqrt(dx * dx + dy * dy + dz * dz) > radius_i[a] + radius_j[b]:
                    continue
                pair[0], pair[1] = Pi[i, a], Pj[j, b]
                if not _obb_overlap(pair, 0, 1, grown_i[a], grown_j[b], R, absR, t):
                    continue
                grown[i, j] = True
                if margin == 0.0 or _obb_overlap(pair, 0, 1, half_i[a], half_j[b], R, absR, t):
                    exact[i, j] = True
    return grown, exact
