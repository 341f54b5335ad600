"""Point-robot constraints and running cost: finite-difference checks and violation measure."""

import numpy as np
import pytest

from emmd_cli.diagnostics import check_gradient, check_jacobian
from emmd_cli.robots.point import PointRobot


@pytest.fixture
def robot():
    return PointRobot(agents=2, horizon=7, dim=3, step=0.3, start=np.zeros((2, 3)), end=np.ones((2, 3)),
                      lo=-np.ones(3), hi=2 * np.ones(3), smoothness=0.1)


def test_running_cost_gradient(robot, rng):
    z = rng.normal(size=2 * 7 * 3)
    assert check_gradient(robot.running_cost, z, rng) < 1e-7


def test_equality_jacobian(robot, rng):
    z = rng.normal(size=2 * 7 * 3)
    assert check_jacobian(robot.equality, z, rng) < 1e-7


def test_inequality_jacobian(robot, rng):
    z = rng.normal(size=2 * 7 * 3)
    assert check_jacobian(robot.inequality, z, rng) < 1e-7


def test_violation_in_step_units():
    r = PointRobot(agents=1, horizon=3, dim=2, step=1.0)
    z = np.array([[0.0, 0.0], [1.5, 0.0], [2.0, 0.0]]).ravel()
    assert r.violation(z) == pytest.approx(0.5)
    g, _ = r.inequality(z)
    assert g[0] == pytest.approx(1.25) and g[1] < 0
