"""Forward kinematics and geometric Jacobian of the Franka Emika Panda (modified DH, Craig's convention).

Joint i's frame: T_i = T_{i-1} RotX(alpha_i) TransX(a_i) RotZ(q_i) TransZ(d_i), with (a, d, alpha)
per joint from Franka's table; the flange adds TransZ(0.107). Lengths in metres, angles in
radians, base frame of the robot. A tool (camera) frame is fixed to the flange by ``tool``
(4 x 4). Numba, one pose per loop iteration (parallel over poses).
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
def _chain(q, dh, flange_d, tool, axes, origins):
    """Tool pose (4 x 4); fills the joint axes and origins (7, 3) in the base frame."""
    T = np.eye(4)
    for i in range(7):
        a, d, al = dh[i, 0], dh[i, 1], dh[i, 2]
        ca, sa = np.cos(al), np.sin(al)
        ct, st = np.cos(q[i]), np.sin(q[i])
        # RotX(al) TransX(a) RotZ(q) TransZ(d)
        A = np.array([[ct, -st, 0.0, a],
                      [st * ca, ct * ca, -sa, -d * sa],
                      [st * sa, ct * sa, ca, d * ca],
                      [0.0, 0.0, 0.0, 1.0]])
        T = T @ A
        for k in range(3):
            axes[i, k] = T[k, 2]
            origins[i, k] = T[k, 3]
    F = np.eye(4)
    F[2, 3] = flange_d
    return T @ F @ tool


@njit(cache=True, parallel=True, nogil=True)
def fk_jacobian(Q, dh, flange_d, tool):
    """Tool positions (T, 3), rotations (T, 3, 3) and geometric Jacobians (T, 6, 7) = [J_v; J_w]."""
    n = Q.shape[0]
    P = np.empty((n, 3))
    R = np.empty((n, 3, 3))
    J = np.empty((n, 6, 7))
    for t in prange(n):
        axes = np.empty((7, 3))
        origins = np.empty((7, 3))
        E = _chain(Q[t], dh, flange_d, tool, axes, origins)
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
    return P, R, J


def forward(Q: np.ndarray, tool: np.ndarray | None = None):
    """Tool poses and Jacobians for joint angles Q (T, 7); ``tool`` 4 x 4 (identity: the flange)."""
    Q = np.ascontiguousarray(np.atleast_2d(Q), dtype=np.float64)
    return fk_jacobian(Q, DH, FLANGE_D, np.eye(4) if tool is None else np.ascontiguousarray(tool, dtype=np.float64))
