"""The tests' reference oracle for rotations and rigid transforms: SO(3) and SE(3) as small immutable
groups (exp, log, inverse, multiply), after jaxlie, with quaternions ``wxyz``. SE(3) tangent vectors are
(rho, phi), translation part first. Built on the package's batched functions (:mod:`emmd_cli.geometry.lie`)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from emmd_cli.geometry.lie import _jacobian_terms, matrix_from_quat, quat_from_matrix, quat_from_rotvec, rotvec_from_quat


def se3_V(phi: np.ndarray) -> np.ndarray:
    """The SO(3) left Jacobian V(phi), which maps rho to the SE(3) translation."""
    K, a, b = _jacobian_terms(phi)
    return np.eye(3) + a * K + b * (K @ K)


@dataclass(frozen=True)
class SO3:
    """A rotation, stored as a unit quaternion ``wxyz``."""

    wxyz: tuple[float, float, float, float]

    @staticmethod
    def identity() -> "SO3":
        return SO3((1.0, 0.0, 0.0, 0.0))

    @staticmethod
    def exp(phi) -> "SO3":
        return SO3(tuple(quat_from_rotvec(phi).tolist()))

    @staticmethod
    def from_matrix(R) -> "SO3":
        return SO3(tuple(quat_from_matrix(R).tolist()))

    def log(self) -> np.ndarray:
        return rotvec_from_quat(np.array(self.wxyz))

    def as_matrix(self) -> np.ndarray:
        return matrix_from_quat(np.array(self.wxyz))

    def inverse(self) -> "SO3":
        w, x, y, z = self.wxyz
        return SO3((w, -x, -y, -z))

    def multiply(self, other: "SO3") -> "SO3":
        w1, x1, y1, z1 = self.wxyz
        w2, x2, y2, z2 = other.wxyz
        return SO3((w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2, w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                    w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2, w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2))

    def apply(self, v) -> np.ndarray:
        return self.as_matrix() @ np.asarray(v, dtype=float)


@dataclass(frozen=True)
class SE3:
    """A rigid transform x -> R x + t (rotation ``SO3``, translation t)."""

    rotation: SO3
    translation: tuple[float, float, float]

    @staticmethod
    def identity() -> "SE3":
        return SE3(SO3.identity(), (0.0, 0.0, 0.0))

    @staticmethod
    def exp(xi) -> "SE3":
        """Tangent (rho, phi) -> transform; t = V(phi) rho."""
        xi = np.asarray(xi, dtype=float)
        rho, phi = xi[:3], xi[3:]
        return SE3(SO3.exp(phi), tuple((se3_V(phi) @ rho).tolist()))

    def log(self) -> np.ndarray:
        phi = self.rotation.log()
        rho = np.linalg.solve(se3_V(phi), np.array(self.translation))
        return np.concatenate([rho, phi])

    def inverse(self) -> "SE3":
        Rinv = self.rotation.inverse()
        return SE3(Rinv, tuple((-Rinv.apply(self.translation)).tolist()))

    def multiply(self, other: "SE3") -> "SE3":
        return SE3(self.rotation.multiply(other.rotation),
                   tuple((self.rotation.apply(other.translation) + np.array(self.translation)).tolist()))

    def apply(self, v) -> np.ndarray:
        return self.rotation.apply(v) + np.array(self.translation)

    def as_matrix(self) -> np.ndarray:
        M = np.eye(4)
        M[:3, :3] = self.rotation.as_matrix()
        M[:3, 3] = self.translation
        return M
