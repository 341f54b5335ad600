"""The planning pipeline as one library call: ``plan(PlanRequest) -> Plan``.

input + spec -> samples and weights -> the robot's pipeline
(:func:`emmd_cli.pipelines.pipeline`): robot model, initial guess, AL-NCG, projection
-> trajectory and metrics. Defaults are in :mod:`emmd_cli.defaults`.
"""

from __future__ import annotations

import time
from dataclasses import replace
from typing import Callable

from threadpoolctl import threadpool_limits

from emmd_cli.kernels.warmup import warm_up
from emmd_cli.pipelines import pipeline
from emmd_cli.pipelines.problem import build_problem
from emmd_cli.pipelines.sorties import with_sorties
from emmd_cli.pipelines.types import Plan, PlanProblem, PlanRequest
from emmd_cli.solver.lagrangian import Record

__all__ = ["Plan", "PlanProblem", "PlanRequest", "build_problem", "plan", "solve"]


def solve(problem: PlanProblem, progress: Callable[[int, int], None] | None = None,
          log: Callable[[Record], None] | None = None) -> Plan:
    """Solve a built problem with its robot's pipeline (progress(done, total) counts NCG iterations).

    The solve stops at ``problem.solver.time_limit`` seconds (``stop_reason: time limit``). BLAS runs on one
    thread meanwhile: its spinning threads fought the kernels' threads for the two
    cores (a 30-dimensional box plan took 3.9 s instead of 1.7 s); the solver's vector operations
    gain nothing from more.
    """
    robot = pipeline(problem.robot)
    warm_up(*robot.kernels(problem))  # compiling the kernels (a fresh cache) is start-up, not the solve's time
    limit = problem.solver.time_limit
    if limit is not None:  # the clock starts now: NCG stops at the deadline, then restoration and the verdict
        problem = replace(problem, solver=replace(problem.solver, deadline=time.monotonic() + limit))
    with threadpool_limits(limits=1, user_api="blas"):
        result = robot.solve(problem, progress, log)
    return result if problem.sorties is None else with_sorties(result)


def plan(req: PlanRequest, progress: Callable[[int, int], None] | None = None) -> Plan:
    """Build and solve a plan (raises InputError for bad input)."""
    return solve(build_problem(req), progress)
