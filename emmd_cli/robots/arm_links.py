"""The Panda's kinematic skeleton: the polyline through its joint axes, flange and camera, for keeping arms
that share a workspace apart.

Points (base frame, metres), by the modified DH chain of :mod:`emmd_cli.kernels.kinematics`
(T_i = T_{i-1} RotX(alpha_i) TransX(a_i) RotZ(q_i) TransZ(d_i)): the base origin, then for each joint the
point after its offset a_i (when a_i is not 0; joint i's axis passes through it) and the frame origin after
d_i (when d_i is not 0), then the flange and the camera. Segments between consecutive points follow the
links; an arm is kept ``separation`` away from another arm's segments (a link's radius each side is the
caller's margin: the Panda's links are up to about 0.09 m in radius). The Jacobian of a point x distal to
joint j is axis_j x (x - o_j) (o_j a point of the axis). ``REACH_AFTER[j]``: the length of the skeleton
beyond joint j's axis point, so no point moves faster than sum_j |dq_j| REACH_AFTER[j] (a bound the verdict
uses along a step).
"""

from __future__ import annotations

import numpy as np

from emmd_cli.kernels.kinematics import DH, FLANGE_D


def _owners() -> list[int]:
    """How many joints each skeleton point is distal to, in :func:`skeleton`'s order: the base, then per joint
    the points after a non-zero a_i (distal to i joints) and after a non-zero d_i (i + 1), flange, camera."""
    owners = [0]
    for i, (a, d, _) in enumerate(DH):
        owners += ([i] if a else []) + ([i + 1] if d else [])
    return owners + [7, 7]


OWNERS = _owners()
DISTAL = np.array([[j < owner for j in range(7)] for owner in OWNERS], dtype=float)  # (K, 7): x_k moves with q_j


ROT_X = [np.array([[1.0, 0.0, 0.0], [0.0, np.cos(al), -np.sin(al)], [0.0, np.sin(al), np.cos(al)]]) for _, _, al in DH]


def skeleton(Q: np.ndarray, tool: np.ndarray, with_jacobian: bool = True, base: np.ndarray | None = None):
    """Skeleton points (T, K, 3) of joint angles Q (T, 7) with the camera frame ``tool`` (4 x 4, flange frame),
    and their Jacobians (T, K, 3, 7) (None without ``with_jacobian``); metres, in the base frame, or in the
    world of an arm whose base pose is ``base`` (4 x 4)."""
    Q = np.atleast_2d(np.asarray(Q, dtype=float))
    T = len(Q)
    R = np.broadcast_to(np.eye(3), (T, 3, 3)).copy()
    p = np.zeros((T, 3))
    points = [p.copy()]
    axes, anchors = [], []
    for i, (a, d, _) in enumerate(DH):
        R = R @ ROT_X[i]
        if a:
            p = p + a * R[:, :, 0]
            points.append(p.copy())
        c, s = np.cos(Q[:, i]), np.sin(Q[:, i])
        Rz = np.zeros((T, 3, 3))
        Rz[:, 0, 0], Rz[:, 0, 1], Rz[:, 1, 0], Rz[:, 1, 1], Rz[:, 2, 2] = c, -s, s, c, 1.0
        R = R @ Rz
        axes.append(R[:, :, 2].copy())
        anchors.append(p.copy())
        if d:
            p = p + d * R[:, :, 2]
            points.append(p.copy())
    p = p + FLANGE_D * R[:, :, 2]
    points.append(p.copy())
    points.append(p + np.einsum("tij,j->ti", R, tool[:3, 3]))
    X = np.stack(points, axis=1)
    J = None
    if with_jacobian:
        A, O = np.stack(axes, axis=1), np.stack(anchors, axis=1)  # (T, 7, 3)
        C = np.cross(A[:, None], X[:, :, None] - O[:, None])         # (T, K, 7, 3): axis_j x (x_k - o_j)
        J = np.swapaxes(C * DISTAL[None, :, :, None], 2, 3)
    if base is not None:
        X = X @ base[:3, :3].T + base[:3, 3]
        J = None if J is None else np.einsum("ij,tkjq->tkiq", base[:3, :3], J)
    return X, J


def reach_after(tool: np.ndarray) -> np.ndarray:
    """(7,) metres: the skeleton's length beyond each joint's axis point (any configuration: the links are
    rigid), so a joint step dq moves no skeleton point farther than sum_j |dq_j| reach_after[j]."""
    X, _ = skeleton(np.zeros((1, 7)), tool, with_jacobian=False)
    lengths = np.linalg.norm(np.diff(X[0], axis=0), axis=1)
    out = np.zeros(7)
    for j in range(7):  # joint j's axis passes through the point before the first one distal to it
        first = next(k for k, owner in enumerate(OWNERS) if owner > j)
        out[j] = lengths[first - 1:].sum()
    return out


def segment_distances(A0, A1, B0, B1):
    """Closest points of segments A0-A1 and B0-B1 (..., 3) (broadcast): the distance (...,), the parameters s,
    u in [0, 1] on each and the difference D = A(s) - B(u) (..., 3) (Ericson, Real-Time Collision Detection
    5.1.9; parallel segments take s = 0)."""
    d1, d2, r = A1 - A0, B1 - B0, A0 - B0
    a = np.sum(d1 * d1, axis=-1)
    e = np.sum(d2 * d2, axis=-1)
    f = np.sum(d2 * r, axis=-1)
    c = np.sum(d1 * r, axis=-1)
    b = np.sum(d1 * d2, axis=-1)
    denom = a * e - b * b
    tiny = 1e-300
    s = np.where(denom > 1e-12 * np.maximum(a * e, tiny), np.clip((b * f - c * e) / np.maximum(denom, tiny), 0, 1), 0.0)
    s = np.where(a > tiny, s, 0.0)
    u = np.where(e > tiny, (b * s + f) / np.maximum(e, tiny), 0.0)
    # u outside [0, 1]: clamp it and recompute s for the clamped u
    low, high = u < 0.0, u > 1.0
    u = np.clip(u, 0.0, 1.0)
    s = np.where(low & (a > tiny), np.clip(-c / np.maximum(a, tiny), 0, 1), s)
    s = np.where(high & (a > tiny), np.clip((b - c) / np.maximum(a, tiny), 0, 1), s)
    D = (A0 + s[..., None] * d1) - (B0 + u[..., None] * d2)
    return np.linalg.norm(D, axis=-1), s, u, D


def closest_links(X: np.ndarray, Y: np.ndarray):
    """For two arms' skeletons X, Y (T, K, 3) at the same times: the least distance between any segment of
    one and any of the other (T,), which segments (i, j) (T,) each, their parameters s, u (T,) and the
    difference D (T, 3) between the closest points."""
    A0, A1 = X[:, :-1, None], X[:, 1:, None]
    B0, B1 = Y[:, None, :-1], Y[:, None, 1:]
    dist, s, u, D = segment_distances(A0, A1, B0, B1)
    T, n, m = dist.shape
    flat = dist.reshape(T, -1).argmin(axis=1)
    i, j = np.divmod(flat, m)
    rows = np.arange(T)
    return dist[rows, i, j], i, j, s[rows, i, j], u[rows, i, j], D[rows, i, j]
