"""Feasibility restoration: when the exact verdict finds a violation after the solve, repair it.

The robot's clearance is switched to the exact signed distance to the triangles
(:class:`emmd_cli.geometry.clearance.ExactSurface`), taken at the waypoints and at each segment's
point nearest the mesh, with the clearance raised by ``tol`` as a margin; then the plan
is projected onto the constraints (:func:`emmd_cli.solver.projection.project_linearized`:
the nearest plan, min |z - z*|^2, that meets them, so the coverage changes least: the
objective's tie-break). In that projection waypoints move out along the distance
gradient and long steps shorten by sliding towards their neighbours. When a round does not lower
the worst violation, a robot that can (the drone) tries its fallback moves in turn, each followed by the
projection: ``robot.escape`` moves each offending waypoint to the nearest clear point around it;
``robot.reroute`` replaces a stretch that threads a gap by a detour around it. The verdict is taken again after each
round; at most ``ROUNDS`` rounds.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from emmd_cli.solver.projection import project_linearized
from emmd_cli.solver.verdict import Verdict

ROUNDS = 12  # a drone resumed on the bunny (online.py, seed 1) needed 9: at 6 it ended 0.6 % short of its clearance
FALLBACKS = ("escape", "reroute")  # robot moves tried in turn when a projection does not lower the worst violation


def restore(robot, z: np.ndarray, verdict_of: Callable[[np.ndarray], Verdict], exact=None,
            segment_u_of: Callable[[np.ndarray], np.ndarray] | None = None, tol: float = 1e-3,
            rounds: int = ROUNDS) -> tuple[np.ndarray, Verdict, int]:
    """(z, its verdict, rounds used). ``exact``: the exact surface for the robot's clearance (None
    keeps the robot's own); ``segment_u_of(z)``: each segment's parameter nearest the mesh."""
    verdict = verdict_of(z)
    saved = (robot.surface, robot.clearance, robot.segment_u) if hasattr(robot, "segment_u") else None
    used = 0
    try:
        if saved is not None and robot.clearance is not None:
            robot.surface = exact if exact is not None else robot.surface
            robot.clearance = saved[1] * (1.0 + tol)
        def projected(z):
            return robot.finish(project_linearized(robot, z, 0.5 * tol, robot.projection_rounds + 2,
                                                   after=robot.recentre))

        while not verdict.feasible and used < rounds:
            used += 1
            if saved is not None and segment_u_of is not None:
                robot.segment_u = segment_u_of(z)
            candidate = projected(z)
            after = verdict_of(candidate)
            for move in (getattr(robot, name) for name in FALLBACKS if hasattr(robot, name)):
                if after.feasible or after.worst < verdict.worst:
                    break
                candidate = projected(move(z))
                after = verdict_of(candidate)
            if after.worst >= verdict.worst and not after.feasible:
                break
            z, verdict = candidate, after
    finally:
        if saved is not None:
            robot.surface, robot.clearance, robot.segment_u = saved
    return z, verdict, used
