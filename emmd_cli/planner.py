"""The planning pipeline as one library call: ``plan(PlanRequest) -> Plan``.

input + spec -> samples and weights -> the robot's pipeline
(:data:`emmd_cli.pipelines.PIPELINES`): robot model, initial guess, AL-NCG, projection
-> trajectory and metrics. Defaults are in :mod:`emmd_cli.defaults`.
"""

from __future__ import annotations

from typing import Callable

from emmd_cli.pipelines import PIPELINES
from emmd_cli.pipelines.problem import build_problem
from emmd_cli.pipelines.types import Plan, PlanProblem, PlanRequest
from emmd_cli.solver import Record

__all__ = ["Plan", "PlanProblem", "PlanRequest", "build_problem", "plan", "solve"]


def solve(problem: PlanProblem, progress: Callable[[int, int], None] | None = None,
          log: Callable[[Record], None] | None = None) -> Plan:
    """Solve a built problem with its robot's pipeline (progress(done, total) counts NCG iterations)."""
    return PIPELINES[problem.robot].solve(problem, progress, log)


def plan(req: PlanRequest, progress: Callable[[int, int], None] | None = None) -> Plan:
    """Build and solve a plan (raises InputError for bad input)."""
    return solve(build_problem(req), progress)
