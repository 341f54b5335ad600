"""The final projection onto a robot's constraints, shared by every pipeline and the baselines.

After the augmented Lagrangian a trajectory may still break its bounds by a few per
cent of a step. ``project`` returns the nearest trajectory that meets them,
min |z - z*|^2 under the robot's constraints, with no kernel evaluations.
``project_linearized`` does the same with the robot's clearance distance linearized
(``robot.freeze``: no k-d tree queries), checking each round against the exact distance.
"""

from __future__ import annotations

import numpy as np

from emmd_cli.solver import lagrangian
from emmd_cli.solver.problem import Problem
from emmd_cli.solver.settings import SolverSettings

PROJECTION_ITERATIONS = 1000  # budget of one projection (stops when feasible) ...
PROJECTION_RTOL = 1e-6        # ... and converged: |z - z*|^2 down by less than this over 10 iterations


def project(robot, z_star: np.ndarray, tol: float) -> np.ndarray:
    """Nearest trajectory that meets ``robot``'s constraints to ``tol / 2``, or z* if that is no better."""
    def cost(z):
        dz = z - z_star
        return float(dz @ dz), 2.0 * dz

    problem = Problem(cost=cost, equality=robot.equality, inequality=robot.inequality, violation=robot.violation)
    res = lagrangian.run(problem, z_star, SolverSettings(max_iter=PROJECTION_ITERATIONS, tol=0.5 * tol, rho0=100.0,
                                                         gtol=1e-9, rtol=PROJECTION_RTOL))
    return res.z if res.max_violation < robot.violation(z_star) else z_star


def project_linearized(robot, z: np.ndarray, tol: float, rounds: int, after=None) -> np.ndarray:
    """Up to ``rounds`` projections with the clearance frozen at the current iterate, each kept only
    if it lowers the exact violation; ``after`` re-parametrizes a result (a drone's re-centring)."""
    for _ in range(rounds):
        before = robot.violation(z)
        if before <= 0.5 * tol:
            break
        robot.freeze(z)
        candidate = project(robot, z, tol)
        robot.freeze(None)
        if after is not None:
            candidate = after(candidate)
        if robot.violation(candidate) >= before:
            break
        z = candidate
    return z
