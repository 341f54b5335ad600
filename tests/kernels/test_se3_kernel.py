"""SE(3) kernels: per-pair and summed values against emmd_cli.geometry.lie and plain NumPy, roll invariance of the
roll-free kernel, gradients by finite differences."""

import numpy as np
import pytest

from emmd_cli.geometry import lie
from lie_reference import SE3, SO3
from emmd_cli.diagnostics import check_gradient
from emmd_cli.kernels import pose, se3
from emmd_cli.kernels.common import sample_blocks
from emmd_cli.objective import SE3EMMD, PoseEMMD


def k_ref(pa, Ra, pb, Rb, sp, sr, sroll):
    """The log-map kernel (finite ``sroll``, via emmd_cli.geometry.lie) or the roll-free kernel (``sroll`` None or inf)."""
    if sroll is None or np.isinf(sroll):
        d = np.asarray(pb) - np.asarray(pa)
        return np.exp(-0.5 * (d @ d / sp**2 + 2.0 * (1.0 - Ra[:, 2] @ Rb[:, 2]) / sr**2))
    A = SE3(SO3.from_matrix(Ra), tuple(pa))
    B = SE3(SO3.from_matrix(Rb), tuple(pb))
    xi = A.inverse().multiply(B).log()
    return np.exp(-0.5 * (xi[:3] @ xi[:3] / sp**2 + (xi[3] ** 2 + xi[4] ** 2) / sr**2 + xi[5] ** 2 / sroll**2))


def _inv_roll2(sroll):
    return 0.0 if sroll is None else 1.0 / sroll**2


def k_numba(pa, Ra, pb, Rb, sp, sr, sroll):
    """One kernel value k(A, B) through the Numba cross sum SE3EMMD uses (one trajectory pose, one target of
    weight 1): the log-map kernel's, or for a free roll the pose kernel's on the optical axes."""
    W = np.array([pb], dtype=float)
    _, blo, bhi, bstart = sample_blocks(W)
    if _inv_roll2(sroll) == 0.0:
        c, _, _ = pose.cross_sum_grad(np.array([pa], dtype=float), np.array([Ra[:, 2]]), W.T.copy(),
                                      np.array([Rb[:, 2]]).T.copy(), np.ones(1), blo, bhi, bstart, sp, sr)
        return c
    c, _, _ = se3.cross_sum_grad(np.array([pa], dtype=float), np.reshape(Ra, (1, 9)).copy(), W,
                                 np.reshape(Rb, (1, 9)).copy(), np.ones(1), blo, bhi, bstart, sp, sr,
                                 _inv_roll2(sroll))
    return c


def _roll(rng, R):
    """Each rotation turned about its own body z axis by a random angle: R Rz(psi)."""
    psi = rng.uniform(-np.pi, np.pi, size=len(R))
    return R @ lie.so3_exp(np.stack([np.zeros_like(psi), np.zeros_like(psi), psi], axis=1))


def _poses(rng, n, spread=1.0):
    return rng.normal(size=(n, 3)) * spread, lie.so3_exp(rng.normal(size=(n, 3)))


@pytest.mark.parametrize("sroll", [None, np.inf, 0.7])
def test_sums_match_reference(rng, sroll):
    P, R = _poses(rng, 7)
    W, RW = _poses(rng, 25)
    p = rng.random(25)
    p /= p.sum()
    sp, sr = 1.1, 0.8
    obj = SE3EMMD(W, RW, p, sp, sr, sroll)
    n = len(P)
    S = sum(k_ref(P[a], R[a], P[b], R[b], sp, sr, sroll) for a in range(n) for b in range(n))
    C = sum(p[j] * k_ref(P[a], R[a], W[j], RW[j], sp, sr, sroll) for a in range(n) for j in range(25))
    K = sum(p[i] * p[j] * k_ref(W[i], RW[i], W[j], RW[j], sp, sr, sroll) for i in range(25) for j in range(25))
    assert obj.value_grad(P, R)[0] == pytest.approx(S / n**2 - 2 * C / n, rel=1e-10)
    assert obj.constant == pytest.approx(K, rel=1e-10)


@pytest.mark.parametrize("sroll", [None, 0.7])
@pytest.mark.parametrize("angle", [1e-7, 0.5, 3.0, np.pi - 1e-4])
def test_gradient_finite_differences(rng, angle, sroll):
    """Poses whose relative rotations include tiny and near-pi angles; both kernels."""
    P, R = _poses(rng, 5)
    axis = rng.normal(size=3)
    R[1] = R[0] @ lie.so3_exp(axis / np.linalg.norm(axis) * angle)
    W, RW = _poses(rng, 20)
    RW[0] = R[0] @ lie.so3_exp(axis / np.linalg.norm(axis) * angle)
    obj = SE3EMMD(W, RW, np.full(20, 0.05), 1.3, 0.9, sroll)

    def fg(x):
        Pp, D = x[:15].reshape(5, 3), x[15:].reshape(5, 3)
        e, gp, gd = obj.value_grad(Pp, R @ lie.so3_exp(D))
        # at D = 0 the body-increment gradient is the gradient in D; away from 0 chain through J_r
        gD = np.einsum("tji,tj->ti", lie.right_jacobian(D), gd)
        return e, np.concatenate([gp.ravel(), gD.ravel()])

    x0 = np.concatenate([P.ravel(), np.zeros(15)])
    assert check_gradient(fg, x0, rng) < 1e-6


