"""Panda robot model: finite-difference checks of the chain rule and every constraint; exact limits."""

import numpy as np
import pytest

from emmd_cli.clearance import SurfaceDistance
from emmd_cli.diagnostics import check_gradient, check_jacobian
from emmd_cli.robots.panda import Q_MAX, Q_MIN, READY, PandaRobot


@pytest.fixture
def panda(rng):
    surf = rng.normal(size=(300, 3)) * 0.1 + [0.5, 0, 0.3]
    nrm = rng.normal(size=(300, 3))
    nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
    tool = np.eye(4)
    tool[2, 3] = 0.05
    return PandaRobot(horizon=5, dt=0.1, tool=tool, centre=np.array([0.4, 0, 0.4]), scale=0.05,
                      clearance=0.5, surface=SurfaceDistance((surf - [0.4, 0, 0.4]) / 0.05, nrm),
                      end=READY + 0.1)


def _z(rng):
    return (READY + 0.2 * rng.normal(size=(5, 7))).ravel()


def test_chain_rule(panda, rng):
    w, u = rng.normal(size=(5, 3)), rng.normal(size=(5, 3))

    def fg(z):
        P, R, J = panda.poses(z)
        val = float(np.sum(w * R[:, :, 2]) + np.sum(u * P))
        gD = np.cross(np.array([0, 0, 1.0]), np.einsum("tji,tj->ti", R, w))
        return val, panda.chain(z, u, gD, R, J)

    z = _z(rng)
    mask = panda._mask.astype(bool)
    f = lambda x: (lambda r: (r[0], r[1]))(fg(np.where(mask, x, z)))  # noqa: E731
    assert check_gradient(f, z, rng) < 1e-6


def test_constraint_jacobians(panda, rng):
    z = _z(rng)
    mask = panda._mask.astype(bool)

    def masked(block):
        return lambda x: block(np.where(mask, x, z))

    assert check_jacobian(masked(panda.inequality), z, rng) < 1e-6
    assert check_jacobian(masked(panda.equality), z, rng) < 1e-6
    assert check_gradient(masked(panda.running_cost), z, rng) < 1e-6


def test_enforce_limits_is_exact(panda, rng):
    z = (READY + 3.0 * rng.normal(size=(5, 7))).ravel()
    Q = panda.enforce_limits(z).reshape(5, 7)
    assert np.all(Q >= Q_MIN) and np.all(Q <= Q_MAX)
    assert np.all(np.abs(np.diff(Q, axis=0)) <= panda.vstep + 1e-15)
