"""Group axioms and exp/log round trips for SO(3) and SE(3) (random, tiny and near-pi angles)."""

import numpy as np
import pytest

from emmd_cli.geometry import lie
from lie_reference import SE3, SO3

ANGLES = [1e-12, 1e-7, 1e-4, 0.3, 1.0, 2.5, np.pi - 1e-3, np.pi - 1e-7]


def _axis(rng):
    a = rng.normal(size=3)
    return a / np.linalg.norm(a)


@pytest.mark.parametrize("angle", ANGLES)
def test_so3_exp_log_round_trip(rng, angle):
    phi = _axis(rng) * angle
    R = lie.so3_exp(phi)
    assert np.allclose(R @ R.T, np.eye(3), atol=1e-12) and np.linalg.det(R) == pytest.approx(1.0)
    back = lie.so3_log(R)
    assert np.allclose(lie.so3_exp(back), R, atol=1e-12)
    if angle < np.pi - 1e-6:  # at pi, phi and -phi are the same rotation
        assert np.allclose(back, phi, atol=1e-10 * max(1.0, angle))


def test_so3_exp_matches_rodrigues(rng):
    for _ in range(20):
        phi = rng.normal(size=3)
        th = np.linalg.norm(phi)
        K = lie.hat(phi / th)
        R = np.eye(3) + np.sin(th) * K + (1 - np.cos(th)) * K @ K
        assert np.allclose(lie.so3_exp(phi), R, atol=1e-12)


def test_quaternion_matrix_round_trip_and_convention(rng):
    q = rng.normal(size=(50, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    q[q[:, 0] < 0] *= -1
    assert np.allclose(lie.quat_from_matrix(lie.matrix_from_quat(q)), q, atol=1e-12)
    # wxyz: a rotation of pi/2 about z is (cos pi/4, 0, 0, sin pi/4)
    assert np.allclose(lie.quat_from_rotvec([0, 0, np.pi / 2]), [np.cos(np.pi / 4), 0, 0, np.sin(np.pi / 4)])


@pytest.mark.parametrize("angle", [1e-9, 0.2, 3.0])
def test_right_jacobian_finite_differences(rng, angle):
    phi = _axis(rng) * angle
    d = rng.normal(size=3) * 1e-6
    lhs = lie.so3_exp(phi + d)
    rhs = lie.so3_exp(phi) @ lie.so3_exp(lie.right_jacobian(phi) @ d)
    assert np.abs(lhs - rhs).max() < 1e-11


GROUPS = {
    "SO3": (lambda rng: SO3.exp(rng.normal(size=3)), lambda g: g.as_matrix(), SO3.identity),
    "SE3": (lambda rng: SE3.exp(rng.normal(size=6)), lambda g: g.as_matrix(), SE3.identity),
}


@pytest.mark.parametrize("name", sorted(GROUPS))
def test_group_axioms(rng, name):
    sample, mat, identity = GROUPS[name]
    a, b, c = sample(rng), sample(rng), sample(rng)
    assert np.allclose(mat(a.multiply(b).multiply(c)), mat(a.multiply(b.multiply(c))), atol=1e-12)
    assert np.allclose(mat(a.multiply(identity())), mat(a), atol=1e-12)
    assert np.allclose(mat(a.multiply(a.inverse())), mat(identity()), atol=1e-12)
    assert np.allclose(mat(a.multiply(b)), mat(a) @ mat(b), atol=1e-12)


@pytest.mark.parametrize("angle", ANGLES)
def test_se3_exp_log_round_trip(rng, angle):
    xi = np.concatenate([rng.normal(size=3), _axis(rng) * angle])
    g = SE3.exp(xi)
    back = SE3.exp(g.log())
    assert np.allclose(back.as_matrix(), g.as_matrix(), atol=1e-10)
    if angle < np.pi - 1e-6:
        assert np.allclose(g.log(), xi, atol=1e-8)


def test_camera_rotation_looking(rng):
    d = rng.normal(size=(30, 3))
    R = lie.camera_rotation_looking(d)
    assert np.allclose(R[..., 2], d / np.linalg.norm(d, axis=1, keepdims=True))
    assert np.allclose(np.einsum("nij,nkj->nik", R, R), np.eye(3), atol=1e-12)
    assert np.allclose(np.linalg.det(R), 1.0)


def test_frames_along_follow_the_views_with_the_smallest_turns(rng):
    """z axes are the views; the angle between consecutive frames is the angle between consecutive views."""
    v = np.cumsum(0.2 * rng.normal(size=(40, 3)), axis=0) + [0, 0, 3]
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    v[10] = v[9]  # a repeated view: no turn
    R = lie.frames_along(v)
    np.testing.assert_allclose(R[:, :, 2], v, atol=1e-12)
    np.testing.assert_allclose(np.einsum("tij,tik->tjk", R, R), np.broadcast_to(np.eye(3), R.shape), atol=1e-12)
    turns = np.linalg.norm(lie.so3_log(np.einsum("tji,tjk->tik", R[:-1], R[1:])), axis=1)
    np.testing.assert_allclose(turns, np.arccos(np.clip(np.sum(v[:-1] * v[1:], axis=1), -1, 1)), atol=1e-7)
    assert turns[9] == 0.0
