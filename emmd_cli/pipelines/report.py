"""The metrics every pipeline reports about its solve (the rest are the robot's own)."""

from __future__ import annotations

from emmd_cli.optimize import Outcome
from emmd_cli.pipelines.types import PlanProblem


def solver_metrics(problem: PlanProblem, outcome: Outcome, seconds: float) -> dict:
    """Violation and verdict (feasible: violation <= tol), solver counts, and the resolved sizes."""
    return {
        "max_violation": outcome.violation,
        "feasible": bool(outcome.violation <= problem.solver.tol),
        "solve_seconds": float(seconds),
        "iterations": outcome.iterations,
        "evaluations": outcome.evaluations,
        "stop_reason": outcome.stop_reason,
        "bandwidth": problem.sigma,
        "max_step_bound": problem.step,
        "standoff": problem.standoff,
        "samples": int(len(problem.targets)),
        "horizon": problem.horizon,
        "agents": problem.agents,
        "robot": problem.robot,
    }