@pytest.mark.parametrize("sroll", [None, 0.7])
def test_pair_values_match_reference(rng, sroll):
    """Single kernel values, including the diagonal k(A, A) = 1 and A, B swapped (symmetry)."""
    P, R = _poses(rng, 6)
    for a in range(6):
        assert k_numba(P[a], R[a], P[a], R[a], 1.1, 0.8, sroll) == pytest.approx(1.0, abs=1e-14)
        for b in range(6):
            ref = k_ref(P[a], R[a], P[b], R[b], 1.1, 0.8, sroll)
            assert k_numba(P[a], R[a], P[b], R[b], 1.1, 0.8, sroll) == pytest.approx(ref, rel=1e-12)
            assert k_numba(P[b], R[b], P[a], R[a], 1.1, 0.8, sroll) == pytest.approx(ref, rel=1e-12)


@pytest.mark.heavy
def test_roll_free_kernel_is_roll_invariant(rng):
    """sigma_roll None: rolling every target and trajectory pose about its own z axis changes no kernel
    value, no E-MMD value and no position gradient (relative 1e-12); the roll gradient is exactly 0."""
    P, R = _poses(rng, 8)
    W, RW = _poses(rng, 30)
    R2, RW2 = _roll(rng, R), _roll(rng, RW)
    assert np.allclose(R2[:, :, 2], R[:, :, 2], rtol=0, atol=1e-15)
    assert np.max(np.abs(R2[:, :, 0] - R[:, :, 0])) > 0.1  # really rolled
    sp, sr = 1.1, 0.8
    for a in range(8):
        for b in range(8):
            assert k_numba(P[a], R2[a], P[b], R2[b], sp, sr, None) == pytest.approx(
                k_numba(P[a], R[a], P[b], R[b], sp, sr, None), rel=1e-12)
        for j in range(30):
            assert k_numba(P[a], R2[a], W[j], RW2[j], sp, sr, None) == pytest.approx(
                k_numba(P[a], R[a], W[j], RW[j], sp, sr, None), rel=1e-12)
    p = rng.random(30)
    p /= p.sum()
    obj, obj2 = SE3EMMD(W, RW, p, sp, sr), SE3EMMD(W, RW2, p, sp, sr)
    e, gp, gd = obj.value_grad(P, R)
    e2, gp2, gd2 = obj2.value_grad(P, R2)
    assert e2 == pytest.approx(e, rel=1e-12)
    assert obj2.constant == pytest.approx(obj.constant, rel=1e-12)
    assert obj2.mmd2(P, R2) == pytest.approx(obj.mmd2(P, R), rel=1e-12)
    np.testing.assert_allclose(gp2, gp, rtol=1e-12, atol=1e-14)
    assert np.all(gd[:, 2] == 0.0) and np.all(gd2[:, 2] == 0.0)
    assert np.max(np.abs(gd[:, :2])) > 1e-3
    # rolled by Rz, a body increment d acts as Rz d did before: the world-frame gradients R dE/dd agree
    np.testing.assert_allclose(np.einsum("tij,tj->ti", R2, gd2), np.einsum("tij,tj->ti", R, gd), rtol=1e-10, atol=1e-13)


@pytest.mark.heavy
def test_roll_weighted_kernel_sees_the_roll(rng):
    """A finite sigma_roll: the same rolls change the values (so the invariance test can fail)."""
    P, R = _poses(rng, 8)
    W, RW = _poses(rng, 30)
    R2, RW2 = _roll(rng, R), _roll(rng, RW)
    ratios = [k_numba(P[a], R2[a], W[j], RW2[j], 1.1, 0.8, 0.7) / k_numba(P[a], R[a], W[j], RW[j], 1.1, 0.8, 0.7)
              for a in range(8) for j in range(30)]
    assert np.max(np.abs(np.log(ratios))) > 0.1
    p = np.full(30, 1 / 30)
    e = SE3EMMD(W, RW, p, 1.1, 0.8, 0.7).value_grad(P, R)[0]
    e2 = SE3EMMD(W, RW2, p, 1.1, 0.8, 0.7).value_grad(P, R2)[0]
    assert abs(e2 - e) > 1e-3 * abs(e)


def test_roll_increment_gradient_is_zero_by_differences(rng):
    """sigma_roll None: the central difference of E along each pose's own roll increment d_z vanishes
    (to rounding) and so does the analytic gradient; the tilt increments do move E."""
    P, R = _poses(rng, 5)
    W, RW = _poses(rng, 20)
    obj = SE3EMMD(W, RW, np.full(20, 0.05), 1.3, 0.9)
    _, _, gd = obj.value_grad(P, R)
    h = 1e-5
    for t in range(5):
        for axis in range(3):
            D = np.zeros((5, 3))
            D[t, axis] = h
            fd = (obj.value_grad(P, R @ lie.so3_exp(D))[0] - obj.value_grad(P, R @ lie.so3_exp(-D))[0]) / (2 * h)
            if axis == 2:
                assert gd[t, 2] == 0.0 and abs(fd) < 1e-9
            else:
                assert fd == pytest.approx(gd[t, axis], rel=1e-6, abs=1e-10)
