"""Pose kernel (RBF x von Mises-Fisher): NumPy reference and finite-difference gradients."""

import numpy as np
import pytest

from emmd_cli.diagnostics import check_gradient
from emmd_cli.objective import PoseEMMD


def _unit(x):
    return x / np.linalg.norm(x, axis=-1, keepdims=True)


def reference(P, Z, W, V, p, sp, sr):
    def k(A, ZA, B, ZB):
        d2 = ((A[:, None] - B[None]) ** 2).sum(-1)
        return np.exp(-d2 / (2 * sp * sp) - (1 - ZA @ ZB.T) / sr**2)

    n = len(P)
    e = k(P, Z, P, Z).sum() / n**2 - 2 * (k(P, Z, W, V) @ p).sum() / n
    return e, p @ k(W, V, W, V) @ p


@pytest.mark.parametrize("sp,sr", [(0.4, 0.3), (1.5, 2.0)])
def test_pose_emmd_matches_numpy(rng, sp, sr):
    P, Z = rng.normal(size=(19, 3)), _unit(rng.normal(size=(19, 3)))
    W, V = rng.normal(size=(120, 3)), _unit(rng.normal(size=(120, 3)))
    p = rng.random(120)
    p /= p.sum()
    obj = PoseEMMD(W, V, p, sp, sr)
    e_ref, c_ref = reference(P, Z, W, V, p, sp, sr)
    assert obj.value_grad(P, Z)[0] == pytest.approx(e_ref, rel=1e-12)
    assert obj.constant == pytest.approx(c_ref, rel=1e-12)
    assert obj.mmd2(P, Z) >= -1e-12


def test_pose_emmd_gradients(rng):
    P, Z = rng.normal(size=(13, 3)) * 0.5, _unit(rng.normal(size=(13, 3)))
    W, V = rng.normal(size=(80, 3)), _unit(rng.normal(size=(80, 3)))
    obj = PoseEMMD(W, V, np.full(80, 1 / 80), 0.5, 0.6)

    def fg(x):
        e, gp, gz = obj.value_grad(x[:39].reshape(13, 3), x[39:].reshape(13, 3))
        return e, np.concatenate([gp.ravel(), gz.ravel()])

    assert check_gradient(fg, np.concatenate([P.ravel(), Z.ravel()]), rng) < 1e-6
