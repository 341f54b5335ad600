"""The metrics every pipeline reports about its solve (the rest are the robot's own)."""

from __future__ import annotations

from emmd_cli.optimize import Outcome
from emmd_cli.pipelines.types import PlanProblem
from emmd_cli.verdict import Verdict

SHOWN_VIOLATIONS = 10  # violations listed in the metrics (all are counted)


def solver_metrics(problem: PlanProblem, outcome: Outcome, seconds: float, verdict: Verdict,
                   restoration_rounds: int = 0) -> dict:
    """The exact verdict (feasible, the largest violation relative to its bound, the violations),
    solver counts, and the resolved sizes."""
    return {
        "max_violation": verdict.worst,
        "feasible": verdict.feasible,
        "violations": [v.as_dict() for v in verdict.violations[:SHOWN_VIOLATIONS]],
        "violation_count": len(verdict.violations),
        "verdict": "feasible" if verdict.feasible else verdict.message(),
        "min_clearance": verdict.min_clearance,
        "restoration_rounds": restoration_rounds,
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
