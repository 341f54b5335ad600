"""Rotations: batched SO(3) array functions (exp, log, quaternions, Jacobians) and camera frames.

Conventions: angles in radians; rotation vectors phi (axis * angle); quaternions are
``wxyz`` = (qw, qx, qy, qz), unit, with qw >= 0 when produced here. SE(3) tangent
vectors are (rho, phi): translation part first. Batched functions take (..., 3)
arrays. Formulas switch to Taylor series below 1e-4 rad and go through unit
quaternions, so exp/log stay accurate near 0 and near pi.

The plain group classes that the tests check the group axioms and the Numba SE(3) kernel
(:mod:`emmd_cli.kernels.se3`) against are the tests' reference oracle (``tests/lie_reference.py``).
"""

from __future__ import annotations

import numpy as np

_SMALL = 1e-4


def hat(v: np.ndarray) -> np.ndarray:
    """(..., 3) -> (..., 3, 3) skew matrices, hat(a) @ b = a x b."""
    v = np.asarray(v, dtype=float)
    out = np.zeros(v.shape[:-1] + (3, 3))
    out[..., 0, 1], out[..., 0, 2] = -v[..., 2], v[..., 1]
    out[..., 1, 0], out[..., 1, 2] = v[..., 2], -v[..., 0]
    out[..., 2, 0], out[..., 2, 1] = -v[..., 1], v[..., 0]
    return out


def quat_from_rotvec(phi: np.ndarray) -> np.ndarray:
    """Rotation vectors (..., 3) -> unit quaternions wxyz (..., 4)."""
    phi = np.asarray(phi, dtype=float)
    th = np.linalg.norm(phi, axis=-1, keepdims=True)
    small = th < _SMALL
    safe = np.where(small, 1.0, th)
    s = np.where(small, 0.5 - th**2 / 48.0, np.sin(0.5 * safe) / safe)  # sin(th/2)/th
    return np.concatenate([np.cos(0.5 * th), s * phi], axis=-1)


def rotvec_from_quat(q: np.ndarray) -> np.ndarray:
    """Unit quaternions wxyz (..., 4) -> rotation vectors (..., 3) with angle in [0, pi]."""
    q = np.asarray(q, dtype=float)
    q = np.where(q[..., :1] < 0, -q, q)
    w, v = q[..., :1], q[..., 1:]
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    small = n < _SMALL
    # angle = 2 atan2(n, w); phi = angle * v / n, with the series 2/w (1 - n^2/(3 w^2)) for small n
    ws = np.where(small, w, 1.0)  # small n means w near 1: the series is safe there
    ratio = np.where(small, 2.0 / ws * (1.0 - n**2 / (3.0 * ws**2)), 2.0 * np.arctan2(n, w) / np.where(small, 1.0, n))
    return ratio * v


def matrix_from_quat(q: np.ndarray) -> np.ndarray:
    """wxyz (..., 4) -> rotation matrices (..., 3, 3)."""
    q = np.asarray(q, dtype=float)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    R = np.empty(q.shape[:-1] + (3, 3))
    R[..., 0, 0] = 1 - 2 * (y * y + z * z)
    R[..., 0, 1] = 2 * (x * y - w * z)
    R[..., 0, 2] = 2 * (x * z + w * y)
    R[..., 1, 0] = 2 * (x * y + w * z)
    R[..., 1, 1] = 1 - 2 * (x * x + z * z)
    R[..., 1, 2] = 2 * (y * z - w * x)
    R[..., 2, 0] = 2 * (x * z - w * y)
    R[..., 2, 1] = 2 * (y * z + w * x)
    R[..., 2, 2] = 1 - 2 * (x * x + y * y)
    return R


