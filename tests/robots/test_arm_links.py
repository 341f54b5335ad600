"""The Panda's skeleton (emmd_cli.robots.arm_links): its camera point is the FK tool position, its Jacobians
are finite differences, segment distances are brute force, and no point moves faster than reach_after says."""

import numpy as np
import pytest

from emmd_cli.kernels.kinematics import forward
from emmd_cli.robots.arm_links import closest_links, reach_after, segment_distances, skeleton
from emmd_cli.robots.panda import Q_MAX, Q_MIN

TOOL = np.eye(4)
TOOL[:3, 3] = [0.0, 0.02, 0.05]


def _dh_points(q):
    """An independent chain: 4 x 4 matrix products of the modified DH table (Franka's), each frame's origin."""
    table = [(0, 0.333, 0), (0, 0, -np.pi / 2), (0, 0.316, np.pi / 2), (0.0825, 0, np.pi / 2),
             (-0.0825, 0.384, -np.pi / 2), (0, 0, np.pi / 2), (0.088, 0, np.pi / 2)]
    T, out = np.eye(4), []
    for (a, d, al), qi in zip(table, q):
        ca, sa, ct, st = np.cos(al), np.sin(al), np.cos(qi), np.sin(qi)
        T = T @ np.array([[ct, -st, 0, a], [st * ca, ct * ca, -sa, -d * sa], [st * sa, ct * sa, ca, d * ca],
                          [0, 0, 0, 1]])
        out.append(T[:3, 3].copy())
    flange = T @ np.array([[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0.107], [0, 0, 0, 1]])
    return np.array(out), flange[:3, 3], (flange @ TOOL)[:3, 3]


def test_skeleton_is_the_kinematic_chain():
    rng = np.random.default_rng(0)
    Q = rng.uniform(Q_MIN, Q_MAX, size=(6, 7))
    X, J = skeleton(Q, TOOL)
    P, _, _ = forward(Q, TOOL)
    assert np.allclose(X[:, -1], P, atol=1e-12)  # the camera
    for q, x in zip(Q, X):
        origins, flange, cam = _dh_points(q)
        for o in origins:  # every frame origin lies on the skeleton's points
            assert np.min(np.linalg.norm(x - o, axis=1)) < 1e-12
        assert np.allclose(x[-2], flange) and np.allclose(x[-1], cam)
    eps, fd = 1e-6, np.zeros_like(J)
    for j in range(7):
        E = np.zeros(7)
        E[j] = eps
        fd[..., j] = (skeleton(Q + E, TOOL)[0] - skeleton(Q - E, TOOL)[0]) / (2 * eps)
    assert np.allclose(fd, J, atol=1e-8)


def test_segment_distances_are_the_least():
    rng = np.random.default_rng(1)
    A0, A1, B0, B1 = (rng.normal(size=(300, 3)) for _ in range(4))
    A1[:20] = A0[:20] + 1e-3 * (A1[:20] - A0[:20])  # nearly degenerate and parallel cases too
    B1[20:40] = B0[20:40] + (A1[20:40] - A0[20:40])
    dist, s, u, D = segment_distances(A0, A1, B0, B1)
    assert np.allclose(np.linalg.norm((A0 + s[:, None] * (A1 - A0)) - (B0 + u[:, None] * (B1 - B0)), axis=1), dist)
    g = np.linspace(0.0, 1.0, 301)
    for k in range(300):  # brute force over a grid: never below the exact least distance, and close to it
        pa = A0[k] + g[:, None] * (A1[k] - A0[k])
        pb = B0[k] + g[:, None] * (B1[k] - B0[k])
        brute = np.min(np.linalg.norm(pa[:, None] - pb[None], axis=2))
        assert dist[k] <= brute + 1e-12 and brute - dist[k] < 1e-2 * (1 + np.linalg.norm(A1[k] - A0[k]))


def test_no_point_moves_faster_than_reach_after():
    rng = np.random.default_rng(2)
    reach = reach_after(TOOL)
    for _ in range(50):
        q = rng.uniform(Q_MIN, Q_MAX)
        dq = rng.normal(scale=0.05, size=7)
        u = np.linspace(0.0, 1.0, 41)[:, None]
        X = skeleton(q + u * dq, TOOL, with_jacobian=False)[0]
        moved = np.linalg.norm(X - X[:1], axis=2).max()
        assert moved <= np.abs(dq) @ reach + 1e-12


def test_closest_links_picks_the_nearest_pair():
    rng = np.random.default_rng(3)
    X, Y = rng.normal(size=(4, 9, 3)), rng.normal(size=(4, 9, 3)) + 2.0
    dist, i, j, s, u, D = closest_links(X, Y)
    for t in range(4):
        all_pairs = segment_distances(X[t, :-1, None], X[t, 1:, None], Y[t, None, :-1], Y[t, None, 1:])[0]
        assert dist[t] == pytest.approx(all_pairs.min()) and all_pairs[i[t], j[t]] == pytest.approx(dist[t])
