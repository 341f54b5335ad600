"""SE(3) log-map kernel: per-pair and summed values against emmd_cli.lie, gradients by finite differences."""

import numpy as np
import pytest

from emmd_cli import lie
from emmd_cli.diagnostics import check_gradient
from emmd_cli.objective import SE3EMMD


def k_ref(pa, Ra, pb, Rb, sp, sr, sroll):
    A = lie.SE3(lie.SO3.from_matrix(Ra), tuple(pa))
    B = lie.SE3(lie.SO3.from_matrix(Rb), tuple(pb))
    xi = A.inverse().multiply(B).log()
    roll = 0.0 if sroll is None else xi[5] ** 2 / sroll**2
    return np.exp(-0.5 * (xi[:3] @ xi[:3] / sp**2 + (xi[3] ** 2 + xi[4] ** 2) / sr**2 + roll))


def _poses(rng, n, spread=1.0):
    return rng.normal(size=(n, 3)) * spread, lie.so3_exp(rng.normal(size=(n, 3)))


@pytest.mark.parametrize("sroll", [None, 0.7])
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


@pytest.mark.parametrize("angle", [1e-7, 0.5, 3.0, np.pi - 1e-4])
def test_gradient_finite_differences(rng, angle):
    """Poses whose relative rotations include tiny and near-pi angles."""
    P, R = _poses(rng, 5)
    axis = rng.normal(size=3)
    R[1] = R[0] @ lie.so3_exp(axis / np.linalg.norm(axis) * angle)
    W, RW = _poses(rng, 20)
    RW[0] = R[0] @ lie.so3_exp(axis / np.linalg.norm(axis) * angle)
    obj = SE3EMMD(W, RW, np.full(20, 0.05), 1.3, 0.9)

    def fg(x):
        Pp, D = x[:15].reshape(5, 3), x[15:].reshape(5, 3)
        e, gp, gd = obj.value_grad(Pp, R @ lie.so3_exp(D))
        # at D = 0 the body-increment gradient is the gradient in D; away from 0 chain through J_r
        gD = np.einsum("tji,tj->ti", lie.right_jacobian(D), gd)
        return e, np.concatenate([gp.ravel(), gD.ravel()])

    x0 = np.concatenate([P.ravel(), np.zeros(15)])
    assert check_gradient(fg, x0, rng) < 1e-6