def quat_from_matrix(R: np.ndarray) -> np.ndarray:
    """Rotation matrices (..., 3, 3) -> unit quaternions wxyz with qw >= 0 (Shepperd's method)."""
    R = np.asarray(R, dtype=float)
    m00, m11, m22 = R[..., 0, 0], R[..., 1, 1], R[..., 2, 2]
    tr = m00 + m11 + m22
    cands = np.stack([
        np.stack([1 + tr, R[..., 2, 1] - R[..., 1, 2], R[..., 0, 2] - R[..., 2, 0], R[..., 1, 0] - R[..., 0, 1]], -1),
        np.stack([R[..., 2, 1] - R[..., 1, 2], 1 + m00 - m11 - m22, R[..., 0, 1] + R[..., 1, 0], R[..., 0, 2] + R[..., 2, 0]], -1),
        np.stack([R[..., 0, 2] - R[..., 2, 0], R[..., 0, 1] + R[..., 1, 0], 1 - m00 + m11 - m22, R[..., 1, 2] + R[..., 2, 1]], -1),
        np.stack([R[..., 1, 0] - R[..., 0, 1], R[..., 0, 2] + R[..., 2, 0], R[..., 1, 2] + R[..., 2, 1], 1 - m00 - m11 + m22], -1),
    ], axis=-2)
    pick = np.argmax(np.stack([tr, m00, m11, m22], -1), axis=-1)
    q = np.take_along_axis(cands, pick[..., None, None], axis=-2)[..., 0, :]
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    return np.where(q[..., :1] < 0, -q, q)


def so3_exp(phi: np.ndarray) -> np.ndarray:
    """Rotation vectors (..., 3) -> matrices (..., 3, 3)."""
    return matrix_from_quat(quat_from_rotvec(phi))


def so3_log(R: np.ndarray) -> np.ndarray:
    """Matrices (..., 3, 3) -> rotation vectors (..., 3), angle in [0, pi]."""
    return rotvec_from_quat(quat_from_matrix(R))


def _jacobian_terms(phi: np.ndarray):
    """hat(phi) and the coefficients a = (1 - cos th) / th^2, b = (th - sin th) / th^3 (series when small)."""
    phi = np.asarray(phi, dtype=float)
    th = np.linalg.norm(phi, axis=-1)[..., None, None]
    small = th < _SMALL
    safe = np.where(small, 1.0, th)
    a = np.where(small, 0.5 - th**2 / 24.0, (1 - np.cos(safe)) / safe**2)
    b = np.where(small, 1.0 / 6.0 - th**2 / 120.0, (safe - np.sin(safe)) / safe**3)
    return hat(phi), a, b


def right_jacobian(phi: np.ndarray) -> np.ndarray:
    """J_r(phi) (..., 3, 3): Exp(phi + d) ~= Exp(phi) Exp(J_r(phi) d) for small d."""
    K, a, b = _jacobian_terms(phi)
    return np.eye(3) - a * K + b * (K @ K)


def camera_rotation_looking(direction: np.ndarray) -> np.ndarray:
    """Rotations (..., 3, 3) whose body z axis is the unit ``direction`` (..., 3); roll chosen smoothly.

    The body x axis is the projection of world x (or world y when the direction is
    close to world x) onto the plane orthogonal to z.
    """
    z = np.asarray(direction, dtype=float)
    z = z / np.linalg.norm(z, axis=-1, keepdims=True)
    ref = np.where(np.abs(z[..., :1]) < 0.9, np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0]))
    x = ref - np.sum(ref * z, axis=-1, keepdims=True) * z
    x /= np.linalg.norm(x, axis=-1, keepdims=True)
    y = np.cross(z, x)
    return np.stack([x, y, z], axis=-1)


def frames_along(views: np.ndarray) -> np.ndarray:
    """Rotations (T, 3, 3) whose body z axes are the unit ``views`` (T, 3), each turned from the one before
    by the smallest rotation taking its z axis to the next view (no roll added): the angle between
    consecutive rotations is exactly the angle between consecutive views. The first is
    :func:`camera_rotation_looking` of the first view."""
    z = np.asarray(views, dtype=float)
    z = z / np.linalg.norm(z, axis=1, keepdims=True)
    R = np.empty((len(z), 3, 3))
    R[0] = camera_rotation_looking(z[0])
    for t in range(1, len(z)):
        axis = np.cross(z[t - 1], z[t])
        angle = np.arctan2(np.linalg.norm(axis), float(np.dot(z[t - 1], z[t])))
        norm = np.linalg.norm(axis)
        if norm < 1e-15:  # the same view (or its opposite, which a turn bound forbids anyway): no turn
            R[t] = R[t - 1]
            continue
        R[t] = so3_exp(axis / norm * angle) @ R[t - 1]
    return R
