"""Forward kinematics and geometric Jacobian of the Franka Emika Panda (modified DH, Craig's convention).

Joint i's frame: T_i = T_{i-1} RotX(alpha_i) TransX(a_i) RotZ(q_i) TransZ(d_i), with (a, d, alpha)
per joint from Franka's table; the flange adds TransZ(0.107). Lengths in metres, angles in
radians, base frame of the robot. A tool (camera) frame is fixed to the flange by ``tool``
(4 x 4). Numba, one pose per loop iteration (parallel over poses from ``PARALLEL_POSES`` on).
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

DH = np.array([  # a, d, alpha
    [0.0, 0.333, 0.0],
    [0.0, 0.0, -np.pi / 2],
    [0.0, 0.316, np.pi / 2],
    [0.0825, 0.0, np.pi / 2],
    [-0.0825, 0.384, -np.pi / 2],
    [0.0, 0.0, np.pi / 2],
    [0.088, 0.0, np.pi / 2],
])
FLANGE_D = 0.107


@njit(cache=True, fastmath=False, nogil=True)
def _chain(q, dh, flange_d, tool, axes, origins, E):
    """Tool pose into E (3 x 4: rotation | position); fills the joint axes and origins (7, 3) in the base frame.

    Scalars only, no temporary matrices: with frame (R, p), one joint's RotX(al) TransX(a) RotZ(q) TransZ(d)
    gives R' = R [c0 c1 c2] and p' = p + R (a, -d sa, d ca), with c0 = (ct, st ca, st sa),
    c1 = (-st, ct ca, ct sa), c2 = (0, -sa, ca).
    """
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0
    p0, p1, p2 = 0.0, 0.0, 0.0
    for i in range(7):
        a, d, al = dh[i, 0], dh[i, 1], dh[i, 2]
        ca, sa = np.cos(al), np.sin(al)
        ct, st = np.cos(q[i]), np.sin(q[i])
        p0 += r00 * a - r01 * d * sa + r02 * d * ca
        p1 += r10 * a - r11 * d * sa + r12 * d * ca
        p2 += r20 * a - r21 * d * sa + r22 * d * ca
        b0, b1, b2 = st * ca, ct * ca, -sa  # rows of the RotX(al) RotZ(q) block: (ct, -st, 0), (b0, b1, b2), ...
        e0, e1, e2 = st * sa, ct * sa, ca
        r00, r01, r02 = r00 * ct + r01 * b0 + r02 * e0, -r00 * st + r01 * b1 + r02 * e1, r01 * b2 + r02 * e2
        r10, r11, r12 = r10 * ct + r11 * b0 + r12 * e0, -r10 * st + r11 * b1 + r12 * e1, r11 * b2 + r12 * e2
        r20, r21, r22 = r20 * ct + r21 * b0 + r22 * e0, -r20 * st + r21 * b1 + r22 * e1, r21 * b2 + r22 * e2
        axes[i, 0], axes[i, 1], axes[i, 2] = r02, r12, r22
        origins[i, 0], origins[i, 1], origins[i, 2] = p0, p1, p2
    p0, p1, p2 = p0 + r02 * flange_d, p1 + r12 * flange_d, p2 + r22 * flange_d  # the flange: TransZ(flange_d)
    for k in range(3):  # E = [R p] @ tool
        rk0, rk1, rk2 = (r00, r01, r02) if k == 0 else ((r10, r11, r12) if k == 1 else (r20, r21, r22))
        pk = p0 if k == 0 else (p1 if k == 1 else p2)
        for j in range(4):
            E[k, j] = rk0 * tool[0, j] + rk1 * tool[1, j] + rk2 * tool[2, j]
        E[k, 3] += pk


@njit(cache=True, fastmath=False, nogil=True)
def _pose_jacobian(q, dh, flange_d, tool, P, R, J, t):
    """Row t of :func:`fk_jacobian`'s outputs for the joint angles q."""
    axes = np.empty((7, 3))
    origins = np.empty((7, 3))
    E = np.empty((3, 4))
    _chain(q, dh, flange_d, tool, axes, origins, E)
    for k in range(3):
        P[t, k] = E[k, 3]
        for j in range(3):
            R[t, k, j] = E[k, j]
    for i in range(7):
        zx, zy, zz = axes[i, 0], axes[i, 1], axes[i, 2]
        rx, ry, rz = P[t, 0] - origins[i, 0], P[t, 1] - origins[i, 1], P[t, 2] - origins[i, 2]
        J[t, 0, i] = zy * rz - zz * ry
        J[t, 1, i] = zz * rx - zx * rz
        J[t, 2, i] = zx * ry - zy * rx
        J[t, 3, i] = zx
        J[t, 4, i] = zy
        J[t, 5, i] = zz


@njit(cache=True, parallel=True, nogil=True)
def fk_jacobian(Q, dh, flange_d, tool):
    """Tool positions (T, 3), rotations (T, 3, 3) and geometric Jacobians (T, 6, 7) = [J_v; J_w]."""
    n = Q.shape[0]
    P, R, J = np.empty((n, 3)), np.empty((n, 3, 3)), np.empty((n, 6, 7))
    for t in prange(n):
        _pose_jacobian(Q[t], dh, flange_d, tool, P, R, J, t)
    return P, R, J


@njit(cache=True, nogil=True)
def fk_jacobian_serial(Q, dh, flange_d, tool):
    """:func:`fk_jacobian` on one thread (a few poses: starting the threads would cost more)."""
    n = Q.shape[0]
    P, R, J = np.empty((n, 3)), np.empty((n, 3, 3)), np.empty((n, 6, 7))
    for t in range(n):
        _pose_jacobian(Q[t], dh, flange_d, tool, P, R, J, t)
    return P, R, J


PARALLEL_POSES = 256  # from this many poses on, forward() runs on every thread


def forward(Q: np.ndarray, tool: np.ndarray | None = None):
    """Tool poses and Jacobians for joint angles Q (T, 7); ``tool`` 4 x 4 (identity: the flange)."""
    Q = np.ascontiguousarray(np.atleast_2d(Q), dtype=np.float64)
    fk = fk_jacobian if len(Q) >= PARALLEL_POSES else fk_jacobian_serial
    return fk(Q, DH, FLANGE_D, np.eye(4) if tool is None else np.ascontiguousarray(tool, dtype=np.float64))
