"""The metrics every pipeline reports about its solve (the rest are the robot's own)."""

from __future__ import annotations

from itertools import combinations

import numpy as np

from emmd_cli.pipelines.types import PlanProblem
from emmd_cli.robots.fleet import closest_approach
from emmd_cli.solver.restarts import RestartsResult
from emmd_cli.solver.verdict import Verdict

SHOWN_VIOLATIONS = 10  # violations listed in the metrics (all are counted)


def solver_metrics(problem: PlanProblem, res: RestartsResult, verdict: Verdict, restoration_rounds: int,
                   seconds: float) -> dict:
    """The exact verdict of the plan (feasible, the largest violation relative to its bound, the
    violations), the restarts (each start's objective and violation after screening), solver counts,
    the solver's trace (one row per start and part of its solve: :func:`emmd_cli.solver.restarts.trace_rows`;
    ``stalled``: whether any part stalled) and the resolved sizes."""
    outcome = res.outcome
    return {
        "max_violation": verdict.worst,
        "feasible": verdict.feasible,
        "violations": [v.as_dict() for v in verdict.violations[:SHOWN_VIOLATIONS]],
        "violation_count": len(verdict.violations),
        "verdict": "feasible" if verdict.feasible else verdict.message(),
        "min_clearance": verdict.min_clearance,
        "restoration_rounds": restoration_rounds,
        "restarts": max(1, len(res.screen_objectives)),
        "restart_kept": res.kept,
        "restart_objectives": res.screen_objectives,
        "restart_violations": res.screen_violations,
        "solve_seconds": float(seconds),
        "iterations": outcome.iterations,
        "evaluations": outcome.evaluations,
        "stop_reason": outcome.stop_reason,
        "solver_trace": list(res.traces),
        "stalled": any(row["stalls"] for row in res.traces),
        "bandwidth": problem.sigma,
        "max_step_bound": problem.step,
        "standoff": problem.standoff,
        "samples": int(len(problem.targets)),
        "horizon": problem.horizon,
        "agents": problem.agents,
        "robot": problem.robot,
        "dt": problem.dt,
        "duration_s": (problem.horizon - 1) * problem.dt,
    }


def separation_metrics(P: np.ndarray, bound: float) -> dict:
    """A fleet's least distance between two agents at the same time (positions P (A, T, d), both moving linearly
    over every step) and its bound, in domain units."""
    return {"min_separation": float(min(closest_approach(P[a], P[b])[0].min()
                                        for a, b in combinations(range(len(P)), 2))),
            "min_separation_bound": bound}
