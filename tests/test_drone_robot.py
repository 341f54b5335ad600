"""Drone robot: finite-difference checks of the running cost, every constraint and the objective chain."""

import numpy as np
import pytest

from emmd_cli import lie
from emmd_cli.clearance import SurfaceDistance
from emmd_cli.diagnostics import check_gradient, check_jacobian
from emmd_cli.robots.drone import DroneRobot


@pytest.fixture
def drone(rng):
    T = 6
    surf = rng.normal(size=(200, 3)) * 3
    nrm = surf / np.linalg.norm(surf, axis=1, keepdims=True)
    return DroneRobot(horizon=T, step=0.8, turn=0.5, Rbar=lie.so3_exp(rng.normal(size=(T, 3))),
                      fixed_position=None, clearance=0.7, surface=SurfaceDistance(surf, nrm),
                      smooth_p=0.3, smooth_r=0.2)


def _z(drone, rng):
    return drone.pack(rng.normal(size=(drone.horizon, 3)), 0.3 * rng.normal(size=(drone.horizon, 3)))


def test_running_cost_gradient(drone, rng):
    assert check_gradient(drone.running_cost, _z(drone, rng), rng) < 1e-6


def test_inequality_jacobian(drone, rng):
    assert check_jacobian(drone.inequality, _z(drone, rng), rng) < 1e-6


def test_objective_chain(drone, rng):
    """A function of positions and viewing directions: f = sum w . z_t + sum u . p_t^2."""
    w, u = rng.normal(size=(drone.horizon, 3)), rng.normal(size=(drone.horizon, 3))

    def fg(z):
        P, R = drone.poses(z)
        Z = R[:, :, 2]
        return float(np.sum(w * Z) + np.sum(u * P * P)), drone.objective_chain(z, 2 * u * P, w)

    assert check_gradient(fg, _z(drone, rng), rng) < 1e-6


def test_recentre_keeps_poses(drone, rng):
    z = _z(drone, rng)
    P, R = drone.poses(z)
    z2 = drone.recentre(z)
    P2, R2 = drone.poses(z2)
    assert np.allclose(P, P2) and np.allclose(R, R2, atol=1e-12)
    assert np.allclose(drone.split(z2)[1], 0)


def test_fixed_start_pose_never_moves(rng):
    drone = DroneRobot(horizon=4, step=1.0, turn=0.5, Rbar=np.repeat(np.eye(3)[None], 4, 0),
                       fixed_position=np.zeros(3), fixed_rotation=True)
    g = drone.running_cost(_z(drone, rng))[1].reshape(2, 4, 3)
    assert np.all(g[:, 0] == 0) and np.any(g[:, 1] != 0)


def test_frozen_clearance_is_the_linearization(drone, rng):
    z = _z(drone, rng)
    g_true, _ = drone.inequality(z)
    drone.freeze_clearance(z)
    g_lin, _ = drone.inequality(z)
    assert np.allclose(g_lin, g_true)
    assert check_jacobian(drone.inequality, z + 1e-3 * rng.normal(size=z.shape), rng) < 1e-6
    drone.freeze_clearance(None)
    z2 = z + 0.05 * rng.normal(size=z.shape)
    assert np.allclose(drone.inequality(z2)[0], DroneRobot.inequality(drone, z2)[0])
