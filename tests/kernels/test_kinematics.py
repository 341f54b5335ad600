"""Panda forward kinematics against published reference flange poses; Jacobian against finite differences."""

import numpy as np
import pytest

from emmd_cli.kernels.kinematics import forward

REFERENCES = [
    (np.zeros(7), (0.088, 0.0, 0.926), np.diag([1.0, -1.0, -1.0])),
    (np.array([0, -0.3, 0, -2.2, 0, 2.0, np.pi / 4]), (0.473724, 0.0, 0.515513), None),
    (np.array([0.1, -0.5, 0.2, -1.8, 0.3, 1.5, -0.4]), (0.344371, 0.173015, 0.741326),
     np.array([[0.726858, 0.676841, 0.116467], [0.639379, -0.728795, 0.245056], [0.250744, -0.103654, -0.962488]])),
]


@pytest.mark.parametrize("q,pos,rot", REFERENCES)
def test_reference_flange_poses(q, pos, rot):
    P, R, _ = forward(q)
    assert np.allclose(P[0], pos, atol=2e-6)
    if rot is not None:
        assert np.allclose(R[0], rot, atol=2e-6)
    assert np.allclose(R[0] @ R[0].T, np.eye(3), atol=1e-12)


def test_jacobian_finite_differences(rng):
    tool = np.eye(4)
    tool[:3, 3] = [0.01, -0.02, 0.05]
    for _ in range(5):
        q = rng.uniform(-2, 2, size=7)
        P, R, J = forward(q, tool)
        eps = 1e-6
        for i in range(7):
            dq = np.zeros(7)
            dq[i] = eps
            Pp, Rp, _ = forward(q + dq, tool)
            Pm, Rm, _ = forward(q - dq, tool)
            assert np.allclose((Pp[0] - Pm[0]) / (2 * eps), J[0, :3, i], atol=1e-8)
            W = (Rp[0] - Rm[0]) / (2 * eps) @ R[0].T  # skew(omega)
            omega = np.array([W[2, 1], W[0, 2], W[1, 0]])
            assert np.allclose(omega, J[0, 3:, i], atol=1e-8)


def _matrix_chain(q, tool):
    """The product of 4 x 4 link transforms, as Craig writes it (the kernel multiplies scalars)."""
    from emmd_cli.kernels.kinematics import DH, FLANGE_D

    T = np.eye(4)
    for (a, d, al), qi in zip(DH, q):
        ca, sa, ct, st = np.cos(al), np.sin(al), np.cos(qi), np.sin(qi)
        T = T @ np.array([[ct, -st, 0, a], [st * ca, ct * ca, -sa, -d * sa], [st * sa, ct * sa, ca, d * ca],
                          [0, 0, 0, 1]])
    F = np.eye(4)
    F[2, 3] = FLANGE_D
    return T @ F @ tool


def test_serial_and_parallel_kernels_agree_with_the_matrix_chain(rng):
    from emmd_cli.kernels import kinematics as k

    tool = np.eye(4)
    tool[:3, :3] = np.linalg.qr(rng.normal(size=(3, 3)))[0]
    tool[:3, 3] = [0.01, -0.02, 0.05]
    Q = rng.uniform(-2.5, 2.5, size=(k.PARALLEL_POSES + 3, 7))
    P, R, J = k.forward(Q, tool)                                          # parallel (enough poses)
    Ps, Rs, Js = k.fk_jacobian_serial(Q, k.DH, k.FLANGE_D, tool)
    np.testing.assert_array_equal(P, Ps)
    np.testing.assert_array_equal(J, Js)
    for t in (0, 7, len(Q) - 1):
        E = _matrix_chain(Q[t], tool)
        assert np.allclose(P[t], E[:3, 3], atol=1e-14) and np.allclose(R[t], E[:3, :3], atol=1e-14)
